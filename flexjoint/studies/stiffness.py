"""Stiffness study: what joint flexibility does compared with the rigid arm.

The paper announces (but does not print) a study of several stiffness values against the rigid
arm. Two curves over a log-spaced range of joint stiffness ``k`` (both joints alike):

* the maximum payload (robust mode, :func:`flexjoint.studies.payload.robust_max_payload`) beside the rigid
  arm's maximum (same method on the rigid model, motor inertia added to the links);
* at a fixed payload (``study.payload``), the peak deflections ``|x5|, |x7|``, peak deflection rates
  and the RMS vibration of ``x5..x8`` of the least-effort / least-vibration solution
  (:func:`flexjoint.solvers.solve.solve`, the scenario's weights).

Independent stiffness values run in parallel through a :class:`concurrent.futures.Executor` passed in
(a process pool by default), driven by the sweep machinery (:func:`flexjoint.studies.sweep.run_tasks`:
a point whose worker died is submitted again); any executor with ``submit`` returning futures — e.g. Dask's
``distributed.Client.get_executor()`` — plugs in unchanged. Progress is reported after every point
(``progress(ProgressEvent)``, :mod:`flexjoint.status`) and the study can be cancelled at any time — with an
executor that runs in this process (a thread pool, as the app's jobs use) the running point's search and
solve stop too; ``time_budget`` is for the whole study. A stopped study returns the points finished so far.
"""
from __future__ import annotations

import time
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from flexjoint.model.layout import layout
from flexjoint.solvers.solve import solve
from flexjoint.status import ProgressEvent, Status, message
from flexjoint.studies.payload import _probe, robust_max_payload
from flexjoint.studies.sweep import in_process, run_tasks

__all__ = ["StiffnessPoint", "StiffnessStudy", "stiffness_study", "stiffness_values", "study_point",
           "SpringExchange", "spring_exchange"]


@dataclass
class StiffnessPoint:
    """Results at one stiffness (N·m/rad, both joints); ``stiffness = inf`` is the rigid arm.

    ``status`` is the maximum-payload search's; ``solve_status`` the fixed-payload solve's.
    """

    stiffness: float
    max_payload: float
    status: Status
    peak_deflection: tuple = (float("nan"), float("nan"))
    peak_deflection_rate: tuple = (float("nan"), float("nan"))
    vibration_rms: float = float("nan")
    wall_time: float = 0.0
    message: str = ""
    payload_bracket: tuple = (float("nan"), float("nan"))
    solve_status: Status = Status.FAILED

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # also when rebuilt from plain data (the app's jobs)
        self.solve_status = Status(self.solve_status)

    @property
    def success(self) -> bool:
        """The maximum payload at this stiffness converged."""
        return self.status is Status.CONVERGED


@dataclass
class StiffnessStudy:
    """All points of a study, sorted by stiffness, and the rigid arm's maximum.

    ``status``: CONVERGED when every point and the rigid arm converged, STALLED when some did not,
    CANCELLED / BUDGET when the study was stopped (the points so far are kept); ``message`` in words.
    """

    stiffness: np.ndarray
    points: list
    rigid_max_payload: float
    payload: float
    status: Status
    message: str
    wall_time: float = 0.0
    rigid_message: str = ""
    details: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status is Status.CONVERGED

    def table(self) -> dict[str, list]:
        """One row per stiffness (CSV export)."""
        P = self.points
        # per joint (x5, x7 and x6, x8 for two): n from a flexible point (the rigid arm's are NaN)
        n = next((len(p.peak_deflection) for p in P if np.isfinite(p.stiffness)), 2)
        joint = lambda values, j: (tuple(values) + (np.nan,) * n)[j]  # noqa: E731
        lay = layout(n)
        name = lambda row: lay.state_names[row]  # noqa: E731
        return {
            "stiffness": [p.stiffness for p in P],
            "max_payload": [p.max_payload for p in P],
            "max_payload_upper": [p.payload_bracket[1] for p in P],
            "rigid_max_payload": [self.rigid_max_payload for _ in P],
            "payload_ratio_to_rigid": [p.max_payload / self.rigid_max_payload if self.rigid_max_payload else np.nan
                                       for p in P],
            "study_payload": [self.payload for _ in P],
            **{f"peak_deflection_{name(row)}": [joint(p.peak_deflection, j) for p in P]
               for j, row in enumerate(lay.deflection)},
            **{f"peak_rate_{name(row)}": [joint(p.peak_deflection_rate, j) for p in P]
               for j, row in enumerate(lay.deflection_rate)},
            "vibration_rms": [p.vibration_rms for p in P],
            "converged": [p.success and p.solve_status is Status.CONVERGED for p in P],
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


def study_point(scenario, k: float, time_budget: float | None = None, cancel=None) -> StiffnessPoint:
    """Maximum payload and fixed-payload vibration at stiffness ``k`` (one worker's job).

    ``time_budget``: seconds for this point (search and solve together); ``cancel`` stops both (the
    point's status is then CANCELLED).
    """
    t0 = time.perf_counter()
    at = scenario.replace(k=(float(k),) * scenario.n)
    cancel = _probe(cancel)
    mp = robust_max_payload(at, time_budget=time_budget, cancel=cancel)
    left = None if time_budget is None else max(time_budget - (time.perf_counter() - t0), 1e-3)
    s = solve(at.replace(payload=float(scenario.study_payload)), modified_law=False, time_budget=left,
              samples=401, cancel=cancel)
    msg = mp.message if s.success else f"{mp.message}; fixed-payload solve: {s.message}"
    nan_joints = (np.nan,) * scenario.n  # one per joint, as a converged solve's
    return StiffnessPoint(
        stiffness=float(k), max_payload=float(mp.payload), status=mp.status,
        peak_deflection=tuple(s.peak_deflection) if s.success else nan_joints,
        peak_deflection_rate=tuple(s.peak_deflection_rate) if s.success else nan_joints,
        vibration_rms=s.vibration_rms if s.success else np.nan, wall_time=time.perf_counter() - t0,
        message=msg, payload_bracket=(mp.details.get("lower_bound", np.nan), mp.details.get("upper_bound", np.nan)),
        solve_status=s.status)


def _rigid_point(scenario, time_budget=None, cancel=None):
    return robust_max_payload(scenario, model="rigid", time_budget=time_budget, cancel=cancel)


def _study_status(points, rigid, stop):
    """Status and message of a study from its points and how it ended."""
    n, ok = len(points), sum(p.success for p in points)
    if stop is not None:
        return stop, f"{n} stiffness values finished"
    every = ok == n and rigid is not None and rigid.success
    status = Status.CONVERGED if every else Status.STALLED
    rigid_text = rigid.message if rigid is not None else "not computed"
    return status, f"{n} stiffness values, {ok} with a converged maximum payload; rigid arm: {rigid_text}"


def stiffness_study(scenario, k_values=None, *, executor: Executor | None = None, progress=None, cancel=None,
                    time_budget: float | None = None) -> StiffnessStudy:
    """Run the study (see module docstring).

    Parameters
    ----------
    scenario : Scenario (its weights, bounds, motion; ``study.*`` fields for the range and payload).
    k_values : stiffness values (N·m/rad) instead of the scenario's log-spaced range.
    executor : a ``concurrent.futures`` executor; default a process pool of 2 workers, shut down after.
    progress : ``callable(ProgressEvent)`` after each point (``event.record`` the point; the rigid arm
        counts as a point, k = inf; ``event.total`` the number of points).
    cancel : ``callable() -> bool`` or an Event; asked every :data:`flexjoint.studies.sweep.POLL` s —
        pending points are cancelled and the finished ones returned with status CANCELLED; with an
        in-process executor (a thread pool) the running points stop inside their solves too.
    time_budget : seconds for the whole study: each point gets what is left when it is submitted, and
        once it is spent the study returns the finished points with status BUDGET.
    """
    t0 = time.perf_counter()
    deadline = None if time_budget is None else t0 + float(time_budget)
    k = stiffness_values(scenario, k_values)
    points: list[StiffnessPoint] = []
    found = {"rigid": None, "done": 0}
    total = len(k) + 1
    own = executor is None
    ex = ProcessPoolExecutor(max_workers=2) if own else executor
    inner = cancel if in_process(ex) else None  # another process could not ask an Event or a closure
    # the sweep machinery's driver: a dead worker's point is submitted again, the rest as before
    tasks = {None: (_rigid_point, (scenario, time_budget, inner))}
    tasks.update({float(kv): (study_point, (scenario, float(kv), time_budget, inner)) for kv in k})

    def on_result(kv, res, error):
        if error is not None:  # a worker crash becomes a failed point, never a traceback
            res = None
            msg = message(Status.FAILED, f"the worker stopped: {type(error).__name__}: {error}")
        elif res is not None and res.status is Status.CANCELLED:
            return  # stopped inside its search: not a finished point (the study ends CANCELLED)
        if kv is None:
            found["rigid"] = res
            point = StiffnessPoint(stiffness=float("inf"), max_payload=float(res.payload) if res else np.nan,
                                   status=res.status if res else Status.FAILED,
                                   message=res.message if res else msg)
        else:
            point = res if res is not None else StiffnessPoint(
                stiffness=kv, max_payload=np.nan, status=Status.FAILED, message=msg,
                peak_deflection=(np.nan,) * scenario.n, peak_deflection_rate=(np.nan,) * scenario.n)
            points.append(point)
        found["done"] += 1
        if progress is not None:
            progress(ProgressEvent(record=point, done=found["done"], total=total))

    stop = None
    try:
        stop = run_tasks(ex, tasks, on_result, cancel=cancel, deadline=deadline)
    finally:
        if own:
            ex.shutdown(wait=stop is None, cancel_futures=True)
    rigid = found["rigid"]
    points.sort(key=lambda p: p.stiffness)
    status, detail = _study_status(points, rigid, stop)
    return StiffnessStudy(stiffness=np.array([p.stiffness for p in points]), points=points,
                          rigid_max_payload=float(rigid.payload) if rigid is not None else float("nan"),
                          payload=float(scenario.study_payload), status=status, message=message(status, detail),
                          wall_time=time.perf_counter() - t0,
                          rigid_message=rigid.message if rigid is not None else "not computed",
                          details={"rigid": rigid})


@dataclass(frozen=True)
class SpringExchange:
    """What the joint springs store and hand on during one motion (why stiffness is not monotone).

    ``t`` (m,) s; ``energy`` (m,) J, the energy the springs hold, ½ Σ k_i δ_i²; ``spring_torque``
    (n, m) N·m, the torque each spring applies to its link, k_i δ_i (δ = link − motor angle);
    ``bound`` the stall torques τs (N·m); ``returned`` J, all the energy the springs gave back over
    the motion (the sum of every decrease of ``energy``); ``lent`` (n,) N·m, how far each spring
    torque went beyond the stall torque (0 if never): the motor's own inertia, winding its spring up
    and then braking, pushes the link harder than the motor alone could.
    """

    stiffness: tuple
    t: np.ndarray
    energy: np.ndarray
    spring_torque: np.ndarray
    bound: tuple

    @property
    def peak_energy(self) -> float:
        return float(np.max(self.energy))

    @property
    def returned(self) -> float:
        return float(np.sum(np.clip(-np.diff(self.energy), 0.0, None)))

    @property
    def peak_spring_torque(self) -> tuple:
        return tuple(float(np.max(np.abs(row))) for row in self.spring_torque)

    @property
    def lent(self) -> tuple:
        return tuple(max(p - b, 0.0) for p, b in zip(self.peak_spring_torque, self.bound))


def spring_exchange(sol) -> SpringExchange:
    """The springs' energy and torques along a flexible solution (see :class:`SpringExchange`)."""
    if sol is None or sol.model != "flexible" or not np.size(sol.t):
        raise ValueError("the springs' energy needs a solved motion of the flexible arm")
    sc = sol.scenario
    k = np.asarray(sc.k, float)[:, None]
    defl = np.asarray(sol.x[list(layout(sc.n).deflection)], float)
    torque = k * defl
    return SpringExchange(stiffness=tuple(sc.k), t=np.asarray(sol.t, float),
                          energy=0.5 * np.sum(k * defl ** 2, axis=0), spring_torque=torque,
                          bound=tuple(float(b) for b in sc.tau_s))
