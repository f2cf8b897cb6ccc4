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
from flexjoint.model.layout import layout

#: Up to this many joints the inverse of the inertia matrix is also written out (expanded forms).
EXPANDED_MAX_JOINTS = 2

__all__ = ["PARAM_NAMES", "Derivation", "Named", "CompactForm", "RigidCompactForm", "derive",
           "hand_model", "compact_form", "rigid_compact_form", "costate_differences", "printed_eq33",
           "derivation_steps", "tex_rows"]

def param_names(n: int = 2) -> tuple[str, ...]:
    """Order of the flat parameter vector every generated kernel of an ``n``-joint arm takes (see
    :func:`flexjoint.model.kernels.param_vector`): per-joint groups L, m, I, Lc, J, k, then mp, g,
    r1..rn, w1..w4n, tau1..taun, om1..omn."""
    per = lambda base: tuple(f"{base}{i}" for i in range(1, n + 1))  # noqa: E731
    return (*per("L"), *per("m"), *per("I"), *per("Lc"), *per("J"), *per("k"), "mp", "g", *per("r"),
            *(f"w{i}" for i in range(1, 4 * n + 1)), *per("tau"), *per("om"))


#: The parameter order of the paper's two-link arm.
PARAM_NAMES = param_names(2)


def _symbols(n: int = 2):
    names = param_names(n)
    p = {name: sp.Symbol(name, real=True) for name in names}
    for base in ("L", "m", "J", "k", "r", "tau", "om"):
        for i in range(1, n + 1):
            p[f"{base}{i}"] = sp.Symbol(f"{base}{i}", positive=True)
    for name in (*(f"{b}{i}" for b in ("I", "Lc") for i in range(1, n + 1)), "mp", "g",
                 *(f"w{i}" for i in range(1, 4 * n + 1))):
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
    compact : :class:`CompactForm` of ``f``, ``costate_rhs`` and ``printed_eq33`` (n = 2 only).
    n : number of joints; every per-joint list above has n entries, the state lists 4n
        (:mod:`flexjoint.model.layout`).  For n > 2 the expanded forms ``f``, ``H``, ``costate_rhs``
        are None (the inverse of D is not written out) and ``u_star`` is the named one.
    named : the named form of :func:`_named_model` (``M⁻¹`` kept as named quantities), any n.
    named_maxload : :func:`named_maximum_payload_problem` of the flexible and the rigid arm.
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
    n: int = 2
    named: dict = field(default_factory=dict)
    named_maxload: dict = field(default_factory=dict)

    def equations(self, gravity: bool = True, bounds: str = "speed") -> list[tuple[str, str, str]]:
        """The derivation as ``(equation number, title, LaTeX)`` rows for display.

        ``gravity=False`` substitutes ``g = 0`` (motion in the horizontal plane, as in every case
        of the paper); ``bounds`` picks the constant (±τs) or speed–torque (eq. 36) bounds.
        """
        return derivation_steps(self, gravity=gravity, bounds=bounds)


def _lagrange(Lag, coords, t):
    """Euler–Lagrange expressions d/dt ∂L/∂q' − ∂L/∂q for each coordinate (a list)."""
    return [sp.diff(sp.diff(Lag, sp.diff(q, t)), t) - sp.diff(Lag, q) for q in coords]


def _torque_bounds(p, *speeds):
    """Lower and upper torque bounds by kind: ±τs (eq. 22) or the speed–torque line (eqs. 23, 36)
    on the motor speeds ``speeds`` (one per joint). Returns ``(lower, upper)`` dicts of Matrix (n,1)."""
    lower, upper = {}, {}
    for kind in BOUND_KINDS:
        pairs = [torque_bounds(kind, p[f"tau{i}"], p[f"om{i}"], w) for i, w in enumerate(speeds, start=1)]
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


def _flexible(p, n=2):
    lay = layout(n)
    MA, MS, DE, DR = lay.motor_angle, lay.motor_speed, lay.deflection, lay.deflection_rate
    t = sp.Symbol("t", real=True)
    # the paper's numbering: link i is θ_{2i-1}, motor i is θ_{2i} (θ1, θ3 links; θ2, θ4 motors)
    links = [sp.Function(f"theta{2 * i + 1}", real=True)(t) for i in range(n)]
    motors = [sp.Function(f"theta{2 * i + 2}", real=True)(t) for i in range(n)]
    d = lambda q: sp.diff(q, t)  # noqa: E731 - short local alias for time derivative
    P = lambda base, i: p[f"{base}{i + 1}"]  # noqa: E731

    # Positions: centre of link i, joint i+1 (the end of link i), tip (payload = end of link n).
    # Each joint angle is relative to the link before, as the paper's θ3.
    # squared speed of a point, simplified while it is small (sin² + cos² = 1), so that
    # Lagrange's equations below come out in cos θ, sin θ without a costly trigsimp
    end = sp.zeros(2, 1)
    phi, phis = 0, []
    centres = []
    for i in range(n):
        phi = phi + links[i]
        phis.append(phi)
        centres.append(end + sp.Matrix([P("Lc", i) * sp.cos(phi), P("Lc", i) * sp.sin(phi)]))
        end = end + sp.Matrix([P("L", i) * sp.cos(phi), P("L", i) * sp.sin(phi)])
    tip = end
    if n <= EXPANDED_MAX_JOINTS:
        v2 = lambda r, _last: sp.trigsimp(sp.expand((d(r).T * d(r))[0]))  # noqa: E731
    else:
        # beyond two links trigsimp takes minutes: write |v|² of the point at length ℓ on link i
        # directly, Σ_jk ℓ_j ℓ_k φ_j' φ_k' cos(φ_j − φ_k) over the links j, k ≤ i
        def v2(_r, last):
            i, ell = last
            lengths = [P("L", j) for j in range(i)] + [ell]
            rates = [d(phis[j]) for j in range(i + 1)]
            return sum(lengths[j] * lengths[k] * rates[j] * rates[k] * (1 if j == k else sp.cos(phis[j] - phis[k]))
                       for j in range(i + 1) for k in range(i + 1))
    T_links = 0
    for i in range(n):
        T_links += (sp.Rational(1, 2) * P("m", i) * v2(centres[i], (i, P("Lc", i)))
                    + sp.Rational(1, 2) * P("I", i) * sum(d(q) for q in links[: i + 1]) ** 2)
    T_links += sp.Rational(1, 2) * p["mp"] * v2(tip, (n - 1, P("L", n - 1)))
    T_motors = sp.Rational(1, 2) * sum(P("J", i) * d(motors[i]) ** 2 for i in range(n))
    V_gravity = p["g"] * (sum(P("m", i) * centres[i][1] for i in range(n)) + p["mp"] * tip[1])
    V_spring = sp.Rational(1, 2) * sum(P("k", i) * (links[i] - motors[i]) ** 2 for i in range(n))
    Lag = T_links + T_motors - V_gravity - V_spring

    # Lagrange's equations: links carry no external torque, motors carry U (eq. 1).
    link_eqs = sp.Matrix(_lagrange(Lag, links, t))
    motor_eqs = sp.Matrix(_lagrange(Lag, motors, t))

    # Paper's state variables (eq. 26), generalised (flexjoint.model.layout): link = motor + deflection.
    x = sp.Matrix(sp.symbols(f"x1:{4 * n + 1}", real=True))
    psi = sp.Matrix(sp.symbols(f"x{4 * n + 1}:{8 * n + 1}", real=True))
    u = sp.Matrix(sp.symbols(f"u1:{n + 1}", real=True))
    q1dd = sp.Matrix(sp.symbols(" ".join(f"qdd{2 * i + 1}" for i in range(n)) + ("," if n == 1 else ""),
                                real=True))  # link accelerations, placeholders
    to_x, to_x2 = {}, {}
    for i in range(n):
        to_x[sp.diff(links[i], t, 2)] = q1dd[i]
        to_x[d(links[i])] = x[MS[i]] + x[DR[i]]
        to_x[d(motors[i])] = x[MS[i]]
        to_x2[links[i]] = x[MA[i]] + x[DE[i]]
        to_x2[motors[i]] = x[MA[i]]
    link_x = link_eqs.subs(to_x).subs(to_x2)
    D = link_x.jacobian(q1dd).applyfunc(
        lambda e: sp.collect(sp.expand(e), [p["mp"]] + [P("m", i) for i in range(1, n)]))
    rest = link_x.subs({q: 0 for q in q1dd}).applyfunc(sp.expand)
    K = sp.diag(*[P("k", i) for i in range(n)])
    spring = K * sp.Matrix([x[j] for j in DE])
    G = (rest.subs({x[j]: 0 for j in MS + DR}) - spring).applyfunc(
        lambda e: sp.collect(sp.expand(e), p["g"]))
    C = (rest - G - spring).applyfunc(
        (lambda e: sp.factor(sp.expand(e))) if n <= EXPANDED_MAX_JOINTS else sp.expand)
    Jm = sp.diag(*[P("J", i) for i in range(n)])
    motor_acc = Jm.inv() * (u + spring)
    w = [p[f"w{i}"] for i in range(1, 4 * n + 1)]
    Lcost = sp.Rational(1, 2) * (sum(P("r", i) * u[i] ** 2 for i in range(n))
                                 + sum(wi * xi ** 2 for wi, xi in zip(w, x)))
    # Saturation (eqs. 22, 23, 36): the speed–torque line acts on the MOTOR speeds x2, x4, …
    # (eq. 36 prints the deflection rates x6, x8 — a misprint).
    u_lower, u_upper = _torque_bounds(p, *[x[j] for j in MS])
    energies = {"T_links": T_links, "T_motors": T_motors, "V_gravity": V_gravity, "V_spring": V_spring,
                "Lagrangian": Lag, "coordinates": tuple(q for pair in zip(links, motors) for q in pair), "t": t}
    out = dict(n=n, params=p, x=x, psi=psi, u=u, energies=energies, link_equations=link_eqs,
               motor_equations=motor_eqs, D=D, C=C, G=G, K=K, J=Jm, L=Lcost, u_upper=u_upper, u_lower=u_lower,
               named=_named_flexible(p, lay, x, psi, u, D, C + G + spring, motor_acc, Lcost))
    if n > EXPANDED_MAX_JOINTS:
        # beyond two joints the inverse of D is kept as named quantities (see _named_flexible)
        return {**out, "f": None, "H": None, "costate_rhs": None, "printed_eq33": None,
                "u_star": out["named"]["u_star"]}

    # State space (eq. 29): motor accelerations from the motor equations, link accelerations
    # q1'' = −D⁻¹ (C + G + K δ); deflection accelerations are their difference.
    detD = sp.factor(sp.simplify(D.det()))
    Dinv = D.adjugate() / detD
    link_acc = -Dinv * (C + G + spring)
    rows = [None] * (4 * n)
    for i in range(n):
        rows[MA[i]], rows[MS[i]] = x[MS[i]], motor_acc[i]
        rows[DE[i]], rows[DR[i]] = x[DR[i]], link_acc[i] - motor_acc[i]
    f = sp.Matrix(rows)
    H = Lcost + (psi.T * f)[0]
    costate_rhs = sp.Matrix([-sp.diff(H, xi) for xi in x])
    dHdu = sp.Matrix([sp.diff(H, ui) for ui in u])
    sol = sp.solve(list(dHdu), list(u), dict=True)[0]
    u_star = sp.Matrix([sp.simplify(sol[ui]) for ui in u])
    printed = None
    if n == 2:
        # The costate equations as printed (eq. 33), with P = 1/det D and d_ij in x.
        Pdet = 1 / detD
        d11, d12, d22 = D[0, 0], D[0, 1], D[1, 1]
        X = list(x) + list(psi)  # X[i] is the paper's x_{i+1}
        printed = printed_eq33(p, X, Pdet * (X[13] * d22 - X[15] * d12), Pdet * (X[15] * d11 - X[13] * d12))
    return {**out, "f": f, "H": H, "costate_rhs": costate_rhs, "printed_eq33": printed, "u_star": u_star}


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


def _rigid(p, n, D, C, G):
    """Rigid arm: q1 = q2, motor inertia added to the links: (D + J) q'' + C + G = U."""
    lay = layout(n)
    y = sp.Matrix(sp.symbols(f"y1:{2 * n + 1}", real=True))            # θ1, θ1', θ3, θ3', …
    lam = sp.Matrix(sp.symbols(f"y{2 * n + 1}:{4 * n + 1}", real=True))  # costates
    u = sp.Matrix(sp.symbols(f"u1:{n + 1}", real=True))
    x = sp.symbols(f"x1:{4 * n + 1}", real=True)
    to_rigid = {}
    for i in range(n):
        to_rigid[x[lay.motor_angle[i]]] = y[2 * i]
        to_rigid[x[lay.motor_speed[i]]] = y[2 * i + 1]
        to_rigid[x[lay.deflection[i]]] = 0
        to_rigid[x[lay.deflection_rate[i]]] = 0
    M = (D + sp.diag(*[p[f"J{i}"] for i in range(1, n + 1)])).subs(to_rigid)
    Cr, Gr = C.subs(to_rigid), G.subs(to_rigid)
    w = [p[f"w{i}"] for i in range(1, 2 * n + 1)]
    Lcost = sp.Rational(1, 2) * (sum(p[f"r{i + 1}"] * u[i] ** 2 for i in range(n))
                                 + sum(wi * yi ** 2 for wi, yi in zip(w, y)))
    speeds = [y[2 * i + 1] for i in range(n)]
    u_lower, u_upper = _torque_bounds(p, *speeds)
    out = dict(x=y, psi=lam, u=u, D=M, C=Cr, G=Gr, L=Lcost, u_upper=u_upper, u_lower=u_lower,
               named=_named_rigid(p, n, y, lam, u, M, Cr + Gr, Lcost))
    if n > EXPANDED_MAX_JOINTS:
        return {**out, "f": None, "H": None, "costate_rhs": None, "u_star": out["named"]["u_star"]}
    detM = sp.factor(sp.simplify(M.det()))
    Minv = M.adjugate() / detM
    acc = Minv * (u - Cr - Gr)
    f = sp.Matrix([v for i in range(n) for v in (y[2 * i + 1], acc[i])])
    H = Lcost + (lam.T * f)[0]
    costate_rhs = sp.Matrix([-sp.diff(H, yi) for yi in y])
    # ∂H/∂u = R u + M⁻ᵀ [λ2, λ4, …] = 0  (M symmetric)
    u_star = -sp.diag(*[1 / p[f"r{i + 1}"] for i in range(n)]) * Minv * sp.Matrix([lam[2 * i + 1] for i in range(n)])
    return {**out, "f": f, "H": H, "costate_rhs": costate_rhs, "u_star": u_star}


# ------------------------------------------------------------------ named form (any n)
def _implicit_acceleration(tag, M, psi_acc):
    """Named quantities of ``a = −M⁻¹ h``: the entries ``m_ij`` of the symmetric matrix ``M``, its
    determinant, the entries of ``M⁻¹`` by the adjugate, and ``ν = M⁻¹ ψ_acc``.

    Returns ``(defs, E, nu)``: ``defs`` ordered ``(symbol, expression)`` pairs (``M`` entries, Δ,
    ``M⁻¹`` entries, ν), ``E`` the symbolic inverse (a Matrix of the entry symbols) and ``nu``.
    """
    n = M.shape[0]
    msym = {(i, j): sp.Symbol(f"{tag}_{i + 1}{j + 1}", real=True) for i in range(n) for j in range(i, n)}
    Ms = sp.Matrix(n, n, lambda i, j: msym[(min(i, j), max(i, j))])
    det = sp.Symbol(f"Delta_{tag}", real=True)
    adj = Ms.adjugate(method="berkowitz")
    esym = {(i, j): sp.Symbol(f"inv{tag}_{i + 1}{j + 1}", real=True) for i in range(n) for j in range(i, n)}
    E = sp.Matrix(n, n, lambda i, j: esym[(min(i, j), max(i, j))])
    nu = sp.Matrix(sp.symbols(" ".join(f"nu{tag}_{i + 1}" for i in range(n)) + ("," if n == 1 else ""), real=True))
    defs = [(msym[k], M[k]) for k in msym]
    defs.append((det, sp.expand(Ms.det(method="berkowitz"))))
    defs += [(esym[k], sp.expand(adj[k]) / det) for k in esym]
    defs += [(nu[i], sum(E[i, j] * psi_acc[j] for j in range(n))) for i in range(n)]
    return defs, E, nu


def _named_model(tag, x, psi, u, f_of, acc_rows, M, h, running_cost):
    """The necessary conditions with ``M⁻¹`` kept as named quantities (any number of joints).

    ``f_of(a)`` builds the state equations from the accelerations ``a = −M⁻¹ h``, which enter the rows
    ``acc_rows`` with coefficient 1.  By the implicit-function theorem and ``M = Mᵀ`` the exact costate
    equations ``ψ' = −dH/dx`` are ``−∂H/∂x|_a + νᵀ (∂h/∂x + (∂M/∂x) a)`` with ``ν = M⁻¹ ψ_acc``, and
    ``∂H/∂u = ∂H/∂u|_a − νᵀ ∂h/∂u``.  Returns a dict with ``defs`` (ordered symbol/expression pairs,
    see :func:`_implicit_acceleration`, then ``a``), the symbols ``a``, ``nu``, ``E``, and ``f``,
    ``costate_rhs``, ``dHdu``, ``u_star``, ``H`` in those symbols.
    """
    n = M.shape[0]
    psi_acc = [psi[r] for r in acc_rows]
    defs, E, nu = _implicit_acceleration(tag, M, psi_acc)
    a = sp.Matrix(sp.symbols(" ".join(f"acc{tag}_{i + 1}" for i in range(n)) + ("," if n == 1 else ""), real=True))
    defs += [(a[i], -sum(E[i, j] * h[j] for j in range(n))) for i in range(n)]
    f = f_of(a)
    H = running_cost + (psi.T * f)[0]
    link = lambda v: sp.Matrix([sp.diff(h[i], v) + sum(sp.diff(M[i, l], v) * a[l] for l in range(n))  # noqa: E731
                                for i in range(n)])
    costate = sp.Matrix([-sp.diff(H, xj) + (nu.T * link(xj))[0] for xj in x])
    dHdu = sp.Matrix([sp.diff(H, ui) - sum(nu[i] * sp.diff(h[i], ui) for i in range(n)) for ui in u])
    sol = sp.solve(list(dHdu), list(u), dict=True)[0]
    u_star = sp.Matrix([sol[ui] for ui in u])
    return dict(defs=defs, a=a, nu=nu, E=E, M=M, h=h, f=f, H=H, costate_rhs=costate, dHdu=dHdu,
                u_star=u_star, acc_rows=tuple(acc_rows))


def _named_flexible(p, lay, x, psi, u, D, h, motor_acc, running_cost):
    def f_of(a):
        rows = [None] * lay.n_states
        for i in range(lay.n):
            rows[lay.motor_angle[i]], rows[lay.motor_speed[i]] = x[lay.motor_speed[i]], motor_acc[i]
            rows[lay.deflection[i]] = x[lay.deflection_rate[i]]
            rows[lay.deflection_rate[i]] = a[i] - motor_acc[i]
        return sp.Matrix(rows)
    return _named_model("d", x, psi, u, f_of, lay.deflection_rate, D, h, running_cost)


def _named_rigid(p, n, y, lam, u, M, CG, running_cost):
    def f_of(a):
        return sp.Matrix([v for i in range(n) for v in (y[2 * i + 1], a[i])])
    return _named_model("m", y, lam, u, f_of, tuple(2 * i + 1 for i in range(n)), M, CG - u, running_cost)


def named_maximum_payload_problem(p, model, x, psi, u, speed_rows):
    """The regularised maximum-payload problem (see :func:`maximum_payload_problem`) in named form.

    The torque ``u = c(x) + τ s`` with ``s = −tanh(σ / (ε r τ))`` and the switching functions
    ``σ = ψᵀ ∂f/∂u = ψᵀ ∂f/∂u|_a − νᵀ ∂h/∂u`` become named quantities after ν; the accelerations follow
    them (for the rigid arm they depend on the torque).  Costates at fixed ``s`` (``∂H/∂s = 0``):
    ``−∂H_s/∂x|_{a,s} + νᵀ (∂h/∂x|_s + (∂M/∂x) a)``; the payload's condition ``z' = ψᵀ ∂f/∂mp =
    −νᵀ (∂h/∂mp + (∂M/∂mp) a)``.  Returns per bound kind ``{"defs", "Y", "F", "u"}``, plus ``eps``.
    """
    n = len(u)
    eps = sp.Symbol("eps", positive=True)
    z = sp.Symbol("z", real=True)
    M, h, nu, E, a = model["M"], model["h"], model["nu"], model["E"], model["a"]
    base = [d for d in model["defs"] if d[0] not in set(a)]  # M entries, Δ, M⁻¹, ν (no torque in them)
    tau = [p[f"tau{i + 1}"] for i in range(n)]
    r = [p[f"r{i + 1}"] for i in range(n)]
    w = [p[f"w{i}"] for i in range(1, len(x) + 1)]
    f_u = model["f"]  # in x, u, a
    sigma = [sum(psi[k] * sp.diff(f_u[k], u[i]) for k in range(len(x)))
             - sum(nu[l] * sp.diff(h[l], u[i]) for l in range(n)) for i in range(n)]
    s = sp.Matrix(sp.symbols(" ".join(f"sreg_{i + 1}" for i in range(n)) + ("," if n == 1 else ""), real=True))
    ut = sp.Matrix(sp.symbols(" ".join(f"ureg_{i + 1}" for i in range(n)) + ("," if n == 1 else ""), real=True))
    out = {"eps": eps, "mp": p["mp"], "z": z}
    for kind in BOUND_KINDS:
        c = [band_centre(kind, tau[i], p[f"om{i + 1}"], x[speed_rows[i]]) for i in range(n)]
        u_of = {u[i]: c[i] + tau[i] * s[i] for i in range(n)}
        h_s = h.subs(u_of)  # at fixed s, through c(x)
        defs = list(base)
        defs += [(s[i], -sp.tanh(sigma[i] / (eps * r[i] * tau[i]))) for i in range(n)]
        defs += [(ut[i], c[i] + tau[i] * s[i]) for i in range(n)]
        defs += [(a[i], -sum(E[i, j] * h.subs({u[k]: ut[k] for k in range(n)})[j] for j in range(n)))
                 for i in range(n)]
        f_fixed_s = f_u.subs(u_of)          # for ∂/∂x at fixed s
        Hs = eps * sp.Rational(1, 2) * sum(wi * xi ** 2 for wi, xi in zip(w, x)) + (psi.T * f_fixed_s)[0]
        link = lambda v: sp.Matrix([sp.diff(h_s[i], v) + sum(sp.diff(M[i, l], v) * a[l] for l in range(n))  # noqa: E731
                                    for i in range(n)])
        costate = [-sp.diff(Hs, xj) + (nu.T * link(xj))[0] for xj in x]
        zdot = -(nu.T * link(p["mp"]))[0]
        F = sp.Matrix(list(f_u.subs({u[k]: ut[k] for k in range(n)})) + costate + [zdot])
        out[kind] = {"defs": defs, "Y": list(x) + list(psi) + [z], "F": F, "u": ut}
    return out


def derive(n: int = 2) -> Derivation:
    """Derive the model of an ``n``-joint arm once per process (cached); see the module docstring.

    For ``n ≤ 2`` the inverse of the inertia matrix is written out (the expanded forms the paper's
    equations are compared with); every ``n`` also gets the named form (``Derivation.named``), which
    keeps ``M⁻¹`` as named quantities and is what the kernels use beyond two joints.
    """
    return _derive(layout(n).n)  # one cache entry per n, however it is asked for


@lru_cache(maxsize=None)
def _derive(n: int) -> Derivation:
    p = _symbols(n)
    flex = _flexible(p, n)
    der = Derivation(**flex)
    der.rigid = _rigid(p, n, der.D, der.C, der.G)
    speeds = tuple(layout(n).motor_speed)
    rigid_speeds = tuple(2 * i + 1 for i in range(n))
    der.named_maxload = {
        "flexible": named_maximum_payload_problem(p, der.named, der.x, der.psi, der.u, speeds),
        "rigid": named_maximum_payload_problem(p, der.rigid["named"], der.rigid["x"], der.rigid["psi"],
                                               der.rigid["u"], rigid_speeds),
    }
    if n <= EXPANDED_MAX_JOINTS:
        der.maxload = {
            "flexible": maximum_payload_problem(p, der.x, der.psi, der.u, der.f, speeds),
            "rigid": maximum_payload_problem(p, der.rigid["x"], der.rigid["psi"], der.rigid["u"], der.rigid["f"],
                                             rigid_speeds),
        }
    if n == 2:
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
    nj = len(u)
    eps = sp.Symbol("eps", positive=True)
    z = sp.Symbol("z", real=True)
    s = sp.Matrix(sp.symbols(" ".join(f"s{i + 1}" for i in range(nj)) + ("," if nj == 1 else ""), real=True))
    tau = sp.Matrix([p[f"tau{i + 1}"] for i in range(nj)])
    r = [p[f"r{i + 1}"] for i in range(nj)]
    w = [p[f"w{i}"] for i in range(1, n + 1)]
    sigma = (psi.T * f.jacobian(u)).T  # switching functions ψᵀ ∂f/∂u (f is affine in u)
    s_law = sp.Matrix([-sp.tanh(sigma[i] / (eps * r[i] * tau[i])) for i in range(nj)])
    out = {"eps": eps, "mp": p["mp"], "z": z}
    for kind in ("constant", "speed"):
        c = sp.Matrix([band_centre(kind, tau[i], p[f"om{i + 1}"], x[speed_rows[i]]) for i in range(nj)])
        u_of = c + sp.Matrix([tau[i] * s[i] for i in range(nj)])
        fs = f.subs({u[i]: u_of[i] for i in range(nj)})
        # H without the barrier: the barrier depends on s only, so it drops out of ∂H/∂x
        Hs = eps * sp.Rational(1, 2) * sum(wi * xi ** 2 for wi, xi in zip(w, x)) + (psi.T * fs)[0]
        costate = sp.Matrix([-sp.diff(Hs, xi) for xi in x])
        zdot = (psi.T * fs.diff(p["mp"]))[0]
        law = {s[i]: s_law[i] for i in range(nj)}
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
