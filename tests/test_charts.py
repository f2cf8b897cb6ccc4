"""Chart builders: the paper's figures from a solve, search and study plots, in degrees
where angles, with units on the axes, one colour per case."""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from flexjoint.files import charts
from flexjoint.status import Status
from flexjoint.studies.payload import PayloadResult, SearchStep
from flexjoint.studies.stiffness import StiffnessPoint, StiffnessStudy


@pytest.fixture(scope="module")
def base(solved):
    sol = solved("table1_base")
    assert sol.success
    return sol


def layers(spec):
    """Every unit spec of a (layered) Vega-Lite spec."""
    out = [spec]
    for sub in spec.get("layer", []):
        out += layers(sub)
    if "spec" in spec:
        out += layers(spec["spec"])
    return out


def data_of(spec):
    return next(iter(spec["datasets"].values()))


def encodings(spec, channel):
    return [l["encoding"][channel] for l in layers(spec) if channel in l.get("encoding", {})]


@pytest.mark.parametrize("quantity, row, factor, unit", [
    ("deflection", 4, 180 / math.pi, "deg"),
    ("deflection_rate", 5, 180 / math.pi, "deg/s"),
    ("motor_speed", 1, 1.0, "rad/s"),
])
def test_time_series_values_and_axis_titles(base, quantity, row, factor, unit):
    spec = charts.time_series(base, quantity, 1).to_dict()
    values = np.array([d["value"] for d in data_of(spec)])
    np.testing.assert_allclose(values, base.x[row] * factor, rtol=1e-12)
    assert spec["encoding"]["x"]["title"] == "time t (s)"
    assert spec["encoding"]["y"]["title"].endswith(f"({unit})")
    assert spec["width"] == "container"
    assert spec["config"]["axis"]["labelFontSize"] >= 14


def test_link_angle_is_motor_angle_plus_deflection(base):
    spec = charts.time_series(base, "link_angle", 2).to_dict()
    values = np.array([d["value"] for d in data_of(spec)])
    np.testing.assert_allclose(values, np.degrees(base.link_angles[1]), atol=1e-9)
    assert values[0] == pytest.approx(-120.0, abs=1e-6) and values[-1] == pytest.approx(-60.0, abs=1e-6)


def test_overlay_has_one_colour_per_case_and_a_legend(base, solved):
    other = solved("case41b_least_vibration")
    spec = charts.time_series({"least effort": base, "least vibration": other},
                              "deflection", 2).to_dict()
    color = spec["encoding"]["color"]
    assert color["scale"]["domain"] == ["least effort", "least vibration"]
    assert len(set(color["scale"]["range"])) == 2
    assert {d["case"] for d in data_of(spec)} == {"least effort", "least vibration"}


def test_torque_chart_has_the_bounds(base):
    spec = charts.torque(base, 1).to_dict()
    series = {d["series"] for d in data_of(spec)}
    assert series == {"torque", "upper bound", "lower bound"}
    assert "Fig. 8" in spec["title"]["text"]
    assert encodings(spec, "y")[0]["title"] == "u1 (N·m)"


def test_workspace_path_starts_and_ends_at_the_poses(base):
    spec = charts.workspace(base).to_dict()
    rows = [d for ds in spec["datasets"].values() for d in ds if "marker" in d]
    marks = {d["marker"]: (d["x"], d["y"]) for d in rows}
    assert marks["start (t = 0)"] == pytest.approx((1.0, 0.0), abs=1e-9)
    assert marks["end (t = tf)"] == pytest.approx((0.0, math.sqrt(3)), abs=1e-6)
    assert spec["width"] == "container"  # it fits its column (a phone's too) ...


@pytest.mark.parametrize("chart", ["workspace", "arm_scrubber"])
@pytest.mark.parametrize("width, height", [(700, 400), (300, 400), (400, 400)])
def test_workspace_charts_draw_x_and_y_at_one_scale_at_any_size(base, chart, width, height):
    """... and draws the reach circle round whatever the plot's width and height."""
    import vl_convert

    spec = getattr(charts, chart)(base).to_dict()
    spec.update(width=width, height=height)
    svg = vl_convert.vegalite_to_svg(json.dumps(spec))
    (d,) = re.findall(r'<path[^>]*aria-roledescription="line mark"[^>]*d="([^"]+)"[^>]*stroke="#bbbbbb"', svg)
    xy = np.array([[float(a), float(b)] for a, b in re.findall(r"(-?[0-9.]+),(-?[0-9.]+)", d)])
    w, h = np.ptp(xy, axis=0)
    assert w == pytest.approx(h, rel=0.01)                   # round, not an ellipse
    assert min(w, h) == pytest.approx(min(width, height) / 1.05, rel=0.02)   # and as large as fits


def test_arm_scrubber_filters_a_pose_table_with_a_slider(base):
    chart = charts.arm_scrubber(base, frames=51)
    spec = chart.to_dict()
    (param,) = [p for p in spec["params"] if p["name"] == "t_now"]
    assert param["bind"]["input"] == "range"
    assert param["bind"]["max"] == pytest.approx(base.t[-1])
    poses = charts.pose_table(base, frames=51)
    assert len(poses) == 51 * 3 and set(poses["name"]) == {"base", "elbow", "tip"}
    tips = poses[poses["name"] == "tip"]
    np.testing.assert_allclose(tips["x"].iloc[-1], base.tip[0, -1])
    # link lengths are kept in every frame
    elbows = poses[poses["name"] == "elbow"]
    np.testing.assert_allclose(np.hypot(elbows["x"], elbows["y"]), 1.0, rtol=1e-9)


def test_costates_one_panel_each(base):
    spec = charts.costates(base).to_dict()
    names = {d["costate"] for d in data_of(spec)}
    assert len(names) == 8 and any(n.startswith("x9 ") for n in names)
    assert spec["resolve"]["scale"]["y"] == "independent"


def test_failed_or_missing_solutions_give_a_placeholder():
    spec = charts.time_series({}, "deflection", 1).to_dict()
    assert data_of(spec)[0]["text"] == "no converged result to show"


def test_bad_arguments_name_the_argument(base):
    with pytest.raises(ValueError, match="quantity"):
        charts.time_series(base, "speed", 1)
    with pytest.raises(ValueError, match="joint"):
        charts.torque(base, 3)


def test_search_history_marks_outcomes_and_references():
    steps = [SearchStep(index=i, payload=p, step=1.0, status=Status.CONVERGED if ok else Status.STALLED,
                        code=0 if ok else 1, message="m", end_error=0.0, nodes=10, wall_time=0.1)
             for i, (p, ok) in enumerate([(0, True), (1, True), (2, False), (1.5, True)])]
    assert [h.converged for h in steps] == [True, True, False, True]
    result = PayloadResult(method="paper", status=Status.CONVERGED, payload=1.5, message="converged: r",
                           history=steps)
    spec = charts.search_history(result, {"least effort (paper)": 11.3}).to_dict()
    values = [d for ds in spec["datasets"].values() for d in ds]
    assert {d["outcome"] for d in values if "outcome" in d} == {"converged", "did not converge"}
    assert {d["label"] for d in values if "label" in d} == {"found: 1.50 kg",
                                                            "least effort (paper): 11.3 kg"}


def study():
    pts = [StiffnessPoint(stiffness=k, max_payload=12 - 1000 / k, status=Status.CONVERGED,
                          peak_deflection=(0.1 / k ** 0.5, 0.05 / k ** 0.5),
                          vibration_rms=1 / k ** 0.5, message="ok", solve_status=Status.CONVERGED)
           for k in (500.0, 5000.0, 50000.0)]
    pts.append(StiffnessPoint(stiffness=math.inf, max_payload=12.0, status=Status.CONVERGED))
    assert all(p.success for p in pts)
    return StiffnessStudy(stiffness=np.array([p.stiffness for p in pts]), points=pts,
                          rigid_max_payload=12.0, payload=2.0, status=Status.CONVERGED, message="converged")


def test_payload_vs_stiffness_log_axis_and_rigid_rule():
    spec = charts.payload_vs_stiffness(study()).to_dict()
    (x,) = [e for e in encodings(spec, "x")]
    assert x["scale"]["type"] == "log" and "N·m/rad" in x["title"]
    values = [d for ds in spec["datasets"].values() for d in ds]
    assert {d["label"] for d in values if "label" in d} == {"rigid arm: 12.00 kg"}
    assert all(math.isfinite(d["stiffness"]) for d in values if "stiffness" in d)


def test_deflection_and_vibration_vs_stiffness_in_degrees():
    s = study()
    spec = charts.deflection_vs_stiffness(s).to_dict()
    values = data_of(spec)
    first = [d for d in values if d["joint"].startswith("joint 1") and d["stiffness"] == 500.0]
    assert first[0]["deflection"] == pytest.approx(math.degrees(0.1 / 500 ** 0.5))
    assert "2 kg" in spec["title"]["subtitle"]
    spec = charts.vibration_vs_stiffness(s).to_dict()
    assert spec["encoding"]["y"]["scale"]["type"] == "log"


# ------------------------------------------------------------------ arms of one and three joints
@pytest.fixture(scope="module", params=[1, 3], ids=["one joint", "three joints"])
def arm(request, solved):
    """A converged least-effort solve of the one- or three-joint preset."""
    sol = solved({1: "one_link_flexible", 3: "three_link_flexible"}[request.param])
    assert sol.success and sol.scenario.n == request.param
    return sol


def test_paper_arm_keeps_its_symbols_and_figures():
    q = charts.quantities(2)
    assert q["deflection"]["symbols"] == ("x5 = θ1 − θ2", "x7 = θ3 − θ4")
    assert q["deflection_rate"]["symbols"] == ("x6 = dx5/dt", "x8 = dx7/dt")
    assert q["motor_speed"]["symbols"] == ("x2 = dθ2/dt", "x4 = dθ4/dt")
    assert q["link_angle"]["symbols"] == ("θ1 = x1 + x5 (link 1)", "θ3 = x3 + x7 (link 2 relative to link 1)")
    assert [q[k]["figure"] for k in ("deflection", "deflection_rate", "motor_speed")] == ["Fig. 5", "Fig. 6", "Fig. 7"]
    assert charts.QUANTITIES == q


def test_one_panel_per_joint_with_the_layouts_rows(arm):
    n = arm.scenario.n
    for j in range(1, n + 1):
        spec = charts.time_series(arm, "deflection", j).to_dict()
        values = np.array([d["value"] for d in data_of(spec)])
        row = 2 * n + 2 * (j - 1)  # joint j's deflection (flexjoint.model.layout)
        np.testing.assert_allclose(values, np.degrees(arm.x[row]), rtol=1e-12)
        assert spec["title"]["text"] == f"joint {j}: deflection"  # no paper figure number
        assert spec["encoding"]["y"]["title"] == f"x{row + 1} = θ{2 * j - 1} − θ{2 * j} (deg)"
        link = charts.time_series(arm, "link_angle", j).to_dict()
        np.testing.assert_allclose([d["value"] for d in data_of(link)], np.degrees(arm.link_angles[j - 1]),
                                   atol=1e-9)
        torque = charts.torque(arm, j).to_dict()
        assert torque["title"]["text"] == f"joint {j}: torque u{j} and its bounds"
        assert encodings(torque, "y")[0]["title"] == f"u{j} (N·m)"
    with pytest.raises(ValueError, match="joint"):
        charts.time_series(arm, "deflection", n + 1)
    with pytest.raises(ValueError, match="joint"):
        charts.torque(arm, n + 1)


def test_arm_of_n_links_and_its_workspace_at_equal_scales(arm):
    n = arm.scenario.n
    poses = charts.pose_table(arm, frames=21)
    names = ["base", *(f"joint {i}" for i in range(2, n + 1)), "tip"]
    assert len(poses) == 21 * (n + 1) and list(dict.fromkeys(poses["name"])) == names
    # every link keeps its length (1 m) in every frame
    xy = np.stack([poses[poses["point"] == p][["x", "y"]].to_numpy() for p in range(n + 1)])
    np.testing.assert_allclose(np.hypot(*np.moveaxis(np.diff(xy, axis=0), 2, 0)), 1.0, rtol=1e-9)
    np.testing.assert_allclose(xy[-1, -1], arm.tip[:, -1])
    scrubber = charts.arm_scrubber(arm, frames=21).to_dict()
    filters = json.dumps(scrubber)
    assert f"(datum.point === {n})" in filters and f"(datum.point < {n})" in filters
    for spec in (scrubber, charts.workspace(arm).to_dict()):
        x, y = encodings(spec, "x")[0]["scale"], encodings(spec, "y")[0]["scale"]
        # reach L1 + … + Ln on the shorter side, equal scales (drawn: the test above)
        assert x["domainMax"]["expr"] == f"{1.05 * n!r} * max(1, width / height)"
        assert y["domainMax"]["expr"] == f"{1.05 * n!r} * max(1, height / width)"
        assert x["domainMin"]["expr"] == "-" + x["domainMax"]["expr"]
    subtitle = charts.workspace(arm).to_dict()["title"]["subtitle"][0]
    assert subtitle == "dashed circle: reach " + " + ".join(f"L{i}" for i in range(1, n + 1))


def test_costates_of_n_joints(arm):
    n = arm.scenario.n
    spec = charts.costates(arm).to_dict()
    names = spec["facet"]["sort"]
    assert len(names) == 4 * n
    assert names[0] == f"x{4 * n + 1} (costate of x1: motor 1 angle)"
    assert names[-1] == f"x{8 * n} (costate of x{4 * n}: joint {n} deflection rate)"
    assert spec["title"]["text"].startswith(f"Costates x{4 * n + 1} … x{8 * n}")


def test_study_of_three_joints_has_three_deflection_lines():
    pts = [StiffnessPoint(stiffness=k, max_payload=12 - 1000 / k, status=Status.CONVERGED,
                          peak_deflection=(0.1 / k ** 0.5, 0.05 / k ** 0.5, 0.02 / k ** 0.5),
                          vibration_rms=1 / k ** 0.5, message="ok", solve_status=Status.CONVERGED)
           for k in (500.0, 5000.0)]
    s = StiffnessStudy(stiffness=np.array([500.0, 5000.0]), points=pts, rigid_max_payload=12.0, payload=2.0,
                       status=Status.CONVERGED, message="converged")
    spec = charts.deflection_vs_stiffness(s).to_dict()
    assert {d["joint"] for d in data_of(spec)} == {"joint 1: max |x7|", "joint 2: max |x9|", "joint 3: max |x11|"}
    assert len(spec["encoding"]["color"]["scale"]["range"]) == 3
    subtitle = charts.vibration_vs_stiffness(s).to_dict()["title"]["subtitle"]
    assert "x7, x9, x11" in subtitle[0] and "x8, x10, x12" in subtitle[1]


def test_charts_with_many_rows_stay_within_what_altair_embeds(base):
    """16 costates of four joints, or a torque overlay of six cases, would pass Altair's 5000 rows:
    every k-th sample (and the last) is drawn instead; the paper's charts keep every sample."""
    from types import SimpleNamespace
    m = base.t.size
    four = SimpleNamespace(t=base.t, costate=np.ones((16, m)), model="flexible", u=np.zeros((4, m)),
                           scenario=SimpleNamespace(n=4, L=(1.0,) * 4))
    rows = data_of(charts.costates(four).to_dict())
    assert len({d["costate"] for d in rows}) == 16 and len(rows) <= 5000
    assert max(d["t"] for d in rows) == base.t[-1]
    six = {f"case {i}": base for i in range(6)}
    rows = data_of(charts.torque(six, 1).to_dict())
    assert len(rows) <= 5000 and {d["case"] for d in rows} == set(six)
    assert len(data_of(charts.costates(base).to_dict())) == 8 * m  # two joints: every sample


def test_projector_spec_has_large_text_and_thicker_lines(base):
    from flexjoint.files.charts import PROJECTOR_FONTS, projector, time_series

    spec = time_series(base, "deflection", 1).to_dict()
    big = projector(spec)
    assert big["config"]["axis"]["labelFontSize"] >= 16 and big["config"]["axis"]["titleFontSize"] >= 16
    assert big["config"]["legend"]["labelFontSize"] >= 16
    assert big["config"]["title"]["fontSize"] == PROJECTOR_FONTS["title"][0] >= 16

    def widths(node):
        if isinstance(node, dict):
            return [v for k, v in node.items() if k == "strokeWidth" and isinstance(v, (int, float))] + \
                [w for k, v in node.items() if k != "config" for w in widths(v)]
        if isinstance(node, list):
            return [w for v in node for w in widths(v)]
        return []

    before, after = widths(spec), widths(big)
    assert before and len(before) == len(after) and all(a >= 1.5 * b for a, b in zip(after, before))
    assert spec["config"]["axis"]["labelFontSize"] == 14          # the original is kept


def test_the_single_solve_charts_validate_against_the_vega_lite_schema(base):
    """The app serialises charts without schema validation (figures._spec_json): here they are."""
    from flexjoint.files import charts as C
    from flexjoint.studies.stiffness import spring_exchange

    cases = {"least effort": base}
    built = [C.time_series(cases, q, j) for q in ("deflection", "deflection_rate", "motor_speed", "link_angle")
             for j in (1, 2)]
    built += [C.torque(cases, j) for j in (1, 2)]
    built += [C.workspace(cases), C.arm_scrubber(cases), C.costates(base),
              C.spring_energy({"k = 10,000": spring_exchange(base)})]
    for chart in built:
        chart.to_dict(validate=True)        # raises on a spec the schema refuses
