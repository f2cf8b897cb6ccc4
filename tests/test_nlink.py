"""Arms of n = 1 … 4 flexible joints: the derivation and its kernels, checked for each n.

* n = 2: the named form (the inverse of D kept as named quantities, used beyond two joints) gives
  every kernel of the expanded form to rounding — two derivations of the same conditions agree;
* n = 1: the model equals the single flexible joint of Spong's model written by hand;
* every n: the state equations conserve the energy computed independently from the arm's geometry
  (no torque, no damping), the costates equal −∂H/∂x by finite differences of the kernels' own H,
  and the analytic Jacobians (of the single solve and of the maximum-payload problem) equal
  finite differences.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from flexjoint.model import kernels as K
from flexjoint.model.derivation import derive, param_names
from flexjoint.model.layout import layout

NS = (1, 2, 3, 4)


def params(n, rng, g=9.81, mp=1.3):
    """Physically plausible random parameters of an n-joint arm, as a dict and the flat tuple."""
    v = {}
    for i in range(1, n + 1):
        v[f"L{i}"] = rng.uniform(0.5, 1.2)
        v[f"m{i}"] = rng.uniform(1.0, 3.0)
        v[f"I{i}"] = rng.uniform(0.05, 0.3)
        v[f"Lc{i}"] = v[f"L{i}"] * rng.uniform(0.3, 0.7)
        v[f"J{i}"] = rng.uniform(0.5, 2.5)
        v[f"k{i}"] = rng.uniform(200.0, 2000.0)
        v[f"r{i}"] = rng.uniform(0.005, 0.02)
        v[f"tau{i}"] = rng.uniform(50.0, 150.0)
        v[f"om{i}"] = rng.uniform(3.0, 8.0)
    for i in range(1, 4 * n + 1):
        v[f"w{i}"] = rng.uniform(0.0, 2.0)
    v["mp"], v["g"] = mp, g
    return v, tuple(float(v[name]) for name in param_names(n))


@pytest.fixture(scope="module", params=NS, ids=lambda n: f"n{n}")
def arm(request, kernels_of):
    n = request.param
    return n, kernels_of(n)


@pytest.mark.slow
def test_named_form_equals_expanded_form_for_two_joints(kernels_of):
    expanded, named = kernels_of(2), kernels_of(2, "named")
    rng = np.random.default_rng(0)
    _, p = params(2, rng)
    m = 7

    def same(x, y, what):
        x, y = np.asarray(x), np.asarray(y)
        assert np.max(np.abs(x - y)) <= 1e-10 * max(1.0, np.max(np.abs(x))), what

    for label in ("flex", "rigid"):
        a, b = expanded[label], named[label]
        Y, u = rng.normal(size=(a.n, m)), rng.normal(size=(2, m))
        same(a.rhs(Y, u, p)[0], b.rhs(Y, u, p)[0], "rhs")
        same(a.rhs_scalar(list(Y[:, 0]), list(u[:, 0]), p), b.rhs_scalar(list(Y[:, 0]), list(u[:, 0]), p), "scalar")
        for x, y in zip(a.jac(Y, u, p), b.jac(Y, u, p)):
            same(x, y, "jac")
        for kind in ("constant", "speed"):
            for x, y in zip(a.control[kind](Y, p), b.control[kind](Y, p)):
                same(x, y, f"control {kind}")
        same(a.gravity(Y, p)[0], b.gravity(Y, p)[0], "gravity")
        same(a.dfdp(Y, u, p)[0], b.dfdp(Y, u, p)[0], "dfdp")
        for x, y in zip(a.dHdu(Y, u, p), b.dHdu(Y, u, p)):
            same(x, y, "dHdu")
        Yml, pe = 0.3 * rng.normal(size=(a.n + 1, m)), p + (0.05,)
        for kind in ("constant", "speed"):
            for part in ("rhs", "jac", "torque"):
                for x, y in zip(a.maxload[kind][part](Yml, pe), b.maxload[kind][part](Yml, pe)):
                    same(x, y, f"maxload {kind} {part}")


def test_one_joint_is_spongs_single_flexible_joint():
    """n = 1 against the hand-written model: link (I + m Lc² + mp L²) q'' + g (m Lc + mp L) cos q + k δ = 0,
    motor J qm'' − k δ = u, with q = x1 + x3 (motor angle + deflection)."""
    der = derive(1)
    p = der.params
    x = der.x
    q = x[0] + x[2]
    inertia = p["I1"] + p["m1"] * p["Lc1"] ** 2 + p["mp"] * p["L1"] ** 2
    G = p["g"] * (p["m1"] * p["Lc1"] + p["mp"] * p["L1"]) * sp.cos(q)
    motor_acc = (der.u[0] + p["k1"] * x[2]) / p["J1"]
    link_acc = -(G + p["k1"] * x[2]) / inertia
    hand = sp.Matrix([x[1], motor_acc, x[3], link_acc - motor_acc])
    assert sp.simplify(der.D[0, 0] - inertia) == 0 and sp.simplify(der.G[0] - G) == 0 and der.C[0] == 0
    assert all(sp.simplify(a - b) == 0 for a, b in zip(der.f, hand))
    # and the optimal control of eq. 34: u = (ψ of the deflection rate − ψ of the motor speed) / (r J)
    assert sp.simplify(der.u_star[0] - (der.psi[3] - der.psi[1]) / (p["r1"] * p["J1"])) == 0


def _energy(n, v, Y):
    """Total energy of the free arm at states ``Y`` (4n,), from the geometry alone (numpy)."""
    lay = layout(n)
    motor = Y[list(lay.motor_angle)]
    speed = Y[list(lay.motor_speed)]
    defl = Y[list(lay.deflection)]
    rate = Y[list(lay.deflection_rate)]
    q, qd = motor + defl, speed + rate                     # relative link angles and rates
    phi, omega = np.cumsum(q), np.cumsum(qd)               # absolute angles and angular speeds
    T = V = 0.0
    end, vend = np.zeros(2), np.zeros(2)
    for i in range(n):
        e = np.array([np.cos(phi[i]), np.sin(phi[i])])
        de = omega[i] * np.array([-np.sin(phi[i]), np.cos(phi[i])])
        centre, vcentre = end + v[f"Lc{i + 1}"] * e, vend + v[f"Lc{i + 1}"] * de
        T += 0.5 * v[f"m{i + 1}"] * vcentre @ vcentre + 0.5 * v[f"I{i + 1}"] * omega[i] ** 2
        V += v["g"] * v[f"m{i + 1}"] * centre[1]
        end, vend = end + v[f"L{i + 1}"] * e, vend + v[f"L{i + 1}"] * de
    T += 0.5 * v["mp"] * vend @ vend + 0.5 * sum(v[f"J{i + 1}"] * speed[i] ** 2 for i in range(n))
    V += v["g"] * v["mp"] * end[1] + 0.5 * sum(v[f"k{i + 1}"] * defl[i] ** 2 for i in range(n))
    return T + V


def test_state_equations_conserve_the_energy_of_the_free_arm(arm):
    n, ker = arm
    rng = np.random.default_rng(10 + n)
    v, p = params(n, rng, g=9.81)
    x0 = np.concatenate([rng.normal(scale=0.5, size=2 * n), rng.normal(scale=0.02, size=2 * n)])
    zero_u = np.zeros((n, 1))

    def f(t, x):
        Y = np.concatenate([x, np.zeros(4 * n)])[:, None]
        return ker["flex"].rhs(Y, zero_u, p)[0][: 4 * n, 0]

    sol = solve_ivp(f, (0.0, 0.3), x0, method="DOP853", rtol=1e-11, atol=1e-12)
    E0, E1 = _energy(n, v, sol.y[:, 0]), _energy(n, v, sol.y[:, -1])
    assert abs(E1 - E0) <= 1e-7 * max(1.0, abs(E0)), (E0, E1)
    assert np.max(np.abs(sol.y[:, -1] - x0)) > 1e-3  # it did move


def _running_cost(n, v, x, u):
    w = np.array([v[f"w{i}"] for i in range(1, 4 * n + 1)])
    r = np.array([v[f"r{i}"] for i in range(1, n + 1)])
    return 0.5 * (r @ (u * u) + w @ (x * x))


def test_costates_are_minus_dH_dx_by_finite_differences(arm):
    n, ker = arm
    rng = np.random.default_rng(20 + n)
    v, p = params(n, rng)
    Y0 = np.concatenate([rng.normal(scale=0.6, size=4 * n), rng.normal(size=4 * n)])
    u = rng.normal(size=n)

    def H(x):
        Y = np.concatenate([x, Y0[4 * n:]])[:, None]
        f = ker["flex"].rhs(Y, u[:, None], p)[0][: 4 * n, 0]
        return _running_cost(n, v, x, u) + Y0[4 * n:] @ f

    h = 1e-6
    fd = np.array([-(H(Y0[: 4 * n] + h * e) - H(Y0[: 4 * n] - h * e)) / (2 * h) for e in np.eye(4 * n)])
    costates = ker["flex"].rhs(Y0[:, None], u[:, None], p)[0][4 * n:, 0]
    np.testing.assert_allclose(costates, fd, rtol=1e-6, atol=1e-6 * max(1.0, np.max(np.abs(fd))))


def _fd_jacobian(fun, Y, h=1e-6):
    cols = []
    for j in range(Y.shape[0]):
        e = np.zeros_like(Y)
        e[j] = h
        cols.append((fun(Y + e) - fun(Y - e)) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("label", ["flex", "rigid"])
def test_jacobians_equal_finite_differences(arm, label):
    n, ker = arm
    k = ker[label]
    rng = np.random.default_rng(30 + n)
    _, p = params(n, rng)
    Y = rng.normal(scale=0.5, size=(k.n, 3))
    u = rng.normal(size=(n, 3))
    dF_dY, dF_du = k.jac(Y, u, p)
    for col in range(3):
        fdY = _fd_jacobian(lambda y: k.rhs(y[:, None], u[:, col:col + 1], p)[0][:, 0], Y[:, col])
        fdu = _fd_jacobian(lambda w: k.rhs(Y[:, col:col + 1], w[:, None], p)[0][:, 0], u[:, col])
        scale = max(1.0, np.max(np.abs(fdY)))
        np.testing.assert_allclose(dF_dY[:, :, col], fdY, atol=1e-5 * scale)
        np.testing.assert_allclose(dF_du[:, :, col], fdu, atol=1e-5 * max(1.0, np.max(np.abs(fdu))))
    for kind in ("constant", "speed"):
        ml = k.maxload[kind]
        Yml = 0.3 * rng.normal(size=(k.n + 1, 2))
        pe = p + (0.05,)
        A, B = ml["jac"](Yml, pe)
        for col in range(2):
            fd = _fd_jacobian(lambda y: ml["rhs"](y[:, None], pe)[0][:, 0], Yml[:, col])
            np.testing.assert_allclose(A[:, :, col], fd, atol=1e-5 * max(1.0, np.max(np.abs(fd))))
            i = param_names(n).index("mp")
            hp = 1e-4  # the payload's effect is small beside the spring terms: a larger step for rounding
            plus = tuple(v + hp if j == i else v for j, v in enumerate(pe))
            minus = tuple(v - hp if j == i else v for j, v in enumerate(pe))
            fdp = (ml["rhs"](Yml[:, col:col + 1], plus)[0] - ml["rhs"](Yml[:, col:col + 1], minus)[0])[:, 0] / (2 * hp)
            np.testing.assert_allclose(B[:, 0, col], fdp, atol=1e-5 * max(1.0, np.max(np.abs(fdp))))


def test_control_law_and_payload_derivative(arm):
    """∂H/∂u vanishes at the unconstrained control of each kernel set; ∂f/∂mp equals finite differences."""
    n, ker = arm
    rng = np.random.default_rng(40 + n)
    _, p = params(n, rng)
    for label in ("flex", "rigid"):
        k = ker[label]
        Y = rng.normal(scale=0.5, size=(k.n, 2))
        u_star = k.control["constant"](Y, p)[0]
        dHdu = k.dHdu(Y, u_star, p)[0]
        assert np.max(np.abs(dHdu)) <= 1e-9 * max(1.0, np.max(np.abs(u_star)))
        i = param_names(n).index("mp")
        h = 1e-4
        plus = tuple(v + h if j == i else v for j, v in enumerate(p))
        minus = tuple(v - h if j == i else v for j, v in enumerate(p))
        fd = (k.rhs(Y, u_star, plus)[0] - k.rhs(Y, u_star, minus)[0])[: k.n // 2] / (2 * h)
        np.testing.assert_allclose(k.dfdp(Y, u_star, p)[0], fd, atol=1e-6 * max(1.0, np.max(np.abs(fd))))


@pytest.mark.slow
@pytest.mark.parametrize("n", [3, pytest.param(4, marks=pytest.mark.quiet)])
def test_generated_kernels_equal_sympy_substitution_of_the_named_form(n, kernels_of):
    """The printed code of the named form against sympy: every definition evaluated in order by
    substitution, then the right-hand side, the control law and the maximum-payload right-hand side.

    Four joints need the sympy derivation itself (the kernels come from the disk cache): 304 s on
    a 2-core machine at load 22 (three joints 63 s), hence ``quiet``."""
    der, ker = derive(n), kernels_of(n)
    rng = np.random.default_rng(50 + n)
    v, p = params(n, rng)
    Y = rng.normal(scale=0.5, size=8 * n)
    u = rng.normal(size=n)
    values = {der.params[name]: sp.Float(v[name]) for name in param_names(n)}
    values.update({s: sp.Float(y) for s, y in zip(list(der.x) + list(der.psi), Y)})
    values.update({s: sp.Float(w) for s, w in zip(der.u, u)})
    for s, e in der.named["defs"]:
        values[s] = sp.Float(e.xreplace(values).evalf(30))
    F = [float(e.xreplace(values)) for e in list(der.named["f"]) + list(der.named["costate_rhs"])]
    np.testing.assert_allclose(ker["flex"].rhs(Y[:, None], u[:, None], p)[0][:, 0], F, rtol=1e-10, atol=1e-9)
    u_star = [float(e.xreplace(values)) for e in der.named["u_star"]]
    np.testing.assert_allclose(ker["flex"].control["constant"](Y[:, None], p)[0][:, 0], u_star, rtol=1e-10, atol=1e-12)
    prob = der.named_maxload["flexible"]["speed"]
    z, eps = 0.3, 0.05
    ml_values = {k: val for k, val in values.items() if k not in set(der.u)}
    ml_values[prob["Y"][-1]], ml_values[der.named_maxload["flexible"]["eps"]] = sp.Float(z), sp.Float(eps)
    for s, e in prob["defs"]:
        ml_values[s] = sp.Float(e.xreplace(ml_values).evalf(30))
    Fml = [float(e.xreplace(ml_values)) for e in prob["F"]]
    got = ker["flex"].maxload["speed"]["rhs"](np.append(Y, z)[:, None], p + (eps,))[0][:, 0]
    np.testing.assert_allclose(got, Fml, rtol=1e-9, atol=1e-8 * max(1.0, np.max(np.abs(Fml))))


def test_the_kernels_of_every_arm_are_made_once_before_the_first_test(kernels_of):
    """conftest makes the kernels of n = 1 … 4 before the session's first test, outside every test's
    timeout: asking for them again computes nothing (no cache miss)."""
    misses = K._kernels.cache_info().misses
    for n in NS:
        assert kernels_of(n)["flex"].n == 8 * n and K.kernels(n) is kernels_of(n)
    assert K.kernels(2, "named") is kernels_of(2, "named")
    assert K._kernels.cache_info().misses == misses
