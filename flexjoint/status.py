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

Only the standard library is imported here: the app's job runner passes statuses and progress
records between processes, and a process that only relays them must not import numpy or scipy.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

__all__ = ["Status", "ProgressEvent", "message"]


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
