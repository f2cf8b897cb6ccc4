"""Why a solve failed, in words and numbers: is the payload more than the arm can carry?

A single solve that does not converge says only what became of the collocation ("failed: the
integration produced NaN …").  The usual reason, for a payload too heavy for the motion, is a
question the package can answer: the maximum payload of the same scenario (the robust search,
with the direct method as a fall-back when the robust one finds no answer).  :func:`explain_failure`
compares the payload asked for with that maximum and says which of these it is:

==================  ===========================================================================
``reason``          meaning
==================  ===========================================================================
``"too_heavy"``     the payload is above the certified maximum: no motion exists
``"at_limit"``      the payload lies in the maximum's bracket, at the edge of what is possible
``"not_payload"``   the payload is within reach: the solver failed for another reason
``"no_motion"``     not even the arm without payload can make the motion within the bounds
``"soft_joint"``    a joint's spring swings once more slowly than the whole motion takes (its period
                    2π√(J/k) longer than tf): said at once, without a search (on such an arm a
                    solve diverges, e.g. k = 10 N·m/rad on J = 2 kg·m² in 1 s: "NaN")
``"unknown"``       the maximum could not be found either (its status says why)
==================  ===========================================================================

An :class:`Explanation` carries the numbers and the reason, so the app can say it in any
language; :attr:`Explanation.text` is the English sentence the command line prints.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from flexjoint.status import Status
from flexjoint.studies.payload import max_payload

__all__ = ["Explanation", "REASONS", "explain_failure"]

REASONS = ("too_heavy", "at_limit", "not_payload", "no_motion", "soft_joint", "unknown")


@dataclass(frozen=True)
class Explanation:
    """What :func:`explain_failure` found.

    ``asked``: the scenario's payload (kg); ``maximum``: the maximum payload found (kg, the lower
    end of the certified bracket; NaN when none was found), ``bracket`` (lower, upper) kg;
    ``method`` the search that found it ("robust" or "direct"), ``status`` that search's status,
    ``reason`` one of :data:`REASONS`, ``tf`` the motion time (s), ``detail`` the failed solve's
    own message; for ``"soft_joint"``: ``joint`` (1-based), its ``k`` (N·m/rad) and ``J`` (kg·m²),
    ``period`` = 2π√(J/k) (s) and ``k_needed`` = 4π²J/tf² (N·m/rad), the stiffness whose period is tf.
    """

    reason: str
    asked: float
    maximum: float
    bracket: tuple[float, float]
    method: str
    status: Status
    tf: float
    detail: str = ""
    joint: int = 0
    k: float = math.nan
    J: float = math.nan
    period: float = math.nan
    k_needed: float = math.nan

    def for_payload(self, asked: float, detail: str | None = None) -> "Explanation":
        """The same motion's maximum against the payload ``asked`` (kg): the search does not depend
        on the payload of the scenario (it starts at ``search.start``), so one search explains every
        payload of one motion (live mode's payload slider).  ``detail``: the failed solve's message
        (default: this one's)."""
        asked = float(asked)
        lo, hi = self.bracket
        return replace(self, asked=asked, reason=_reason(asked, self.status, self.maximum, lo, hi),
                       detail=self.detail if detail is None else detail)

    @property
    def message(self) -> str:
        """The same as :attr:`text` (every result of the package has a ``message``)."""
        return self.text

    @property
    def text(self) -> str:
        """The explanation as one English sentence (the command line's)."""
        at_most = _two_decimals(self.maximum, self.bracket[1])
        if self.reason == "too_heavy":
            return (f"with these bounds this arm can carry at most {at_most:.2f} kg from start to end "
                    f"in {self.tf:g} s; you asked for {self.asked:g} kg ({self.method} search)")
        if self.reason == "at_limit":
            lo, hi = self.bracket
            return (f"{self.asked:g} kg is at the limit of what this arm can carry from start to end in "
                    f"{self.tf:g} s (the maximum lies between {lo:.4f} and {hi:.4f} kg): no motion stays "
                    "inside the bounds with any margin; try a slightly lighter payload")
        if self.reason == "not_payload":
            return (f"this arm can carry up to {at_most:.2f} kg from start to end in {self.tf:g} s, so "
                    f"{self.asked:g} kg is within reach: the solver failed for another reason "
                    "(try a looser tolerance, more mesh nodes, or the least-effort weighting first)")
        if self.reason == "soft_joint":
            return (f"joint {self.joint} is too soft for this motion: its spring (k = {self.k:g} N·m/rad on a "
                    f"motor of J = {self.J:g} kg·m²) swings once in {self.period:.3g} s, longer than the whole "
                    f"motion ({self.tf:g} s), so the motor cannot steer the link and the solve diverges; "
                    f"stiffen it to k ≥ {self.k_needed:.3g} N·m/rad or allow tf ≥ {self.period:.3g} s")
        if self.reason == "no_motion":
            return (f"not even the arm without a payload can move from start to end in {self.tf:g} s "
                    "within these torque and speed bounds: allow more time or larger bounds")
        return f"the maximum payload of this motion could not be found either ({self.status.value})"


def _two_decimals(x: float, upper: float) -> float:
    """``x`` to 0.01 kg: rounded when that stays inside the certified bracket (``≤ upper``), else
    rounded down, so "at most" never claims more than the search proved."""
    if not math.isfinite(x):
        return x
    r = round(x, 2)
    return r if r <= upper else math.floor(x * 100.0) / 100.0


#: The solver settings the search uses: the defaults, not the failed solve's own (a mesh cap of
#: 101 nodes may be why the solve failed; the maximum must not inherit it).
_SOLVER_KEYS = ("tol", "bc_tol", "max_nodes", "nodes")


def _search(scenario, time_budget, cancel):
    """The maximum payload by the robust search, else the direct method (when it is installed)."""
    defaults = type(scenario).__dataclass_fields__
    scenario = scenario.replace(**{k: defaults[k].default for k in _SOLVER_KEYS})
    r = max_payload(scenario, "robust", time_budget=time_budget, cancel=cancel)
    if r.success or r.status in (Status.INFEASIBLE, Status.CANCELLED):
        return r
    try:
        d = max_payload(scenario, "direct", cancel=cancel)
    except (ImportError, ValueError):  # casadi not installed; an arm the direct method cannot take
        return r
    return d if d.success else r


def _softest_joint(scenario) -> tuple[int, float] | None:
    """``(index, period)`` of the joint whose spring's period 2π√(J/k) is the longest, if it is longer
    than the motion's tf; else None."""
    periods = [2 * math.pi * math.sqrt(J / k) for J, k in zip(scenario.J, scenario.k)]
    i = max(range(len(periods)), key=periods.__getitem__)
    return (i, periods[i]) if periods[i] > scenario.tf else None


def explain_failure(scenario, detail: str = "", *, time_budget: float | None = 60.0,
                    cancel=None) -> Explanation:
    """Explain why ``scenario`` could not be solved: compare its payload with the maximum.

    ``detail`` is the failed solve's message (kept in the explanation); ``time_budget`` bounds the
    maximum-payload search (seconds); ``cancel`` stops it.  Never raises for a valid scenario.
    """
    asked = float(scenario.payload)
    soft = _softest_joint(scenario)
    if soft is not None:
        i, period = soft
        k, J, tf = float(scenario.k[i]), float(scenario.J[i]), float(scenario.tf)
        return Explanation(reason="soft_joint", asked=asked, maximum=math.nan, bracket=(math.nan, math.nan),
                           method="", status=Status.FAILED, tf=tf, detail=detail, joint=i + 1, k=k, J=J,
                           period=period, k_needed=4 * math.pi ** 2 * J / tf ** 2)
    r = _search(scenario, time_budget, cancel)
    lo = float(r.details.get("lower_bound", r.payload))
    hi = float(r.details.get("upper_bound", r.payload))
    maximum = float(r.payload) if r.success else math.nan
    return Explanation(reason=_reason(asked, r.status, maximum, lo, hi), asked=asked, maximum=maximum,
                       bracket=(lo, hi), method=r.method, status=r.status, tf=float(scenario.tf),
                       detail=detail)


def _reason(asked: float, status: Status, maximum: float, lo: float, hi: float) -> str:
    """Which of :data:`REASONS`: the payload ``asked`` against the search's ``status``, its
    ``maximum`` (NaN when it found none) and its certified bracket [``lo``, ``hi``] (kg)."""
    if status is Status.INFEASIBLE:
        return "no_motion"
    if not math.isfinite(maximum):
        return "unknown"
    if asked > hi * (1 + 1e-9) or (asked > maximum and hi <= lo):
        return "too_heavy"
    if asked > lo:
        return "at_limit"
    return "not_payload"
