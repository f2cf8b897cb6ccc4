"""Pontryagin's conditions checked on solutions (flexjoint.solvers.certificate, docs/method.md §4).

The shipped presets (n = 1 … 4, both weightings, both bound kinds, with and without eq. 24's ramps)
and solutions riding each kind of bound pass; wrong solutions fail, each by the condition that
should catch it.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexjoint.solvers.certificate import CONDITIONS, certify, certify_arrays, samples, tolerances
from flexjoint.solvers.solve import solve, solve_rigid

PRESETS = ("table1_base", "case41a_least_effort", "case41b_least_vibration", "case42a_max_payload_least_effort",
           "case42b_max_payload_least_vibration", "stiffness_study", "vertical_plane_demo", "one_link_flexible",
           "three_link_flexible", "four_link_flexible")


def _report(cert) -> str:
    return "; ".join(f"{r['condition']} {r['residual']:.2e} (tol {r['tolerance']:.1e})" for r in cert.rows())


@pytest.fixture(scope="module")
def riding(preset):
    """Solutions whose torques ride their bounds: constant ±τs (case 4-2 (a) at 11.5 kg, near its
    12.04 kg maximum) and the speed–torque line (Table 1 at 8 kg)."""
    return {"constant": solve(preset("case42a_max_payload_least_effort", payload=11.5)),
            "speed": solve(preset("table1_base", payload=8.0))}


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS)
def test_shipped_presets_satisfy_every_condition(solved, name):
    sol = solved(name)
    cert = certify(sol)
    assert cert is not None
    assert [c.name for c in cert.conditions] == list(CONDITIONS)
    assert cert.passed, _report(cert)
    # every condition had something to check, except the bound's sign where no torque rides a bound
    for c in cert.conditions:
        assert c.points > 0 or c.name == "bound_sign", c


def test_eq24_ramps_are_left_out_of_the_optimal_arc(solved):
    """With 0.05 s ramps the law is optimal on [t1, t2] only; H is constant there."""
    sol = solved("case41a_least_effort")
    cert = certify(sol)
    assert cert.interval == pytest.approx((0.05, 0.95))
    assert np.ptp(cert.H) / np.max(np.abs(cert.H)) < tolerances(sol.scenario)["hamiltonian"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["constant", "speed"])
def test_solutions_riding_each_bound_kind_pass_and_say_when(riding, kind):
    sol = riding[kind]
    cert = certify(sol)
    assert cert.passed, _report(cert)
    assert cert["bound_sign"].points > 0
    assert cert.arcs and {arc.kind for arc in cert.arcs} == {kind}
    # on every arc the torque is the bound it says it rides
    for arc in cert.arcs:
        inside = (sol.t > arc.start) & (sol.t < arc.end)
        bound = sol.u_upper if arc.side == "upper" else sol.u_lower
        assert np.allclose(sol.u[arc.joint, inside], bound[arc.joint, inside], atol=1e-6 * sol.scenario.tau_s[0])
    # and off the arcs no torque is at a bound
    on = np.zeros_like(cert.on_bound, dtype=bool)
    for arc in cert.arcs:
        on[arc.joint] |= (cert.t >= arc.start) & (cert.t <= arc.end)
    assert np.all((cert.on_bound != 0) == on)


def test_the_rigid_arm_passes(preset):
    cert = certify(solve_rigid(preset("table1_base")))
    assert cert.passed, _report(cert)


def test_a_failed_solve_has_no_certificate(preset):
    sol = solve(preset("table1_base", payload=40.0), time_budget=0.05)
    assert not sol.success
    assert certify(sol) is None and samples(sol) is None


# --- wrong solutions, each caught by the condition that should catch it --------------------------

def _perturbed_costates(kw, share=0.01):
    """Costates moved by ``share`` of each one's peak, smoothly (a half sine over the arc), with the
    derivative to match: the spline of a wrong solution."""
    t, Y, dY = kw["t"], kw["Y"].copy(), kw["dY"].copy()
    h = Y.shape[0] // 2
    span = t[-1] - t[0]
    phase = np.pi * (t - t[0]) / span
    peak = np.max(np.abs(Y[h:]), axis=1)[:, None]
    Y[h:] += share * peak * np.sin(phase)
    dY[h:] += share * peak * np.cos(phase) * np.pi / span
    return dict(kw, Y=Y, dY=dY, mesh=None, spline=None)


@pytest.fixture(scope="module")
def wrong(riding):
    """The riding constant-bound solution's samples, its certificate, and its applied torque."""
    sol = riding["constant"]
    kw = samples(sol)
    cert = certify_arrays(**kw)
    assert cert.passed, _report(cert)
    from flexjoint.model.kernels import kernels, param_vector, saturate

    K = kernels(sol.scenario.n)["flex"]
    u_star, _, lo, hi, _, _ = K.control[sol.scenario.bounds](kw["Y"], param_vector(sol.scenario))
    return sol, kw, cert, saturate(u_star, lo, hi)[0], lo, hi


def test_costates_off_by_one_percent_fail_the_costate_equations(wrong):
    _, kw, _, _, _, _ = wrong
    cert = certify_arrays(**_perturbed_costates(kw))
    assert not cert["costate"].passed
    assert cert["costate"].residual > 10 * cert["costate"].tolerance


def test_costates_off_by_one_percent_under_the_old_torque_fail_stationarity(wrong):
    """The torque no longer minimises H for the costates given."""
    _, kw, _, u, _, _ = wrong
    cert = certify_arrays(**_perturbed_costates(kw), u=u)
    assert not cert["stationarity"].passed and not cert["costate"].passed


def test_a_torque_at_the_wrong_bound_fails_the_bound_sign_and_the_minimum(wrong):
    _, kw, base, u, lo, hi = wrong
    assert np.any(base.on_bound == 1)
    w = u.copy()
    up = base.on_bound == 1
    w[up] = lo[up]  # where the optimum rides the upper bound, the lower one
    cert = certify_arrays(**kw, u=w)
    assert not cert["bound_sign"].passed and not cert["minimum"].passed


def test_a_torque_clipped_inside_its_bounds_fails_stationarity_and_the_minimum(wrong):
    _, kw, _, u, lo, hi = wrong
    cert = certify_arrays(**kw, u=np.clip(u, 0.9 * lo, 0.9 * hi))
    assert not cert["stationarity"].passed and not cert["minimum"].passed


def test_the_states_of_another_payload_fail_the_dynamics(riding, preset):
    """The 11.0 kg trajectory checked as the 11.5 kg one: its states do not follow 11.5 kg's dynamics."""
    sol = riding["constant"]
    other = solve(preset("case42a_max_payload_least_effort", payload=11.0))
    kw = dict(samples(other), scenario=sol.scenario)
    cert = certify_arrays(**kw)
    assert not cert["dynamics"].passed and not cert["collocation"].passed


def test_end_states_off_by_a_milliradian_fail_the_end_conditions(wrong):
    _, kw, _, _, _, _ = wrong
    first, last = kw["ends"]
    moved = np.array(last, float)
    moved[0] += 1e-3
    cert = certify_arrays(**dict(kw, ends=(first, moved)))
    assert not cert["boundary"].passed and cert["boundary"].at == pytest.approx(1.0)
    assert cert["boundary"].residual == pytest.approx(1e-3, rel=1e-6)


def test_a_coarser_solve_is_judged_by_its_own_tolerance(preset):
    """The tolerances follow the scenario's solver settings: a solve at tol = 1e-2 passes its own
    certificate, and fails the collocation condition of a scenario that asks for 1e-3."""
    coarse = solve(preset("table1_base").replace(tol=1e-2))
    cert = certify(coarse)
    assert cert.passed, _report(cert)
    strict = certify_arrays(**dict(samples(coarse), scenario=coarse.scenario.replace(tol=1e-3)))
    assert not strict["collocation"].passed


# --- the command line ---------------------------------------------------------------------------

@pytest.fixture
def run_cli(tmp_path, monkeypatch, capsys):
    from flexjoint import cli

    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(tmp_path / "presets"))

    def run(*argv):
        code = cli.main(list(argv))
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


@pytest.mark.slow
@pytest.mark.parametrize("name, joints", [("one_link_flexible", 1), ("table1_base", 2),
                                          ("three_link_flexible", 3), ("four_link_flexible", 4)])
def test_certify_prints_every_condition_and_exits_0(run_cli, tmp_path, name, joints):
    path = tmp_path / "cert.csv"
    code, out, err = run_cli("certify", "--preset", name, "--csv", str(path))
    assert code == 0, err
    for condition in CONDITIONS:
        assert f"  {condition} " in out and "pass" in out.split(f"  {condition} ")[1].splitlines()[0]
    assert "all conditions hold" in out
    # the switching structure: one sentence per joint
    assert sum(line.strip().startswith("joint ") for line in out.splitlines()) == joints
    rows = path.read_text(encoding="utf-8").splitlines()
    assert rows[0].startswith("condition,residual,tolerance,passed")
    assert [r.split(",")[0] for r in rows[1:]] == list(CONDITIONS)


def test_certify_names_the_bound_a_joint_rides(run_cli):
    code, out, _ = run_cli("certify", "--preset", "table1_base", "--set", "payload.mass=8")
    assert code == 0
    assert "joint 1 rides the speed–torque line (eq. 36): upper 0.000–0.4" in out
    assert "joint 2 rides the speed–torque line (eq. 36): lower 0.8" in out


def test_certify_of_a_solve_that_fails_exits_1_and_says_why(run_cli):
    code, out, err = run_cli("certify", "--preset", "table1_base", "--set", "solver.max_nodes=105")
    assert code == 1
    assert "status: " in out and "converged (" not in out
    assert "no certificate: the solve did not converge" in err


# --- the charts ---------------------------------------------------------------------------------

@pytest.mark.slow
def test_the_charts_draw_H_in_its_band_and_shade_each_arc(riding):
    from flexjoint.files import certificate_charts
    from flexjoint.files.charts import on_screen

    def rows(spec, layer):
        data = layer["data"]
        return data["values"] if "values" in data else spec["datasets"][data["name"]]

    cert = certify(riding["constant"])
    H = certificate_charts.hamiltonian(cert).to_dict(validate=True)
    band, line = H["layer"]
    lo, hi = rows(H, band)[0]["lo"], rows(H, band)[0]["hi"]
    domain = line["encoding"]["y"]["scale"]["domain"]
    assert domain[0] < lo < hi < domain[1]                       # the band inside the plot
    assert hi - lo == pytest.approx(2 * cert["hamiltonian"].tolerance * cert.H_scale)
    # the time axis runs exactly over the arc checked: not rounded out (charts.time_x), the data from
    # its first to its last point
    assert line["encoding"]["x"]["scale"] == {"nice": False, "zero": False}
    ts = [row["t"] for row in rows(H, line)]
    assert (ts[0], ts[-1]) == (cert.t[0], cert.t[-1])
    for joint in range(cert.dHdu.shape[0]):
        spec = certificate_charts.dH_du(cert, joint).to_dict(validate=True)
        arcs = [a for a in cert.arcs if a.joint == joint]
        assert [(r["start"], r["end"]) for r in rows(spec, spec["layer"][0])] == [(a.start, a.end) for a in arcs]
        assert on_screen(spec, dark=True)                         # drawn for a dark page too
    with pytest.raises(ValueError, match="joint"):
        certificate_charts.dH_du(cert, 5)


@pytest.mark.slow
def test_certify_direct_prints_the_costate_difference_falling_with_the_mesh(run_cli):
    pytest.importorskip("casadi")
    code, out, err = run_cli("certify", "--preset", "one_link_flexible", "--direct")
    assert code == 0, err
    figures = {}
    for line in out.splitlines():
        if line.startswith("costates, direct vs indirect, "):
            intervals = int(line.split(", ")[2].split()[0])
            figures[intervals] = float(line.split("largest difference ")[1].split(" %")[0])
    assert list(figures) == [50, 100, 200, 400]
    assert figures[50] > figures[100] > figures[200] > figures[400]
    assert figures[200] < 2.0


@pytest.mark.slow
def test_the_torque_charts_shade_where_the_certificate_says_a_bound_is_ridden(riding):
    """Issue 27, part 1: the same intervals shaded on the torque charts as on ∂H/∂u's."""
    import dataclasses

    from flexjoint.files import charts

    sol = riding["constant"]
    cert = certify(sol)
    with_cert = dataclasses.replace(sol, certificate=cert)
    for joint in (1, 2):
        parts = charts.torque_parts({"least effort": with_cert}, joint)
        spec = parts.chart().to_dict(validate=True)
        rects = [layer for layer in spec["layer"] if layer.get("mark", {}).get("type") == "rect"]
        assert len(rects) == 2                                  # upper and lower, under the lines
        shaded = parts.frames["data-1"]
        assert [(r.start, r.end) for r in shaded.itertuples()] == \
            [(a.start, a.end) for a in cert.arcs if a.joint == joint - 1]
    # without a certificate: no shading, the chart as before
    plain = charts.torque_parts({"least effort": sol}, 1)
    assert not [layer for layer in plain.chart().to_dict()["layer"] if layer.get("mark", {}).get("type") == "rect"]
    assert plain.shape != charts.torque_parts({"least effort": with_cert}, 1).shape
