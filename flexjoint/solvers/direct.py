"""Maximum payload by direct transcription (CasADi + IPOPT) — the second method.

The paper (section 2-5, Fig. 3) finds the maximum payload with the *indirect* method: it
raises the payload while the Pontryagin BVP still converges.  This module answers the same
question independently: the largest tip mass ``mp`` for which *some* torque history inside the
bounds (eq. 11, eq. 36) moves the two-link flexible-joint arm (eqs. 1–4, 27–29) between the two
rest states in ``tf`` is one nonlinear program,

    maximise  mp
    over      mp ≥ 0, states x(t) (x1..x8), torques u(t)
    subject   x' = F(x, u, mp)                          (eq. 29, transcribed on a uniform mesh)
              x(0) = rest state at start, x(tf) = rest state at end     (eq. 37)
              U⁻(x) ≤ u ≤ U⁺(x)                         (±τs, or eq. 36 on the motor speeds x2, x4)

solved by IPOPT (the copy bundled with casadi).  Feasibility does not depend on the weights
``W1``, ``W2``, ``R``, ``Wp``, ``Wv`` of the paper's cost (eq. 9): the NLP ignores them, so both
case 4-2 presets (least effort, least vibration) have one and the same maximum payload.

The dynamics are written here by hand from METHOD.md §1–3, deliberately apart from the
symbolic derivation in ``flexjoint.model.derivation``, so that the two can be cross-checked.

State layout (the paper's numbering, as in ``flexjoint.model.layout``):
    x1 = θ2 motor-1 angle, x2 = x1', x3 = θ4 motor-2 angle, x4 = x3',
    x5 = θ1 − θ2 joint-1 deflection, x6 = x5', x7 = θ3 − θ4 joint-2 deflection, x8 = x7'.
Link angles θ1 = x1 + x5 (absolute), θ3 = x3 + x7 (link 2 relative to link 1).

Transcription schemes (uniform mesh, ``N = intervals``, ``h = tf/N``):
    "trapezoidal"      x_{k+1} − x_k = h/2 (f_k + f_{k+1}); torque piecewise linear.
    "hermite-simpson"  separated form (Betts): midpoint state x_c and torque u_c are unknowns,
                       x_c = (x_k + x_{k+1})/2 + h/8 (f_k − f_{k+1}),
                       x_{k+1} − x_k = h/6 (f_k + 4 f_c + f_{k+1}); torque piecewise quadratic
                       through u_k, u_c, u_{k+1}.  Torque bounds hold at nodes and midpoints.

Flat vector of unknowns (all scaled, see ``_scales``), in this order:
    z = [ mp/s_mp,
          X/s_x  (8, N+1) node states, column by column,
          U/s_u  (2, N+1) node torques,
          Xc/s_x (8, N)   midpoint states   (hermite-simpson only),
          Uc/s_u (2, N)   midpoint torques  (hermite-simpson only) ]
Scales: s_u = τs per joint, so a constant bound is |z_u| ≤ 1; deflection s = max τs/k (the
largest static deflection a stall torque can hold); deflection rate s·√(k/J); motor angles 1 rad;
motor rates 2·|Δθ|/tf; payload max(1 kg, guess).  Defect rows are divided by the same state
scales, so every constraint row is O(1).

The NLP is built once per (scheme, intervals, bound type) and cached; everything else
(arm parameters, end points, tf, scales, payload) enters as NLP parameters, so a sweep over
stiffness or tf reuses the compiled problem.

Mesh convergence (benchmarks/direct_convergence.py; case 4-2, N = 50, 100, 200, 400):
Hermite–Simpson 12.0436, 12.0403, 12.0407, 12.0408 kg; trapezoidal 12.0642, 12.0737,
12.0448, 12.0416 kg — Hermite–Simpson is the default.  The optimal torque is bang-bang, so the
defects fall ~8× (not 16×) per mesh doubling.  On fine meshes (N ≳ 400 with Hermite–Simpson)
IPOPT may need hundreds of iterations to move the torque switches across many nodes; the
payload is already converged to ~1e-5 relative at N = 100–200.  The mesh must also follow the
joint vibration (``vibration_steps``): a stiff joint (k = 1e6) needs N ≳ tf·ω ≈ 760.

``max_defect`` is recomputed apart from the NLP: every interval is integrated with scipy
``solve_ivp`` (RK45, rtol 1e-10, atol 1e-12) from the NLP's node state under the NLP's own
torque interpolant, and compared with the next node state.
"""
from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from flexjoint.model import bounds
from flexjoint.model.errors import ScenarioError
from flexjoint.status import Status, message

__all__ = [
    "DirectResult",
    "max_payload_direct",
    "feasible_direct",
    "optimal_direct",
    "running_cost",
    "trajectory_difference",
    "SCHEMES",
    "arm_terms",
    "dynamics_expr",
    "torque_bounds",
    "interval_defects",
    "vibration_steps",
]

SCHEMES = ("hermite-simpson", "trapezoidal")


#: IPOPT return statuses that count as a solved NLP.
_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT return statuses that mean "no point satisfies the constraints".
_INFEASIBLE = ("Infeasible_Problem_Detected",)

# Order of the arm parameters in the NLP parameter vector (flattened once, see _arm_vector).
_ARM_FIELDS = ("L1", "L2", "m1", "m2", "I1", "I2", "Lc1", "Lc2", "J1", "J2", "k1", "k2", "g")
_N_ARM = len(_ARM_FIELDS)

#: Weight of the effort term beside −mp/s_mp in the maximum-payload NLP: a tie-breaker where the
#: torque is not saturated (it halves IPOPT's iterations on fine meshes); it moves the payload
#: by < 1e-10 relative (checked at N = 100).
_TIE_BREAK = 1e-9


def _casadi():
    """Import casadi, or tell the student how to install the optional extra."""
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - casadi is installed for the tests
        raise ImportError(
            "the direct method needs casadi (with its bundled IPOPT); install it with "
            "`pip install -e '.[direct]'`"
        ) from exc
    return casadi


# ----------------------------------------------------------------------------------------
# Dynamics, by hand (eqs. 1–4, 27–29)
# ----------------------------------------------------------------------------------------
def arm_terms(fn, th1, th3, w1, w3, mp, arm):
    """Inertia, Coriolis/centrifugal and gravity terms of eqs. 27–28 at the link motion.

    Parameters
    ----------
    fn : module
        Provides ``cos`` and ``sin``: casadi for the NLP, numpy for arrays.
    th1, th3 : scalar or array
        Link angles θ1 (absolute) and θ3 (link 2 relative to link 1), rad.
    w1, w3 : scalar or array
        Their rates θ1', θ3', rad/s.
    mp : scalar
        Tip payload, kg.
    arm : sequence of 13
        (L1, L2, m1, m2, I1, I2, Lc1, Lc2, J1, J2, k1, k2, g), see ``_arm_vector``.

    Returns
    -------
    (d11, d12, d22, C1, C2, G1, G2)
        D(θ3) (symmetric), C(θ, θ') and G(θ) with the payload in a1..a5.
    """
    L1, L2, m1, m2, I1, I2, Lc1, Lc2 = (arm[i] for i in range(8))
    g = arm[12]
    a1 = I1 + m1 * Lc1**2 + (m2 + mp) * L1**2
    a2 = I2 + m2 * Lc2**2 + mp * L2**2
    a3 = L1 * (m2 * Lc2 + mp * L2)
    a4 = m1 * Lc1 + (m2 + mp) * L1
    a5 = m2 * Lc2 + mp * L2
    c3, s3 = fn.cos(th3), fn.sin(th3)
    d11 = a1 + a2 + 2 * a3 * c3
    d12 = a2 + a3 * c3
    d22 = a2
    C1 = -a3 * s3 * (2 * w1 * w3 + w3**2)
    C2 = a3 * s3 * w1**2
    G1 = g * (a4 * fn.cos(th1) + a5 * fn.cos(th1 + th3))
    G2 = g * a5 * fn.cos(th1 + th3)
    return d11, d12, d22, C1, C2, G1, G2


def dynamics_expr(ca, x, u, mp, arm):
    """State derivative F(x, u, mp) of eq. 29, as a casadi expression.

    Parameters
    ----------
    ca : module
        casadi.
    x : casadi (8, 1)
        States x1..x8 (layout in the module docstring).
    u : casadi (2, 1)
        Motor torques u1, u2, N m.
    mp : casadi scalar
        Tip payload, kg.
    arm : casadi (13, 1) or sequence of 13
        (L1, L2, m1, m2, I1, I2, Lc1, Lc2, J1, J2, k1, k2, g), see ``_arm_vector``.

    Returns
    -------
    casadi (8, 1)
        x' with x2' = (u1 + k1 x5)/J1, x4' = (u2 + k2 x7)/J2, [x6', x8'] = q1'' − [x2', x4'],
        q1'' = −D⁻¹ (C + G + K [x5, x7]).
    """
    J1, J2, k1, k2 = arm[8], arm[9], arm[10], arm[11]
    # link angles θ1 = x1 + x5, θ3 = x3 + x7 and their rates
    d11, d12, d22, C1, C2, G1, G2 = arm_terms(ca, x[0] + x[4], x[2] + x[6],
                                              x[1] + x[5], x[3] + x[7], mp, arm)
    # q1'' = −D⁻¹ (C + G + K [x5, x7]), D symmetric 2×2 inverted in closed form
    r1 = -(C1 + G1 + k1 * x[4])
    r2 = -(C2 + G2 + k2 * x[6])
    det = d11 * d22 - d12**2
    q1dd_1 = (d22 * r1 - d12 * r2) / det
    q1dd_2 = (d11 * r2 - d12 * r1) / det

    x2dot = (u[0] + k1 * x[4]) / J1
    x4dot = (u[1] + k2 * x[6]) / J2
    return ca.vertcat(x[1], x2dot, x[3], x4dot, x[5], q1dd_1 - x2dot, x[7], q1dd_2 - x4dot)


def running_cost(X, U, r, w):
    """The paper's running cost L = ½ (uᵀ R u + xᵀ W x) (eq. 31) at every column of X (8, m),
    U (2, m); r = (r1, r2), w = (w1 … w8) in state order.  Casadi columns give a (1, m) row,
    NumPy vectors an (m,) array."""
    return 0.5 * (r.T @ U ** 2 + w.T @ X ** 2)


def _quadrature(total, h, L, Lc=None):
    """∫ L dt from node values ``L`` (and midpoint values ``Lc``) on a uniform mesh of step
    ``h``: the trapezoidal rule, or Simpson's with the midpoints (Hermite–Simpson).  ``total``
    sums a row: ``casadi.sum2`` or ``numpy.sum``."""
    ends = L[0] + L[-1]
    if Lc is None:
        return h * (total(L) - ends / 2)
    return h / 6 * (2 * total(L) - ends + 4 * total(Lc))


@functools.lru_cache(maxsize=1)
def _dynamics_function():
    """casadi Function f(x (8), u (2), mp, arm (13)) -> x' (8)."""
    ca = _casadi()
    x, u = ca.SX.sym("x", 8), ca.SX.sym("u", 2)
    mp, arm = ca.SX.sym("mp"), ca.SX.sym("arm", _N_ARM)
    return ca.Function("flexjoint_f", [x, u, mp, arm], [dynamics_expr(ca, x, u, mp, arm)],
                       ["x", "u", "mp", "arm"], ["xdot"])


# ----------------------------------------------------------------------------------------
# Scenario -> flat numbers
# ----------------------------------------------------------------------------------------
def _arm_vector(scenario):
    """(13,) array in the order of ``_ARM_FIELDS``."""
    s = scenario
    return np.array([*s.L, *s.m, *s.I, *s.Lc, *s.J, *s.k, s.g], dtype=float)


def _scales(scenario, mp_guess):
    """Variable scales: s_x (8,), s_u (2,), s_mp (float). See the module docstring."""
    s = scenario
    q0, qf = np.asarray(s.start_joints(), float), np.asarray(s.end_joints(), float)
    tau, k, J = np.asarray(s.tau_s, float), np.asarray(s.k, float), np.asarray(s.J, float)
    defl = float(np.max(tau / k))
    defl_rate = defl * float(np.sqrt(np.max(k / J)))
    rate = max(2.0 * float(np.max(np.abs(qf - q0))) / s.tf, 0.1)
    s_x = np.array([1.0, rate, 1.0, rate, defl, defl_rate, defl, defl_rate])
    return s_x, tau.copy(), max(1.0, float(mp_guess))


# ----------------------------------------------------------------------------------------
# NLP (built once per structure, cached)
# ----------------------------------------------------------------------------------------
# Parameter vector p of the cached NLP:
#   p[0:13]  arm (see _ARM_FIELDS)
#   p[13:15] τs (joint 1, 2)           p[15:17] ωs (joint 1, 2)
#   p[17]    tf                        p[18:20] start link angles (θ1, θ3)   p[20:22] end
#   p[22:30] s_x                       p[30:32] s_u                          p[32]    s_mp
#   p[33]    weight of −mp/s_mp        p[34]    weight of the effort ∫(u/τs)² dt / tf
#   p[35]    weight of the paper's cost ½∫(uᵀRu + xᵀWx) dt (eq. 31)
#   p[36:38] R = (r1, r2)              p[38:46] W = (w1 … w8) in state order x1..x8
_NP = 46


@dataclass(frozen=True)
class _Transcription:
    solver: object          # casadi nlpsol
    n_z: int
    n_g: int
    lbg: np.ndarray
    ubg: np.ndarray
    unpack: object          # casadi Function z -> (mp, X, U, Xc, Uc) scaled
    lock: object            # one solve at a time per cached solver (Streamlit runs threads)


def _unknown_sizes(scheme, N):
    n_mid = N if scheme == "hermite-simpson" else 0
    return 1 + 10 * (N + 1) + 10 * n_mid, n_mid


@functools.lru_cache(maxsize=16)
def _transcription(scheme, N, bounds_kind, tol, max_iter):
    """Build (once) the NLP for one scheme, mesh size and bound type."""
    ca = _casadi()
    f = _dynamics_function()
    n_z, n_mid = _unknown_sizes(scheme, N)
    z = ca.MX.sym("z", n_z)
    p = ca.MX.sym("p", _NP)
    arm, tau, om, tf = p[0:13], p[13:15], p[15:17], p[17]
    q_start, q_end = p[18:20], p[20:22]
    s_x, s_u, s_mp = p[22:30], p[30:32], p[32]
    w_payload, w_effort, w_paper = p[33], p[34], p[35]
    r_w, x_w = p[36:38], p[38:46]

    # unpack the flat vector (layout in the module docstring)
    i = 1
    Xs = ca.reshape(z[i:i + 8 * (N + 1)], 8, N + 1); i += 8 * (N + 1)
    Us = ca.reshape(z[i:i + 2 * (N + 1)], 2, N + 1); i += 2 * (N + 1)
    Xcs = ca.reshape(z[i:i + 8 * n_mid], 8, n_mid); i += 8 * n_mid
    Ucs = ca.reshape(z[i:i + 2 * n_mid], 2, n_mid); i += 2 * n_mid
    unpack = ca.Function("unpack", [z], [z[0], Xs, Us, Xcs, Ucs])

    mp = s_mp * z[0]
    X = ca.repmat(s_x, 1, N + 1) * Xs
    U = ca.repmat(s_u, 1, N + 1) * Us
    h = tf / N
    F = f.map(N + 1)(X, U, mp, arm)
    inv_sx_N = ca.repmat(1 / s_x, 1, N)

    rows, lbg, ubg = [], [], []

    def add(expr, lo, hi):
        rows.append(ca.vec(expr))
        n = expr.numel()
        lbg.append(np.full(n, lo)); ubg.append(np.full(n, hi))

    if scheme == "trapezoidal":
        defect = X[:, 1:] - X[:, :-1] - h / 2 * (F[:, :-1] + F[:, 1:])
        add(defect * inv_sx_N, 0.0, 0.0)
        effort = _quadrature(ca.sum2, 1 / N, ca.sum1(Us ** 2))
        paper = _quadrature(ca.sum2, h, running_cost(X, U, r_w, x_w))
    else:
        Xc = ca.repmat(s_x, 1, N) * Xcs
        Uc = ca.repmat(s_u, 1, N) * Ucs
        Fc = f.map(N)(Xc, Uc, mp, arm)
        mid = Xc - (X[:, :-1] + X[:, 1:]) / 2 - h / 8 * (F[:, :-1] - F[:, 1:])
        simpson = X[:, 1:] - X[:, :-1] - h / 6 * (F[:, :-1] + 4 * Fc + F[:, 1:])
        add(mid * inv_sx_N, 0.0, 0.0)
        add(simpson * inv_sx_N, 0.0, 0.0)
        effort = _quadrature(ca.sum2, 1 / N, ca.sum1(Us ** 2), ca.sum1(Ucs ** 2))
        paper = _quadrature(ca.sum2, h, running_cost(X, U, r_w, x_w), running_cost(Xc, Uc, r_w, x_w))

    # rest states at both ends (eq. 37); with g > 0 the spring holds the static deflection
    # x5 = −G1/k1, x7 = −G2/k2 at this payload, so the motor angle = link angle − deflection
    k1, k2 = arm[10], arm[11]
    for node, q in ((X[:, 0], q_start), (X[:, N], q_end)):
        G1, G2 = arm_terms(ca, q[0], q[1], 0.0, 0.0, mp, arm)[5:]
        add((node[0] + node[4] - q[0]) / s_x[0], 0.0, 0.0)
        add((node[2] + node[6] - q[1]) / s_x[2], 0.0, 0.0)
        add((node[4] + G1 / k1) / s_x[4], 0.0, 0.0)
        add((node[6] + G2 / k2) / s_x[6], 0.0, 0.0)
        add(ca.vertcat(node[1], node[3], node[5], node[7]) / s_x[[1, 3, 5, 7]], 0.0, 0.0)

    # speed-dependent bounds (eq. 36, on the motor speeds x2, x4), scaled by τs:
    #   −1 ≤ (u − c)/τs ≤ 1 around the band's centre c = −(τs/ωs)·ω
    if bounds_kind == "speed":
        pairs = [(U, X)] + ([(Uc, Xc)] if scheme == "hermite-simpson" else [])
        for Uk, Xk in pairs:
            for i, speed_row in enumerate((1, 3)):
                centre = bounds.band_centre("speed", tau[i], om[i], Xk[speed_row, :])
                add((Uk[i, :] - centre) / tau[i], -1.0, 1.0)

    g_all = ca.vertcat(*rows)
    objective = -w_payload * z[0] + w_effort * effort + w_paper * paper
    opts = {
                "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": tol,
        "ipopt.max_iter": max_iter,
        "ipopt.mu_strategy": "adaptive",
    }
    solver = ca.nlpsol("flexjoint_direct", "ipopt",
                       {"x": z, "p": p, "f": objective, "g": g_all}, opts)
    return _Transcription(solver, n_z, g_all.numel(), np.concatenate(lbg),
                          np.concatenate(ubg), unpack, threading.Lock())


# ----------------------------------------------------------------------------------------
# Result
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DirectResult:
    """Outcome of one direct-transcription solve.

    Attributes
    ----------
    status : Status
        CONVERGED when IPOPT solved the NLP (for the maximum payload: a feasible motion at that
        payload), INFEASIBLE when no motion satisfies the constraints (for the maximum payload:
        not even at 0 kg), STALLED when IPOPT stopped without an answer.
    solver_status : str
        IPOPT ``return_status`` (e.g. "Solve_Succeeded", "Infeasible_Problem_Detected").
    message : str
        Plain-language outcome, made from ``status``.
    payload : float
        Maximum payload (``max_payload_direct``) or the fixed payload (``feasible_direct``), kg.
    t : ndarray, shape (N+1,)
        Mesh nodes, s.
    x : ndarray, shape (8, N+1)
        States x1..x8 at the nodes.
    u : ndarray, shape (2, N+1)
        Motor torques at the nodes, N m.
    intervals, scheme
        Mesh size N and transcription scheme.
    iterations : int
        IPOPT iterations.
    wall_time : float
        Seconds spent building (first call only; cached after) and solving the NLP.
    max_defect : float
        Max |x_RK45(t_{k+1}) − x_{k+1}| over all intervals and states (rad, rad/s), integrating
        each interval from the NLP node with the NLP torque interpolant (RK45, rtol 1e-10).
    defect_by_state : ndarray, shape (8,)
        The same maximum per state x1..x8.
    u_lower, u_upper : ndarray, shape (2, N+1)
        Torque bounds at the nodes (eq. 11 / eq. 36).
    x_mid, u_mid : ndarray, shape (8, N) and (2, N), or None
        Hermite–Simpson midpoint states and torques (None for the trapezoidal scheme).
    cost : float
        The paper's running cost ½∫(uᵀRu + xᵀWx) dt (eq. 31) of the trajectory, by the
        scheme's own quadrature (Simpson for Hermite–Simpson, trapezoidal otherwise).
    scenario : Scenario
        The scenario solved (payload field unchanged).
    """

    status: Status
    solver_status: str
    message: str
    payload: float
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    intervals: int
    scheme: str
    iterations: int
    wall_time: float
    max_defect: float
    defect_by_state: np.ndarray = field(repr=False)
    u_lower: np.ndarray = field(repr=False)
    u_upper: np.ndarray = field(repr=False)
    x_mid: np.ndarray | None = field(repr=False, default=None)
    u_mid: np.ndarray | None = field(repr=False, default=None)
    cost: float = float("nan")
    scenario: object = field(repr=False, default=None)

    @property
    def success(self) -> bool:
        """IPOPT solved the NLP (``status`` is CONVERGED)."""
        return self.status is Status.CONVERGED

    @property
    def link_angles(self):
        """(2, N+1) link angles θ1 = x1 + x5, θ3 = x3 + x7, rad."""
        return np.vstack([self.x[0] + self.x[4], self.x[2] + self.x[6]])


def torque_bounds(scenario, x):
    """Torque bounds (U⁻, U⁺), each shape (2, m), at states x of shape (8, m).

    "constant": ±τs;  "speed" (eq. 36 with the motor speeds x2, x4):
    U± = ±τs − (τs/ωs)·ω_motor.
    """
    tau = np.asarray(scenario.tau_s, float)[:, None]
    omega_s = np.asarray(scenario.omega_s, float)[:, None]
    return bounds.torque_bounds(scenario.bounds, tau, omega_s, np.vstack([x[1], x[3]]))


def vibration_steps(scenario, payload, intervals):
    """Mesh intervals per radian of the fastest joint vibration, 1/(ω h).

    ω² ≈ k_i (1/J_i + 1/a) with a = I2 + m2 Lc2² + mp L2², the inertia of the distal link about
    its joint (the smallest link inertia): the motor and the link swing against the spring.
    Below about 1 the transcription does not follow the vibration (case 4-2: ω ≈ 54 rad/s,
    1.9 at N = 100; k = 1e6: ω ≈ 760 rad/s, 0.13 at N = 100).
    """
    s = scenario
    a = s.I[1] + s.m[1] * s.Lc[1] ** 2 + payload * s.L[1] ** 2
    omega = max(math.sqrt(k * (1.0 / J + 1.0 / a)) for k, J in zip(s.k, s.J))
    return intervals / (omega * s.tf)


# ----------------------------------------------------------------------------------------
# Independent defect check
# ----------------------------------------------------------------------------------------
def _torque_interpolant(scheme, U, Uc):
    """u(s) on every interval, s ∈ [0, 1]: returns a function s -> (2, N)."""
    u0, u1 = U[:, :-1], U[:, 1:]
    if scheme == "trapezoidal":
        return lambda s: (1 - s) * u0 + s * u1
    # quadratic through (0, u_k), (1/2, u_c), (1, u_{k+1})
    return lambda s: u0 * (1 - s) * (1 - 2 * s) + 4 * Uc * s * (1 - s) + u1 * s * (2 * s - 1)


def interval_defects(scenario, scheme, t, X, U, Uc, payload):
    """Per-interval state mismatch, shape (8, N), from RK45 integration (rtol 1e-10).

    Each interval k is integrated from the node state X[:, k] with the scheme's torque
    interpolant; the result minus X[:, k+1] is returned.  All intervals are integrated as one
    stacked system in the interval-local time s = (t − t_k)/h (uniform mesh).
    """
    N = X.shape[1] - 1
    h = float(t[1] - t[0])
    f = _dynamics_function().map(N)
    arm = _arm_vector(scenario)
    u_of = _torque_interpolant(scheme, U, Uc)

    def rhs(s, y):
        xdot = f(y.reshape(8, N, order="F"), u_of(s), payload, arm)
        return h * np.asarray(xdot).ravel(order="F")

    sol = solve_ivp(rhs, (0.0, 1.0), X[:, :-1].ravel(order="F"), method="RK45",
                    rtol=1e-10, atol=1e-12)
    end = sol.y[:, -1].reshape(8, N, order="F")
    return end - X[:, 1:]


# ----------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------
def _check_options(scheme, intervals):
    if scheme not in SCHEMES:
        raise ValueError(f"scheme = {scheme!r} is not allowed: choose one of {SCHEMES}")
    if not isinstance(intervals, (int, np.integer)) or not 2 <= intervals <= 100_000:
        raise ValueError(f"intervals = {intervals!r} is not allowed: an integer in [2, 100000]")


def _initial_guess(scenario, scheme, N, s_x, s_u, s_mp, mp_guess, warm):
    """Flat scaled z0: quintic rest-to-rest link angles, zero deflection, rigid-arm torques
    (clipped to ±τs); or a previous DirectResult interpolated onto this mesh."""
    tf = scenario.tf
    t = np.linspace(0.0, tf, N + 1)
    tc = (t[:-1] + t[1:]) / 2
    if warm is not None:
        def at(tt):
            x = np.vstack([np.interp(tt, warm.t, row) for row in warm.x])
            u = np.vstack([np.interp(tt, warm.t, row) for row in warm.u])
            return x, u
    else:
        q0 = np.asarray(scenario.start_joints(), float)
        qf = np.asarray(scenario.end_joints(), float)

        def at(tt):
            s = tt / tf
            pos = 10 * s**3 - 15 * s**4 + 6 * s**5
            vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / tf
            acc = (60 * s - 180 * s**2 + 120 * s**3) / tf**2
            q = q0[:, None] + (qf - q0)[:, None] * pos
            qd = (qf - q0)[:, None] * vel
            qdd = (qf - q0)[:, None] * acc
            x = np.zeros((8, tt.size))
            x[0], x[1], x[2], x[3] = q[0], qd[0], q[1], qd[1]
            u = _rigid_torque(scenario, q, qd, qdd, mp_guess)
            tau = np.asarray(scenario.tau_s, float)[:, None]
            return x, np.clip(u, -tau, tau)
    X, U = at(t)
    Xc, Uc = at(tc)
    parts = [np.array([mp_guess / s_mp]), (X / s_x[:, None]).ravel(order="F"),
             (U / s_u[:, None]).ravel(order="F")]
    if scheme == "hermite-simpson":
        parts += [(Xc / s_x[:, None]).ravel(order="F"), (Uc / s_u[:, None]).ravel(order="F")]
    return np.concatenate(parts)


def _rigid_torque(scenario, q, qd, qdd, mp):
    """Inverse dynamics of the rigid arm (motor inertia added): u = (D + J) q'' + C + G.

    q, qd, qdd : (2, m) link angles θ1, θ3 and their derivatives.  Used only for the guess.
    """
    arm = _arm_vector(scenario)
    d11, d12, d22, C1, C2, G1, G2 = arm_terms(np, q[0], q[1], qd[0], qd[1], mp, arm)
    J1, J2 = arm[8], arm[9]
    u1 = (d11 + J1) * qdd[0] + d12 * qdd[1] + C1 + G1
    u2 = d12 * qdd[0] + (d22 + J2) * qdd[1] + C2 + G2
    return np.vstack([u1, u2])


def _solve(scenario, *, mode, payload, intervals, scheme, payload_guess, warm, max_iter, tol):
    """One NLP solve. mode "max": maximise mp; "feasible": mp fixed, min effort ∫(u/τs)²;
    "paper": mp fixed, min the paper's cost ½∫(uᵀRu + xᵀWx) dt."""
    _check_options(scheme, intervals)
    if scenario.n != 2:
        # the transcription's dynamics are the two-link arm's (arm_terms); more joints are not written yet
        raise ScenarioError("arm.n", scenario.n, "the direct method is written for two joints",
                            message=f"arm.n = {scenario.n} is not allowed for the direct method: its transcription "
                                    "is written for the paper's two joints; use the robust or the paper's method")
    if scenario.bounds not in ("constant", "speed"):
        raise ValueError(f"scenario.bounds = {scenario.bounds!r} is not allowed: "
                         "'constant' or 'speed'")
    start = time.perf_counter()
    N = int(intervals)
    tr = _transcription(scheme, N, scenario.bounds, float(tol), int(max_iter))

    if mode in ("feasible", "paper"):
        mp_guess = float(payload)
    elif payload_guess is not None:
        mp_guess = float(payload_guess)
    elif warm is not None:
        mp_guess = float(warm.payload)
    else:
        mp_guess = float(scenario.payload)
    s_x, s_u, s_mp = _scales(scenario, mp_guess)
    q0, qf = scenario.start_joints(), scenario.end_joints()
    weights = {"max": (1.0, _TIE_BREAK, 0.0), "feasible": (0.0, 1.0, 0.0),
               "paper": (0.0, 0.0, 1.0)}[mode]
    p = np.concatenate([_arm_vector(scenario), scenario.tau_s, scenario.omega_s, [scenario.tf],
                        q0, qf, s_x, s_u, [s_mp], weights, scenario.R, scenario.state_weights])

    z0 = _initial_guess(scenario, scheme, N, s_x, s_u, s_mp, mp_guess, warm)
    lbz = np.full(tr.n_z, -np.inf)
    ubz = np.full(tr.n_z, np.inf)
    n_u0 = 1 + 8 * (N + 1)
    u_slices = [slice(n_u0, n_u0 + 2 * (N + 1))]
    if scheme == "hermite-simpson":
        n_uc = n_u0 + 2 * (N + 1) + 8 * N
        u_slices.append(slice(n_uc, n_uc + 2 * N))
    if scenario.bounds == "constant":  # eq. 11 with ±τs: |u/τs| ≤ 1
        for sl in u_slices:
            lbz[sl], ubz[sl] = -1.0, 1.0
    if mode in ("feasible", "paper"):
        lbz[0] = ubz[0] = z0[0]
    else:
        lbz[0] = 0.0

    with tr.lock:
        sol = tr.solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=tr.lbg, ubg=tr.ubg)
        stats = tr.solver.stats()
    wall = time.perf_counter() - start

    mp_s, Xs, Us, Xcs, Ucs = tr.unpack(sol["x"])
    mp = float(mp_s) * s_mp
    X = np.asarray(Xs) * s_x[:, None]
    U = np.asarray(Us) * s_u[:, None]
    Xc = np.asarray(Xcs) * s_x[:, None] if scheme == "hermite-simpson" else None
    Uc = np.asarray(Ucs) * s_u[:, None] if scheme == "hermite-simpson" else None
    t = np.linspace(0.0, scenario.tf, N + 1)
    lo, hi = torque_bounds(scenario, X)
    defects = np.abs(interval_defects(scenario, scheme, t, X, U, Uc, max(mp, 0.0)))
    solver_status = str(stats.get("return_status", "unknown"))
    r_w, x_w = np.asarray(scenario.R, float), np.asarray(scenario.state_weights, float)
    cost = float(_quadrature(np.sum, scenario.tf / N, running_cost(X, U, r_w, x_w),
                             None if Xc is None else running_cost(Xc, Uc, r_w, x_w)))
    return dict(
        solver_status=solver_status, solved=solver_status in _SOLVED, infeasible=solver_status in _INFEASIBLE,
        payload=mp, t=t, x=X, u=U, intervals=N, scheme=scheme,
        iterations=int(stats.get("iter_count", 0)), wall_time=wall,
        max_defect=float(defects.max()), defect_by_state=defects.max(axis=1),
        u_lower=lo, u_upper=hi, x_mid=Xc, u_mid=Uc, cost=cost, scenario=scenario,
    )


def feasible_direct(scenario, *, intervals=100, scheme="hermite-simpson", warm=None,
                    max_iter=3000, tol=1e-8):
    """Is there a torque history within the bounds that carries the scenario's payload?

    Solves the transcribed motion (see the module docstring) at a fixed payload, minimising
    the effort ∫ Σ (u_i/τs_i)² dt / tf so that the answer is one smooth trajectory.  The
    paper's weights are not used: feasibility does not depend on them.

    Returns
    -------
    DirectResult
        ``status`` CONVERGED when IPOPT found a feasible (effort-optimal) motion, INFEASIBLE when
        IPOPT reports that none exists, STALLED when it stopped undecided.
    """
    payload = float(scenario.payload)
    r = _solve(scenario, mode="feasible", payload=payload, intervals=intervals,
               scheme=scheme, payload_guess=None, warm=warm, max_iter=max_iter, tol=tol)
    return _fixed_payload_result(r, scenario, payload,
                                 f"the arm carries {payload:g} kg between the two points "
                                 f"in tf = {scenario.tf:g} s within the torque bounds",
                                 "; feasibility is undecided")


def optimal_direct(scenario, *, intervals=200, scheme="hermite-simpson", warm=None,
                   max_iter=3000, tol=1e-8):
    """The paper's optimal motion by direct transcription: the second method for
    :func:`flexjoint.solvers.solve.solve`.

    Minimises the paper's running cost ½∫(uᵀRu + xᵀWx) dt (eq. 31, with the scenario's R, W1,
    W2) at the scenario's payload, subject to the dynamics (eq. 29), the rest states at both
    ends (eq. 37) and the torque bounds — the same problem that ``solve`` answers through
    Pontryagin's conditions, here without the costates.  The modified control law (eq. 24,
    ``motion.ramp``) is not part of it: compare with ``solve(..., modified_law=False)``.

    Returns
    -------
    DirectResult
        ``success`` when IPOPT solved the NLP; ``cost`` is the minimum found.
    """
    r = _solve(scenario, mode="paper", payload=float(scenario.payload), intervals=intervals,
               scheme=scheme, payload_guess=None, warm=warm, max_iter=max_iter, tol=tol)
    return _fixed_payload_result(
        r, scenario, float(scenario.payload),
        f"the optimal motion with {scenario.payload:g} kg: cost {r['cost']:.6g} ({r['scheme']}, "
        f"{r['intervals']} intervals, max defect {r['max_defect']:.1e})", "")


def trajectory_difference(solution, result) -> dict:
    """How far an indirect :class:`~flexjoint.solvers.solve.Solution` and a :class:`DirectResult` of
    the same problem are apart, on the direct mesh (the indirect solution interpolated).

    Returns a dict: ``cost_indirect``, ``cost_direct``, ``cost_rel`` (direct / indirect − 1),
    ``torque_max`` (max |Δu|, N·m), ``torque_rel`` (that over the indirect peak torque),
    ``state_rel`` (max over states of max |Δx_i| / max |x_i|) and ``state_worst`` ("x5" …).
    """
    t = result.t
    u = np.vstack([np.interp(t, solution.t, row) for row in solution.u])
    x = np.vstack([np.interp(t, solution.t, row) for row in solution.x])
    peaks = np.maximum(np.max(np.abs(solution.x), axis=1), 1e-300)
    state = np.max(np.abs(x - result.x), axis=1) / peaks
    worst = int(np.argmax(state))
    du = float(np.max(np.abs(u - result.u)))
    cost = float(solution.cost["total"])
    return {"cost_indirect": cost, "cost_direct": float(result.cost),
            "cost_rel": float(result.cost) / cost - 1.0 if cost else float("nan"),
            "torque_max": du, "torque_rel": du / float(np.max(np.abs(solution.u))),
            "state_rel": float(state[worst]), "state_worst": f"x{worst + 1}"}


def _fixed_payload_result(r, scenario, payload, solved_text, undecided_suffix):
    """DirectResult of a solve at a fixed payload: CONVERGED with ``solved_text``, INFEASIBLE, or
    STALLED ("IPOPT stopped …" + ``undecided_suffix``)."""
    r["payload"] = payload
    if r["solved"]:
        return _result(r, Status.CONVERGED, solved_text)
    if r["infeasible"]:
        return _result(r, Status.INFEASIBLE,
                       f"no torque history within the bounds carries {payload:g} kg between the two "
                       f"points in tf = {scenario.tf:g} s (IPOPT: {r['solver_status']})")
    return _result(r, Status.STALLED, f"IPOPT stopped undecided ({r['solver_status']}){undecided_suffix}")


def _result(r, status, detail):
    r = dict(r)
    del r["solved"], r["infeasible"]
    return DirectResult(status=status, message=message(status, detail), **r)


def max_payload_direct(scenario, *, intervals=100, scheme="hermite-simpson", payload_guess=None,
                       warm=None, max_iter=3000, tol=1e-8):
    """Maximum payload of a point-to-point motion by direct transcription (paper §2-5).

    Maximises the tip mass mp ≥ 0 subject to the flexible-joint dynamics (eq. 29), the rest
    states at both ends (eq. 37; with g > 0 the static deflections x5 = −G1/k1, x7 = −G2/k2 at
    that payload), and the torque bounds (``scenario.bounds``: "constant" ±τs, or "speed",
    eq. 36 on the motor speeds x2, x4).  The weights of the paper's cost (W1, W2, R, Wp, Wv) do
    not enter: feasibility does not depend on the weights, so every choice of weights has the
    same maximum payload.

    Parameters
    ----------
    scenario : Scenario
        Arm, bounds, end points and tf.  ``scenario.payload`` is only the initial guess.
    intervals : int
        Mesh intervals N (uniform, h = tf/N).
    scheme : {"hermite-simpson", "trapezoidal"}
        Transcription (see the module docstring).  Hermite–Simpson converges faster in N.
    payload_guess : float, optional
        Initial guess of mp, kg (default ``scenario.payload``, or ``warm.payload``).
    warm : DirectResult, optional
        A previous result whose trajectory is interpolated onto this mesh as the guess.
    max_iter, tol
        IPOPT iteration cap and tolerance.

    Returns
    -------
    DirectResult
        ``payload`` is the maximum payload in kg.  If even mp = 0 is infeasible, ``success`` is
        INFEASIBLE and ``payload`` is 0.0.
    """
    kw = dict(intervals=intervals, scheme=scheme, max_iter=max_iter, tol=tol)
    r = _solve(scenario, mode="max", payload=None, payload_guess=payload_guess, warm=warm, **kw)
    if not r["solved"]:
        # Decide between "no motion at all" and "the solver lost its way": solve the
        # feasibility problem at 0 kg, and if it is feasible restart from that trajectory.
        zero = feasible_direct(scenario.replace(payload=0.0), **kw)
        if zero.status is Status.INFEASIBLE:
            r["payload"] = 0.0
            return _result(r, Status.INFEASIBLE,
                           "even with no payload the torque bounds cannot move the arm between the two "
                           f"points in tf = {scenario.tf:g} s")
        if zero.success:
            spent = r["wall_time"] + zero.wall_time
            r = _solve(scenario, mode="max", payload=None, payload_guess=None, warm=zero, **kw)
            r["wall_time"] += spent
    if r["solved"]:
        msg = (f"the maximum payload is {r['payload']:.4g} kg: the heaviest tip mass the torque bounds "
               f"can carry between the two points in tf = {scenario.tf:g} s "
               f"({r['scheme']}, {r['intervals']} intervals, max defect {r['max_defect']:.1e})")
        steps = vibration_steps(scenario, r["payload"], r["intervals"])
        if steps < 1.0:
            msg += (f"; the mesh is coarse for the joint vibration ({steps:.2f} intervals per "
                    "radian of its phase): use more intervals")
        return _result(r, Status.CONVERGED, msg)
    return _result(r, Status.STALLED,
                   f"IPOPT stopped without an answer ({r['solver_status']}); the maximum payload is "
                   "undecided — try more iterations, another mesh or a payload guess")
