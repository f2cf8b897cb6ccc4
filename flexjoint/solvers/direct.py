"""Maximum payload by direct transcription (CasADi + IPOPT) — the second method.

The paper (section 2-5, Fig. 3) finds the maximum payload with the *indirect* method: it
raises the payload while the Pontryagin BVP still converges.  This module answers the same
question independently: the largest tip mass ``mp`` for which *some* torque history inside the
bounds (eq. 11, eq. 36) moves the planar arm of n flexible joints (eqs. 1–4, 27–29 for n = 2)
between the two rest states in ``tf`` is one nonlinear program,

    maximise  mp
    over      mp ≥ 0, states x(t) (4n of them), torques u(t) (n)
    subject   x' = F(x, u, mp)                          (eq. 29, transcribed on a uniform mesh)
              x(0) = rest state at start, x(tf) = rest state at end     (eq. 37)
              U⁻(x) ≤ u ≤ U⁺(x)                         (±τs, or eq. 36 on the motor speeds)

solved by IPOPT (the copy bundled with casadi).  Feasibility does not depend on the weights
``W1``, ``W2``, ``R``, ``Wp``, ``Wv`` of the paper's cost (eq. 9): the NLP ignores them, so both
case 4-2 presets (least effort, least vibration) have one and the same maximum payload.

The dynamics are written here by hand, deliberately apart from the symbolic derivation in
``flexjoint.model.derivation``, so that the two can be cross-checked (``tests/test_direct.py``,
``tests/test_nlink_direct.py``).  One formula serves every n (see :func:`link_terms`): in the
absolute link angles φ_j = θ_1 + … + θ_j the inertia of a planar chain is
M_jk = A_jk cos(φ_j − φ_k), with A_jj = I_j + m_j Lc_j² + (mass beyond link j)·L_j² and
A_jk = L_j B_k (j < k), B_k = m_k Lc_k + (mass beyond link k)·L_k; the velocity terms are
Σ_k A_jk sin(φ_j − φ_k) φ_k'² and gravity g B_j cos φ_j.  The relative joints (the paper's θ3)
see these through φ = S θ (S lower triangular of ones): D = Sᵀ M S, C + G = Sᵀ (c + g).  For n = 2
A11, A22, A12, B1, B2 are the paper's a1 … a5 (eqs. 27–28).  M is symmetric positive definite
(a kinetic energy), so M φ'' = rhs is solved by LDLᵀ without pivoting, written out.

State layout (``flexjoint.model.layout``; for n = 2 the paper's x1 … x8): motor i angle at row
2i, its speed at 2i + 1, joint i deflection (link − motor) at 2n + 2i, its rate at 2n + 2i + 1.
Link angles θ_i = motor angle + deflection, each relative to the link before.

Transcription schemes (uniform mesh, ``N = intervals``, ``h = tf/N``):
    "trapezoidal"      x_{k+1} − x_k = h/2 (f_k + f_{k+1}); torque piecewise linear.
    "hermite-simpson"  separated form (Betts): midpoint state x_c and torque u_c are unknowns,
                       x_c = (x_k + x_{k+1})/2 + h/8 (f_k − f_{k+1}),
                       x_{k+1} − x_k = h/6 (f_k + 4 f_c + f_{k+1}); torque piecewise quadratic
                       through u_k, u_c, u_{k+1}.  Torque bounds hold at nodes and midpoints.

Flat vector of unknowns (all scaled, see ``_scales``), in this order:
    z = [ mp/s_mp,
          X/s_x  (4n, N+1) node states, column by column,
          U/s_u  (n, N+1)  node torques,
          Xc/s_x (4n, N)   midpoint states   (hermite-simpson only),
          Uc/s_u (n, N)    midpoint torques  (hermite-simpson only) ]
Scales: s_u = τs per joint, so a constant bound is |z_u| ≤ 1; deflection s = max τs/k (the
largest static deflection a stall torque can hold); deflection rate s·√(k/J); motor angles 1 rad;
motor rates 2·|Δθ|/tf; payload max(1 kg, guess).  Defect rows are divided by the same state
scales, so every constraint row is O(1).

The NLP is built once per (n, scheme, intervals, bound type) and cached; everything else
(arm parameters, end points, tf, scales, payload) enters as NLP parameters, so a sweep over
stiffness or tf reuses the compiled problem.

Mesh convergence (benchmarks/direct_convergence.py; case 4-2, N = 50, 100, 200, 400):
Hermite–Simpson 12.0436, 12.0403, 12.0407, 12.0408 kg; trapezoidal 12.0642, 12.0737,
12.0448, 12.0416 kg — Hermite–Simpson is the default.  The optimal torque is bang-bang, so the
defects fall ~8× (not 16×) per mesh doubling.  On fine meshes (N ≳ 400 with Hermite–Simpson)
IPOPT may need hundreds of iterations to move the torque switches across many nodes; the
payload is already converged to ~1e-5 relative at N = 100–200.  The mesh must also follow the
joint vibration (``vibration_steps``): a stiff joint (k = 1e6) needs N ≳ tf·ω ≈ 760.  The NLP is
not convex, so IPOPT returns a local maximum: from the quintic guess ``four_link_flexible`` at
N = 200 ends at 4.885 kg, against 5.028 kg at N = 50, 100 and when N = 200 is warm-started from
the N = 100 result (``warm=``); the robust bracket is [5.027, 5.031] kg.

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
from flexjoint.model.layout import layout
from flexjoint.status import CancelProbe, Status, message

__all__ = [
    "DirectResult",
    "max_payload_direct",
    "feasible_direct",
    "optimal_direct",
    "running_cost",
    "trajectory_difference",
    "SCHEMES",
    "link_terms",
    "dynamics_expr",
    "torque_bounds",
    "interval_defects", "costate_difference", "solve_with_direct_start",
    "vibration_steps",
]

SCHEMES = ("hermite-simpson", "trapezoidal")


#: IPOPT return statuses that count as a solved NLP.
_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT return statuses that mean "no point satisfies the constraints".
_INFEASIBLE = ("Infeasible_Problem_Detected",)
#: IPOPT's return status when the iteration callback (:class:`_StopFlag`) asked it to stop.
_USER_STOP = "User_Requested_Stop"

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
# Dynamics, by hand (eqs. 1–4, 27–29, for n joints; see the module docstring)
# ----------------------------------------------------------------------------------------
def _arm_lists(arm, n):
    """(L, m, I, Lc, J, k) lists of n entries and g from the flat arm vector (``_arm_vector``)."""
    groups = tuple([arm[j * n + i] for i in range(n)] for j in range(6))
    return (*groups, arm[6 * n])


def _angle_between(q, j, k):
    """φ_j − φ_k = θ_{k+1} + … + θ_j (j > k) from the relative joint angles q (0-based)."""
    out = q[k + 1]
    for i in range(k + 2, j + 1):
        out = out + q[i]
    return out


def link_terms(fn, q, w, mp, arm):
    """Inertia, velocity and gravity terms of the links in the absolute link angles.

    Parameters
    ----------
    fn : module
        Provides ``cos`` and ``sin``: casadi for the NLP, numpy for arrays.
    q, w : sequences of n scalars or arrays
        Joint angles θ (each relative to the link before, θ1 absolute), rad, and their rates.
    mp : scalar
        Tip payload, kg.
    arm : sequence of 6n + 1
        (L…, m…, I…, Lc…, J…, k… per joint, g), see ``_arm_vector``.

    Returns
    -------
    (M, c, grav)
        ``M`` (n × n nested lists, symmetric): M_jk = A_jk cos(φ_j − φ_k); ``c``: velocity terms
        Σ_k A_jk sin(φ_j − φ_k) φ_k'²; ``grav``: g B_j cos φ_j — the link equations are
        Sᵀ (M φ'' + c + grav) = the joint torques, φ = S θ.  For n = 2, A11 = a1, A22 = a2,
        A12 = a3, B1 = a4, B2 = a5 (eqs. 27–28).
    """
    n = len(q)
    L, m, I, Lc, _, _, g = _arm_lists(arm, n)
    beyond = [mp] * n                      # mass beyond link j: later links and the payload
    for j in range(n - 2, -1, -1):
        beyond[j] = beyond[j + 1] + m[j + 1]
    B = [m[j] * Lc[j] + beyond[j] * L[j] for j in range(n)]
    A_diag = [I[j] + m[j] * Lc[j] ** 2 + beyond[j] * L[j] ** 2 for j in range(n)]
    M = [[None] * n for _ in range(n)]
    S = [[None] * n for _ in range(n)]     # S[j][k] = A_jk sin(φ_j − φ_k), k < j
    for j in range(n):
        M[j][j] = A_diag[j]
        for k in range(j):
            between = _angle_between(q, j, k)
            A_jk = L[k] * B[j]             # A_kj = L_k B_j for k < j
            M[j][k] = M[k][j] = A_jk * fn.cos(between)
            S[j][k] = A_jk * fn.sin(between)
    phi, rate = [q[0]], [w[0]]
    for j in range(1, n):
        phi.append(phi[-1] + q[j])
        rate.append(rate[-1] + w[j])
    c = []
    for j in range(n):
        terms = [S[j][k] * rate[k] ** 2 for k in range(j)] + [-S[k][j] * rate[k] ** 2 for k in range(j + 1, n)]
        c.append(sum(terms[1:], terms[0]) if terms else 0 * rate[j])
    grav = [g * B[j] * fn.cos(phi[j]) for j in range(n)]
    return M, c, grav


def _spd_solve(M, b):
    """x with M x = b for a symmetric positive definite M (nested lists), by LDLᵀ written out
    (no pivoting: M is an inertia).  Works on casadi and numpy scalars alike."""
    n = len(b)
    Lo = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        d[j] = M[j][j]
        for k in range(j):
            d[j] = d[j] - Lo[j][k] ** 2 * d[k]
        for i in range(j + 1, n):
            v = M[i][j]
            for k in range(j):
                v = v - Lo[i][k] * Lo[j][k] * d[k]
            Lo[i][j] = v / d[j]
    y = list(b)
    for i in range(n):
        for k in range(i):
            y[i] = y[i] - Lo[i][k] * y[k]
    x = [y[i] / d[i] for i in range(n)]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            x[i] = x[i] - Lo[k][i] * x[k]
    return x


def _to_joints(v):
    """Sᵀ v: the joint torques of absolute-angle torques v (joint i carries links i … n)."""
    out = list(v)
    for i in range(len(v) - 2, -1, -1):
        out[i] = out[i] + out[i + 1]
    return out


def static_link_torques(fn, q, mp, arm):
    """Gravity torques G at the joints at rest at joint angles q (n entries): Sᵀ grav."""
    n = len(q)
    _, _, grav = link_terms(fn, q, [0 * q[0]] * n, mp, arm)
    return _to_joints(grav)


def dynamics_expr(ca, x, u, mp, arm):
    """State derivative F(x, u, mp) of eq. 29 (n joints), as a casadi expression.

    Parameters
    ----------
    ca : module
        casadi.
    x : casadi (4n, 1)
        States (layout in the module docstring).
    u : casadi (n, 1)
        Motor torques, N m.
    mp : casadi scalar
        Tip payload, kg.
    arm : casadi (6n + 1, 1) or sequence of 6n + 1
        (L…, m…, I…, Lc…, J…, k… per joint, g), see ``_arm_vector``.

    Returns
    -------
    casadi (4n, 1)
        x' with motor accelerations (u_i + k_i δ_i)/J_i and deflection accelerations θ'' − (motor
        acceleration): the links obey Sᵀ (M φ'' + c + grav) + K δ = 0, so M φ'' = −(c + grav) −
        S⁻ᵀ K δ, with (S⁻ᵀ v)_j = v_j − v_{j+1}, and θ''_j = φ''_j − φ''_{j−1}.
    """
    n = u.shape[0]
    lay = layout(n)
    _, _, _, _, J, k, _ = _arm_lists(arm, n)
    q = [x[lay.motor_angle[i]] + x[lay.deflection[i]] for i in range(n)]
    w = [x[lay.motor_speed[i]] + x[lay.deflection_rate[i]] for i in range(n)]
    M, c, grav = link_terms(ca, q, w, mp, arm)
    spring = [k[i] * x[lay.deflection[i]] for i in range(n)]
    rhs = [-(c[j] + grav[j]) - (spring[j] - spring[j + 1] if j + 1 < n else spring[j]) for j in range(n)]
    phidd = _spd_solve(M, rhs)
    rows = [None] * (4 * n)
    for i in range(n):
        motor = (u[i] + spring[i]) / J[i]
        link = phidd[i] - phidd[i - 1] if i else phidd[0]
        rows[lay.motor_angle[i]], rows[lay.motor_speed[i]] = x[lay.motor_speed[i]], motor
        rows[lay.deflection[i]], rows[lay.deflection_rate[i]] = x[lay.deflection_rate[i]], link - motor
    return ca.vertcat(*rows)


def running_cost(X, U, r, w):
    """The paper's running cost L = ½ (uᵀ R u + xᵀ W x) (eq. 31) at every column of X (4n, m),
    U (n, m); r = (r1 … rn), w = (w1 … w4n) in state order.  Casadi columns give a (1, m) row,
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


@functools.lru_cache(maxsize=None)
def _dynamics_function(n=2):
    """casadi Function f(x (4n), u (n), mp, arm (6n + 1)) -> x' (4n)."""
    ca = _casadi()
    x, u = ca.SX.sym("x", 4 * n), ca.SX.sym("u", n)
    mp, arm = ca.SX.sym("mp"), ca.SX.sym("arm", 6 * n + 1)
    return ca.Function("flexjoint_f", [x, u, mp, arm], [dynamics_expr(ca, x, u, mp, arm)],
                       ["x", "u", "mp", "arm"], ["xdot"])


# ----------------------------------------------------------------------------------------
# Scenario -> flat numbers
# ----------------------------------------------------------------------------------------
def _arm_vector(scenario):
    """(6n + 1,) array: L, m, I, Lc, J, k per joint (joint 1 … n in each group), then g."""
    s = scenario
    return np.array([*s.L, *s.m, *s.I, *s.Lc, *s.J, *s.k, s.g], dtype=float)


def _scales(scenario, mp_guess):
    """Variable scales: s_x (4n,), s_u (n,), s_mp (float). See the module docstring."""
    s = scenario
    q0, qf = np.asarray(s.start_joints(), float), np.asarray(s.end_joints(), float)
    tau, k, J = np.asarray(s.tau_s, float), np.asarray(s.k, float), np.asarray(s.J, float)
    defl = float(np.max(tau / k))
    defl_rate = defl * float(np.sqrt(np.max(k / J)))
    rate = max(2.0 * float(np.max(np.abs(qf - q0))) / s.tf, 0.1)
    s_x = np.array([1.0, rate] * s.n + [defl, defl_rate] * s.n)
    return s_x, tau.copy(), max(1.0, float(mp_guess))


# ----------------------------------------------------------------------------------------
# NLP (built once per structure, cached)
# ----------------------------------------------------------------------------------------
# Parameter vector p of the cached NLP, in this order (sizes for n joints):
#   arm (6n + 1, see _arm_vector)    τs (n)    ωs (n)    tf (1)
#   start joint angles (n)   end joint angles (n)   s_x (4n)   s_u (n)   s_mp (1)
#   weights (3): of −mp/s_mp, of the effort ∫(u/τs)² dt / tf, of the paper's cost ½∫(uᵀRu + xᵀWx) dt
#   R (n)    W (4n) in state order
# (n = 2: 46 entries.)
_PARAMS = (("arm", lambda n: 6 * n + 1), ("tau", lambda n: n), ("om", lambda n: n), ("tf", lambda n: 1),
           ("q_start", lambda n: n), ("q_end", lambda n: n), ("s_x", lambda n: 4 * n),
           ("s_u", lambda n: n), ("s_mp", lambda n: 1), ("weights", lambda n: 3),
           ("R", lambda n: n), ("W", lambda n: 4 * n))


def _param_slices(n):
    """Name -> slice of the NLP parameter vector (order of ``_PARAMS``), and its length."""
    out, i = {}, 0
    for name, size in _PARAMS:
        out[name] = slice(i, i + size(n))
        i += size(n)
    return out, i


@dataclass(frozen=True)
class _Transcription:
    solver: object          # casadi nlpsol
    n_z: int
    n_g: int
    lbg: np.ndarray
    ubg: np.ndarray
    unpack: object          # casadi Function z -> (mp, X, U, Xc, Uc) scaled
    lock: object            # one solve at a time per cached solver (Streamlit runs threads)
    stop: object            # the solver's iteration callback (_StopFlag): asks this solve's cancel


class _StopFlag:
    """IPOPT's intermediate callback for one cached solver: asks the running solve's ``cancel``
    (a rate-limited :class:`~flexjoint.status.CancelProbe`, set by :func:`_solve` under the
    transcription's lock) after every iteration; a stop makes IPOPT return "User_Requested_Stop"."""

    def __init__(self, n_z, n_g, n_p):
        self.probe = None
        self.callback = _stop_callback_class()(self, n_z, n_g, n_p)

    def stop(self) -> bool:
        probe = self.probe
        return probe is not None and probe()


@functools.lru_cache(maxsize=1)
def _stop_callback_class():
    """The casadi Callback class of :class:`_StopFlag` (made once: casadi is imported lazily)."""
    ca = _casadi()

    class StopCallback(ca.Callback):
        def __init__(self, flag, n_z, n_g, n_p):
            ca.Callback.__init__(self)
            self.flag, self.sizes = flag, {"x": n_z, "lam_x": n_z, "g": n_g, "lam_g": n_g, "lam_p": n_p}
            self.construct("flexjoint_stop", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.sizes.get(ca.nlpsol_out(i), 1))

        def eval(self, arg):
            return [1 if self.flag.stop() else 0]

    return StopCallback


def _unknown_sizes(n, scheme, N):
    n_mid = N if scheme == "hermite-simpson" else 0
    return 1 + 5 * n * (N + 1) + 5 * n * n_mid, n_mid


@functools.lru_cache(maxsize=16)
def _transcription(n, scheme, N, bounds_kind, tol, max_iter):
    """Build (once) the NLP for n joints, one scheme, mesh size and bound type."""
    ca = _casadi()
    lay = layout(n)
    ns = lay.n_states
    f = _dynamics_function(n)
    n_z, n_mid = _unknown_sizes(n, scheme, N)
    z = ca.MX.sym("z", n_z)
    sl, n_p = _param_slices(n)
    p = ca.MX.sym("p", n_p)
    arm, tau, om, tf = p[sl["arm"]], p[sl["tau"]], p[sl["om"]], p[sl["tf"]]
    q_start, q_end = p[sl["q_start"]], p[sl["q_end"]]
    s_x, s_u, s_mp = p[sl["s_x"]], p[sl["s_u"]], p[sl["s_mp"]]
    w_payload, w_effort, w_paper = (p[sl["weights"]][j] for j in range(3))
    r_w, x_w = p[sl["R"]], p[sl["W"]]

    # unpack the flat vector (layout in the module docstring)
    i = 1
    Xs = ca.reshape(z[i:i + ns * (N + 1)], ns, N + 1); i += ns * (N + 1)
    Us = ca.reshape(z[i:i + n * (N + 1)], n, N + 1); i += n * (N + 1)
    Xcs = ca.reshape(z[i:i + ns * n_mid], ns, n_mid); i += ns * n_mid
    Ucs = ca.reshape(z[i:i + n * n_mid], n, n_mid); i += n * n_mid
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
    # δ_i = −G_i/k_i at this payload (x5 = −G1/k1, x7 = −G2/k2 for n = 2), so the motor
    # angle = link angle − deflection
    k = _arm_lists(arm, n)[5]
    MA, DE = lay.motor_angle, lay.deflection
    rates = sorted(lay.motor_speed + lay.deflection_rate)
    for node, q in ((X[:, 0], q_start), (X[:, N], q_end)):
        G = static_link_torques(ca, [q[i] for i in range(n)], mp, arm)
        for i in range(n):
            add((node[MA[i]] + node[DE[i]] - q[i]) / s_x[MA[i]], 0.0, 0.0)
        for i in range(n):
            add((node[DE[i]] + G[i] / k[i]) / s_x[DE[i]], 0.0, 0.0)
        add(node[rates] / s_x[rates], 0.0, 0.0)

    # speed-dependent bounds (eq. 36, on the motor speeds x2, x4, …), scaled by τs:
    #   −1 ≤ (u − c)/τs ≤ 1 around the band's centre c = −(τs/ωs)·ω
    if bounds_kind == "speed":
        pairs = [(U, X)] + ([(Uc, Xc)] if scheme == "hermite-simpson" else [])
        for Uk, Xk in pairs:
            for i, speed_row in enumerate(lay.motor_speed):
                centre = bounds.band_centre("speed", tau[i], om[i], Xk[speed_row, :])
                add((Uk[i, :] - centre) / tau[i], -1.0, 1.0)

    g_all = ca.vertcat(*rows)
    objective = -w_payload * z[0] + w_effort * effort + w_paper * paper
    stop = _StopFlag(n_z, g_all.numel(), n_p)
    opts = {
        "iteration_callback": stop.callback,
        "iteration_callback_ignore_errors": True,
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
                          np.concatenate(ubg), unpack, threading.Lock(), stop)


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
        not even at 0 kg), STALLED when IPOPT stopped without an answer, CANCELLED when ``cancel``
        stopped it (the arrays are IPOPT's last iterate; the maximum payload is then NaN).
    solver_status : str
        IPOPT ``return_status`` (e.g. "Solve_Succeeded", "Infeasible_Problem_Detected").
    message : str
        Plain-language outcome, made from ``status``.
    payload : float
        Maximum payload (``max_payload_direct``) or the fixed payload (``feasible_direct``), kg.
    t : ndarray, shape (N+1,)
        Mesh nodes, s.
    x : ndarray, shape (4n, N+1)
        States at the nodes (``flexjoint.model.layout``; x1..x8 for n = 2).
    u : ndarray, shape (n, N+1)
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
    defect_by_state : ndarray, shape (4n,)
        The same maximum per state.
    u_lower, u_upper : ndarray, shape (n, N+1)
        Torque bounds at the nodes (eq. 11 / eq. 36).
    x_mid, u_mid : ndarray, shape (4n, N) and (n, N), or None
        Hermite–Simpson midpoint states and torques (None for the trapezoidal scheme).
    cost : float
        The paper's running cost ½∫(uᵀRu + xᵀWx) dt (eq. 31) of the trajectory, by the
        scheme's own quadrature (Simpson for Hermite–Simpson, trapezoidal otherwise).
    scenario : Scenario
        The scenario solved (payload field unchanged).
    costate, costate_t : ndarray, shape (4n, N) and (N,), or None
        Estimates of the costates ψ (x9 … x16 for n = 2) at the interval midpoints, from the NLP's
        multipliers of its defect constraints (:func:`_costate_estimates`). For the paper's cost at a
        fixed payload they estimate the indirect method's costates; for the maximum payload, the
        costates of that problem. Hermite–Simpson only (None for the trapezoidal scheme).
    iterate_payload : ndarray, shape (iterations + 1,), or None
        The maximum-payload NLP (``max_payload_direct``): the payload of IPOPT's iterate at each
        iteration, 0 (the guess) to the last, kg (from IPOPT's objective −mp/s_mp; the effort's
        tie-break moves it by < 1e-9 relative).  None for a fixed payload.  After a restart from
        the 0 kg feasibility solve: the restarted NLP's iterations.
    iterate_infeasibility : ndarray, shape (iterations + 1,), or None
        IPOPT's primal infeasibility (largest scaled constraint violation) at each iteration.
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
    costate: np.ndarray | None = field(repr=False, default=None)
    costate_t: np.ndarray | None = field(repr=False, default=None)
    iterate_payload: np.ndarray | None = field(repr=False, default=None)
    iterate_infeasibility: np.ndarray | None = field(repr=False, default=None)

    @property
    def success(self) -> bool:
        """IPOPT solved the NLP (``status`` is CONVERGED)."""
        return self.status is Status.CONVERGED

    @property
    def link_angles(self):
        """(n, N+1) link angles (motor angle + deflection; θ1 = x1 + x5, θ3 = x3 + x7 for n = 2), rad."""
        lay = layout(self.u.shape[0])
        return np.vstack([self.x[a] + self.x[d] for a, d in zip(lay.motor_angle, lay.deflection)])


def torque_bounds(scenario, x):
    """Torque bounds (U⁻, U⁺), each shape (n, m), at states x of shape (4n, m).

    "constant": ±τs;  "speed" (eq. 36 with the motor speeds x2, x4, …):
    U± = ±τs − (τs/ωs)·ω_motor.
    """
    tau = np.asarray(scenario.tau_s, float)[:, None]
    omega_s = np.asarray(scenario.omega_s, float)[:, None]
    speeds = np.vstack([x[r] for r in layout(scenario.n).motor_speed])
    return bounds.torque_bounds(scenario.bounds, tau, omega_s, speeds)


def vibration_steps(scenario, payload, intervals):
    """Mesh intervals per radian of the fastest joint vibration, 1/(ω h).

    ω² ≈ k_i (1/J_i + 1/a) with a = I_n + m_n Lc_n² + mp L_n², the inertia of the last link
    about its joint (the smallest link inertia; I2 + m2 Lc2² + mp L2² for n = 2): the motor and
    the link swing against the spring.  Below about 1 the transcription does not follow the
    vibration (case 4-2: ω ≈ 54 rad/s, 1.9 at N = 100; k = 1e6: ω ≈ 760 rad/s, 0.13 at N = 100).
    """
    s = scenario
    a = s.I[-1] + s.m[-1] * s.Lc[-1] ** 2 + payload * s.L[-1] ** 2
    omega = max(math.sqrt(k * (1.0 / J + 1.0 / a)) for k, J in zip(s.k, s.J))
    return intervals / (omega * s.tf)


# ----------------------------------------------------------------------------------------
# Independent defect check
# ----------------------------------------------------------------------------------------
def _torque_interpolant(scheme, U, Uc):
    """u(s) on every interval, s ∈ [0, 1]: returns a function s -> (n, N)."""
    u0, u1 = U[:, :-1], U[:, 1:]
    if scheme == "trapezoidal":
        return lambda s: (1 - s) * u0 + s * u1
    # quadratic through (0, u_k), (1/2, u_c), (1, u_{k+1})
    return lambda s: u0 * (1 - s) * (1 - 2 * s) + 4 * Uc * s * (1 - s) + u1 * s * (2 * s - 1)


def interval_defects(scenario, scheme, t, X, U, Uc, payload):
    """Per-interval state mismatch, shape (4n, N), from RK45 integration (rtol 1e-10).

    Each interval k is integrated from the node state X[:, k] with the scheme's torque
    interpolant; the result minus X[:, k+1] is returned.  All intervals are integrated as one
    stacked system in the interval-local time s = (t − t_k)/h (uniform mesh).
    """
    ns, N = X.shape[0], X.shape[1] - 1
    h = float(t[1] - t[0])
    f = _dynamics_function(U.shape[0]).map(N)
    arm = _arm_vector(scenario)
    u_of = _torque_interpolant(scheme, U, Uc)

    def rhs(s, y):
        xdot = f(y.reshape(ns, N, order="F"), u_of(s), payload, arm)
        return h * np.asarray(xdot).ravel(order="F")

    sol = solve_ivp(rhs, (0.0, 1.0), X[:, :-1].ravel(order="F"), method="RK45",
                    rtol=1e-10, atol=1e-12)
    end = sol.y[:, -1].reshape(ns, N, order="F")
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
            lay = layout(scenario.n)
            x = np.zeros((lay.n_states, tt.size))
            x[list(lay.motor_angle)], x[list(lay.motor_speed)] = q, qd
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
    """Inverse dynamics of the rigid arm (motor inertia added): u = (D + J) q'' + C + G,
    i.e. Sᵀ (M φ'' + c + grav) + J q'' (see :func:`link_terms`).

    q, qd, qdd : (n, m) joint angles and their derivatives.  Used only for the guess.
    """
    n = q.shape[0]
    arm = _arm_vector(scenario)
    J = _arm_lists(arm, n)[4]
    M, c, grav = link_terms(np, list(q), list(qd), mp, arm)
    phidd = np.cumsum(qdd, axis=0)
    absolute = [sum(M[j][k] * phidd[k] for k in range(n)) + c[j] + grav[j] for j in range(n)]
    return np.vstack([tj + J[j] * qdd[j] for j, tj in enumerate(_to_joints(absolute))])


def _costate_estimates(lam_g, ns, N, s_x, scheme):
    """The costates at the interval midpoints from the multipliers of the defect constraints.

    CasADi's multipliers ``λ`` belong to the Lagrangian ``J + λᵀ g``. The defect of interval k,
    ``x_{k+1} − x_k − h·(quadrature of f)`` (Simpson's for Hermite–Simpson, the trapezoid
    otherwise), enters ``g`` divided by the state scales ``s_x``. As the mesh is refined,
    ``Σ_k λ_kᵀ defect_k / s_x`` tends to ``∫ (λ/s_x)ᵀ (x' − f) dt``, and stationarity in ``x`` then
    gives ``(λ/s_x)' = ∂L/∂x − (∂f/∂x)ᵀ (λ/s_x)``. That is Pontryagin's ``ψ' = −∂H/∂x`` for
    ``ψ = −λ/s_x``, the value over interval k, i.e. at its midpoint. The defect rows come after
    Hermite–Simpson's midpoint rows (which carry ``O(h)`` multipliers); each block is ``ca.vec`` of
    a (4n, N) matrix, so interval by interval. ``None`` for the trapezoidal scheme.
    """
    if scheme != "hermite-simpson":
        # the trapezoidal scheme's multipliers oscillate on the stiff deflection states (39 % of the
        # costate's peak for the one-link arm at 200 intervals): no estimate rather than a wrong one
        return None
    nu = np.asarray(lam_g, float).ravel()[ns * N:2 * ns * N].reshape(N, ns).T
    return -nu / np.asarray(s_x, float)[:, None]


def _solve(scenario, *, mode, payload, intervals, scheme, payload_guess, warm, max_iter, tol, cancel=None):
    """One NLP solve. mode "max": maximise mp; "feasible": mp fixed, min effort ∫(u/τs)²;
    "paper": mp fixed, min the paper's cost ½∫(uᵀRu + xᵀWx) dt.  ``cancel`` is asked after every
    IPOPT iteration (rate-limited); a stop ends the NLP with "User_Requested_Stop"."""
    _check_options(scheme, intervals)
    if scenario.bounds not in ("constant", "speed"):
        raise ValueError(f"scenario.bounds = {scenario.bounds!r} is not allowed: "
                         "'constant' or 'speed'")
    start = time.perf_counter()
    N = int(intervals)
    n = scenario.n
    tr = _transcription(n, scheme, N, scenario.bounds, float(tol), int(max_iter))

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
    n_u0 = 1 + 4 * n * (N + 1)
    u_slices = [slice(n_u0, n_u0 + n * (N + 1))]
    if scheme == "hermite-simpson":
        n_uc = n_u0 + n * (N + 1) + 4 * n * N
        u_slices.append(slice(n_uc, n_uc + n * N))
    if scenario.bounds == "constant":  # eq. 11 with ±τs: |u/τs| ≤ 1
        for sl in u_slices:
            lbz[sl], ubz[sl] = -1.0, 1.0
    if mode in ("feasible", "paper"):
        lbz[0] = ubz[0] = z0[0]
    else:
        lbz[0] = 0.0

    with tr.lock:
        tr.stop.probe = None if cancel is None else CancelProbe(cancel)
        try:
            sol = tr.solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=tr.lbg, ubg=tr.ubg)
            stats = tr.solver.stats()
        finally:
            tr.stop.probe = None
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
    iterations = stats.get("iterations") or {}
    objective = np.asarray(iterations.get("obj", []), float)
    iterate_payload = -objective * s_mp if mode == "max" else None
    iterate_infeasibility = np.asarray(iterations.get("inf_pr", []), float)
    r_w, x_w = np.asarray(scenario.R, float), np.asarray(scenario.state_weights, float)
    cost = float(_quadrature(np.sum, scenario.tf / N, running_cost(X, U, r_w, x_w),
                             None if Xc is None else running_cost(Xc, Uc, r_w, x_w)))
    return dict(
        solver_status=solver_status, solved=solver_status in _SOLVED, infeasible=solver_status in _INFEASIBLE,
        cancelled=solver_status == _USER_STOP,
        payload=mp, t=t, x=X, u=U, intervals=N, scheme=scheme,
        iterations=int(stats.get("iter_count", 0)), wall_time=wall,
        max_defect=float(defects.max()), defect_by_state=defects.max(axis=1),
        u_lower=lo, u_upper=hi, x_mid=Xc, u_mid=Uc, cost=cost, scenario=scenario,
        costate=_costate_estimates(sol["lam_g"], X.shape[0], N, s_x, scheme),
        costate_t=0.5 * (t[1:] + t[:-1]) if scheme == "hermite-simpson" else None,
        iterate_payload=iterate_payload, iterate_infeasibility=iterate_infeasibility,
    )


def feasible_direct(scenario, *, intervals=100, scheme="hermite-simpson", warm=None,
                    max_iter=3000, tol=1e-8, cancel=None):
    """Is there a torque history within the bounds that carries the scenario's payload?

    Solves the transcribed motion (see the module docstring) at a fixed payload, minimising
    the effort ∫ Σ (u_i/τs_i)² dt / tf so that the answer is one smooth trajectory.  The
    paper's weights are not used: feasibility does not depend on them.

    Returns
    -------
    DirectResult
        ``status`` CONVERGED when IPOPT found a feasible (effort-optimal) motion, INFEASIBLE when
        IPOPT reports that none exists, STALLED when it stopped undecided, CANCELLED when
        ``cancel`` (an Event or ``callable() -> bool``, asked after every IPOPT iteration) stopped it.
    """
    payload = float(scenario.payload)
    r = _solve(scenario, mode="feasible", payload=payload, intervals=intervals,
               scheme=scheme, payload_guess=None, warm=warm, max_iter=max_iter, tol=tol, cancel=cancel)
    return _fixed_payload_result(r, scenario, payload,
                                 f"the arm carries {payload:g} kg between the two points "
                                 f"in tf = {scenario.tf:g} s within the torque bounds",
                                 "; feasibility is undecided")


def optimal_direct(scenario, *, intervals=200, scheme="hermite-simpson", warm=None,
                   max_iter=3000, tol=1e-8, cancel=None):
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
        ``success`` when IPOPT solved the NLP; ``cost`` is the minimum found.  CANCELLED when
        ``cancel`` (an Event or ``callable() -> bool``, asked after every IPOPT iteration) stopped it.
    """
    r = _solve(scenario, mode="paper", payload=float(scenario.payload), intervals=intervals,
               scheme=scheme, payload_guess=None, warm=warm, max_iter=max_iter, tol=tol, cancel=cancel)
    return _fixed_payload_result(
        r, scenario, float(scenario.payload),
        f"the optimal motion with {scenario.payload:g} kg: cost {r['cost']:.6g} ({r['scheme']}, "
        f"{r['intervals']} intervals, max defect {r['max_defect']:.1e})", "")


def trajectory_difference(solution, result) -> dict:
    """How far an indirect :class:`~flexjoint.solvers.solve.Solution` and a :class:`DirectResult` of
    the same problem are apart, on the direct mesh (the indirect solution interpolated).

    Returns a dict: ``cost_indirect``, ``cost_direct``, ``cost_rel`` (direct / indirect − 1),
    ``torque_max`` (max |Δu|, N·m), ``torque_rel`` (that over the indirect peak torque),
    ``state_rel`` (max over states of max |Δx_i| / max |x_i|) and ``state_worst`` ("x5" …), and, when the
    result has costate estimates, ``costate_rel`` (:func:`costate_difference`, its largest) and
    ``costate_worst`` ("x9" …; NaN and "" without estimates).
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
            "state_rel": float(state[worst]), "state_worst": f"x{worst + 1}",
            **_costate_figures(solution, result)}


def _costate_figures(solution, result) -> dict:
    if getattr(result, "costate", None) is None:
        return {"costate_rel": float("nan"), "costate_worst": ""}
    rel = costate_difference(solution, result)
    worst = int(np.argmax(rel))
    return {"costate_rel": float(rel[worst]), "costate_worst": f"x{solution.x.shape[0] + worst + 1}"}


def costate_difference(solution, result) -> np.ndarray:
    """The largest difference between a :class:`DirectResult`'s costate estimates and an indirect
    :class:`~flexjoint.solvers.solve.Solution`'s costates (its collocation spline at the interval
    midpoints, else its output grid interpolated), relative to each costate's peak: shape (4n,).
    ``ValueError`` for a result without estimates (the trapezoidal scheme)."""
    if result.costate is None:
        raise ValueError(f"the {result.scheme} result has no costate estimates (Hermite–Simpson only)")
    t = np.asarray(result.costate_t, float)
    h = solution.x.shape[0]
    if getattr(solution.sol, "sol", None) is not None:   # its collocation spline, where it has one
        psi = solution.sol.sol(t)[h:]
    else:
        psi = np.vstack([np.interp(t, solution.t, row) for row in solution.costate])
    peaks = np.maximum(np.max(np.abs(solution.costate), axis=1), 1e-300)
    return np.max(np.abs(result.costate - psi), axis=1) / peaks


def solve_with_direct_start(scenario, *, time_budget=None, cancel=None, intervals=100, **options):
    """The indirect solve of ``scenario``, and when a cold start does not converge (not for a time
    budget or a stop) while the direct method finds the motion, the indirect solve again from the
    direct answer (its mesh, states and costate estimates; :func:`flexjoint.solvers.solve.solve`'s
    ``guess``). The answer says how it was found (``Solution.started_from``: "cold" or "direct").

    The time budget is the whole call's; ``options`` go to both indirect solves. Returns the cold
    solution when the direct method fails too, or when the retry from it does not converge either.
    """
    from dataclasses import replace

    from flexjoint.solvers.solve import solve
    from flexjoint.status import Status

    start = time.perf_counter()
    deadline = None if time_budget is None else start + float(time_budget)
    asked = cancel if cancel is None or callable(cancel) else cancel.is_set

    def left():
        return None if deadline is None else deadline - time.perf_counter()

    def stop():
        return (deadline is not None and time.perf_counter() > deadline) or (asked is not None and bool(asked()))

    cold = solve(scenario, time_budget=time_budget, cancel=cancel, **options)
    if cold.success or cold.status in (Status.BUDGET, Status.CANCELLED) or stop():
        return cold
    try:
        _casadi()
    except ImportError:
        return cold
    plain = scenario.replace(ramp=0.0) if scenario.ramp > 0 else scenario
    found = optimal_direct(plain, intervals=intervals, cancel=stop)
    if not found.success or stop():
        return cold
    warm = solve(scenario, guess=found, time_budget=left(), cancel=cancel, **options)
    return replace(warm, started_from="direct") if warm.success else cold


def _fixed_payload_result(r, scenario, payload, solved_text, undecided_suffix):
    """DirectResult of a solve at a fixed payload: CONVERGED with ``solved_text``, INFEASIBLE, or
    STALLED ("IPOPT stopped …" + ``undecided_suffix``), or CANCELLED."""
    r["payload"] = payload
    if r["cancelled"]:
        return _stopped(r)
    if r["solved"]:
        return _result(r, Status.CONVERGED, solved_text)
    if r["infeasible"]:
        return _result(r, Status.INFEASIBLE,
                       f"no torque history within the bounds carries {payload:g} kg between the two "
                       f"points in tf = {scenario.tf:g} s (IPOPT: {r['solver_status']})")
    return _result(r, Status.STALLED, f"IPOPT stopped undecided ({r['solver_status']}){undecided_suffix}")


def _result(r, status, detail):
    r = dict(r)
    del r["solved"], r["infeasible"], r["cancelled"]
    return DirectResult(status=status, message=message(status, detail), **r)


def _stopped(r, payload=None):
    """The result of an NLP that ``cancel`` stopped (IPOPT's last iterate; ``payload`` if given)."""
    if payload is not None:
        r["payload"] = payload
    return _result(r, Status.CANCELLED, f"IPOPT was stopped after {r['iterations']} iterations")


def max_payload_direct(scenario, *, intervals=100, scheme="hermite-simpson", payload_guess=None,
                       warm=None, max_iter=3000, tol=1e-8, cancel=None):
    """Maximum payload of a point-to-point motion by direct transcription (paper §2-5).

    Maximises the tip mass mp ≥ 0 subject to the flexible-joint dynamics (eq. 29), the rest
    states at both ends (eq. 37; with g > 0 the static deflections δ_i = −G_i/k_i at that
    payload, x5 = −G1/k1, x7 = −G2/k2 for n = 2), and the torque bounds (``scenario.bounds``:
    "constant" ±τs, or "speed", eq. 36 on the motor speeds x2, x4, …).  Any number of joints
    (``scenario.n`` = 1 … 4) takes the same transcription.  The weights of the paper's cost (W1, W2, R, Wp, Wv) do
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
    cancel : an Event or ``callable() -> bool``, asked after every IPOPT iteration (rate-limited).

    Returns
    -------
    DirectResult
        ``payload`` is the maximum payload in kg.  If even mp = 0 is infeasible, ``success`` is
        INFEASIBLE and ``payload`` is 0.0.  Stopped by ``cancel``: CANCELLED, ``payload`` NaN.
    """
    cancel = None if cancel is None else CancelProbe(cancel)
    kw = dict(intervals=intervals, scheme=scheme, max_iter=max_iter, tol=tol, cancel=cancel)
    r = _solve(scenario, mode="max", payload=None, payload_guess=payload_guess, warm=warm, **kw)
    if r["cancelled"]:
        return _stopped(r, float("nan"))
    if not r["solved"]:
        # Decide between "no motion at all" and "the solver lost its way": solve the
        # feasibility problem at 0 kg, and if it is feasible restart from that trajectory.
        zero = feasible_direct(scenario.replace(payload=0.0), **kw)
        if zero.status is Status.CANCELLED:
            return _stopped(r, float("nan"))
        if zero.status is Status.INFEASIBLE:
            r["payload"] = 0.0
            return _result(r, Status.INFEASIBLE,
                           "even with no payload the torque bounds cannot move the arm between the two "
                           f"points in tf = {scenario.tf:g} s")
        if zero.success:
            spent = r["wall_time"] + zero.wall_time
            r = _solve(scenario, mode="max", payload=None, payload_guess=None, warm=zero, **kw)
            r["wall_time"] += spent
            if r["cancelled"]:
                return _stopped(r, float("nan"))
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
