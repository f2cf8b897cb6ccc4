"""One status vocabulary for every result, one progress-callback shape, one meaning of a time budget.

Every result of the package — :class:`~flexjoint.solvers.solve.Solution`,
:class:`~flexjoint.solvers.direct.DirectResult`, :class:`~flexjoint.studies.payload.PayloadResult`,
:class:`~flexjoint.studies.stiffness.StiffnessStudy` and the app's job results — carries a
:class:`Status`.  Callers branch on it; they never read the words of a message.  A message is made
from the status (:func:`message`): its first words are the status's own (``"converged: …"``,
``"stopped: the time budget ran out …"``), the rest is the detail of that case.

===============  ==========================================================================
status           meaning
===============  ==========================================================================
``CONVERGED``    the method met its tolerances: the result is an answer
``INFEASIBLE``   the question has no answer: no admissible motion (e.g. not even at 0 kg)
``BUDGET``       the time budget ran out; the result holds what was found so far
``CANCELLED``    stopped by the user; the result holds what was found so far
``STALLED``      the method stopped short of an answer (mesh cap, singular Newton matrix,
                 a continuation that could not go on, a method that could not start)
``FAILED``       the computation broke (NaN, an internal error, a worker that died)
===============  ==========================================================================

Progress
    Every long computation takes ``progress=callable(event)`` with one :class:`ProgressEvent`:
    ``event.record`` is what just finished (a search step, a study point), ``event.done`` how many
    have finished, ``event.total`` how many are planned (None when unknown, as in a search).

Time budget
    ``time_budget`` is always wall-clock seconds for the *whole* call (a solve with its eq. 24
    passes, a whole search, a whole study).  When it runs out the call returns — never raises —
    with status ``BUDGET`` and what it has.

Cancel
    Every long computation takes ``cancel``: an Event-like object (``cancel.is_set()``) or a
    ``callable() -> bool``; once it says stop, the call returns — never raises — with status
    ``CANCELLED`` and what it has.  It is asked inside the running step too (every right-hand-side
    evaluation of a collocation solve, every IPOPT iteration), through a :class:`CancelProbe` that
    asks at most once per :data:`CANCEL_INTERVAL` seconds: a multiprocessing manager's Event costs
    an inter-process round trip per question.

Only the standard library is imported here: the app's job runner passes statuses and progress
records between processes, and a process that only relays them must not import numpy or scipy.
"""
from __future__ import annotations

import enum
import time
from dataclasses import dataclass
from typing import Any

__all__ = ["Status", "ProgressEvent", "message", "cancelled", "CancelProbe", "CANCEL_INTERVAL"]

#: Least wall time, in seconds, between two questions of a :class:`CancelProbe` to its ``cancel``.
CANCEL_INTERVAL = 0.05


class Status(str, enum.Enum):
    """What became of a computation (see the module docstring)."""

    CONVERGED = "converged"
    INFEASIBLE = "infeasible"
    BUDGET = "budget"
    CANCELLED = "cancelled"
    STALLED = "stalled"
    FAILED = "failed"

    @property
    def success(self) -> bool:
        """Only a converged computation is an answer."""
        return self is Status.CONVERGED

    @property
    def stopped(self) -> bool:
        """Stopped from outside (budget or user) before it ended by itself."""
        return self in (Status.BUDGET, Status.CANCELLED)

    @property
    def lead(self) -> str:
        """The first words of every message with this status."""
        return _LEADS[self]

    def __str__(self) -> str:  # "converged", not "Status.CONVERGED", in f-strings and tables
        return self.value


_LEADS = {
    Status.CONVERGED: "converged",
    Status.INFEASIBLE: "infeasible",
    Status.BUDGET: "stopped: the time budget ran out",
    Status.CANCELLED: "stopped by the user",
    Status.STALLED: "did not converge",
    Status.FAILED: "failed",
}


def message(status: Status, detail: str = "") -> str:
    """The message of a result: the status's lead, then the detail of this case."""
    lead = Status(status).lead
    detail = detail.strip()
    return f"{lead}: {detail}" if detail else lead


@dataclass(frozen=True)
class ProgressEvent:
    """What a ``progress`` callback receives (the one shape of every callback in the package).

    Attributes
    ----------
    record : object
        What just finished: a :class:`~flexjoint.studies.payload.SearchStep` (a payload tried, or
        one step of the robust continuation) or a :class:`~flexjoint.studies.stiffness.StiffnessPoint`.
    done : int
        How many records have finished so far, this one included.
    total : int or None
        How many are planned, when that is known (a study), else None (a search).
    """

    record: Any
    done: int
    total: int | None = None

    @property
    def fraction(self) -> float | None:
        """``done / total`` when the total is known, else None."""
        return self.done / self.total if self.total else None


def cancelled(cancel: Any) -> bool:
    """Whether ``cancel`` (None, an Event-like with ``is_set()``, or a ``callable() -> bool``) says stop.

    A :class:`CancelProbe` is asked at once (:meth:`CancelProbe.now`): this is the check between two
    steps, which must not miss a stop that came a moment ago."""
    if cancel is None:
        return False
    if isinstance(cancel, CancelProbe):
        return cancel.now()
    if hasattr(cancel, "is_set"):
        return bool(cancel.is_set())
    return bool(cancel())


class CancelProbe:
    """``cancel`` asked at most once per ``interval`` seconds of wall time (default
    :data:`CANCEL_INTERVAL`, read when the probe is made); once it said stop, the probe says stop
    for good without asking again.

    ``probe()`` is cheap enough for every right-hand-side evaluation of a solve: between two
    questions it costs one ``time.perf_counter()``.  The first call asks at once, and so does
    :meth:`now` (for the checks between two steps, see :func:`cancelled`).  A probe made
    from a probe shares it (one rate limit, one answer for a whole computation); ``CancelProbe(None)``
    never says stop and ``bool(probe.cancel)`` tells whether there is anything to ask.
    """

    __slots__ = ("cancel", "interval", "hit", "_next")

    def __new__(cls, cancel: Any = None, interval: float | None = None):
        if isinstance(cancel, CancelProbe) and interval is None:
            return cancel
        return super().__new__(cls)

    def __init__(self, cancel: Any = None, interval: float | None = None):
        if cancel is self:
            return
        self.cancel = cancel
        self.interval = float(CANCEL_INTERVAL if interval is None else interval)
        self.hit = False
        self._next = 0.0

    def __call__(self) -> bool:
        if self.hit:
            return True
        if self.cancel is None:
            return False
        now = time.perf_counter()
        if now < self._next:
            return False
        self._next = now + self.interval
        self.hit = cancelled(self.cancel)
        return self.hit

    def now(self) -> bool:
        """Ask ``cancel`` now, whatever the rate limit (once it said stop, without asking)."""
        if not self.hit and self.cancel is not None:
            self._next = time.perf_counter() + self.interval
            self.hit = cancelled(self.cancel)
        return self.hit
