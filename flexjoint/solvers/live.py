"""Live re-solves: each slider change solved at once, warm-started from the nearest solved neighbour.

A lecturer drags the payload, the stiffness or the final time; every position is a new scenario of
the same *family* — the scenarios that differ only in the live keys (:data:`LIVE_KEYS`).
:class:`LiveSolver` remembers the last solved scenarios of each family and starts each new solve
from the nearest of them (:func:`distance`): its mesh and all unknowns as the guess, and, with the
eq. 24 ramps, its converged ramp end values as the start of the re-solves (so one or two
re-solves instead of four).  :meth:`LiveSolver.expected_time` says how long the nearest
neighbour's solve took, so the app can decide to solve in its own process (quick) or hand the
solve to a worker and show "solving …" meanwhile.  :meth:`LiveSolver.prefetch` solves the positions
likely to come next (a slider's next step either way) in a background thread while the last answer
is on screen; a :meth:`LiveSolver.solve` of one of them waits for it instead of solving it twice.
"""
from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

from flexjoint.solvers.solve import Solution, solve
from flexjoint.status import Status

__all__ = ["LIVE_KEYS", "LiveResult", "LiveSolver", "distance", "family_key"]

#: The dotted keys a live change may touch; every other key defines the family.
LIVE_KEYS = ("payload.mass", "arm.k", "motion.tf", "weights.W1", "weights.W2")
_META = "meta"


def family_key(scenario) -> str:
    """The scenario without its live keys (and without its name and title), as a canonical text."""
    tables = scenario.to_toml_dict()
    out = {}
    for table, values in tables.items():
        if table == _META:
            continue
        kept = {k: v for k, v in values.items() if f"{table}.{k}" not in LIVE_KEYS}
        out[table] = kept
    return json.dumps(out, sort_keys=True, default=str)


def distance(a, b) -> float:
    """How far apart two scenarios of one family are: relative payload change, log stiffness
    change per joint, relative final-time change, and 1 for another weighting."""
    d = abs(a.payload - b.payload) / max(1.0, abs(a.payload), abs(b.payload))
    d += sum(abs(math.log(x / y)) for x, y in zip(a.k, b.k))
    d += abs(a.tf - b.tf) / max(a.tf, b.tf)
    d += 0.0 if (a.W1, a.W2) == (b.W1, b.W2) else 1.0
    return d


@dataclass(frozen=True)
class LiveResult:
    """A live solve: the ``solution``, the ``neighbour`` scenario it was warm-started from (None:
    cold), the ``distance`` to it, and the wall time of the whole call (s)."""

    solution: Solution
    neighbour: object | None
    distance: float
    wall_time: float

    @property
    def warm(self) -> bool:
        return self.neighbour is not None


class LiveSolver:
    """Warm-started solves of nearby scenarios; thread-safe (one per app server, or per session).

    ``capacity``: solved scenarios remembered (least recently used dropped first).
    """

    def __init__(self, capacity: int = 48):
        self.capacity = int(capacity)
        # canonical TOML -> (family key, scenario, solution, cost): the family is worked out once,
        # when a solution is remembered, not for every entry on every slider step
        self._memory: OrderedDict[str, tuple[str, object, Solution, float]] = OrderedDict()
        self._lock = threading.Lock()
        # solving ahead (prefetch): the scenarios asked for and not started, the ones being solved
        # (canonical TOML; waited for on ``_wake``), the ones solved ahead and not asked for since, the thread
        self._ahead: list[tuple[object, float | None]] = []
        self._inflight: set[str] = set()
        self._solved_ahead: set[str] = set()
        self._wake = threading.Condition(self._lock)
        self._thread: threading.Thread | None = None
        self._not_before = 0.0

    def __len__(self) -> int:
        return len(self._memory)

    def nearest(self, scenario) -> tuple[object, Solution, float] | None:
        """The remembered converged scenario of the same family nearest to ``scenario``."""
        near = self._nearest(scenario)
        return None if near is None else near[:3]

    def _nearest(self, scenario) -> tuple[object, Solution, float, float] | None:
        """:meth:`nearest` and the cost of its solve (see :meth:`expected_time`)."""
        fam = family_key(scenario)
        best = None
        with self._lock:
            items = list(self._memory.values())
        for family, sc, sol, cost in items:
            if family != fam:
                continue
            d = distance(sc, scenario)
            if best is None or d < best[2]:
                best = (sc, sol, d, cost)
        return best

    def expected_time(self, scenario) -> float | None:
        """How long the nearest neighbour's solve took (s), or None without one (a cold solve).

        For a solve of this solver, the processor time of its thread: what the problem costs, not
        what other threads of the process took from it meanwhile (a server deriving the model in
        the background, other sessions' runs), which would send the next quick solve to a worker;
        for a solution solved elsewhere and remembered here, its wall time."""
        near = self._nearest(scenario)
        return None if near is None else near[3]

    def cached(self, scenario) -> Solution | None:
        """The solution of exactly ``scenario`` if it was solved before."""
        with self._lock:
            hit = self._memory.get(scenario.canonical_toml)
            if hit is not None:
                self._memory.move_to_end(scenario.canonical_toml)
            return None if hit is None else hit[2]

    def solve(self, scenario, *, time_budget: float | None = None, cancel=None) -> LiveResult:
        """Solve ``scenario``, warm from the nearest neighbour; a converged result is remembered.
        A scenario being solved ahead (:meth:`prefetch`) is waited for, not solved twice.

        ``cancel`` (an Event or ``callable() -> bool``, e.g. "a newer slider position came") stops the
        solve inside its collocation loop (status CANCELLED, no cold retry)."""
        t0 = time.perf_counter()
        key = scenario.canonical_toml
        with self._lock:
            waited = key in self._inflight
            while key in self._inflight:
                left = None if time_budget is None else time_budget - (time.perf_counter() - t0)
                if left is not None and left <= 0:
                    break
                self._wake.wait(left)
        if waited:
            hit = self.cached(scenario)
            if hit is not None:
                return LiveResult(hit, scenario, 0.0, time.perf_counter() - t0)
        return self._solve_now(scenario, time_budget=time_budget, cancel=cancel)

    def _solve_now(self, scenario, *, time_budget: float | None = None, cancel=None) -> LiveResult:
        t0, cpu0 = time.perf_counter(), time.thread_time()
        hit = self.cached(scenario)
        if hit is not None:
            return LiveResult(hit, scenario, 0.0, time.perf_counter() - t0)
        near = self.nearest(scenario)
        if near is None:
            sol = solve(scenario, time_budget=time_budget, cancel=cancel)
            neighbour, d = None, math.inf
        else:
            neighbour, guess, d = near
            start = guess.ramp_values if (scenario.ramp > 0 and guess.ramp_values is not None
                                          and neighbour.ramp == scenario.ramp) else None
            sol = solve(scenario, guess=guess, ramp_start=start, time_budget=time_budget, cancel=cancel)
            if not sol.success and sol.status is not Status.CANCELLED:  # a far neighbour can mislead: try cold
                left = None if time_budget is None else time_budget - (time.perf_counter() - t0)
                if left is None or left > 0:
                    cold = solve(scenario, time_budget=left, cancel=cancel)
                    if cold.success:
                        sol, neighbour, d = cold, None, math.inf
        if sol.success:
            self.remember(scenario, sol, cost=time.thread_time() - cpu0)
        return LiveResult(sol, neighbour, d, time.perf_counter() - t0)

    def remember(self, scenario, solution: Solution, cost: float | None = None) -> None:
        """Keep a converged ``solution`` of ``scenario`` as a future neighbour; ``cost``: the
        seconds its solve took (its wall time if None, e.g. solved on a worker)."""
        if not solution.success:
            return
        cost = float(solution.wall_time if cost is None else cost)
        with self._lock:
            self._memory[scenario.canonical_toml] = (family_key(scenario), scenario, solution, cost)
            self._memory.move_to_end(scenario.canonical_toml)
            while len(self._memory) > self.capacity:
                self._memory.popitem(last=False)

    # ------------------------------------------------------------------ solving ahead
    def prefetch(self, scenarios, *, time_budget: float | None = 5.0, delay: float = 0.0) -> int:
        """Solve ``scenarios`` ahead, one after another, in a background thread of this solver: the
        positions a lecturer is likely to ask for next (a slider's next step either way), solved
        while the last answer is on screen.  The ones asked for earlier and not started yet are
        dropped (the slider has moved on).  ``delay``: seconds before the first of them starts (the
        asking thread's own work, e.g. sending its answer to the browser, goes first: a solve beside
        it would share the interpreter with it).  Returns how many were queued (those not in the
        memory and not being solved).  The thread is a daemon: it ends with the process."""
        with self._lock:
            self._not_before = time.monotonic() + max(0.0, float(delay))
            self._ahead = [(sc, time_budget) for sc in scenarios
                           if sc.canonical_toml not in self._memory and sc.canonical_toml not in self._inflight]
            if self._ahead and (self._thread is None or not self._thread.is_alive()):
                self._thread = threading.Thread(target=self._solve_ahead, name="flexjoint-live-ahead",
                                                daemon=True)
                self._thread.start()
            self._wake.notify_all()      # the thread ahead, not (only) a waiter of idle() or solve()
            return len(self._ahead)

    def solved_ahead(self, scenario) -> bool:
        """Whether ``scenario``'s remembered solution was solved ahead and not asked for before
        (the first ask answers True, later ones False)."""
        with self._lock:
            key = scenario.canonical_toml
            if key in self._solved_ahead:
                self._solved_ahead.discard(key)
                return key in self._memory
            return False

    def idle(self, timeout: float | None = None) -> bool:
        """Wait until nothing is queued or being solved ahead; returns whether it is so."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._lock:
            while self._ahead or self._inflight:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._wake.wait(left)
            return True

    def _solve_ahead(self) -> None:
        while True:
            with self._lock:
                while not self._ahead:
                    if not self._wake.wait(timeout=60.0) and not self._ahead:
                        self._thread = None          # idle for a minute: the thread ends
                        return
                wait = self._not_before - time.monotonic()
                if wait > 0:
                    self._wake.wait(wait)            # then look again: a newer ask may have come
                    continue
                scenario, budget = self._ahead.pop(0)
                key = scenario.canonical_toml
                if key in self._memory or key in self._inflight:
                    continue
                self._inflight.add(key)
            try:
                r = self._solve_now(scenario, time_budget=budget)
                if r.solution.success:
                    with self._lock:
                        self._solved_ahead.add(key)
            except Exception:  # noqa: BLE001 - solving ahead is a guess: a failure only costs the ask
                pass
            finally:
                with self._lock:
                    self._inflight.discard(key)
                    self._wake.notify_all()
