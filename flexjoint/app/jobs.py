"""Background jobs of the app: solves, payload searches and stiffness studies in worker processes.

One :class:`JobRunner` per server (the app keeps it with ``st.cache_resource``) holds a
:class:`concurrent.futures.ProcessPoolExecutor` of ``FLEXJOINT_WORKERS`` processes (default 2)
for single solves and a second one of ``FLEXJOINT_SEARCH_WORKERS`` (default 1; 0 = share the
first) for searches and studies, so that a long computation of one session never freezes the
pages of the others, and a few long searches never hold up everybody's solves.  Each worker
loads the compiled kernels once when it starts (:func:`_start_worker`).

``runner.submit(kind, scenario, **options)`` returns a :class:`Job` (``scenario`` a
:class:`~flexjoint.model.scenario.Scenario`, or TOML text):

================  ==============================================  ======================
kind              runs in the worker                              default time budget
================  ==============================================  ======================
``"solve"``       :func:`flexjoint.solvers.solve.solve`                   60 s
``"max_payload"`` :func:`flexjoint.studies.payload.max_payload` (method)  300 s
``"stiffness"``   :func:`flexjoint.studies.stiffness.stiffness_study`,    300 s (whole study)
                  its points one after another in the worker
``"sweep"``       :func:`flexjoint.studies.sweep.sweep` or                900 s (whole sweep)
                  :func:`flexjoint.studies.workspace.workspace_map`
                  (``mode="map"``), in the worker or on a Dask cluster
================  ==============================================  ======================

Identical submissions (same kind, same scenario up to its ``[meta]`` texts, same options) share
one job, so a scenario that thirty sessions solve is computed once; the map of jobs is bounded
(oldest finished jobs are forgotten first).  A scenario's key is its ``canonical_toml`` — the
same text the worker reads, so a submission costs one serialisation and one parse.  Failed,
cancelled and timed-out jobs are never shared: submitting again starts afresh.

``job.result(timeout)`` returns a :class:`JobResult` — never raises: its ``status`` is a
:class:`~flexjoint.status.Status`, the package result's own when the worker returned one, FAILED
for an exception in the worker or a worker that died, CANCELLED for a job stopped before it
started; ``message`` says it in words.  ``job.progress`` is readable at any time (the search steps or
study points received so far); ``job.cancel()`` stops a job within about a second, inside the step
that is running (every kind: the solvers ask the job's stop flag inside their loops, at most every
:data:`flexjoint.status.CANCEL_INTERVAL` s), and a job that has not started at once.  A single solve
or direct check gets its stop flag from the manager process when that is already running
(:meth:`JobRunner.warm_up` starts it); without one it can only be stopped before it starts.

Results cross the process boundary as plain picklable objects: the package's result dataclasses
with their scipy objects dropped (``Solution.sol = None``; see :func:`portable`).  Progress goes
through a multiprocessing manager's queue, whose process unpickles what it holds, so progress
records travel as builtin data only (:func:`_event_record`) and the manager imports no more of the
package than this module (standard library only), for its initializer.

**Lifetime and faults.** Workers and the manager exit within :data:`PARENT_POLL` seconds of their
server's death by any signal (:func:`_watch_parent`); the resource tracker follows once they are
gone.  A worker that dies breaks its pool: the job it ran ends FAILED ("the worker process stopped
unexpectedly"), and the next job starts a fresh pool.  A manager that dies is noticed by the next
job that needs progress (:meth:`JobRunner._channels`), which starts a fresh one; a job running at
that moment stops at its next step and ends FAILED with :data:`CHANNEL_LOST`.
"""
from __future__ import annotations

import enum
import hashlib
import multiprocessing
import os
import pickle
import queue
import threading
import time
from collections import OrderedDict
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Callable

from flexjoint.status import Status  # the standard library only

# Only the standard library at import time: a worker imports this module before its
# initializer runs, and the initializer limits the numeric libraries' threads first.

__all__ = ["JobRunner", "Job", "JobResult", "Progress", "KINDS", "DEFAULT_BUDGETS", "portable"]

#: Job kinds and the package function each runs.
KINDS = ("solve", "max_payload", "stiffness", "direct_check", "sweep", "explain")
#: Seconds a job of each kind may take unless ``time_budget`` says otherwise.
DEFAULT_BUDGETS = {"solve": 60.0, "max_payload": 300.0, "stiffness": 300.0, "direct_check": 120.0,
                   "sweep": 900.0, "explain": 60.0}


_MESSAGE_MAX = 300
#: Folders whose scripts a spawned worker never runs as its ``__main__`` (see
#: :func:`_install_spawn_guard`); filled from ``JobRunner(guard_dirs=...)``.
_GUARDED_DIRS: set[Path] = set()


@dataclass
class JobResult:
    """What a job produced.

    ``status`` is a :class:`~flexjoint.status.Status`: the package result's own (CONVERGED,
    INFEASIBLE, STALLED, BUDGET, CANCELLED…) when the worker returned one, else FAILED (an
    exception, a worker that died) or CANCELLED (stopped before it started).  ``message`` says
    what happened in plain language (never a traceback); ``value`` is the package's result — a
    :class:`~flexjoint.solvers.solve.Solution`, a :class:`~flexjoint.studies.payload.PayloadResult`,
    a :class:`~flexjoint.studies.stiffness.StiffnessStudy` or a
    :class:`~flexjoint.solvers.direct.DirectResult` (with ``sol`` dropped) — or None.
    """

    kind: str
    status: Status
    message: str
    value: Any = None
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        self.status = Status(self.status)

    @property
    def ok(self) -> bool:
        """The package returned a result (converged or not: see ``status``)."""
        return self.value is not None

    @property
    def shareable(self) -> bool:
        """A finished answer other sessions may reuse (not failed, cancelled or out of time)."""
        return self.value is not None and self.status not in (Status.FAILED, Status.CANCELLED, Status.BUDGET)


@dataclass(frozen=True)
class Progress:
    """What a running job has reported so far.

    ``steps``: every :class:`~flexjoint.studies.payload.SearchStep` (max_payload) or
    :class:`~flexjoint.studies.stiffness.StiffnessPoint` (stiffness; the rigid arm is the point with
    ``stiffness = inf``) received, oldest first.  ``done`` / ``total``: points finished and
    planned (stiffness; ``total`` is None for a search).  ``state``: ``"queued"`` (waiting for a
    worker), ``"running"`` or ``"finished"``.  ``elapsed``: seconds since submission.
    """

    state: str
    steps: tuple = ()
    done: int = 0
    total: int | None = None
    elapsed: float = 0.0

    @property
    def fraction(self) -> float | None:
        """``done / total`` when the total is known, else None."""
        return self.done / self.total if self.total else None


# ----------------------------------------------------------------------------- worker side
#: Seconds between two checks of a worker or manager process that its server is alive.
PARENT_POLL = 0.5


def _watch_parent(parent_pid: int, poll: float = PARENT_POLL) -> None:
    """Exit this process (at once, ``os._exit``) when the process ``parent_pid`` is gone.

    Runs as a daemon thread in every worker and in the manager (their initializers): when the
    server dies by any signal, even ``kill -9``, its children are re-parented and this notices
    within ``poll`` seconds, so no worker, manager — and, once they are gone, no resource
    tracker, which exits when the last holder of its pipe does — outlives its server.
    """
    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(3)
            time.sleep(poll)

    if os.getppid() != parent_pid:  # the server died while this process started
        os._exit(3)
    threading.Thread(target=watch, name="flexjoint-parent-watch", daemon=True).start()


def _start_manager_process(parent_pid: int) -> None:
    """Initializer of the manager process: exit with the server (:func:`_watch_parent`)."""
    _watch_parent(parent_pid)


def _start_worker(nice: int = 0, parent_pid: int | None = None) -> None:
    """Process initializer: exit with the server (``parent_pid``, see :func:`_watch_parent`),
    a lower scheduling priority (``nice``), one numeric thread per worker, then the kernels
    compiled once.

    The lower priority lets the server process — which answers every page of every session —
    go first when the cores are busy with solves.
    """
    if parent_pid is not None:
        _watch_parent(parent_pid)
    if nice > 0:
        try:
            os.nice(nice)
        except OSError:  # not allowed here: run at the normal priority
            pass
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from flexjoint.model.kernels import kernels
    kernels()
    # the modules the jobs run, imported now rather than on each worker's first job (~1 s)
    from flexjoint.studies import payload  # noqa: F401
    from flexjoint.files import presets  # noqa: F401
    from flexjoint.solvers import solve  # noqa: F401
    from flexjoint.studies import stiffness  # noqa: F401


def portable(obj: Any) -> Any:
    """``obj`` without the parts that cannot cross a process boundary.

    Drops ``Solution.sol`` (scipy's interpolant holds closures) — also of ``first_pass``, of a
    :class:`~flexjoint.studies.payload.PayloadResult`'s ``solution`` and inside ``details`` dicts — and
    leaves out any ``details`` entry that still does not pickle.
    """
    if not is_dataclass(obj) or isinstance(obj, type):
        return obj
    names = {f.name for f in fields(obj)}
    changes: dict[str, Any] = {}
    if "sol" in names:
        changes["sol"] = None
    for name in ("first_pass", "solution"):
        if name in names and getattr(obj, name) is not None:
            changes[name] = portable(getattr(obj, name))
    if "details" in names and isinstance(obj.details, dict):
        details = {}
        for key, value in obj.details.items():
            value = portable(value)
            try:
                pickle.dumps(value)
            except Exception:  # noqa: BLE001 - whatever does not pickle is left out
                continue
            details[key] = value
        changes["details"] = details
    return replace(obj, **changes) if changes else obj


def _builtin(value: Any) -> Any:
    """``value`` as plain Python data (NumPy scalars → float/int/bool, a
    :class:`~flexjoint.status.Status` → its text, tuples and lists kept)."""
    if isinstance(value, (tuple, list)):
        return type(value)(_builtin(v) for v in value)
    if isinstance(value, enum.Enum):
        return value.value
    item = getattr(value, "item", None)
    return item() if callable(item) and getattr(value, "ndim", None) == 0 else value


def _event_record(obj: Any) -> tuple[str, dict]:
    """A progress record (:class:`~flexjoint.studies.payload.SearchStep`, a stiffness point) as its class
    name and a dict of plain fields.

    The events go through the manager's queue, and the manager process unpickles what it holds:
    a package dataclass would make it import the whole package (numpy, scipy, the kernels) on a
    search's first step, ~0.7 s that the first search of every server waited for.
    """
    return type(obj).__name__, {f.name: _builtin(getattr(obj, f.name)) for f in fields(obj)}


def _from_record(record: tuple[str, dict]) -> Any:
    """The record of :func:`_event_record` as its object again (server side)."""
    from flexjoint.studies.payload import SearchStep
    from flexjoint.studies.stiffness import StiffnessPoint
    from flexjoint.studies.sweep import SweepPoint
    name, values = record
    cls = {"SearchStep": SearchStep, "StiffnessPoint": StiffnessPoint, "SweepPoint": SweepPoint}[name]
    return cls(**values)


#: The message of a job whose progress channel (the manager process) stopped while it ran.
CHANNEL_LOST = ("the worker's progress channel stopped (the job runner's manager process died), "
                "so this job could neither report progress nor be stopped; run it again")


class _Channel:
    """Whether this job's connection to the manager still works (one per job, in the worker)."""

    def __init__(self) -> None:
        self.lost = False


class _Events:
    """A job's progress queue with its :class:`_Channel`: what the runners below get as
    ``events`` and pass to :func:`_send`."""

    def __init__(self, queue: Any, channel: _Channel):
        self.queue, self.channel = queue, channel


def _send(events: Any, item: tuple, channel: _Channel | None = None) -> None:
    """Put a progress event (plain data only) on ``events`` (an :class:`_Events`, or a bare
    queue); a lost connection to the manager marks the channel."""
    if isinstance(events, _Events):
        events, channel = events.queue, events.channel
    if events is None or (channel is not None and channel.lost):
        return
    try:
        events.put(tuple(_event_record(v) if is_dataclass(v) else v for v in item))
    except Exception:  # noqa: BLE001 - the manager is gone: the job stops (see _work)
        if channel is not None:
            channel.lost = True


def _flag(cancel: Any, channel: _Channel | None = None) -> bool:
    """The user's stop flag; a manager that is gone stops the job too (nobody could stop it)."""
    if cancel is None:
        return False
    if channel is not None and channel.lost:
        return True
    try:
        return bool(cancel.is_set())
    except Exception:  # noqa: BLE001 - manager gone: nobody is left to ask for a stop
        if channel is not None:
            channel.lost = True
            return True
        return False


def _short(text: str) -> str:
    """``text`` on one line, at most a few hundred characters."""
    text = " ".join(text.split())
    return text if len(text) <= _MESSAGE_MAX else text[:_MESSAGE_MAX - 3] + "..."


def _plain(exc: BaseException) -> str:
    """One line about an unexpected exception: its kind and the start of its message."""
    text = _short(str(exc))
    what = type(exc).__name__
    if isinstance(exc, MemoryError):
        return "the computation ran out of memory; try a smaller mesh cap (solver.max_nodes)"
    return f"the computation stopped on an internal error ({what}{': ' + text if text else ''})"


def _run_solve(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    from flexjoint.solvers.certificate import certify
    from flexjoint.solvers.direct import solve_with_direct_start
    # a cold start that does not converge is tried again from the direct method's answer
    sol = solve_with_direct_start(sc, time_budget=budget, cancel=stop, **options)
    # Pontryagin's conditions, checked here where the collocation spline still is (it does not
    # cross the process boundary, see portable); the certificate itself does
    return replace(sol, certificate=certify(sol)) if sol.success else sol


def _run_max_payload(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    from flexjoint.studies.payload import max_payload
    # the search keeps its own time budget (and says so in its message); ``stop`` is the user's
    return max_payload(sc, progress=lambda event: _send(events, ("step", event.record)),
                       cancel=stop,
                       time_budget=budget, **options)


def _run_stiffness(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    from flexjoint.studies.stiffness import stiffness_study
    # The points run one after another here: the pool's other workers serve other sessions.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexjoint-study") as one:
        return stiffness_study(sc, executor=one, cancel=stop, time_budget=budget,
                               progress=lambda event: _send(events, ("point", event.done, event.total,
                                                                     event.record)),
                               **options)


def _run_direct_check(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    from flexjoint.solvers.direct import optimal_direct
    # the paper's problem without the eq. 24 ramps (the direct transcription has no ramps)
    return optimal_direct(sc.replace(ramp=0.0), cancel=stop, **options)


def _run_explain(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    """Why a solve failed: the maximum payload of the motion against the payload asked for."""
    from flexjoint.studies.explain import explain_failure
    return explain_failure(sc, time_budget=budget, cancel=stop, **options)


# -- sweeps and maps (flexjoint.studies.sweep / .workspace; pages/sweeps.py) ------------------------
#: The environment variable by which the server's operator gives the app a Dask cluster.
SCHEDULER_ENV = "FLEXJOINT_SCHEDULER"


def operator_scheduler() -> str | None:
    """The Dask scheduler the server's operator chose (``FLEXJOINT_SCHEDULER``, e.g. ``tcp://host:8786``),
    or None.  The app offers no other: a visitor may run a sweep on this cluster, never name an address
    (that would let any visitor make the server connect to any host and port)."""
    address = os.environ.get(SCHEDULER_ENV, "").strip()
    return address or None


def _run_sweep(sc: Any, options: dict, budget: float, events: Any, stop: Callable[[], bool]) -> Any:
    """A sweep (``mode="sweep"``: key, values, key2, values2, metric, log, check_direct) or a workspace
    map (``mode="map"``: grid, elbow).  Its points run one after another in this worker, or on the Dask
    cluster at ``scheduler`` when one is given."""
    from contextlib import nullcontext

    from flexjoint.studies.sweep import cluster_executor, sweep
    from flexjoint.studies.workspace import workspace_map
    options = dict(options)
    mode, scheduler = options.pop("mode", "sweep"), options.pop("scheduler", None)
    engine = cluster_executor(scheduler) if scheduler else nullcontext(
        ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexjoint-sweep"))
    with engine as ex:
        run = workspace_map if mode == "map" else sweep
        try:
            return run(sc, executor=ex, cancel=stop, time_budget=budget,
                       progress=lambda event: _send(events, ("point", event.done, event.total, event.record)),
                       **options)
        finally:
            if not scheduler:
                ex.shutdown(wait=False, cancel_futures=True)


#: kinds that report no progress and share the solve lane (seconds, not minutes)
_QUICK = ("solve", "direct_check")

_RUNNERS = {"solve": _run_solve, "max_payload": _run_max_payload, "stiffness": _run_stiffness,
            "direct_check": _run_direct_check, "sweep": _run_sweep, "explain": _run_explain}


def _work(kind: str, scenario_toml: str, options: dict, budget: float, events: Any, cancel: Any) -> JobResult:
    """Run one job in a worker; every failure becomes a :class:`JobResult` (never raises)."""
    t0 = time.perf_counter()
    channel = _Channel()

    def user_stop() -> bool:
        return _flag(cancel, channel)

    _send(events, ("started", os.getpid()), channel)
    try:
        from flexjoint.files.presets import scenario_from_toml_bytes
    except Exception as exc:  # noqa: BLE001 - a broken installation is a result too
        return JobResult(kind, Status.FAILED, _plain(exc), None, time.perf_counter() - t0)
    try:
        sc = scenario_from_toml_bytes(scenario_toml)
        value = _RUNNERS[kind](sc, dict(options), budget, _Events(events, channel), user_stop)
        if channel.lost:
            return JobResult(kind, Status.FAILED, CHANNEL_LOST, None, time.perf_counter() - t0)
        status, message = Status(value.status), value.message
        value = portable(value)
        pickle.dumps(value)  # fail here, as a result, rather than in the pool's result queue
        return JobResult(kind, status, message, value, time.perf_counter() - t0)
    except ValueError as exc:
        # bad input (a ScenarioError, or an argument the package refuses): by the package's rule its
        # message names the key or argument and what is allowed
        return JobResult(kind, Status.FAILED, _short(str(exc)), None, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 - an unexpected fault is a result too
        return JobResult(kind, Status.FAILED, _plain(exc), None, time.perf_counter() - t0)


# ----------------------------------------------------------------------------- server side
def _real_script() -> Path | None:
    """The script this process was started with (``sys.argv[0]``, absolute), or None (``-c``, REPL)."""
    import sys
    from multiprocessing import process
    arg = sys.argv[0] if sys.argv else ""
    if not arg or arg in ("-c", "-m", "-"):
        return None
    path = Path(arg)
    if not path.is_absolute() and process.ORIGINAL_DIR is not None:
        path = Path(process.ORIGINAL_DIR) / path
    try:
        return path.resolve()
    except OSError:
        return None


def _keeps_main(path: str) -> bool:
    """Whether a spawned worker may run ``path`` as its ``__main__`` (see :func:`_install_spawn_guard`)."""
    try:
        main = Path(path).resolve()
    except OSError:
        return False
    if main.parent in _GUARDED_DIRS:
        return False
    return main == _real_script()


def _install_spawn_guard(guard_dirs: tuple[str | Path, ...] = ()) -> None:
    """Keep worker processes from re-running a page script, or any main script but the real one.

    A process started with the "spawn" method re-executes the parent's ``__main__`` file
    (``init_main_from_path``) before working. Streamlit runs its app scripts (the router and
    the pages) as the module ``__main__`` — and an embedding program may set any file there —
    so a worker would run a page (or worse, whatever file that is) once more. The workers only
    need :mod:`flexjoint`: the step is dropped unless the path is the script this process really
    started with (``sys.argv[0]``), and always for a script in one of ``guard_dirs`` (Streamlit
    sets ``sys.argv[0]`` to the router script, so the app passes its folders here).

    ``guard_dirs`` are added to the process-wide set: the patch is installed once per process.
    """
    _GUARDED_DIRS.update(Path(d).resolve() for d in guard_dirs)
    from multiprocessing import spawn
    get = spawn.get_preparation_data
    if getattr(get, "_flexjoint_guard", False):
        return

    def get_preparation_data(name: str) -> dict:
        data = get(name)
        path = data.get("init_main_from_path")
        if path and not _keeps_main(path):
            del data["init_main_from_path"]
        return data

    get_preparation_data._flexjoint_guard = True  # type: ignore[attr-defined]
    spawn.get_preparation_data = get_preparation_data


def _scenario_text(scenario: Any) -> str:
    """What a job computes, as the text the worker reads: a Scenario's ``canonical_toml`` (its TOML
    without the ``[meta]`` texts, the key of every cache), or TOML text as given."""
    text = getattr(scenario, "canonical_toml", scenario)
    if not isinstance(text, str):
        raise ValueError(f"scenario = {type(scenario).__name__} is not allowed: give a Scenario or TOML text")
    return text


def _job_key(kind: str, scenario_toml: str, options: dict, budget: float) -> str:
    text = "\n".join([kind, repr(sorted((k, repr(v)) for k, v in options.items())), repr(budget),
                      scenario_toml])
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()


class Job:
    """One submitted computation, possibly shared by several sessions.

    Read ``job.progress`` and ``job.done()`` while it runs; ``job.result(timeout)`` gives the
    :class:`JobResult`.  ``job.cancel(owner)`` detaches ``owner`` and stops the job once no owner
    is left (``job.cancel()`` stops it at once).
    """

    def __init__(self, runner: JobRunner, key: str, kind: str, options: dict, budget: float,
                 events: Any, cancel_event: Any):
        self.key = key
        self.kind = kind
        self.options = dict(options)
        self.time_budget = budget
        self.submitted = time.time()
        self.future: Future | None = None
        self._runner = runner
        self._events = events
        self._cancel_event = cancel_event
        self._lock = threading.Lock()
        self._steps: list = []
        self._done = 0
        self._total: int | None = None
        self._owners: set = set()
        self._cancel_requested = False
        self._final: JobResult | None = None
        self._started = False
        self.worker_pid: int | None = None  # process id of the worker, once it reports (searches)
        self.ended: float | None = None

    # -- state
    def done(self) -> bool:
        """The job has a result (finished, failed or cancelled)."""
        return self.future is not None and self.future.done()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel_requested

    @property
    def progress(self) -> Progress:
        """What the worker has reported so far (see :class:`Progress`)."""
        self._drain()
        if self.done():
            state = "finished"
        elif self._started or (self._events is None and self.future is not None and self.future.running()):
            state = "running"
        else:
            state = "queued"
        with self._lock:
            return Progress(state=state, steps=tuple(self._steps), done=self._done, total=self._total,
                            elapsed=(self.ended or time.time()) - self.submitted)

    def _drain(self) -> None:
        if self._events is None:
            return
        with self._lock:
            while True:
                try:
                    event = self._events.get_nowait()
                except queue.Empty:
                    return
                except Exception:  # noqa: BLE001 - manager gone: no more progress
                    self._events = None
                    return
                if event[0] == "started":
                    self._started, self.worker_pid = True, event[1]
                elif event[0] == "step":
                    self._steps.append(_from_record(event[1]))
                elif event[0] == "point":
                    self._done, self._total = event[1], event[2]
                    self._steps.append(_from_record(event[3]))

    # -- result
    def result(self, timeout: float | None = None) -> JobResult | None:
        """The :class:`JobResult`, waiting at most ``timeout`` seconds (None: until it ends).

        Returns None if the job is still running after ``timeout``; never raises.
        """
        if self._final is not None:
            return self._final
        try:
            res = self.future.result(timeout)
        except FutureTimeout:
            return None
        except CancelledError:
            res = JobResult(self.kind, Status.CANCELLED, "stopped before it started", None, 0.0)
        except BrokenProcessPool:
            res = JobResult(self.kind, Status.FAILED, "the worker process stopped unexpectedly (out of memory?); "
                            "run it again", None, self._elapsed())
        except Exception as exc:  # noqa: BLE001 - e.g. a result that could not be sent back
            res = JobResult(self.kind, Status.FAILED, _plain(exc), None, self._elapsed())
        if not isinstance(res, JobResult):
            res = JobResult(self.kind, Status.FAILED, "the worker returned no result", None, self._elapsed())
        self._drain()
        self._final = res
        if not res.shareable:
            self._runner._forget(self)
        return res

    def _elapsed(self) -> float:
        return (self.ended or time.time()) - self.submitted

    # -- stop
    def cancel(self, owner: Any = None) -> bool:
        """Stop the job: at once if it has not started, else within about a second, inside the
        running step (a solve or direct check only with a stop flag: see the module docstring).

        With ``owner`` (e.g. a session id given to :meth:`JobRunner.submit`): detach that owner
        and stop only if no other owner remains.  Returns whether a stop was requested.
        """
        with self._lock:
            if owner is not None:
                self._owners.discard(owner)
                if self._owners:
                    return False
            self._cancel_requested = True
        if self.future is not None:
            self.future.cancel()
        if self._cancel_event is not None:
            try:
                self._cancel_event.set()
            except Exception:  # noqa: BLE001 - manager gone: the worker cannot be told
                pass
        self._runner._forget(self)
        return True

    def _finished(self, _future: Future) -> None:
        self.ended = time.time()

    def __repr__(self) -> str:
        return f"<Job {self.kind} {self.key[:10]} {self.progress.state}>"


class JobRunner:
    """A process pool shared by every session of the server, with a bounded map of jobs.

    Parameters
    ----------
    workers : worker processes (default ``FLEXJOINT_WORKERS``, else 2).
    search_workers : worker processes of a second pool for searches and studies (default
        ``FLEXJOINT_SEARCH_WORKERS``, else 1), so that long searches never hold up the single
        solves of other sessions; 0 runs everything in the one pool of ``workers``.
    max_jobs : jobs remembered for sharing (finished ones are forgotten oldest first).
    budgets : default time budgets by kind, seconds (see :data:`DEFAULT_BUDGETS`).
    max_tasks_per_child : a worker is replaced after this many jobs (bounds its memory).
    worker_nice : niceness added to the workers (default ``FLEXJOINT_WORKER_NICE``, else 5), so
        that the server's own process, which serves the pages, goes first on busy cores.
    guard_dirs : folders whose scripts a worker must never run as its ``__main__`` — a program
        that runs its scripts as ``__main__`` (Streamlit: the router and the pages) passes their
        folders.  Whatever is passed, a worker runs no ``__main__`` but the script the process
        was started with (``sys.argv[0]``); see :func:`_install_spawn_guard`.
    """

    def __init__(self, workers: int | None = None, *, search_workers: int | None = None, max_jobs: int = 64,
                 budgets: dict[str, float] | None = None, max_tasks_per_child: int = 100,
                 worker_nice: int | None = None, guard_dirs: tuple[str | Path, ...] = ()):
        if workers is None:
            workers = int(os.environ.get("FLEXJOINT_WORKERS", "2"))
        if search_workers is None:
            search_workers = int(os.environ.get("FLEXJOINT_SEARCH_WORKERS", "1"))
        self.workers = max(1, int(workers))
        self.search_workers = max(0, int(search_workers))
        self.max_jobs = max(1, int(max_jobs))
        self.budgets = {**DEFAULT_BUDGETS, **(budgets or {})}
        self._max_tasks = max_tasks_per_child
        if worker_nice is None:
            worker_nice = int(os.environ.get("FLEXJOINT_WORKER_NICE", "5"))
        self.worker_nice = max(0, int(worker_nice))
        self.guard_dirs = tuple(Path(d).resolve() for d in guard_dirs)
        self._lock = threading.RLock()
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._ctx = multiprocessing.get_context("spawn")
        self._pools: dict[str, ProcessPoolExecutor] = {}   # lane ("solve" / "search") -> pool
        self._manager: Any = None
        self._closed = False
        self._warmed = False

    # -- resources
    def _lane(self, kind: str) -> str:
        return "search" if kind not in _QUICK and self.search_workers > 0 else "solve"

    def _executor(self, lane: str = "solve") -> ProcessPoolExecutor:
        pool = self._pools.get(lane)
        if pool is None:
            _install_spawn_guard(self.guard_dirs)
            size = self.workers if lane == "solve" else self.search_workers
            pool = self._pools[lane] = ProcessPoolExecutor(max_workers=size, mp_context=self._ctx,
                                                           initializer=_start_worker,
                                                           initargs=(self.worker_nice, os.getpid()),
                                                           max_tasks_per_child=self._max_tasks)
        return pool

    def _start_manager(self) -> Any:
        """The manager process that holds the progress queues and cancel flags (started once,
        and again after it died: see :meth:`_channels`).  It exits with the server
        (:func:`_watch_parent`)."""
        with self._lock:
            if self._manager is None and not self._closed:
                from multiprocessing.managers import SyncManager
                _install_spawn_guard(self.guard_dirs)
                manager = SyncManager(ctx=self._ctx)
                manager.start(_start_manager_process, (os.getpid(),))
                self._manager = manager
            return self._manager

    @property
    def manager_pid(self) -> int | None:
        """The process id of the manager process, or None before it starts."""
        process = getattr(self._manager, "_process", None)
        return getattr(process, "pid", None)

    def _drop_manager(self, manager: Any) -> None:
        """Forget a manager that stopped answering (and make sure its process is gone)."""
        with self._lock:
            if self._manager is manager:
                self._manager = None
        process = getattr(manager, "_process", None)
        try:
            if process is not None and process.is_alive():
                process.kill()
            if process is not None:
                process.join(1.0)
        except Exception:  # noqa: BLE001 - it is gone either way
            pass

    def _channels(self) -> tuple[Any, Any]:
        """A progress queue and a cancel flag that the workers can reach (manager proxies).

        A manager that died (killed, out of memory) is noticed here, by its process or by a
        refused connection, at the next job: a fresh one is started and the job gets channels
        on it, so progress and Stop work again.
        """
        for attempt in (1, 2):
            manager = self._start_manager()
            if manager is None:
                raise RuntimeError("the job runner has been shut down")
            process = getattr(manager, "_process", None)
            if process is not None and not process.is_alive():
                self._drop_manager(manager)
                continue
            try:
                return manager.Queue(), manager.Event()
            except Exception:  # noqa: BLE001 - EOFError, ConnectionRefusedError, BrokenPipeError…
                self._drop_manager(manager)
                if attempt == 2:
                    raise
        raise RuntimeError("the job runner's manager process could not be started")

    def _start_manager_quietly(self) -> None:
        try:
            self._start_manager()
        except Exception:  # noqa: BLE001 - the first search starts it, or runs without progress
            pass

    def warm_up(self) -> None:
        """Start the workers now (each compiles the kernels) instead of on the first job, and
        the manager process in the background (0.2–0.7 s that the first search would wait for).

        Cheap to call on every page view: only the first call does anything.
        """
        with self._lock:
            if self._warmed or self._closed:
                return
            self._warmed = True
            try:
                pools = [(self._executor(lane), size) for lane, size in
                         (("solve", self.workers), ("search", self.search_workers)) if size]
                for pool, size in pools:
                    for _ in range(size):
                        pool.submit(os.getpid)
            except Exception:
                self._warmed = False  # a worker that could not start: the next call (or job) tries again
                raise
        threading.Thread(target=self._start_manager_quietly, name="flexjoint-manager", daemon=True).start()

    # -- jobs
    def submit(self, kind: str, scenario: Any, *, time_budget: float | None = None,
               owner: Any = None, **options: Any) -> Job:
        """Start a job, or join the identical one that is running or has finished.

        Parameters
        ----------
        kind : "solve", "max_payload", "stiffness" or "direct_check" (the paper's problem by
            direct transcription, :func:`flexjoint.solvers.direct.optimal_direct`).
        scenario : a :class:`~flexjoint.model.scenario.Scenario` (its ``canonical_toml`` is the job's
            key and what the worker reads), or TOML text (read by the worker as given; an invalid
            text comes back as a FAILED result naming the key).
        time_budget : seconds (default :data:`DEFAULT_BUDGETS` of the kind).
        owner : who asks (e.g. a session id), for :meth:`Job.cancel`.
        **options : passed to the package function — solve: ``modified_law``, ``ramp``,
            ``ramp_passes``, ``samples``…; max_payload: ``method`` ("robust" by default);
            stiffness: ``k_values``.  Values must pickle.  What is computed is varied through the
            scenario (``sc.replace(payload=…)``), never through options.

        Raises
        ------
        ValueError
            An unknown ``kind`` (a programming error; input errors come back as results).
        """
        if kind not in KINDS:
            raise ValueError(f"kind = {kind!r} is not allowed: choose one of {', '.join(KINDS)}")
        budget = float(self.budgets[kind] if time_budget is None else time_budget)
        scenario_toml = _scenario_text(scenario)
        key = _job_key(kind, scenario_toml, options, budget)
        with self._lock:
            if self._closed:
                raise RuntimeError("the job runner has been shut down")
            job = self._jobs.get(key)
            if job is not None and (job.cancel_requested or (job.done() and not job.result(0).shareable)):
                job = None
            if job is None:
                job = self._start(key, kind, scenario_toml, options, budget)
                self._jobs[key] = job
                self._trim()
            self._jobs.move_to_end(key)
            if owner is not None:
                with job._lock:
                    job._owners.add(owner)
            return job

    def _quick_flag(self) -> Any:
        """A stop flag for a quick job (solve, direct check), from the manager only if it is running
        already: a quick job never waits for the manager to start (0.2–0.7 s; it is started in the
        background instead, for the next one).  None when there is no manager."""
        manager = self._manager
        if manager is None:
            if not self._closed:
                threading.Thread(target=self._start_manager_quietly, name="flexjoint-manager", daemon=True).start()
            return None
        process = getattr(manager, "_process", None)
        if process is not None and not process.is_alive():
            return None
        try:
            return manager.Event()
        except Exception:  # noqa: BLE001 - the manager stopped answering: the job runs without a stop flag
            return None

    def _start(self, key: str, kind: str, scenario_toml: str, options: dict, budget: float) -> Job:
        events = cancel = None
        if kind not in _QUICK:
            try:
                events, cancel = self._channels()
            except Exception:  # noqa: BLE001 - no manager: the job runs without progress or stop
                events = cancel = None
        else:
            cancel = self._quick_flag()
        job = Job(self, key, kind, options, budget, events, cancel)
        args = (_work, kind, scenario_toml, dict(options), budget, events, cancel)
        try:
            future = self._executor(self._lane(kind)).submit(*args)
        except (BrokenProcessPool, RuntimeError):
            # a worker died (killed, out of memory) and broke the pool — the pool notices at
            # once, by the dead process's sentinel: start a fresh one
            broken = self._pools.pop(self._lane(kind), None)
            if broken is not None:
                broken.shutdown(wait=False, cancel_futures=True)
            future = self._executor(self._lane(kind)).submit(*args)
        job.future = future
        future.add_done_callback(job._finished)
        return job

    def _trim(self) -> None:
        """Forget the oldest finished jobs beyond ``max_jobs`` (running ones are kept)."""
        excess = len(self._jobs) - self.max_jobs
        if excess <= 0:
            return
        for key in [k for k, j in self._jobs.items() if j.done()][:excess]:
            del self._jobs[key]

    def _forget(self, job: Job) -> None:
        with self._lock:
            if self._jobs.get(job.key) is job:
                del self._jobs[job.key]

    def jobs(self) -> list[Job]:
        """The jobs remembered now, oldest first."""
        with self._lock:
            return list(self._jobs.values())

    def shutdown(self, wait: bool = False) -> None:
        """Stop every job and the worker processes."""
        with self._lock:
            self._closed = True
            jobs = list(self._jobs.values())
            self._jobs.clear()
        for job in jobs:
            job.cancel()
        for pool in list(self._pools.values()):
            pool.shutdown(wait=wait, cancel_futures=True)
        self._pools.clear()
        if self._manager is not None:
            try:
                self._manager.shutdown()
            except Exception:  # noqa: BLE001
                pass

    def __enter__(self) -> JobRunner:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.shutdown(wait=True)
