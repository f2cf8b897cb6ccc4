"""Single solves (flexjoint.solvers.solve): Jacobian, costates, optimality, residuals, limits, failure paths.

Every numerical claim is checked against an independent recomputation with an explicit tolerance:
finite differences of the right-hand side and of a Hamiltonian assembled here, the collocation
residual recomputed from the solution's spline, the states re-integrated forward under the solved
torques, the rigid arm as the stiff limit, and hand formulas for the static (gravity) states.
Solves are shared through the session fixtures of ``conftest.py``.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexjoint.model.derivation import PARAM_NAMES
from flexjoint.model.kernels import param_vector, saturate
from flexjoint.solvers.solve import (CODE_MESSAGES, CODE_STATUS, ControlLaw, _Problem, boundary_states, code_message,
                                     solve, static_torque)
from flexjoint.status import Status

CASE_A, CASE_B = "case41a_least_effort", "case41b_least_vibration"
RAMP = 0.05


@pytest.fixture(scope="session")
def solved_with(solved, memoised):
    """``solved_with(name, fields, **solve_kwargs)`` — :func:`solve` of a preset varied by
    ``Scenario.replace(**fields)`` (the one way to vary a scenario), memoised for the session;
    without ``fields`` it is the shared ``solved`` fixture of ``conftest.py``."""
    varied = memoised(lambda sc, fields, **kw: solve(sc.replace(**dict(fields)), **kw))

    def get(name, fields=None, **kw):
        if not fields:
            return solved(name, **kw)
        return varied(name, fields=tuple(sorted(fields.items())), **kw)

    return get


# ----------------------------------------------------------------------------------------------
# helpers: random nodes, finite differences, an independently assembled Hamiltonian
# ----------------------------------------------------------------------------------------------
def _scenario_params(preset, bounds, payload=1.5):
    """Gravity on and every weight non-zero, so no term of the right-hand side is switched off."""
    sc = preset("vertical_plane_demo", bounds=bounds, W1=(1.0, 2.0, 3.0, 4.0), W2=(0.5, 1.5, 100.0, 80.0),
                payload=payload)
    return sc, param_vector(sc)


def _random_nodes(n, m, seed, costate_scale):
    """Plausible states (angles, speeds, small deflections) and costates large enough that roughly
    half of the unconstrained torques u* = (x14 − x10)/(r J) lie beyond ±τs."""
    rng = np.random.default_rng(seed)
    h = n // 2
    Y = np.empty((n, m))
    if h == 8:
        scale = np.array([2.0, 3.0, 2.0, 3.0, 0.01, 0.5, 0.01, 0.5])
    else:
        scale = np.array([2.0, 3.0, 2.0, 3.0])
    Y[:h] = rng.uniform(-1, 1, (h, m)) * scale[:, None]
    Y[h:] = rng.normal(0.0, costate_scale, (h, m))
    return Y


def _fd_columns(fun, Y, rel=1e-6):
    """Central differences of a column-wise function: J[i, j, k] = ∂fun_i/∂Y_j at node k."""
    n, m = Y.shape
    out = None
    for j in range(n):
        step = rel * (1.0 + np.abs(Y[j]))
        Yp, Ym = Y.copy(), Y.copy()
        Yp[j] += step
        Ym[j] -= step
        col = (fun(Yp) - fun(Ym)) / (2 * step)
        if out is None:
            out = np.empty((col.shape[0], n, m))
        out[:, j, :] = col
    return out


def _stable_nodes(prob, Y, margin=1e-2, rel=1e-6):
    """Nodes whose active bound set cannot change under the finite-difference steps (|u* − U| > margin)."""
    u_star, _, lo, hi, _, _ = prob.control(Y, prob.p)
    ok = np.all((np.abs(u_star - lo) > margin) & (np.abs(u_star - hi) > margin), axis=0)
    active = np.any((u_star <= lo) | (u_star >= hi), axis=0)
    return ok, active


def _hamiltonian(K, p, Y, u):
    """H = L + ψᵀ f assembled here: f from rows 0..h-1 of the rhs kernel, L = ½(Σ r u² + Σ w x²)."""
    h = K.n // 2
    pv = dict(zip(PARAM_NAMES, p))
    r = np.array([pv["r1"], pv["r2"]])[:, None]
    w = np.array([pv[f"w{i}"] for i in range(1, h + 1)])[:, None]
    x, psi = Y[:h], Y[h:]
    f = K.rhs(Y, u, p)[0][:h]
    L = 0.5 * (np.sum(r * u * u, axis=0) + np.sum(w * x * x, axis=0))
    return L + np.sum(psi * f, axis=0)


def _problem(model, kind, p, law=ControlLaw(), tf=1.0, interval=None):
    return _Problem(model, kind, p, None, None, law, tf, None, interval=interval)


def _rel_err(a, b):
    """Element error scaled by the size of each row of ``b`` at each node (entries of one row mix units)."""
    scale = np.maximum(1.0, np.max(np.abs(b), axis=1, keepdims=True))
    return np.max(np.abs(a - b) / scale)


# ----------------------------------------------------------------------------------------------
# analytic Jacobian against finite differences
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["flexible", "rigid"])
@pytest.mark.parametrize("kind", ["constant", "speed"])
@pytest.mark.parametrize("law", ["optimal", "eq24"])
def test_total_jacobian_equals_finite_differences(compiled, preset, model, kind, law):
    """fun_jac = d fun/dY by central differences (step 1e-6 (1 + |Y|)) to 1e-6 of each row's size,
    at 60 random nodes of which ≥ 10 have a torque on its bound and ≥ 10 have none. With the eq. 24 law
    the BVP runs on [t1, t2] and keeps the optimal law there, so the same identity must hold."""
    sc, p = _scenario_params(preset, kind)
    if law == "eq24":
        ctrl = ControlLaw(ramp=RAMP, u0=np.zeros(2), uf=np.zeros(2), u11=np.array([60.0, -20.0]),
                          u12=np.array([-40.0, 15.0]))
        prob = _problem(model, kind, p, ctrl, interval=(RAMP, 1.0 - RAMP))
    else:
        prob = _problem(model, kind, p)
    n = prob.n
    Y = _random_nodes(n, 60, seed=11, costate_scale=1.0 if model == "flexible" else 3.0)
    t = np.linspace(*prob.interval, Y.shape[1])
    stable, active = _stable_nodes(prob, Y)
    torque_active = active & stable
    assert torque_active.sum() >= 10 and (~active & stable).sum() >= 10
    analytic = prob.fun_jac(t, Y)
    fd = _fd_columns(lambda Z: prob.fun(t, Z), Y)
    assert _rel_err(fd[:, :, stable], analytic[:, :, stable]) <= 1e-6
    if kind == "speed" and model == "flexible":
        # the clipped torque's own state derivative: U+ = τ1 − (τ1/ω1) x2 makes ∂x2'/∂x2 = −τ1/(ω1 J1)
        pv = dict(zip(PARAM_NAMES, p))
        u_star, _, lo, hi, _, _ = prob.control(Y, p)
        clip1 = stable & ((u_star[0] >= hi[0]) | (u_star[0] <= lo[0]))
        assert clip1.sum() >= 5
        np.testing.assert_allclose(analytic[1, 1, clip1], -pv["tau1"] / (pv["om1"] * pv["J1"]), rtol=1e-12)


def test_ramp_torque_is_prescribed_and_contributes_no_derivative(compiled, preset):
    """eq. 24: on [0, t1] U = U0 + (U11 − U0) t/t1, on [t2, tf] U = U12 + (Uf − U12)(t − t2)/(tf − t2),
    independent of the unknowns (zero torque derivative); between them the clipped optimal law."""
    _, p = _scenario_params(preset, "speed")
    u0, uf, u11, u12 = np.array([5.0, -3.0]), np.array([-2.0, 4.0]), np.array([60.0, -20.0]), np.array([-40.0, 15.0])
    prob = _problem("flexible", "speed", p, ControlLaw(ramp=0.1, u0=u0, uf=uf, u11=u11, u12=u12))
    t = np.array([0.0, 0.05, 0.5, 0.95, 1.0])
    Y = _random_nodes(16, t.size, seed=3, costate_scale=1.0)
    u, u_star, lo, hi, du = prob.torques(t, Y, with_jacobian=True)
    np.testing.assert_allclose(u[:, 0], u0, atol=1e-12)
    np.testing.assert_allclose(u[:, 1], u0 + (u11 - u0) * 0.5, atol=1e-12)
    np.testing.assert_allclose(u[:, 3], u12 + (uf - u12) * 0.5, atol=1e-12)
    np.testing.assert_allclose(u[:, 4], uf, atol=1e-12)
    np.testing.assert_allclose(u[:, 2], saturate(u_star, lo, hi)[0][:, 2], atol=1e-12)
    assert np.all(du[:, :, [0, 1, 3, 4]] == 0.0) and np.any(du[:, :, 2] != 0.0)


# ----------------------------------------------------------------------------------------------
# costate equations
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["flexible", "rigid"])
def test_costate_rhs_is_minus_dH_dx_at_fixed_torque(compiled, preset, model):
    """Rows h..2h−1 of the rhs kernel = −∂H/∂x by central differences of H = L + ψᵀ f built here
    (f from rows 0..h−1 of the kernel, L from the weights), gravity and all weights on; 1e-6 relative."""
    K = compiled["flex" if model == "flexible" else "rigid"]
    _, p = _scenario_params(preset, "constant")
    h = K.n // 2
    Y = _random_nodes(K.n, 20, seed=5, costate_scale=1.0)
    u = np.random.default_rng(6).uniform(-100, 100, (2, Y.shape[1]))
    grad = _fd_columns(lambda Z: _hamiltonian(K, p, Z, u)[None, :], Y)[0, :h]
    costate_rhs = K.rhs(Y, u, p)[0][h:]
    scale = np.maximum(1.0, np.abs(costate_rhs))
    assert np.max(np.abs(costate_rhs + grad) / scale) <= 1e-6


@pytest.mark.parametrize("kind", ["constant", "speed"])
def test_costate_rhs_is_minus_gradient_of_minimised_hamiltonian(compiled, preset, kind):
    """Pontryagin with the saturated law: ψ' = −∂H°/∂x, H°(x, ψ) = H(x, sat(u*(x, ψ), U±(x)), ψ).

    Where no torque is clipped this is the fixed-torque identity (∂H/∂u = 0). Where a torque sits on
    a *state-dependent* bound (eq. 36, U± depends on the motor speed) the condition gains
    (∂H/∂u)(∂U±/∂x) — the multiplier of the mixed state–control constraint. Checked on the solver's
    own right-hand side (``_Problem.fun``) at random nodes with bounds active, 1e-6 relative.
    """
    _, p = _scenario_params(preset, kind)
    prob = _problem("flexible", kind, p)
    Y = _random_nodes(16, 60, seed=21, costate_scale=1.0)
    t = np.linspace(0.0, 1.0, Y.shape[1])
    stable, active = _stable_nodes(prob, Y)
    assert (stable & active).sum() >= 10

    def h_min(Z):
        u = prob.torques(t, Z)[0]
        return _hamiltonian(prob.K, p, Z, u)[None, :]

    grad = _fd_columns(h_min, Y)[0, :8]
    rhs = prob.fun(t, Y)[8:]
    err = np.abs(rhs + grad) / np.maximum(1.0, np.abs(rhs))
    assert np.max(err[:, stable]) <= 1e-6, (
        f"costate rows {sorted({int(i) + 9 for i in np.nonzero(err[:, stable] > 1e-6)[0]})} miss −∂H°/∂x at "
        f"{int(np.sum(np.any(err[:, stable] > 1e-6, axis=0)))} of {int(stable.sum())} nodes "
        f"(max rel. error {np.max(err[:, stable]):.2e})")


# ----------------------------------------------------------------------------------------------
# optimality on converged solutions
# ----------------------------------------------------------------------------------------------
OPTIMALITY_CASES = [   # (preset, Scenario.replace fields, solve keyword arguments)
    (CASE_A, {}, {"modified_law": False}),                         # no bound active
    ("case42a_max_payload_least_effort", {"payload": 10.0}, {}),   # constant bounds active
    ("table1_base", {"payload": 5.0}, {}),                         # speed–torque bounds active
]


@pytest.mark.parametrize("name,fields,kw", OPTIMALITY_CASES, ids=["case41a", "case42a-10kg", "table1-5kg"])
def test_dH_du_vanishes_where_bounds_inactive(solved_with, name, fields, kw):
    """On a converged solution: where U− < u* < U+, u = u* and ∂H/∂u = 0 (central differences of H,
    to 1e-7 of r|u| + |ψ|/J); where a bound is active, u equals it and ∂H/∂u has the sign that makes
    the bound the minimiser of H (≤ 0 on U+, ≥ 0 on U−)."""
    s = solved_with(name, fields, **kw)
    assert s.success, s.message
    assert s.payload == fields.get("payload", s.payload)  # the payload solved is the scenario's
    prob = s.sol.prob
    Y = np.vstack([s.x, s.costate])
    inside = (s.t >= prob.interval[0]) & (s.t <= prob.interval[1])
    pv = dict(zip(PARAM_NAMES, prob.p))
    dHdu = np.empty_like(s.u)
    for i in range(2):
        d = np.zeros_like(s.u)
        d[i] = 1e-3
        dHdu[i] = (_hamiltonian(prob.K, prob.p, Y, s.u + d) - _hamiltonian(prob.K, prob.p, Y, s.u - d)) / 2e-3
    free = (s.u_star > s.u_lower) & (s.u_star < s.u_upper) & inside
    hi, lo = (s.u_star >= s.u_upper) & inside, (s.u_star <= s.u_lower) & inside
    for i, (r, J) in enumerate(((pv["r1"], pv["J1"]), (pv["r2"], pv["J2"]))):
        scale = r * np.abs(s.u[i]) + np.max(np.abs(s.costate), axis=0) / J + 1.0
        assert np.all(s.u[i, free[i]] == s.u_star[i, free[i]])
        assert np.max(np.abs(dHdu[i, free[i]]) / scale[free[i]]) <= 1e-7
        assert np.all(s.u[i, hi[i]] == s.u_upper[i, hi[i]]) and np.all(s.u[i, lo[i]] == s.u_lower[i, lo[i]])
        assert np.all(dHdu[i, hi[i]] <= 1e-7 * scale[hi[i]]) and np.all(dHdu[i, lo[i]] >= -1e-7 * scale[lo[i]])
    if name != CASE_A:
        assert hi.sum() + lo.sum() >= 10, "this case is meant to have active bounds"


# ----------------------------------------------------------------------------------------------
# converged solves: boundary conditions and collocation residual, recomputed
# ----------------------------------------------------------------------------------------------
def _rest_state(joints_deg):
    th1, th3 = np.deg2rad(joints_deg)
    return np.array([th1, 0.0, th3, 0.0, 0.0, 0.0, 0.0, 0.0])   # g = 0: no static deflection


@pytest.mark.parametrize("name", [CASE_A, CASE_B])
def test_converged_solve_meets_the_16_boundary_conditions(solved, preset, name):
    """Case 4-1 presets (eq. 24 law on): converged (code 0), all 16 BCs (8 at each end, eq. 37) to ≤ 1e-6,
    recomputed from the joint angles of the preset in degrees."""
    s = solved(name)
    sc = preset(name)
    assert s.success and s.status is Status.CONVERGED and s.code == 0, s.message
    assert s.message == code_message(0) and s.message.startswith("converged: ")
    assert s.bc_residual <= 1e-6
    assert np.max(np.abs(s.x[:, 0] - _rest_state(sc.start.joints_deg))) <= 1e-6
    assert np.max(np.abs(s.x[:, -1] - _rest_state(sc.end.joints_deg))) <= 1e-6
    assert s.t[0] == 0.0 and s.t[-1] == sc.tf


@pytest.mark.parametrize("name", [CASE_A, CASE_B])
@pytest.mark.parametrize("modified_law", [False, True])
def test_collocation_residual_recomputed(solved, preset, name, modified_law):
    """The relative residual (S' − f)/(1 + |f|) of the solution spline S, recomputed here with the
    5-point Lobatto rule on every mesh interval: its RMS is ≤ tol (1e-3) and equals the reported
    ``collocation_residual`` to 1e-9; pointwise at a random point of every interval it is ≤ 3 tol
    (measured ≤ 1.9e-3), and at the mesh nodes ≤ 1e-9 (collocation)."""
    s = solved(name, modified_law=modified_law)
    assert s.success, s.message
    tol = preset(name).tol
    bvp, prob = s.sol.bvp, s.sol.prob
    x = bvp.x
    S, dS = bvp.sol, bvp.sol.derivative()

    def rel(tt):
        f = prob.fun(tt, S(tt))
        return (dS(tt) - f) / (1.0 + np.abs(f))

    h = np.diff(x)
    mid, off = x[:-1] + h / 2, h / 2 * np.sqrt(3 / 7)
    r0, r1, r2 = (np.sum(rel(tt) ** 2, axis=0) for tt in (mid, mid + off, mid - off))
    rms = np.sqrt(0.5 * (32 / 45 * r0 + 49 / 90 * (r1 + r2)))
    assert np.max(rms) <= tol
    assert abs(np.max(rms) - s.collocation_residual) <= 1e-9 * tol
    pointwise = rel(x[:-1] + h * np.random.default_rng(0).uniform(0, 1, h.size))
    assert np.max(np.abs(pointwise)) <= 3 * tol
    assert np.max(np.abs(rel(x))) <= 1e-9


@pytest.mark.parametrize("name", [CASE_A, CASE_B])
def test_solved_torques_drive_the_arm_to_the_end_state(solved, preset, name):
    """Independent of the collocation: integrate the 8 state equations forward from x0 (DOP853,
    rtol 1e-9) under the solution's torque history (eq. 24 ramps included); the end state is met to
    ≤ 1e-3 (measured ~1e-5) and the path stays within 1e-3 of the solution."""
    s = solved(name)
    sc = preset(name)
    traj, prob = s.sol, s.sol.prob
    x0, xf = boundary_states(sc)

    def f(t, x):
        Y = traj.sol(np.array([t])).copy()
        u = prob.torques(np.array([t]), Y)[0]
        Y[:8, 0] = x
        return prob.K.rhs(Y, u, prob.p)[0][:8, 0]

    r = solve_ivp(f, (0.0, sc.tf), x0, method="DOP853", rtol=1e-9, atol=1e-11, max_step=0.01)
    assert r.success
    assert np.max(np.abs(r.y[:, -1] - xf)) <= 1e-3
    assert np.max(np.abs(r.y - traj.sol(r.t)[:8])) <= 1e-3


# ----------------------------------------------------------------------------------------------
# the rigid limit
# ----------------------------------------------------------------------------------------------
def test_stiff_joints_approach_the_rigid_arm(solved_with, solved_rigid):
    """k = 1e6 N·m/rad (table 1, no ramps) against solve_rigid: link angles within 1e-3 rad
    (measured 2.1e-4), torques within 1 % of their peak (measured 0.41 %), effort within 0.1 %
    (measured 0.004 %). The flexible solve takes ~5 s here (4781 mesh nodes)."""
    flex = solved_with("table1_base", {"k": (1e6, 1e6)})
    rigid = solved_rigid("table1_base")
    assert flex.success and rigid.success
    assert flex.stiffness == (1e6, 1e6) and flex.scenario.k == (1e6, 1e6)
    np.testing.assert_array_equal(flex.t, rigid.t)
    assert np.max(np.abs(flex.link_angles - rigid.link_angles)) <= 1e-3
    peak = np.max(np.abs(rigid.u), axis=1)
    assert np.all(np.max(np.abs(flex.u - rigid.u), axis=1) <= 0.01 * peak)
    assert abs(flex.cost["effort"] - rigid.cost["effort"]) <= 1e-3 * rigid.cost["effort"]
    assert max(flex.peak_deflection) <= 1e-3


# ----------------------------------------------------------------------------------------------
# case 4-1: least vibration against least effort (paper Figs. 5-8)
# ----------------------------------------------------------------------------------------------
def test_least_vibration_weights_cut_peak_deflections_without_ramps(solved):
    """Unmodified law: the least-vibration weights cut every peak |x5|, |x7|, |x6|, |x8| by ≥ 20 %
    (measured 24.5 %, 25.5 %, 25.4 %, 25.9 %) and the RMS of x5..x8 by ≥ 60 % (measured 69 %)."""
    a, b = solved(CASE_A, modified_law=False), solved(CASE_B, modified_law=False)
    assert a.success and b.success
    for pa, pb in zip(a.peak_deflection + a.peak_deflection_rate, b.peak_deflection + b.peak_deflection_rate):
        assert pb <= 0.8 * pa
    assert b.vibration_rms <= 0.4 * a.vibration_rms


def test_least_vibration_weights_with_the_eq24_law_as_printed(solved):
    """Both presets with the paper's single re-solve of eq. 24 (``ramp_passes=1``): the RMS of x5..x8
    falls by ≥ 25 % (measured 31 %: 0.0905 → 0.0621). The *peaks* are not all reduced (measured
    |x5| 0.385° → 0.419°, +9 %; |x6| +20 %; |x7| −4 %; |x8| −0.4 %): the re-solve's optimal torque
    jumps at t1 (u1: 81.4 → 61.8 N·m in (b); largest jumps 11.1 and 24.5 N·m), so this test asserts
    only the RMS — and that the jumps are there."""
    a, b = solved(CASE_A, ramp_passes=1), solved(CASE_B, ramp_passes=1)
    assert a.success and b.success and a.law.ramp == b.law.ramp == RAMP
    assert a.ramp_passes_done == b.ramp_passes_done == 1
    assert b.vibration_rms <= 0.75 * a.vibration_rms
    assert min(a.ramp_jump, b.ramp_jump) > 5.0


def test_shipped_case41_presets_meet_the_papers_fig5_claim(solved, preset):
    """The shipped presets, as they are (eq. 24 re-solved until the torque is continuous, the
    default): every peak deflection of (b) least vibration is below that of (a) least effort — the
    paper's Fig. 5 claim, which the single re-solve as printed breaks for |x5| (see above).
    Measured: |x5| 0.4026° → 0.3668°, |x7| 0.2557° → 0.2271°; the jumps end at 0.031 and 0.023 N·m
    after 3 and 4 re-solves with Anderson mixing (plain re-solving: 4 and 9; limit 1e-3 τs = 0.104 N·m)."""
    a, b = solved(CASE_A), solved(CASE_B)
    assert a.success and b.success
    for s in (a, b):
        assert s.scenario.ramp_passes == 20 and 1 < s.ramp_passes_done < 20
        assert s.ramp_jump <= 1e-3 * min(s.scenario.tau_s)
    assert all(pb < pa for pa, pb in zip(a.peak_deflection, b.peak_deflection))
    assert b.vibration_rms <= 0.75 * a.vibration_rms


@pytest.mark.parametrize("name,cut", [(CASE_A, 0.4), (CASE_B, 0.2)])
def test_eq24_torque_starts_and_ends_at_equilibrium(solved, name, cut):
    """g = 0: the torque is 0 at t0 and tf (≤ 1e-12 N·m) where the unmodified law jumps (> 10 N·m);
    on [0, t1] it is the straight line to U(t1) of the first pass. The larger peak deflection rate
    on [0, t1] falls by ≥ ``cut`` (measured (a) 0.402 → 0.182 rad/s, −55 %; (b) 0.300 → 0.219, −27 %).
    Case (a) also cuts each joint by ≥ 40 % (x6 −55 %, x8 −60 %); in case (b) joint 2's peak rate
    on [0, t1] rises slightly (0.0527 → 0.0576 rad/s), so only the larger one is asserted there."""
    s = solved(name, ramp_passes=1)
    first = s.first_pass
    assert s.success and first is not None and first.success
    assert np.max(np.abs(s.u[:, 0])) <= 1e-12 and np.max(np.abs(s.u[:, -1])) <= 1e-12
    assert np.max(np.abs(first.u[:, 0])) > 10.0
    ramp = s.t < RAMP
    u11 = np.array([np.interp(RAMP, first.t, first.u[j]) for j in range(2)])
    np.testing.assert_allclose(s.u[:, ramp], u11[:, None] * s.t[ramp] / RAMP, atol=1e-9)
    on = s.t <= RAMP
    on_first = first.t <= RAMP
    mod = np.max(np.abs(s.x[[5, 7]][:, on]), axis=1)
    unmod = np.max(np.abs(first.x[[5, 7]][:, on_first]), axis=1)
    assert mod.max() <= (1 - cut) * unmod.max()
    if name == CASE_A:
        assert np.all(mod <= 0.6 * unmod)


def _hand_gravity(sc, theta1, theta3, payload):
    """G of eq. 27 from the a4, a5 of eq. 28, typed in here (g along −y)."""
    m1, m2 = sc.m
    L1, L2 = sc.L
    Lc1, Lc2 = sc.Lc
    a4 = m1 * Lc1 + (m2 + payload) * L1
    a5 = m2 * Lc2 + payload * L2
    return np.array([sc.g * (a4 * np.cos(theta1) + a5 * np.cos(theta1 + theta3)),
                     sc.g * a5 * np.cos(theta1 + theta3)])


def test_gravity_rest_states_carry_the_static_deflection(compiled, preset):
    """vertical_plane_demo: x5 = −G1/k1, x7 = −G2/k2 and motor angle = link angle − deflection
    (hand G, 1e-12), and each rest state is an equilibrium of eq. 29 under U = G (|x'| ≤ 1e-9)."""
    sc = preset("vertical_plane_demo")
    x0, xf = boundary_states(sc)
    K = compiled["flex"]
    p = param_vector(sc)
    for x, q in ((x0, sc.start_joints()), (xf, sc.end_joints())):
        G = _hand_gravity(sc, q[0], q[1], sc.payload)
        assert abs(G[0]) > 1.0  # a real gravity load
        np.testing.assert_allclose(x[[4, 6]], -G / np.array(sc.k), rtol=1e-12)
        np.testing.assert_allclose(x[[0, 2]] + x[[4, 6]], q, atol=1e-12)
        assert np.all(x[[1, 3, 5, 7]] == 0.0)
        np.testing.assert_allclose(static_torque(sc, q), G, rtol=1e-12)
        Y = np.concatenate([x, np.zeros(8)])[:, None]
        assert np.max(np.abs(K.rhs(Y, G[:, None], p)[0][:8])) <= 1e-9


def test_eq24_with_gravity_starts_at_the_static_torque(solved, preset):
    """vertical_plane_demo with 0.05 s ramps: the torque starts at G(q0) and ends at G(qf) (1e-9 N·m);
    the solution's rest states carry the static deflection (1e-6)."""
    sc = preset("vertical_plane_demo")
    s = solved("vertical_plane_demo", modified_law=True, ramp=RAMP)
    assert s.success, s.message
    np.testing.assert_allclose(s.u[:, 0], _hand_gravity(sc, *sc.start_joints(), sc.payload), atol=1e-9)
    np.testing.assert_allclose(s.u[:, -1], _hand_gravity(sc, *sc.end_joints(), sc.payload), atol=1e-9)
    x0, xf = boundary_states(sc)
    assert np.max(np.abs(s.x[:, 0] - x0)) <= 1e-6 and np.max(np.abs(s.x[:, -1] - xf)) <= 1e-6


# ----------------------------------------------------------------------------------------------
# warm start and failure paths
# ----------------------------------------------------------------------------------------------
def test_warm_start_from_a_previous_solution(solved, preset):
    prev = solved("table1_base")
    s = solve(preset("table1_base").replace(payload=2.5), guess=prev)
    assert s.success and s.payload == 2.5 and s.scenario.payload == 2.5 and s.bc_residual <= 1e-6


def test_mesh_cap_too_small_is_code_1_not_an_exception(compiled, preset):
    s = solve(preset("table1_base"), max_nodes=10)
    assert not s.success and s.code == 1 and s.status is Status.STALLED
    assert s.message == code_message(1) == f"did not converge: {CODE_MESSAGES[1]}"
    assert "mesh cap" in s.message


@pytest.mark.parametrize("kw", [{}, {"modified_law": True, "ramp": RAMP}])
def test_time_budget_exhausted_is_code_5(compiled, preset, kw):
    s = solve(preset("table1_base"), time_budget=1e-4, **kw)
    assert not s.success and s.code == 5 and s.status is Status.BUDGET and s.message == code_message(5)
    assert s.message.startswith("stopped: the time budget ran out")


def test_code_vocabulary_is_complete():
    """Every collocation code has words and a status; only code 0 is CONVERGED, 5 is BUDGET, 7 CANCELLED."""
    assert set(CODE_MESSAGES) == set(CODE_STATUS) == set(range(8))
    assert [c for c, st in CODE_STATUS.items() if st is Status.CONVERGED] == [0]
    assert CODE_STATUS[5] is Status.BUDGET and CODE_STATUS[7] is Status.CANCELLED
    for code, st in CODE_STATUS.items():
        assert code_message(code).startswith(st.lead + ": ") and CODE_MESSAGES[code] in code_message(code)


def test_failed_solution_summary_does_not_raise(compiled, preset):
    """A failed solve must be safe to summarise (the CLI and the app print these properties)."""
    s = solve(preset("table1_base"), time_budget=1e-4)
    assert not s.success
    for prop in ("peak_deflection", "peak_deflection_rate", "peak_torque", "vibration_rms", "bound_margin"):
        getattr(s, prop)
    s.table()


@pytest.mark.parametrize("ramp", [0.0, -0.01, 0.5, 0.6])
def test_bad_ramp_is_a_value_error_naming_the_field(preset, ramp):
    with pytest.raises(ValueError, match=r"motion\.ramp"):
        solve(preset("table1_base"), modified_law=True, ramp=ramp)


@pytest.mark.parametrize("kw, key, field", [
    (dict(payload=float("nan")), "payload.mass", "payload.mass"),
    (dict(payload=-1.0), "payload.mass", "payload.mass"),
    (dict(payload="heavy"), "payload.mass", "payload.mass"),
    (dict(k=(-5.0, 1e4)), "arm.k", "arm.k[0]"),
    (dict(k=(1e4, float("inf"))), "arm.k", "arm.k[1]"),
    (dict(k=5000.0), "arm.k", "arm.k"),
    (dict(k="stiff"), "arm.k", "arm.k"),
])
def test_invalid_payload_or_stiffness_names_the_field(kw, key, field):
    """An invalid payload or stiffness never reaches a solver: varying the scenario (``replace`` or
    ``with_values`` by its dotted key) raises ScenarioError naming the field."""
    from flexjoint.files.presets import load_preset
    from flexjoint.model.scenario import ScenarioError

    sc = load_preset("table1_base")
    with pytest.raises(ScenarioError) as err:
        sc.replace(**kw)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field} = ")
    (value,) = kw.values()
    with pytest.raises(ScenarioError) as err:
        sc.with_values({key: list(value) if isinstance(value, tuple) else value})
    assert err.value.field == field


def test_solvers_take_no_override_arguments(preset):
    """One way to vary a scenario: the old payload/stiffness keywords are gone from every solver."""
    from flexjoint.solvers.solve import solve_rigid

    sc = preset("table1_base")
    for call in (lambda: solve(sc, payload=3.0), lambda: solve(sc, stiffness=(5e3, 5e3)),
                 lambda: solve_rigid(sc, payload=3.0), lambda: boundary_states(sc, payload=3.0),
                 lambda: param_vector(sc, payload=3.0), lambda: static_torque(sc, (0.0, 0.0), payload=3.0)):
        with pytest.raises(TypeError):
            call()
