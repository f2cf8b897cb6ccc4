"""The workspace load-capacity map: the maximum payload from the fixed start pose to every end point of a grid.

The grid covers the square ``[−(L1 + L2), L1 + L2]²`` around the shoulder with ``grid × grid`` points.
At each end point ``(x, y)`` the arm's end pose is found by inverse kinematics on the chosen elbow branch
(``motion.end = {kind = "point", point = [x, y], elbow = …}``) and the maximum payload in ``tf`` is
searched (robust mode, warm-started from the neighbouring grid point: :mod:`flexjoint.studies.sweep`).
Points outside the reachable annulus ``|L1 − L2| ≤ r ≤ L1 + L2`` are marked unreachable (status
INFEASIBLE, ``reachable = False``), not failed; nothing is computed there.  The start pose, the motion
time, the bounds and the arm are the scenario's.
"""
from __future__ import annotations

from concurrent.futures import Executor

import numpy as np

from flexjoint.model.errors import ScenarioError
from flexjoint.model.kinematics import is_reachable, reach_limits, tip_position
from flexjoint.status import Status, message
from flexjoint.studies.sweep import CHAIN, MAX_POINTS, PointCache, SweepPoint, SweepResult, run_chains

__all__ = ["workspace_map", "map_grid", "MAX_GRID"]

#: Largest ``grid`` (points per side) of a map.
MAX_GRID = int(MAX_POINTS ** 0.5)


def map_grid(scenario, grid: int) -> tuple[np.ndarray, np.ndarray]:
    """The x and y values of a ``grid × grid`` map over ``[−(L1 + L2), L1 + L2]²`` (m)."""
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or not 2 <= grid <= MAX_GRID:
        raise ValueError(f"--grid {grid!r} is not allowed: the map needs a whole number of points per side "
                         f"from 2 to {MAX_GRID} (at most {MAX_POINTS:,} points)")
    if scenario.n != 2:
        raise ValueError(f"arm.n = {scenario.n} is not allowed for the map: its end points are tip points, which "
                         "are solved by inverse kinematics for two joints only (arm.n = 2)")
    reach = float(sum(scenario.L[:2]))
    axis = np.linspace(-reach, reach, int(grid))
    return axis, axis.copy()


def workspace_map(scenario, grid: int = 15, *, elbow: str | None = None, executor: Executor | None = None,
                  cache: PointCache | None = None, progress=None, cancel=None, time_budget: float | None = None,
                  warm: bool = True, chain: int = CHAIN, point_budget: float | None = 30.0) -> SweepResult:
    """The map (see the module docstring).

    Parameters
    ----------
    scenario : its start pose, ``tf``, bounds and arm; its end pose is replaced point by point.
    grid : points per side (2 … :data:`MAX_GRID`).
    elbow : "down" or "up", the inverse-kinematics branch of the end poses (default the scenario's
        ``motion.end.elbow``).
    executor, cache, progress, cancel, time_budget, warm, chain, point_budget : as for
        :func:`flexjoint.studies.sweep.sweep`.

    Returns
    -------
    SweepResult with ``kind = "map"``, ``keys = ("x", "y")`` (the end point, m), ``axes`` the grid,
    ``metric = "max-payload"``; ``details``: ``elbow``, ``start_tip`` (m), ``reach`` (r_min, r_max).
    """
    elbow = scenario.end.elbow if elbow is None else elbow
    if elbow not in ("down", "up"):
        raise ScenarioError("--elbow", elbow, 'must be "down" or "up"')
    xs, ys = map_grid(scenario, grid)
    L = tuple(scenario.L[:2])
    th1, th3 = scenario.start_joints()
    start_tip = tuple(float(v) for v in tip_position(th1, th3, L))
    r_min, r_max = reach_limits(L)
    items, fixed = [], []
    # index (i, j) = (x_i, y_j): the chains of warm starts run along y at fixed x
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            index, values = (i, j), (float(x), float(y))
            if not is_reachable((x, y), L):
                r = float(np.hypot(x, y))
                fixed.append(SweepPoint(index=index, values=values, status=Status.INFEASIBLE, reachable=False,
                                        message=f"unreachable: the tip cannot reach ({x:.3g}, {y:.3g}) m; "
                                                f"r = {r:.3g} m is outside {r_min:g} m ≤ r ≤ {r_max:g} m"))
                continue
            try:
                sc = scenario.with_values({"motion.end": {"kind": "point", "point": [float(x), float(y)],
                                                          "elbow": elbow}})
            except ScenarioError as exc:  # e.g. the start pose itself
                fixed.append(SweepPoint(index=index, values=values, status=Status.INFEASIBLE,
                                        message=message(Status.INFEASIBLE, str(exc))))
                continue
            items.append((index, values, sc))
    res = run_chains("map", scenario, ("x", "y"), (xs, ys), items, "max-payload", fixed=fixed, executor=executor,
                     cache=cache, progress=progress, cancel=cancel, time_budget=time_budget, warm=warm,
                     chain=chain, point_budget=point_budget,
                     details={"elbow": elbow, "start_tip": start_tip, "reach": (r_min, r_max), "grid": int(grid)})
    return res
