"""Maximum payload between two points (paper section 2-5, Fig. 3; docs/method.md §7).

Three methods, one result type (:class:`PayloadResult`):

``"paper"`` — the paper's algorithm, faithfully (Fig. 3): from a start payload, raise it by a step
    while the boundary value problem of :func:`flexjoint.solvers.solve.solve` still converges to the accuracy
    ``ε`` (``solver.tol``), warm-started from the last converged solution; on failure halve the step;
    stop when the step is below ``e`` (``search.accuracy``). Its answer is where the *solver* stops
    converging, which depends on the mesh cap and the weights, not only on the arm.

``"robust"`` — the feasibility limit: the largest payload for which an admissible torque history
    exists. It solves the regularised maximum-payload problem of
    :func:`flexjoint.model.derivation.maximum_payload_problem` — maximise ``mp − ε ∫ L̃ dt`` with the torque
    bounds built in by ``u = c(x) + τ s``, ``|s| < 1``, and the payload as an unknown parameter of
    the collocation solve (:mod:`flexjoint.solvers.collocation`) with its own costate condition
    ``∫ ψᵀ ∂f/∂mp dt = 1`` — and continues ``ε → 0``.
    Each converged step is strictly admissible, so its payload ``p(ε)`` is a proven lower bound;
    and since the barrier ``φ ≤ ln 2``, ``p_max ≤ p(ε) + ε B`` with
    ``p_max ≤ p(ε) + ε ∫ Σ r_i τ_i² (ln 2 − φ(s_i)) dt`` (certified for W = 0; with state weights
    their part is estimated from the current trajectory). The continuation, adaptive in ``log ε``
    with a secant predictor in ``ε``, stops once that bracket is narrower than ``rel_gap`` of the
    payload; only that last step is solved to the full tolerance (the others, which only carry the
    path, to a looser one), and its mesh is refined in fewer rounds (:data:`EXTRA_NODE_AT`).
    The first step starts from a least-effort solution at the start payload: its costates, scaled by
    ``ε0 = 1 / ∫ ψᵀ ∂f/∂mp dt`` (the payload sensitivity of the least-effort cost), solve the
    regularised conditions almost exactly (``s = tanh(u/τ) ≈ u/τ``).

``"direct"`` — an independent check: a direct transcription solved by IPOPT
    (:mod:`flexjoint.solvers.direct`), returning the NLP's maximum.

Feasibility does not depend on the weights, so the true maximum is one number for both weightings;
the weights only select which trajectory is shown at the maximum.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import cumulative_trapezoid

from flexjoint.model.bounds import band_centre
from flexjoint.model.derivation import param_names
from flexjoint.model.kernels import kernels, param_vector
from flexjoint.model.layout import layout
from flexjoint.solvers.collocation import solve_banded_bvp
from flexjoint.model.errors import ScenarioError
from flexjoint.solvers.solve import (CODE_MESSAGES, CODE_STATUS, ControlLaw, Solution, _Abort, _Problem, boundary_states,
                                     build_solution, check_mesh_memory, code_message, solve, solve_rigid)
from flexjoint.status import CancelProbe, ProgressEvent, Status, cancelled, message

__all__ = ["SearchStep", "PayloadResult", "max_payload", "paper_search", "robust_max_payload",
           "paper_trials", "SearchProgress", "paper_progress", "PAPER_RESULTS", "METHODS", "PAPER_MAX_TRIALS"]

#: The paper's published maxima for case 4-2 (kg), by weighting.
PAPER_RESULTS = {"least effort": 11.3, "least vibration": 11.1}
METHODS = ("paper", "robust", "direct")
#: The paper's search refuses a step that would need more trials than this (each trial is a BVP
#: solve of about 2 s near the limit: 21 trials took 30–45 s on case 4-2).
PAPER_MAX_TRIALS = 500
_SECONDS_PER_TRIAL = 2.0
#: Robust mode's mesh refinement: an interval whose residual exceeds tol gets one node, one more from
#: 4 tol and one more from 30 tol (scipy's rule, (100,), needs several rounds at the sharp torque
#: switches of small ε, each a Newton solve on the whole mesh).
EXTRA_NODE_AT = (4.0, 30.0)


def _rows(n):
    """Where the payload and the no-load speeds sit in the parameter tuple of an n-joint arm."""
    names = param_names(n)
    return names.index("mp"), tuple(names.index(f"om{i}") for i in range(1, n + 1))


@dataclass
class SearchStep:
    """One step of a search: a payload tried (paper), or one ε of the continuation (robust).

    ``status`` is what became of that step's solve (:class:`~flexjoint.status.Status`), ``code``
    the collocation solver's detail (:data:`flexjoint.solvers.solve.CODE_MESSAGES`).
    """

    index: int
    payload: float
    step: float
    status: Status
    code: int
    message: str
    end_error: float
    nodes: int
    wall_time: float
    eps: float = float("nan")
    upper_bound: float = float("nan")

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # also when rebuilt from plain data (the app's jobs)

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED


@dataclass
class PayloadResult:
    """Result of a maximum-payload search.

    ``status`` (:class:`~flexjoint.status.Status`) says what became of the search; ``payload`` is the
    maximum found (kg; the best so far when the search was stopped); ``message`` says why it ended,
    in words made from the status; ``solution`` the trajectory there (a
    :class:`~flexjoint.solvers.solve.Solution`, or None); ``history`` every step; ``details``
    method-specific figures (e.g. ``upper_bound`` of the robust bracket).
    """

    method: str
    status: Status
    payload: float
    message: str
    solution: Solution | None = None
    history: list = field(default_factory=list)
    wall_time: float = 0.0
    details: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """The search converged: ``payload`` is the method's answer."""
        return self.status is Status.CONVERGED

    def table(self) -> dict[str, list]:
        """The history as named columns (CSV export)."""
        cols = ["index", "payload", "step", "converged", "status", "code", "message", "end_error", "nodes",
                "wall_time", "eps", "upper_bound"]
        return {c: [str(v) if c == "status" else v for v in (getattr(h, c) for h in self.history)] for c in cols}


def _probe(cancel):
    """One rate-limited :class:`~flexjoint.status.CancelProbe` for a whole search (None stays None)."""
    return None if cancel is None else CancelProbe(cancel)


def _report(progress, record, done) -> None:
    if progress is not None:
        progress(ProgressEvent(record=record, done=done))


def _infeasible_detail(scenario, why: str) -> str:
    """The one wording of "no admissible motion even with no payload" (every method uses it)."""
    kind = {"constant": "constant ±τs", "speed": "speed–torque line"}.get(scenario.bounds, scenario.bounds)
    return (f"even with no payload (0 kg) the torque bounds ({kind}) cannot move the arm between the two "
            f"points in tf = {scenario.tf:g} s — {why}")


def _zero_payload_verdict(scenario, model="flexible", cancel=None):
    """Is a motion within the bounds possible at 0 kg? ``(Status, text)``: CONVERGED (a motion exists),
    INFEASIBLE (none does), STALLED (undecided) or CANCELLED (``cancel`` stopped the check).

    Asks the direct transcription's feasibility NLP (:func:`flexjoint.solvers.direct.feasible_direct`),
    an independent check used when an indirect method cannot tell "no motion at all" from "the solver
    did not start". The direct model is the flexible arm only: a rigid model is left undecided.
    """
    if model != "flexible":
        return Status.STALLED, "no independent check for the rigid model"
    try:
        from flexjoint.solvers import direct
        r = direct.feasible_direct(scenario.replace(payload=0.0), cancel=cancel)
    except Exception as exc:  # noqa: BLE001 — any failure of the check leaves the question open
        return Status.STALLED, f"the direct feasibility check failed ({type(exc).__name__})"
    if r.status is Status.CANCELLED:
        return Status.CANCELLED, ""
    if r.status is Status.CONVERGED:
        return Status.CONVERGED, "the direct transcription finds a motion within the bounds at 0 kg"
    if r.status is Status.INFEASIBLE:
        return Status.INFEASIBLE, (f"the direct transcription finds no motion within the bounds at 0 kg "
                                   f"(IPOPT: {r.solver_status})")
    return Status.STALLED, r.message


def paper_search(feasible: Callable[[float], tuple[bool, dict]], start: float, step: float, accuracy: float,
                 *, progress=None, cancel=None, max_trials: int = 500):
    """The adaptive-step search of the paper's Fig. 3, apart from the physics.

    ``feasible(mp) -> (ok, info)``; ``info`` may carry ``status`` (a Status), ``code``, ``message``,
    ``end_error``, ``nodes``. Raise the payload by ``step`` while ``feasible`` holds; on failure halve
    the step; stop when ``step < accuracy``. ``progress(ProgressEvent)`` after every trial.

    Returns ``(best, status, detail, history)``: ``best`` is None when even ``start`` fails
    (``status`` INFEASIBLE then); CONVERGED when the maximum is bracketed within ``accuracy``;
    CANCELLED when ``cancel`` said stop; STALLED after ``max_trials``.
    """
    history: list[SearchStep] = []

    def trial(mp, st):
        t0 = time.perf_counter()
        ok, info = feasible(mp)
        status = Status(info.get("status", Status.CONVERGED if ok else Status.STALLED))
        h = SearchStep(index=len(history), payload=float(mp), step=float(st), status=status,
                       code=int(info.get("code", 0 if ok else 1)), message=str(info.get("message", "")),
                       end_error=float(info.get("end_error", float("nan"))), nodes=int(info.get("nodes", 0)),
                       wall_time=time.perf_counter() - t0)
        history.append(h)
        _report(progress, h, len(history))
        return ok, h

    ok, h = trial(start, step)
    if h.status is Status.CANCELLED:
        return None, Status.CANCELLED, f"during the first trial at {start:g} kg", history
    if not ok:
        return None, Status.INFEASIBLE, (f"the solver did not converge even at the start payload {start:g} kg "
                                         f"({h.message})"), history
    best, last_fail = float(start), None
    # Fig. 3 stops when the step falls below e; we stop when the step that *failed* is ≤ e, so the
    # maximum is bracketed by [best, best + e] (halving after a failure alone could leave 2e).
    while last_fail is None or last_fail.payload - best > accuracy:
        if cancelled(cancel):
            return best, Status.CANCELLED, f"at {best:.3f} kg (step {step:g} kg)", history
        if len(history) >= max_trials:
            return best, Status.STALLED, f"the search stopped after {max_trials} trials at {best:.3f} kg", history
        while last_fail is not None and best + step >= last_fail.payload - 1e-12:
            step /= 2  # never re-try a payload at or above one that already failed
        ok, h = trial(best + step, step)
        if h.status is Status.CANCELLED:  # stopped inside the trial: it says nothing about the payload
            return best, Status.CANCELLED, f"at {best:.3f} kg (step {step:g} kg)", history
        if ok:
            best += step
        else:
            last_fail = h
            step /= 2
    detail = (f"the step fell below e = {accuracy:g} kg: the solver converges at {best:.3f} kg; the last failure "
              f"was at {last_fail.payload:.3f} kg ({last_fail.message})")
    return best, Status.CONVERGED, detail, history


def _halvings(width: float, accuracy: float) -> int:
    """Trials that halve a bracket ``width`` wide until it is at most ``accuracy`` (each trial of
    :func:`paper_search` after its first failure halves the bracket)."""
    return max(math.ceil(math.log2(width / accuracy)), 0) if width > accuracy else 0


@dataclass(frozen=True)
class SearchProgress:
    """How far :func:`paper_search` has come, from its trials so far (:func:`paper_progress`).

    ``phase``: ``"climbing"`` (raising the payload by its step; no failure yet, so the trials
    left are a lower bound: the failure to come and the halvings after it), ``"bracketing"`` (the
    maximum lies between ``best`` and ``failed``; every trial halves that bracket, so ``left`` is
    exact), ``"restarting"`` (the first trial failed above 0 kg: the method starts again from
    0 kg) or ``"finished"``.  ``step``: the step of the next trial."""

    done: int
    left: int
    phase: str
    best: float | None = None
    failed: float | None = None
    step: float = float("nan")

    @property
    def expected(self) -> int:
        """The trials the search takes, as far as they are known now."""
        return self.done + self.left

    @property
    def fraction(self) -> float:
        """``done / expected``: the share of the search's trials done (1 when finished)."""
        return self.done / self.expected if self.expected else 1.0


def paper_progress(history, accuracy: float) -> SearchProgress:
    """The progress of the paper's search (Fig. 3, :func:`paper_search`) from the
    :class:`SearchStep` records so far (``history``, oldest first, as its progress events bring
    them; a restart from 0 kg after a failed start, as :func:`max_payload` makes it, included).

    While it climbs, the trials left are at least the failing one and then
    ``ceil(log2(step / accuracy))`` halvings; once a payload failed, each trial halves the bracket
    between the best payload and the failure, down to ``accuracy``."""
    steps = list(history)
    done = len(steps)
    if not steps:
        return SearchProgress(0, 1, "climbing")
    first = steps[0]
    step0 = float(first.step)
    if not first.converged and len(steps) > 1:
        steps = steps[1:]          # a restart from 0 kg: a fresh search after the failed start
        first = steps[0]
    if not first.converged:
        if first.payload > 0 and first.status is not Status.CANCELLED:
            return SearchProgress(done, 1 + 1 + _halvings(step0, accuracy), "restarting", step=step0)
        return SearchProgress(done, 0, "finished")
    best, failed = float(first.payload), None
    for h in steps[1:]:
        if h.converged:
            best = max(best, float(h.payload))
        elif h.status is not Status.CANCELLED:
            failed = float(h.payload) if failed is None else min(failed, float(h.payload))
    if failed is None:
        return SearchProgress(done, 1 + _halvings(step0, accuracy), "climbing", best=best, step=step0)
    left = _halvings(failed - best, accuracy)
    return SearchProgress(done, left, "bracketing" if left else "finished", best=best, failed=failed,
                          step=(failed - best) / 2)


# ----------------------------------------------------------------------------------------------
# robust mode: the regularised maximum-payload BVP with the payload as an unknown parameter
# ----------------------------------------------------------------------------------------------
class _MaxLoad:
    """Callables of the regularised maximum-payload BVP for one model and bound kind.

    Unknowns at a node: ``Y = [x (h), ψ (h), z]`` (n = 2h + 1); parameter ``[mp]``.  The problem is
    the scenario's; the method's own continuation parameters are ε (``eps``) and the ω-scale of the
    speed-bound homotopy (``speed_scale``), applied on top of the scenario's parameter vector.
    ``extra_node_at``: the mesh refinement's rule (:func:`flexjoint.solvers.collocation.nodes_to_insert`).
    ``cancel`` is asked on every right-hand-side evaluation (rate-limited, :class:`~flexjoint.status.CancelProbe`):
    a stop ends the running solve with code 7 (CANCELLED).
    """

    def __init__(self, scenario, model, eps, deadline, extra_node_at=None, cancel=None):
        self.K = kernels(scenario.n)["flex" if model == "flexible" else "rigid"]
        self._mp, self._om = _rows(scenario.n)
        # motor speeds: the rows the speed–torque line reads (flexible x2, x4, …; rigid θ1', θ3', …)
        self.speed_rows = (list(layout(scenario.n).motor_speed) if model == "flexible"
                           else list(range(1, 2 * scenario.n, 2)))
        self.ml = self.K.maxload[scenario.bounds]
        self.model, self.scenario = model, scenario
        self.h = self.K.n // 2
        self.n = self.K.n + 1
        self.base = param_vector(scenario)
        self.eps = float(eps)
        self.speed_scale = 1.0
        self.deadline = deadline
        self.cancel = _probe(cancel)
        self.extra_node_at = tuple(EXTRA_NODE_AT if extra_node_at is None else extra_node_at)
        # The rest states depend on the payload only through the static deflection −G/k (g > 0), and
        # G is affine in mp (a4, a5 of eq. 27 are), so two evaluations give them exactly for every mp.
        self._ends_move = model == "flexible" and float(scenario.g) != 0.0
        if self._ends_move:
            e0 = boundary_states(scenario.replace(payload=0.0), model=model)
            e1 = boundary_states(scenario.replace(payload=1.0), model=model)
            self._rest = (e0, (e1[0] - e0[0], e1[1] - e0[1]))
        else:
            self._rest = (boundary_states(scenario, model=model), None)

    def solve(self, mesh, Y, p, tol, max_nodes):
        """One collocation solve (solve_bvp's algorithm, banded); returns ``(code, sol)`` — never raises."""
        try:
            with np.errstate(all="ignore"):
                sol = solve_banded_bvp(self.fun, self.bc, mesh, Y, p=p, fun_jac=self.fun_jac, bc_jac=self.bc_jac,
                                       tol=tol, max_nodes=max_nodes, bc_tol=float(self.scenario.bc_tol),
                                       extra_node_at=self.extra_node_at)
            ok = sol.status == 0 and bool(np.all(np.isfinite(sol.p)))
            return (0 if ok else (sol.status or 4)), sol
        except _Abort as exc:
            return exc.status, None
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError):
            return 2, None

    def params(self, mp):
        q = list(self.base)
        q[self._mp] = float(mp)
        if self.speed_scale != 1.0:
            for i in self._om:
                q[i] *= self.speed_scale
        return tuple(q) + (self.eps,)

    def _check(self, F):
        if not np.all(np.isfinite(F)):
            raise _Abort(4)
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _Abort(5)
        if self.cancel is not None and self.cancel():
            raise _Abort(7)

    def fun(self, t, Y, p):
        F = self.ml["rhs"](Y, self.params(p[0]))[0]
        self._check(F)
        return F

    def fun_jac(self, t, Y, p):
        A, B = self.ml["jac"](Y, self.params(p[0]))
        self._check(A)
        return A, B

    def ends(self, mp):
        """Start and end states at payload ``mp`` (eq. 37; with gravity the static deflections)."""
        (x0, xf), slope = self._rest
        if slope is None:
            return x0, xf
        return x0 + mp * slope[0], xf + mp * slope[1]

    def bc(self, ya, yb, p):
        h = self.h
        x0, xf = self.ends(p[0])
        return np.concatenate([ya[:h] - x0, yb[:h] - xf, [ya[-1], yb[-1] - 1.0]])

    def bc_jac(self, ya, yb, p):
        h, n = self.h, self.n
        dya, dyb = np.zeros((n + 1, n)), np.zeros((n + 1, n))
        dya[np.arange(h), np.arange(h)] = 1.0
        dyb[h + np.arange(h), np.arange(h)] = 1.0
        dya[2 * h, n - 1] = 1.0
        dyb[2 * h + 1, n - 1] = 1.0
        dp = np.zeros((n + 1, 1))
        slope = self._rest[1]
        if slope is not None:
            dp[:h, 0] = -slope[0]
            dp[h:2 * h, 0] = -slope[1]
        return dya, dyb, dp


def _gap(ml, sol):
    """Certified width of the bracket: ``ε ∫ Σ r_i τ_i² (ln 2 − φ(s_i)) dt``.

    ``J_ε(p_max) ≥ J_ε*`` with the barrier ``φ ≤ ln 2`` on any admissible motion gives
    ``p_max − p(ε) ≤ ε (∫ L̃_max − ∫ L̃(ε))``; the effort part of ``∫ L̃_max`` is at most
    ``tf Σ r τ² ln 2`` and its state part (W ≠ 0) is taken from the current trajectory.
    """
    t = sol.x
    Y = sol.y
    u = ml.ml["torque"](Y, ml.params(sol.p[0]))[0]
    tau = np.asarray(ml.scenario.tau_s, float)[:, None]
    c = band_centre(ml.scenario.bounds, tau, np.asarray(ml.scenario.omega_s, float)[:, None], Y[ml.speed_rows])
    s = np.clip((u - c) / tau, -1 + 1e-15, 1 - 1e-15)
    phi = 0.5 * ((1 + s) * np.log1p(s) + (1 - s) * np.log1p(-s))
    r = np.asarray(ml.scenario.R, float)[:, None]
    integrand = np.sum(r * tau * tau * (math.log(2.0) - phi), axis=0)
    return ml.eps * float(np.trapezoid(integrand, t))


@dataclass
class _Start:
    """Where the continuation starts: the least-effort solution at ``payload``, scaled into the
    regularised problem's unknowns (``mesh``, ``Y``) at ``eps``; ``fallbacks`` are other first tries
    (mesh, Y, eps); ``relaxed``: the bounds had to be relaxed to get a least-effort motion."""

    payload: float
    mesh: np.ndarray
    Y: np.ndarray
    eps: float
    relaxed: bool
    fallbacks: list


def _start_guess(scenario, model, time_budget, tol, remesh, cancel=None) -> _Start | None:
    """Least-effort solution at the scenario's payload (bounds relaxed if needed) → a :class:`_Start`
    (None when there is none, or when ``cancel`` stopped it)."""
    if model == "rigid":
        base = solve_rigid(scenario, time_budget=time_budget, tol=tol, cancel=cancel)
    else:
        base = solve(scenario, modified_law=False, time_budget=time_budget, tol=tol, cancel=cancel)
    relaxed = False
    if base.status is Status.CANCELLED:
        return None
    if not base.success:
        # the bounds may be too tight at this payload: relax them to get a smooth guess
        loose = scenario.replace(tau_s=tuple(100 * t for t in scenario.tau_s),
                                 omega_s=tuple(100 * w for w in scenario.omega_s))
        base = (solve_rigid(loose, time_budget=time_budget, tol=tol, cancel=cancel) if model == "rigid" else
                solve(loose, modified_law=False, time_budget=time_budget, tol=tol, cancel=cancel))
        relaxed = True
        if not base.success:
            return None
    K = kernels(scenario.n)["flex" if model == "flexible" else "rigid"]
    native = base.sol.x
    t = native if remesh is None else np.linspace(0.0, float(scenario.tf), int(remesh))
    Yb = base.sol.sol(t)
    h = K.n // 2
    p = param_vector(scenario)
    # the least-effort torques, with their saturation
    prob = _Problem(model, scenario.bounds, p, None, None, ControlLaw(), float(scenario.tf), None)
    u = prob.torques(t, Yb)[0]
    if relaxed:
        tau = np.asarray(scenario.tau_s, float)[:, None]
        u = np.clip(u, -0.95 * tau, 0.95 * tau)
    dfdp = K.dfdp(Yb, u, p)[0]
    integrand = np.sum(Yb[h:] * dfdp, axis=0)
    sens = float(np.trapezoid(integrand, t))
    eps0 = 1.0 / sens if sens > 1e-9 else 1.0
    Y = np.vstack([Yb[:h], eps0 * Yb[h:], eps0 * cumulative_trapezoid(integrand, t, initial=0.0)])
    # the same guess on the least-effort solution's own mesh, tried if the coarse one fails, then a
    # stronger regularisation (3 ε0)
    Yn = base.sol.sol(native)
    zn = eps0 * np.interp(native, t, cumulative_trapezoid(integrand, t, initial=0.0))
    Yf = np.vstack([Yn[:h], eps0 * Yn[h:], zn])
    return _Start(float(scenario.payload), t, Y, eps0, relaxed, [(native, Yf, eps0), (native, Yf, 3.0 * eps0)])


def _step_record(history, payload, step, code, detail, end_error, nodes, t0, eps, upper=float("nan")):
    status = CODE_STATUS[code]
    rec = SearchStep(index=len(history), payload=payload, step=step, status=status, code=int(code),
                     message=message(status, detail) if detail else code_message(code), end_error=end_error,
                     nodes=nodes, wall_time=time.perf_counter() - t0, eps=eps, upper_bound=upper)
    history.append(rec)
    return rec


def _speed_homotopy(ml, mesh, Y, p, tol, history, progress, cancel):
    """Continue from constant-like bounds (ω_s × 1e4) to the real speed–torque line at ε0.

    Returns ``(mesh, Y, p)`` at the real line, or ``(None, status)`` when it could not get there.
    """
    good = 1e4
    targets = [1e4, 30.0, 8.0, 3.0, 1.5, 1.0]
    i, tries = 0, 0
    while i < len(targets):
        if cancelled(cancel):
            return None, Status.CANCELLED
        f = targets[i]
        ml.speed_scale = f
        t0 = time.perf_counter()
        code, sol = ml.solve(mesh, Y, p, tol, max(2 * mesh.size, 1000))
        rec = _step_record(history, float(sol.p[0]) if sol is not None else float("nan"), float(f), code,
                           f"bringing in the speed–torque line: ω_s × {f:g}; " + CODE_MESSAGES[code],
                           float("nan"), int(sol.x.size) if sol is not None else 0, t0, ml.eps)
        _report(progress, rec, len(history))
        if code == 0:
            mesh, Y, p, good = sol.x, sol.y, sol.p, f
            i += 1
            tries = 0
            continue
        tries += 1
        if tries > 3 or code in (5, 7):
            return None, CODE_STATUS[code]
        targets.insert(i, math.sqrt(good * f))
        del targets[i + 1]
        targets.insert(i + 1, f)
    ml.speed_scale = 1.0
    return (mesh, Y, p), Status.CONVERGED


@dataclass
class _Walk:
    """Where the ε-continuation ended: ``best`` = (sol, ε, gap) of the last converged step, the
    ``status`` it stopped with and the detail of that."""

    best: tuple | None
    status: Status
    detail: str


def _predicted_gap(gap, eps, new_eps, rise):
    """The bracket width expected at ``new_eps`` from the step at ``eps`` (bracket width ``gap``):
    the certified part scales with ε (:func:`_gap`; it shrinks faster, as more of the torque rides
    its bounds), the rise guard of :func:`_continuation` is taken from the predicted ``rise`` of the
    payload."""
    return max(gap * new_eps / eps, 2.0 * max(rise, 0.0) * new_eps / (eps - new_eps))


def _continuation(ml, start: _Start, mesh, Y, p, *, tol, max_nodes, rel_gap, shrink, max_steps, predictor,
                  remesh, history, progress, cancel, loose=3.0) -> _Walk:
    """The ε → 0 continuation, adaptive in log ε with a secant predictor in ε (see the module docstring).

    A step that is not expected to end the search only carries the continuation to the next one, so
    it is solved to ``loose × tol``; the one whose bracket is expected to be narrow enough is solved
    to ``tol``, and a loose step that turns out narrow enough is solved again at ``tol`` from its own
    mesh before it is taken (only steps at ``tol`` end the search).
    """
    tf = float(ml.scenario.tf)
    eps = start.eps
    starts = list(start.fallbacks)
    best = None          # (sol, eps, gap) of the last converged step
    prev = None          # (sol, eps) of the one before, for the secant predictor
    log_step = -math.log(shrink)
    failures = 0
    step_tol = loose * tol
    for k in range(max_steps):
        if cancelled(cancel):
            return _Walk(best, Status.CANCELLED, "")
        ml.eps = eps
        t0 = time.perf_counter()
        # a failing step should fail fast: cap its mesh growth
        cap = min(max_nodes, max(3 * mesh.size, 3000)) if best is None else min(max_nodes, max(2 * best[0].x.size, 1000))
        code, sol = ml.solve(mesh, Y, p, step_tol, cap)
        ok = code == 0
        mp = float(sol.p[0]) if sol is not None else float("nan")
        gap = _gap(ml, sol) if ok else float("nan")
        if ok and best is not None and best[1] > eps:
            # With state weights the certified part of the gap misses the state cost at the maximum;
            # guard it with the remaining rise extrapolated from the last step (p linear in ε), × 2.
            rise = (mp - float(best[0].p[0])) * eps / (best[1] - eps)
            gap = max(gap, 2.0 * max(rise, 0.0))
        end_error = float(np.max(np.abs(ml.bc(sol.y[:, 0], sol.y[:, -1], sol.p)))) if sol is not None else np.inf
        rec = _step_record(history, mp, float("nan"), code, "", end_error, int(sol.x.size) if sol is not None else 0,
                           t0, eps, mp + gap if ok else float("nan"))
        _report(progress, rec, len(history))
        if code == 5:
            return _Walk(best, Status.BUDGET, "")
        if code == 7:
            return _Walk(best, Status.CANCELLED, "")
        narrow = ok and k > 0 and gap <= rel_gap * max(abs(mp), 1e-3)
        if narrow and step_tol > tol:
            # narrow enough already at the loose tolerance: solve this ε again at tol, from here
            mesh, Y, p, step_tol = sol.x, sol.y, sol.p, tol
            continue
        if ok:
            if best is not None:
                prev = (best[0], best[1])
            best = (sol, eps, gap)
            failures = 0
            if narrow:
                return _Walk(best, Status.CONVERGED,
                             f"the maximum lies in [{mp:.4f}, {mp + gap:.4f}] kg "
                             f"(certified gap {gap / max(abs(mp), 1e-9):.3%} ≤ {rel_gap:.3%})")
            if k > 0:
                log_step = min(log_step * 1.5, math.log(8.0))
            new_eps = eps * math.exp(-log_step)
            # a fresh coarse mesh each step (solve_bvp only ever adds nodes): it refines where needed
            mesh = sol.x if remesh is None else np.linspace(0.0, tf, int(remesh))
            Y, p = sol.sol(mesh), sol.p
            rise = 0.0
            if predictor and prev is not None:
                # secant predictor in ε (the path is smooth in ε as ε → 0, where p(ε) → p_max − c·ε):
                # Y(ε') ≈ Y + (Y − Y_prev)·Δε' / Δε
                a = (new_eps - eps) / (eps - prev[1])
                Y = Y + a * (Y - prev[0].sol(mesh))
                p = sol.p + a * (sol.p - prev[0].p)
                rise = float(p[0]) - mp
            final = _predicted_gap(gap, eps, new_eps, rise) <= rel_gap * max(abs(mp), 1e-3)
            step_tol = tol if final else loose * tol
            eps = new_eps
        else:
            failures += 1
            step_tol = loose * tol
            if best is None and starts:
                mesh, Y, eps = starts.pop(0)
                p = np.array([start.payload])
                continue
            if best is None or failures > 5:
                return _Walk(best, Status.STALLED, f"the continuation stalled at ε = {eps:.3g}: "
                                                   f"{CODE_MESSAGES[code]}")
            # back off: a gentler reduction of ε from the last converged step, no predictor
            log_step /= 3.0
            eps = best[1] * math.exp(-log_step)
            mesh = best[0].x if remesh is None else np.linspace(0.0, tf, int(remesh))
            Y, p = best[0].sol(mesh), best[0].p
    return _Walk(best, Status.STALLED, f"the continuation stopped after {max_steps} steps")


def _solution_at_maximum(ml: _MaxLoad, sol, scenario, samples=401) -> Solution:
    """The trajectory at the maximum as a :class:`Solution` of ``scenario`` at that payload (its cost
    with the scenario's own weights)."""
    scenario = scenario.replace(payload=float(sol.p[0]))
    t = np.linspace(0.0, float(scenario.tf), samples)
    Y = sol.sol(t)
    u = ml.ml["torque"](Y, ml.params(sol.p[0]))[0]
    h = ml.h
    prob = _Problem(ml.model, scenario.bounds, param_vector(scenario), None, None, ControlLaw(),
                    float(scenario.tf), None)
    _, u_star, lo, hi, _ = prob.torques(t, Y[: 2 * h])
    bc_res = float(np.max(np.abs(ml.bc(sol.y[:, 0], sol.y[:, -1], sol.p))))
    return build_solution(ml.model, scenario, t, Y[: 2 * h], (u, u_star, lo, hi), code=0, bc_residual=bc_res,
                          collocation_residual=float(np.max(sol.rms_residuals)), mesh=sol.x, nodes=sol.x.size,
                          wall_time=0.0, detail="the trajectory at the maximum payload (robust mode)")


def _unstarted(scenario, model, why, suspect, history, t_start, cancel=None) -> PayloadResult:
    """The continuation has no admissible start: tell "no motion at all" from "the method could not
    start" by the direct feasibility check at 0 kg (``suspect``: our own evidence points to
    infeasibility — the least-effort motion at 0 kg already needed relaxed bounds)."""
    verdict, text = _zero_payload_verdict(scenario, model, cancel)
    if verdict is Status.CANCELLED:
        return PayloadResult(method="robust", status=verdict, payload=float("nan"), message=message(verdict),
                             history=history, wall_time=time.perf_counter() - t_start)
    if verdict is Status.INFEASIBLE or (verdict is Status.STALLED and suspect):
        status, payload, detail = Status.INFEASIBLE, 0.0, _infeasible_detail(scenario, f"{why}; {text}")
    else:
        status, payload = Status.STALLED, float("nan")
        detail = f"the robust search could not start: {why}; {text}" + (
            " — use the direct method for this case" if verdict is Status.CONVERGED else "")
    return PayloadResult(method="robust", status=status, payload=payload, message=message(status, detail),
                         history=history, wall_time=time.perf_counter() - t_start)


def robust_max_payload(scenario, *, model="flexible", rel_gap=1e-3, shrink=0.7, max_steps=40, progress=None,
                       cancel=None, time_budget=None, tol=3e-2, max_nodes=None, predictor=True, remesh=151,
                       rate_weight_floor=10.0) -> PayloadResult:
    """Feasibility limit of the payload by the regularised maximum-payload BVP (see module docstring).

    Three parts: a start (:func:`_start_guess`, and the speed-bound homotopy), the ε-continuation
    (:func:`_continuation`) and the verdict (:func:`_robust_verdict`).

    Parameters
    ----------
    scenario : Scenario (its stiffness, bounds, motion; ``search.start`` is the payload of the
        starting least-effort solve).
    model : "flexible" or "rigid".
    rel_gap : stop when the certified bracket ``[p(ε), p(ε) + εB]`` is narrower than this fraction.
    shrink : factor applied to ε after each converged step (halved towards 1 after a failure).
    time_budget : seconds for the whole search.
    rate_weight_floor : least weight on the deflection rates x6, x8 in the regularised cost (it only
        selects the trajectory; feasibility does not depend on the weights).
    """
    t_start = time.perf_counter()
    deadline = None if time_budget is None else t_start + float(time_budget)
    tol = float(scenario.tol if tol is None else tol)
    max_nodes = int(scenario.max_nodes if max_nodes is None else max_nodes)
    check_mesh_memory(scenario, max_nodes)
    history: list[SearchStep] = []
    cancel = _probe(cancel)

    def stopped_by_user():
        return PayloadResult(method="robust", status=Status.CANCELLED, payload=float("nan"),
                             message=message(Status.CANCELLED), history=history,
                             wall_time=time.perf_counter() - t_start)

    # The start solve seeds the continuation only; at exactly 0 kg the least-effort conditions of a
    # horizontal arm with W = 0 make a poor (near-degenerate) start, so start from at least 1 kg.
    first = float(scenario.search_start) if scenario.search_start > 0 else 1.0
    start = _start_guess(scenario.replace(payload=first), model, time_budget, tol, remesh, cancel)
    if start is None and cancelled(cancel):
        return stopped_by_user()
    if start is None or start.relaxed:
        # no start, or bounds too tight at the start payload: start from 0 kg instead (relaxed if need be)
        start = _start_guess(scenario.replace(payload=0.0), model, time_budget, tol, remesh, cancel)
    if start is None and cancelled(cancel):
        return stopped_by_user()
    if start is None:
        return _unstarted(scenario, model, "the least-effort problem did not converge at the start payload even "
                                           "with relaxed torque bounds", True, history, t_start, cancel)
    problem = scenario
    if model == "flexible" and rate_weight_floor > 0:
        w2 = list(scenario.W2)
        n = scenario.n
        w2[n:] = [max(w, float(rate_weight_floor)) for w in w2[n:]]  # the deflection rates x6, x8, …
        problem = scenario.replace(W2=tuple(w2))
    ml = _MaxLoad(problem, model, start.eps, deadline, cancel=cancel)
    mesh, Y, p = start.mesh, start.Y, np.array([start.payload])
    if scenario.bounds == "speed":
        # The start guess matches the constant-bound form (u = τ s); bring the speed–torque line in
        # gradually at ε0: ω_s × 1e4 (≈ constant bounds) → ω_s.
        done, status = _speed_homotopy(ml, mesh, Y, p, tol, history, progress, cancel)
        if done is None:
            if status is Status.CANCELLED:
                return stopped_by_user()
            return _unstarted(scenario, model, f"the speed–torque bounds could not be brought in at "
                                               f"{start.payload:g} kg (homotopy from constant bounds did not "
                                               "converge)", start.relaxed and start.payload <= 0, history, t_start,
                              cancel)
        mesh, Y, p = done
    walk = _continuation(ml, start, mesh, Y, p, tol=tol, max_nodes=max_nodes, rel_gap=rel_gap, shrink=shrink,
                         max_steps=max_steps, predictor=predictor, remesh=remesh, history=history,
                         progress=progress, cancel=cancel)
    result = _robust_verdict(scenario, model, ml, start, walk, history, cancel)
    result.wall_time = time.perf_counter() - t_start
    return result


def _robust_verdict(scenario, model, ml, start: _Start, walk: _Walk, history, cancel=None) -> PayloadResult:
    """The search's answer from where the continuation ended (a certified bracket, or why there is none)."""
    best, status = walk.best, walk.status
    below_zero = best is not None and status is Status.CONVERGED and best[0].p[0] + best[2] < 0
    if (start.relaxed and start.payload <= 0 and not status.stopped
            and (below_zero or best is None or status is not Status.CONVERGED)):
        # no least-effort motion within the bounds at 0 kg, and no admissible motion with mp ≥ 0 found
        # from there: infeasible unless the independent check finds a motion at 0 kg
        verdict, text = ((Status.INFEASIBLE, "") if below_zero else _zero_payload_verdict(scenario, model, cancel))
        if verdict is Status.CANCELLED:
            return PayloadResult(method="robust", status=verdict, payload=float("nan"), message=message(verdict),
                                 history=history)
        if verdict is not Status.CONVERGED:
            why = ("the least-effort motion at 0 kg needs torques beyond the bounds and the maximum-payload "
                   f"continuation found no admissible motion ({message(status, walk.detail)}"
                   f"{'; ' + text if text else ''})")
            details = ({} if best is None else
                       {"lower_bound": float(best[0].p[0]), "upper_bound": float(best[0].p[0] + best[2])})
            return PayloadResult(method="robust", status=Status.INFEASIBLE, payload=0.0,
                                 message=message(Status.INFEASIBLE, _infeasible_detail(scenario, why)),
                                 history=history, details=details)
    if best is None:
        return PayloadResult(method="robust", status=status, payload=float("nan"),
                             message=message(status, walk.detail), history=history)
    sol, eps_b, gap = best
    mp = float(sol.p[0])
    details = {"lower_bound": mp, "upper_bound": mp + gap, "eps": eps_b, "gap": gap,
               "start_payload": start.payload, "model": model, "stiffness": tuple(scenario.k),
               "steps": len(history)}
    if mp + gap < 0:
        return PayloadResult(method="robust", status=Status.INFEASIBLE, payload=0.0, history=history,
                             details=details, message=message(Status.INFEASIBLE, _infeasible_detail(
                                 scenario, f"the limit lies below 0 kg: [{mp:.3f}, {mp + gap:.3f}] kg")))
    ml.eps = eps_b
    detail = walk.detail
    if status is not Status.CONVERGED:
        detail = f"{detail}; " if detail else ""
        detail += f"best certified bracket [{mp:.4f}, {mp + gap:.4f}] kg"
    return PayloadResult(method="robust", status=status, payload=mp, message=message(status, detail),
                         solution=_solution_at_maximum(ml, sol, scenario), history=history, details=details)


def max_payload(scenario, method: str = "robust", *, progress=None, cancel=None, time_budget=None,
                **kw) -> PayloadResult:
    """Maximum payload of ``scenario`` by ``method`` ("paper", "robust" or "direct"); see module docstring.

    ``progress(ProgressEvent)`` after every step; ``cancel`` (an Event or ``callable() -> bool``) stops
    the search, inside the running step too (status CANCELLED); ``time_budget``: seconds for the whole
    search (status BUDGET). A stopped search returns the best payload so far.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: choose one of {', '.join(METHODS)}")
    if method == "robust":
        return robust_max_payload(scenario, progress=progress, cancel=cancel, time_budget=time_budget, **kw)
    if method == "direct":
        return _direct(scenario, progress=progress, cancel=cancel, **kw)
    return _paper(scenario, progress=progress, cancel=cancel, time_budget=time_budget, **kw)


def paper_trials(start: float, step: float, accuracy: float, limit: float) -> int:
    """Trials the paper's search (Fig. 3) needs to climb from ``start`` to ``limit`` kg by ``step``
    and then halve the step down to ``accuracy``."""
    climb = math.ceil(max(limit - start, 0.0) / step) + 1
    return climb + _halvings(step, accuracy) + 1


def _check_paper_steps(scenario, time_budget, cancel) -> None:
    """Refuse a ``search.step`` so small that the search would need more than PAPER_MAX_TRIALS trials.

    The climb's length needs the maximum: when even the scenario's largest payload is in reach of the
    cap nothing is computed; otherwise the robust search (0.3–0.6 s on case 4-2, at most 10 s, and
    stopped by the same ``cancel``) estimates it.
    """
    start, step, acc = float(scenario.search_start), float(scenario.search_step), float(scenario.search_accuracy)
    if paper_trials(start, step, acc, 1000.0) <= PAPER_MAX_TRIALS:
        return
    r = robust_max_payload(scenario, cancel=cancel, time_budget=10.0 if time_budget is None else min(10.0, time_budget))
    if not r.success:
        return  # no estimate: the search runs, within its time budget and trial cap
    limit = float(r.details["upper_bound"])
    n = paper_trials(start, step, acc, limit)
    if n <= PAPER_MAX_TRIALS:
        return
    smallest = max(limit - start, 0.0) / max(PAPER_MAX_TRIALS - 2 - math.log2(max(step / acc, 1.0)), 1.0)
    hours = n * _SECONDS_PER_TRIAL / 3600
    raise ScenarioError(
        "search.step", step, f"≥ {smallest:.3g} kg",
        message=f"search.step = {step:g} kg is not allowed: climbing from {start:g} kg to the maximum near "
                f"{limit:.2f} kg takes about {n:,} trials, about {hours:.1f} h at ~{_SECONDS_PER_TRIAL:g} s each "
                f"(the paper's search stops at {PAPER_MAX_TRIALS}); use search.step ≥ {smallest:.3g} kg — the "
                f"step only sets how fast it climbs, search.accuracy = {acc:g} kg sets the precision")


def _paper(scenario, *, progress, cancel, time_budget, trial_budget=None, max_nodes=None):
    # the budget is the whole call's: the estimate of the step guard (at most a quarter of it) and
    # every trial (each solve gets what is left) come out of it
    t_start = time.perf_counter()
    deadline = None if time_budget is None else t_start + float(time_budget)
    check_mesh_memory(scenario, max_nodes)
    cancel = _probe(cancel)
    _check_paper_steps(scenario, None if time_budget is None else float(time_budget) / 4, cancel)
    state = {"guess": None, "best": None}

    def feasible(mp):
        budget = trial_budget
        if deadline is not None:
            left = deadline - time.perf_counter()
            budget = left if budget is None else min(budget, left)
            if left <= 0:
                return False, {"status": Status.BUDGET, "code": 5, "message": code_message(5)}
        s = solve(scenario.replace(payload=mp), guess=state["guess"], modified_law=False, time_budget=budget,
                  max_nodes=max_nodes, cancel=cancel)
        if s.success:
            state["guess"] = s
            state["best"] = s
        return s.success, {"status": s.status, "code": s.code, "message": s.message, "end_error": s.bc_residual,
                           "nodes": s.nodes}

    def out_of_time():
        return deadline is not None and time.perf_counter() > deadline

    def search(start, offset=0):
        def numbered(event):  # steps of a restarted search continue the numbering of the first
            event.record.index += offset
            _report(progress, event.record, event.record.index + 1)
        return paper_search(feasible, start, float(scenario.search_step), float(scenario.search_accuracy),
                            progress=numbered, cancel=lambda: cancelled(cancel) or out_of_time(),
                            max_trials=PAPER_MAX_TRIALS)

    def stopped():
        return cancelled(cancel) or out_of_time() or (history and history[-1].status is Status.BUDGET)

    start = float(scenario.search_start)
    best, status, detail, history = search(start)
    if best is None and start > 0 and not stopped():
        # Fig. 3 starts where the user said; a failure there says nothing about lighter payloads
        best, status, detail, more = search(0.0, offset=len(history))
        history += more
        detail = (f"after a restart from 0 kg (the solver did not converge at the start payload {start:g} kg), "
                  f"{detail}")
    if out_of_time() and not cancelled(cancel):
        status = Status.BUDGET
        detail = f"{time.perf_counter() - t_start:.1f} s spent; {detail}"
    elif best is None and stopped():
        status = Status.CANCELLED if cancelled(cancel) else Status.BUDGET
    elif best is None:
        # not even 0 kg converges: ask the independent feasibility check whether any motion exists
        verdict, text = _zero_payload_verdict(scenario, "flexible", cancel)
        why = f"the paper's solver did not converge even at 0 kg ({history[-1].message})"
        if verdict is Status.CANCELLED:
            status, detail = verdict, ""
        elif verdict is Status.CONVERGED:
            status = Status.STALLED
            detail = f"{why}, although {text}: the paper's method cannot answer this case — use the robust or direct method"
        else:
            status, detail = Status.INFEASIBLE, _infeasible_detail(scenario, f"{why}; {text}")
    return PayloadResult(method="paper", status=status, payload=float(best) if best is not None else 0.0,
                         message=message(status, detail), solution=state["best"], history=history,
                         wall_time=time.perf_counter() - t_start,
                         details={"accuracy": scenario.search_accuracy, "tol": scenario.tol,
                                  "max_nodes": scenario.max_nodes if max_nodes is None else max_nodes})


def _direct(scenario, *, progress=None, cancel=None, intervals=100, **kw):
    from flexjoint.solvers import direct
    t0 = time.perf_counter()
    r = direct.max_payload_direct(scenario, intervals=intervals, cancel=cancel, **kw)
    step = SearchStep(index=0, payload=float(r.payload), step=float("nan"), status=r.status,
                      code=0 if r.success else 1, message=r.message,
                      end_error=float(getattr(r, "max_defect", float("nan"))), nodes=int(intervals) + 1,
                      wall_time=time.perf_counter() - t0)
    _report(progress, step, 1)
    text = r.message
    if r.status is Status.INFEASIBLE:
        text = message(Status.INFEASIBLE, _infeasible_detail(
            scenario, f"the direct transcription finds no motion within the bounds at 0 kg (IPOPT: {r.solver_status})"))
    return PayloadResult(method="direct", status=r.status, payload=float(r.payload), message=text,
                         solution=None, history=[step], wall_time=time.perf_counter() - t0,
                         details={"intervals": intervals, "scheme": getattr(r, "scheme", ""),
                                  "solver_status": r.solver_status,
                                  "max_defect": getattr(r, "max_defect", float("nan")), "result": r})
