"""Live re-solves (flexjoint.solvers.live): families, nearest neighbours, warm starts, the cache."""
import math

import numpy as np
import pytest

from flexjoint.model.scenario import with_weighting
from flexjoint.solvers.live import LiveSolver, distance, family_key
from flexjoint.solvers.solve import solve


def test_family_ignores_only_the_live_keys(preset):
    sc = preset("case41b_least_vibration")
    same = sc.replace(payload=3.0, k=(8000.0, 6000.0), tf=1.2, title="another title")
    assert family_key(same) == family_key(sc) == family_key(with_weighting(sc, "least effort"))
    for other in (sc.replace(ramp=0.04), sc.replace(tau_s=(90.0, 90.0)), sc.replace(bounds="constant")):
        assert family_key(other) != family_key(sc)


def test_distance_orders_neighbours(preset):
    sc = preset("table1_base")
    assert distance(sc, sc) == 0.0
    near, far = sc.replace(payload=2.5), sc.replace(payload=6.0)
    assert 0 < distance(sc, near) < distance(sc, far)
    assert distance(sc, sc.replace(k=(5000.0, 10000.0))) == pytest.approx(math.log(2))
    assert distance(sc, with_weighting(sc, "least vibration")) == pytest.approx(1.0)


def test_live_solves_match_cold_solves_and_are_remembered(preset):
    sc = preset("case41b_least_vibration")
    live = LiveSolver(capacity=3)
    first = live.solve(sc)
    assert first.solution.success and not first.warm and len(live) == 1
    nsc = sc.replace(payload=2.4)
    warm = live.solve(nsc)
    assert warm.warm and warm.neighbour == sc and warm.distance == pytest.approx(0.4 / 2.4)
    cold = solve(nsc)
    assert warm.solution.success and cold.success
    # the same optimum (to the solver's tolerance), whichever start
    assert np.allclose(warm.solution.peak_deflection, cold.peak_deflection, rtol=1e-3)
    assert abs(warm.solution.cost["total"] - cold.cost["total"]) <= 1e-3 * cold.cost["total"]
    assert warm.solution.ramp_jump <= 1e-3 * min(nsc.tau_s)
    again = live.solve(nsc)
    assert again.solution is warm.solution and again.distance == 0.0      # the cache
    assert live.expected_time(sc.replace(payload=2.3)) is not None
    for m in (2.6, 2.8):
        live.solve(sc.replace(payload=m))
    assert len(live) == 3 and live.cached(sc) is None                   # least recently used dropped


def test_another_family_is_solved_cold(preset):
    live = LiveSolver()
    live.solve(preset("table1_base"))
    other = preset("table1_base").replace(bounds="constant")
    assert live.nearest(other) is None and live.expected_time(other) is None
    r = live.solve(other)
    assert r.solution.success and not r.warm


def test_a_failed_solve_is_not_remembered(preset):
    live = LiveSolver()
    r = live.solve(preset("table1_base").replace(payload=15.0))
    assert not r.solution.success and len(live) == 0


def test_expected_time_is_the_solving_threads_processor_time(preset, monkeypatch):
    """What a neighbour's solve cost its own thread, not the wall time that other threads of the
    process (the server's background derivation) took from it: that sent the next quick solve of
    a loaded server to a worker."""
    import flexjoint.solvers.live as live
    sc = preset("table1_base")
    solver = LiveSolver()
    clock = iter([10.0, 10.04])                          # the thread's processor time at start and end
    monkeypatch.setattr(live.time, "thread_time", lambda: next(clock))
    r = solver.solve(sc)
    assert r.solution.success
    assert solver.expected_time(sc.replace(payload=2.1)) == pytest.approx(0.04)
    # a solution solved elsewhere (a worker) and remembered here: its own wall time
    other = solve(sc.replace(tf=1.3))
    fresh = LiveSolver()
    fresh.remember(other.scenario, other)
    assert fresh.expected_time(sc.replace(tf=1.31)) == pytest.approx(other.wall_time)
    fresh.remember(other.scenario, other, cost=0.5)
    assert fresh.expected_time(sc.replace(tf=1.31)) == 0.5


def test_solving_ahead_fills_the_memory_once_and_in_the_background(preset):
    sc = preset("table1_base")
    solver = LiveSolver()
    solver.solve(sc)
    ahead = [sc.replace(payload=2.1), sc.replace(payload=1.9)]
    assert solver.prefetch(ahead) == 2
    assert solver.idle(timeout=120)
    for a in ahead:
        hit = solver.cached(a)
        assert hit is not None and hit.success and hit.payload == a.payload
    assert solver.solved_ahead(ahead[0]) and not solver.solved_ahead(ahead[0])   # said once
    assert not solver.solved_ahead(sc)                                            # asked for
    assert solver.prefetch(ahead) == 0                                            # known: none queued


def test_a_solve_of_a_scenario_being_solved_ahead_waits_for_it(preset, monkeypatch):
    import threading
    import time

    import flexjoint.solvers.live as live
    sc = preset("table1_base")
    solver = LiveSolver()
    solver.solve(sc)
    started, calls, real = threading.Event(), [], live.solve

    def slow(scenario, **kw):
        calls.append(scenario.payload)
        started.set()
        time.sleep(0.3)
        return real(scenario, **kw)
    monkeypatch.setattr(live, "solve", slow)
    nxt = sc.replace(payload=2.1)
    solver.prefetch([nxt])
    assert started.wait(60)
    r = solver.solve(nxt)
    assert r.solution.success and calls == [2.1]          # solved once, by the thread ahead
    assert solver.solved_ahead(nxt)
    # a newer ask drops the ones not started yet
    assert solver.idle(timeout=60)
    solver.prefetch([sc.replace(payload=3.0), sc.replace(payload=3.1)])
    solver.prefetch([sc.replace(payload=1.5)])
    assert solver.idle(timeout=120)
    assert solver.cached(sc.replace(payload=3.1)) is None and solver.cached(sc.replace(payload=1.5)) is not None


def test_solving_ahead_waits_its_delay(preset):
    import time
    sc = preset("table1_base")
    solver = LiveSolver()
    solver.solve(sc)
    nxt = sc.replace(payload=2.1)
    solver.prefetch([nxt], delay=30.0)
    time.sleep(0.3)
    assert solver.cached(nxt) is None                 # not started within its delay
    solver.prefetch([nxt], delay=0.0)                 # a newer ask, at once
    assert solver.idle(timeout=120) and solver.cached(nxt) is not None
