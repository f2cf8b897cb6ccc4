"""Single solve of the optimal-control problem (paper eqs. 7–22, 29–36) by collocation.

The necessary conditions form a two-point boundary value problem — 8 states and 8 costates,
16 boundary conditions (start and end states fixed, eq. 37) — solved with
:func:`scipy.integrate.solve_bvp` (the same 4th-order collocation algorithm as MATLAB's ``bvp4c``
used by the paper) with the analytic Jacobian of :mod:`flexjoint.model.kernels`, run by
:func:`flexjoint.solvers.collocation.solve_banded_bvp` — that algorithm step for step, with a banded LAPACK
factorisation in place of SuperLU (same iterates, same meshes, about twice as fast here).

Unknown vector at a mesh node (shape (8n,) — columns of ``Y`` shape (8n, m), n joints; 16 for the
paper's arm): ``Y = [x1 … x4n, x4n+1 … x8n]``, states in :mod:`flexjoint.model.layout` order, then
their costates.

A solve never raises on non-convergence: :class:`Solution` carries a :class:`~flexjoint.status.Status`
(``status``), the collocation solver's detailed ``code`` (0–7, :data:`CODE_MESSAGES`) and a message
made from both. Only invalid arguments raise ``ValueError``.  What is solved is the scenario given:
to change the payload or the stiffness, solve ``scenario.replace(payload=…)`` (one way to vary a
scenario, so that the scenario is always the cache key of its result).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from flexjoint.model import kinematics
from flexjoint.model.errors import ScenarioError
from flexjoint.model.kernels import kernels, param_vector, saturate, total_jacobian
from flexjoint.model.layout import layout
from flexjoint.solvers.fixed_point import Anderson
from flexjoint.solvers.collocation import solve_banded_bvp
from flexjoint.status import CancelProbe, Status, message

__all__ = ["Solution", "solve", "solve_rigid", "boundary_states", "static_torque", "ControlLaw",
           "CODE_MESSAGES", "CODE_STATUS", "code_message", "build_solution", "check_mesh_memory",
           "BYTES_PER_NODE"]

#: The detail of each collocation code: 0–3 are the collocation solver's (solve_bvp's); 4–7 are ours.
CODE_MESSAGES = {
    0: "the collocation residual and all boundary conditions meet the requested tolerances",
    1: ("the mesh cap was reached before the residual met the tolerance. Near the "
        "maximum payload this means the torque bounds barely allow the motion; otherwise raise "
        "solver.max_nodes or loosen solver.tol"),
    2: ("the Newton iteration met a singular Jacobian — typically the torques sit on "
        "their bounds so long that the costates no longer steer the motion (payload too large for the "
        "bounds, or a poor initial guess)"),
    3: "the requested tolerance is below what double precision can resolve on this mesh",
    4: "the integration produced NaN or infinite values (the iteration diverged)",
    5: "the solve had not converged yet",
    6: "the boundary conditions are not met to solver.bc_tol",
    7: "the solve was stopped before it converged",
}
#: The status of each collocation code.
CODE_STATUS = {0: Status.CONVERGED, 1: Status.STALLED, 2: Status.STALLED, 3: Status.STALLED,
               4: Status.FAILED, 5: Status.BUDGET, 6: Status.STALLED, 7: Status.CANCELLED}


#: Memory one mesh node takes in a solve at its peak: the banded Newton matrix and its LU (16
#: unknowns × 70 band rows), the Jacobian blocks at the nodes and midpoints, the residuals. Measured:
#: 2.0 GiB for a solve that grew to 80 000 nodes (about 27 KiB each).
BYTES_PER_NODE = 28 * 1024
_MEMORY_ENV = "FLEXJOINT_MEMORY_LIMIT"


def memory_limit() -> int:
    """Bytes a single solve may plan to use: ``$FLEXJOINT_MEMORY_LIMIT`` (bytes), default 4 GiB."""
    try:
        return max(int(float(os.environ.get(_MEMORY_ENV, 4 * 2 ** 30))), 2 ** 20)
    except ValueError:
        return 4 * 2 ** 30


def check_mesh_memory(scenario, max_nodes=None) -> None:
    """Refuse a mesh cap whose solve would need more memory than :func:`memory_limit`.

    A refinement may double the mesh before the cap is checked, so the peak is ``2 × max_nodes``
    nodes of :data:`BYTES_PER_NODE` each. Raises :class:`ScenarioError` naming ``solver.max_nodes``.
    """
    cap = int(scenario.max_nodes if max_nodes is None else max_nodes)
    need, limit = 2 * cap * BYTES_PER_NODE, memory_limit()
    if need > limit:
        most = limit // (2 * BYTES_PER_NODE)
        raise ScenarioError("solver.max_nodes", cap, f"≤ {most:,}",
                            message=f"solver.max_nodes = {cap:,} is not allowed here: a solve may refine to "
                                    f"{2 * cap:,} nodes of about {BYTES_PER_NODE // 1024} KiB each, "
                                    f"{need / 2 ** 30:.1f} GiB, more than the {limit / 2 ** 30:.1f} GiB a solve may "
                                    f"use (FLEXJOINT_MEMORY_LIMIT); use solver.max_nodes ≤ {most:,}")


def code_message(code: int) -> str:
    """The message of a collocation code, made from its status: ``"did not converge: the mesh cap …"``."""
    return message(CODE_STATUS[code], CODE_MESSAGES[code])


class _Abort(Exception):
    """Raised inside the right-hand side to stop the collocation solver with a status of ours."""

    def __init__(self, status):
        super().__init__(status)
        self.status = status


@dataclass
class ControlLaw:
    """Which torque law the right-hand side uses.

    ``ramp = 0``: the saturated optimal law (eqs. 22/35). ``ramp > 0``: the modified law of eq. 24 —
    linear ramps from the static-equilibrium torque ``u0`` to ``u11 = U(t1)`` on ``[0, t1]`` and from
    ``u12 = U(t2)`` to ``uf`` on ``[t2, tf]``, the saturated optimal law between.
    """

    ramp: float = 0.0
    u0: np.ndarray | None = None
    uf: np.ndarray | None = None
    u11: np.ndarray | None = None
    u12: np.ndarray | None = None

    def ramp_line(self, side, tf):
        """Coefficients ``(a, b)`` (each (2,)) of the ``side`` ramp's straight line ``u = a + b t``."""
        t1, t2 = self.ramp, tf - self.ramp
        if side == "start":
            return self.u0, (self.u11 - self.u0) / t1
        slope = (self.uf - self.u12) / (tf - t2)
        return self.u12 - slope * t2, slope

    def ramp_torque(self, t, tf, side=None):
        """Prescribed ramp torques (n, len(t)) of eq. 24; NaN where the optimal law applies.

        ``side="start"``/``"end"`` evaluates that ramp's line at every ``t`` (used by the ramp
        integrations, which start exactly at ``t1``/``t2``).
        """
        t = np.atleast_1d(np.asarray(t, float))
        out = np.full((np.size(self.u0) if self.u0 is not None else 2, t.size), np.nan)
        if self.ramp <= 0:
            return out
        t1, t2 = self.ramp, tf - self.ramp
        a = (t < t1) if side is None else np.full(t.shape, side == "start")
        b = (t > t2) if side is None else np.full(t.shape, side == "end")
        for mask, which in ((a, "start"), (b, "end")):
            c0, c1 = self.ramp_line(which, tf)
            out[:, mask] = c0[:, None] + c1[:, None] * t[mask]
        return out


@dataclass
class Solution:
    """Result of one solve.

    ``status`` (:class:`~flexjoint.status.Status`) says what became of it, ``code`` the collocation
    solver's detail (:data:`CODE_MESSAGES`), ``message`` both in words; ``scenario`` is exactly the
    scenario solved (its payload and stiffness are :attr:`payload`, :attr:`stiffness`).
    Arrays are sampled on a uniform output grid ``t`` (shape (m,)); the collocation mesh itself is
    ``mesh`` (``nodes`` points).  For an arm of n joints (``scenario.n``; the paper's n = 2 below): ``x`` has shape (8, m) (flexible: :mod:`flexjoint.model.layout`) or (4, m)
    (rigid: θ1, θ1', θ3, θ3'); ``costate`` the same; ``u``, ``u_lower``, ``u_upper`` (2, m);
    ``link_angles`` (2, m) = [θ1, θ3]; ``tip`` (2, m) end-effector x, y; ``elbow`` (2, m).
    """

    status: Status
    code: int
    message: str
    model: str
    t: np.ndarray
    x: np.ndarray
    costate: np.ndarray
    u: np.ndarray
    u_star: np.ndarray
    u_lower: np.ndarray
    u_upper: np.ndarray
    link_angles: np.ndarray
    tip: np.ndarray
    elbow: np.ndarray
    cost: dict
    bc_residual: float
    collocation_residual: float
    nodes: int
    mesh: np.ndarray
    wall_time: float
    scenario: object
    sol: object = field(default=None, repr=False)
    law: ControlLaw | None = None
    first_pass: "Solution | None" = field(default=None, repr=False)
    ramp_jump: float = float("nan")  # eq. 24: largest torque jump at t1, t2 (N·m); NaN without ramps
    ramp_passes_done: int = 0        # eq. 24: re-solves made (0 without ramps)
    ramp_values: tuple | None = None  # eq. 24: (U(t1), U(t2)) of the optimal law after the last re-solve
    joints: np.ndarray | None = field(default=None, repr=False)  # (n, 2, m) ends of the links; [-1] is the tip
    # Pontryagin's conditions checked on this solution (flexjoint.solvers.certificate.certify), when a
    # caller asked for them; solve() itself does not
    certificate: object = field(default=None, repr=False)
    # "direct" when this solution was found from a direct transcription's answer as its guess, after a
    # cold start did not converge (flexjoint.solvers.direct.solve_with_direct_start)
    started_from: str = "cold"

    @property
    def success(self) -> bool:
        """Converged (``status`` is CONVERGED)."""
        return self.status is Status.CONVERGED

    @property
    def payload(self) -> float:
        """The tip payload of the scenario solved, kg."""
        return float(self.scenario.payload)

    @property
    def stiffness(self) -> tuple:
        """The joint stiffness of the scenario solved, N·m/rad."""
        return tuple(self.scenario.k)

    @property
    def _empty(self) -> bool:
        return self.t.size == 0

    def _peaks(self, rows) -> tuple[float, ...]:
        """max |x_i| over time for each of the state rows (one per joint); NaN for a failed solve,
        zero for the rigid arm."""
        if self._empty:
            return tuple(float("nan") for _ in rows)
        if self.model == "rigid":
            return tuple(0.0 for _ in rows)
        return tuple(float(np.max(np.abs(self.x[r]))) for r in rows)

    @property
    def peak_deflection(self) -> tuple[float, float]:
        """max |x5|, max |x7| (rad); zero for the rigid arm; NaN for a failed solve."""
        return self._peaks(layout(self.scenario.n).deflection)

    @property
    def peak_deflection_rate(self) -> tuple[float, float]:
        """max |x6|, max |x8| (rad/s)."""
        return self._peaks(layout(self.scenario.n).deflection_rate)

    @property
    def vibration_rms(self) -> float:
        """RMS over time of the deflection states x5..x8 together (rad, rad/s mixed as in the cost)."""
        if self._empty:
            return float("nan")
        if self.model == "rigid":
            return 0.0
        n = self.scenario.n
        return float(np.sqrt(np.trapezoid(np.sum(self.x[2 * n:4 * n] ** 2, axis=0), self.t) / (self.t[-1] - self.t[0])))

    @property
    def peak_torque(self) -> tuple[float, ...]:
        """max |u_i| per joint (N·m)."""
        if self._empty:
            return tuple(float("nan") for _ in range(self.scenario.n))
        return tuple(float(np.max(np.abs(row))) for row in self.u)

    @property
    def bound_margin(self) -> float:
        """Smallest distance of the torques to their bounds over the motion, N·m (≤ 0: on a bound)."""
        if self._empty:
            return float("nan")
        return float(np.min(np.minimum(self.u_upper - self.u, self.u - self.u_lower)))

    def table(self) -> dict[str, np.ndarray]:
        """Every time series as named columns (for CSV export; names per joint from the layout)."""
        lay = layout(self.scenario.n)
        names = lay.state_names if self.model == "flexible" else lay.rigid_state_names
        cols = {"t": self.t}
        for i, n in enumerate(names):
            cols[n] = self.x[i]
        for i in range(self.costate.shape[0]):
            cols[f"costate_{names[i]}"] = self.costate[i]
        for j in range(lay.n):
            cols[f"u{j + 1}"] = self.u[j]
            cols[f"u{j + 1}_lower"] = self.u_lower[j]
            cols[f"u{j + 1}_upper"] = self.u_upper[j]
        for name, row in zip(lay.link_angle_names, self.link_angles):
            cols[name] = row
        cols["tip_x"], cols["tip_y"] = self.tip
        if lay.n == 2:
            cols["elbow_x"], cols["elbow_y"] = self.elbow
        else:
            for j, pos in enumerate(self.joints[:-1] if self.joints is not None else ()):
                cols[f"joint{j + 2}_x"], cols[f"joint{j + 2}_y"] = pos
        return cols


def _gravity_torque(n, p, angles):
    """G(q) of eq. 27 at the joint angles ``angles`` (n, m) of an n-joint arm, shape (n, m)."""
    angles = np.atleast_2d(np.asarray(angles, float))
    Y = np.zeros((8 * n, angles.shape[1]))
    Y[list(layout(n).motor_angle)] = angles  # zero deflection: motor angle = link angle
    return kernels(n)["flex"].gravity(Y, p)[0]


def static_torque(scenario, theta):
    """Static-equilibrium torques U = G(q) at the joint angles ``theta`` (zero when g = 0)."""
    return _gravity_torque(scenario.n, param_vector(scenario), np.asarray(theta, float)[:, None])[:, 0]


def boundary_states(scenario, model="flexible"):
    """Start and end states (eq. 37) as arrays; with gravity the rest states carry the static
    spring deflection ``δ_i = −G_i/k_i`` (motor angle = link angle − deflection)."""
    n, k = scenario.n, np.asarray(scenario.k, float)
    lay = layout(n)
    p = param_vector(scenario)
    out = []
    for q in (scenario.start_joints(), scenario.end_joints()):
        q = np.asarray(q, float)
        if model == "rigid":
            out.append(np.ravel(np.column_stack([q, np.zeros(n)])))
            continue
        defl = -_gravity_torque(n, p, q[:, None])[:, 0] / k
        x = np.zeros(4 * n)
        x[list(lay.motor_angle)], x[list(lay.deflection)] = q - defl, defl
        out.append(x)
    return out[0], out[1]


def _quintic(s):
    """Rest-to-rest blend 10s³ − 15s⁴ + 6s⁵ and its derivative (per unit s)."""
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


def _initial_guess(x0, xf, t, n, joints):
    """States: quintic rest-to-rest blend of the boundary states; costates: zero."""
    tf = t[-1]
    s = t / tf
    b, db = _quintic(s)
    Y = np.zeros((n, t.size))
    half = n // 2
    Y[:half] = x0[:, None] + (xf - x0)[:, None] * b
    # velocities consistent with the blended angles (motor or link angle and speed: rows 2i, 2i + 1)
    for ang, vel in ((2 * i, 2 * i + 1) for i in range(joints)):
        Y[vel] = (xf[ang] - x0[ang]) * db / tf
    return Y


def _rigid_guess(scenario, x0, xf, nodes, time_budget, cancel=None):
    """Initial guess for the flexible BVP from the rigid arm's solution (cheap: 8 unknowns).

    States: link angles and speeds of the rigid optimum; the deflection is the quasi-static one of
    the motor equation, ``δ = (J q'' − u)/k`` (eq. 2 with ``q2 ≈ q1``), motor angle = link − δ.
    Costates: as k → ∞ the link costates carry over, the control law ``u = (ψ6 − ψ2)/(r J)``
    fixes the deflection-rate costates and ``ψ5 ≈ −ψ6'`` (the x6 line of ψ' = −∂H/∂x without
    the small velocity-coupling terms). Returns ``(mesh, Y)`` or ``None`` if the rigid solve fails.
    """
    rigid = _run("rigid", scenario, guess=None, law=ControlLaw(), time_budget=time_budget, samples=3, cancel=cancel)
    if not rigid.success:
        return None
    t = np.linspace(0.0, float(scenario.tf), max(int(nodes), 2 * rigid.nodes))
    Yr = rigid.sol.sol(t)
    prob = _Problem("rigid", scenario.bounds, param_vector(scenario), None, None,
                    ControlLaw(), float(scenario.tf), None)
    u = prob.torques(t, Yr)[0]
    nj = scenario.n
    lay = layout(nj)
    ma, ms, de, dr = (list(r) for r in (lay.motor_angle, lay.motor_speed, lay.deflection, lay.deflection_rate))
    angle, speed = list(range(0, 2 * nj, 2)), list(range(1, 2 * nj, 2))  # rows of the rigid arm
    acc = prob.K.rhs(Yr, u, prob.p)[0][speed]
    J = np.asarray(scenario.J, float)[:, None]
    k = np.asarray(scenario.k, float)[:, None]
    r = np.asarray(scenario.R, float)[:, None]
    delta = (J * acc - u) / k
    ddelta = np.gradient(delta, t, axis=1)
    h = 4 * nj
    Y = np.zeros((8 * nj, t.size))
    Y[ma], Y[ms] = Yr[angle] - delta, Yr[speed] - ddelta
    Y[de], Y[dr] = delta, ddelta
    lam = Yr[2 * nj:]
    Y[[h + i for i in ma]], Y[[h + i for i in ms]] = lam[angle], lam[speed]
    Y[[h + i for i in dr]] = lam[speed] + r * J * u
    Y[[h + i for i in de]] = -np.gradient(Y[[h + i for i in dr]], t, axis=1)
    Y[:h, 0], Y[:h, -1] = x0, xf
    return t, Y


class _Problem:
    """The BVP's callables for one model, bound kind, parameter set, on the interval ``[ta, tb]``.

    The BVP always uses the saturated optimal law (eqs. 22/35). With the modified law of eq. 24 the
    interval is ``[t1, t2]``: on the ramps the torque is prescribed, so the states there follow
    from initial-value problems (:func:`_ramp_states`) and become this BVP's end states — the
    torque's jumps at ``t1``, ``t2`` then fall on the ends of the collocation mesh, never inside it.
    ``cancel`` (see :mod:`flexjoint.status`) is asked, at most every ``CANCEL_INTERVAL`` seconds, on
    every right-hand-side evaluation: when it says stop the solve ends with code 7 (CANCELLED).
    """

    def __init__(self, model, kind, p, x0, xf, law: ControlLaw, tf, deadline, interval=None, cancel=None):
        self.joints = _joints_of(p)
        self.K = kernels(self.joints)["flex" if model == "flexible" else "rigid"]
        self.control = self.K.control[kind]
        self.p, self.x0, self.xf, self.law, self.tf = p, x0, xf, law, tf
        self.n = self.K.n
        self.half = self.n // 2
        self.deadline = deadline
        self.cancel = None if cancel is None else CancelProbe(cancel)
        self.interval = (0.0, tf) if interval is None else interval
        self.state_bounds = kind == "speed"  # bounds that depend on the state (eq. 36)

    def torques(self, t, Y, with_jacobian=False, phase="auto"):
        """Torques at times ``t`` (m,) for unknowns ``Y`` (n, m).

        Returns ``(u, u_star, lower, upper, du_dY)``; ``du_dY`` (joints, n, m) only with ``with_jacobian``.
        ``phase="auto"`` applies eq. 24's prescribed ramps at ``t < t1`` and ``t > t2`` when the
        law has ramps; ``"optimal"`` never does.
        """
        u_star, du_star, lo, hi, dlo, dhi = self.control(Y, self.p)
        u, lo_act, hi_act = saturate(u_star, lo, hi)
        du = None
        if with_jacobian:
            du = np.where(lo_act[:, None, :], dlo, np.where(hi_act[:, None, :], dhi, du_star))
        law = self.law
        if law.ramp > 0 and phase != "optimal":
            ramp = law.ramp_torque(np.asarray(t, float), self.tf)
            on = ~np.isnan(ramp[0])
            u = np.where(on[None, :], ramp, u)
            if with_jacobian:
                du = np.where(on[None, None, :], 0.0, du)
        return u, u_star, lo, hi, du

    def _check(self, F):
        if not np.all(np.isfinite(F)):
            raise _Abort(4)
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _Abort(5)
        if self.cancel is not None and self.cancel():
            raise _Abort(7)

    def _bound_terms(self, Y):
        """Saturation state of the optimal law: ``(u, du_dY, on_state_bound (2,m), bound gradient (2,n,m))``."""
        u_star, du_star, lo, hi, dlo, dhi = self.control(Y, self.p)
        u, lo_act, hi_act = saturate(u_star, lo, hi)
        du = np.where(lo_act[:, None, :], dlo, np.where(hi_act[:, None, :], dhi, du_star))
        active = lo_act | hi_act
        grad = np.where(lo_act[:, None, :], dlo, dhi)
        return u, du, active, grad

    def fun(self, t, Y):
        u = self.torques(t, Y, phase="optimal")[0]
        F = self.K.rhs(Y, u, self.p)[0]
        if self.state_bounds:
            F = F + self._mixed_correction(Y)[0]
        self._check(F)
        return F

    def _mixed_correction(self, Y, with_jacobian=False):
        """Costate term of a state-dependent bound (eq. 36): on ``u = U(x)`` the costates follow the
        minimised Hamiltonian, ``ψ' = −∂H/∂x − (∂H/∂u)(∂U/∂x)`` (the paper's eq. 33 omits it).

        Returns ``(dF (n,m), d(dF)/dY (n,n,m) or None)``.
        """
        u, du, active, grad = self._bound_terms(Y)
        h, n, m = self.half, self.n, Y.shape[1]
        dF = np.zeros((n, m))
        jac = np.zeros((n, n, m)) if with_jacobian else None
        if not np.any(active):
            return dF, jac
        Hu, Hu_Y, Hu_u = self.K.dHdu(Y, u, self.p)
        for a in range(self.joints):
            act = active[a]
            if not np.any(act):
                continue
            g = np.where(act[None, :], grad[a, :h, :], 0.0)  # ∂U_a/∂x, (h, m)
            dF[h:] -= Hu[a][None, :] * g
            if with_jacobian:
                # d(∂H/∂u_a)/dY along the bound: ∂/∂Y + ∂/∂u · du/dY
                dHu = Hu_Y[a]  # (n, m)
                for b in range(self.joints):
                    dHu = dHu + Hu_u[a, b][None, :] * du[b]
                jac[h:] -= g[:, None, :] * dHu[None, :, :]
        return dF, jac

    def fun_jac(self, t, Y):
        u, _, _, _, du = self.torques(t, Y, with_jacobian=True, phase="optimal")
        A, B = self.K.jac(Y, u, self.p)
        Jt = total_jacobian(A, B, du)
        if self.state_bounds:
            Jt = Jt + self._mixed_correction(Y, with_jacobian=True)[1]
        self._check(Jt)
        return Jt

    def bc(self, ya, yb):
        h = self.half
        return np.concatenate([ya[:h] - self.x0, yb[:h] - self.xf])

    def bc_jac(self, ya, yb):
        h, n = self.half, self.n
        dya = np.zeros((n, n))
        dyb = np.zeros((n, n))
        dya[np.arange(h), np.arange(h)] = 1.0
        dyb[h + np.arange(h), np.arange(h)] = 1.0
        return dya, dyb


def _ramp_ivp(prob: _Problem, Y_start, t_span):
    """Integrate all unknowns over a ramp with the prescribed torque (eq. 24), dense output."""
    side = "start" if min(t_span) <= 0.0 else "end"
    p, rhs = prob.p, prob.K.rhs_scalar
    # the ramp's straight line u(t) = a + b t, as Python floats (this runs thousands of times)
    a, b = prob.law.ramp_line(side, prob.tf)
    a, b = [float(v) for v in a], [float(v) for v in b]
    pairs = list(zip(a, b))

    def f(t, y):
        return rhs(y.tolist(), [ai + bi * t for ai, bi in pairs], p)
    return solve_ivp(f, t_span, Y_start, method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)


def _ramp_states(prob: _Problem, x0, xf):
    """States at ``t1`` (forward from x0) and ``t2`` (backward from xf) under the prescribed ramps.

    On a ramp the torque does not depend on the costates, so the states follow from the state
    equations alone (the costate rows are carried with zeros here and ignored).
    """
    h, n = prob.half, prob.n
    t1, t2 = prob.law.ramp, prob.tf - prob.law.ramp
    a = _ramp_ivp(prob, np.concatenate([x0, np.zeros(n - h)]), (0.0, t1))
    b = _ramp_ivp(prob, np.concatenate([xf, np.zeros(n - h)]), (prob.tf, t2))
    return a.y[:h, -1], b.y[:h, -1]


class _Trajectory:
    """A solved trajectory in physical time: ``traj.sol(t) -> Y`` (n, len(t)), mesh ``x``.

    Without ramps it is the BVP solution itself; with ramps, the BVP on ``[t1, t2]`` joined to
    the two ramp IVPs (integrated from the BVP's values at ``t1``, ``t2``, costates included).
    """

    def __init__(self, prob: _Problem, sol, ramps=None):
        self.prob, self.bvp, self.ramps = prob, sol, ramps
        if ramps is None:
            self.x = sol.x
        else:
            self.x = np.concatenate([ramps[0].t[::-1][:-1], sol.x, ramps[1].t[1:]])

    def sol(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        if self.ramps is None:
            return self.bvp.sol(t)
        ta, tb = self.prob.interval
        Y = np.empty((self.prob.n, t.size))
        a, b, m = t < ta, t > tb, (t >= ta) & (t <= tb)
        if np.any(m):
            Y[:, m] = self.bvp.sol(t[m])
        if np.any(a):
            Y[:, a] = self.ramps[0].sol(t[a])
        if np.any(b):
            Y[:, b] = self.ramps[1].sol(t[b])
        return Y

    @property
    def y(self):
        return self.sol(self.x)


def _output_grid(prob: _Problem, samples):
    """The uniform output grid; with eq. 24 ramps also both sides of the torque jumps at t1, t2."""
    t = np.linspace(0.0, prob.tf, samples)
    if prob.law.ramp > 0:
        t1, t2 = prob.interval
        d = 1e-9 * prob.tf
        t = np.unique(np.concatenate([t, [t1 - d, t1, t2, t2 + d]]))
    return t


def build_solution(model, scenario, t, Y, torques, *, code, bc_residual, collocation_residual, mesh, nodes,
                   wall_time, sol=None, law=None, detail=None) -> Solution:
    """The one builder of a :class:`Solution` from sampled unknowns (single solve and robust mode).

    Parameters
    ----------
    model : "flexible" or "rigid".
    scenario : the scenario solved (its payload is the payload of the trajectory).
    t : (m,) output times.  Y : (n, m) states then costates at ``t`` (:mod:`flexjoint.model.layout` order).
    torques : ``(u, u_star, lower, upper)``, each (2, m): applied, unclipped optimal, bounds.
    code : collocation code (:data:`CODE_MESSAGES`); ``detail`` replaces its words in the message.
    mesh, nodes : the collocation mesh (times) and its number of nodes.
    """
    h = Y.shape[0] // 2
    x, lam = Y[:h], Y[h:2 * h]
    u, u_star, lo, hi = torques
    lay = layout(scenario.n)
    if model == "flexible":
        links = x[list(lay.motor_angle)] + x[list(lay.deflection)]
    else:
        links = x[0::2]
    joints = kinematics.joint_positions(links, scenario.L)
    tip, elbow = joints[-1], joints[0]
    r = np.asarray(scenario.R, float)
    w = np.asarray(scenario.state_weights[:h], float)
    effort = 0.5 * float(np.trapezoid(r @ (u * u), t))
    state = 0.5 * float(np.trapezoid(w @ (x * x), t))
    status = CODE_STATUS[code]
    return Solution(status=status, code=int(code),
                    message=code_message(code) if detail is None else message(status, detail),
                    model=model, t=t, x=x, costate=lam, u=u, u_star=u_star, u_lower=lo, u_upper=hi,
                    link_angles=links, tip=np.asarray(tip), elbow=np.asarray(elbow), joints=joints,
                    cost={"effort": effort, "state": state, "total": effort + state},
                    bc_residual=float(bc_residual), collocation_residual=float(collocation_residual),
                    nodes=int(nodes), mesh=mesh, wall_time=float(wall_time), scenario=scenario, sol=sol, law=law)


def _run(model, scenario, *, guess, law, time_budget, samples, tol=None, max_nodes=None, cancel=None):
    start = time.perf_counter()
    p = param_vector(scenario)
    x0, xf = boundary_states(scenario, model=model)
    tf = float(scenario.tf)
    deadline = None if time_budget is None else start + float(time_budget)
    prob = _Problem(model, scenario.bounds, p, x0, xf, law, tf, deadline, cancel=cancel)
    n = prob.n
    if law.ramp > 0:
        prob.interval = (law.ramp, tf - law.ramp)
        prob.x0, prob.xf = _ramp_states(prob, x0, xf)
    ta, tb = prob.interval
    if guess is not None and getattr(guess, "sol", None) is not None and guess.model == model:
        # warm start: the previous mesh (inside this interval) and all unknowns
        tp = guess.sol.x * (tf / guess.sol.x[-1])
        mesh = np.unique(np.concatenate([[ta, tb], tp[(tp > ta) & (tp < tb)]]))
        Y0 = guess.sol.sol(mesh * (guess.sol.x[-1] / tf))
    elif guess is not None and getattr(guess, "costate", None) is not None and model == "flexible":
        # a direct transcription's answer (flexjoint.solvers.direct.DirectResult): its mesh, its
        # states at the nodes and its costate estimates (at the interval midpoints) moved to the nodes
        tg = np.asarray(guess.t, float) * (tf / float(guess.t[-1]))
        tc = np.asarray(guess.costate_t, float) * (tf / float(guess.t[-1]))
        psi = np.vstack([np.interp(tg, tc, row) for row in guess.costate])
        g = (tg, np.vstack([np.asarray(guess.x, float), psi]))
        mesh = np.unique(np.concatenate([[ta, tb], tg[(tg > ta) & (tg < tb)]]))
        Y0 = _interp_columns(g[0], g[1], mesh)
    else:
        g = None
        if model == "flexible":
            g = _rigid_guess(scenario, x0, xf, scenario.nodes, time_budget, cancel)
        if g is None:
            m0 = np.linspace(0.0, tf, int(scenario.nodes))
            g = (m0, _initial_guess(x0, xf, m0, n, scenario.n))
        mesh = np.unique(np.concatenate([[ta, tb], g[0][(g[0] > ta) & (g[0] < tb)]]))
        Y0 = _interp_columns(g[0], g[1], mesh)
    Y0[: n // 2, 0], Y0[: n // 2, -1] = prob.x0, prob.xf
    code, sol = 0, None
    try:
        with np.errstate(all="ignore"):
            sol = solve_banded_bvp(prob.fun, prob.bc, mesh, Y0, fun_jac=prob.fun_jac, bc_jac=prob.bc_jac,
                                   tol=float(scenario.tol if tol is None else tol),
                                   max_nodes=int(scenario.max_nodes if max_nodes is None else max_nodes),
                                   bc_tol=float(scenario.bc_tol),
                                   # n = 2 keeps scipy's one Newton pass per mesh (the paper's figures
                                   # bit for bit); beyond, a second pass instead of a doubled mesh
                                   newton_passes=1 if scenario.n == 2 else 2)
        code = int(sol.status)
    except _Abort as exc:
        code = exc.status
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError):
        code = 2
    if sol is None:
        return _failed(model, code, time.perf_counter() - start, scenario, law)
    bc_res = float(np.max(np.abs(prob.bc(sol.y[:, 0], sol.y[:, -1]))))
    ramps = None
    if law.ramp > 0:
        # costates (and states, for the record) on the ramps, from the BVP's values at t1 and t2
        ramps = (_ramp_ivp(prob, sol.y[:, 0], (ta, 0.0)), _ramp_ivp(prob, sol.y[:, -1], (tb, tf)))
        bc_res = max(bc_res, float(np.max(np.abs(ramps[0].y[: n // 2, -1] - x0))),
                     float(np.max(np.abs(ramps[1].y[: n // 2, -1] - xf))))
    if code == 0 and bc_res > scenario.bc_tol:
        code = 6
    traj = _Trajectory(prob, sol, ramps)
    t = _output_grid(prob, samples)
    Y = traj.sol(t)
    if not np.all(np.isfinite(Y[: n // 2])):
        return _failed(model, 4, time.perf_counter() - start, scenario, law)
    u, u_star, lo, hi, _ = prob.torques(t, Y)
    return build_solution(model, scenario, t, Y, (u, u_star, lo, hi), code=code, bc_residual=bc_res,
                          collocation_residual=float(np.max(sol.rms_residuals)) if sol.rms_residuals.size else 0.0,
                          mesh=traj.x, nodes=sol.x.size, wall_time=time.perf_counter() - start, sol=traj, law=law)


def _joints_of(p) -> int:
    """The number of joints of a kernel parameter tuple (param_names(n) has 13n + 2 entries)."""
    return (len(p) - 2) // 13


def _interp_columns(tg, Yg, t):
    """Linear interpolation of every row of ``Yg`` (n, len(tg)) at times ``t``."""
    return np.vstack([np.interp(t, tg, row) for row in Yg])


def _failed(model, code, wall, scenario, law):
    e = np.zeros((scenario.n, 0))
    n = 4 * scenario.n if model == "flexible" else 2 * scenario.n
    return Solution(status=CODE_STATUS[code], code=int(code), message=code_message(code), model=model,
                    t=np.zeros(0), x=np.zeros((n, 0)), costate=np.zeros((n, 0)), u=e, u_star=e, u_lower=e,
                    u_upper=e, link_angles=e, tip=e, elbow=e, cost={"effort": np.nan, "state": np.nan,
                                                                     "total": np.nan},
                    bc_residual=np.inf, collocation_residual=np.inf, nodes=0, mesh=np.zeros(0),
                    wall_time=wall, scenario=scenario, law=law)


def _law_values(sol: Solution, t1, t2):
    """Optimal-law torques just inside [t1, t2] of a solution (the U11, U12 of eq. 24)."""
    Y = sol.sol.sol(np.array([t1, t2]))
    prob = _Problem(sol.model, sol.scenario.bounds, param_vector(sol.scenario), None, None, ControlLaw(),
                    float(sol.scenario.tf), None)
    u = prob.torques(np.array([t1, t2]), Y, phase="optimal")[0]
    return u[:, 0], u[:, 1]


def solve(scenario, *, guess: Solution | None = None,
          modified_law: bool | None = None, ramp: float | None = None, time_budget: float | None = None,
          samples: int = 401, tol=None, max_nodes=None, ramp_passes: int | None = None,
          ramp_tol: float | None = None, ramp_start=None, cancel=None) -> Solution:
    """Solve the flexible-joint optimal-control problem of ``scenario``.

    Parameters
    ----------
    scenario : :class:`flexjoint.model.scenario.Scenario` (validated): exactly what is solved; vary it
        with ``scenario.replace(payload=…, k=…)``.
    guess : a previous :class:`Solution` to warm-start from (its mesh and all 16 unknowns), or a
        :class:`~flexjoint.solvers.direct.DirectResult` of the same problem (its mesh, states and
        costate estimates).
    modified_law : use the modified control law of eq. 24 (default: on when ``scenario.ramp > 0``).
    ramp : ramp length in s for eq. 24 (default ``scenario.ramp``, 0.05 s in the paper).
    ramp_passes : most re-solves with the ramps (default ``scenario.ramp_passes``, 20). The paper does
        one ("as printed", ``ramp_passes=1``): read ``U11 = U(t1)``, ``U12 = U(t2)`` from the
        unmodified solution, re-solve. The re-solved optimal law no longer meets those values, so
        the torque still jumps at ``t1``, ``t2`` (``Solution.ramp_jump``). With ``ramp_passes > 1``
        the ramp end values are re-read from each re-solve (a fixed-point iteration) until the jump
        is below ``ramp_tol`` N·m (default 1e-3 of the stall torque); ``Solution.ramp_passes_done``
        says how many re-solves were made. From the second re-solve on the end values are mixed
        by Anderson acceleration (:mod:`flexjoint.solvers.fixed_point`): case 4-1 (b) needs 5
        re-solves instead of 9 for the same jump.
    ramp_start : ``(u11, u12)`` to start the re-solves from instead of the first pass's values, e.g.
        ``Solution.ramp_values`` of a neighbouring scenario (each of shape (n,)).
    time_budget : seconds for the whole solve, its eq. 24 passes included; then it stops with status
        BUDGET (code 5).
    samples : points of the uniform output grid.
    cancel : an Event-like (``is_set()``) or ``callable() -> bool``, asked inside the collocation loop
        (at most every :data:`flexjoint.status.CANCEL_INTERVAL` s) and by every eq. 24 pass; when it
        says stop the solve returns at once with status CANCELLED (code 7).

    Returns
    -------
    Solution — never raises for non-convergence; ``status``/``code``/``message`` say what happened.
    With the modified law the first (unmodified) pass is kept in ``first_pass``. A mesh cap beyond
    the memory limit raises :class:`ScenarioError` (:func:`check_mesh_memory`).
    """
    check_mesh_memory(scenario, max_nodes)
    ramp = float(scenario.ramp if ramp is None else ramp)
    ramp_passes = int(scenario.ramp_passes if ramp_passes is None else ramp_passes)
    if modified_law is None:
        modified_law = ramp > 0
    if modified_law and not (0 < ramp < scenario.tf / 2):
        raise ValueError(f"motion.ramp = {ramp} is not allowed: the ramp must be > 0 and < tf/2 = {scenario.tf / 2} s")
    if int(ramp_passes) < 1:
        raise ValueError(f"ramp_passes = {ramp_passes} is not allowed: at least 1 re-solve")
    kw = dict(time_budget=time_budget, samples=samples, tol=tol, max_nodes=max_nodes,
              cancel=None if cancel is None else CancelProbe(cancel))  # one probe for every pass
    t_start = time.perf_counter()
    first = _run("flexible", scenario, guess=guess, law=ControlLaw(), **kw)
    if not modified_law or not first.success:
        return first
    q0, qf = scenario.start_joints(), scenario.end_joints()
    u0, uf = static_torque(scenario, q0), static_torque(scenario, qf)
    t1, t2 = ramp, scenario.tf - ramp
    u11, u12 = _law_values(first, t1, t2)
    limit = float(1e-3 * min(scenario.tau_s)) if ramp_tol is None else float(ramp_tol)
    if ramp_start is not None:  # e.g. the fixed point of a neighbouring scenario (live mode)
        u11, u12 = (np.asarray(v, float).reshape(-1) for v in ramp_start)
    current = first
    mixing = Anderson()
    n = scenario.n
    for done in range(1, ramp_passes + 1):
        law = ControlLaw(ramp=ramp, u0=u0, uf=uf, u11=u11, u12=u12)
        if time_budget is not None:
            kw["time_budget"] = max(time_budget - (time.perf_counter() - t_start), 1e-3)
        nxt = _run("flexible", scenario, guess=current, law=law, **kw)
        nxt.ramp_passes_done = done
        if not nxt.success:
            current = nxt
            break
        n11, n12 = _law_values(nxt, t1, t2)
        nxt.ramp_jump = float(max(np.max(np.abs(n11 - u11)), np.max(np.abs(n12 - u12))))
        nxt.ramp_values = (n11, n12)
        current = nxt
        if nxt.ramp_jump <= limit:
            break
        u = mixing.step(np.concatenate([u11, u12]), np.concatenate([n11, n12]))
        u11, u12 = u[:n], u[n:]
    current.first_pass = first
    current.wall_time = time.perf_counter() - t_start
    return current


def solve_rigid(scenario, *, guess: Solution | None = None, time_budget=None,
                samples: int = 401, tol=None, max_nodes=None, cancel=None) -> Solution:
    """Solve the same problem for the rigid arm (stiffness → ∞, motor inertia added to the links).

    States ``[θ1, θ1', θ3, θ3']``, weights ``w1..w4`` on them, the same torque bounds on the motor
    (= link) speeds. Same return conventions as :func:`solve`.
    """
    check_mesh_memory(scenario, max_nodes)
    return _run("rigid", scenario, guess=guess, law=ControlLaw(), time_budget=time_budget, samples=samples,
                tol=tol, max_nodes=max_nodes, cancel=cancel)
