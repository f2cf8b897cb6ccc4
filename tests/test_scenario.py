"""Scenario validation, dotted keys, ``--set`` parsing (flexjoint.model.scenario)."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexjoint.model.scenario import (
    FIELD_KEYS,
    FIELD_SPECS,
    Endpoint,
    Scenario,
    ScenarioError,
    parse_set_option,
    parse_set_options,
    validate_name,
)

BASE = Scenario()


def test_defaults_are_table1():
    s = Scenario()
    assert s.L == (1.0, 1.0) and s.m == (2.0, 2.0) and s.I == (0.166, 0.166)
    assert s.J == (2.0, 2.0) and s.k == (1e4, 1e4) and s.Lc == (0.5, 0.5)
    assert s.tau_s == (104.0, 104.0) and s.omega_s == (5.6, 5.6)
    assert s.payload == 2.0 and s.g == 0.0 and s.bounds == "speed"
    assert s.R == (0.00961, 0.00961) and s.W1 == (0.0,) * 4 and s.W2 == (0.0,) * 4
    assert (s.tol, s.bc_tol, s.max_nodes, s.nodes) == (1e-3, 1e-6, 20000, 101)
    assert s.start_joints() == pytest.approx((math.radians(60), math.radians(-120)))
    assert s.end_joints() == pytest.approx((math.radians(120), math.radians(-60)))


def test_state_weights_interleave_w1_w2():
    s = BASE.with_values({"weights.W1": [1, 3, 5, 7], "weights.W2": [2, 4, 6, 8]})
    assert s.state_weights == tuple(float(i) for i in range(1, 9))


def test_normalises_to_tuples_of_floats():
    s = Scenario(k=[5000, np.float64(6000)], nodes=np.int64(50), max_nodes=1000.0)
    assert s.k == (5000.0, 6000.0) and isinstance(s.k[0], float)
    assert s.nodes == 50 and isinstance(s.nodes, int) and s.max_nodes == 1000
    assert hash(s) == hash(Scenario(k=(5000.0, 6000.0), nodes=50, max_nodes=1000))


def test_frozen():
    with pytest.raises(AttributeError):
        BASE.payload = 3.0


def test_toml_dict_round_trip():
    s = BASE.with_values({"motion.end": {"kind": "point", "point": [0, 1.73]},
                          "weights.W2": [1, 1, 100, 100], "motion.ramp": 0.05})
    assert Scenario.from_toml_dict(s.to_toml_dict()) == s


def test_missing_keys_take_defaults():
    assert Scenario.from_toml_dict({}) == Scenario()
    s = Scenario.from_toml_dict({"arm": {"k": [5000, 5000]}})
    assert s.k == (5000.0, 5000.0) and s.m == (2.0, 2.0)


def test_with_values_examples():
    s = BASE.with_values({"payload.mass": 3, "arm.k": [5000, 5000]})
    assert s.payload == 3.0 and s.k == (5000.0, 5000.0)
    assert BASE.payload == 2.0  # the original is untouched
    assert BASE.with_values({"arm.k[1]": 7000}).k == (1e4, 7000.0)
    assert BASE.with_values({"solver.tol": 1e-4}).tol == 1e-4
    end = BASE.with_values({"motion.end.kind": "point", "motion.end.point": [0, 1.73]}).end
    assert end == Endpoint("point", None, (0.0, 1.73), "down")


@pytest.mark.parametrize("end", ["motion.start", "motion.end"])
def test_setting_the_pose_of_the_other_form_switches_the_endpoint(end):
    """``--set motion.end.point=…`` on an endpoint given as joint angles used to be ignored
    silently (kind stayed "joints"): it now switches the endpoint to the point form, and
    ``.joints_deg`` switches it back; the other form's key is dropped."""
    point = [0.0, 1.73] if end == "motion.end" else [1.2, 0.4]
    s = BASE.with_values({f"{end}.point": point})
    ep = getattr(s, end.split(".")[1])
    assert ep == Endpoint("point", None, tuple(point), "down")
    assert getattr(BASE, end.split(".")[1]).kind == "joints"   # the original is untouched
    back = s.with_values({f"{end}.joints_deg": [100, -50]})
    assert getattr(back, end.split(".")[1]) == Endpoint("joints", (100.0, -50.0), None, "down")
    assert Scenario.from_toml_dict(s.to_toml_dict()) == s
    # the IK of the new point is what the solver gets
    th = ep.joints(s.L)
    assert math.hypot(math.cos(th[0]) + math.cos(th[0] + th[1]),
                      math.sin(th[0]) + math.sin(th[0] + th[1])) == pytest.approx(math.hypot(*point))


@pytest.mark.parametrize("values, field, words", [
    ({"motion.end.point[0]": 0.5}, "motion.end.point[0]",
     ['kind = "joints"', "set the whole motion.end.point = [x, y]", "motion.end.joints_deg"]),
    ({"motion.start.point[1]": 0.5}, "motion.start.point[1]", ['kind = "joints"', "motion.start.point"]),
    ({"motion.end.point": [0, 1.73], "motion.end.joints_deg[0]": 90}, "motion.end.joints_deg[0]",
     ['kind = "point"', "set the whole motion.end.joints_deg = [θ1, θ3]", "motion.end.point"]),
    ({"motion.end.joints": [100, -50]}, "motion.end.joints", ["kind, joints_deg, point, elbow"]),
    ({"motion.start.point": [1, 0], "motion.start.joints": [1, 2]}, "motion.start.joints", ["joints_deg"]),
    # a kind without its pose: the pose of the old form is dropped, so it is missing
    ({"motion.end.point": [0, 1.73], "motion.end.kind": "joints"}, "motion.end.joints_deg", ["missing"]),
    ({"motion.start.kind": "point"}, "motion.start.point", ["missing"]),
    # a table with both forms is ambiguous: refused, naming the unused key
    ({"motion.end": {"kind": "joints", "joints_deg": [100, -50], "point": [0, 1.73]}}, "motion.end.point",
     ["not used", 'kind = "joints"', "not both"]),
    ({"motion.start": {"kind": "point", "joints_deg": [60, -120], "point": [1, 0]}}, "motion.start.joints_deg",
     ["not used", 'kind = "point"', "not both"]),
    ({"motion.end": {"joints_deg": [100, -50], "point": [0, 1.73]}}, "motion.end.point", ["not both"]),
    ({"motion.end": {"kind": "angles", "joints_deg": [100, -50], "point": [0, 1.73]}}, "motion.end.kind",
     ['"joints" or "point"']),
])
def test_endpoint_form_errors_name_the_field_and_what_is_allowed(values, field, words):
    with pytest.raises(ScenarioError) as e:
        BASE.with_values(values)
    assert e.value.field == field, str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_endpoint_kind_then_pose_in_one_call():
    s = BASE.with_values({"motion.end.kind": "point", "motion.end.point": [0, 1.73],
                          "motion.start.point": [1, 0], "motion.start.kind": "point"})
    assert s.end.kind == s.start.kind == "point" and s.start.joints_deg is None


def test_with_values_does_not_mutate_its_argument():
    k = [5000, 5000]
    table = {"kind": "joints", "joints_deg": [100, -50]}
    BASE.with_values({"arm.k": k, "arm.k[0]": 1, "motion.end": table,
                      "motion.end.joints_deg[0]": 90})
    assert k == [5000, 5000] and table["joints_deg"] == [100, -50]


def test_point_endpoint_uses_ik():
    s = BASE.with_values({"motion.start": {"kind": "point", "point": [1, 0]},
                          "motion.end": {"point": [0, 1.73], "elbow": "down"}})
    assert np.degrees(s.start_joints()) == pytest.approx((60, -120), abs=1e-9)
    assert np.degrees(s.end_joints()) == pytest.approx((120.12, -60.23), abs=0.01)


def test_replace_validates():
    assert BASE.replace(payload=5).payload == 5.0
    with pytest.raises(ScenarioError) as e:
        BASE.replace(payload=-1)
    assert e.value.field == "payload.mass"
    with pytest.raises(ScenarioError):
        BASE.replace(nonsense=1)


def test_error_message_format():
    with pytest.raises(ScenarioError) as e:
        BASE.with_values({"arm.k[1]": -5})
    err = e.value
    assert err.field == "arm.k[1]" and err.value == -5
    assert str(err).startswith("arm.k[1] = -5 is not allowed: stiffness must be")
    assert "1e9 N·m/rad" in str(err) and isinstance(err, ValueError)


# Each rule: (values for with_values, field named in the error, text in the message)
REJECTIONS = [
    ({"arm.k[0]": 0}, "arm.k[0]", "≥ 1 and"),
    ({"arm.k": [1e10, 1]}, "arm.k[0]", "1e9"),
    ({"arm.k": [5000]}, "arm.k", "2 numbers"),
    ({"arm.k": [1, 2, 3]}, "arm.k", "2 numbers"),
    ({"arm.k": 5000}, "arm.k", "2 numbers"),
    ({"arm.k": "5000,5000"}, "arm.k", "2 numbers"),
    ({"arm.k": [True, 1]}, "arm.k[0]", "number"),
    ({"arm.k": [float("nan"), 1]}, "arm.k[0]", "finite"),
    ({"arm.k": [float("inf"), 1]}, "arm.k[0]", "finite"),
    ({"arm.L[1]": 0}, "arm.L[1]", "≥ 0.01 and"),
    ({"arm.L[0]": 11}, "arm.L[0]", "≤ 10 m"),
    ({"arm.m[0]": -1}, "arm.m[0]", "kg"),
    ({"arm.I[1]": -0.1}, "arm.I[1]", "≥ 0"),
    ({"arm.Lc[1]": 1.5}, "arm.Lc[1]", "L2 = 1 m"),
    ({"arm.J[0]": 0}, "arm.J[0]", "≥ 0.0001 and"),
    ({"payload.mass": -0.1}, "payload.mass", "≥ 0"),
    ({"payload.mass": 1001}, "payload.mass", "1000 kg"),
    ({"payload.mass": True}, "payload.mass", "number"),
    ({"payload.mass": "3"}, "payload.mass", "number"),
    ({"payload.mass": None}, "payload.mass", "number"),
    ({"payload.mass": 10 ** 400}, "payload.mass", "finite"),
    ({"environment.g": -9.81}, "environment.g", "≥ 0"),
    ({"bounds.kind": "linear"}, "bounds.kind", '"constant" or "speed"'),
    ({"bounds.tau_s[0]": 0}, "bounds.tau_s[0]", "≥ 0.01 and"),
    ({"bounds.omega_s": [5.6, float("-inf")]}, "bounds.omega_s[1]", "finite"),
    ({"weights.W1": [1, 1, 1]}, "weights.W1", "4 numbers"),
    ({"weights.W2[3]": -1}, "weights.W2[3]", "≥ 0"),
    ({"weights.R[1]": 0}, "weights.R[1]", "≥ 1e-8 and"),
    ({"weights.Wp": -1}, "weights.Wp", "≥ 0"),
    ({"weights.Wv": float("nan")}, "weights.Wv", "finite"),
    ({"motion.tf": 0}, "motion.tf", "≥ 0.01 and"),
    ({"motion.ramp": 0.5}, "motion.ramp", "< tf/2 = 0.5 s"),
    ({"motion.ramp": -0.01}, "motion.ramp", "≥ 0"),
    ({"motion.tf": 0.08, "motion.ramp": 0.05}, "motion.ramp", "tf/2"),
    ({"motion.start.kind": "angles"}, "motion.start.kind", '"joints" or "point"'),
    ({"motion.start.joints_deg": [60]}, "motion.start.joints_deg", "2 joint angles"),
    ({"motion.start.joints_deg": [400, 0]}, "motion.start.joints_deg[0]", "360"),
    ({"motion.end.kind": "point"}, "motion.end.point", "missing"),
    ({"motion.end": {"kind": "point", "point": [3, 0]}}, "motion.end.point", "≤ r ≤"),
    ({"motion.end": {"kind": "point", "point": [1, 0], "elbow": "left"}},
     "motion.end.elbow", '"down" or "up"'),
    ({"motion.end": {"kind": "joints"}}, "motion.end.joints_deg", "missing"),
    ({"motion.end": {"kind": "joints", "joints_deg": [1, 2], "speed": 3}},
     "motion.end.speed", "not a known key"),
    ({"motion.end": 5}, "motion.end", "table"),
    ({"motion.end.joints_deg": [60, -120]}, "motion.end", "differ from the start"),
    ({"motion.end": {"kind": "point", "point": [1, 0]}}, "motion.end", "differ"),
    ({"solver.tol": 0}, "solver.tol", "1e-8"),
    ({"solver.tol": 0.5}, "solver.tol", "0.1"),
    ({"solver.bc_tol": 1}, "solver.bc_tol", "0.01"),
    ({"solver.max_nodes": 5}, "solver.max_nodes", "whole number ≥ 10"),
    ({"solver.nodes": 101.5}, "solver.nodes", "whole number"),
    ({"solver.nodes": True}, "solver.nodes", "whole number"),
    ({"solver.nodes": 500, "solver.max_nodes": 100}, "solver.nodes", "solver.max_nodes"),
    ({"search.step": 0}, "search.step", "≥ 0.001 and"),
    ({"search.accuracy": -1}, "search.accuracy", "≥ 0.0001 and"),
    ({"search.start": -1}, "search.start", "≥ 0"),
    ({"study.n": 1}, "study.n", "≥ 2"),
    ({"study.n": 65}, "study.n", "64"),
    ({"study.k_min": 2e5}, "study.k_min", "< study.k_max"),
    ({"study.payload": -2}, "study.payload", "≥ 0"),
    ({"meta.name": "../x"}, "meta.name", "a-z"),
    ({"meta.name": "Table1"}, "meta.name", "a-z"),
    ({"meta.name": ""}, "meta.name", "1 to 64"),
    ({"meta.name": 7}, "meta.name", "a-z"),
    ({"meta.title": "a\x00b"}, "meta.title", "control"),
    ({"meta.title": "x" * 201}, "meta.title", "200"),
    ({"meta.description": 3}, "meta.description", "text"),
    ({"arm.spring": 1}, "arm.spring", "not a known key"),
    ({"arm": {"k": [1, 1], "x": 2}}, "arm.x", "not a known key"),
    ({"gravity": 9.81}, "gravity", "not a known key"),
    ({"arm": [1, 2]}, "arm", "table"),
    ({"arm.k.x": 1}, "arm.k.x", "not a table"),
    ({"arm.k[2]": 1}, "arm.k[2]", "no element [2]"),
    ({"arm..k": 1}, "arm..k", "dotted"),
    ({3: 1}, "3", "dotted"),
]


@pytest.mark.parametrize("values, field, text", REJECTIONS,
                         ids=[str(r[1]) + "-" + str(i) for i, r in enumerate(REJECTIONS)])
def test_rejects_with_field_named(values, field, text):
    with pytest.raises(ScenarioError) as e:
        BASE.with_values(values)
    assert e.value.field == field
    assert str(e.value).startswith(field)
    assert text in str(e.value)


def test_from_toml_dict_rejects_unknown_table_and_non_tables():
    with pytest.raises(ScenarioError, match="extra is not a known key"):
        Scenario.from_toml_dict({"extra": {}})
    with pytest.raises(ScenarioError) as e:
        Scenario.from_toml_dict({"weights": 1})
    assert e.value.field == "weights"
    with pytest.raises(ScenarioError) as e:
        Scenario.from_toml_dict([1, 2])
    assert e.value.field == "file"


def test_direct_construction_names_toml_key():
    with pytest.raises(ScenarioError) as e:
        Scenario(tf=-1)
    assert e.value.field == "motion.tf"
    with pytest.raises(ScenarioError) as e:
        Scenario(start="somewhere")
    assert e.value.field == "motion.start"
    with pytest.raises(ScenarioError) as e:
        Endpoint("point", point=(0, 500))
    assert e.value.field == "endpoint.point[1]"


def test_unreachable_endpoint_on_construction():
    with pytest.raises(ScenarioError) as e:
        Scenario(end=Endpoint("point", point=(2.5, 0.0)))
    assert e.value.field == "motion.end.point" and "|L1 − L2| ≤ r ≤ L1 + L2" in str(e.value)


def test_same_angles_written_differently_still_same_pose():
    with pytest.raises(ScenarioError) as e:
        BASE.with_values({"motion.end": {"kind": "point", "point": [1.0, 0.0]}})
    assert e.value.field == "motion.end"
    # A full turn of joint 1 back to the same pose is a real motion, not the same angles.
    assert BASE.with_values({"motion.end.joints_deg": [-300, -120]}).end_joints()[0] == \
        pytest.approx(math.radians(-300))


def test_validate_name():
    assert validate_name("case41a_least-effort") == "case41a_least-effort"
    for bad in ["", "a" * 65, "-x", "a/b", "a\\b", "..", "a..b", "<b>", "a b", "\x00",
                "Caps", "é", None]:
        with pytest.raises(ScenarioError) as e:
            validate_name(bad)
        assert e.value.field == "meta.name"


def test_field_tables_cover_every_field():
    import dataclasses
    names = {f.name for f in dataclasses.fields(Scenario)}
    assert set(FIELD_KEYS) == names
    numeric = {k for k in FIELD_KEYS.values()} - {
        "meta.name", "meta.title", "meta.description", "bounds.kind",
        "motion.start", "motion.end"}
    assert numeric == set(FIELD_SPECS)


# ------------------------------------------------------------------ --set parsing
@pytest.mark.parametrize("text, expected", [
    ("arm.k=5000,5000", ("arm.k", [5000, 5000])),
    ("arm.k = 5000, 5000", ("arm.k", [5000, 5000])),
    ("arm.k=[5000, 6000.5]", ("arm.k", [5000, 6000.5])),
    ("payload.mass=3", ("payload.mass", 3)),
    ("payload.mass=2.5", ("payload.mass", 2.5)),
    ("arm.k[1]=1e4", ("arm.k[1]", 1e4)),
    ("bounds.kind=constant", ("bounds.kind", "constant")),
    ('bounds.kind="speed"', ("bounds.kind", "speed")),
    ("motion.end.point=0,1.73", ("motion.end.point", [0, 1.73])),
    ("meta.title=My run = fast", ("meta.title", "My run = fast")),
    ('motion.end={kind = "point", point = [0, 1.73]}',
     ("motion.end", {"kind": "point", "point": [0, 1.73]})),
    ("payload.mass=nan", ("payload.mass", None)),
])
def test_parse_set_option(text, expected):
    key, value = parse_set_option(text)
    assert key == expected[0]
    if expected[1] is None:
        assert math.isnan(value)
    else:
        assert value == expected[1]


def test_parsed_options_feed_with_values():
    s = BASE.with_values(parse_set_options(["arm.k=5000,5000", "bounds.kind=constant",
                                            "payload.mass=11.3"]))
    assert (s.k, s.bounds, s.payload) == ((5000.0, 5000.0), "constant", 11.3)
    with pytest.raises(ScenarioError) as e:
        BASE.with_values(parse_set_options(["payload.mass=nan"]))
    assert e.value.field == "payload.mass"


@pytest.mark.parametrize("text", ["arm.k", "=5", "arm.k=", "a b=1", "x=1\ny=2",
                                  "__import__('os').system('true')=1", 5])
def test_parse_set_option_rejects(text):
    with pytest.raises(ScenarioError):
        parse_set_option(text)


def test_parse_set_option_never_evaluates():
    key, value = parse_set_option("payload.mass=__import__('os').getcwd()")
    assert value == "__import__('os').getcwd()"
    with pytest.raises(ScenarioError):
        BASE.with_values({key: value})


# ------------------------------------------------------------------ property tests
_KEYS = st.sampled_from(sorted(FIELD_KEYS.values())) | st.sampled_from([
    "arm.k[0]", "arm.k[1]", "weights.W2[3]", "motion.end.point", "motion.end.kind",
    "motion.start.joints_deg", "motion.end.elbow", "arm", "motion", "meta",
    "motion.start.point", "motion.start.kind", "motion.end.point[0]", "motion.end.joints_deg[1]",
    "motion.start", "motion.end",
]) | st.text(max_size=12) | st.integers() | st.none()
_SCALARS = (st.none() | st.booleans() | st.integers() | st.floats()
            | st.text(max_size=8) | st.binary(max_size=4) | st.complex_numbers()
            | st.sampled_from(["constant", "speed", "joints", "point", "down", "up"]))
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.lists(inner, max_size=5) | st.tuples(inner, inner)
    | st.dictionaries(st.sampled_from(["kind", "point", "joints_deg", "elbow", "k", "x"])
                      | st.text(max_size=4), inner, max_size=4),
    max_leaves=10)


#: A field whose allowed range depends on another: setting it may be refused by naming the other.
_CONSTRAINS = {"arm.L": ("arm.Lc",), "motion.tf": ("motion.ramp",), "solver.max_nodes": ("solver.nodes",),
               "study.k_max": ("study.k_min",),
               # a new number of joints resizes the poses: cut, they may become equal
               "arm.n": ("motion.start", "motion.end")}


def _names(field, key) -> bool:
    """``field`` is ``key`` itself, one of its elements or sub-keys (``arm.k[1]``, ``motion.end.kind``),
    the whole of which ``key`` is a part (``arm.k`` for ``arm.k[1]``), or a field ``key`` constrains."""
    key = str(key)
    if field == key or field.startswith((f"{key}.", f"{key}[")) or key.startswith((f"{field}.", f"{field}[")):
        return True
    base = key.split("[")[0]
    return any(field == c or field.startswith(f"{c}[") for c in _CONSTRAINS.get(base, ()))


def _as_toml(value):
    return [_as_toml(v) for v in value] if isinstance(value, (list, tuple)) else value


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_KEYS, _VALUES, max_size=4))
def test_with_values_gives_scenario_or_scenario_error(values):
    """A refusal names one of the keys given (or the field it constrains) and says what is allowed;
    an accepted set of values is kept as given, round-trips through TOML and is idempotent."""
    try:
        s = BASE.with_values(values)
    except ScenarioError as e:
        assert isinstance(e.field, str) and any(_names(e.field, k) for k in values), (e.field, list(values))
        assert str(e).startswith(e.field) and e.allowed
    else:
        assert Scenario.from_toml_dict(s.to_toml_dict()) == s
        assert s.with_values(values) == s
        d = s.to_toml_dict()
        for key, value in values.items():
            whole = key in FIELD_KEYS.values() and not any(
                other != key and isinstance(other, str) and _names(other, key) for other in values)
            if whole and not isinstance(d[key.split(".")[0]][key.split(".")[1]], dict):
                assert d[key.split(".")[0]][key.split(".")[1]] == _as_toml(value), key


def _element(spec):
    """Numbers in and around a field's range, its limits and non-finite values."""
    span = max(spec.hi - spec.lo, 1.0)
    x = (st.floats(spec.lo - 0.1 * span, spec.hi + 0.1 * span, allow_nan=False)
         | st.sampled_from([spec.lo, spec.hi, math.nan, math.inf, -math.inf]))
    return x | st.integers(int(spec.lo) - 2, int(min(spec.hi, 1e6)) + 2) if spec.integer else x


def _field_value(key):
    spec = FIELD_SPECS[key]
    return st.lists(_element(spec), min_size=spec.size, max_size=spec.size) if spec.size else _element(spec)


def _allowed(spec, x) -> bool:
    return math.isfinite(x) and spec.contains(x) and (not spec.integer or float(x).is_integer())


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(FIELD_SPECS)).flatmap(lambda k: st.tuples(st.just(k), _field_value(k))))
def test_one_numeric_field_is_kept_or_refused_by_name(key_value):
    """One numeric field set to numbers in and around its range: a value outside the range is refused
    with a ScenarioError whose ``field`` is that key (or the element, ``arm.k[1]``); a value inside is
    kept exactly and round-trips, unless it breaks a rule across fields (``Lc ≤ L``, ``ramp < tf/2``,
    ``nodes ≤ max_nodes``, ``k_min < k_max``), when the error names this field or the one it constrains."""
    key, value = key_value
    spec = FIELD_SPECS[key]
    inside = all(_allowed(spec, x) for x in (value if spec.size else [value]))
    try:
        s = BASE.with_values({key: value})
    except ScenarioError as e:
        assert _names(e.field, key), (key, value, e.field)
        if not inside:
            assert e.field == key or e.field.startswith(f"{key}["), (key, value, e.field)
        assert str(e).startswith(e.field) and e.allowed
    else:
        assert inside, (key, value)
        table, leaf = key.split(".")
        assert s.to_toml_dict()[table][leaf] == _as_toml(value)
        assert Scenario.from_toml_dict(s.to_toml_dict()) == s


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(["meta", "arm", "motion", "weights", "x"])
                       | st.text(max_size=5), _VALUES, max_size=3))
def test_from_toml_dict_gives_scenario_or_scenario_error(d):
    """A refusal names a key of the tables given; an accepted file round-trips and every table it
    leaves out takes the defaults."""
    try:
        s = Scenario.from_toml_dict(d)
    except ScenarioError as e:
        assert any(e.field == str(k) or e.field.startswith((f"{k}.", f"{k}[")) for k in d), (e.field, list(d))
        assert str(e).startswith(e.field)
    else:
        full = s.to_toml_dict()
        assert Scenario.from_toml_dict(full) == s
        defaults = BASE.to_toml_dict()
        for table in defaults:
            if table not in d:
                assert full[table] == defaults[table], table


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=30) | st.builds(
    lambda k, v: f"{k}={v}",
    st.sampled_from(["payload.mass", " arm.k ", "arm.k[1]", "meta.title", "motion.end.point"]) | st.text(max_size=12),
    st.text(max_size=12)))
def test_parse_set_option_gives_pair_or_scenario_error(text):
    """A refusal names ``--set`` (or the key when the value is missing); an accepted option's key is
    the text before the first "=", stripped, and a text value is the raw text or the TOML string it spells."""
    try:
        key, value = parse_set_option(text)
    except ScenarioError as e:
        assert e.field == "--set" or ("=" in text and e.field == text.split("=", 1)[0].strip()), (text, e.field)
    else:
        left, raw = (part.strip() for part in text.split("=", 1))
        assert key == left and key and raw
        if isinstance(value, str) and value != raw:
            assert tomllib.loads(f"v = {raw}")["v"] == value


@pytest.mark.parametrize("n", [1, 3, 4])
def test_a_new_number_of_joints_resizes_the_lists_not_given(n):
    """``with_values({"arm.n": n})`` resizes every per-joint list as the editor does (:func:`resized`:
    cut, or the last joint repeated); a list given beside it is taken as given."""
    from flexjoint.model.scenario import resized
    base = Scenario()
    sc = base.with_values({"arm.n": n})
    assert sc == resized(base, n) and sc.n == n
    assert sc.k == (10000.0,) * n and len(sc.W2) == 2 * n and len(sc.start.joints_deg) == n
    assert sc.start.joints_deg == ((60.0, -120.0) + (-120.0,) * 2)[:n]
    given = base.with_values({"arm.n": n, "arm.k": [5000.0 + i for i in range(n)], "payload.mass": 3})
    assert given.k == tuple(5000.0 + i for i in range(n)) and given.L == (1.0,) * n and given.payload == 3
    with pytest.raises(ScenarioError) as e:
        base.with_values({"arm.n": n, "arm.k": [5000.0, 5000.0]})
    assert e.value.field == "arm.k" and f"a list of {n} numbers" in str(e.value)


#: The least value of each field whose range was only "> 0" (issue 29, point 5): 1e-300 was accepted
#: (``--set arm.k=1e-300`` ended after 25 s with "the integration produced NaN").
PHYSICAL_MINIMA = {"arm.L": 0.01, "arm.m": 0.01, "arm.J": 1e-4, "arm.k": 1.0, "bounds.tau_s": 0.01,
                   "bounds.omega_s": 0.01, "weights.R": 1e-8, "motion.tf": 0.01, "search.step": 1e-3,
                   "search.accuracy": 1e-4, "study.k_min": 1.0}


@pytest.mark.parametrize("key", list(PHYSICAL_MINIMA))
def test_every_field_has_a_physical_range_said_in_the_message(key):
    spec, least = FIELD_SPECS[key], PHYSICAL_MINIMA[key]
    tiny = [1e-300] * spec.size if spec.size else 1e-300
    with pytest.raises(ScenarioError) as e:
        BASE.with_values({key: tiny})
    assert e.value.field == (f"{key}[0]" if spec.size else key)
    assert f"≥ {least:g} and".replace("e-08", "e-8") in str(e.value), str(e.value)
    ok = [least] * spec.size if spec.size else least
    values = {key: ok, "arm.Lc": [0.0, 0.0]} if key == "arm.L" else {key: ok}
    if key == "motion.tf":
        values["motion.ramp"] = 0.0
    BASE.with_values(values)          # the least value itself is allowed


def test_a_scenario_error_survives_pickling_as_from_a_worker_process():
    """A ScenarioError raised in a worker reaches the caller as itself (it could not be unpickled:
    the process pool broke, 'stiffness --k 0.5' ended in BrokenProcessPool)."""
    import pickle
    with pytest.raises(ScenarioError) as e:
        BASE.with_values({"arm.k": [0.5, 0.5]})
    back = pickle.loads(pickle.dumps(e.value))
    assert type(back) is ScenarioError and str(back) == str(e.value)
    assert (back.field, back.allowed, back.params, back.template) == \
        (e.value.field, e.value.allowed, e.value.params, e.value.template)
