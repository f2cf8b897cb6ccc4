"""Symbolic derivation of the two-link flexible-joint arm and its optimal-control conditions.

Everything here is sympy; nothing is numeric. The steps follow the paper:

* energies of links, motors, payload, gravity and springs → Lagrange's equations → the
  flexible-joint model of eq. 2, ``D(q1) q1'' + C + G + K (q1 − q2) = 0``, ``J q2'' + K (q2 − q1) = U``;
* the paper's state variables ``x1 .. x8`` (eq. 26) and state space (eq. 29);
* the Hamiltonian (eq. 32), the *exact* costate equations ``ψ' = −∂H/∂x`` (eq. 14; the printed
  eq. 33 omits terms, kept here as :attr:`Derivation.printed_eq33` for comparison);
* the optimal control from ``∂H/∂u = 0`` (eq. 34) and its saturation (eqs. 22, 35, 36 with the
  motor speeds ``x2``, ``x4`` in the speed–torque line);
* the rigid arm (stiffness → ∞, motor inertia added to the links), 4 states and 4 costates;
* a *compact form* of the state space and of the exact costate equations in named
  intermediate quantities, as a paper writes them (:class:`CompactForm`: the inertia
  constants a1 … a5, the link angles and speeds, the entries d11, d12, d22 of D, its
  determinant Δ and P = 1/Δ, the link torques h, the link accelerations and μ = D⁻¹ [x14, x16]);
  substituting the definitions back gives the expanded expressions exactly
  (:meth:`CompactForm.expand`);
* which lines of the printed eq. 33 differ from the exact ones (:func:`costate_differences`).

All physical parameters stay symbols, so one derivation serves every scenario;
:func:`derive` caches it for the process. The numeric kernels are generated from it in
:mod:`flexjoint.model.kernels`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from flexjoint.model.bounds import BOUND_KINDS, band_centre, torque_bounds

__all__ = ["PARAM_NAMES", "Derivation", "Named", "CompactForm", "RigidCompactForm", "derive",
           "hand_model", "compact_form", "rigid_compact_form", "costate_differences", "printed_eq33",
           "derivation_steps", "tex_rows"]

#: Order of the flat parameter vector every generated kernel takes (see :func:`kernels.param_vector`).
PARAM_NAMES = (
    "L1", "L2", "m1", "m2", "I1", "I2", "Lc1", "Lc2", "J1", "J2", "k1", "k2",
    "mp", "g", "r1", "r2", "w1", "w2", "w3", "w4", "w5", "w6", "w7", "w8",
    "tau1", "tau2", "om1", "om2",
)


def _symbols():
    p = {name: sp.Symbol(name, real=True) for name in PARAM_NAMES}
    for name in ("L1", "L2", "m1", "m2", "J1", "J2", "k1", "k2", "r1", "r2", "tau1", "tau2", "om1", "om2"):
        p[name] = sp.Symbol(name, positive=True)
    for name in ("I1", "I2", "Lc1", "Lc2", "mp", "g") + tuple(f"w{i}" for i in range(1, 9)):
        p[name] = sp.Symbol(name, nonnegative=True)
    return p


@dataclass
class Derivation:
    """The derived model, keyed by the paper's equation numbers.

    Attributes (all sympy objects)
    ------------------------------
    params : dict name → Symbol, in :data:`PARAM_NAMES` order.
    x, psi, u : Matrix (8,1), (8,1), (2,1) — states x1..x8, costates x9..x16, torques u1, u2.
    energies : dict with ``T_links``, ``T_motors``, ``V_gravity``, ``V_spring`` (in link / motor angles).
    D, C, G, K, J : eq. 2 terms in the paper's state variables (eq. 27): D (2,2), C (2,1), G (2,1).
    f : Matrix (8,1), state space eq. 29, ``x' = f(x, u)``.
    L : running cost eq. 31.  H : Hamiltonian eq. 32.
    costate_rhs : Matrix (8,1), exact ``ψ' = −∂H/∂x`` (eq. 14 applied to eq. 32).
    printed_eq33 : Matrix (8,1), the costate equations as printed in the paper.
    u_star : Matrix (2,1), unconstrained optimal control from ``∂H/∂u = 0`` (eq. 34).
    u_upper, u_lower : dict bound kind ("constant", "speed") → Matrix (2,1) (eqs. 22, 36).
    rigid : dict of the rigid arm's ``x``, ``psi``, ``D``, ``f``, ``L``, ``H``, ``costate_rhs``, ``u_star``
        and ``compact`` (:class:`RigidCompactForm`).
    compact : :class:`CompactForm` of ``f``, ``costate_rhs`` and ``printed_eq33``.
    """

    params: dict
    x: sp.Matrix
    psi: sp.Matrix
    u: sp.Matrix
    energies: dict
    link_equations: sp.Matrix
    motor_equations: sp.Matrix
    D: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    K: sp.Matrix
    J: sp.Matrix
    f: sp.Matrix
    L: sp.Expr
    H: sp.Expr
    costate_rhs: sp.Matrix
    printed_eq33: sp.Matrix
    u_star: sp.Matrix
    u_upper: dict
    u_lower: dict
    rigid: dict = field(default_factory=dict)
    maxload: dict = field(default_factory=dict)
    compact: CompactForm | None = None

    def equations(self, gravity: bool = True, bounds: str = "speed") -> list[tuple[str, str, str]]:
        """The derivation as ``(equation number, title, LaTeX)`` rows for display.

        ``gravity=False`` substitutes ``g = 0`` (motion in the horizontal plane, as in every case
        of the paper); ``bounds`` picks the constant (±τs) or speed–torque (eq. 36) bounds.
        """
        return derivation_steps(self, gravity=gravity, bounds=bounds)


def _lagrange(Lag, coords, t):
    """Euler–Lagrange expressions d/dt ∂L/∂q' − ∂L/∂q for each coordinate (a list)."""
    return [sp.diff(sp.diff(Lag, sp.diff(q, t)), t) - sp.diff(Lag, q) for q in coords]


def _torque_bounds(p, speed1, speed2):
    """Lower and upper torque bounds by kind: ±τs (eq. 22) or the speed–torque line (eqs. 23, 36)
    on the motor speeds ``speed1``, ``speed2``. Returns ``(lower, upper)`` dicts of Matrix (2,1)."""
    lower, upper = {}, {}
    for kind in BOUND_KINDS:
        pairs = [torque_bounds(kind, p[f"tau{i}"], p[f"om{i}"], w) for i, w in ((1, speed1), (2, speed2))]
        lower[kind] = sp.Matrix([lo for lo, _ in pairs])
        upper[kind] = sp.Matrix([hi for _, hi in pairs])
    return lower, upper


def _inertia_constants(p):
    """The paper's constants a1 … a5 of eqs. 27–28 in the parameters (a tuple)."""
    return (p["I1"] + p["m1"] * p["Lc1"] ** 2 + (p["m2"] + p["mp"]) * p["L1"] ** 2,
            p["I2"] + p["m2"] * p["Lc2"] ** 2 + p["mp"] * p["L2"] ** 2,
            p["L1"] * (p["m2"] * p["Lc2"] + p["mp"] * p["L2"]),
            p["m1"] * p["Lc1"] + (p["m2"] + p["mp"]) * p["L1"],
            p["m2"] * p["Lc2"] + p["mp"] * p["L2"])


def _paper_terms(a, g, th1, th3, om1, om3):
    """D, C, G of eqs. 27–28 in the constants ``a`` (a1 … a5), gravity ``g``, the link angles
    θ1, θ3 and the link speeds θ1', θ3'. Returns ``(D, C, G)`` as sympy matrices."""
    c3, s3 = sp.cos(th3), sp.sin(th3)
    D = sp.Matrix([[a[0] + a[1] + 2 * a[2] * c3, a[1] + a[2] * c3], [a[1] + a[2] * c3, a[1]]])
    C = sp.Matrix([-a[2] * s3 * om3 * (2 * om1 + om3), a[2] * s3 * om1 ** 2])
    G = g * sp.Matrix([a[3] * sp.cos(th1) + a[4] * sp.cos(th1 + th3), a[4] * sp.cos(th1 + th3)])
    return D, C, G


def hand_model(p):
    """The paper's printed eqs. 27–28 (D, C, G in x1..x8), typed in by hand, for checking.

    Returns ``(D, C, G)`` as sympy matrices in the symbols ``x1 .. x8`` and the parameters ``p``.
    """
    x = sp.symbols("x1:9", real=True)
    return _paper_terms(_inertia_constants(p), p["g"], x[0] + x[4], x[2] + x[6],
                        x[1] + x[5], x[3] + x[7])


def _flexible(p):
    t = sp.Symbol("t", real=True)
    th1, th2, th3, th4 = (sp.Function(f"theta{i}", real=True)(t) for i in range(1, 5))
    d = lambda q: sp.diff(q, t)  # noqa: E731 - short local alias for time derivative

    # Positions: link 1 centre, link 2 centre, tip (payload). θ3 is link 2 relative to link 1.
    c1 = sp.Matrix([p["Lc1"] * sp.cos(th1), p["Lc1"] * sp.sin(th1)])
    e1 = sp.Matrix([p["L1"] * sp.cos(th1), p["L1"] * sp.sin(th1)])
    c2 = e1 + sp.Matrix([p["Lc2"] * sp.cos(th1 + th3), p["Lc2"] * sp.sin(th1 + th3)])
    tip = e1 + sp.Matrix([p["L2"] * sp.cos(th1 + th3), p["L2"] * sp.sin(th1 + th3)])
    # squared speed of a point, simplified while it is small (sin² + cos² = 1), so that
    # Lagrange's equations below come out in cos θ3, sin θ3 without a costly trigsimp
    v2 = lambda r: sp.trigsimp(sp.expand((d(r).T * d(r))[0]))  # noqa: E731

    T_links = (sp.Rational(1, 2) * p["m1"] * v2(c1) + sp.Rational(1, 2) * p["I1"] * d(th1) ** 2
               + sp.Rational(1, 2) * p["m2"] * v2(c2) + sp.Rational(1, 2) * p["I2"] * (d(th1) + d(th3)) ** 2
               + sp.Rational(1, 2) * p["mp"] * v2(tip))
    T_motors = sp.Rational(1, 2) * (p["J1"] * d(th2) ** 2 + p["J2"] * d(th4) ** 2)
    V_gravity = p["g"] * (p["m1"] * c1[1] + p["m2"] * c2[1] + p["mp"] * tip[1])
    V_spring = sp.Rational(1, 2) * (p["k1"] * (th1 - th2) ** 2 + p["k2"] * (th3 - th4) ** 2)
    Lag = T_links + T_motors - V_gravity - V_spring

    # Lagrange's equations: links carry no external torque, motors carry U (eq. 1).
    link_eqs = sp.Matrix(_lagrange(Lag, [th1, th3], t))
    motor_eqs = sp.Matrix(_lagrange(Lag, [th2, th4], t))

    # Paper's state variables (eq. 26): substitute link = motor + deflection.
    x = sp.Matrix(sp.symbols("x1:9", real=True))
    psi = sp.Matrix(sp.symbols("x9:17", real=True))
    u = sp.Matrix(sp.symbols("u1 u2", real=True))
    q1dd = sp.Matrix(sp.symbols("qdd1 qdd3", real=True))  # link accelerations, placeholders
    to_x = {
        sp.diff(th1, t, 2): q1dd[0], sp.diff(th3, t, 2): q1dd[1],
        d(th1): x[1] + x[5], d(th3): x[3] + x[7], d(th2): x[1], d(th4): x[3],
    }
    to_x2 = {th1: x[0] + x[4], th3: x[2] + x[6], th2: x[0], th4: x[2]}
    link_x = link_eqs.subs(to_x).subs(to_x2)
    D = link_x.jacobian(q1dd).applyfunc(lambda e: sp.collect(sp.expand(e), [p["mp"], p["m2"]]))
    rest = link_x.subs({q1dd[0]: 0, q1dd[1]: 0}).applyfunc(sp.expand)
    K = sp.diag(p["k1"], p["k2"])
    spring = K * sp.Matrix([x[4], x[6]])
    G = (rest.subs({x[1]: 0, x[3]: 0, x[5]: 0, x[7]: 0}) - spring).applyfunc(
        lambda e: sp.collect(sp.expand(e), p["g"]))
    C = (rest - G - spring).applyfunc(lambda e: sp.factor(sp.expand(e)))
    Jm = sp.diag(p["J1"], p["J2"])

    # State space (eq. 29): motor accelerations from the motor equations, link accelerations
    # q1'' = −D⁻¹ (C + G + K [x5, x7]); deflection accelerations are their difference.
    motor_acc = Jm.inv() * (u + spring)
    detD = sp.factor(sp.simplify(D.det()))
    Dinv = sp.Matrix([[D[1, 1], -D[0, 1]], [-D[1, 0], D[0, 0]]]) / detD
    link_acc = -Dinv * (C + G + spring)
    f = sp.Matrix([x[1], motor_acc[0], x[3], motor_acc[1],
                   x[5], link_acc[0] - motor_acc[0], x[7], link_acc[1] - motor_acc[1]])

    w = [p[f"w{i}"] for i in range(1, 9)]
    Lcost = sp.Rational(1, 2) * (p["r1"] * u[0] ** 2 + p["r2"] * u[1] ** 2
                                 + sum(wi * xi ** 2 for wi, xi in zip(w, x)))
    H = Lcost + (psi.T * f)[0]
    costate_rhs = sp.Matrix([-sp.diff(H, xi) for xi in x])
    dHdu = sp.Matrix([sp.diff(H, ui) for ui in u])
    sol = sp.solve(list(dHdu), list(u), dict=True)[0]
    u_star = sp.Matrix([sp.simplify(sol[u[0]]), sp.simplify(sol[u[1]])])

    # Saturation (eqs. 22, 23, 36): the speed–torque line acts on the MOTOR speed x2, x4
    # (eq. 36 prints the deflection rates x6, x8 — a misprint).
    u_lower, u_upper = _torque_bounds(p, x[1], x[3])

    # The costate equations as printed (eq. 33), with P = 1/det D and d_ij in x.
    P = 1 / detD
    d11, d12, d22 = D[0, 0], D[0, 1], D[1, 1]
    X = list(x) + list(psi)  # X[i] is the paper's x_{i+1}
    printed = printed_eq33(p, X, P * (X[13] * d22 - X[15] * d12), P * (X[15] * d11 - X[13] * d12))
    energies = {"T_links": T_links, "T_motors": T_motors, "V_gravity": V_gravity, "V_spring": V_spring,
                "Lagrangian": Lag, "coordinates": (th1, th2, th3, th4), "t": t}
    return dict(params=p, x=x, psi=psi, u=u, energies=energies, link_equations=link_eqs,
                motor_equations=motor_eqs, D=D, C=C, G=G, K=K, J=Jm, f=f, L=Lcost, H=H,
                costate_rhs=costate_rhs, printed_eq33=printed, u_star=u_star,
                u_upper=u_upper, u_lower=u_lower)


def printed_eq33(p, X, mu1, mu2):
    """The costate equations exactly as the paper prints them (eq. 33) — the one typed copy.

    ``X[i]`` is the paper's ``x_{i+1}`` (states then costates); ``mu1``, ``mu2`` are its link-row
    terms ``P (d22 x14 − d12 x16)`` and ``P (d11 x16 − d12 x14)`` with ``P = 1/det D``, passed in so
    that the same lines serve in the expanded form (:class:`Derivation`) and in named quantities
    (:class:`CompactForm`).  Its defects are kept on purpose, for the comparison: no dependence of D
    and C on ``x3 + x7`` or of C on the velocities, and ``J_r1`` in the x15 line where ``J_r2`` belongs.
    """
    w = [p[f"w{i}"] for i in range(1, 9)]
    return sp.Matrix([
        -w[0] * X[0],
        -w[1] * X[1] - X[8],
        -w[2] * X[2],
        -w[3] * X[3] - X[10],
        -w[4] * X[4] + p["k1"] * mu1 - p["k1"] * (X[9] - X[13]) / p["J1"],
        -w[5] * X[5] - X[12],
        -w[6] * X[6] + p["k2"] * mu2 - p["k2"] * (X[11] - X[15]) / p["J1"],
        -w[7] * X[7] - X[14],
    ])


def _rigid(p, D, C, G):
    """Rigid arm: q1 = q2, motor inertia added to the links: (D + J) q'' + C + G = U."""
    y = sp.Matrix(sp.symbols("y1:5", real=True))          # θ1, θ1', θ3, θ3'
    lam = sp.Matrix(sp.symbols("y5:9", real=True))        # costates
    u = sp.Matrix(sp.symbols("u1 u2", real=True))
    x = sp.symbols("x1:9", real=True)
    to_rigid = {x[0]: y[0], x[1]: y[1], x[2]: y[2], x[3]: y[3], x[4]: 0, x[5]: 0, x[6]: 0, x[7]: 0}
    M = (D + sp.diag(p["J1"], p["J2"])).subs(to_rigid)
    Cr, Gr = C.subs(to_rigid), G.subs(to_rigid)
    detM = sp.factor(sp.simplify(M.det()))
    Minv = sp.Matrix([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]]) / detM
    acc = Minv * (u - Cr - Gr)
    f = sp.Matrix([y[1], acc[0], y[3], acc[1]])
    w = [p[f"w{i}"] for i in (1, 2, 3, 4)]
    Lcost = sp.Rational(1, 2) * (p["r1"] * u[0] ** 2 + p["r2"] * u[1] ** 2
                                 + sum(wi * yi ** 2 for wi, yi in zip(w, y)))
    H = Lcost + (lam.T * f)[0]
    costate_rhs = sp.Matrix([-sp.diff(H, yi) for yi in y])
    # ∂H/∂u = R u + M⁻ᵀ [λ2, λ4] = 0  (M symmetric)
    u_star = -sp.diag(1 / p["r1"], 1 / p["r2"]) * Minv * sp.Matrix([lam[1], lam[3]])
    u_lower, u_upper = _torque_bounds(p, y[1], y[3])
    return dict(x=y, psi=lam, u=u, D=M, C=Cr, G=Gr, f=f, L=Lcost, H=H, costate_rhs=costate_rhs,
                u_star=u_star, u_upper=u_upper, u_lower=u_lower)


@lru_cache(maxsize=1)
def derive() -> Derivation:
    """Derive the model once per process (cached); see the module docstring for the steps."""
    p = _symbols()
    flex = _flexible(p)
    der = Derivation(**flex)
    der.rigid = _rigid(p, der.D, der.C, der.G)
    der.maxload = {
        "flexible": maximum_payload_problem(p, der.x, der.psi, der.u, der.f, (1, 3)),
        "rigid": maximum_payload_problem(p, der.rigid["x"], der.rigid["psi"], der.rigid["u"], der.rigid["f"], (1, 3)),
    }
    der.compact = compact_form(der)
    der.rigid["compact"] = rigid_compact_form(der)
    return der


def maximum_payload_problem(p, x, psi, u, f, speed_rows):
    """Necessary conditions of the regularised maximum-payload problem (robust mode).

    Problem: minimise ``J_ε = −mp + ε ∫ L̃ dt`` over torque histories within the bounds, with the
    payload ``mp`` an unknown constant. The bounds are built in by writing each torque as
    ``u_i = c_i(x) + τ_i s_i`` with ``|s_i| < 1`` (``c_i = 0`` for constant bounds,
    ``c_i = −(τ_i/ω_i)·(motor speed)`` for the speed–torque line of eq. 36), and
    ``L̃ = Σ_i r_i τ_i² φ(s_i) + ½ Σ_j w_j x_j²`` is the paper's running cost (eq. 31) with its
    quadratic effort ``½ r u²`` replaced by the entropy barrier ``φ(s) = ½[(1+s)ln(1+s) + (1−s)ln(1−s)]``
    (``r τ² φ(s) ≈ ½ r u²`` for small torques, infinite at the bounds).

    Pontryagin: ``H = ε L̃ + ψᵀ f``; ``∂H/∂s = 0`` gives the smooth law ``s_i = −tanh(σ_i / (ε r_i τ_i))``
    with the switching function ``σ_i = ψᵀ ∂f/∂u_i``; ``ψ' = −∂H/∂x`` at fixed ``s``; the payload's
    condition ``∂J/∂mp = 0`` is ``∫ ψᵀ ∂f/∂mp dt = 1``, carried by the extra state
    ``z' = ψᵀ ∂f/∂mp``, ``z(0) = 0``, ``z(tf) = 1``. As ``ε → 0`` the payload rises to the largest one
    for which an admissible torque history exists (the feasibility limit) and ``s`` tends to the
    bang–bang law; every solution with ``ε > 0`` is strictly admissible, so its payload is a proven
    lower bound of the maximum.

    Returns a dict per bound kind ("constant", "speed") of: ``Y`` (state, costate, z symbols),
    ``F`` (right-hand side), ``dF_dp`` (derivative by ``mp``), ``s`` and ``u`` (torque law), plus
    ``eps`` (the ε symbol) and ``mp``.
    """
    n = len(x)
    eps = sp.Symbol("eps", positive=True)
    z = sp.Symbol("z", real=True)
    s = sp.Matrix(sp.symbols("s1 s2", real=True))
    tau = sp.Matrix([p["tau1"], p["tau2"]])
    r = [p["r1"], p["r2"]]
    w = [p[f"w{i}"] for i in range(1, n + 1)]
    sigma = (psi.T * f.jacobian(u)).T  # switching functions ψᵀ ∂f/∂u (f is affine in u)
    s_law = sp.Matrix([-sp.tanh(sigma[i] / (eps * r[i] * tau[i])) for i in range(2)])
    out = {"eps": eps, "mp": p["mp"], "z": z}
    for kind in ("constant", "speed"):
        c = sp.Matrix([band_centre(kind, tau[i], p[f"om{i + 1}"], x[speed_rows[i]]) for i in range(2)])
        u_of = c + sp.Matrix([tau[0] * s[0], tau[1] * s[1]])
        fs = f.subs({u[0]: u_of[0], u[1]: u_of[1]})
        # H without the barrier: the barrier depends on s only, so it drops out of ∂H/∂x
        Hs = eps * sp.Rational(1, 2) * sum(wi * xi ** 2 for wi, xi in zip(w, x)) + (psi.T * fs)[0]
        costate = sp.Matrix([-sp.diff(Hs, xi) for xi in x])
        zdot = (psi.T * fs.diff(p["mp"]))[0]
        law = {s[0]: s_law[0], s[1]: s_law[1]}
        F = sp.Matrix(list(fs) + list(costate) + [zdot]).subs(law)
        out[kind] = {"Y": list(x) + list(psi) + [z], "F": F, "dF_dp": F.diff(p["mp"]),
                     "s": s_law, "u": u_of.subs(law), "sigma": sigma, "c": c}
    return out


# ------------------------------------------------------------------ compact form
@dataclass(frozen=True)
class Named:
    """A named intermediate quantity of the compact form: ``symbol = definition``.

    ``definition`` is in the states, costates, parameters and the quantities named *before*
    this one; ``meaning`` says in words what it is; ``group`` is ``"state"`` (used by the state
    space) or ``"costate"`` (used only by the costate equations).
    """

    symbol: sp.Symbol
    definition: sp.Expr
    meaning: str
    group: str = "state"


class _NamedForm:
    """Expressions written in named quantities (``definitions``, a tuple of :class:`Named`)."""

    definitions: tuple

    def expand(self, expr):
        """``expr`` (expression or Matrix) with every named quantity replaced by its definition."""
        for named in reversed(self.definitions):
            expr = expr.xreplace({named.symbol: named.definition})
        return expr

    def used(self, exprs, sub=None) -> tuple:
        """The definitions the sympy expressions ``exprs`` need (directly or through other
        names), in order; ``sub`` (e.g. ``{g: 0}``) is applied to the definitions first."""
        sub = sub or {}
        need = set().union(*(e.free_symbols for e in exprs))
        keep = []
        for named in reversed(self.definitions):
            if named.symbol in need:
                keep.append(named)
                need |= named.definition.subs(sub).free_symbols
        return tuple(reversed(keep))


@dataclass
class CompactForm(_NamedForm):
    """The state space (eq. 29) and the exact costate equations in named quantities.

    Attributes
    ----------
    definitions : tuple of :class:`Named`, in the order a reader needs them: the inertia
        constants a1 … a5 (eqs. 27–28), the link angles θ1 = x1 + x5, θ3 = x3 + x7 and speeds,
        the entries d11, d12, d22 of D, Δ = det D and P = 1/Δ, the link torques
        h = C + G + K (q1 − q2), the link accelerations θ1'', θ3'' = −D⁻¹ h, and (costates only)
        μ = D⁻¹ [x14, x16].
    f : Matrix (8,1), ``x' = f`` in the named quantities.
    costate_rhs : Matrix (8,1), the exact ``−∂H/∂x`` in them.  With ``r = D θ'' + C + G`` at
        fixed θ'', each line is ``−w_j x_j`` − (costates of the kinematic rows) − (motor
        spring) + ``μᵀ ∂r/∂x_j`` (+ ``k μ`` for the deflections), because
        ``∂θ''/∂x_j = −D⁻¹ ∂r/∂x_j`` and D is symmetric.
    printed_eq33 : Matrix (8,1), the paper's printed eq. 33 in its own notation (P, d_ij).
    omitted : Matrix (8,1), exact − printed in the named quantities: the terms eq. 33 leaves
        out (and, in the x15 line, its J1 for J2).

    :meth:`expand` substitutes the definitions back; the tests check that this gives
    :attr:`Derivation.f`, :attr:`Derivation.costate_rhs` and :attr:`Derivation.printed_eq33`
    exactly.
    """

    definitions: tuple
    f: sp.Matrix
    costate_rhs: sp.Matrix
    printed_eq33: sp.Matrix
    omitted: sp.Matrix


@dataclass
class RigidCompactForm(_NamedForm):
    """The rigid arm's state equations and optimal control in named quantities.

    Attributes
    ----------
    definitions : tuple of :class:`Named`: the inertia constants a1 … a5 (as for the flexible
        arm), the entries m11, m12, m22 of M = D + J (the motor inertias added to the links),
        Δ = det M, the velocity and gravity torques h = C + G, and (control only)
        ν = M⁻¹ [y6, y8].
    M : Matrix (2,2) of the names m11, m12, m22.
    f : Matrix (4,1), ``y' = f`` with y = (θ1, θ1', θ3, θ3'): θ'' = M⁻¹ (U − h).
    u_star : Matrix (2,1), the unconstrained optimal control ``u = −R⁻¹ ν`` (∂H/∂u = 0).

    :meth:`expand` gives ``Derivation.rigid["D"]``, ``["f"]`` and ``["u_star"]`` exactly (tested).
    """

    definitions: tuple
    M: sp.Matrix
    f: sp.Matrix
    u_star: sp.Matrix


def compact_form(der: Derivation) -> CompactForm:
    """The compact form of ``der`` (see :class:`CompactForm`); symbolic only, takes milliseconds."""
    p, x, u = der.params, der.x, der.u
    X = list(der.x) + list(der.psi)  # X[i] is the paper's x_{i+1}
    a = sp.symbols("a_1:6", real=True)
    th1, th3, om1, om3 = sp.symbols("theta_1 theta_3 thetadot_1 thetadot_3", real=True)
    d11, d12, d22, det, P = sp.symbols("d_11 d_12 d_22 Delta P", real=True)
    h1, h2, acc1, acc3, mu1, mu2 = sp.symbols("h_1 h_2 thetaddot_1 thetaddot_3 mu_1 mu_2",
                                              real=True)
    D, C, G = _paper_terms(a, p["g"], th1, th3, om1, om3)
    spring = (p["k1"] * x[4], p["k2"] * x[6])
    words = {
        "a": "Inertia constants of the links and the payload (eqs. 27–28)",
        "angle": "Link angles, motor angle + deflection (θ3 relative to link 1)",
        "speed": "Link speeds",
        "d": "Entries of the inertia matrix D (eq. 27)",
        "det": "Determinant of D and the paper's P",
        "h": "Link torques other than inertia, h = C + G + K (q1 − q2)",
        "acc": "Link accelerations, from D q1'' + h = 0 (eq. 2)",
        "mu": "The link-row costates x14, x16 through the inverse of D",
    }
    definitions = (
        *(Named(ai, ei, words["a"]) for ai, ei in zip(a, _inertia_constants(p))),
        Named(th1, x[0] + x[4], words["angle"]),
        Named(th3, x[2] + x[6], words["angle"]),
        Named(om1, x[1] + x[5], words["speed"]),
        Named(om3, x[3] + x[7], words["speed"]),
        Named(d11, D[0, 0], words["d"]),
        Named(d12, D[0, 1], words["d"]),
        Named(d22, D[1, 1], words["d"]),
        Named(det, d11 * d22 - d12 ** 2, words["det"]),
        Named(P, 1 / det, words["det"]),
        Named(h1, C[0] + G[0] + spring[0], words["h"]),
        Named(h2, C[1] + G[1] + spring[1], words["h"]),
        Named(acc1, -P * (d22 * h1 - d12 * h2), words["acc"]),
        Named(acc3, P * (d12 * h1 - d11 * h2), words["acc"]),
        Named(mu1, P * (d22 * X[13] - d12 * X[15]), words["mu"], "costate"),
        Named(mu2, P * (d11 * X[15] - d12 * X[13]), words["mu"], "costate"),
    )
    motor = ((u[0] + spring[0]) / p["J1"], (u[1] + spring[1]) / p["J2"])
    f = sp.Matrix([x[1], motor[0], x[3], motor[1], x[5], acc1 - motor[0], x[7], acc3 - motor[1]])

    # r = D θ'' + C + G at fixed θ'' (the spring enters separately, as k μ)
    r = D * sp.Matrix([acc1, acc3]) + C + G
    coupling = {v: mu1 * sp.factor(r[0].diff(v)) + mu2 * sp.factor(r[1].diff(v))
                for v in (th1, th3, om1, om3)}
    via = (th1, om1, th3, om3, th1, om1, th3, om3)  # x_j enters D, C, G through this quantity
    w = [p[f"w{i}"] for i in range(1, 9)]
    kinematic = {1: -X[8], 3: -X[10], 5: -X[12], 7: -X[14]}  # from x1' = x2, x3' = x4, …
    motor_spring = {4: -p["k1"] * (X[9] - X[13]) / p["J1"], 6: -p["k2"] * (X[11] - X[15]) / p["J2"]}
    link_spring = {4: p["k1"] * mu1, 6: p["k2"] * mu2}
    exact = sp.Matrix([-w[j] * x[j] + kinematic.get(j, 0) + motor_spring.get(j, 0)
                       + link_spring.get(j, 0) + coupling[via[j]] for j in range(8)])
    # the printed eq. 33, with μ for its P (d22 x14 − d12 x16)
    printed_mu = printed_eq33(p, X, mu1, mu2)
    printed = printed_mu.xreplace({mu1: P * (X[13] * d22 - X[15] * d12),
                                   mu2: P * (X[15] * d11 - X[13] * d12)})
    return CompactForm(definitions=definitions, f=f, costate_rhs=exact, printed_eq33=printed,
                       omitted=exact - printed_mu)


def rigid_compact_form(der: Derivation) -> RigidCompactForm:
    """The compact form of the rigid arm (see :class:`RigidCompactForm`); symbolic only."""
    p, r = der.params, der.rigid
    y, lam, u = r["x"], r["psi"], r["u"]
    a = sp.symbols("a_1:6", real=True)
    m11, m12, m22, det = sp.symbols("m_11 m_12 m_22 Delta", real=True)
    h1, h2, nu1, nu2 = sp.symbols("h_1 h_2 nu_1 nu_2", real=True)
    D, C, G = _paper_terms(a, p["g"], y[0], y[2], y[1], y[3])
    words = {
        "a": "Inertia constants of the links and the payload (eqs. 27–28)",
        "m": "Entries of M = D + J (the motor inertias add to the links)",
        "det": "Determinant of M",
        "h": "Velocity and gravity torques, h = C + G",
        "nu": "The speed costates y6, y8 through the inverse of M",
    }
    definitions = (
        *(Named(ai, ei, words["a"]) for ai, ei in zip(a, _inertia_constants(p))),
        Named(m11, D[0, 0] + p["J1"], words["m"]),
        Named(m12, D[0, 1], words["m"]),
        Named(m22, D[1, 1] + p["J2"], words["m"]),
        Named(det, m11 * m22 - m12 ** 2, words["det"]),
        Named(h1, C[0] + G[0], words["h"]),
        Named(h2, C[1] + G[1], words["h"]),
        Named(nu1, (m22 * lam[1] - m12 * lam[3]) / det, words["nu"], "costate"),
        Named(nu2, (m11 * lam[3] - m12 * lam[1]) / det, words["nu"], "costate"),
    )
    e1, e2 = u[0] - h1, u[1] - h2
    f = sp.Matrix([y[1], (m22 * e1 - m12 * e2) / det, y[3], (m11 * e2 - m12 * e1) / det])
    u_star = sp.Matrix([-nu1 / p["r1"], -nu2 / p["r2"]])
    return RigidCompactForm(definitions=definitions, M=sp.Matrix([[m11, m12], [m12, m22]]),
                            f=f, u_star=u_star)


@lru_cache(maxsize=2)
def costate_differences(gravity: bool) -> dict[int, bool]:
    """Costate number 9..16 -> whether the exact ``−∂H/∂x`` differs from the printed eq. 33.

    A line differs if ``simplify(exact − printed) != 0`` (with ``g = 0`` unless ``gravity``).
    A nonzero value of the difference at a point with rational coordinates (evaluated to 30
    digits) already proves that; only the lines that vanish at three such points go through
    ``sympy.simplify``.  Cached per process (seconds on first use).
    """
    import random

    der = derive()
    g = der.params["g"]
    out: dict[int, bool] = {}
    for i in range(8):
        diff = der.costate_rhs[i] - der.printed_eq33[i]
        if not gravity:
            diff = diff.subs(g, 0)
        symbols = sorted(diff.free_symbols, key=str)
        rng = random.Random(1000 + i)
        witness = False
        for _ in range(3):
            point = {s: sp.Rational(rng.randint(1, 97), rng.randint(7, 23)) for s in symbols}
            value = sp.N(diff.subs(point), 30)
            if value.is_number and abs(value) > sp.Float("1e-20"):
                witness = True
                break
        out[9 + i] = witness or sp.simplify(diff) != 0
    return out


def tex_rows(rows):
    """Derivation rows for :func:`flexjoint.files.export.derivation_tex`: a row kind ``"<eq>-<form>"``
    (the named quantities, the expanded forms: "29-named", "rigid-expanded", …) goes into the
    section of its equation ``<eq>``; the costate kinds all start with "33" and stay as they are
    (the costate section takes them all)."""
    return [(eq if eq.startswith("33") else eq.split("-")[0], title, latex) for eq, title, latex in rows]


def _named_rows(named, kind, lx):
    """Rows of named quantities, one per group of consecutive ones with the same meaning:
    title ``"meaning: symbols"``, LaTeX ``"a_1 = …,\\quad a_2 = …"``."""
    groups = []
    for item in named:
        if groups and groups[-1][0] == item.meaning:
            groups[-1][1].append(item)
        else:
            groups.append((item.meaning, [item]))
    return [(kind, meaning + ": " + ", ".join(sp.latex(n.symbol) for n in items),
             r",\quad ".join(sp.latex(n.symbol) + " = " + lx(n.definition) for n in items))
            for meaning, items in groups]


def derivation_steps(der: Derivation, gravity: bool = True, bounds: str = "speed"):
    """Rows ``(eq, title, latex)`` of the derivation, in the paper's order (see :meth:`Derivation.equations`)."""
    sub = {} if gravity else {der.params["g"]: 0}
    lx = lambda e: sp.latex(e.subs(sub) if hasattr(e, "subs") else e)  # noqa: E731
    rows = []
    e = der.energies
    rows.append(("energies", "Kinetic energy of the links and payload", r"T_\ell = " + lx(sp.simplify(e["T_links"]))))
    rows.append(("energies", "Kinetic energy of the motor rotors", r"T_m = " + lx(e["T_motors"])))
    rows.append(("energies", "Potential energy: gravity", r"V_g = " + lx(e["V_gravity"])))
    rows.append(("energies", "Potential energy: joint springs", r"V_k = " + lx(e["V_spring"])))
    rows.append(("2", "Link equations (Lagrange): D(q_1)\\ddot q_1 + C + G + K(q_1 - q_2) = 0", r"D = " + lx(der.D)))
    rows.append(("2", "Velocity terms", r"C = " + lx(der.C)))
    rows.append(("2", "Gravity terms", r"G = " + lx(der.G)))
    rows.append(("2", "Motor equations: J\\ddot q_2 + K(q_2 - q_1) = U", r"K = " + lx(der.K) + r",\quad J = " + lx(der.J)))
    rows.append(("26", "State variables", r"x_1=\theta_2,\ x_2=\dot\theta_2,\ x_3=\theta_4,\ x_4=\dot\theta_4,\ "
                 r"x_5=\theta_1-\theta_2,\ x_6=\dot x_5,\ x_7=\theta_3-\theta_4,\ x_8=\dot x_7"))
    cf = der.compact
    f_c, exact_c, printed_c, omitted_c = (m.subs(sub) for m in
                                          (cf.f, cf.costate_rhs, cf.printed_eq33, cf.omitted))
    state_named = [n for n in cf.used(list(f_c), sub) if n.group == "state"]
    rows += _named_rows(state_named, "29-named", lx)
    for i in range(8):
        rows.append(("29", f"State equation for x{i + 1}", rf"\dot x_{{{i + 1}}} = " + lx(f_c[i])))
    for i in range(8):
        rows.append(("29-expanded", f"State equation for x{i + 1}, expanded",
                     rf"\dot x_{{{i + 1}}} = " + lx(der.f[i])))
    rows.append(("31", "Running cost", r"L = " + lx(der.L)))
    rows.append(("32", "Hamiltonian", r"H = L + \sum_{i=1}^{8} x_{i+8}\,\dot x_i"))
    shown = {n.symbol for n in state_named}
    costate_named = [n for n in cf.used(list(exact_c) + list(printed_c), sub) if n.symbol not in shown]
    rows += _named_rows(costate_named, "33-named", lx)
    for i in range(8):
        rows.append(("33-exact", f"Costate x{i + 9} = −∂H/∂x{i + 1} (exact)",
                     rf"\dot x_{{{i + 9}}} = " + lx(exact_c[i])))
        rows.append(("33-printed", f"Costate x{i + 9} as printed in eq. 33",
                     rf"\dot x_{{{i + 9}}} = " + lx(printed_c[i])))
        rows.append(("33-omitted", f"Costate x{i + 9}: exact minus printed",
                     rf"{{\dot x_{{{i + 9}}}^{{\mathrm{{exact}}}} - \dot x_{{{i + 9}}}^{{\mathrm{{eq.\,33}}}}}} = "
                     + lx(omitted_c[i])))
        rows.append(("33-expanded", f"Costate x{i + 9} = −∂H/∂x{i + 1} (exact), expanded",
                     rf"\dot x_{{{i + 9}}} = " + lx(der.costate_rhs[i])))
    rows.append(("34", "Optimal control, ∂H/∂u = 0", r"u_1 = " + lx(der.u_star[0]) + r",\quad u_2 = " + lx(der.u_star[1])))
    up, lo = der.u_upper[bounds], der.u_lower[bounds]
    rows.append(("36" if bounds == "speed" else "22", "Torque bounds (motor speeds x2, x4)",
                 r"U^+ = " + lx(up) + r",\quad U^- = " + lx(lo)))
    rows.append(("35", "Saturated control law",
                 r"U_i = \min\left(U_i^+, \max\left(U_i^-, u_i\right)\right)"))
    r, rc = der.rigid, der.rigid["compact"]
    f_r, u_r, M_r = (m.subs(sub) for m in (rc.f, rc.u_star, rc.M))
    rows.append(("rigid", "Rigid arm (k → ∞): (D + J)\\ddot q + C + G = U",
                 r"M = " + lx(M_r)))
    rows += _named_rows(rc.used(list(M_r) + list(f_r) + list(u_r), sub), "rigid-named", lx)
    for i in range(4):
        rows.append(("rigid", f"Rigid state equation y{i + 1}", rf"\dot y_{{{i + 1}}} = " + lx(f_r[i])))
    rows.append(("rigid", "Rigid optimal control, ∂H/∂u = 0",
                 r"u_1 = " + lx(u_r[0]) + r",\quad u_2 = " + lx(u_r[1])))
    rows.append(("rigid-expanded", "Rigid arm: M = D + J, expanded", r"M = " + lx(r["D"])))
    for i in range(4):
        rows.append(("rigid-expanded", f"Rigid state equation y{i + 1}, expanded",
                     rf"\dot y_{{{i + 1}}} = " + lx(r["f"][i])))
    rows.append(("rigid-expanded", "Rigid optimal control, expanded", r"u = " + lx(r["u_star"])))
    return rows
