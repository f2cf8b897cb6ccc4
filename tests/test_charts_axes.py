"""Issue 26: charts that can be read — the workspace load-capacity map drawn as a map, time axes
from 0 to tf with round ticks that never collide, a search history that shows what the search did,
sweep axes with their units.  The specs are rendered to SVG by vl-convert (as the files are) and
measured there."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest
from test_charts import base  # noqa: F401 - the shared solve of the default preset

from flexjoint.files import charts
from flexjoint.model.kinematics import is_reachable
from flexjoint.status import Status
from flexjoint.studies.sweep import SweepPoint, SweepResult
from flexjoint.studies.workspace import map_grid


def _svg(spec: dict, width: int, height: int | None = None) -> str:
    import vl_convert

    spec = dict(spec, width=width)
    if height is not None:
        spec["height"] = height
    return vl_convert.vegalite_to_svg(json.dumps(spec))


def _path_points(d: str) -> np.ndarray:
    return np.array([[float(a), float(b)] for a, b in re.findall(r"(-?[0-9.]+),(-?[0-9.]+)", d)])


# ------------------------------------------------------------------ the workspace map (point 1)
def _map(scenario, grid: int = 7) -> SweepResult:
    """A map of ``grid`` × ``grid`` end points: unreachable outside the annulus, and of the reachable
    ones every third without a converged answer, the others a payload that grows with x."""
    xs, ys = map_grid(scenario, grid)
    L = tuple(scenario.L[:2])
    points = []
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            if not is_reachable((x, y), L):
                points.append(SweepPoint((i, j), (x, y), Status.INFEASIBLE, "unreachable: …", reachable=False))
            elif (i + j) % 3 == 0:
                points.append(SweepPoint((i, j), (x, y), Status.STALLED, "stalled: …"))
            else:
                points.append(SweepPoint((i, j), (x, y), Status.CONVERGED, "converged", max_payload=10 + 5 * x))
    r = sum(L)
    return SweepResult(kind="map", keys=("x", "y"), axes=(xs, ys), metric="max-payload", points=points,
                       status=Status.STALLED, message="stalled: …", scenario=scenario,
                       details={"grid": grid, "elbow": "down", "reach": (abs(L[0] - L[1]), r)})


@pytest.fixture(scope="module")
def annulus(preset):
    """The default preset with a shorter second link: the reachable set is an annulus."""
    return preset("table1_base").replace(L=(1.0, 0.6))


@pytest.mark.parametrize("width", [1100, 700, 330])
def test_the_map_has_x_and_y_at_one_scale_and_cells_one_grid_step_wide(annulus, width):
    result = _map(annulus, 7)
    spec = charts.workspace_map(result).to_dict()
    assert spec["width"] == "container"                     # it fits its column, a phone's too
    svg = _svg(spec, width)
    # the reachable annulus: two round dashed circles, radii 1.6 m and 0.4 m
    circles = re.findall(r'aria-roledescription="line mark"[^>]*d="([^"]+)"[^>]*stroke="#888888"', svg)
    assert len(circles) == 2
    (w_out, h_out), (w_in, h_in) = (np.ptp(_path_points(d), axis=0) for d in circles)
    assert w_out == pytest.approx(h_out, rel=0.01) and w_in == pytest.approx(h_in, rel=0.01)
    assert w_in / w_out == pytest.approx(0.4 / 1.6, rel=0.01)
    px_per_m = w_out / 3.2
    # every cell a square one grid step wide: neighbours touch, none overlaps another
    step = 2 * 1.6 / 6
    cells = [tuple(map(float, c)) for c in
             re.findall(r'aria-roledescription="rect mark" d="M(-?[0-9.]+),(-?[0-9.]+)h(-?[0-9.]+)v(-?[0-9.]+)h', svg)]
    converged = sum(p.success for p in result.points)
    failed = sum(p.reachable and not p.success for p in result.points)
    assert len(cells) == converged + failed
    full = [c for c in cells[:converged]]
    for _x, _y, w, h in full:
        assert w == pytest.approx(step * px_per_m, rel=1e-3) and h == pytest.approx(w, rel=1e-3)
    for _x, _y, w, h in cells[converged:]:                  # the failed ones outlined, a little inset
        assert 0.8 * step * px_per_m < w < step * px_per_m
    # and the plot is large enough to read: at least 20 px a cell
    assert step * px_per_m > 20


def test_the_map_has_a_kg_colour_scale_and_tells_unreachable_from_failed(annulus):
    spec = charts.workspace_map(_map(annulus, 7)).to_dict()
    colour = [e["color"] for e in (layer.get("encoding", {}) for layer in spec["layer"]) if "color" in e]
    (kg,) = [c for c in colour if c.get("type") == "quantitative"]
    assert "(kg)" in kg["title"] and "legend" in kg
    (kinds,) = [c for c in colour if c.get("type") == "nominal"]
    assert kinds["scale"]["domain"] == list(charts._MAP_KINDS)
    assert len(set(kinds["scale"]["range"])) == 3             # start pose, failed, unreachable: three marks
    rows = [d for ds in spec["datasets"].values() for d in ds if "kind" in d]
    assert {d["kind"] for d in rows} == set(charts._MAP_KINDS)
    # the arm in its start pose, from the base
    arm = [ds for ds in spec["datasets"].values() if len(ds) == 3 and "order" in ds[0]]
    assert arm and arm[0][0]["x"] == 0 and arm[0][0]["y"] == 0


def test_the_maps_title_and_subtitle_fit_a_phone(annulus):
    """At a phone's 330 px the title wraps rather than running off the chart."""
    spec = charts.workspace_map(_map(annulus, 7)).to_dict()
    svg = _svg(spec, 330)
    width = float(re.search(r'<svg[^>]*width="([0-9.]+)"', svg).group(1))
    assert width < 330 + 90                                  # the plot, its y axis and padding
    texts = re.findall(r'<text[^>]*>([^<]+)</text>', svg)
    assert "…" not in "".join(texts)                        # nothing cut


def test_the_maps_marks_stand_out_on_a_dark_page(annulus):
    from colour_contrast import contrast

    spec = charts.on_screen(charts.workspace_map(_map(annulus, 7)).to_dict(), dark=True)
    fixed = re.findall(r'"(?:color|stroke|fill)": "(#[0-9a-fA-F]{6})"', json.dumps({k: v for k, v in spec.items()
                                                                                 if k not in ("datasets", "config")}))
    fixed += [c for c in json.dumps(spec["layer"]).split('"') if re.fullmatch(r"#[0-9a-fA-F]{6}", c)]
    assert fixed
    assert all(contrast(c, "#0e1117") >= 3 for c in fixed), sorted(set(fixed))


# ------------------------------------------------------------------ time axes (point 5)
def _x_labels(svg: str) -> list[tuple[float, str]]:
    """The x axis's tick labels: (position in px from the plot's left, text)."""
    axes = re.findall(r'aria-label="X-axis[^"]*".*?role-axis-label[^>]*>(.*?)</g>', svg, flags=re.S)
    assert axes, "no x axis"
    return [(float(x), text) for x, text in
            re.findall(r'<text[^>]*transform="translate\((-?[0-9.]+),[^)]*\)"[^>]*>([^<]+)</text>', axes[0])]


def _round(value: float, step: float) -> bool:
    return abs(value / step - round(value / step)) < 1e-6


def _time_charts(sol, projector: bool):
    from flexjoint.studies.stiffness import spring_exchange

    out = {"deflection": charts.time_series(sol, "deflection", 1), "torque": charts.torque(sol, 2),
           "costate": charts.costate_panel(sol, 0),
           "energy": charts.spring_energy({"k = 10,000": spring_exchange(sol)})}
    specs = {name: c.to_dict() for name, c in out.items()}
    return {name: charts.projector(s) if projector else s for name, s in specs.items()}


@pytest.mark.parametrize("tf", [0.85, 1.0, 2.5])
def test_time_axes_run_from_0_to_tf_with_round_ticks_that_never_collide(base, tf):  # noqa: F811
    import dataclasses

    sol = dataclasses.replace(base, t=base.t * (tf / base.t[-1]))   # the same motion in tf seconds
    for projector in (False, True):
        for name, spec in _time_charts(sol, projector).items():
            font = spec["config"]["axis"]["labelFontSize"]
            for width in (240, 330, 600, 900, 1400):
                labels = _x_labels(_svg(spec, width))
                where = f"{name}, tf = {tf}, {width} px, {font} px labels: {labels}"
                values = [float(t) for _, t in labels]
                assert len(values) >= 2, where
                step = values[1] - values[0]
                mantissa = step / 10 ** np.floor(np.log10(step))
                assert any(abs(mantissa - m) < 1e-6 for m in (1, 2, 2.5, 5)), where      # round steps
                assert all(_round(v, step) for v in values), where
                # the domain is exactly [0, tf]: 0 at the left edge, tf at the right one
                px = np.array([p for p, _ in labels])
                np.testing.assert_allclose(px, np.array(values) / tf * width, atol=0.6, err_msg=where)
                assert values[0] == 0 and values[-1] <= tf + 1e-9, where
                # far enough apart for their labels (a digit is about 0.6 of the font size wide)
                widest = max(len(t) for _, t in labels) * 0.6 * font
                assert np.min(np.diff(px)) >= widest + 8, where


# ------------------------------------------------------------------ the direct method's history (point 7)
def test_the_direct_methods_history_draws_its_ipopt_iterations(preset):
    pytest.importorskip("casadi")
    from flexjoint.studies.payload import max_payload

    result = max_payload(preset("case42a_max_payload_least_effort"), "direct", intervals=30)
    assert result.success, result.message
    direct = result.details["result"]
    # what the direct result records: the payload and the constraint violation of every iterate
    assert direct.iterations >= 3
    assert direct.iterate_payload.shape == direct.iterate_infeasibility.shape == (direct.iterations + 1,)
    assert direct.iterate_payload[-1] == pytest.approx(result.payload, rel=1e-6)
    assert direct.iterate_infeasibility[-1] < 1e-6
    spec = charts.search_history(result, {"least effort (paper)": 11.3}).to_dict()
    rows = [d for ds in spec["datasets"].values() for d in ds if "iteration" in d]
    assert [d["iteration"] for d in rows] == list(range(direct.iterations + 1))      # no one-point history
    np.testing.assert_allclose([d["payload"] for d in rows], direct.iterate_payload)
    assert {"constraints met", "constraints not yet met"} >= {d["outcome"] for d in rows}
    assert rows[-1]["outcome"] == "constraints met"
    (x,) = {json.dumps(e) for e in (layer["encoding"]["x"] for layer in spec["layer"] if "x" in layer.get("encoding", {}))}
    assert json.loads(x)["title"] == "IPOPT iteration" and json.loads(x)["axis"]["format"] == "d"
    labels = {d["label"] for ds in spec["datasets"].values() for d in ds if "label" in d}
    assert labels == {f"found: {result.payload:.2f} kg", "least effort (paper): 11.3 kg"}


def test_a_history_of_one_trial_is_not_drawn_as_one_dot():
    from flexjoint.studies.payload import PayloadResult, SearchStep

    one = [SearchStep(index=0, payload=2.0, step=float("nan"), status=Status.STALLED, code=1, message="m",
                      end_error=0.0, nodes=10, wall_time=0.1)]
    for method in ("paper", "direct"):     # a direct result without its iterations (made before they were kept)
        result = PayloadResult(method=method, status=Status.STALLED, payload=float("nan"), message="stalled: m",
                               history=one)
        spec = charts.search_history(result).to_dict()
        assert spec["mark"]["type"] == "text", method       # the placeholder, saying why
        (row,) = data_of_spec(spec)
        assert row["text"] != "no converged result to show"


def data_of_spec(spec):
    return next(iter(spec["datasets"].values()))


# ------------------------------------------------------------------ the legend's case (point 10)
def test_a_cases_legend_entry_says_which_values(base):  # noqa: F811
    label = charts.case_label("least effort", base.scenario)
    assert label == "least effort (mp = 2 kg, k = 10000 N·m/rad, tf = 1 s)"
    spec = charts.time_series({label: base}, "deflection", 1).to_dict()
    assert spec["encoding"]["color"]["scale"]["domain"] == [label]
    soft = base.scenario.replace(k=(5000.0, 8000.0), payload=3.5)
    assert charts.case_label("custom weights", soft) == "custom weights (mp = 3.5 kg, k = 5000/8000 N·m/rad, tf = 1 s)"


# ------------------------------------------------------------------ the sweep's axis (point 10, and 5's ticks)
@pytest.mark.parametrize("width", [240, 330, 600, 900, 1400])
def test_a_sweeps_x_axis_has_its_unit_spans_the_grid_and_its_labels_never_collide(width):
    axis = np.linspace(0.8, 1.2, 5)
    points = [SweepPoint((i,), (v,), Status.CONVERGED, "converged", max_payload=4 + 30 * (v - 0.8))
              for i, v in enumerate(axis)]
    result = SweepResult(kind="sweep", keys=("motion.tf",), axes=(axis,), metric="max-payload", points=points,
                         status=Status.CONVERGED, message="converged")
    spec = charts.sweep_line(result).to_dict()
    assert spec["encoding"]["x"]["title"] == "final time (motion.tf, s)"
    labels = _x_labels(_svg(spec, width))
    values, px = [float(t) for _, t in labels], np.array([p for p, _ in labels])
    np.testing.assert_allclose(px, (np.array(values) - 0.8) / 0.4 * width, atol=0.6)   # the domain: 0.8 … 1.2
    widest = max(len(t) for _, t in labels) * 0.6 * spec["config"]["axis"]["labelFontSize"]
    assert len(values) >= 2 and np.min(np.diff(px)) >= widest + 8, labels
