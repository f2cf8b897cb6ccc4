"""Maximum payload (flexjoint.studies.payload): the paper's search apart from the physics, the robust mode
against the direct transcription (flexjoint.solvers.direct, CasADi/IPOPT), the rigid limit, cancellation and
the infeasible case.

Reference figures (measured on this machine): case 4-2 robust 12.0397 kg (least effort) and
12.0370 kg (least vibration), direct 12.0403 kg (100 intervals), rigid arm 12.1422 kg; the paper
reports 11.3 / 11.1 kg.
"""
import threading

import numpy as np
import pytest

from flexjoint.status import ProgressEvent, Status, message
from flexjoint.studies.payload import PAPER_RESULTS, max_payload, paper_search, robust_max_payload

LIMIT = 7.37  # the stand-in arm's true maximum, kg
CASE_A, CASE_B = "case42a_max_payload_least_effort", "case42b_max_payload_least_vibration"


def _stand_in(limit=LIMIT):
    """Feasible iff mp ≤ limit; records every payload tried."""
    tried = []

    def feasible(mp):
        tried.append(mp)
        ok = mp <= limit
        return ok, {"status": Status.CONVERGED if ok else Status.STALLED, "code": 0 if ok else 1,
                    "message": "ok" if ok else "beyond the stand-in limit", "end_error": 0.0 if ok else 1.0,
                    "nodes": 7}

    return feasible, tried


# ----------------------------------------------------------------------------------------------
# the paper's Fig. 3 search with a stand-in feasibility function
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("accuracy", [0.01, 0.1])
def test_paper_search_converges_to_the_limit_from_below(accuracy):
    """Result in (limit − e, limit] and the limit bracketed to e by the history (the smallest failed
    payload is < result + e); converged payloads rise monotonically, the step never grows and halves
    after each failure; the stop reason names e and the last failure."""
    feasible, tried = _stand_in()
    steps = []
    best, status, detail, history = paper_search(feasible, 0.0, 1.0, accuracy, progress=steps.append)
    assert LIMIT - accuracy < best <= LIMIT
    assert status is Status.CONVERGED
    assert all(isinstance(e, ProgressEvent) and e.total is None for e in steps)
    assert [e.record for e in steps] == history and [e.done for e in steps] == list(range(1, len(history) + 1))
    assert [h.payload for h in history] == tried
    ok = [h.payload for h in history if h.converged]
    assert ok == sorted(ok) and ok[-1] == best
    sizes = [h.step for h in history]
    assert all(b <= a for a, b in zip(sizes, sizes[1:]))
    for h, nxt in zip(history, history[1:]):
        if not h.converged:
            assert nxt.step == h.step / 2
    assert all(h.converged == (h.payload <= LIMIT) for h in history)
    assert all((h.status, h.code) == ((Status.CONVERGED, 0) if h.converged else (Status.STALLED, 1)) for h in history)
    assert f"e = {accuracy:g} kg" in detail
    assert "last failure" in detail and "beyond the stand-in limit" in detail
    assert min(h.payload for h in history if not h.converged) - best <= accuracy


def test_paper_search_infeasible_at_the_start():
    feasible, _ = _stand_in(limit=-1.0)
    best, status, detail, history = paper_search(feasible, 0.0, 1.0, 0.01)
    assert best is None and len(history) == 1 and status is Status.INFEASIBLE
    assert not history[0].converged and history[0].status is Status.STALLED
    assert "even at the start payload 0 kg" in detail and "beyond the stand-in limit" in detail
    assert message(status, detail).startswith("infeasible: the solver did not converge even at the start payload 0 kg")


@pytest.mark.parametrize("as_event", [False, True])
def test_paper_search_cancel_after_two_steps_returns_partial_result(as_event):
    feasible, tried = _stand_in()
    seen = []
    event = threading.Event()

    def progress(step):
        seen.append(step)
        if len(seen) == 2:
            event.set()

    cancel = event if as_event else event.is_set
    best, status, detail, history = paper_search(feasible, 0.0, 1.0, 0.01, progress=progress, cancel=cancel)
    assert status is Status.CANCELLED and len(history) == 2 and len(tried) == 2
    assert [e.record for e in seen] == history
    assert best == 1.0 and "at 1.000 kg" in detail
    assert message(status, detail).startswith("stopped by the user: at 1.000 kg")


# ----------------------------------------------------------------------------------------------
# the physics: robust mode against the direct transcription, both weightings
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def direct_bound(preset):
    """Direct transcription (Hermite–Simpson, 100 intervals): the feasibility bound of case 4-2.
    The weights do not enter it, so one NLP serves both weightings."""
    r = max_payload(preset(CASE_A), method="direct", intervals=100)
    assert r.success, r.message
    return r.payload


@pytest.fixture(scope="module")
def robust(memoised):
    """``robust(name, fields=(), **kw)``: memoised robust_max_payload of a preset varied by
    ``Scenario.replace(**dict(fields))`` (shared by the tests below)."""
    return memoised(lambda sc, fields=(), **kw: robust_max_payload(sc.replace(**dict(fields)), **kw))


@pytest.mark.parametrize("name", [CASE_A, CASE_B])
def test_robust_maximum_agrees_with_the_direct_bound(robust, direct_bound, name):
    """Within 0.3 % of the direct method (measured 0.005 % for (a), 0.027 % for (b)), with a
    certified bracket [lower, upper] that is ≤ 0.1 % wide and a trajectory within the bounds."""
    r = robust(name)
    assert r.success and r.method == "robust" and r.status is Status.CONVERGED, r.message
    assert abs(r.payload - direct_bound) <= 3e-3 * direct_bound
    lo, hi = r.details["lower_bound"], r.details["upper_bound"]
    assert lo == r.payload <= hi <= lo * (1 + 1e-3)
    assert r.message.startswith("converged: the maximum lies in")
    assert r.solution is not None and r.solution.bound_margin >= -1e-6
    assert all(h.converged for h in r.history[-1:])
    # the paper's figure is a property of its solver, below the limit
    assert max(PAPER_RESULTS.values()) < r.payload


@pytest.mark.parametrize("name", [CASE_A, CASE_B])
def test_robust_answer_is_solved_to_the_full_tolerance(robust, name):
    """Only the steps that carry the continuation are solved to a looser tolerance: the step whose
    bracket ends the search meets robust mode's collocation tolerance (3e-2) on every interval."""
    r = robust(name)
    assert r.success, r.message
    assert 0 < r.solution.collocation_residual <= 3e-2
    assert r.history[-1].eps == r.details["eps"]


def test_a_loose_step_narrow_enough_is_solved_again_at_the_full_tolerance(preset):
    """rel_gap = 10 (a bracket ten times the payload is wide enough): the second step, solved loosely
    as it was not expected to end the search, is narrow enough, so the same ε is solved again at the
    full tolerance from its mesh, and that solve is the answer."""
    r = robust_max_payload(preset(CASE_A), rel_gap=10.0)
    assert r.success, r.message
    *_, loose, strict = r.history
    assert len(r.history) == 3 and loose.converged and strict.converged
    assert loose.eps == strict.eps == r.details["eps"]
    assert strict.nodes >= loose.nodes and r.payload == strict.payload
    assert r.solution.collocation_residual <= 3e-2


def test_refinement_rule_of_robust_mode():
    """Mesh refinement (flexjoint.solvers.collocation): scipy's rule, (100,), gives exactly
    ``modify_mesh``'s mesh; robust mode's (4, 30) gives 1, 2 and 3 evenly spaced nodes below 4 tol,
    from 4 tol and from 30 tol, and none at or below tol."""
    from scipy.integrate._bvp import modify_mesh

    from flexjoint.solvers.collocation import insert_nodes, nodes_to_insert
    from flexjoint.studies.payload import EXTRA_NODE_AT

    rng = np.random.default_rng(7)
    for _ in range(50):
        x = np.unique(rng.random(rng.integers(3, 40)))
        rms = 10 ** rng.uniform(-5, 0, x.size - 1)
        tol = 1e-3
        scipy_mesh = modify_mesh(x, np.flatnonzero((rms > tol) & (rms < 100 * tol)), np.flatnonzero(rms >= 100 * tol))
        assert np.array_equal(insert_nodes(x, nodes_to_insert(rms, tol)), scipy_mesh)
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    rms = np.array([1.0, 1.5, 4.0, 29.0, 30.0]) * 1e-2
    counts = nodes_to_insert(rms, 1e-2, EXTRA_NODE_AT)
    assert list(counts) == [0, 1, 2, 2, 3]
    np.testing.assert_allclose(insert_nodes(x, counts), [0, 1, 1.5, 2, 2 + 1 / 3, 2 + 2 / 3, 3, 3 + 1 / 3, 3 + 2 / 3,
                                                         4, 4.25, 4.5, 4.75, 5])


def test_robust_both_weightings_reach_the_same_limit(robust):
    """Feasibility does not depend on the weights: (a) and (b) agree to 0.1 % (measured 0.02 %)."""
    a, b = robust(CASE_A), robust(CASE_B)
    assert abs(a.payload - b.payload) <= 1e-3 * a.payload


def test_with_gravity_robust_agrees_with_the_direct_bound(preset):
    """In a vertical plane the rest states carry the payload's static spring deflection, so the
    boundary conditions move with the unknown payload (their payload derivative is in the BC
    Jacobian). Demo preset, 1 kg start: robust 6.4456 kg, direct 6.4467 kg (measured, −0.016 %)."""
    sc = preset("vertical_plane_demo")
    assert sc.g > 0
    r = robust_max_payload(sc)
    d = max_payload(sc, method="direct", intervals=100)
    assert r.success and d.success, (r.message, d.message)
    assert abs(r.payload - d.payload) <= 3e-3 * d.payload
    assert r.payload <= d.payload * (1 + 1e-4)  # robust: a lower bound (up to the NLP's tolerance)


def test_stiff_joint_maximum_is_within_half_a_percent_of_the_rigid_arm(robust):
    """k = 1e5 N·m/rad: flexible maximum within 0.5 % of the rigid arm's (measured 12.1380 vs
    12.1422 kg, −0.035 %)."""
    rigid = robust(CASE_A, model="rigid")
    flex = robust(CASE_A, fields=(("k", (1e5, 1e5)),))
    assert rigid.success and flex.success, (rigid.message, flex.message)
    assert flex.details["stiffness"] == (1e5, 1e5) and flex.solution.stiffness == (1e5, 1e5)
    assert abs(flex.payload - rigid.payload) <= 5e-3 * rigid.payload


@pytest.mark.slow
@pytest.mark.parametrize("method", ["paper", "robust", "direct"])
@pytest.mark.parametrize("bounds", ["constant", "speed"])
def test_infeasible_at_zero_payload(preset, bounds, method):
    """tf = 0.3 s: no admissible motion even without payload, with constant bounds and with the
    speed–torque line (the speed case used to answer "could not start" in robust mode). Every
    method says so plainly: status INFEASIBLE, payload 0, a message starting "infeasible: even with
    no payload (0 kg)" and naming the bound kind and tf. 5–15 s each."""
    sc = preset(CASE_A, tf=0.3, bounds=bounds)
    r = max_payload(sc, method=method, time_budget=120)
    assert not r.success and r.payload == 0.0 and r.status is Status.INFEASIBLE, r.message
    assert r.message.startswith("infeasible: even with no payload (0 kg) the torque bounds"), r.message
    assert "tf = 0.3 s" in r.message
    assert ("speed–torque line" if bounds == "speed" else "constant ±τs") in r.message


@pytest.mark.slow
def test_robust_speed_bounds_with_torque_limits_too_low_is_infeasible_at_zero(preset):
    """The other way to be infeasible: τs = 10 N·m with the speed–torque line at tf = 1 s."""
    r = max_payload(preset(CASE_A, tau_s=(10.0, 10.0), bounds="speed"), method="robust", time_budget=120)
    assert not r.success and r.payload == 0.0 and r.status is Status.INFEASIBLE, r.message
    assert r.message.startswith("infeasible: even with no payload (0 kg) the torque bounds"), r.message


class _FakeSolution:
    def __init__(self, payload, ok):
        self.success, self.payload = ok, payload
        self.status, self.code = (Status.CONVERGED, 0) if ok else (Status.STALLED, 2)
        self.message = message(self.status, "ok" if ok else "singular Jacobian (stand-in)")
        self.bc_residual, self.nodes = 0.0, 5


_VERDICTS = {"infeasible": Status.INFEASIBLE, "undecided": Status.STALLED, "feasible": Status.CONVERGED}


@pytest.fixture
def fake_physics(monkeypatch):
    """``fake_physics(limit, verdict)``: the paper method's solve converges iff mp ≤ limit; the
    direct feasibility check at 0 kg answers ``verdict``; returns the list of verdict calls.

    The guard against a search.step that needs too many trials (``_check_paper_steps``, tested in
    ``test_faults.py``) estimates the maximum with the robust search, which cannot run on the
    stand-in solutions: it is switched off here, so only the paper method's own logic is tested."""
    import flexjoint.studies.payload as payload

    def setup(limit, verdict):
        calls = []
        monkeypatch.setattr(payload, "_check_paper_steps", lambda *a, **k: None)
        monkeypatch.setattr(payload, "solve", lambda sc, **kw: _FakeSolution(sc.payload, sc.payload <= limit))
        monkeypatch.setattr(payload, "_zero_payload_verdict",
                            lambda *a, **k: calls.append(a) or (_VERDICTS[verdict], f"stand-in check: {verdict}"))
        return calls

    return setup


def test_paper_method_restarts_from_zero_when_the_start_payload_fails(preset, fake_physics):
    """A start above the limit says nothing about lighter payloads: the search restarts from 0 kg
    and the history numbers its steps on."""
    fake_physics(limit=2.5, verdict="feasible")
    r = max_payload(preset(CASE_A, search_start=5.0, search_step=1.0, search_accuracy=0.1), method="paper")
    assert r.success and r.status is Status.CONVERGED and 2.4 < r.payload <= 2.5
    assert r.message.startswith("converged: after a restart from 0 kg (the solver did not converge at the start "
                                "payload 5 kg), the step fell below e"), r.message
    assert [h.index for h in r.history] == list(range(len(r.history)))
    assert r.history[0].payload == 5.0 and r.history[1].payload == 0.0


@pytest.mark.parametrize("verdict", ["infeasible", "undecided", "feasible"])
def test_paper_method_at_zero_asks_the_independent_check(preset, fake_physics, verdict):
    """Not even 0 kg converges: INFEASIBLE ("infeasible: even with no payload (0 kg) …") unless the
    direct check finds a motion, when the search did not converge (STALLED) and the message says the
    paper's method cannot answer and names the methods that can."""
    calls = fake_physics(limit=-1.0, verdict=verdict)
    r = max_payload(preset(CASE_A, search_start=3.0), method="paper")
    assert not r.success and r.payload == 0.0 and len(calls) == 1
    if verdict == "feasible":
        assert r.status is Status.STALLED and r.message.startswith("did not converge: "), r.message
        assert "cannot answer" in r.message and "robust or direct" in r.message
    else:
        assert r.status is Status.INFEASIBLE, r.message
        assert r.message.startswith("infeasible: even with no payload (0 kg)") and "stand-in check" in r.message


@pytest.mark.parametrize("verdict, infeasible", [("infeasible", True), ("undecided", True), ("feasible", False)])
def test_robust_without_a_start_asks_the_independent_check(preset, monkeypatch, verdict, infeasible):
    """No least-effort start even with relaxed bounds: the direct check decides between
    INFEASIBLE (at 0 kg) and STALLED "could not start" (never a silent NaN without a reason)."""
    import flexjoint.studies.payload as payload

    monkeypatch.setattr(payload, "_start_guess", lambda *a, **k: None)
    monkeypatch.setattr(payload, "_zero_payload_verdict", lambda *a, **k: (_VERDICTS[verdict], "stand-in check"))
    r = robust_max_payload(preset(CASE_A))
    assert not r.success
    if infeasible:
        assert r.status is Status.INFEASIBLE and r.payload == 0.0, r.message
        assert r.message.startswith("infeasible: even with no payload (0 kg)"), r.message
    else:
        assert r.status is Status.STALLED, r.message
        assert r.message.startswith("did not converge: the robust search could not start"), r.message
        assert "direct method" in r.message


# ----------------------------------------------------------------------------------------------
# the paper's algorithm on the physics, and cancellation
# ----------------------------------------------------------------------------------------------
def test_paper_method_reports_its_honest_stopping_reason(preset, robust):
    """Case 4-2 (a) from 11 kg, step 1 kg, e = 0.5 kg, mesh cap 3000 (a short run, ~10 s): the search
    stops because the step fell below e after the BVP hit the mesh cap; its answer lies below the
    robust limit (it is where the solver stops, not where the arm does)."""
    sc = preset(CASE_A, search_start=11.0, search_step=1.0, search_accuracy=0.5)
    r = max_payload(sc, method="paper", max_nodes=3000)
    assert r.success and r.method == "paper"
    assert 11.0 <= r.payload <= robust(CASE_A).details["upper_bound"]
    assert r.status is Status.CONVERGED and r.message.startswith("converged: ")
    assert "e = 0.5 kg" in r.message and "mesh cap" in r.message
    failed = [h for h in r.history if not h.converged]
    assert failed and all(h.code == 1 and h.status is Status.STALLED for h in failed)
    assert r.solution is not None and r.solution.success and r.solution.payload == r.payload
    assert r.details["max_nodes"] == 3000


@pytest.mark.parametrize("method", ["paper", "robust"])
def test_cancel_after_two_steps_returns_partial_results(preset, method):
    seen = []
    r = max_payload(preset(CASE_A), method=method, progress=seen.append, cancel=lambda: len(seen) >= 2)
    assert r.status is Status.CANCELLED and not r.success and len(r.history) == 2
    assert [e.record for e in seen] == r.history and [e.done for e in seen] == [1, 2]
    assert r.message.startswith("stopped by the user"), r.message
    assert np.isfinite(r.payload)
    if method == "paper":
        assert r.payload == 1.0   # start 0 kg, step 1 kg: two converged trials


def test_unknown_method_is_a_value_error(preset):
    with pytest.raises(ValueError, match="method"):
        max_payload(preset(CASE_A), method="guess")


def test_the_paper_search_keeps_to_its_time_budget_from_the_call(preset, monkeypatch):
    """``--time-budget 2`` on case 4-2's paper search "ran out after 3.7 s": the step guard's robust
    estimate ran first, outside the budget, and the trials then had the whole budget again.  Now the
    estimate gets at most a quarter, and no solve is given more than what is left of the call's 2 s."""
    import time

    import flexjoint.studies.payload as payload
    real_solve, real_robust = payload.solve, payload.robust_max_payload
    solves, estimates = [], []

    def solve(sc, **kw):
        solves.append((time.perf_counter(), kw.get("time_budget")))
        return real_solve(sc, **kw)

    def robust(sc, **kw):
        estimates.append(kw.get("time_budget"))
        return real_robust(sc, **kw)

    monkeypatch.setattr(payload, "solve", solve)
    monkeypatch.setattr(payload, "robust_max_payload", robust)
    t_call = time.perf_counter()
    r = max_payload(preset(CASE_A), method="paper", time_budget=2.0)
    assert r.status is Status.BUDGET, r.message
    assert estimates and all(b <= 0.5 for b in estimates), estimates
    assert solves
    for at, budget in solves:
        assert (at - t_call) + budget <= 2.0 + 0.02, (at - t_call, budget)


@pytest.mark.parametrize("limit, start, step, accuracy", [(11.3, 0.0, 1.0, 0.01), (7.37, 0.0, 1.0, 0.1),
                                                          (3.7, 0.5, 0.25, 0.001)])
def test_paper_progress_grows_with_the_trials_done(limit, start, step, accuracy):
    """Issue 26, point 6: the share of the paper's search done, from its progress events, follows
    the trials done against the trials it takes (case 4-2 at 11.3 kg: 20 trials, of which 13
    climb); while it climbs the trials left are at least the failing one and the halvings after."""
    from flexjoint.studies.payload import paper_progress
    feasible, _ = _stand_in(limit)
    records, seen = [], []

    def progress(event):        # as the app's page reads them: every step so far
        records.append(event.record)
        seen.append(paper_progress(records, accuracy))

    _, status, _, history = paper_search(feasible, start, step, accuracy, progress=progress)
    assert status is Status.CONVERGED
    total = len(history)
    fractions = [p.fraction for p in seen]
    assert [p.done for p in seen] == list(range(1, total + 1))
    assert all(b >= a for a, b in zip(fractions, fractions[1:])), fractions      # never goes back
    assert fractions[-1] == 1.0 and seen[-1].phase == "finished"
    # roughly the trials done against the trials the search took
    assert max(abs(f - (i + 1) / total) for i, f in enumerate(fractions)) < 0.25, fractions
    climb = next(i for i, h in enumerate(history) if not h.converged)
    assert all(p.phase == "climbing" and p.expected <= total for p in seen[:climb])
    assert all(p.phase in ("bracketing", "finished") and p.expected == total for p in seen[climb:])
    if (limit, accuracy) == (11.3, 0.01):
        assert total == 20 and seen[8].expected == 17 and 0.5 < fractions[8] < 0.55   # trial 9: 9 of at least 17


def test_paper_progress_of_a_restart_from_zero():
    """A failed start above 0 kg: the method starts again from 0 kg; its trials follow on."""
    from flexjoint.studies.payload import paper_progress
    feasible, _ = _stand_in(2.5)
    _, _, _, failed = paper_search(feasible, 5.0, 1.0, 0.1)
    _, _, _, again = paper_search(feasible, 0.0, 1.0, 0.1)
    p = paper_progress(failed, 0.1)
    assert p.phase == "restarting" and p.done == 1 and 0 < p.fraction < 0.5
    done = paper_progress([*failed, *again], 0.1)
    assert done.phase == "finished" and done.fraction == 1.0 and done.expected == 1 + len(again)
    assert paper_progress([*failed, *again[:2]], 0.1).phase == "climbing"
