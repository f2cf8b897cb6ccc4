"""Hostile input to the package API (issue 5, items 1–2), beyond ``tests/test_scenario.py``.

``test_scenario.py`` already checks that random keys and values give a Scenario or a
ScenarioError.  Here:

* every numeric field, fed NaN, ±inf, -0, huge and tiny numbers, numeric strings, bools,
  bytes, lists of the wrong length and nested tables, gives a Scenario whose values really lie
  in the documented range (rechecked independently), or a ScenarioError that names *that*
  field (or the one it constrains) with the allowed range;
* ``solve`` on valid but extreme scenarios (1000 kg, tf = 0.01 s, stiffness 1e9, …) returns a
  Solution — converged, or not converged with a plain message — within its time budget;
* a robust maximum-payload search on an infeasible case has status INFEASIBLE and says
  "infeasible: even with no payload (0 kg) …";
* the job runner turns any exception in a worker into a failed result.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from flexjoint.app import jobs
from flexjoint.app.jobs import JobResult, JobRunner
from flexjoint.files.presets import load_preset, scenario_to_toml
from flexjoint.model.scenario import FIELD_KEYS, FIELD_SPECS, Scenario, ScenarioError
from flexjoint.solvers.solve import CODE_MESSAGES, CODE_STATUS, Solution, code_message, solve
from flexjoint.status import Status

BASE = Scenario()
ATTR_OF_KEY = {key: attr for attr, key in FIELD_KEYS.items()}
NUMERIC_KEYS = sorted(FIELD_SPECS)
#: A field whose allowed range depends on another: the error may name the dependent one.
CONSTRAINS = {
    "arm.L": ("arm.Lc",),             # Lc_i ≤ L_i
    "motion.tf": ("motion.ramp",),    # ramp < tf / 2
    "solver.max_nodes": ("solver.nodes",),
    "study.k_max": ("study.k_min",),  # k_min < k_max
}

HOSTILE_SCALARS = st.sampled_from([
    math.nan, math.inf, -math.inf, -0.0, 0.0, 1e308, -1e308, 5e-324, 1e-300, 10 ** 400, -(10 ** 400),
    2 ** 63, -1, 1, True, False, None, "3", "nan", "1e3", "", b"1", 1 + 2j, np.float64("nan"),
    np.int64(7), np.float32(3.5), [], {}, {"a": 1}, [[1, 2]], (1,),
]) | st.floats() | st.integers(min_value=-10 ** 30, max_value=10 ** 30) | st.text(max_size=6)
HOSTILE_VALUES = st.recursive(
    HOSTILE_SCALARS,
    lambda inner: st.lists(inner, min_size=0, max_size=6)
    | st.dictionaries(st.sampled_from(["k", "kind", "point", "x"]) | st.text(max_size=3), inner, max_size=3),
    max_leaves=8)


def value_for(key: str):
    """A hostile value for ``key``: a scalar, or a list of the right size with hostile elements,
    or anything at all."""
    spec = FIELD_SPECS[key]
    right_size = (st.lists(HOSTILE_SCALARS, min_size=spec.size, max_size=spec.size)
                  if spec.size else HOSTILE_SCALARS)
    return right_size | HOSTILE_VALUES


def in_range(key: str, value) -> bool:
    """Independent recheck of an accepted value against FIELD_SPECS."""
    spec = FIELD_SPECS[key]
    items = value if spec.size else (value,)
    if spec.size and len(items) != spec.size:
        return False
    for x in items:
        if isinstance(x, bool) or not math.isfinite(x):
            return False
        if spec.integer and (not isinstance(x, int)):
            return False
        lo_ok = x > spec.lo if spec.lo_open else x >= spec.lo
        hi_ok = x < spec.hi if spec.hi_open else x <= spec.hi
        if not (lo_ok and hi_ok):
            return False
    return True


def names(field: str, key: str) -> bool:
    """Does the error's ``field`` name ``key`` (or an element of it, or what it constrains)?"""
    targets = (key, *CONSTRAINS.get(key, ()))
    return any(field == t or field.startswith(t + "[") or field.startswith(t + ".") for t in targets)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(NUMERIC_KEYS).flatmap(lambda k: st.tuples(st.just(k), value_for(k))))
def test_hostile_number_gives_valid_scenario_or_error_naming_the_field(item):
    key, value = item
    try:
        sc = BASE.with_values({key: value})
    except ScenarioError as e:
        assert names(e.field, key), (key, e.field, str(e))
        assert str(e).startswith(e.field) and "is not allowed" in str(e)
        assert isinstance(e.allowed, str) and e.allowed
        assert "Traceback" not in str(e) and len(str(e)) < 600
    else:
        stored = getattr(sc, ATTR_OF_KEY[key])
        assert in_range(key, stored), (key, value, stored)
        assert Scenario.from_toml_dict(sc.to_toml_dict()) == sc


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(NUMERIC_KEYS), st.just(None), min_size=2, max_size=4)
       .flatmap(lambda d: st.fixed_dictionaries({k: value_for(k) for k in d})))
@example({"environment.g": math.nan, "motion.ramp": math.nan, "arm.n": 1})  # found by hypothesis (issue 26)
def test_several_hostile_values_name_one_of_them(values):
    try:
        BASE.with_values(values)
    except ScenarioError as e:
        assert any(names(e.field, k) for k in values), (values, e.field)


def test_a_new_number_of_joints_beside_bad_values_names_a_bad_value():
    """arm.n = 1 beside NaNs: the lists not given are resized to one joint, so the error names one of
    the NaNs (it named arm.L, which was not given: still two entries long)."""
    values = {"environment.g": math.nan, "motion.ramp": math.nan, "arm.n": 1}
    with pytest.raises(ScenarioError) as e:
        load_preset("table1_base").with_values(values)
    assert e.value.field in ("environment.g", "motion.ramp"), str(e.value)


@pytest.mark.parametrize("key, value, field", [
    ("payload.mass", -0.0, None),           # -0 is 0: allowed where 0 is
    ("arm.k", [-0.0, 1.0], "arm.k[0]"),     # and refused where 0 is
    ("arm.I", [-0.0, 0.0], None),
    ("motion.tf", -0.0, "motion.tf"),
    ("solver.nodes", 101.0, None),          # a whole float is a whole number
    ("solver.nodes", 1e300, "solver.nodes"),
    ("solver.max_nodes", 10 ** 400, "solver.max_nodes"),
    ("arm.k", np.array([5000.0, np.nan]), "arm.k[1]"),
    ("arm.k", {"joint1": 1, "joint2": 2}, "arm.k"),
    ("weights.W1", [[1, 2], [3, 4]], "weights.W1"),
    ("weights.R", "1e-2, 1e-2", "weights.R"),
])
def test_edge_values(key, value, field):
    if field is None:
        sc = BASE.with_values({key: value})
        assert in_range(key, getattr(sc, ATTR_OF_KEY[key]))
    else:
        with pytest.raises(ScenarioError) as e:
            BASE.with_values({key: value})
        assert e.value.field == field


def test_start_equal_to_end_is_refused_on_every_path():
    for make in (lambda: BASE.replace(end=BASE.start),
                 lambda: Scenario(start=BASE.end, end=BASE.end),
                 lambda: BASE.with_values({"motion.start": BASE.end.to_toml_dict()})):
        with pytest.raises(ScenarioError) as e:
            make()
        assert e.value.field in ("motion.end", "motion.start") and "differ" in str(e.value)


# ------------------------------------------------------------------ the solver on extremes
EXTREMES = {
    "1000 kg payload": {"payload": 1000.0},
    "tf = 0.01 s": {"tf": 0.01},
    "stiffness 1e9": {"k": (1e9, 1e9)},
    "all three": {"payload": 1000.0, "tf": 0.01, "k": (1e9, 1e9)},
    "stiffness 1 (the lowest allowed)": {"k": (1.0, 1.0)},
    "stall torque 0.01 N·m (the lowest allowed)": {"tau_s": (0.01, 0.01)},
    "weights 1e8": {"W1": (1e8,) * 4, "W2": (1e8,) * 4},
    "tf = 100 s": {"tf": 100.0},
    "coarse mesh cap": {"max_nodes": 10, "nodes": 3},
}
BUDGET = 5.0
PLAIN = {code_message(code) for code in CODE_MESSAGES}


def check_solution(sol) -> None:
    assert isinstance(sol, Solution)
    assert isinstance(sol.success, bool) and isinstance(sol.status, Status) and sol.code in CODE_MESSAGES
    assert sol.status is CODE_STATUS[sol.code] and sol.success == (sol.status is Status.CONVERGED)
    if sol.success:
        assert np.all(np.isfinite(sol.x)) and sol.x.shape[0] == 8
    else:
        assert sol.message in PLAIN and "Traceback" not in sol.message


@pytest.mark.slow
@pytest.mark.parametrize("case", list(EXTREMES), ids=list(EXTREMES))
def test_solve_on_extreme_scenarios_returns_a_solution_within_budget(case):
    sc = BASE.replace(**EXTREMES[case])
    sol = solve(sc, time_budget=BUDGET)
    check_solution(sol)
    assert sol.wall_time < 3 * BUDGET + 5


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(payload=st.sampled_from([0.0, 50.0, 1000.0]), tf=st.sampled_from([0.01, 0.2, 5.0]),
       k=st.sampled_from([1.0, 1e4, 1e9]), bounds=st.sampled_from(["constant", "speed"]))
def test_solve_never_raises_on_valid_extremes(payload, tf, k, bounds):
    sc = BASE.replace(payload=payload, tf=tf, k=(k, k), bounds=bounds)
    check_solution(solve(sc, time_budget=2.0))


@pytest.mark.slow
def test_robust_search_on_an_infeasible_case_says_infeasible_at_0_kg():
    from flexjoint.studies.payload import max_payload

    sc = load_preset("case42a_max_payload_least_effort").replace(tau_s=(5.0, 5.0))
    r = max_payload(sc, "robust", time_budget=120)
    assert r.success is False and r.payload == 0.0 and r.status is Status.INFEASIBLE, r.message
    assert r.message.startswith("infeasible: even with no payload (0 kg) the torque bounds"), r.message


# ------------------------------------------------------------------ job runner
SOLVE_OPTIONS = st.dictionaries(
    st.sampled_from(["payload", "stiffness", "modified_law", "ramp", "samples", "guess", "tol", "colour"]),
    HOSTILE_SCALARS | st.tuples(HOSTILE_SCALARS, HOSTILE_SCALARS), max_size=3)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SOLVE_OPTIONS)
def test_worker_function_never_raises_whatever_the_options(options):
    res = jobs._work("solve", scenario_to_toml(BASE), options, 2.0, None, None)
    assert isinstance(res, JobResult) and isinstance(res.status, Status)
    assert "Traceback" not in res.message and "\n" not in res.message
    if res.status is Status.FAILED:
        assert res.value is None and res.message
    else:
        check_solution(res.value)
        assert res.status is res.value.status and res.message == res.value.message


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=200) | st.text(max_size=200))
def test_worker_function_on_garbage_scenario_text(text):
    if isinstance(text, bytes):
        text = text.decode("latin-1")
    res = jobs._work("max_payload", text, {}, 1.0, None, None)
    assert isinstance(res, JobResult) and isinstance(res.status, Status)
    if res.status is Status.FAILED:
        assert "Traceback" not in res.message


def test_runner_returns_a_failed_result_when_the_worker_raises():
    with JobRunner(workers=1, search_workers=0) as r:
        toml = scenario_to_toml(BASE)
        bad_k, n = re.subn(r"(?m)^k = .*$", 'k = ["a", "b"]', toml)           # the arm's stiffness
        assert n == 1
        invalid = r.submit("solve", bad_k).result(120)                         # ScenarioError inside
        unknown = r.submit("max_payload", toml, colour="red").result(120)       # TypeError inside
        for res in (invalid, unknown):
            assert isinstance(res, JobResult) and res.status is Status.FAILED and res.value is None
            assert "Traceback" not in res.message
        assert "arm.k[0]" in invalid.message and "≤ 1e9 N·m/rad" in invalid.message
        assert "internal error" in unknown.message
