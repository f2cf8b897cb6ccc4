"""Sweeps and the workspace map (flexjoint.studies.sweep, .workspace): bad input refused before anything
runs, grids, the per-point cache (memory and disk), and small real sweeps on a thread pool."""
from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from flexjoint.model.errors import ScenarioError
from flexjoint.status import ProgressEvent, Status
from flexjoint.studies.sweep import (MAX_POINTS, PointCache, SweepPoint, check_key, grid_values, plan_sweep,
                                     sweep)
from flexjoint.studies.workspace import map_grid, workspace_map

CASE = "case42a_max_payload_least_effort"


# ------------------------------------------------------------------------------- grids and keys
def test_grid_values_lists_ranges_and_log():
    np.testing.assert_allclose(grid_values("0.8,1.0,1.2"), [0.8, 1.0, 1.2])
    np.testing.assert_allclose(grid_values("1:2:3"), [1.0, 1.5, 2.0])
    np.testing.assert_allclose(grid_values("10:1000:3", log=True), [10.0, 100.0, 1000.0])
    np.testing.assert_allclose(grid_values([3, 1, 3]), [3.0, 1.0])  # repeats dropped, order kept


@pytest.mark.parametrize("text, words", [
    ("", "empty"), ("  ", "empty"), ([], "empty"), ("a,b", "not a number"), ("1,,2", "empty item"),
    ("1:2", "START:STOP:N"), ("1:2:0", "whole number ≥ 1"), ("1:2:2.5", "whole number"),
    ("1:2:20000", "at most 10,000"), ("0:10:3", None), ("nan,1", "finite"), ("1,inf", "finite"),
])
def test_bad_grids_get_a_clear_message(text, words):
    if words is None:  # 0:10:3 is fine linearly, not with log spacing
        with pytest.raises(ValueError, match="log spacing"):
            grid_values(text, log=True)
        return
    with pytest.raises(ValueError, match=words):
        grid_values(text)


def test_keys_checked(preset):
    sc = preset(CASE)
    for ok in ("motion.tf", "arm.k", "arm.k[1]", "bounds.tau_s", "payload.mass", "weights.W1[2]"):
        assert check_key(sc, ok) == ok
    with pytest.raises(ScenarioError, match="not a known key"):
        check_key(sc, "arm.stiffness")
    with pytest.raises(ScenarioError, match="not a numeric key"):
        check_key(sc, "bounds.kind")
    with pytest.raises(ScenarioError, match="not a numeric key"):
        check_key(sc, "motion.end")
    with pytest.raises(ScenarioError, match=r"holds 4 numbers .*weights.W1\[0\]"):
        check_key(sc, "weights.W1")
    with pytest.raises(ScenarioError, match=r"holds 2 numbers"):
        check_key(sc, "motion.end.point")
    with pytest.raises(ScenarioError, match=r"arm.k\[2\] does not exist: arm.k has 2 elements"):
        check_key(sc, "arm.k[2]")
    with pytest.raises(ScenarioError, match="one number, not a list"):
        check_key(sc, "motion.tf[0]")


def test_value_outside_range_has_the_set_message(preset):
    """The message of a bad sweep value is the one --set gives for the same value."""
    sc = preset(CASE)
    with pytest.raises(ScenarioError) as swept:
        plan_sweep(sc, "motion.tf", "1,-1")
    with pytest.raises(ScenarioError) as direct:
        sc.with_values({"motion.tf": -1.0})
    assert str(swept.value) == str(direct.value) and "motion.tf" in str(swept.value)
    with pytest.raises(ScenarioError) as swept:
        plan_sweep(sc, "arm.k", "5000,-5")
    with pytest.raises(ScenarioError) as direct:
        sc.with_values({"arm.k": [-5.0, -5.0]})
    assert str(swept.value) == str(direct.value)


def test_grid_cap_and_same_key_twice(preset):
    sc = preset(CASE)
    with pytest.raises(ValueError, match="at most 10,000"):
        plan_sweep(sc, "motion.tf", "0.5:2:200", "arm.k", "1000:9000:51")
    with pytest.raises(ValueError, match="same key"):
        plan_sweep(sc, "arm.k", "1,2", "arm.k", "3,4")
    with pytest.raises(ValueError, match="--values2 is missing"):
        plan_sweep(sc, "arm.k", "1,2", "motion.tf")
    assert MAX_POINTS == 10_000


def test_bad_input_computes_nothing(preset):
    """A bad value anywhere in the grid raises before the executor sees a single point."""
    class Refusing(ThreadPoolExecutor):
        def submit(self, *a, **k):
            raise AssertionError("nothing may run")

    with Refusing(1) as ex, pytest.raises(ScenarioError):
        sweep(preset(CASE), "motion.tf", "0.9,1.0,-3", executor=ex)


def test_map_grid_refuses_bad_sizes(preset):
    for bad in (1, 0, 101, 2.5, True, "15"):
        with pytest.raises(ValueError, match="--grid"):
            map_grid(preset(CASE), bad)


# ------------------------------------------------------------------------------------- cache
def test_disk_cache_round_trip_and_atomic(tmp_path, preset):
    sc = preset(CASE)
    cache = PointCache(tmp_path)
    key = PointCache.key("max-payload", sc)
    assert key != PointCache.key("fixed-payload", sc)
    assert key == PointCache.key("max-payload", sc.replace(title="another title"))  # [meta] changes nothing
    rec = {"status": Status.CONVERGED, "message": "converged: x", "max_payload": 12.0, "payload_lower": 12.0,
           "payload_upper": 12.01, "direct_max_payload": math.nan, "cost": math.nan, "peak_deflection": math.nan,
           "vibration_rms": math.nan, "peak_torque": math.nan, "wall_time": 0.3, "warm": False}
    cache.put(key, rec)
    files = list(tmp_path.rglob("*.json"))
    assert len(files) == 1 and not list(tmp_path.rglob(".tmp-*"))
    again = PointCache(tmp_path).get(key)  # a new process's view: from disk
    assert again["max_payload"] == 12.0 and Status(again["status"]) is Status.CONVERGED
    files[0].write_text("{broken")  # a damaged file is a miss, never an error
    assert PointCache(tmp_path).get(key) is None
    cache.put(PointCache.key("x", sc), {**rec, "status": Status.BUDGET})  # stopped points are not kept
    assert PointCache(tmp_path).get(PointCache.key("x", sc)) is None
    json.loads(json.dumps(rec, default=str))


# ------------------------------------------------------------------------------ real sweeps
@pytest.mark.slow
def test_sweep_extended_computes_only_new_points(preset, tmp_path):
    sc = preset(CASE)
    cache = PointCache(tmp_path)
    events = []
    with ThreadPoolExecutor(2) as ex:
        first = sweep(sc, "motion.tf", "0.95,1.05", executor=ex, cache=cache, progress=events.append)
        assert first.status is Status.CONVERGED, first.message
        assert [e.done for e in events] == [1, 2] and all(isinstance(e, ProgressEvent) for e in events)
        assert first.details["computed"] == 2
        more = sweep(sc, "motion.tf", "0.95,1.0,1.05", executor=ex, cache=PointCache(tmp_path))
    assert more.details == {**more.details, "computed": 1, "cached": 2}
    assert first.grid()[0] == more.grid()[0] and first.grid()[1] == more.grid()[2]
    table = more.table()
    assert table["motion.tf"] == [0.95, 1.0, 1.05]
    assert any("max" in c and "payload" in c for c in table)
    assert table["cached"] == [True, False, True]
    # a longer motion time carries more
    assert np.all(np.diff(more.grid()) > 0)
    # tf = 1 s is case 4-2: the robust maximum within its bracket of the paper-case value 12.04 kg
    assert more.grid()[1] == pytest.approx(12.04, rel=2e-3)


@pytest.mark.slow
def test_2d_fixed_payload_sweep(preset):
    sc = preset(CASE)
    with ThreadPoolExecutor(2) as ex:
        r = sweep(sc, "arm.k", "2000,8000", "motion.tf", "0.9,1.1", metric="peak-deflection", executor=ex,
                  cache=PointCache())
    assert r.status is Status.CONVERGED and r.shape == (2, 2), r.message
    g = r.grid()
    assert np.all(g[0] > g[1])  # softer joints deflect more
    assert np.all(np.isfinite(r.grid("cost"))) and np.all(np.isfinite(r.grid("peak_torque")))


@pytest.mark.slow
def test_map_marks_unreachable_points(preset):
    sc = preset(CASE)
    with ThreadPoolExecutor(2) as ex:
        m = workspace_map(sc, 3, executor=ex, cache=PointCache())
    by_xy = {p.values: p for p in m.points}
    assert len(m.points) == 9
    corner = by_xy[(-2.0, -2.0)]
    assert not corner.reachable and corner.state == "unreachable" and corner.status is Status.INFEASIBLE
    assert corner.message.startswith("unreachable")
    assert sum(not p.reachable for p in m.points) == 4  # the four corners lie outside r ≤ 2 m
    assert "unreachable" in m.table()["status"] and m.details["elbow"] == "down"


def test_sweep_point_rebuilds_from_plain_data():
    p = SweepPoint(index=[1, 2], values=[0.5, 1.0], status="converged", message="converged")
    assert p.status is Status.CONVERGED and p.index == (1, 2) and p.values == (0.5, 1.0)
