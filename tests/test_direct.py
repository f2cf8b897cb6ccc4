"""Direct transcription (CasADi + IPOPT) of the maximum payload, flexjoint.solvers.direct.

Reference values (case 4-2: k = 5000 N·m/rad, constant bounds ±104 N·m, tf = 1 s):
maximum payload 12.04 kg (Hermite–Simpson, N = 100: 12.0403 kg; N = 400: 12.0408 kg;
trapezoidal N = 400: 12.0416 kg).  The paper's indirect search reported 11.3 kg.
"""
from __future__ import annotations

import sys

import numpy as np
import pytest

casadi = pytest.importorskip("casadi")

from flexjoint.solvers import direct  # noqa: E402
from flexjoint.solvers.direct import (  # noqa: E402
    feasible_direct,
    interval_defects,
    max_payload_direct,
)
from flexjoint.files.presets import load_preset  # noqa: E402
from flexjoint.model.scenario import ScenarioError  # noqa: E402
from flexjoint.status import Status  # noqa: E402

CASE42A = "case42a_max_payload_least_effort"
CASE42B = "case42b_max_payload_least_vibration"

_memo: dict = {}


def solved(name, **kw):
    """max_payload_direct of a preset (with optional Scenario.replace fields), memoised."""
    fields = kw.pop("fields", {})
    key = (name, tuple(sorted(fields.items())), tuple(sorted(kw.items())))
    if key not in _memo:
        scenario = load_preset(name)
        if fields:
            scenario = scenario.replace(**fields)
        _memo[key] = max_payload_direct(scenario, **kw)
    return _memo[key]


# -- the hand-written dynamics ---------------------------------------------------------------
def _f(x, u, mp, scenario):
    f = direct._dynamics_function()
    return np.asarray(f(x, u, mp, direct._arm_vector(scenario))).ravel()


def test_dynamics_match_symbolic_derivation(compiled):
    """Hand-written eq. 29 in CasADi = the lead's sympy-derived kernel, at random points."""
    from flexjoint.model.kernels import param_vector

    rng = np.random.default_rng(7)
    base = load_preset("vertical_plane_demo")  # g = 9.81: gravity terms are exercised
    for _ in range(5):
        s = base.replace(L=tuple(rng.uniform(0.5, 1.5, 2)), m=tuple(rng.uniform(1, 3, 2)),
                         I=tuple(rng.uniform(0.05, 0.3, 2)), Lc=(0.4, 0.3),
                         J=tuple(rng.uniform(0.5, 3, 2)), k=tuple(rng.uniform(1e3, 2e4, 2)))
        mp = float(rng.uniform(0, 10))
        x = rng.normal(size=8) * np.array([1, 2, 1, 2, 0.02, 1, 0.02, 1])
        u = rng.uniform(-100, 100, 2)
        Y = np.concatenate([x, rng.normal(size=8)])[:, None]
        out = compiled["flex"].rhs(Y, u[:, None], param_vector(s.replace(payload=mp)))
        F = out[0] if isinstance(out, tuple) else out  # the kernel returns a 1-tuple (F,)
        ref = np.asarray(F)[:8, 0]
        np.testing.assert_allclose(_f(x, u, mp, s), ref, rtol=1e-10, atol=1e-9)


def test_static_equilibrium_with_gravity():
    """At rest with the static deflection x5 = −G1/k1, x7 = −G2/k2 and u = G, nothing moves."""
    s = load_preset("vertical_plane_demo")
    mp, th1, th3 = 3.0, 0.7, -1.1
    a4 = s.m[0] * s.Lc[0] + (s.m[1] + mp) * s.L[0]
    a5 = s.m[1] * s.Lc[1] + mp * s.L[1]
    G1 = s.g * (a4 * np.cos(th1) + a5 * np.cos(th1 + th3))
    G2 = s.g * a5 * np.cos(th1 + th3)
    x5, x7 = -G1 / s.k[0], -G2 / s.k[1]
    x = np.array([th1 - x5, 0, th3 - x7, 0, x5, 0, x7, 0])
    np.testing.assert_allclose(_f(x, np.array([G1, G2]), mp, s), 0, atol=1e-10)


# -- case 4-2 maximum payload ----------------------------------------------------------------
def test_case42_max_payload():
    """Feasibility limit ≈ 12.04 kg (paper: 11.3 kg by the indirect search)."""
    r = solved(CASE42A)
    assert r.success, r.message
    assert r.status is Status.CONVERGED and r.solver_status == "Solve_Succeeded"
    assert r.message.startswith("converged: ")
    assert 11.5 <= r.payload <= 12.5
    assert r.payload == pytest.approx(12.0403, abs=2e-3)
    assert r.scheme == "hermite-simpson" and r.intervals == 100
    assert r.t.shape == (101,) and r.x.shape == (8, 101) and r.u.shape == (2, 101)
    assert r.x_mid.shape == (8, 100) and r.u_mid.shape == (2, 100)
    # RK45 (rtol 1e-10) from every node under the NLP torque interpolant: at N = 100 the
    # mismatch is ~1e-5 rad in the angles and ~2e-3 rad/s in the rates (at the switches of
    # the bang-bang torque); it falls ~8× per mesh doubling.
    angles = r.defect_by_state[[0, 2, 4, 6]]
    rates = r.defect_by_state[[1, 3, 5, 7]]
    assert angles.max() < 5e-5
    assert rates.max() < 5e-3
    assert r.max_defect == pytest.approx(r.defect_by_state.max())
    assert "maximum payload" in r.message


def test_defect_converges_and_payload_stable_under_refinement():
    coarse, fine = solved(CASE42A), solved(CASE42A, intervals=200)
    assert fine.success
    assert fine.max_defect < coarse.max_defect / 4
    assert fine.max_defect < 5e-4
    assert fine.payload == pytest.approx(coarse.payload, rel=1e-4)


def test_schemes_agree_at_fine_meshes():
    """Trapezoidal N = 400 and Hermite–Simpson N = 200 agree within 1 % (in fact ~1e-4)."""
    hs = solved(CASE42A, intervals=200)
    tr = solved(CASE42A, intervals=400, scheme="trapezoidal")
    assert hs.success and tr.success
    assert tr.u_mid is None and tr.x_mid is None
    assert tr.payload == pytest.approx(hs.payload, rel=0.01)
    assert tr.payload == pytest.approx(hs.payload, rel=1e-3)


def test_trajectory_meets_bounds_and_boundary_conditions():
    s = load_preset(CASE42A)
    r = solved(CASE42A)
    tau = np.asarray(s.tau_s)[:, None]
    assert np.all(np.abs(r.u) <= tau * (1 + 1e-6))
    assert np.all(np.abs(r.u_mid) <= tau * (1 + 1e-6))
    np.testing.assert_allclose(r.u_lower, -tau * np.ones_like(r.u))
    np.testing.assert_allclose(r.u_upper, tau * np.ones_like(r.u))
    # rest at both ends, motor angle = link angle (g = 0: no static deflection)
    for node, q in ((0, s.start_joints()), (-1, s.end_joints())):
        np.testing.assert_allclose(r.link_angles[:, node], q, atol=1e-8)
        np.testing.assert_allclose(r.x[[1, 3, 4, 5, 6, 7], node], 0, atol=1e-8)
    assert r.t[0] == 0 and r.t[-1] == pytest.approx(s.tf)


def test_speed_dependent_bounds_case41():
    """Case 4-1 bounds (eq. 36 on the motor speeds x2, x4), k = 1e4: bounds hold at the nodes."""
    s = load_preset("case41a_least_effort")
    r = solved("case41a_least_effort")
    assert r.success, r.message
    assert 9.0 < r.payload < 12.0
    tau = np.asarray(s.tau_s)[:, None]
    omega = np.vstack([r.x[1], r.x[3]])
    drop = tau / np.asarray(s.omega_s)[:, None] * omega
    np.testing.assert_allclose(r.u_lower, -tau - drop)
    np.testing.assert_allclose(r.u_upper, tau - drop)
    assert np.all(r.u >= r.u_lower - 1e-6 * tau)
    assert np.all(r.u <= r.u_upper + 1e-6 * tau)
    # the speed line binds somewhere (otherwise this test would not test eq. 36)
    assert np.max(np.abs(drop)) > 10.0


def test_gravity_rest_states_carry_static_deflection():
    """With g > 0 the end states hold x5 = −G1/k1, x7 = −G2/k2 at the found payload."""
    s = load_preset("vertical_plane_demo")
    r = solved("vertical_plane_demo")
    assert r.success, r.message
    mp = r.payload
    a4 = s.m[0] * s.Lc[0] + (s.m[1] + mp) * s.L[0]
    a5 = s.m[1] * s.Lc[1] + mp * s.L[1]
    for node, (th1, th3) in ((0, s.start_joints()), (-1, s.end_joints())):
        G1 = s.g * (a4 * np.cos(th1) + a5 * np.cos(th1 + th3))
        G2 = s.g * a5 * np.cos(th1 + th3)
        assert r.x[4, node] == pytest.approx(-G1 / s.k[0], abs=1e-9)
        assert r.x[6, node] == pytest.approx(-G2 / s.k[1], abs=1e-9)
        np.testing.assert_allclose(r.link_angles[:, node], (th1, th3), atol=1e-8)


def test_weights_do_not_change_the_maximum_payload():
    """Both case 4-2 presets (least effort, least vibration): one maximum payload."""
    a, b = solved(CASE42A), solved(CASE42B)
    assert a.success and b.success
    assert b.payload == pytest.approx(a.payload, rel=1e-6)


@pytest.mark.slow
def test_infeasible_even_with_no_payload():
    r = solved(CASE42A, fields={"tf": 0.2})
    assert not r.success
    assert r.status is Status.INFEASIBLE
    assert r.payload == 0.0
    assert r.message.startswith("infeasible: even with no payload the torque bounds cannot move the arm")
    assert "tf = 0.2 s" in r.message


# -- feasibility at a fixed payload ----------------------------------------------------------
def test_feasible_direct_both_sides_of_the_limit():
    s = load_preset(CASE42A)
    below = feasible_direct(s.replace(payload=5.0))
    assert below.success and below.status is Status.CONVERGED and below.payload == 5.0
    assert below.message.startswith("converged: the arm carries 5 kg")
    assert np.all(np.abs(below.u) <= np.asarray(s.tau_s)[:, None] * (1 + 1e-6))
    above = feasible_direct(s.replace(payload=20.0), intervals=50)
    assert not above.success
    assert above.status is Status.INFEASIBLE and above.payload == 20.0
    assert above.solver_status == "Infeasible_Problem_Detected"
    assert above.message.startswith("infeasible: no torque history within the bounds carries 20 kg")


# -- the independent defect check ------------------------------------------------------------
def test_defect_check_sees_a_corrupted_node():
    s = load_preset(CASE42A)
    r = solved(CASE42A)
    X = r.x.copy()
    X[4, 50] += 1e-3  # joint-1 deflection at node 50
    d = interval_defects(s, r.scheme, r.t, X, r.u, r.u_mid, r.payload)
    assert abs(d[4, 49]) == pytest.approx(1e-3, rel=0.05)  # mismatch arriving at node 50
    assert np.abs(d[:, 50]).max() > 1e-3                  # and the interval leaving it


# -- inputs ----------------------------------------------------------------------------------
def test_bad_options_raise_value_error():
    s = load_preset(CASE42A)
    with pytest.raises(ValueError, match="scheme"):
        max_payload_direct(s, scheme="euler")
    with pytest.raises(ValueError, match="intervals"):
        max_payload_direct(s, intervals=1)
    # the payload is the scenario's: an invalid one is refused when the scenario is varied
    with pytest.raises(ScenarioError, match="payload") as err:
        s.replace(payload=-1.0)
    assert err.value.field == "payload.mass"
    with pytest.raises(ScenarioError) as err:
        s.with_values({"payload.mass": -1.0})
    assert err.value.field == "payload.mass"
    with pytest.raises(TypeError):
        feasible_direct(s, 5.0)  # no payload argument any more


def test_missing_casadi_tells_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(ImportError, match=r"pip install -e '\.\[direct\]'"):
        direct._casadi()


def test_warm_start_reproduces_the_payload():
    cold = solved(CASE42A)
    warm = max_payload_direct(load_preset(CASE42A), warm=cold)
    assert warm.success
    assert warm.iterations <= cold.iterations
    assert warm.payload == pytest.approx(cold.payload, rel=1e-6)


def test_coarse_mesh_for_a_stiff_joint_is_said():
    """k = 1e6 (rigid limit): ω ≈ 760 rad/s, far too fast for 50 intervals in 1 s."""
    r = solved(CASE42A, fields={"k": (1e6, 1e6)}, intervals=50, scheme="trapezoidal")
    assert r.success
    assert 11.5 < r.payload < 12.5
    assert "use more intervals" in r.message
    assert "use more intervals" not in solved(CASE42A).message


# -- the second method for the paper's figures (Figs. 5–8) -------------------------------------
@pytest.mark.parametrize("name", ["case41a_least_effort", "case41b_least_vibration"])
def test_optimal_direct_reproduces_the_indirect_solution(name):
    """The paper's cost minimised by IPOPT on 200 Hermite–Simpson intervals gives the motion the
    indirect method (Pontryagin + collocation) finds: torques within 1 % of their peak, every
    state within 1 % of its peak, the cost within 0.1 % (case 4-1 without the eq. 24 ramps;
    measured: 0.06 % / 0.7 % of the peak torque, states ≤ 0.22 %, cost −0.003 % / −0.02 %)."""
    from flexjoint.solvers.direct import optimal_direct
    from flexjoint.solvers.solve import solve

    sc = load_preset(name).replace(ramp=0.0)
    s = solve(sc)
    d = optimal_direct(sc, intervals=200)
    assert s.success and d.success, (s.message, d.message)
    u = np.vstack([np.interp(d.t, s.t, row) for row in s.u])
    x = np.vstack([np.interp(d.t, s.t, row) for row in s.x])
    assert np.max(np.abs(u - d.u)) <= 0.01 * np.max(np.abs(s.u))
    peaks = np.max(np.abs(s.x), axis=1)
    assert np.all(np.max(np.abs(x - d.x), axis=1) <= 0.01 * peaks)
    assert abs(d.cost - s.cost["total"]) <= 1e-3 * s.cost["total"]
    # the page's summary of the same comparison
    diff = direct.trajectory_difference(s, d)
    assert diff["torque_max"] == pytest.approx(np.max(np.abs(u - d.u)))
    assert diff["state_rel"] == pytest.approx(np.max(np.max(np.abs(x - d.x), axis=1) / peaks))
    assert diff["cost_rel"] == pytest.approx(d.cost / s.cost["total"] - 1)
    # the weights matter: least vibration has the smaller deflection rate x6 (Fig. 6)
    if name == "case41b_least_vibration":
        effort = optimal_direct(load_preset("case41a_least_effort").replace(ramp=0.0), intervals=200)
        assert np.max(np.abs(d.x[5])) < np.max(np.abs(effort.x[5]))
