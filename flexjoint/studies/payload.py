"""Maximum payload between two points (paper section 2-5, Fig. 3; METHOD.md §7).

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
    with a secant predictor, stops once that bracket is narrower than ``rel_gap`` of the payload.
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

from flexjoint.model import kinematics
from flexjoint.solvers.collocation import solve_banded_bvp
from flexjoint.model.derivation import PARAM_NAMES
from flexjoint.model.kernels import kernels, param_vector
from flexjoint.solvers.solve import STATUS_MESSAGES, Solution, _Abort, boundary_states, solve, solve_rigid

__all__ = ["SearchStep", "PayloadResult", "max_payload", "paper_search", "robust_max_payload",
           "PAPER_RESULTS", "METHODS"]

#: The paper's published maxima for case 4-2 (kg), by weighting.
PAPER_RESULTS = {"least effort": 11.3, "least vibration": 11.1}
METHODS = ("paper", "robust", "direct")
_MP = PARAM_NAMES.index("mp")


@dataclass
class SearchStep:
    """One step of a search: a payload tried (paper), or one ε of the continuation (robust)."""

    index: int
    payload: float
    step: float
    converged: bool
    status: int
    message: str
    end_error: float
    nodes: int
    wall_time: float
    eps: float = float("nan")
    upper_bound: float = float("nan")


@dataclass
class PayloadResult:
    """Result of a maximum-payload search.

    ``payload`` is the maximum found (kg); ``solution`` the trajectory there (a
    :class:`flexjoint.solvers.solve.Solution`, or None); ``history`` every step; ``reason`` the plain-language
    stopping reason; ``details`` method-specific figures (e.g. ``upper_bound`` of the robust bracket).
    """

    method: str
    success: bool
    payload: float
    reason: str
    solution: Solution | None = None
    history: list = field(default_factory=list)
    wall_time: float = 0.0
    cancelled: bool = False
    details: dict = field(default_factory=dict)

    def table(self) -> dict[str, list]:
        """The history as named columns (CSV export)."""
        cols = ["index", "payload", "step", "converged", "status", "message", "end_error", "nodes",
                "wall_time", "eps", "upper_bound"]
        return {c: [getattr(h, c) for h in self.history] for c in cols}


def _cancelled(cancel) -> bool:
    if cancel is None:
        return False
    if hasattr(cancel, "is_set"):
        return bool(cancel.is_set())
    return bool(cancel())


def _infeasible_reason(scenario, why: str) -> str:
    """The one wording of "no admissible motion even with no payload" (all methods start with it)."""
    kind = {"constant": "constant ±τs", "speed": "speed–torque line"}.get(scenario.bounds, scenario.bounds)
    return (f"infeasible at 0 kg: the torque bounds ({kind}) cannot move the arm between the two "
            f"points in tf = {scenario.tf:g} s even with no payload — {why}")


def _zero_payload_verdict(scenario, model="flexible", stiffness=None):
    """Is a motion within the bounds possible at 0 kg? ``("feasible" | "infeasible" | "undecided", text)``.

    Asks the direct transcription's feasibility NLP (:func:`flexjoint.solvers.direct.feasible_direct`), an
    independent check used when an indirect method cannot tell "no motion at all" from "the solver
    did not start". The direct model is the flexible arm only: a rigid model is left undecided.
    """
    if model != "flexible":
        return "undecided", "no independent check for the rigid model"
    try:
        from flexjoint.solvers import direct
        sc = scenario if stiffness is None else scenario.replace(k=tuple(float(v) for v in stiffness))
        r = direct.feasible_direct(sc, 0.0)
    except Exception as exc:  # noqa: BLE001 — any failure of the check leaves the question open
        return "undecided", f"the direct feasibility check failed ({type(exc).__name__})"
    if r.success:
        return "feasible", "the direct transcription finds a motion within the bounds at 0 kg"
    if str(r.message).startswith("infeasible"):
        return "infeasible", f"the direct transcription finds no motion within the bounds at 0 kg (IPOPT: {r.status})"
    return "undecided", r.message


def paper_search(feasible: Callable[[float], tuple[bool, dict]], start: float, step: float, accuracy: float,
                 *, progress=None, cancel=None, max_trials: int = 500):
    """The adaptive-step search of the paper's Fig. 3, apart from the physics.

    ``feasible(mp) -> (ok, info)``; ``info`` may carry ``status``, ``message``, ``end_error``,
    ``nodes``. Raise the payload by ``step`` while ``feasible`` holds; on failure halve the step;
    stop when ``step < accuracy``. Returns ``(best, reason, history, cancelled)``; ``best`` is None
    when even ``start`` fails.
    """
    history: list[SearchStep] = []

    def trial(mp, st):
        t0 = time.perf_counter()
        ok, info = feasible(mp)
        h = SearchStep(index=len(history), payload=float(mp), step=float(st), converged=bool(ok),
                       status=int(info.get("status", 0 if ok else 1)), message=str(info.get("message", "")),
                       end_error=float(info.get("end_error", float("nan"))), nodes=int(info.get("nodes", 0)),
                       wall_time=time.perf_counter() - t0)
        history.append(h)
        if progress is not None:
            progress(h)
        return ok, h

    ok, h = trial(start, step)
    if not ok:
        return None, (f"infeasible at {start:g} kg: the solver did not converge even at the start payload "
                      f"({h.message})"), history, False
    best, last_fail = float(start), None
    # Fig. 3 stops when the step falls below e; we stop when the step that *failed* is ≤ e, so the
    # maximum is bracketed by [best, best + e] (halving after a failure alone could leave 2e).
    while last_fail is None or last_fail.payload - best > accuracy:
        if _cancelled(cancel):
            return best, f"stopped by the user at {best:.3f} kg (step {step:g} kg)", history, True
        if len(history) >= max_trials:
            return best, f"stopped after {max_trials} trials", history, False
        while last_fail is not None and best + step >= last_fail.payload - 1e-12:
            step /= 2  # never re-try a payload at or above one that already failed
        ok, h = trial(best + step, step)
        if ok:
            best += step
        else:
            last_fail = h
            step /= 2
    reason = (f"the step fell below e = {accuracy:g} kg: the solver converges at {best:.3f} kg; the last failure "
              f"was at {last_fail.payload:.3f} kg ({last_fail.message})")
    return best, reason, history, False


# ----------------------------------------------------------------------------------------------
# robust mode: the regularised maximum-payload BVP with the payload as an unknown parameter
# ----------------------------------------------------------------------------------------------
class _MaxLoad:
    """Callables of the regularised maximum-payload BVP for one model and bound kind.

    Unknowns at a node: ``Y = [x (h), ψ (h), z]`` (n = 2h + 1); parameter ``[mp]``.
    """

    def __init__(self, scenario, model, stiffness, eps, deadline, rate_weight_floor=0.0):
        self.K = kernels()["flex" if model == "flexible" else "rigid"]
        self.ml = self.K.maxload[scenario.bounds]
        self.model, self.scenario, self.stiffness = model, scenario, stiffness
        self.h = self.K.n // 2
        self.n = self.K.n + 1
        self.base = list(param_vector(scenario, stiffness=stiffness))
        for name in ("w6", "w8") if model == "flexible" else ():
            i = PARAM_NAMES.index(name)
            self.base[i] = max(self.base[i], float(rate_weight_floor))
        self.eps = float(eps)
        self.deadline = deadline
        self._bc_cache = {}
        # the rest states depend on the payload only through the static deflection (g > 0)
        self._ends_move = model == "flexible" and float(scenario.g) != 0.0

    def set_speed_scale(self, factor):
        """Scale the no-load speeds ω_s by ``factor`` (∞ → constant bounds): the bound homotopy."""
        for name, w in (("om1", self.scenario.omega_s[0]), ("om2", self.scenario.omega_s[1])):
            self.base[PARAM_NAMES.index(name)] = float(w) * float(factor)

    def solve(self, mesh, Y, p, tol, max_nodes):
        """One collocation solve (solve_bvp's algorithm, banded); returns ``(status, sol)`` — never raises."""
        try:
            with np.errstate(all="ignore"):
                sol = solve_banded_bvp(self.fun, self.bc, mesh, Y, p=p, fun_jac=self.fun_jac, bc_jac=self.bc_jac,
                                       tol=tol, max_nodes=max_nodes, bc_tol=float(self.scenario.bc_tol))
            ok = sol.status == 0 and bool(np.all(np.isfinite(sol.p)))
            return (0 if ok else (sol.status or 4)), sol
        except _Abort as exc:
            return exc.status, None
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError):
            return 2, None

    def params(self, mp):
        q = list(self.base)
        q[_MP] = float(mp)
        return tuple(q) + (self.eps,)

    def _check(self, F):
        if not np.all(np.isfinite(F)):
            raise _Abort(4)
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _Abort(5)

    def fun(self, t, Y, p):
        F = self.ml["rhs"](Y, self.params(p[0]))[0]
        self._check(F)
        return F

    def fun_jac(self, t, Y, p):
        A, B = self.ml["jac"](Y, self.params(p[0]))
        self._check(A)
        return A, B

    def ends(self, mp):
        key = round(float(mp), 12) if self._ends_move else 0.0
        if key not in self._bc_cache:
            if len(self._bc_cache) > 64:
                self._bc_cache.clear()
            self._bc_cache[key] = boundary_states(self.scenario, payload=mp, stiffness=self.stiffness,
                                                  model=self.model)
        return self._bc_cache[key]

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
        if not self._ends_move:
            return dya, dyb, dp
        d = 1e-6 * max(1.0, abs(p[0]))
        a0, af = self.ends(p[0] + d)
        b0, bf = self.ends(p[0] - d)
        dp[:h, 0] = -(a0 - b0) / (2 * d)
        dp[h:2 * h, 0] = -(af - bf) / (2 * d)
        return dya, dyb, dp


def _gap(ml, sol):
    """Certified width of the bracket: ``ε ∫ Σ r_i τ_i² (ln 2 − φ(s_i)) dt``.

    ``J_ε(p_max) ≥ J_ε*`` with the barrier ``φ ≤ ln 2`` on any admissible motion gives
    ``p_max − p(ε) ≤ ε (∫ L̃_max − ∫ L̃(ε))``; the effort part of ``∫ L̃_max`` is at most
    ``tf Σ r τ² ln 2`` and its state part (W ≠ 0) is taken from the current trajectory.
    """
    t = sol.x
    Y = sol.y
    pt = ml.params(sol.p[0])
    u = ml.ml["torque"](Y, pt)[0]
    tau = np.asarray(ml.scenario.tau_s, float)[:, None]
    if ml.scenario.bounds == "speed":
        om = np.asarray(ml.scenario.omega_s, float)[:, None]
        speed = Y[[1, 3]]
        c = -tau / om * speed
    else:
        c = 0.0
    s = np.clip((u - c) / tau, -1 + 1e-15, 1 - 1e-15)
    phi = 0.5 * ((1 + s) * np.log1p(s) + (1 - s) * np.log1p(-s))
    r = np.asarray(ml.scenario.R, float)[:, None]
    integrand = np.sum(r * tau * tau * (math.log(2.0) - phi), axis=0)
    return ml.eps * float(np.trapezoid(integrand, t))


def _start_guess(scenario, model, payload, stiffness, time_budget, tol, remesh):
    """Least-effort solution at ``payload`` (bounds relaxed if needed) → initial Y, ε0 and mesh."""
    run = solve_rigid if model == "rigid" else solve
    kw = {"tol": tol} if model == "rigid" else {"stiffness": stiffness, "modified_law": False, "tol": tol}
    base = run(scenario, payload=payload, time_budget=time_budget, **kw)
    relaxed = False
    if not base.success:
        # the bounds may be too tight at this payload: relax them to get a smooth guess
        loose = scenario.replace(tau_s=tuple(100 * t for t in scenario.tau_s),
                                 omega_s=tuple(100 * w for w in scenario.omega_s))
        base = run(loose, payload=payload, time_budget=time_budget, **kw)
        relaxed = True
        if not base.success:
            return None
    K = kernels()["flex" if model == "flexible" else "rigid"]
    native = base.sol.x
    t = native if remesh is None else np.linspace(0.0, float(scenario.tf), int(remesh))
    Yb = base.sol.sol(t)
    h = K.n // 2
    p = param_vector(scenario, payload=payload, stiffness=stiffness if model == "flexible" else None)
    from flexjoint.solvers.solve import _Problem, ControlLaw  # the least-effort torques, with their saturation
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
    # the same guess on the least-effort solution's own mesh, tried if the coarse one fails
    Yn = base.sol.sol(native)
    zn = eps0 * np.interp(native, t, cumulative_trapezoid(integrand, t, initial=0.0))
    fallback = (native, np.vstack([Yn[:h], eps0 * Yn[h:], zn]))
    return t, Y, eps0, relaxed, fallback


def _speed_homotopy(ml, mesh, Y, p, tol, max_nodes, result, progress, cancel):
    """Continue from constant-like bounds (ω_s × 1e4) to the real speed–torque line at ε0."""
    good = 1e4
    targets = [1e4, 30.0, 8.0, 3.0, 1.5, 1.0]
    i, tries = 0, 0
    while i < len(targets):
        if _cancelled(cancel):
            return None
        f = targets[i]
        ml.set_speed_scale(f)
        t0 = time.perf_counter()
        status, sol = ml.solve(mesh, Y, p, tol, max(2 * mesh.size, 1000))
        step = SearchStep(index=len(result.history), payload=float(sol.p[0]) if sol is not None else float("nan"),
                          step=float(f), converged=status == 0, status=status,
                          message=f"bringing in the speed–torque line: ω_s × {f:g}; " + STATUS_MESSAGES.get(status, ""),
                          end_error=float("nan"), nodes=int(sol.x.size) if sol is not None else 0,
                          wall_time=time.perf_counter() - t0, eps=ml.eps)
        result.history.append(step)
        if progress is not None:
            progress(step)
        if status == 0:
            mesh, Y, p, good = sol.x, sol.y, sol.p, f
            i += 1
            tries = 0
            continue
        tries += 1
        if tries > 3 or status == 5:
            return None
        targets.insert(i, math.sqrt(good * f))
        del targets[i + 1]
        targets.insert(i + 1, f)
    return mesh, Y, p


def _solution_from_maxload(ml: _MaxLoad, sol, scenario, samples=401) -> Solution:
    """A :class:`Solution` for the trajectory at the maximum (for the charts and CSV)."""
    from flexjoint.solvers.solve import _Problem, ControlLaw
    t = np.linspace(0.0, float(scenario.tf), samples)
    Y = sol.sol(t)
    mp = float(sol.p[0])
    pt = ml.params(mp)
    u = ml.ml["torque"](Y, pt)[0]
    h = ml.h
    prob = _Problem(ml.model, scenario.bounds, pt[:-1], None, None, ControlLaw(), float(scenario.tf), None)
    _, u_star, lo, hi, _ = prob.torques(t, Y[: 2 * h])
    x, lam = Y[:h], Y[h:2 * h]
    links = np.vstack([x[0] + x[4], x[2] + x[6]]) if ml.model == "flexible" else np.vstack([x[0], x[2]])
    elbow, tip = kinematics.forward_kinematics(links[0], links[1], scenario.L)
    r = np.asarray(scenario.R, float)
    w = np.asarray(scenario.state_weights[:h], float)
    effort = 0.5 * float(np.trapezoid(r @ (u * u), t))
    state = 0.5 * float(np.trapezoid(w @ (x * x), t))
    bc_res = float(np.max(np.abs(ml.bc(sol.y[:, 0], sol.y[:, -1], sol.p))))
    return Solution(success=True, status=0, message="trajectory at the maximum payload (robust mode)",
                    model=ml.model, t=t, x=x, costate=lam, u=u, u_star=u_star, u_lower=lo, u_upper=hi,
                    link_angles=links, tip=np.asarray(tip), elbow=np.asarray(elbow),
                    cost={"effort": effort, "state": state, "total": effort + state}, bc_residual=bc_res,
                    collocation_residual=float(np.max(sol.rms_residuals)), nodes=int(sol.x.size), mesh=sol.x,
                    wall_time=0.0, payload=mp, stiffness=tuple(ml.stiffness or ()), scenario=scenario, sol=None)


def robust_max_payload(scenario, *, model="flexible", stiffness=None, rel_gap=1e-3, shrink=0.7,
                       max_steps=40, progress=None, cancel=None, time_budget=None, tol=3e-2,
                       max_nodes=None, predictor=True, remesh=151,
                       rate_weight_floor=10.0) -> PayloadResult:
    """Feasibility limit of the payload by the regularised maximum-payload BVP (see module docstring).

    Parameters
    ----------
    scenario : Scenario; ``search.start`` is the payload of the starting least-effort solve.
    model : "flexible" or "rigid".  stiffness : override (N·m/rad, 2-tuple) for the flexible arm.
    rel_gap : stop when the certified bracket ``[p(ε), p(ε) + εB]`` is narrower than this fraction.
    shrink : factor applied to ε after each converged step (halved towards 1 after a failure).
    time_budget : seconds for the whole search.
    """
    t_start = time.perf_counter()
    stiffness = tuple(scenario.k) if stiffness is None else tuple(float(v) for v in stiffness)
    deadline = None if time_budget is None else t_start + float(time_budget)
    tol = float(scenario.tol if tol is None else tol)
    max_nodes = int(scenario.max_nodes if max_nodes is None else max_nodes)
    # The start solve seeds the continuation only; at exactly 0 kg the least-effort conditions of a
    # horizontal arm with W = 0 make a poor (near-degenerate) start, so start from at least 1 kg.
    start_payload = float(scenario.search_start) if scenario.search_start > 0 else 1.0
    guess = _start_guess(scenario, model, start_payload, stiffness, time_budget, tol, remesh)
    if (guess is None or guess[3]) and start_payload > 0:
        # no start, or bounds too tight at the start payload: start from 0 kg instead (relaxed if need be)
        start_payload = 0.0
        guess = _start_guess(scenario, model, start_payload, stiffness, time_budget, tol, remesh)
    result = PayloadResult(method="robust", success=False, payload=float("nan"), reason="")

    def unstarted(why, suspect):
        # The continuation has no admissible start: tell "no motion at all" from "the method could
        # not start" by the direct feasibility check at 0 kg (``suspect``: our own evidence points to
        # infeasibility — the least-effort motion at 0 kg already needed relaxed bounds).
        if not result.cancelled:
            verdict, text = _zero_payload_verdict(scenario, model, stiffness)
            if verdict == "infeasible" or (verdict == "undecided" and suspect):
                result.payload = 0.0
                result.reason = _infeasible_reason(scenario, f"{why}; {text}")
            else:
                result.reason = f"could not start: {why}; {text}" + (
                    " — use the direct method for this case" if verdict == "feasible" else "")
        result.wall_time = time.perf_counter() - t_start
        return result

    if guess is None:
        return unstarted("the least-effort problem did not converge at the start payload even with relaxed "
                         "torque bounds", suspect=start_payload <= 0)
    mesh, Y, eps, relaxed, fallback = guess
    # first-step fallbacks: the least-effort mesh itself, then a stronger regularisation (3 ε0)
    starts = [(fallback[0], fallback[1], eps), (fallback[0], fallback[1], 3.0 * eps)]
    ml = _MaxLoad(scenario, model, stiffness, eps, deadline, rate_weight_floor)
    p = np.array([start_payload])
    if scenario.bounds == "speed":
        # The start guess matches the constant-bound form (u = τ s); bring the speed–torque line in
        # gradually at ε0: ω_s × 1e4 (≈ constant bounds) → ω_s.
        done = _speed_homotopy(ml, mesh, Y, p, tol, max_nodes, result, progress, cancel)
        if done is None:
            if _cancelled(cancel):
                result.cancelled = True
                result.reason = "stopped by the user"
            return unstarted(f"the speed–torque bounds could not be brought in at {start_payload:g} kg (homotopy "
                             "from constant bounds did not converge)", suspect=relaxed and start_payload <= 0)
        mesh, Y, p = done
    best = None          # (sol, eps, gap) of the last converged step
    prev = None          # (sol, eps) of the one before, for the secant predictor
    log_step = -math.log(shrink)
    failures = 0
    for k in range(max_steps):
        if _cancelled(cancel):
            result.cancelled = True
            result.reason = "stopped by the user"
            break
        ml.eps = eps
        t0 = time.perf_counter()
        # a failing step should fail fast: cap its mesh growth
        cap = min(max_nodes, max(3 * mesh.size, 3000)) if best is None else min(max_nodes, max(2 * best[0].x.size, 1000))
        status, sol = ml.solve(mesh, Y, p, tol, cap)
        ok = status == 0
        mp = float(sol.p[0]) if sol is not None else float("nan")
        gap = _gap(ml, sol) if ok else float("nan")
        if ok and best is not None and best[1] > eps:
            # With state weights the certified part of the gap misses the state cost at the maximum;
            # guard it with the remaining rise extrapolated from the last step (p linear in ε), × 2.
            rise = (mp - float(best[0].p[0])) * eps / (best[1] - eps)
            gap = max(gap, 2.0 * max(rise, 0.0))
        end_error = float(np.max(np.abs(ml.bc(sol.y[:, 0], sol.y[:, -1], sol.p)))) if sol is not None else np.inf
        step = SearchStep(index=k, payload=mp, step=float("nan"), converged=ok, status=status,
                          message=STATUS_MESSAGES.get(status, ""), end_error=end_error,
                          nodes=int(sol.x.size) if sol is not None else 0, wall_time=time.perf_counter() - t0,
                          eps=eps, upper_bound=mp + gap if ok else float("nan"))
        result.history.append(step)
        if progress is not None:
            progress(step)
        if status == 5:
            result.reason = "the time budget ran out"
            break
        if ok:
            if best is not None:
                prev = (best[0], best[1])
            best = (sol, eps, gap)
            failures = 0
            if k > 0 and gap <= rel_gap * max(abs(mp), 1e-3):
                result.reason = (f"converged: the maximum lies in [{mp:.4f}, {mp + gap:.4f}] kg "
                                 f"(certified gap {gap / max(abs(mp), 1e-9):.3%} ≤ {rel_gap:.3%})")
                break
            if k > 0:
                log_step = min(log_step * 1.5, math.log(8.0))
            new_eps = eps * math.exp(-log_step)
            # a fresh coarse mesh each step (solve_bvp only ever adds nodes): it refines where needed
            mesh = sol.x if remesh is None else np.linspace(0.0, float(scenario.tf), int(remesh))
            Y, p = sol.sol(mesh), sol.p
            if predictor and prev is not None:
                # secant predictor in log ε: Y(ε') ≈ Y + (Y − Y_prev)·Δlog ε' / Δlog ε
                a = math.log(new_eps / eps) / math.log(eps / prev[1])
                Y = Y + a * (Y - prev[0].sol(mesh))
                p = sol.p + a * (sol.p - prev[0].p)
            eps = new_eps
        else:
            failures += 1
            if best is None and starts:
                mesh, Y, eps = starts.pop(0)
                p = np.array([start_payload])
                continue
            if best is None or failures > 5:
                result.reason = f"the continuation stalled at ε = {eps:.3g}: {STATUS_MESSAGES.get(status, '')}"
                break
            # back off: a gentler reduction of ε from the last converged step, no predictor
            log_step /= 3.0
            eps = best[1] * math.exp(-log_step)
            mesh = best[0].x if remesh is None else np.linspace(0.0, float(scenario.tf), int(remesh))
            Y, p = best[0].sol(mesh), best[0].p
    else:
        result.reason = f"stopped after {max_steps} continuation steps"
    result.wall_time = time.perf_counter() - t_start
    converged = result.reason.startswith("converged")
    below_zero = best is not None and converged and best[0].p[0] + best[2] < 0   # certified: limit < 0 kg
    if (relaxed and start_payload <= 0 and not result.cancelled
            and (below_zero or best is None or not converged)):
        # no least-effort motion within the bounds at 0 kg, and no admissible motion with mp ≥ 0 found
        # from there: infeasible unless the independent check finds a motion at 0 kg
        verdict, text = ("infeasible", "") if below_zero else _zero_payload_verdict(scenario, model, stiffness)
        if verdict != "feasible":
            result.success = False
            result.payload = 0.0
            result.reason = _infeasible_reason(
                scenario, "the least-effort motion at 0 kg needs torques beyond the bounds and the maximum-payload "
                          f"continuation found no admissible motion ({result.reason}{'; ' + text if text else ''})")
            if best is not None:
                result.details = {"lower_bound": float(best[0].p[0]), "upper_bound": float(best[0].p[0] + best[2])}
            return result
    if best is None:
        return result
    sol, eps_b, gap = best
    mp = float(sol.p[0])
    result.payload = mp
    result.details = {"lower_bound": mp, "upper_bound": mp + gap, "eps": eps_b, "gap": gap,
                      "start_payload": start_payload, "model": model, "stiffness": stiffness,
                      "steps": len(result.history)}
    if mp + gap < 0:
        result.success = False
        result.payload = 0.0
        result.reason = _infeasible_reason(scenario, f"the limit lies below 0 kg: [{mp:.3f}, {mp + gap:.3f}] kg")
        return result
    ml.eps = eps_b
    result.solution = _solution_from_maxload(ml, sol, scenario)
    result.success = converged
    if not result.reason.startswith("converged"):
        result.reason += f"; best certified bracket [{mp:.4f}, {mp + gap:.4f}] kg"
    return result


def max_payload(scenario, method: str = "robust", *, progress=None, cancel=None, time_budget=None,
                stiffness=None, **kw) -> PayloadResult:
    """Maximum payload of ``scenario`` by ``method`` ("paper", "robust" or "direct"); see module docstring."""
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: choose one of {', '.join(METHODS)}")
    if method == "robust":
        return robust_max_payload(scenario, progress=progress, cancel=cancel, time_budget=time_budget,
                                  stiffness=stiffness, **kw)
    if method == "direct":
        return _direct(scenario, progress=progress, stiffness=stiffness, **kw)
    return _paper(scenario, progress=progress, cancel=cancel, time_budget=time_budget, stiffness=stiffness, **kw)


def _paper(scenario, *, progress, cancel, time_budget, stiffness=None, trial_budget=None, max_nodes=None):
    t_start = time.perf_counter()
    deadline = None if time_budget is None else t_start + float(time_budget)
    state = {"guess": None, "best": None}

    def feasible(mp):
        budget = trial_budget
        if deadline is not None:
            left = deadline - time.perf_counter()
            budget = left if budget is None else min(budget, left)
            if left <= 0:
                return False, {"status": 5, "message": STATUS_MESSAGES[5]}
        s = solve(scenario, payload=mp, stiffness=stiffness, guess=state["guess"], modified_law=False,
                  time_budget=budget, max_nodes=max_nodes)
        if s.success:
            state["guess"] = s
            state["best"] = s
        return s.success, {"status": s.status, "message": s.message, "end_error": s.bc_residual, "nodes": s.nodes}

    def out_of_time():
        return deadline is not None and time.perf_counter() > deadline

    def search(start, offset=0):
        def numbered(h):  # steps of a restarted search continue the numbering of the first
            h.index += offset
            if progress is not None:
                progress(h)
        return paper_search(feasible, start, float(scenario.search_step), float(scenario.search_accuracy),
                            progress=numbered, cancel=lambda: _cancelled(cancel) or out_of_time())

    start = float(scenario.search_start)
    best, reason, history, cancelled = search(start)
    stopped = _cancelled(cancel) or out_of_time() or (history and history[-1].status == 5)
    if best is None and start > 0 and not stopped:
        # Fig. 3 starts where the user said; a failure there says nothing about lighter payloads
        best, reason, more, cancelled = search(0.0, offset=len(history))
        history += more
        reason = f"the solver did not converge at the start payload {start:g} kg, so the search restarted from 0 kg; " + reason
        stopped = _cancelled(cancel) or out_of_time() or history[-1].status == 5
    if out_of_time() and not _cancelled(cancel):
        reason = "the time budget ran out; " + reason
        cancelled = False
    if best is None and not stopped:
        # not even 0 kg converges: ask the independent feasibility check whether any motion exists
        verdict, text = _zero_payload_verdict(scenario, "flexible", stiffness)
        why = f"the paper's solver did not converge even at 0 kg ({history[-1].message})"
        if verdict == "feasible":
            reason = (f"{why}, although {text}: the paper's method cannot answer this case — use the robust or "
                      "direct method")
        else:
            reason = _infeasible_reason(scenario, f"{why}; {text}")
    return PayloadResult(method="paper", success=best is not None, payload=float(best) if best is not None else 0.0,
                         reason=reason, solution=state["best"], history=history,
                         wall_time=time.perf_counter() - t_start, cancelled=cancelled,
                         details={"accuracy": scenario.search_accuracy, "tol": scenario.tol,
                                  "max_nodes": scenario.max_nodes if max_nodes is None else max_nodes})


def _direct(scenario, *, progress=None, stiffness=None, intervals=100, **kw):
    from flexjoint.solvers import direct
    sc = scenario if stiffness is None else scenario.replace(k=tuple(stiffness))
    t0 = time.perf_counter()
    r = direct.max_payload_direct(sc, intervals=intervals, **kw)
    step = SearchStep(index=0, payload=float(r.payload), step=float("nan"), converged=bool(r.success), status=0 if r.success else 1,
                      message=r.message, end_error=float(getattr(r, "max_defect", float("nan"))), nodes=int(intervals) + 1,
                      wall_time=time.perf_counter() - t0)
    if progress is not None:
        progress(step)
    reason = r.message
    if r.message == direct.INFEASIBLE_AT_ZERO:
        reason = _infeasible_reason(sc, f"the direct transcription finds no motion within the bounds at 0 kg "
                                        f"(IPOPT: {r.status})")
    return PayloadResult(method="direct", success=bool(r.success), payload=float(r.payload), reason=reason,
                         solution=None, history=[step], wall_time=time.perf_counter() - t0,
                         details={"intervals": intervals, "scheme": getattr(r, "scheme", ""), "status": r.status,
                                  "max_defect": getattr(r, "max_defect", float("nan")), "result": r})
