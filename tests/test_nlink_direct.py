"""The direct method (CasADi + IPOPT, flexjoint.solvers.direct) for arms of one, three and four joints.

* its hand-written dynamics equal the sympy derivation's kernels (n = 1, 3, 4, with gravity) and, for
  n = 1, Spong's single flexible joint typed in here;
* its rest states under gravity carry the derivation's static deflection;
* the robust maximum payload is within 0.3 % of it, the paper's algorithm is consistent with the
  robust bracket, and with stiff joints (k = 1e6 N·m/rad) it carries what the rigid arm does (0.5 %).
* the paper's cost minimised by it (``optimal_direct``) gives the indirect solve's motion.

Presets: ``one_link_flexible``, ``three_link_flexible``, ``four_link_flexible`` (measured, 100
Hermite–Simpson intervals: 13.8371, 3.4197, 5.0283 kg; robust −0.010 %, +0.011 %, −0.028 %).
"""
from __future__ import annotations

import numpy as np
import pytest

casadi = pytest.importorskip("casadi")

from flexjoint.files.presets import load_preset  # noqa: E402
from flexjoint.model.kernels import param_vector  # noqa: E402
from flexjoint.model.layout import layout  # noqa: E402
from flexjoint.solvers import direct  # noqa: E402
from flexjoint.solvers.solve import boundary_states  # noqa: E402
from flexjoint.status import Status  # noqa: E402
from flexjoint.studies.payload import max_payload  # noqa: E402

PRESETS = {1: "one_link_flexible", 3: "three_link_flexible", 4: "four_link_flexible"}
slow = pytest.mark.slow
#: n = 1 in about a second; three and four joints take 3–10 s per check
NS = [1, pytest.param(3, marks=slow), pytest.param(4, marks=slow)]

_memo: dict = {}


def memo(key, fn):
    if key not in _memo:
        _memo[key] = fn()
    return _memo[key]


def direct_max(n, **fields):
    sc = load_preset(PRESETS[n])
    sc = sc.replace(**fields) if fields else sc
    return memo(("direct", n, tuple(sorted(fields.items()))), lambda: max_payload(sc, "direct"))


def robust_max(n, model="flexible"):
    sc = load_preset(PRESETS[n])
    return memo(("robust", n, model), lambda: max_payload(sc, "robust", model=model))


def _f(n, x, u, mp, scenario):
    f = direct._dynamics_function(n)
    return np.asarray(f(x, u, mp, direct._arm_vector(scenario))).ravel()


def _random_arm(n, rng, g=9.81):
    """A preset of n joints with random links and motors, in a vertical plane."""
    sc = load_preset(PRESETS[n])
    U = lambda lo, hi: tuple(float(v) for v in rng.uniform(lo, hi, n))  # noqa: E731
    L = U(0.5, 1.5)
    return sc.replace(L=L, m=U(1, 3), I=U(0.05, 0.3), Lc=tuple(float(v) for v in np.asarray(L) * rng.uniform(0.3, 0.7, n)),
                      J=U(0.5, 3), k=U(1e3, 2e4), g=g)


# -- the hand-written dynamics -----------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 3, 4])
def test_dynamics_equal_the_derivation(n, kernels_of):
    """x' of the transcription = the sympy-derived kernel (the named form for n > 2), with gravity."""
    flex = kernels_of(n)["flex"]
    rng = np.random.default_rng(11 + n)
    lay = layout(n)
    scale = np.ones(4 * n)
    scale[list(lay.motor_speed)] = 2.0
    scale[list(lay.deflection)] = 0.02
    for _ in range(4):
        s = _random_arm(n, rng)
        mp = float(rng.uniform(0, 5))
        x = rng.normal(size=4 * n) * scale
        u = rng.uniform(-100, 100, n)
        Y = np.concatenate([x, rng.normal(size=4 * n)])[:, None]
        out = flex.rhs(Y, u[:, None], param_vector(s.replace(payload=mp)))
        ref = np.asarray(out[0] if isinstance(out, tuple) else out)[:4 * n, 0]
        np.testing.assert_allclose(_f(n, x, u, mp, s), ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


def test_one_joint_is_spongs_single_flexible_joint():
    """n = 1: J q2'' + k (q2 − q1) = u and (I + m Lc² + mp L²) q1'' + g (m Lc + mp L) cos q1 + k (q1 − q2) = 0."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        s = _random_arm(1, rng)
        (L,), (m,), (I,), (Lc,), (J,), (k,) = s.L, s.m, s.I, s.Lc, s.J, s.k
        mp, u = float(rng.uniform(0, 5)), float(rng.uniform(-100, 100))
        q2, q2d, defl, defl_d = rng.normal(size=4) * (1, 2, 0.02, 1)
        q1 = q2 + defl
        motor = (u - k * (q2 - q1)) / J
        link = -(s.g * (m * Lc + mp * L) * np.cos(q1) + k * (q1 - q2)) / (I + m * Lc ** 2 + mp * L ** 2)
        expected = [q2d, motor, defl_d, link - motor]
        np.testing.assert_allclose(_f(1, np.array([q2, q2d, defl, defl_d]), np.array([u]), mp, s), expected,
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [1, 3, 4])
def test_static_torques_hold_the_arm_still(n):
    """At the derivation's rest state under gravity (δ = −G/k) and u = G the arm does not move."""
    rng = np.random.default_rng(5 + n)
    s = _random_arm(n, rng).replace(payload=1.5)
    q = rng.uniform(-1.5, 1.5, n)
    G = direct.static_link_torques(np, list(q), s.payload, direct._arm_vector(s))
    x0 = boundary_states(s.with_values({"motion.start.joints_deg": [float(v) for v in np.degrees(q)]}))[0]
    lay = layout(n)
    np.testing.assert_allclose(x0[list(lay.deflection)], -np.asarray(G) / np.asarray(s.k), rtol=1e-10)
    np.testing.assert_allclose(_f(n, x0, np.asarray(G), s.payload, s), 0, atol=1e-9)


# -- maximum payload ---------------------------------------------------------------------------------
@pytest.mark.parametrize("n", NS)
def test_robust_maximum_is_within_0_3_percent_of_the_direct_method(n):
    d, r = direct_max(n), robust_max(n)
    assert d.status is Status.CONVERGED and r.status is Status.CONVERGED, (d.message, r.message)
    assert abs(r.payload / d.payload - 1) <= 3e-3, (r.payload, d.payload)
    res = d.details["result"]
    sc = load_preset(PRESETS[n])
    assert res.x.shape == (4 * n, 101) and res.u.shape == (n, 101) and res.link_angles.shape == (n, 101)
    assert np.all(np.abs(res.u) <= np.asarray(sc.tau_s)[:, None] * (1 + 1e-6))
    x0, xf = boundary_states(sc)  # g = 0: rest, motor angle = link angle
    np.testing.assert_allclose(res.x[:, 0], x0, atol=1e-8)
    np.testing.assert_allclose(res.x[:, -1], xf, atol=1e-8)
    # RK45 from every node under the NLP's torque (100 intervals; at the switches of the bang-bang
    # torque): measured ≤ 9e-5 rad in the angles and ≤ 0.017 rad/s in the rates (n = 4)
    lay = layout(n)
    assert res.defect_by_state[list(lay.motor_angle + lay.deflection)].max() < 2e-4
    assert res.defect_by_state[list(lay.motor_speed + lay.deflection_rate)].max() < 4e-2


@slow
@pytest.mark.parametrize("fields", [{"g": 9.81}, {"bounds": "speed"}], ids=["vertical-plane", "speed-bounds"])
def test_three_joints_with_gravity_or_speed_bounds(fields):
    """g = 9.81 (the end states carry the derivation's static deflection at the maximum) or eq. 36 (the
    torques keep to the speed–torque band); the robust search agrees within 0.3 % (measured: direct
    1.3064 / 2.6629 kg, robust +0.014 % / +0.017 %)."""
    sc = load_preset("three_link_flexible").replace(**fields)
    d = max_payload(sc, "direct")
    res = d.details["result"]
    assert d.success, d.message
    x0, xf = boundary_states(sc.replace(payload=d.payload))
    np.testing.assert_allclose(res.x[:, 0], x0, atol=1e-8)
    np.testing.assert_allclose(res.x[:, -1], xf, atol=1e-8)
    assert np.all(res.u >= res.u_lower - 1e-6) and np.all(res.u <= res.u_upper + 1e-6)
    r = max_payload(sc, "robust")
    assert r.success, r.message
    assert abs(r.payload / d.payload - 1) <= 3e-3, (r.payload, d.payload)


@pytest.mark.parametrize("n", [1, pytest.param(3, marks=slow)])
def test_paper_algorithm_is_consistent_with_the_robust_bracket(n):
    """The paper's search (Fig. 3) never claims more than the certified upper bound; it may stop a
    little below the lower one where a trial near the limit fails on the mesh cap (n = 3: 3.406 kg
    against [3.420, 3.422] kg)."""
    r = robust_max(n)
    p = max_payload(load_preset(PRESETS[n]), "paper")
    assert p.status is Status.CONVERGED, p.message
    assert p.payload <= r.details["upper_bound"] * (1 + 1e-9)
    assert p.payload >= 0.99 * r.details["lower_bound"]


@pytest.mark.parametrize("n", NS)
def test_stiff_joints_carry_what_the_rigid_arm_does(n):
    """k = 1e6 N·m/rad on every joint: the direct payload equals the rigid arm's within 0.5 % (measured at
    100 Hermite–Simpson intervals: −0.05 %, −0.03 %, −0.06 %, although that mesh does not follow the joint
    vibration, as its message says)."""
    stiff = direct_max(n, k=(1e6,) * n)
    rigid = robust_max(n, model="rigid")
    assert stiff.success and rigid.success, (stiff.message, rigid.message)
    assert abs(stiff.payload / rigid.payload - 1) <= 5e-3, (stiff.payload, rigid.payload)
    assert "use more intervals" in stiff.message


# -- the second method for the single solve ----------------------------------------------------------
@pytest.mark.parametrize("n", NS)
def test_optimal_direct_reproduces_the_indirect_solution(n):
    """The paper's cost minimised by IPOPT on 200 intervals gives the motion of the indirect solve
    (without eq. 24's ramps): torques and states within 1 % of their peaks, the cost within 0.1 %
    (measured n = 1, 3, 4: torques 0.005 %, 0.05 %, 0.07 %; states ≤ 0.3 %; cost ≤ 0.003 %)."""
    from flexjoint.solvers.solve import solve

    sc = load_preset(PRESETS[n]).replace(ramp=0.0)
    s, d = solve(sc), direct.optimal_direct(sc, intervals=200)
    assert s.success and d.success, (s.message, d.message)
    diff = direct.trajectory_difference(s, d)
    assert diff["torque_rel"] <= 0.01 and diff["state_rel"] <= 0.01, diff
    assert abs(diff["cost_rel"]) <= 1e-3, diff
