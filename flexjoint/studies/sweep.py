"""Sweeps of one or two scenario keys, run point by point through any ``concurrent.futures`` executor.

A sweep varies one or two numeric dotted keys of the scenario (the keys of ``--set``: ``motion.tf``,
``bounds.tau_s``, ``arm.k``, ``payload.mass``, …) over a grid and computes at every point one
``metric``:

``"max-payload"``
    the maximum payload, robust mode (:func:`flexjoint.studies.payload.robust_max_payload`, a certified
    bracket), with the direct method (:func:`~flexjoint.studies.payload.max_payload` ``"direct"``) as a
    check when ``check_direct=True``;
``"cost"``, ``"peak-deflection"``, ``"rms-vibration"``, ``"peak-torque"``
    at the scenario's fixed payload, from one solve (:func:`flexjoint.solvers.solve.solve`, the optimal
    law without the eq. 24 ramps): the total cost (eq. 9 / 31), the peak joint deflection
    ``max(|x5|, |x7|)`` (rad), the RMS of ``x5..x8`` and the peak motor torque ``max |u|`` (N·m).
    One solve gives all four; ``metric`` picks the one a chart shows.

Keys
    A scalar key takes the grid values. A per-joint list key (``arm.k``, ``bounds.tau_s``, …) takes
    each value on every joint alike (as the stiffness study does); ``arm.k[1]`` sweeps one joint.
    Other lists (``weights.W1``, ``motion.end.point``) need an index. Text keys (``bounds.kind``) and
    tables (``motion.end``) are refused. Every point's scenario is built and validated before anything
    runs, so a value outside a key's range is refused with the message of ``--set`` and nothing is lost.

Grids
    :func:`grid_values` reads ``"0.8,1.0,1.2"`` or ``"START:STOP:N"`` (linear, or log-spaced with
    ``log=True``); a sweep has at most :data:`MAX_POINTS` points.

Execution
    Points run in *chains*: consecutive points of one grid row, computed one after another in one task,
    each maximum-payload search warm-started from the previous point's solution (``warm=True``; a cold
    search when the warm one does not converge).  Chains go to the executor: a local process pool by
    default (:func:`local_executor`), or a Dask cluster's (:func:`cluster_executor`).  A worker that dies
    loses no point: its chains are submitted again (:data:`RETRIES` times; Dask reschedules them itself,
    a broken local pool is replaced).

Cache
    Every finished point is kept under its scenario's ``canonical_toml`` and its metric
    (:class:`PointCache`: in the process, and on disk when given a folder — one JSON file per point,
    written atomically), so a repeated or extended sweep computes only the new points.

Progress, cancel, time budget: as everywhere (:mod:`flexjoint.status`): ``progress(ProgressEvent)``
after every point (``record`` a :class:`SweepPoint`), ``cancel`` asked every :data:`POLL` s while
chains run, and — when the executor runs its tasks in this process (a thread pool, as the app's jobs
do) — inside the running point's solves too (chains not started are dropped; the finished points are
kept, a cancelled point is never cached), ``time_budget`` for the whole sweep.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tempfile
import time
from collections import OrderedDict
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, ThreadPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from flexjoint.model.errors import ScenarioError
from flexjoint.model.scenario import FIELD_SPECS
from flexjoint.status import ProgressEvent, Status, cancelled, message
from flexjoint.studies.payload import _probe

__all__ = ["METRICS", "MAX_POINTS", "RETRIES", "SweepPoint", "SweepResult", "PointCache", "ClusterError",
           "grid_values", "check_key", "sweep_scenarios", "sweep", "plan_sweep", "sweep_keys", "run_tasks", "run_chains",
           "local_executor", "cluster_executor", "executor", "default_cache_dir", "evaluate_chain", "in_process",
           "POLL"]

#: What a sweep computes per point -> the column of :meth:`SweepResult.table` a chart shows.
METRICS = {
    "max-payload": "max_payload",
    "cost": "cost",
    "peak-deflection": "peak_deflection",
    "rms-vibration": "vibration_rms",
    "peak-torque": "peak_torque",
}
#: Words and units of each metric's column, for tables, charts and the CLI.
METRIC_LABELS = {
    "max_payload": "maximum payload (kg)",
    "direct_max_payload": "maximum payload, direct method (kg)",
    "cost": "total cost J",
    "peak_deflection": "peak deflection max(|x5|, |x7|) (rad)",
    "vibration_rms": "RMS vibration of x5..x8",
    "peak_torque": "peak motor torque max |u| (N·m)",
}
#: Most points one sweep or map may have.
MAX_POINTS = 10_000
#: Times a chain is submitted again after its worker died.
RETRIES = 3
#: Seconds between two looks of :func:`run_tasks` at ``cancel`` while its tasks run.
POLL = 0.1
#: Points per chain (warm starts run along a chain; chains run in parallel).
CHAIN = 8
_CACHE_VERSION = "sweep-v1"
#: A warm start begins at this multiple of the neighbour's last ε, may use this many mesh nodes and
#: this many seconds before the cold search takes over.
_WARM_EPS, _WARM_NODES, _WARM_BUDGET = 10.0, 1500, 1.0
_NAN = float("nan")


# ------------------------------------------------------------------------------------------ results
@dataclass
class SweepPoint:
    """One point of a sweep or map.

    ``index``: its place in the grid, ``(i,)`` or ``(i, j)``; ``values``: the key values there (a map:
    the end point ``(x, y)`` in m).  ``status`` and ``message`` are the point's computation's (a map's
    unreachable point: INFEASIBLE, ``reachable = False``, message "unreachable: …").  Payloads in kg,
    deflection in rad, torque in N·m; NaN where not computed.  ``cached``: taken from the cache;
    ``warm``: its search was warm-started from the neighbouring point.
    """

    index: tuple
    values: tuple
    status: Status
    message: str
    max_payload: float = _NAN
    payload_lower: float = _NAN
    payload_upper: float = _NAN
    direct_max_payload: float = _NAN
    cost: float = _NAN
    peak_deflection: float = _NAN
    vibration_rms: float = _NAN
    peak_torque: float = _NAN
    wall_time: float = 0.0
    cached: bool = False
    warm: bool = False
    reachable: bool = True

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # also when rebuilt from plain data (the app's jobs)
        self.index, self.values = tuple(self.index), tuple(self.values)

    @property
    def success(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def state(self) -> str:
        """The status in words for tables: ``"unreachable"`` for a point the arm cannot reach."""
        return "unreachable" if not self.reachable else str(self.status)


_RESULT_FIELDS = ("status", "message", "max_payload", "payload_lower", "payload_upper", "direct_max_payload",
                  "cost", "peak_deflection", "vibration_rms", "peak_torque", "wall_time", "warm")


@dataclass
class SweepResult:
    """A finished (or stopped) sweep or map.

    ``keys``: the swept keys (a map: ``("x", "y")``, the end point in m); ``axes``: the grid values of
    each; ``points``: every point that has a result, in grid order; ``status``: CONVERGED when every
    computed point converged, STALLED when some did not, CANCELLED / BUDGET when stopped (the finished
    points are kept); ``details``: ``computed`` / ``cached`` counts, the map's ``elbow`` and so on.
    ``scenario``: the base scenario (a map: its start pose is drawn).
    """

    kind: str
    keys: tuple
    axes: tuple
    metric: str
    points: list
    status: Status
    message: str
    scenario: Any = None
    wall_time: float = 0.0
    details: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.status = Status(self.status)

    @property
    def success(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def column(self) -> str:
        """The column of the metric (:data:`METRICS`)."""
        return METRICS[self.metric]

    @property
    def shape(self) -> tuple:
        return tuple(len(a) for a in self.axes)

    def grid(self, column: str | None = None) -> np.ndarray:
        """One column on the grid, shape ``(n1,)`` or ``(n1, n2)``; NaN where no result."""
        column = column or self.column
        out = np.full(self.shape, np.nan)
        for p in self.points:
            out[p.index] = getattr(p, column)
        return out

    def table(self) -> dict[str, list]:
        """One row per point (CSV): the key values, every metric column, status and message."""
        P = self.points
        cols: dict[str, list] = {}
        for n, key in enumerate(self.keys):
            cols[key] = [p.values[n] for p in P]
        if self.kind == "map":
            cols["reachable"] = [p.reachable for p in P]
        for c in ("max_payload", "payload_lower", "payload_upper", "direct_max_payload", "cost",
                  "peak_deflection", "vibration_rms", "peak_torque"):
            name = {"payload_lower": "max_payload_lower", "payload_upper": "max_payload_upper"}.get(c, c)
            cols[name] = [getattr(p, c) for p in P]
        cols["status"] = [p.state for p in P]
        cols["converged"] = [p.success for p in P]
        cols["cached"] = [p.cached for p in P]
        cols["warm_start"] = [p.warm for p in P]
        cols["wall_time"] = [p.wall_time for p in P]
        cols["message"] = [p.message for p in P]
        return cols


# -------------------------------------------------------------------------------------------- grids
def grid_values(text: Any, log: bool = False, *, name: str = "--values") -> np.ndarray:
    """Grid values from ``"0.8,1.0,1.2"`` (a list), ``"START:STOP:N"`` (N values, linear or, with
    ``log``, log-spaced) or a sequence of numbers.  Repeated values are dropped (first kept).

    Raises
    ------
    ValueError
        An empty grid, a value that is not a finite number, N not a whole number ≥ 1, more than
        :data:`MAX_POINTS` values, log spacing with a bound ≤ 0; the message names ``name``.
    """
    rule = ("give comma-separated numbers (0.8,1.0,1.2) or START:STOP:N (N values from START to STOP, "
            "log-spaced with --log)")
    if isinstance(text, str):
        raw = text.strip()
        if not raw:
            raise ValueError(f"{name} is empty: {rule}")
        if ":" in raw:
            parts = [s.strip() for s in raw.split(":")]
            if len(parts) != 3:
                raise ValueError(f"{name} {raw!r} is not allowed: {rule}")
            start, stop = (_finite(s, name, raw, rule) for s in parts[:2])
            n = _finite(parts[2], name, raw, rule)
            if not float(n).is_integer() or n < 1:
                raise ValueError(f"{name} {raw!r} is not allowed: N = {parts[2]} must be a whole number ≥ 1")
            if n > MAX_POINTS:
                raise ValueError(f"{name} {raw!r} asks for {int(n):,} values: at most {MAX_POINTS:,} points "
                                 "per sweep")
            if log:
                if start <= 0 or stop <= 0:
                    raise ValueError(f"{name} {raw!r} is not allowed: log spacing (--log) needs START and "
                                     "STOP > 0")
                values = np.geomspace(start, stop, int(n))
            else:
                values = np.linspace(start, stop, int(n))
        else:
            items = [s.strip() for s in raw.split(",")]
            if any(not s for s in items):
                raise ValueError(f"{name} {raw!r} has an empty item: {rule}")
            values = np.array([_finite(s, name, raw, rule) for s in items])
    else:
        try:
            values = np.asarray(list(text), dtype=float).ravel()
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {text!r} is not allowed: {rule}") from None
        if values.size == 0:
            raise ValueError(f"{name} is empty: {rule}")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{name} = {text!r} is not allowed: every value must be a finite number")
    if values.size > MAX_POINTS:
        raise ValueError(f"{name} has {values.size:,} values: at most {MAX_POINTS:,} points per sweep")
    _, first = np.unique(values, return_index=True)
    return values[np.sort(first)]


def _finite(s: str, name: str, raw: str, rule: str) -> float:
    try:
        x = float(s)
    except ValueError:
        raise ValueError(f"{name} {raw!r} is not allowed: {s!r} is not a number; {rule}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} {raw!r} is not allowed: {s!r} is not a finite number")
    return x


# --------------------------------------------------------------------------------------------- keys
_ENDPOINT_LISTS = {"point": ("tip point", "(x, y)"), "joints_deg": ("joint angles in degrees", "(θ1, θ3)")}


def check_key(scenario, key: Any) -> str:
    """The sweep key ``key`` if the scenario can be swept over it, else a :class:`ScenarioError`.

    Allowed: a numeric key of :data:`~flexjoint.model.scenario.FIELD_SPECS` (a per-joint list is set
    alike on every joint), one element of a list (``arm.k[1]``, ``weights.W1[2]``,
    ``motion.end.point[0]`` when the end is given as a point).
    """
    if not isinstance(key, str) or not key.strip():
        raise ScenarioError("--key", key, "a sweep key must be a dotted key like motion.tf or arm.k[1]")
    key = key.strip()
    base, index = key, None
    if key.endswith("]") and "[" in key:
        base, _, rest = key.partition("[")
        index = rest[:-1]
    spec = FIELD_SPECS.get(base)
    if spec is None:
        table, _, leaf = base.rpartition(".")
        if table in ("motion.start", "motion.end") and leaf in _ENDPOINT_LISTS and index is not None:
            pass  # one coordinate of an endpoint: with_values checks the endpoint's form
        elif table in ("motion.start", "motion.end") and leaf in _ENDPOINT_LISTS:
            what, labels = _ENDPOINT_LISTS[leaf]
            raise ScenarioError(key, None, "", message=(
                f"{key} holds 2 numbers, the {what} {labels}: sweep one of them, e.g. {key}[0]"))
        else:
            try:  # an unknown key: the scenario's own message (it lists the known keys)
                scenario.with_values({key: 1.0})
            except ScenarioError as exc:
                if "not a known key" in str(exc) or "not a valid key" in str(exc):
                    raise
            raise ScenarioError(key, None, "", message=(
                f"{key} is not a numeric key: a sweep varies numbers (motion.tf, arm.k, bounds.tau_s, "
                f"payload.mass, …), not texts or tables"))
    elif spec.size and index is None and "joint" not in spec.labels:
        raise ScenarioError(key, None, "", message=(
            f"{key} holds {spec.size} numbers {spec.labels}: sweep one of them, e.g. {key}[0]"))
    if index is not None:
        current = _current(scenario, base)
        if not isinstance(current, (list, tuple)):
            raise ScenarioError(key, None, "", message=f"{base} is one number, not a list: sweep {base}")
        if not index.isdigit() or int(index) >= len(current):
            raise ScenarioError(key, None, "", message=(
                f"{key} does not exist: {base} has {len(current)} elements, {base}[0] … {base}[{len(current) - 1}]"))
    return key


def _current(scenario, base: str) -> Any:
    d: Any = scenario.to_toml_dict()
    for part in base.split("."):
        d = d.get(part) if isinstance(d, dict) else None
    return d


def _assign(scenario, key: str, value: float) -> dict:
    """The ``with_values`` mapping that sets ``key`` to ``value`` (a per-joint list alike on every joint)."""
    spec = FIELD_SPECS.get(key)
    v: Any = float(value)
    if spec is not None and spec.integer and v.is_integer():
        v = int(v)
    if spec is not None and spec.size:
        n = len(_current(scenario, key))
        return {key: [v] * n}
    base = key.partition("[")[0]
    spec = FIELD_SPECS.get(base)
    if spec is not None and spec.integer and isinstance(v, float) and v.is_integer():
        v = int(v)
    return {key: v}


def sweep_scenarios(scenario, keys, axes) -> list[tuple[tuple, tuple, Any]]:
    """Every grid point as ``(index, values, scenario)``, validated; a :class:`ScenarioError` for the first
    bad value (the message of ``--set``), before anything is computed."""
    keys = tuple(keys)
    axes = tuple(np.asarray(a, dtype=float) for a in axes)
    n = int(np.prod([a.size for a in axes])) if axes else 0
    if n == 0:
        raise ValueError("the grid is empty: give at least one value per key")
    if n > MAX_POINTS:
        raise ValueError(f"the grid has {' × '.join(str(a.size) for a in axes)} = {n:,} points: at most "
                         f"{MAX_POINTS:,} per sweep")
    # each value alone first: a bad value is named once, with the --set message
    for key, axis in zip(keys, axes):
        for v in axis:
            scenario.with_values(_assign(scenario, key, v))
    out = []
    for index in np.ndindex(*[a.size for a in axes]):
        values = tuple(float(axes[d][i]) for d, i in enumerate(index))
        change: dict = {}
        for key, v in zip(keys, values):
            change.update(_assign(scenario, key, v))
        out.append((tuple(int(i) for i in index), values, scenario.with_values(change)))
    return out


# -------------------------------------------------------------------------------------------- cache
def default_cache_dir() -> Path:
    """``$FLEXJOINT_CACHE_DIR``, else ``$XDG_CACHE_HOME/flexjoint``, else ``~/.cache/flexjoint``."""
    if os.environ.get("FLEXJOINT_CACHE_DIR"):
        return Path(os.environ["FLEXJOINT_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "flexjoint"


class PointCache:
    """Finished points by ``(metric group, canonical_toml)``: in the process (at most ``max_entries``,
    oldest forgotten first) and, with ``folder``, on disk (one JSON file per point under
    ``folder/sweep-v1/``, written to a temporary file and renamed, so a reader never sees half a file).

    Only answers are kept (converged or infeasible); stopped, stalled and failed points are computed
    again next time.
    """

    def __init__(self, folder: str | Path | None = None, max_entries: int = 100_000):
        self.folder = None if folder is None else Path(folder).expanduser() / _CACHE_VERSION
        self.max_entries = int(max_entries)
        self._memory: OrderedDict[str, dict] = OrderedDict()

    @staticmethod
    def key(group: str, scenario) -> str:
        return hashlib.sha256(f"{_CACHE_VERSION}\n{group}\n{scenario.canonical_toml}".encode()).hexdigest()

    def get(self, key: str) -> dict | None:
        hit = self._memory.get(key)
        if hit is not None:
            self._memory.move_to_end(key)
            return dict(hit)
        if self.folder is None:
            return None
        try:
            data = json.loads((self.folder / key[:2] / f"{key}.json").read_text(encoding="utf-8"))
            if not isinstance(data, dict) or set(data) != set(_RESULT_FIELDS):
                return None
            Status(data["status"])
        except (OSError, ValueError, KeyError):
            return None
        self._remember(key, data)
        return dict(data)

    def put(self, key: str, record: dict) -> None:
        if Status(record["status"]) not in (Status.CONVERGED, Status.INFEASIBLE):
            return
        record = {k: (str(record[k]) if k == "status" else record[k]) for k in _RESULT_FIELDS}
        self._remember(key, record)
        if self.folder is None:
            return
        folder = self.folder / key[:2]
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".json")
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as f:
                    json.dump(record, f)
                os.replace(tmp, folder / f"{key}.json")
            except BaseException:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
                raise
        except OSError:
            pass  # a cache that cannot be written only costs time

    def _remember(self, key: str, record: dict) -> None:
        self._memory[key] = dict(record)
        self._memory.move_to_end(key)
        while len(self._memory) > self.max_entries:
            self._memory.popitem(last=False)

    def __len__(self) -> int:
        return len(self._memory)


#: The process's own cache (used when a sweep is given no cache).
MEMORY = PointCache()


def _group(metric: str, check_direct: bool) -> str:
    if metric == "max-payload":
        return "max-payload+direct" if check_direct else "max-payload"
    return "fixed-payload"


# ------------------------------------------------------------------------------------ one point
def _robust_record(sc, budget: float | None, warm, cancel=None) -> tuple[dict, Any]:
    """The robust maximum payload of ``sc``, warm-started from ``warm`` (the neighbour's PayloadResult)
    when given; a cold search when the warm one does not converge.  Returns ``(fields, result)``."""
    from flexjoint.studies.payload import robust_max_payload

    t0 = time.perf_counter()
    res, was_warm = None, False
    if warm is not None:
        res = _warm_robust(sc, warm, _WARM_BUDGET if budget is None else min(budget, _WARM_BUDGET), cancel)
        was_warm = res is not None
    if res is None:
        left = None if budget is None else max(budget - (time.perf_counter() - t0), 1e-3)
        res = robust_max_payload(sc, time_budget=left, cancel=cancel)
    rec = {"status": res.status, "message": res.message, "max_payload": float(res.payload),
           "payload_lower": float(res.details.get("lower_bound", _NAN)),
           "payload_upper": float(res.details.get("upper_bound", _NAN)), "warm": was_warm}
    return rec, res


def _warm_robust(sc, warm, budget: float | None, cancel=None):
    """The ε-continuation of robust mode started from the neighbouring point's solution at its last ε
    (its states and costates; the payload-sensitivity row restarted as t / tf), or None when it does not
    converge (the caller then runs the cold search).  Same stopping rule and verdict as the cold search,
    so the answer is as accurate; only the start differs."""
    from flexjoint.studies import payload as P

    try:
        sol, eps = warm.solution, _WARM_EPS * float(warm.details["eps"])
        if sol is None or not warm.success or sc.bounds != warm.solution.scenario.bounds:
            return None
        t0 = time.perf_counter()
        deadline = None if budget is None else t0 + budget
        tf = float(sc.tf)
        mesh = np.linspace(0.0, tf, 151)
        s = mesh / tf * float(sol.t[-1])
        Y = np.vstack([np.array([np.interp(s, sol.t, row) for row in np.vstack([sol.x, sol.costate])]),
                       (mesh / tf)[None, :]])
        problem = sc
        w2 = list(sc.W2)
        w2[sc.n:] = [max(w, 10.0) for w in w2[sc.n:]]  # robust mode's rate-weight floor (deflection rates)
        problem = sc.replace(W2=tuple(w2))
        ml = P._MaxLoad(problem, "flexible", eps, deadline, cancel=cancel)
        p = np.array([float(warm.payload)])
        start = P._Start(float(warm.payload), mesh, Y, eps, False, [])
        history: list = []
        walk = P._continuation(ml, start, mesh, Y, p, tol=3e-2, max_nodes=min(int(sc.max_nodes), _WARM_NODES),
                               rel_gap=1e-3,
                               shrink=0.7, max_steps=40, predictor=True, remesh=151, history=history,
                               progress=None, cancel=ml.cancel)
        if walk.best is None or walk.status is not Status.CONVERGED:
            return None
        res = P._robust_verdict(sc, "flexible", ml, start, walk, history)
        res.wall_time = time.perf_counter() - t0
        return res if res.status is Status.CONVERGED else None
    except Exception:  # noqa: BLE001 - a warm start is only an attempt: the cold search decides
        return None


def _fixed_record(sc, budget: float | None, cancel=None) -> dict:
    from flexjoint.solvers.solve import solve

    s = solve(sc, modified_law=False, time_budget=budget, samples=401, cancel=cancel)
    ok = s.t.size > 0 and s.success
    return {"status": s.status, "message": s.message,
            "cost": float(s.cost["total"]) if ok else _NAN,
            "peak_deflection": float(max(s.peak_deflection)) if ok else _NAN,
            "vibration_rms": float(s.vibration_rms) if ok else _NAN,
            "peak_torque": float(max(s.peak_torque)) if ok else _NAN}


def evaluate_chain(items: list, metric: str, check_direct: bool = False, budget: float | None = None,
                   point_budget: float | None = 60.0, warm: bool = True, cancel=None) -> list[dict]:
    """Compute the points of one chain in order (one worker's task).

    ``items``: ``(index, values, scenario)`` of consecutive grid points; each maximum-payload search is
    warm-started from the previous converged point of the chain when ``warm``.  ``budget``: seconds for
    the chain, ``point_budget`` for each point; ``cancel`` stops the running point and skips the rest
    (status CANCELLED).  Returns one dict per point (``index`` and the :class:`SweepPoint` result fields).
    """
    t_chain = time.perf_counter()
    out = []
    neighbour = None
    cancel = _probe(cancel)
    for index, values, sc in items:
        t0 = time.perf_counter()
        left = None if budget is None else budget - (t0 - t_chain)
        if cancelled(cancel):
            out.append({"index": index, "status": Status.CANCELLED, "message": message(Status.CANCELLED),
                        "wall_time": 0.0})
            continue
        if left is not None and left <= 0:
            out.append({"index": index, "status": Status.BUDGET, "message": message(Status.BUDGET),
                        "wall_time": 0.0})
            continue
        point_left = left if point_budget is None else (point_budget if left is None else min(point_budget, left))
        rec: dict = {"index": index}
        try:
            if metric == "max-payload":
                fields_, res = _robust_record(sc, point_left, neighbour if warm else None, cancel)
                rec.update(fields_)
                neighbour = res if res.success and res.solution is not None else neighbour
                if check_direct:
                    from flexjoint.studies.payload import max_payload
                    d = max_payload(sc, "direct", cancel=cancel)
                    rec["direct_max_payload"] = float(d.payload)
                    if not d.success:
                        rec["message"] += f"; direct check: {d.message}"
            else:
                rec.update(_fixed_record(sc, point_left, cancel))
        except ScenarioError as exc:  # e.g. a mesh cap beyond memory: this point's input
            rec.update(status=Status.FAILED, message=message(Status.FAILED, str(exc)))
        rec["wall_time"] = time.perf_counter() - t0
        rec["status"] = str(Status(rec["status"]))
        out.append(rec)
    return out


# ------------------------------------------------------------------------------------- executors
class ClusterError(RuntimeError):
    """The Dask cluster cannot be used (not installed, the scheduler does not answer); says what to do."""


def local_executor(workers: int = 2) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes (the default engine)."""
    return ProcessPoolExecutor(max_workers=max(1, int(workers)))


#: ``scheme://host:port`` of a scheduler: tcp or tls, a host name or IPv4 address (or [IPv6]), a port.
_ADDRESS = re.compile(r"(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252}[A-Za-z0-9])?):"
                      r"([0-9]{1,5})")


def scheduler_address(address) -> str:
    """``address`` (``tcp://host:8786``, ``tls://host:8786`` or ``host:8786``) as ``scheme://host:port``;
    :class:`ClusterError` naming what is wrong when it is not one (checked before any connection)."""
    text = address.strip() if isinstance(address, str) else ""
    if not text:
        raise ClusterError("the scheduler address is empty: give it like tcp://host:8786")
    match = _ADDRESS.fullmatch(text)
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        shown = text if len(text) <= 80 else text[:77] + "..."
        raise ClusterError(f"the scheduler address {shown!r} is not usable: give it like tcp://host:8786 "
                           "(tcp or tls, a host name or address, a port from 1 to 65535)")
    return f"{match.group(1) or 'tcp'}://{match.group(2)}:{int(match.group(3))}"


_CLIENTS: dict = {}


def _bounded_client_class(distributed):
    """``distributed.Client`` whose start, handshake included, ends within its ``timeout``: the
    library's own bounds the TCP connect but not the handshake read after it, so a port that accepts
    and never answers held ``Client()`` for good.  A start that fails closes the client and its loop
    thread at once (else its ``__del__`` waited 10 s on a half-made client and printed a traceback)."""
    if "class" not in _CLIENTS:
        import asyncio

        from dask.utils import parse_timedelta

        class BoundedClient(distributed.Client):
            async def _start(self, timeout=None, **kwargs):
                limit = parse_timedelta(timeout, "s") if isinstance(timeout, (str, int, float)) else None
                started = super()._start(timeout=timeout, **kwargs)
                return await (started if limit is None else asyncio.wait_for(started, limit))

            def start(self, **kwargs):
                try:
                    super().start(**kwargs)
                except BaseException:
                    self._abandon()
                    raise

            def _abandon(self):
                try:
                    self.close(timeout=2)
                except Exception:  # noqa: BLE001 - what is left of a client that never started
                    pass
                runner = getattr(self, "_loop_runner", None)
                if runner is not None:
                    try:
                        runner.stop()
                    except Exception:  # noqa: BLE001
                        pass

        _CLIENTS["class"] = BoundedClient
    return _CLIENTS["class"]


@contextmanager
def cluster_executor(address: str, timeout: float = 5.0) -> Iterator[Executor]:
    """A ``concurrent.futures`` executor on the Dask cluster whose scheduler is at ``address``
    (``tcp://host:8786``): ``distributed.Client(address).get_executor()``.

    Raises :class:`ClusterError` when ``distributed`` is missing (the ``cluster`` extra), the address is
    not one (checked before connecting), or the scheduler does not answer within ``timeout`` seconds —
    connection and handshake alike, so a port that accepts and stays silent is refused in time too.
    The client is closed on exit (within ``2 × timeout``).
    """
    address = scheduler_address(address)
    try:
        import distributed
    except ImportError:
        raise ClusterError("running on a cluster needs Dask's distributed package: "
                           "pip install 'flexjoint[cluster]'") from None
    try:
        client = _bounded_client_class(distributed)(address, timeout=f"{float(timeout)}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(
            f"the Dask scheduler at {address} did not answer within {timeout:g} s ({type(exc).__name__}): "
            "is `dask scheduler` running there, and can this machine reach its port?") from None
    except (ValueError, TypeError) as exc:
        raise ClusterError(f"the scheduler address {address!r} is not usable: {exc}; give it like "
                           "tcp://host:8786") from None
    try:
        yield client.get_executor(pure=False)
    finally:
        try:
            client.close(timeout=2 * float(timeout))
        except Exception:  # noqa: BLE001 - a scheduler gone silent: the client is dropped all the same
            pass


@contextmanager
def executor(scheduler: str | None = None, workers: int = 2) -> Iterator[Executor]:
    """The engine of a sweep: a Dask cluster's executor when ``scheduler`` is an address, else a local
    process pool of ``workers`` processes (shut down on exit)."""
    if scheduler:
        with cluster_executor(scheduler) as ex:
            yield ex
        return
    ex = local_executor(workers)
    try:
        yield ex
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def _worker_lost(exc: BaseException) -> bool:
    """A task that failed because its worker process died (not because of its input)."""
    if isinstance(exc, BrokenProcessPool):
        return True
    return type(exc).__name__ in ("KilledWorker", "CommClosedError", "FutureCancelledError")


def run_tasks(ex: Executor | None, tasks: dict, on_result: Callable[[Any, Any, BaseException | None], None], *,
              cancel=None, deadline: float | None = None, retries: int = RETRIES,
              renew: Callable[[], Executor] | None = None) -> Status | None:
    """Run ``tasks`` (``key -> (fn, args)``) on ``ex`` and call ``on_result(key, value, error)`` as each ends.

    A task whose worker died (a broken local pool, Dask's KilledWorker) is submitted again up to
    ``retries`` times — on a fresh executor from ``renew()`` when the pool itself broke; any other
    exception is handed to ``on_result`` as ``error``.  Returns None when every task ended, else the
    status it stopped with: CANCELLED (``cancel``, asked every :data:`POLL` s while tasks run, so a
    stop returns within about that long even when no task ends) or BUDGET (``deadline``, a
    ``time.perf_counter()`` instant); tasks not started are cancelled, running ones are left to the
    executor (:func:`in_process` executors get the same ``cancel`` inside their tasks).
    """
    created = []  # executors made here (shut down on return)
    if ex is None:
        ex = local_executor()
        created.append(ex)
        renew = renew or local_executor
    tries = {k: 0 for k in tasks}
    pending = dict(tasks)
    stop = None
    try:
        while pending and stop is None:
            futures = {}
            try:
                for k, (fn, args) in pending.items():
                    futures[ex.submit(fn, *args)] = k
            except (BrokenProcessPool, RuntimeError):
                if renew is None:
                    raise
                ex = renew()
                created.append(ex)
                continue
            pending = {}
            broken = False
            finished = 0
            running = set(futures)
            order = {f: i for i, f in enumerate(futures)}
            while running and stop is None:
                timeout = None if cancel is None else POLL
                if deadline is not None:
                    left = max(deadline - time.perf_counter(), 0.0)
                    timeout = left if timeout is None else min(timeout, left)
                ended, running = wait(running, timeout=timeout, return_when=FIRST_COMPLETED)
                for fut in sorted(ended, key=order.__getitem__):
                    k = futures[fut]
                    finished += 1
                    try:
                        value, error = fut.result(), None
                    except BaseException as exc:  # noqa: BLE001 - a failed task is a result too
                        value, error = None, exc
                    if error is not None and _worker_lost(error) and tries[k] < retries:
                        tries[k] += 1
                        pending[k] = tasks[k]
                        broken = broken or isinstance(error, BrokenProcessPool)
                        continue
                    on_result(k, value, error)
                    if cancelled(cancel):
                        stop = Status.CANCELLED
                        break
                    if deadline is not None and time.perf_counter() > deadline and finished < len(futures):
                        stop = Status.BUDGET
                        break
                if stop is None and running and cancelled(cancel):
                    stop = Status.CANCELLED
                elif stop is None and running and deadline is not None and time.perf_counter() >= deadline:
                    stop = Status.BUDGET
            if stop is not None:
                for f in futures:
                    f.cancel()
            elif broken and renew is not None:
                try:
                    ex.shutdown(wait=False, cancel_futures=True)
                except Exception:  # noqa: BLE001
                    pass
                ex = renew()
                created.append(ex)
            elif broken:
                for k in list(pending):  # a broken pool that is not ours: its tasks fail
                    on_result(k, None, BrokenProcessPool("the worker pool broke"))
                pending = {}
    finally:
        for e in created:
            e.shutdown(wait=False, cancel_futures=True)
    return stop


def in_process(ex: Executor | None) -> bool:
    """Whether ``ex`` runs its tasks in this process (a thread pool), so that a task may be handed
    the caller's ``cancel`` (an Event or a closure that another process could not use)."""
    return isinstance(ex, ThreadPoolExecutor)


def run_chains(kind: str, scenario, keys: tuple, axes: tuple, items: list, metric: str, *,
               fixed: list | None = None, check_direct: bool = False, executor: Executor | None = None,
               cache: PointCache | None = None, progress=None, cancel=None, time_budget: float | None = None,
               warm: bool = True, chain: int = CHAIN, point_budget: float | None = 60.0,
               details: dict | None = None) -> SweepResult:
    """The common driver of :func:`sweep` and :func:`flexjoint.studies.workspace.workspace_map`.

    ``items``: ``(index, values, scenario)`` to compute, in grid order; ``fixed``: points already decided
    (a map's unreachable points), reported first.  Cached points are taken from ``cache`` (default the
    process's :data:`MEMORY`); the others go to ``executor`` (default a local pool of 2 processes) in
    chains of up to ``chain`` consecutive points of one grid row.
    """
    if metric not in METRICS:
        raise ValueError(f"metric = {metric!r} is not allowed: choose one of {', '.join(METRICS)}")
    t0 = time.perf_counter()
    deadline = None if time_budget is None else t0 + float(time_budget)
    cache = MEMORY if cache is None else cache
    group = _group(metric, check_direct)
    fixed = list(fixed or ())
    total = len(items) + len(fixed)
    points: dict[tuple, SweepPoint] = {}
    done = 0
    values_of = {index: values for index, values, _ in items}
    key_of = {index: PointCache.key(group, sc) for index, _, sc in items}

    def report(point: SweepPoint) -> None:
        nonlocal done
        points[point.index] = point
        done += 1
        if progress is not None:
            progress(ProgressEvent(record=point, done=done, total=total))

    for p in fixed:
        report(p)
    todo = []
    for index, values, sc in items:
        hit = cache.get(key_of[index])
        if hit is not None:
            report(SweepPoint(index=index, values=values, cached=True, **hit))
        else:
            todo.append((index, values, sc))
    # chains: consecutive points of one row (the last index varies fastest)
    chains: list[list] = []
    for item in todo:
        last = chains[-1] if chains else None
        if (last and len(last) < max(1, chain) and last[-1][0][:-1] == item[0][:-1]
                and last[-1][0][-1] + 1 == item[0][-1]):
            last.append(item)
        else:
            chains.append([item])
    computed = 0

    def on_result(n, value, error):
        nonlocal computed
        if error is not None:
            text = message(Status.FAILED, f"the worker stopped: {type(error).__name__}: {error}")
            for index, values, _ in chains[n]:
                report(SweepPoint(index=index, values=values, status=Status.FAILED, message=text))
            return
        for rec in value:
            index = tuple(rec.pop("index"))
            point = SweepPoint(index=index, values=values_of[index], **rec)
            if not point.status.stopped:  # a point stopped by the budget or the user is not an answer
                computed += 1
                cache.put(key_of[index], {k: getattr(point, k) for k in _RESULT_FIELDS})
            report(point)

    stop = None
    if chains:
        budget = None if deadline is None else max(deadline - time.perf_counter(), 1e-3)
        own = executor is None
        ex = local_executor() if own else executor
        inner = cancel if in_process(ex) else None
        tasks = {n: (evaluate_chain, (c, metric, check_direct, budget, point_budget, warm, inner))
                 for n, c in enumerate(chains)}
        try:
            stop = run_tasks(ex, tasks, on_result, cancel=cancel, deadline=deadline,
                             renew=local_executor if own else None)
        finally:
            if own:
                ex.shutdown(wait=stop is None, cancel_futures=True)
    ordered = [points[i] for i in sorted(points)]
    if stop is None and any(p.status is Status.BUDGET for p in ordered):
        stop = Status.BUDGET
    answered = [p for p in ordered if p.reachable]
    ok = sum(p.success for p in answered)
    cached = sum(p.cached for p in ordered)
    detail = (f"{len(ordered)} of {total} points finished, {ok} converged"
              f"{f', {total - len(answered) - (total - len(ordered))} unreachable' if kind == 'map' else ''}; "
              f"{computed} computed, {cached} from the cache")
    if stop is not None:
        status = stop
    else:
        status = Status.CONVERGED if ok == len(answered) else Status.STALLED
    return SweepResult(kind=kind, keys=tuple(keys), axes=tuple(np.asarray(a, float) for a in axes), metric=metric,
                       points=ordered, status=status, message=message(status, detail), scenario=scenario,
                       wall_time=time.perf_counter() - t0,
                       details={"computed": computed, "cached": cached, "total": total, "chains": len(chains),
                                "check_direct": check_direct, "warm": warm, **(details or {})})


# --------------------------------------------------------------------------------------------- sweep
def sweep(scenario, key: str, values, key2: str | None = None, values2=None, *, metric: str = "max-payload",
          log: bool = False, check_direct: bool = False, executor: Executor | None = None,
          cache: PointCache | None = None, progress=None, cancel=None, time_budget: float | None = None,
          warm: bool = True, chain: int = CHAIN, point_budget: float | None = 60.0) -> SweepResult:
    """Sweep ``key`` over ``values`` (and ``key2`` over ``values2``: a 2-D grid, ``key2`` varying fastest).

    ``values``: a sequence of numbers or the text of :func:`grid_values` (``log`` applies to
    ``START:STOP:N``).  ``metric``: a key of :data:`METRICS`.  Bad input (a key that cannot be swept, an
    empty or too large grid, a value outside the key's range) raises ``ValueError`` (a
    :class:`ScenarioError` for the key or value) before anything runs.  See the module docstring.
    """
    if metric not in METRICS:
        raise ValueError(f"--metric {metric!r} is not allowed: choose one of {', '.join(METRICS)}")
    keys, axes, items = plan_sweep(scenario, key, values, key2, values2, log=log)
    return run_chains("sweep", scenario, tuple(keys), tuple(axes), items, metric, check_direct=check_direct,
                      executor=executor, cache=cache, progress=progress, cancel=cancel, time_budget=time_budget,
                      warm=warm, chain=chain, point_budget=point_budget)


def plan_sweep(scenario, key: str, values, key2: str | None = None, values2=None, *, log: bool = False):
    """The keys, grid axes and validated points ``(index, values, scenario)`` of a sweep; raises
    ``ValueError`` (a :class:`ScenarioError` for a key or value) for bad input, computing nothing."""
    keys = [check_key(scenario, key)]
    axes = [grid_values(values, log, name="--values")]
    if key2 is not None:
        k2 = check_key(scenario, key2)
        if k2 == keys[0]:
            raise ValueError(f"--key2 {k2} is the same key as --key: give two different keys")
        keys.append(k2)
        if values2 is None:
            raise ValueError("--values2 is missing: give the values of --key2")
        axes.append(grid_values(values2, log, name="--values2"))
    elif values2 is not None:
        raise ValueError("--values2 needs --key2")
    return keys, axes, sweep_scenarios(scenario, keys, axes)


def sweep_keys() -> list[str]:
    """The keys a sweep offers first (the app's choice): every numeric key of the arm, payload, gravity,
    bounds, weights Wp / Wv and motion; per-joint lists are swept alike on every joint."""
    out = []
    for key, spec in FIELD_SPECS.items():
        if key.split(".")[0] in ("solver", "search", "study"):
            continue
        if spec.size and "joint" not in spec.labels:
            continue
        out.append(key)
    return out


def point_from_record(record: dict) -> SweepPoint:
    """A :class:`SweepPoint` from its plain fields (as :func:`dataclasses.asdict` gives them)."""
    names = {f.name for f in fields(SweepPoint)}
    return SweepPoint(**{k: v for k, v in record.items() if k in names})


def point_record(point: SweepPoint) -> dict:
    return {k: (str(v) if isinstance(v, Status) else v) for k, v in asdict(point).items()}
