"""Stiffness study: what joint flexibility does compared with the rigid arm.

The paper announces (but does not print) a study of several stiffness values against the rigid
arm. Two curves over a log-spaced range of joint stiffness ``k`` (both joints alike):

* the maximum payload (robust mode, :func:`flexjoint.studies.payload.robust_max_payload`) beside the rigid
  arm's maximum (same method on the rigid model, motor inertia added to the links);
* at a fixed payload (``study.payload``), the peak deflections ``|x5|, |x7|``, peak deflection rates
  and the RMS vibration of ``x5..x8`` of the least-effort / least-vibration solution
  (:func:`flexjoint.solvers.solve.solve`, the scenario's weights).

Independent stiffness values run in parallel through a :class:`concurrent.futures.Executor` passed in
(a process pool by default); any executor with ``submit`` returning futures — e.g. Dask's
``distributed.Client.get_executor()`` — plugs in unchanged. Progress is reported after every point
and the study can be cancelled between points (results so far are returned).
"""
from __future__ import annotations

import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np

from flexjoint.studies.payload import _cancelled, robust_max_payload
from flexjoint.solvers.solve import solve

__all__ = ["StiffnessPoint", "StiffnessStudy", "stiffness_study", "stiffness_values", "study_point"]


@dataclass
class StiffnessPoint:
    """Results at one stiffness (N·m/rad, both joints)."""

    stiffness: float
    max_payload: float
    success: bool
    peak_deflection: tuple = (float("nan"), float("nan"))
    peak_deflection_rate: tuple = (float("nan"), float("nan"))
    vibration_rms: float = float("nan")
    wall_time: float = 0.0
    message: str = ""
    payload_bracket: tuple = (float("nan"), float("nan"))
    solve_success: bool = False


@dataclass
class StiffnessStudy:
    """All points of a study, sorted by stiffness, and the rigid arm's maximum."""

    stiffness: np.ndarray
    points: list
    rigid_max_payload: float
    payload: float
    cancelled: bool = False
    wall_time: float = 0.0
    rigid_message: str = ""
    details: dict = field(default_factory=dict)

    def table(self) -> dict[str, list]:
        """One row per stiffness (CSV export)."""
        P = self.points
        return {
            "stiffness": [p.stiffness for p in P],
            "max_payload": [p.max_payload for p in P],
            "max_payload_upper": [p.payload_bracket[1] for p in P],
            "rigid_max_payload": [self.rigid_max_payload for _ in P],
            "payload_ratio_to_rigid": [p.max_payload / self.rigid_max_payload if self.rigid_max_payload else np.nan
                                       for p in P],
            "study_payload": [self.payload for _ in P],
            "peak_deflection_x5": [p.peak_deflection[0] for p in P],
            "peak_deflection_x7": [p.peak_deflection[1] for p in P],
            "peak_rate_x6": [p.peak_deflection_rate[0] for p in P],
            "peak_rate_x8": [p.peak_deflection_rate[1] for p in P],
            "vibration_rms": [p.vibration_rms for p in P],
            "converged": [p.success and p.solve_success for p in P],
            "message": [p.message for p in P],
        }


def stiffness_values(scenario, k_values=None) -> np.ndarray:
    """``k_values`` or ``study.n`` log-spaced values from ``study.k_min`` to ``study.k_max`` (N·m/rad)."""
    if k_values is not None:
        k = np.asarray(k_values, dtype=float).ravel()
        if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ValueError("study.k values must be finite numbers > 0 N·m/rad")
        return np.sort(k)
    return np.geomspace(float(scenario.study_k_min), float(scenario.study_k_max), int(scenario.study_n))


def study_point(scenario, k: float, time_budget: float | None = None) -> StiffnessPoint:
    """Maximum payload and fixed-payload vibration at stiffness ``k`` (one worker's job)."""
    t0 = time.perf_counter()
    kk = (float(k), float(k))
    mp = robust_max_payload(scenario, stiffness=kk, time_budget=time_budget)
    s = solve(scenario, payload=float(scenario.study_payload), stiffness=kk, modified_law=False,
              time_budget=time_budget, samples=401)
    msg = mp.reason if s.success else f"{mp.reason}; fixed-payload solve: {s.message}"
    return StiffnessPoint(
        stiffness=float(k), max_payload=float(mp.payload), success=bool(mp.success),
        peak_deflection=s.peak_deflection if s.success else (np.nan, np.nan),
        peak_deflection_rate=s.peak_deflection_rate if s.success else (np.nan, np.nan),
        vibration_rms=s.vibration_rms if s.success else np.nan, wall_time=time.perf_counter() - t0,
        message=msg, payload_bracket=(mp.details.get("lower_bound", np.nan), mp.details.get("upper_bound", np.nan)),
        solve_success=bool(s.success))


def _rigid_point(scenario, time_budget=None):
    r = robust_max_payload(scenario, model="rigid", time_budget=time_budget)
    return r


def stiffness_study(scenario, k_values=None, *, executor: Executor | None = None, progress=None, cancel=None,
                    time_budget: float | None = None) -> StiffnessStudy:
    """Run the study (see module docstring).

    Parameters
    ----------
    scenario : Scenario (its weights, bounds, motion; ``study.*`` fields for the range and payload).
    k_values : stiffness values (N·m/rad) instead of the scenario's log-spaced range.
    executor : a ``concurrent.futures`` executor; default a process pool of 2 workers, shut down after.
    progress : ``callable(done, total, point)`` after each point (the rigid arm counts as a point, k = inf).
    cancel : ``callable() -> bool`` or an Event; checked as points complete — pending points are
        cancelled and the finished ones returned with ``cancelled=True``.
    time_budget : seconds per solve inside each point.
    """
    t0 = time.perf_counter()
    k = stiffness_values(scenario, k_values)
    own = executor is None
    ex = ProcessPoolExecutor(max_workers=2) if own else executor
    points: list[StiffnessPoint] = []
    rigid = None
    cancelled = False
    try:
        futures = {ex.submit(_rigid_point, scenario, time_budget): None}
        futures.update({ex.submit(study_point, scenario, float(kv), time_budget): float(kv) for kv in k})
        total = len(futures)
        done = 0
        for fut in as_completed(futures):
            kv = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # a worker crash becomes a failed point, never a traceback
                res = None
                msg = f"worker failed: {type(exc).__name__}: {exc}"
            done += 1
            if kv is None:
                rigid = res
                if progress is not None:
                    progress(done, total, StiffnessPoint(stiffness=float("inf"),
                                                         max_payload=float(res.payload) if res else np.nan,
                                                         success=bool(res and res.success),
                                                         message=res.reason if res else msg))
            else:
                pt = res if res is not None else StiffnessPoint(stiffness=kv, max_payload=np.nan, success=False,
                                                                message=msg)
                points.append(pt)
                if progress is not None:
                    progress(done, total, pt)
            if _cancelled(cancel):
                cancelled = True
                for f in futures:
                    f.cancel()
                break
    finally:
        if own:
            ex.shutdown(wait=not cancelled, cancel_futures=True)
    points.sort(key=lambda p: p.stiffness)
    return StiffnessStudy(stiffness=np.array([p.stiffness for p in points]), points=points,
                          rigid_max_payload=float(rigid.payload) if rigid is not None else float("nan"),
                          payload=float(scenario.study_payload), cancelled=cancelled,
                          wall_time=time.perf_counter() - t0,
                          rigid_message=rigid.reason if rigid is not None else "not computed",
                          details={"rigid": rigid})
