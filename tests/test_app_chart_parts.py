"""A chart from its parts (a cached skeleton and its own data) is the chart Altair builds.

The single-solve page and live mode draw their charts from :class:`flexjoint.files.charts.ChartParts`:
Altair builds the spec without its data once per kind and shape, and each new result only brings
its data sets (Arrow).  These tests compare what the browser and the files get that way with the
full Altair chart of the same result, value for value.  On screen a line is drawn from the rows
that draw it to within half a pixel (:func:`flexjoint.files.charts.thin_lines`); the files get
every row.
"""
from __future__ import annotations

import dataclasses
import io
import json
import math

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from flexjoint.app import figures
from flexjoint.files import charts

KINDS = {
    "time_series": lambda cases: charts.time_series_parts(cases, "deflection", 2),
    "link_angle": lambda cases: charts.time_series_parts(cases, "link_angle", 1),
    "torque": lambda cases: charts.torque_parts(cases, 1),
    "workspace": lambda cases: charts.workspace_parts(cases),
    "arm_scrubber": lambda cases: charts.arm_scrubber_parts(cases),
}


@pytest.fixture(scope="module")
def results(solved):
    a, b = solved("table1_base"), solved("case41b_least_vibration")
    assert a.success and b.success and a.scenario.L == b.scenario.L
    return a, b


def _frame(data) -> list[dict]:
    """Rows of a data set: inline values, or Arrow IPC bytes as the browser gets them."""
    if isinstance(data, (bytes, bytearray)):
        table = pa.ipc.open_stream(io.BytesIO(data)).read_all()
        frame = table.to_pandas()
        return frame.astype(object).where(frame.notna(), None).to_dict(orient="records")
    return data


def resolved(spec: dict, datasets: dict) -> dict:
    """The spec with every named data set replaced by its rows (so that specs which name their data
    sets differently compare equal when they draw the same)."""
    def walk(node):
        if isinstance(node, dict):
            out = {}
            for key, value in node.items():
                if key == "data" and isinstance(value, dict) and set(value) == {"name"}:
                    out[key] = {"values": _frame(datasets[value["name"]])}
                else:
                    out[key] = walk(value)
            return out
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node
    spec = dict(spec)
    spec.pop("datasets", None)
    spec.pop("$schema", None)
    return walk(spec)


def assert_same(a, b, path="spec"):
    """Equal specs (numbers to 1e-12: an Arrow float and its JSON text may differ in the last bit)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for key in a:
            assert_same(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), (path, len(a), len(b))
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert b is not None and math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("overlay", [False, True])
def test_a_chart_from_its_parts_draws_what_altair_draws(results, kind, overlay):
    a, b = results
    cases = {"least effort": a, "least vibration": b} if overlay else {"least effort": a}
    parts = KINDS[kind](cases)
    fast, slow = figures.prepare_chart(parts), figures.prepare_chart(parts.chart())
    # what the browser gets: the spec without data, and the data sets as Arrow (the lines thinned)
    on_screen = figures.prepare_chart(dataclasses.replace(parts, frames=parts.screen_frames()).chart())
    assert_same(resolved(json.loads(fast.light), fast.datasets),
                resolved(json.loads(on_screen.light), on_screen.datasets))
    # what the files get: the full spec, data inline
    full_fast, full_slow = json.loads(fast.text), json.loads(slow.text)
    assert_same(resolved(full_fast, full_fast["datasets"]), resolved(full_slow, full_slow["datasets"]))


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_another_result_of_the_same_shape_reuses_the_skeleton_with_its_own_data(results, kind):
    a, b = results
    first, second = KINDS[kind]({"least effort": a}), KINDS[kind]({"least effort": b})
    assert (first.kind, first.shape) == (second.kind, second.shape)
    fa, fb = figures.prepare_chart(first), figures.prepare_chart(second)
    assert fa.light == fb.light                      # the browser keeps the chart and swaps its data
    assert fa.datasets != fb.datasets
    slow = figures.prepare_chart(dataclasses.replace(second, frames=second.screen_frames()).chart())
    assert_same(resolved(json.loads(fb.light), fb.datasets), resolved(json.loads(slow.light), slow.datasets))


def test_the_skeleton_carries_no_data_and_depends_on_the_shape_only(results):
    a, b = results
    spec = charts.torque_parts({"least effort": a}, 2).skeleton().to_dict(validate=False)
    text = json.dumps(spec)
    assert "datasets" not in spec and '"values"' not in text and '"data-0"' in text
    # another label is another shape: its legend differs
    other = charts.torque_parts({"pinned": a}, 2)
    assert other.shape != charts.torque_parts({"least effort": a}, 2).shape
    assert "pinned" in json.dumps(other.skeleton().to_dict(validate=False))


def test_no_result_gives_the_placeholder_by_either_path():
    parts = charts.time_series_parts({}, "deflection", 1)
    fast, slow = figures.prepare_chart(parts), figures.prepare_chart(parts.chart())
    assert_same(resolved(json.loads(fast.light), fast.datasets), resolved(json.loads(slow.light), slow.datasets))
    assert "no converged result to show" in fast.text


def test_a_missing_number_is_null_in_the_files(results):
    a, _ = results
    parts = charts.time_series_parts({"least effort": a}, "deflection", 1)
    frame = parts.frames["data-0"].copy()
    frame.loc[3, "value"] = float("nan")
    broken = charts.ChartParts(parts.kind, parts.shape, {"data-0": frame}, parts.draw)
    full = json.loads(figures.prepare_chart(broken).text)     # strict JSON: no NaN
    assert full["datasets"]["data-0"][3]["value"] is None
    assert isinstance(pd.DataFrame(full["datasets"]["data-0"]), pd.DataFrame)


def test_the_data_sets_are_the_bytes_streamlit_makes(results):
    from streamlit import dataframe_util
    a, b = results
    parts = charts.workspace_parts({"least effort": a, "least vibration": b})
    spec = figures.prepare_chart(parts)
    for name, frame in parts.frames.items():
        assert spec.datasets[name] == dataframe_util.convert_anything_to_arrow_bytes(frame)


def _farthest_left_out(frame, screen, tolerance=charts.SCREEN_TOLERANCE):
    """The largest distance from a row left out to the line drawn through the kept rows of its
    line, in the plot's width and height (x and y scaled to the frame's ranges), over all lines."""
    x0, xs = frame["t"].min(), np.ptp(frame["t"])
    y0, ys = frame["value"].min(), np.ptp(frame["value"])
    groups = [c for c in frame.columns if c not in ("t", "value")]
    worst = 0.0
    for key, line in (frame.groupby(groups, sort=False) if groups else [((), frame)]):
        key = key if isinstance(key, tuple) else (key,)
        kept = screen
        for column, value in zip(groups, key):
            kept = kept[kept[column] == value]
        kx, ky = ((kept["t"] - x0) / xs).to_numpy(), ((kept["value"] - y0) / ys).to_numpy()
        assert kx[0] == (line["t"].iloc[0] - x0) / xs and kx[-1] == (line["t"].iloc[-1] - x0) / xs  # ends kept
        for px, py in zip(((line["t"] - x0) / xs).to_numpy(), ((line["value"] - y0) / ys).to_numpy()):
            k = min(max(np.searchsorted(kx, px, side="right") - 1, 0), kx.size - 2)
            ax, ay, bx, by = kx[k], ky[k], kx[k + 1], ky[k + 1]
            norm = math.hypot(bx - ax, by - ay)
            d = abs((by - ay) * (px - ax) - (bx - ax) * (py - ay)) / norm if norm else math.hypot(px - ax, py - ay)
            worst = max(worst, d)
    return worst


@pytest.mark.parametrize("kind", ["time_series", "link_angle", "torque"])
def test_on_screen_a_line_is_drawn_from_fewer_rows_within_half_a_pixel(results, kind):
    """Every sample left out lies within SCREEN_TOLERANCE of the width and height of the plot
    from the line through the kept ones (a 1 000-pixel plot: half a pixel), each line keeps its
    ends, and the files keep every row."""
    a, b = results
    parts = KINDS[kind]({"least effort": a, "least vibration": b})
    frame, screen = parts.frames["data-0"], parts.screen_frames()["data-0"]
    assert len(screen) < 0.7 * len(frame)
    assert _farthest_left_out(frame, screen) <= charts.SCREEN_TOLERANCE * (1 + 1e-9)
    full = json.loads(figures.prepare_chart(parts).text)
    assert sum(len(v) for v in full["datasets"].values()) == len(frame)        # PNG and SVG: every row


def test_thinning_keeps_corners_and_missing_values_and_drops_straight_runs():
    t = np.linspace(0.0, 1.0, 101)
    straight = pd.DataFrame({"t": t, "value": 3.0 * t, "case": "a"})
    assert len(charts.thin_lines(straight)) == 2
    flat_then_ramp = pd.DataFrame({"t": t, "value": np.maximum(0.0, t - 0.5), "case": "a"})
    kept = charts.thin_lines(flat_then_ramp)
    assert list(kept["t"]) == [0.0, 0.5, 1.0]                                   # the corner stays
    gap = pd.DataFrame({"t": t, "value": np.where(np.abs(t - 0.3) < 0.02, np.nan, np.sin(9 * t)), "case": "a"})
    kept = charts.thin_lines(gap)
    assert kept["value"].isna().sum() == gap["value"].isna().sum()              # the gap stays a gap
    assert _farthest_left_out(gap.dropna(), kept.dropna()) <= charts.SCREEN_TOLERANCE * 3
    two = pd.concat([straight, straight.assign(case="b", value=-t)], ignore_index=True)
    assert list(charts.thin_lines(two)["case"]) == ["a", "a", "b", "b"]         # each line its own ends
    rng = np.random.default_rng(7)
    noisy = pd.DataFrame({"t": t, "value": rng.normal(size=t.size), "case": "a"})
    assert _farthest_left_out(noisy, charts.thin_lines(noisy)) <= charts.SCREEN_TOLERANCE * (1 + 1e-9)
