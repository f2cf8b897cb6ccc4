"""The symbolic derivation (flexjoint.model.derivation) against hand derivations and the paper.

Symbolic identities are checked by ``sympy.simplify(a - b) == 0``; where an expression is only
claimed to *differ*, a seeded random point shows a non-zero difference (|Δ| > 1e-6).
"""
import numpy as np
import pytest
import sympy as sp

from flexjoint.model.derivation import PARAM_NAMES, derive, hand_model

RNG_SEED = 20240611


def _zero(expr) -> bool:
    return sp.simplify(sp.together(expr)) == 0


def _random_point(der, seed=RNG_SEED, g=None):
    """Random numeric values for every parameter, state, costate and torque (a sympy subs dict)."""
    rng = np.random.default_rng(seed)
    vals = {}
    for name in PARAM_NAMES:
        vals[der.params[name]] = sp.Float(rng.uniform(0.5, 2.0))
    vals[der.params["Lc1"]] = vals[der.params["L1"]] * sp.Float(0.4)
    vals[der.params["Lc2"]] = vals[der.params["L2"]] * sp.Float(0.6)
    if g is not None:
        vals[der.params["g"]] = sp.Float(g)
    for s in list(der.x) + list(der.psi) + list(der.u):
        vals[s] = sp.Float(rng.uniform(-1.5, 1.5))
    return vals


def test_derive_is_cached():
    assert derive() is derive()


def test_D_C_G_equal_hand_form_of_eq_27(derivation):
    """Lagrange's equations from the energies give the paper's eq. 27–28 terms exactly."""
    D, C, G = hand_model(derivation.params)
    for a, b in zip(list(derivation.D) + list(derivation.C) + list(derivation.G), list(D) + list(C) + list(G)):
        assert _zero(a - b)
    p = derivation.params
    assert derivation.K == sp.diag(p["k1"], p["k2"])
    assert derivation.J == sp.diag(p["J1"], p["J2"])


def test_state_space_is_eq_29(derivation):
    """x' = f: kinematic rows, motor rows (u + k x_defl)/J, and D q1'' + C + G + K [x5, x7] = 0."""
    der, p, x, u = derivation, derivation.params, derivation.x, derivation.u
    f = der.f
    assert [f[0], f[2], f[4], f[6]] == [x[1], x[3], x[5], x[7]]
    assert _zero(f[1] - (u[0] + p["k1"] * x[4]) / p["J1"])
    assert _zero(f[3] - (u[1] + p["k2"] * x[6]) / p["J2"])
    D, C, G = hand_model(p)
    link_acc = sp.Matrix([f[5] + f[1], f[7] + f[3]])  # q1'' = deflection acc + motor acc
    residual = D * link_acc + C + G + der.K * sp.Matrix([x[4], x[6]])
    assert all(_zero(e) for e in residual)


def test_optimal_control_is_eq_34(derivation):
    """∂H/∂u = 0 gives u1 = (x14 − x10)/(r1 J1), u2 = (x16 − x12)/(r2 J2) (eq. 34, not eq. 35's print)."""
    der, p, X = derivation, derivation.params, list(derivation.x) + list(derivation.psi)
    assert _zero(der.u_star[0] - (X[13] - X[9]) / (p["r1"] * p["J1"]))
    assert _zero(der.u_star[1] - (X[15] - X[11]) / (p["r2"] * p["J2"]))
    dHdu = [sp.diff(der.H, ui).subs(dict(zip(der.u, der.u_star))) for ui in der.u]
    assert all(_zero(e) for e in dHdu)


def test_costates_are_minus_dH_dx(derivation):
    der = derivation
    for i, xi in enumerate(der.x):
        assert der.costate_rhs[i] == -sp.diff(der.H, xi)


def test_speed_bounds_act_on_motor_speeds(derivation):
    """Eq. 36 uses the motor speeds x2, x4 (the paper prints the deflection rates x6, x8)."""
    der, x, p = derivation, derivation.x, derivation.params
    for bound in (der.u_upper["speed"], der.u_lower["speed"]):
        syms = bound.free_symbols
        assert x[1] in syms and x[3] in syms
        assert not syms & {x[5], x[7]}
    assert _zero(der.u_upper["speed"][0] - (p["tau1"] - p["tau1"] / p["om1"] * x[1]))
    assert _zero(der.u_lower["speed"][1] - (-p["tau2"] - p["tau2"] / p["om2"] * x[3]))
    assert der.u_upper["constant"] == sp.Matrix([p["tau1"], p["tau2"]])


# --- the printed eq. 33 against the exact costate equations (docs/method.md §6) ---------
COMPLETE_LINES = {0: "x9", 4: "x13"}          # complete in the paper when g = 0
STATE_COUPLING_LINES = {2: "x11", 6: "x15"}  # ignore that D, C depend on x3 + x7
VELOCITY_LINES = {1: "x10", 3: "x12", 5: "x14", 7: "x16"}  # ignore that C depends on velocities


@pytest.mark.parametrize("row", sorted(COMPLETE_LINES))
def test_printed_eq33_complete_lines_with_g0(derivation, row):
    g0 = {derivation.params["g"]: 0}
    assert _zero((derivation.printed_eq33[row] - derivation.costate_rhs[row]).subs(g0))


@pytest.mark.parametrize("row", sorted(STATE_COUPLING_LINES) + sorted(VELOCITY_LINES))
def test_printed_eq33_incomplete_lines_differ(derivation, row):
    """With g = 0 the printed x10, x11, x12, x14, x15, x16 lines differ from −∂H/∂x at a random point."""
    pt = _random_point(derivation, g=0.0)
    diff = float((derivation.printed_eq33[row] - derivation.costate_rhs[row]).xreplace(pt))
    assert abs(diff) > 1e-6


@pytest.mark.parametrize("row", sorted(VELOCITY_LINES))
def test_printed_eq33_velocity_lines_miss_only_velocity_coupling(derivation, row):
    """The x10, x12, x14, x16 lines miss only ∂C/∂(velocity): at rest (x2 = x4 = x6 = x8 = 0) they agree."""
    x = derivation.x
    rest = {derivation.params["g"]: 0, x[1]: 0, x[3]: 0, x[5]: 0, x[7]: 0}
    assert _zero((derivation.printed_eq33[row] - derivation.costate_rhs[row]).subs(rest))


def test_printed_eq33_x15_line_has_J1_for_J2(derivation):
    p = derivation.params
    printed = derivation.printed_eq33[6].free_symbols
    assert p["J1"] in printed and p["J2"] not in printed
    assert p["J2"] in derivation.costate_rhs[6].free_symbols


def test_printed_eq33_x9_line_incomplete_with_gravity(derivation):
    """With g ≠ 0 even the x9 line misses the gravity terms (docs/method.md §6: the x9 line is
    complete only with g = 0)."""
    pt = _random_point(derivation, g=9.81)
    assert abs(float((derivation.printed_eq33[0] - derivation.costate_rhs[0]).xreplace(pt))) > 1e-6


# --- rigid arm and the robust mode's regularised problem ---------------------------------------
def test_rigid_arm_is_D_plus_J_without_deflection(derivation):
    """Rigid arm: M = D(x5 = x7 = 0) + J symbolically; (D + J) q'' + C + G = U and ∂H/∂u = 0 at
    u_star checked at three seeded random points (relative 1e-12: simplifying through M⁻¹ takes a minute)."""
    der, r = derivation, derivation.rigid
    D, C, _ = hand_model(der.params)
    x, y = der.x, r["x"]
    to_rigid = {x[0]: y[0], x[1]: y[1], x[2]: y[2], x[3]: y[3], x[4]: 0, x[5]: 0, x[6]: 0, x[7]: 0}
    M = D.subs(to_rigid) + der.J
    assert all(_zero(a - b) for a, b in zip(r["D"], M))
    acc = sp.Matrix([r["f"][1], r["f"][3]])
    residual = M * acc + C.subs(to_rigid) + der.G.subs(to_rigid) - r["u"]  # (D + J) q'' + C + G = U
    dHdu = [sp.diff(r["H"], ui).subs(dict(zip(r["u"], r["u_star"]))) for ui in r["u"]]
    for seed in range(3):
        pt = _random_point(der, seed=seed, g=9.81)
        for s, v in zip(list(y) + list(r["psi"]), np.random.default_rng(seed + 100).uniform(-1.5, 1.5, 8)):
            pt[s] = sp.Float(v)
        scale = max(abs(float(e.xreplace(pt))) for e in list(r["u"]) + list(M * acc))
        for e in list(residual) + dHdu:
            assert abs(float(e.xreplace(pt))) <= 1e-12 * max(scale, 1.0)


@pytest.mark.parametrize("kind", ["constant", "speed"])
def test_maxload_torque_law_is_stationary(derivation, kind):
    """Robust mode: s = −tanh(σ/(ε r τ)) makes ∂H/∂s = ε r τ² atanh(s) + τ σ vanish (rel. 1e-12)."""
    ml = derivation.maxload["flexible"]
    prob = ml[kind]
    p = derivation.params
    pt = _random_point(derivation, g=0.0)
    pt[ml["eps"]] = sp.Float(0.3)
    for i, (r, tau) in enumerate(((p["r1"], p["tau1"]), (p["r2"], p["tau2"]))):
        s = float(prob["s"][i].xreplace(pt))
        sigma = float(prob["sigma"][i].xreplace(pt))
        lhs = float((ml["eps"] * r * tau ** 2).xreplace(pt)) * np.arctanh(s) + float(tau.xreplace(pt)) * sigma
        assert abs(lhs) <= 1e-12 * max(1.0, abs(float(tau.xreplace(pt)) * sigma))
        # the torque u = c(x) + τ s stays strictly inside the bounds
        u = float(prob["u"][i].xreplace(pt))
        lo = float(derivation.u_lower[kind][i].xreplace(pt))
        hi = float(derivation.u_upper[kind][i].xreplace(pt))
        assert lo < u < hi


def test_equations_rows_cite_the_paper(derivation):
    rows = derivation.equations(gravity=False, bounds="speed")
    numbers = {eq for eq, _, _ in rows}
    assert {"2", "26", "29", "31", "32", "33-exact", "33-printed", "34", "36", "35", "rigid"} <= numbers
    assert all(isinstance(tex, str) and tex for _, _, tex in rows)
    assert sum(eq == "33-printed" for eq, _, _ in rows) == 8
