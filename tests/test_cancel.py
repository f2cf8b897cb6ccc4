"""Stop inside the running step (issue 13, point 7): ``cancel`` reaches the solvers' inner loops.

Every test uses a cancel that flips to True after it has been asked N times, with the probe's rate
limit set to 0 (``CANCEL_INTERVAL``), so that "asked N times" means "N right-hand-side evaluations
(or IPOPT iterations) into the step".  Before this change a solve, an NLP and a running study point
never asked, so each of these ran to its end.  No test measures time.
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from flexjoint import status as status_module
from flexjoint.solvers.solve import CODE_STATUS, solve, solve_rigid
from flexjoint.status import CancelProbe, Status, cancelled
from flexjoint.studies.payload import max_payload
from flexjoint.studies.stiffness import stiffness_study
from flexjoint.studies.sweep import PointCache, run_tasks, sweep

CASE_41B = "case41b_least_vibration"
CASE_42A = "case42a_max_payload_least_effort"


class After:
    """A cancel that says stop from its ``n + 1``-th question on; ``asked`` counts the questions."""

    def __init__(self, n: int):
        self.n, self.asked = n, 0

    def __call__(self) -> bool:
        self.asked += 1
        return self.asked > self.n


class Count:
    """A cancel that never says stop and counts how often it was asked."""

    def __init__(self):
        self.asked = 0

    def __call__(self) -> bool:
        self.asked += 1
        return False


@pytest.fixture
def every_evaluation(monkeypatch):
    """Probes ask on every call (no rate limit)."""
    monkeypatch.setattr(status_module, "CANCEL_INTERVAL", 0.0)


# ------------------------------------------------------------------------------- the probe
def test_the_probe_asks_at_most_once_per_interval(monkeypatch):
    clock = {"t": 100.0}
    monkeypatch.setattr(status_module.time, "perf_counter", lambda: clock["t"])
    ask = Count()
    probe = CancelProbe(ask, interval=0.05)
    assert probe() is False and ask.asked == 1        # the first call asks at once
    for _ in range(1000):
        probe()
    assert ask.asked == 1                              # no time passed: no more questions
    clock["t"] += 0.051
    probe()
    assert ask.asked == 2
    assert probe.now() is False and ask.asked == 3     # between steps: asked whatever the limit
    assert cancelled(probe) is False and ask.asked == 4


def test_the_probe_says_stop_for_good_and_is_shared():
    event = threading.Event()
    probe = CancelProbe(event)
    assert not probe() and CancelProbe(probe) is probe and not CancelProbe(None)()
    event.set()
    assert probe.now() and probe()
    event.clear()
    assert probe() and cancelled(probe)                # once stopped, stopped


def test_code_7_is_the_cancelled_code():
    assert CODE_STATUS[7] is Status.CANCELLED


# ------------------------------------------------------------------------------ single solves
def test_a_cancel_stops_a_single_solve_inside_the_collocation_loop(preset, every_evaluation):
    stop = After(5)
    s = solve(preset(CASE_41B), modified_law=False, cancel=stop)
    assert s.status is Status.CANCELLED and s.code == 7 and not s.success
    assert s.message == "stopped by the user: the solve was stopped before it converged"
    assert stop.asked == 6                             # it stopped at the first question that said so
    rigid = After(3)
    r = solve_rigid(preset(CASE_41B), cancel=rigid)
    assert r.status is Status.CANCELLED and r.code == 7 and rigid.asked == 4


def test_a_never_set_cancel_changes_nothing(preset):
    plain = solve(preset(CASE_41B))
    asked = Count()
    with_cancel = solve(preset(CASE_41B), cancel=asked)
    assert asked.asked >= 1
    assert with_cancel.status is plain.status and with_cancel.ramp_passes_done == plain.ramp_passes_done
    assert np.array_equal(with_cancel.x, plain.x) and np.array_equal(with_cancel.u, plain.u)
    assert with_cancel.cost == plain.cost


def test_a_cancel_stops_the_eq24_passes(preset, every_evaluation):
    sc = preset(CASE_41B)
    first = Count()
    assert solve(sc, modified_law=False, cancel=first).success
    # the same first pass, then a stop a few evaluations into the first re-solve with the ramps
    stop = After(first.asked + 3)
    s = solve(sc, cancel=stop)
    assert s.status is Status.CANCELLED and s.code == 7
    assert s.ramp_passes_done == 1 and s.first_pass.success


# ----------------------------------------------------------------------------------- searches
@pytest.mark.parametrize("method", ["robust", "paper"])
def test_a_cancel_stops_a_search_inside_its_step(preset, method, every_evaluation):
    stop = After(40)
    r = max_payload(preset(CASE_42A), method=method, cancel=stop)
    assert r.status is Status.CANCELLED and not r.success, r.message
    assert r.message.startswith("stopped by the user")
    if r.history:  # the step that was running when the stop came is recorded as stopped
        assert r.history[-1].status is Status.CANCELLED


def test_a_cancelled_paper_trial_is_not_a_failure(preset, every_evaluation):
    """A trial stopped halfway says nothing about its payload: the search ends CANCELLED at once,
    with the best payload so far, and the stopped trial is recorded as stopped (not as a failure)."""
    sc = preset(CASE_42A).replace(search_step=4.0, search_accuracy=1.0)
    whole = Count()
    done = max_payload(sc, method="paper", cancel=whole)
    assert done.status is Status.CONVERGED, done.message
    r = max_payload(sc, method="paper", cancel=After(whole.asked // 2))
    assert r.status is Status.CANCELLED, r.message
    assert r.history[-1].status is Status.CANCELLED and len(r.history) <= len(done.history)
    assert all(h.status is not Status.CANCELLED for h in r.history[:-1])
    converged = [h.payload for h in r.history if h.converged]
    assert r.payload == (max(converged) if converged else 0.0)


def test_a_cancel_stops_a_running_stiffness_point(preset, every_evaluation):
    stop = After(30)
    with ThreadPoolExecutor(max_workers=1) as one:
        s = stiffness_study(preset("stiffness_study"), [3000.0], executor=one, cancel=stop)
    assert s.status is Status.CANCELLED, s.message
    # whatever finished was stopped inside its search: no point is an answer
    assert not any(p.success for p in s.points)


def test_a_cancel_stops_a_running_sweep_point_and_it_is_not_cached(preset, every_evaluation):
    cache = PointCache()
    stop = After(30)
    with ThreadPoolExecutor(max_workers=1) as one:
        r = sweep(preset(CASE_41B), "payload.mass", [1.0, 2.0], metric="cost", executor=one, cache=cache,
                  cancel=stop)
    assert r.status is Status.CANCELLED, r.message
    assert len(cache) == 0


def test_run_tasks_returns_on_cancel_while_a_task_still_runs():
    release, started = threading.Event(), threading.Event()
    stop = threading.Event()

    def task():
        started.set()
        release.wait(60)
        return "late"

    seen = []
    with ThreadPoolExecutor(max_workers=1) as one:
        def press():
            started.wait(60)
            stop.set()
        threading.Thread(target=press, daemon=True).start()
        result = run_tasks(one, {"a": (task, ())}, lambda k, v, e: seen.append(v), cancel=stop)
        still_running = not release.is_set()
        release.set()
    assert result is Status.CANCELLED and still_running and seen == []


# --------------------------------------------------------------------------------- direct method
def test_a_cancel_stops_ipopt_between_iterations(preset, every_evaluation):
    from flexjoint.solvers.direct import optimal_direct
    stop = After(2)
    r = optimal_direct(preset(CASE_41B).replace(ramp=0.0), intervals=60, cancel=stop)
    assert r.status is Status.CANCELLED and r.solver_status == "User_Requested_Stop", r.message
    assert r.message.startswith("stopped by the user: IPOPT was stopped after")
    # the same cached NLP solves to the end afterwards: the stop belonged to that call only
    again = optimal_direct(preset(CASE_41B).replace(ramp=0.0), intervals=60)
    assert again.status is Status.CONVERGED


def test_a_cancel_stops_the_direct_maximum_payload(preset, every_evaluation):
    r = max_payload(preset(CASE_42A), method="direct", cancel=After(3))
    assert r.status is Status.CANCELLED and np.isnan(r.payload), r.message


def test_a_cancel_stops_the_explanation_search(preset, every_evaluation):
    from flexjoint.studies.explain import explain_failure
    e = explain_failure(preset(CASE_42A).replace(payload=20.0), cancel=After(20))
    assert e.status is Status.CANCELLED


def test_a_cancel_stops_a_live_solve_without_a_cold_retry(preset, every_evaluation):
    from flexjoint.solvers.live import LiveSolver
    live = LiveSolver()
    sc = preset(CASE_41B)
    assert live.solve(sc).solution.success
    stop = After(3)
    r = live.solve(sc.replace(payload=2.2), cancel=stop)
    assert r.solution.status is Status.CANCELLED and stop.asked == 4  # one question past the stop: no retry
    assert live.cached(sc.replace(payload=2.2)) is None


def test_a_cancel_stops_the_independent_zero_payload_check(preset, every_evaluation):
    """The direct feasibility check at 0 kg (what a search asks when it cannot start) stops too."""
    from flexjoint.studies.payload import _zero_payload_verdict
    assert _zero_payload_verdict(preset(CASE_42A), "flexible", cancel=After(2)) == (Status.CANCELLED, "")
