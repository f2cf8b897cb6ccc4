"""A certificate of Pontryagin's necessary conditions for a solved trajectory (docs/method.md §4).

The indirect method's answer is only a candidate: a solution of the boundary value problem that
Pontryagin's conditions define.  This module checks those conditions on the solution itself
(its collocation spline, the costates in it and the torque law applied to them) with the
generated kernels, independently of what the solver reports about itself:

``hamiltonian``
    The problem is autonomous with a fixed final time, so ``H = L + ψᵀ f`` is constant along an
    optimal arc (with eq. 24's ramps: on ``[t1, t2]``, where the law is optimal).
``stationarity``
    Where a torque is strictly inside its bounds, ``∂H/∂u = 0``.
``bound_sign``
    Where a torque rides a bound, ``∂H/∂u`` pushes outward: ``≤ 0`` on the upper bound, ``≥ 0`` on
    the lower one (the bound, not the minimiser, stops it).
``minimum``
    The principle itself: no admissible torque, of :data:`CANDIDATES` per joint between that
    instant's bounds (the other joints' torques kept), gives a lower ``H``.
``dynamics``
    The state equations ``x' = f(x, u)`` (eqs. 4/29) with the torque applied, ``x'`` from the
    spline's derivative.
``costate``
    ``ψ' = −∂H/∂x`` (with a state-dependent bound, eq. 36, plus ``−(∂H/∂u)(∂U/∂x)`` where the
    torque rides it), ``ψ'`` from the spline's derivative.
``boundary``
    The end conditions: every state at its given value at ``t = 0`` and ``t = tf`` (the arm at rest
    at both ends, eq. 37).  The end states are fully given, so the costates are free at both ends:
    no transversality condition remains.
``collocation``
    The collocation residual of every mesh interval, recomputed as ``solve_bvp`` defines it (the
    rms over the interval of ``(S' − F(S)) / (1 + |F|)`` by Lobatto quadrature).

Each condition has a residual, a tolerance derived from the scenario's solver tolerances
(:func:`tolerances`), the scale the residual is relative to, and the time of its worst point.
The torque's switching structure (:class:`Arc`: which joint rides which bound when) comes with it.

:func:`certify` takes a :class:`~flexjoint.solvers.solve.Solution`; :func:`certify_arrays` is the
same check on sampled arrays, so a test can hand it a wrong solution (costates perturbed, a torque
clipped at the wrong bound, the states of another payload) and see which condition catches it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexjoint.model.kernels import kernels, param_vector, saturate

__all__ = ["CONDITIONS", "CANDIDATES", "Condition", "Arc", "Certificate", "certify", "certify_arrays", "samples",
           "tolerances"]

#: The conditions in the order they are reported.
CONDITIONS = ("hamiltonian", "stationarity", "bound_sign", "minimum", "dynamics", "costate", "boundary",
              "collocation")
#: Candidate torques per joint and instant for the minimum condition (both bounds included).
CANDIDATES = 41
#: A torque within this fraction of its stall torque of a bound rides it.
ON_BOUND = 1e-7
#: What each residual is relative to (said with it).
SCALES = {
    "hamiltonian": "the largest |L| + Σ|ψᵢ fᵢ| on the arc",
    "stationarity": "r·τs of the joint (|u − u*| as a share of the stall torque)",
    "bound_sign": "r·τs of the joint",
    "minimum": "½·r·τs² of the joint",
    "dynamics": "each state's peak |x'| + peak |x| / tf",
    "costate": "each costate's peak |ψ'| + peak |ψ| / tf",
    "boundary": "none, absolute (rad, rad/s)",
    "collocation": "1 + |F| (as solve_bvp)",
}


@dataclass(frozen=True)
class Condition:
    """One necessary condition: its residual against its tolerance.

    ``residual`` is relative to :data:`SCALES` ``[name]``; ``at`` is the time (s) of the worst point
    (NaN when the condition has no point to check, e.g. no torque inside its bounds).
    """

    name: str
    residual: float
    tolerance: float
    at: float = float("nan")
    points: int = 0

    @property
    def passed(self) -> bool:
        """The residual is within the tolerance (a condition with nothing to check passes)."""
        return bool(self.residual <= self.tolerance)

    @property
    def scale(self) -> str:
        return SCALES[self.name]


@dataclass(frozen=True)
class Arc:
    """A time interval ``[start, end]`` (s) on which joint ``joint`` (0-based) rides a bound:
    ``side`` "upper" or "lower", ``kind`` "constant" (±τs) or "speed" (the speed–torque line, eq. 36)."""

    joint: int
    side: str
    kind: str
    start: float
    end: float


@dataclass(frozen=True)
class Certificate:
    """Pontryagin's conditions checked on one solution (see the module docstring).

    ``t`` (m,) the checked times on ``interval``; ``H`` (m,) the Hamiltonian there and ``H_scale``
    the scale its residual is relative to; ``dHdu`` (n, m) ∂H/∂u per joint and ``torque_scale``
    (n,) its scale, r·τs; ``on_bound`` (n, m) +1 upper, −1 lower, 0 inside.
    """

    conditions: tuple[Condition, ...]
    arcs: tuple[Arc, ...]
    interval: tuple[float, float]
    t: np.ndarray
    H: np.ndarray
    dHdu: np.ndarray
    on_bound: np.ndarray
    H_scale: float = 1.0
    torque_scale: np.ndarray | None = None

    @property
    def passed(self) -> bool:
        """Every condition within its tolerance."""
        return all(c.passed for c in self.conditions)

    def __getitem__(self, name: str) -> Condition:
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the conditions outside their tolerance."""
        return tuple(c.name for c in self.conditions if not c.passed)

    def rows(self) -> list[dict]:
        """One dict per condition: name, residual, tolerance, passed, at (s), scale."""
        return [dict(condition=c.name, residual=c.residual, tolerance=c.tolerance, passed=c.passed,
                     at=c.at, points=c.points, scale=c.scale) for c in self.conditions]


def tolerances(scenario) -> dict[str, float]:
    """The tolerance of each condition, from the scenario's solver settings.

    The collocation tolerance ``tol`` bounds the rms of each interval's relative residual of the
    differential equations. The collocation residual, recomputed here, gets ``1.1·tol`` (the
    solver stops just below ``tol``; the tenth allows for evaluating it apart). The costate
    equations and the state equations, checked pointwise where the rms allows peaks of a few times
    it, get ``2·tol``, and
    the Hamiltonian, whose drift the same residual drives, ``tol``. The end conditions get
    ``bc_tol``. The torque law is exact algebra on the costates, so stationarity, the bound's sign
    and the minimum get 1e-6 (a millionth of the stall torque, or of its effort).
    """
    tol, bc_tol = float(scenario.tol), float(scenario.bc_tol)
    return {"hamiltonian": tol, "stationarity": 1e-6, "bound_sign": 1e-6, "minimum": 1e-6,
            "dynamics": 2 * tol, "costate": 2 * tol, "boundary": bc_tol, "collocation": 1.1 * tol}


def _hamiltonian(K, Y, u, p, r, w):
    """H = ½ Σ r u² + ½ Σ w x² + ψᵀ f at every column, and the scale |L| + Σ|ψᵢ fᵢ|."""
    h = Y.shape[0] // 2
    f = K.rhs(Y, u, p)[0][:h]
    x, psi = Y[:h], Y[h:]
    L = 0.5 * (r @ (u * u)) + 0.5 * (w @ (x * x))
    return L + np.sum(psi * f, axis=0), np.abs(L) + np.sum(np.abs(psi * f), axis=0)


def _model_rhs(K, control, Y, u, p, state_bounds, laws=None, Hu=None):
    """F(Y) of the boundary value problem, with the costate term of a state-dependent bound.
    ``laws`` (the control kernel's outputs at ``Y``) and ``Hu`` (∂H/∂u) when the caller has them."""
    F = np.array(K.rhs(Y, u, p)[0], dtype=float)
    if not state_bounds:
        return F
    u_star, _, lo, hi, dlo, dhi = control(Y, p) if laws is None else laws
    _, lo_act, hi_act = saturate(u_star, lo, hi)
    h = Y.shape[0] // 2
    Hu = K.dHdu(Y, u, p)[0] if Hu is None else Hu
    for a in range(u.shape[0]):
        grad = np.where(lo_act[a][None, :], dlo[a, :h], np.where(hi_act[a][None, :], dhi[a, :h], 0.0))
        F[h:] -= Hu[a][None, :] * grad
    return F


def _worst(values, t):
    """(max, time of the max, count) of a residual array over points ``t`` (NaN time when empty)."""
    values = np.asarray(values, float)
    if values.size == 0:
        return 0.0, float("nan"), 0
    k = int(np.nanargmax(values)) if np.any(np.isfinite(values)) else 0
    return float(values[k]), float(t[k % t.size]), int(values.size)


def _arcs(t, side, kind) -> tuple[Arc, ...]:
    out = []
    for j in range(side.shape[0]):
        for s, name in ((1, "upper"), (-1, "lower")):
            on = side[j] == s
            if not np.any(on):
                continue
            edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
            for a, b in zip(edges[::2], edges[1::2]):
                out.append(Arc(joint=j, side=name, kind=kind, start=float(t[a]), end=float(t[b - 1])))
    return tuple(sorted(out, key=lambda arc: (arc.joint, arc.start)))


def certify_arrays(scenario, model, t, Y, dY, *, u=None, ends=None, mesh=None, spline=None) -> Certificate:
    """Check Pontryagin's conditions on sampled arrays.

    Parameters
    ----------
    scenario : the scenario the trajectory claims to solve (its parameters, weights, bounds).
    model : "flexible" or "rigid".
    t : (m,) increasing times on the interval of the optimal law.
    Y : (N, m) states then costates at ``t`` (:mod:`flexjoint.model.layout` order).
    dY : (N, m) their time derivatives (the spline's).
    u : (n, m) the torques applied; default the clipped optimal law of ``Y`` (eqs. 22/34–36).
    ends : ``(x(0), x(tf))`` of the whole trajectory (ramps included), for the end conditions;
        default the first and last columns of ``Y``.
    mesh, spline : the collocation mesh (k,) and a callable ``spline(t) -> (Y, dY)``, for the
        per-interval collocation residual (skipped, 0 points, without them).
    """
    from flexjoint.solvers.solve import boundary_states  # the solver's layer: its end states

    n = int(scenario.n)
    K = kernels(n)["flex" if model == "flexible" else "rigid"]
    kind = scenario.bounds
    control = K.control[kind]
    p = param_vector(scenario)
    h = Y.shape[0] // 2
    r = np.asarray(scenario.R, float)
    w = np.asarray(scenario.state_weights[:h], float)
    tau = np.asarray(scenario.tau_s, float)
    tol = tolerances(scenario)
    t = np.asarray(t, float)
    Y = np.asarray(Y, float)
    dY = np.asarray(dY, float)

    laws = control(Y, p)
    u_star, _, lo, hi, _, _ = laws
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if u is None:
        u = saturate(u_star, lo, hi)[0]
    u = np.asarray(u, float)
    band = ON_BOUND * tau[:, None]
    side = np.where(u >= hi - band, 1, np.where(u <= lo + band, -1, 0))
    conditions = []

    def check(name, values, times):
        residual, at, points = _worst(values, np.asarray(times, float))
        return Condition(name, residual, tol[name], at=at, points=points)

    # H constant on the arc
    H, H_terms = _hamiltonian(K, Y, u, p, r, w)
    Hbar = float(np.median(H))
    H_scale = max(float(np.max(H_terms)), 1e-300)
    conditions.append(check("hamiltonian", np.abs(H - Hbar) / H_scale, t))

    # ∂H/∂u: zero inside, pushing outward on a bound
    Hu_all = K.dHdu(Y, u, p)
    Hu, Huu = np.asarray(Hu_all[0], float), np.asarray(Hu_all[2], float)
    scale_u = (r * tau)[:, None]
    inside = side == 0
    stat = np.where(inside, np.abs(Hu) / scale_u, np.nan)
    tt = np.broadcast_to(t, Hu.shape)
    conditions.append(check("stationarity", stat[inside], tt[inside]))
    wrong_way = np.where(side == 1, np.maximum(Hu, 0.0), np.where(side == -1, np.maximum(-Hu, 0.0), 0.0)) / scale_u
    riding = side != 0
    conditions.append(check("bound_sign", wrong_way[riding], tt[riding]))

    # the minimum principle over a grid of admissible torques, one joint at a time. With the
    # torque entering f affinely and L quadratically, H(c) − H(u) = Hu·δ + ½·Huu·δ² exactly; that is
    # checked on every point against the full H at both bounds, and where it does not hold the
    # grid is evaluated with the full H instead.
    frac = np.linspace(0.0, 1.0, CANDIDATES)
    drops = np.zeros((n, t.size))
    for a in range(n):
        cand = lo[a][None, :] + frac[:, None] * (hi[a] - lo[a])[None, :]  # (C, m)
        delta = cand - u[a][None, :]
        change = Hu[a][None, :] * delta + 0.5 * Huu[a, a][None, :] * delta ** 2
        at_bounds = np.repeat(u[:, None, :], 2, axis=1)  # (n, 2, m): joint a at its bounds
        at_bounds[a] = np.stack([lo[a], hi[a]])
        H_ends = _hamiltonian(K, np.tile(Y, 2), at_bounds.reshape(n, -1), p, r, w)[0].reshape(2, t.size)
        exact = np.abs(H_ends - H[None, :] - change[[0, -1]]) <= 1e-9 * (1.0 + H_terms[None, :])
        bad = ~np.all(exact, axis=0)
        if np.any(bad):
            U = np.repeat(u[:, None, bad], CANDIDATES, axis=1)
            U[a] = cand[:, bad]
            Hc = _hamiltonian(K, np.tile(Y[:, bad], CANDIDATES), U.reshape(n, -1), p, r, w)[0]
            change[:, bad] = Hc.reshape(CANDIDATES, -1) - H[None, bad]
        drops[a] = np.max(-change, axis=0) / (0.5 * r[a] * tau[a] ** 2)
    admissible = np.all(hi >= lo, axis=0)
    conditions.append(check("minimum", np.maximum(drops[:, admissible], 0.0).max(axis=0)
                            if np.any(admissible) else [], t[admissible]))

    # x' = f(x, u) and ψ' = −∂H/∂x (+ the state-bound term), each row against its own scale
    F = _model_rhs(K, control, Y, u, p, kind == "speed", laws=laws, Hu=Hu)
    span = max(float(t[-1] - t[0]), 1e-300)
    row_scale = np.max(np.abs(F), axis=1) + np.max(np.abs(Y), axis=1) / span
    rel = np.abs(dY - F) / np.maximum(row_scale, 1e-300)[:, None]
    conditions.append(check("dynamics", np.max(rel[:h], axis=0), t))
    conditions.append(check("costate", np.max(rel[h:], axis=0), t))

    # end conditions
    x0, xf = boundary_states(scenario, model=model)
    first, last = (Y[:h, 0], Y[:h, -1]) if ends is None else ends
    end_res = np.array([np.max(np.abs(np.asarray(first) - x0)), np.max(np.abs(np.asarray(last) - xf))])
    conditions.append(Condition("boundary", float(end_res.max()), tol["boundary"],
                                at=float(scenario.tf) if end_res[1] >= end_res[0] else 0.0, points=2))

    # collocation residual per interval (solve_bvp's rms by Lobatto quadrature)
    if mesh is not None and spline is not None and len(mesh) > 1:
        mesh = np.asarray(mesh, float)
        hstep = np.diff(mesh)
        mid = mesh[:-1] + 0.5 * hstep
        off = 0.5 * hstep * np.sqrt(3.0 / 7.0)
        parts = []
        for tq in (mid, mid - off, mid + off):
            Yq, dYq = spline(tq)
            cq = control(Yq, p)
            u_q = saturate(cq[0], cq[2], cq[3])[0]
            Fq = _model_rhs(K, control, Yq, u_q, p, kind == "speed", laws=cq)
            parts.append(np.sum(((dYq - Fq) / (1 + np.abs(Fq))) ** 2, axis=0))
        rms = np.sqrt(0.5 * (32 / 45 * parts[0] + 49 / 90 * (parts[1] + parts[2])))
        conditions.append(check("collocation", rms, mid))
    else:
        conditions.append(check("collocation", [], []))
    return Certificate(conditions=tuple(conditions), arcs=_arcs(t, side, kind), interval=(float(t[0]), float(t[-1])),
                       t=t, H=H, dHdu=Hu, on_bound=side, H_scale=H_scale, torque_scale=r * tau)


def _bvp_spline(solution):
    """The boundary value problem's own spline (a scipy ``PPoly`` or alike) and its mesh."""
    traj = solution.sol
    bvp = getattr(traj, "bvp", traj)
    spline = getattr(bvp, "sol", None)
    if spline is None or not hasattr(spline, "derivative"):
        return None, None
    return spline, np.asarray(bvp.x, float)


def samples(solution) -> dict | None:
    """What :func:`certify` checks, as keyword arguments of :func:`certify_arrays`.

    The times are the output grid inside the optimal law's interval (``[t1, t2]`` with eq. 24's
    ramps, else ``[0, tf]``), every collocation node and every interval's midpoint; the values and
    derivatives are the collocation spline's (the torque, by default, the clipped law of its
    costates); ``ends`` the whole trajectory's states at 0 and tf (ramps included). ``None`` for a
    solution without a spline (not converged, or not from collocation).
    """
    if not solution.success:
        return None
    spline, mesh = _bvp_spline(solution)
    if spline is None:
        return None
    slope = spline.derivative()
    ta, tb = float(mesh[0]), float(mesh[-1])
    grid = np.asarray(solution.t, float)
    t = np.unique(np.concatenate([grid[(grid >= ta) & (grid <= tb)], mesh, 0.5 * (mesh[1:] + mesh[:-1])]))
    h = solution.x.shape[0]
    whole = solution.sol.sol(np.array([0.0, float(solution.scenario.tf)]))
    return dict(scenario=solution.scenario, model=solution.model, t=t, Y=spline(t), dY=slope(t),
                ends=(whole[:h, 0], whole[:h, 1]), mesh=mesh, spline=lambda tq: (spline(tq), slope(tq)))


def certify(solution) -> Certificate | None:
    """Pontryagin's conditions checked on a converged :class:`~flexjoint.solvers.solve.Solution`
    (at the points of :func:`samples`); ``None`` for a solution without a collocation spline."""
    kw = samples(solution)
    return None if kw is None else certify_arrays(**kw)
