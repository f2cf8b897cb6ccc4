"""Issue 26: charts that can be read — the workspace load-capacity map drawn as a map, time axes
from 0 to tf with round ticks that never collide, a search history that shows what the search did,
sweep axes with their units.  The specs are rendered to SVG by vl-convert (as the files are) and
measured there."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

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
