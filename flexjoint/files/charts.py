"""Altair charts of the results: the paper's figures and the search / study plots.

Pure functions: a :class:`~flexjoint.solvers.solve.Solution` (or a mapping ``label -> Solution``
for an overlay of cases, e.g. least effort against least vibration), a payload-search
result or a stiffness study in, an :class:`altair.Chart` out.  Nothing here imports
Streamlit; the pages render the charts and :mod:`flexjoint.files.export` turns them into PNG /
SVG files.

Figures follow M. Salehi, A. Nikoobin, "Optimal trajectory planning of flexible joint
manipulator: maximum load carrying capacity – minimum vibration":

* :func:`time_series` ``"deflection"`` — x5, x7 (Fig. 5), ``"deflection_rate"`` — x6, x8
  (Fig. 6), ``"motor_speed"`` — x2, x4 (Fig. 7), ``"link_angle"`` — θ1 = x1 + x5,
  θ3 = x3 + x7, ``"motor_angle"`` — x1, x3;
* :func:`torque` — u1, u2 with their bounds (Fig. 8; eqs. 22, 35, 36);
* :func:`workspace` — the end-effector path from start to end;
* :func:`arm_scrubber` — the arm drawn at one instant, a range slider in the browser picks
  the instant (an Altair parameter filtering a long-format pose table; no server round trip);
* :func:`costates` — x9 … x16 (eq. 33, exact form);
* :func:`search_history`, :func:`payload_vs_stiffness`, :func:`deflection_vs_stiffness`,
  :func:`vibration_vs_stiffness` — maximum payload search (Fig. 3) and the stiffness study.

State rows come from :mod:`flexjoint.model.layout` (x1..x8 in the paper's numbering).  Angles
are shown in degrees, speeds of the motors in rad/s (the unit of the no-load speed ωs of
the torque line, eq. 36), deflection rates in deg/s.  Every chart carries axis titles with
units, a legend, the width of its container (``width="container"``; the exporter fixes a
pixel width) and fonts big enough for a projector.

Every chart takes ``tr``, a translator of its titles, axis titles and legend words (English
texts in, the shown texts out; default: English as written).  The app passes the session's
language (:func:`flexjoint.app.i18n.chart_text`); the CLI and the files stay English.  Symbols,
units and keys inside a text are parameters (``{symbol}``), so that they stay as they are.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import altair as alt
import numpy as np
import pandas as pd

from flexjoint.model import layout

__all__ = [
    "time_x",
    "projector",
    "PROJECTOR_FONTS",
    "on_screen",
    "DARK_COLOURS",
    "QUANTITIES",
    "quantities",
    "joints_of",
    "CASE_COLORS",
    "as_cases",
    "case_label",
    "ChartParts",
    "time_series",
    "time_series_parts",
    "thin_lines",
    "SCREEN_TOLERANCE",
    "torque",
    "torque_parts",
    "workspace",
    "workspace_parts",
    "arm_scrubber",
    "arm_scrubber_parts",
    "pose_table",
    "costates",
    "costate_panel",
    "search_history",
    "key_title",
    "payload_vs_stiffness",
    "deflection_vs_stiffness",
    "vibration_vs_stiffness",
    "style",
]

#: Colours of up to six overlaid cases, in order (colour-blind safe, Tableau 10 subset).
CASE_COLORS = ("#1f5fa8", "#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#666666")
_HEIGHT = 360
#: Rows a chart may embed (Altair's default limit of its data transformer).
_MAX_ROWS = 5000
#: How far a line drawn on screen may pass from a sample it leaves out, as a fraction of the
#: plot's width and height (:func:`thin_lines`): a thousand-pixel plot, half a pixel.
SCREEN_TOLERANCE = 5e-4
_TIME_TITLE = "time t (s)"
_DEG = 180.0 / math.pi


def _identity(text: str) -> str:
    return text


#: A translator of chart texts (see the module's text): English text in, shown text out.
Translator = Callable[[str], str]


#: Pixels of plot width per tick of a time axis: d3's round steps (1, 2, 5 × 10^k) give at most
#: about 1.4 times the ticks asked for, so labels of up to four digits stay apart even at 20 px.
_PX_PER_TIME_TICK = 90


def time_x(tr: Translator, field: str = "t:Q") -> alt.X:
    """The time axis of a chart: its domain exactly [0, tf] (the data's first and last instant, not
    rounded out past tf), ticks at round values, as many as the plot's width holds apart (a Vega
    expression of ``width``: the plot as drawn, also when the page fits it to a column), the end
    labels inside the plot."""
    return alt.X(field, title=tr(_TIME_TITLE), scale=alt.Scale(nice=False, zero=False), axis=_spaced_axis())


def _spaced_axis() -> alt.Axis:
    """An x axis whose ticks sit at round values, one per :data:`_PX_PER_TIME_TICK` px of the plot's
    width at most (so that their labels never collide), the end labels inside the plot."""
    return alt.Axis(tickCount=alt.ExprRef(f"max(2, floor(width / {_PX_PER_TIME_TICK}))"),
                    labelFlush=True, labelOverlap=True)


def _joint_symbols(n: int) -> dict[str, tuple[str, ...]]:
    """Per quantity, the axis symbol of each joint of an ``n``-joint arm (the paper's numbering:
    link i is θ_{2i−1}, motor i θ_{2i}; rows from :mod:`flexjoint.model.layout`)."""
    lay = layout.layout(n)
    x = lambda row: f"x{row + 1}"  # noqa: E731 - the paper's 1-based state name
    link = lambda i: f"θ{2 * i + 1}"  # noqa: E731
    motor = lambda i: f"θ{2 * i + 2}"  # noqa: E731
    return {
        "deflection": tuple(f"{x(r)} = {link(i)} − {motor(i)}" for i, r in enumerate(lay.deflection)),
        "deflection_rate": tuple(f"{x(r)} = d{x(d)}/dt" for i, (r, d) in
                                 enumerate(zip(lay.deflection_rate, lay.deflection))),
        "motor_speed": tuple(f"{x(r)} = d{motor(i)}/dt" for i, r in enumerate(lay.motor_speed)),
        "motor_angle": tuple(f"{x(r)} = {motor(i)}" for i, r in enumerate(lay.motor_angle)),
        "link_angle": tuple(
            f"{link(i)} = {x(a)} + {x(d)} (link {i + 1}"
            f"{f' relative to link {i})' if i else ')'}"
            for i, (a, d) in enumerate(zip(lay.motor_angle, lay.deflection))),
    }


def quantities(n: int = 2) -> dict[str, dict[str, Any]]:
    """quantity -> figure (the paper's, for two joints), what, per joint the state rows to add and the
    axis symbol, unit factor and unit — for an arm of ``n`` joints."""
    lay = layout.layout(n)
    symbols = _joint_symbols(n)
    rows = {
        "deflection": tuple((r,) for r in lay.deflection),
        "deflection_rate": tuple((r,) for r in lay.deflection_rate),
        "motor_speed": tuple((r,) for r in lay.motor_speed),
        "motor_angle": tuple((r,) for r in lay.motor_angle),
        "link_angle": tuple(zip(lay.motor_angle, lay.deflection)),
    }
    meta = {
        "deflection": ("Fig. 5", "deflection", _DEG, "deg"),
        "deflection_rate": ("Fig. 6", "deflection rate", _DEG, "deg/s"),
        "motor_speed": ("Fig. 7", "motor speed", 1.0, "rad/s"),
        "motor_angle": ("", "motor angle", _DEG, "deg"),
        "link_angle": ("", "link angle", _DEG, "deg"),
    }
    return {q: dict(figure=fig if n == 2 else "", what=what, joints=rows[q], symbols=symbols[q],
                    factor=factor, unit=unit)
            for q, (fig, what, factor, unit) in meta.items()}


#: The quantities of the paper's two-joint arm (see :func:`quantities`).
QUANTITIES: dict[str, dict[str, Any]] = quantities(2)


def style(chart: alt.TopLevelMixin) -> alt.TopLevelMixin:
    """Fonts and layout for projection: 14–17 px text, legend below the plot."""
    return (chart
            .configure_axis(labelFontSize=14, titleFontSize=15, titleFontWeight="normal",
                            gridColor="#e4e4e4")
            .configure_legend(labelFontSize=14, titleFontSize=14, orient="top",
                              labelLimit=400, symbolStrokeWidth=3)
            .configure_title(fontSize=17, anchor="start", subtitleFontSize=14,
                             subtitleColor="#444444")
            .configure_view(strokeWidth=0))


#: Projector mode: text sizes (px) and how much thicker every line and point outline gets.
PROJECTOR_FONTS = {"axis": (18, 20), "legend": (18, 18), "title": (22, 18)}
PROJECTOR_STROKE = 1.6


def projector(spec: dict) -> dict:
    """A chart's Vega-Lite spec (a dict, as :meth:`to_dict` gives) for a projector: axis and legend
    text at 18–20 px, titles at 22 px, every line 1.6× as thick (a new dict; ``spec`` is kept)."""
    import copy

    out = copy.deepcopy(spec)

    def thicker(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "strokeWidth" and isinstance(value, (int, float)) and value > 0:
                    node[key] = round(value * PROJECTOR_STROKE, 2)
                elif key != "config":
                    thicker(value)
        elif isinstance(node, list):
            for item in node:
                thicker(item)

    thicker(out)
    config = out.setdefault("config", {})
    (al, at), (ll, lt), (tt, ts) = (PROJECTOR_FONTS[k] for k in ("axis", "legend", "title"))
    config.setdefault("axis", {}).update(labelFontSize=al, titleFontSize=at)
    config.setdefault("legend", {}).update(labelFontSize=ll, titleFontSize=lt, symbolSize=160)
    config.setdefault("title", {}).update(fontSize=tt, subtitleFontSize=ts)
    config.setdefault("header", {}).update(labelFontSize=al, titleFontSize=at)
    config.setdefault("line", {})["strokeWidth"] = round(2.5 * PROJECTOR_STROKE, 2)
    return out


#: On a dark page: the charts' dark ink (the arm, markers, grey notes) and their darker case
#: colours, each replaced by a lighter one of the same hue (the files keep the colours above).
DARK_COLOURS = {"#222222": "#e6e6e6", "#333333": "#d0d0d0", "#444444": "#c8c8c8",
                "#666666": "#a0a0a0", "#1f5fa8": "#4a8fe0", "#c0392b": "#e8604f"}
#: The grid on a page of either theme: grey at 22 % (on white the files' #e4e4e4, on the dark
#: theme's #0e1117 a faint #272a30).
SCREEN_GRID = "rgba(128, 128, 128, 0.22)"
#: Text marks without a colour of their own (Vega's default is black) on a dark page.
DARK_TEXT = "#f0f2f6"


def on_screen(spec: dict, dark: bool = False) -> dict:
    """A chart's Vega-Lite spec (a dict) for the app's page in its light or ``dark`` theme (a new
    dict; ``spec`` is kept).

    The text colours the files fix (the subtitle's grey) are left out, so that the page's theme
    gives them (Streamlit fills the axis, legend and title colours from the theme shown, also
    right after a switch in its menu); the grid is a grey that suits either background.  On a
    dark page the dark ink of :data:`DARK_COLOURS` becomes light.
    """
    import copy

    out = copy.deepcopy(spec)

    def lighter(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if isinstance(value, str):
                    node[key] = DARK_COLOURS.get(value.lower(), value)
                elif key != "datasets":
                    lighter(value)
        elif isinstance(node, list):
            for i, item in enumerate(node):
                if isinstance(item, str):
                    node[i] = DARK_COLOURS.get(item.lower(), item)
                else:
                    lighter(item)

    if dark:
        lighter(out)
    config = out.setdefault("config", {})
    config.setdefault("axis", {})["gridColor"] = SCREEN_GRID
    config.get("title", {}).pop("subtitleColor", None)
    if dark:
        config.setdefault("text", {}).setdefault("color", DARK_TEXT)
    return out


def as_cases(cases: Any) -> dict[str, Any]:
    """Normalise a Solution or a mapping ``label -> Solution`` to a dict of solved cases.

    Cases without samples (a failed solve returns empty arrays) are left out.
    """
    if cases is None:
        return {}
    if not isinstance(cases, Mapping):
        cases = {"this scenario": cases}
    return {str(k): s for k, s in cases.items() if s is not None and np.size(s.t) > 0}


def case_label(label: str, scenario: Any, tr: Translator = _identity) -> str:
    """A case's legend entry with the values it was solved at, e.g. "least effort (mp = 2 kg,
    k = 10000 N·m/rad, tf = 1 s)": beside pinned results of other values the weighting alone does
    not say which case is which (the stiffness per joint when the joints differ)."""
    if scenario is None:
        return tr(label)
    k = tuple(scenario.k)
    stiffness = f"{k[0]:g}" if len(set(k)) == 1 else "/".join(f"{v:g}" for v in k)
    values = f"mp = {scenario.payload:g} kg, k = {stiffness} N·m/rad, tf = {scenario.tf:g} s"
    return tr("{case} ({values})").format(case=tr(label), values=values)


def _color(labels: list[str], title: str | None = None) -> alt.Color:
    return alt.Color("case:N", title=title,
                     scale=alt.Scale(domain=labels, range=list(CASE_COLORS[:len(labels)])),
                     legend=alt.Legend(title=title))


def _samples(m: int, rows_per_sample: int) -> np.ndarray:
    """Indices of the samples of an ``m``-sample series to draw when each sample gives
    ``rows_per_sample`` rows of a chart: all of them, or every k-th (and the last) so that the chart
    stays within the rows Altair embeds (:data:`_MAX_ROWS`)."""
    step = max(1, math.ceil(m * rows_per_sample / _MAX_ROWS))
    return np.unique(np.r_[np.arange(0, m, step), m - 1])


@dataclass(frozen=True)
class ChartParts:
    """A chart split into its data and its drawing.

    ``frames`` are its data sets (name -> DataFrame).  ``draw(data)`` draws the chart from a mapping
    with the same names: the frames themselves (:meth:`chart`), or Altair's named data
    (:meth:`skeleton`: the chart without its data).  ``draw`` sees nothing of the result but the
    frames and ``shape`` — the titles, labels and sizes, hashable — so two results of the same
    ``kind`` and ``shape`` differ in their data only, and the app keeps one skeleton for them all
    (building an Altair chart costs tens of ms; the data alone a millisecond).
    """

    kind: str
    shape: tuple
    frames: Mapping[str, pd.DataFrame]
    draw: Callable[[Mapping[str, Any]], alt.TopLevelMixin]
    #: the frames that are lines of ``value`` over ``t`` (one per case and series): on screen they
    #: are drawn from fewer rows (:meth:`screen_frames`)
    lines: tuple[str, ...] = ()

    def chart(self) -> alt.TopLevelMixin:
        """The chart with its data inline (all of it: the files are drawn from this)."""
        return self.draw(self.frames)

    def screen_frames(self) -> dict[str, pd.DataFrame]:
        """The frames as drawn on screen: each of :attr:`lines` without the samples its line
        passes within :data:`SCREEN_TOLERANCE` of anyway (:func:`thin_lines`).  The browser's
        charts redraw from every row when a result changes (a live slider step: four charts of
        3 200 rows took most of the page's 0.35 s of script); the picture is the same."""
        return {name: thin_lines(f) if name in self.lines else f for name, f in self.frames.items()}

    def skeleton(self) -> alt.TopLevelMixin:
        """The chart with each data set named (``{"name": "data-0"}``) instead of inline."""
        return self.draw({name: alt.NamedData(name=name) for name in self.frames})


def _parts(kind: str, shape: tuple, frames: list[pd.DataFrame], draw: Callable[..., Any],
           tr: Translator, lines: tuple[int, ...] = ()) -> ChartParts:
    """Parts whose data sets are ``frames`` in order ("data-0", "data-1", …) and whose drawing is
    ``draw(shape, tr, data)``; ``lines``: the places of the frames that are lines (see
    :attr:`ChartParts.lines`)."""
    return ChartParts(kind, shape, {f"data-{i}": f for i, f in enumerate(frames)},
                      functools.partial(draw, shape, tr), tuple(f"data-{i}" for i in lines))


def _kept_by_line(x: np.ndarray, y: np.ndarray, tolerance: float, keep: np.ndarray | None = None) -> np.ndarray:
    """Which points of the polyline (x, y) to keep so that the line through the kept ones passes
    within ``tolerance`` of every point left out (Ramer–Douglas–Peucker): every stretch between two
    kept points whose farthest point is farther than ``tolerance`` from their chord is split there,
    all stretches at once, until none is.  ``keep``: points kept from the start (both ends always
    are); several lines one after another are thinned in one call when each line's ends are in it
    (no stretch then spans two lines)."""
    n = x.size
    keep = np.zeros(n, dtype=bool) if keep is None else keep.copy()
    keep[[0, n - 1]] = True
    if n <= 2:
        keep[:] = True
        return keep
    points = np.arange(n)
    while True:
        kept = np.flatnonzero(keep)
        seg = np.minimum(np.searchsorted(kept, points, side="right") - 1, kept.size - 2)
        i, j = kept[seg], kept[seg + 1]
        dx, dy = x[j] - x[i], y[j] - y[i]
        px, py = x - x[i], y - y[i]
        norm = np.hypot(dx, dy)
        d = np.where(norm > 0.0, np.abs(dy * px - dx * py) / np.where(norm > 0.0, norm, 1.0), np.hypot(px, py))
        d[keep] = 0.0
        order = np.lexsort((-d, seg))                         # per stretch, its farthest point first
        by_seg = seg[order]
        first = order[np.concatenate(([True], by_seg[1:] != by_seg[:-1]))]
        split = first[d[first] > tolerance]
        if split.size == 0:
            return keep
        keep[split] = True


def thin_lines(frame: pd.DataFrame, x: str = "t", y: str = "value",
               tolerance: float = SCREEN_TOLERANCE) -> pd.DataFrame:
    """The rows of ``frame`` that draw its lines (one per value of its other columns: case,
    series; each line's rows one after another) to within ``tolerance`` of the plot's width and
    height (x and y scaled to the frame's ranges): where a line is straight or flat at the
    screen's resolution, its inner samples go.  Every line keeps its ends; a row with a missing
    value is kept, with its neighbours (the line has a gap there)."""
    n = len(frame)
    if n <= 2:
        return frame
    xv = frame[x].to_numpy(dtype=float)
    yv = frame[y].to_numpy(dtype=float)
    finite = np.isfinite(xv) & np.isfinite(yv)
    if not finite.any():
        return frame
    span = lambda v: float(np.ptp(v[finite])) or 1.0  # noqa: E731
    xs = np.where(finite, (xv - np.min(xv[finite])) / span(xv), 0.0)
    ys = np.where(finite, (yv - np.min(yv[finite])) / span(yv), 0.0)
    key = np.zeros(n, dtype=np.int64)
    for column in (c for c in frame.columns if c not in (x, y)):   # one number per line
        codes, uniques = pd.factorize(frame[column], use_na_sentinel=False)
        key = key * (len(uniques) + 1) + codes
    keep = ~finite
    ends = np.flatnonzero(np.diff(key) != 0)                 # the last row of a line, the first of the next
    keep[ends] = keep[ends + 1] = True
    gaps = np.flatnonzero(~finite)
    keep[np.clip(gaps - 1, 0, n - 1)] = keep[np.clip(gaps + 1, 0, n - 1)] = True
    keep = _kept_by_line(xs, ys, tolerance, keep)
    return frame if keep.all() else frame.iloc[np.flatnonzero(keep)].reset_index(drop=True)


def _draw_empty(shape: tuple, tr: Translator, data: Mapping[str, Any]) -> alt.Chart:
    (title,) = shape
    chart = (alt.Chart(data["data-0"]).mark_text(fontSize=16, color="#666666")
             .encode(text="text:N")
             .properties(width="container", height=120, title=title))
    return style(chart)


def _empty_parts(title: str, tr: Translator = _identity, text: str | None = None) -> ChartParts:
    return _parts("empty", (title,), [pd.DataFrame({"text": [text or tr("no converged result to show")]})],
                  _draw_empty, tr)


def _empty(title: str, tr: Translator = _identity, text: str | None = None) -> alt.Chart:
    """A chart saying that there is nothing to show (keeps page layout stable); ``text``: why
    (default: no converged result)."""
    return _empty_parts(title, tr, text).chart()


def joints_of(cases: Any) -> int:
    """The number of joints of the arm of a Solution or of the first of several cases (2 when there is
    none: the paper's arm)."""
    cases = as_cases(cases)
    if not cases:
        return 2
    sol = next(iter(cases.values()))
    n = getattr(getattr(sol, "scenario", None), "n", None)
    return int(n) if n else max(np.shape(sol.u)[0], 1)


def _joint_index(joint: int, n: int = 2) -> int:
    if not (isinstance(joint, int) and 1 <= joint <= n):
        allowed = "1 or 2" if n == 2 else ("1" if n == 1 else f"1 to {n}")
        raise ValueError(f"joint = {joint!r} is not allowed: joint must be {allowed}")
    return joint - 1


def time_series(cases: Any, quantity: str, joint: int, figure: str | None = None,
                tr: Translator = _identity) -> alt.Chart:
    """One state quantity of one joint against time, one line per case.

    Parameters
    ----------
    cases : Solution or mapping label -> Solution
        Flexible-arm solutions of one arm of n joints (``x`` of shape (4n, m); 8 for the paper's two).
    quantity : {"deflection", "deflection_rate", "motor_speed", "motor_angle", "link_angle"}
        See :func:`quantities`.
    joint : 1 … n
    figure : str, optional
        Figure label for the title (default: the paper's figure of case 4-1, e.g. "Fig. 5", for two
        joints, none otherwise); "" for none.
    tr : callable, optional
        Translator of the texts (default: English).
    """
    return time_series_parts(cases, quantity, joint, figure, tr).chart()


def time_series_parts(cases: Any, quantity: str, joint: int, figure: str | None = None,
                      tr: Translator = _identity) -> ChartParts:
    """:func:`time_series` as its data and its drawing (:class:`ChartParts`)."""
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity = {quantity!r} is not allowed: choose one of "
                         f"{', '.join(QUANTITIES)}")
    n = joints_of(cases)
    q = quantities(n)[quantity]
    j = _joint_index(joint, n)
    rows, symbol = q["joints"][j], q["symbols"][j]
    figure = q["figure"] if figure is None else figure
    what = q["what"]
    head = tr("joint {joint}: {what}").format(joint=joint, what=tr(what))
    title = tr("{figure} — {title}").format(figure=tr(figure), title=head) if figure else head
    cases = as_cases(cases)
    if not cases:
        return _empty_parts(title, tr)
    frames = []
    for label, sol in cases.items():
        value = np.sum(sol.x[list(rows)], axis=0) * q["factor"]
        frames.append(pd.DataFrame({"t": sol.t, "value": value, "case": label}))
    data = pd.concat(frames, ignore_index=True)
    shape = (title, f"{tr(symbol)} ({q['unit']})", tuple(cases))
    return _parts("time_series", shape, [data], _draw_time_series, tr, lines=(0,))


def _draw_time_series(shape: tuple, tr: Translator, data: Mapping[str, Any]) -> alt.Chart:
    title, y_title, labels = shape
    labels = list(labels)
    chart = (alt.Chart(data["data-0"], title=alt.Title(title))
             .mark_line(strokeWidth=2.5)
             .encode(x=time_x(tr),
                     y=alt.Y("value:Q", title=y_title),
                     color=_color(labels),
                     strokeDash=alt.StrokeDash("case:N", legend=None,
                                               scale=alt.Scale(domain=labels,
                                                               range=_dashes(len(labels)))),
                     tooltip=[alt.Tooltip("case:N"), alt.Tooltip("t:Q", title="t (s)",
                                                                 format=".3f"),
                              alt.Tooltip("value:Q", title=y_title, format=".4g")])
             .properties(width="container", height=_HEIGHT))
    return style(chart)


def _dashes(n: int) -> list[list[int]]:
    """Solid for the first case, dashed for the next ones (readable in black and white)."""
    return [[1, 0], [8, 4], [2, 3], [12, 3, 2, 3], [4, 4], [1, 2]][:n]


def torque(cases: Any, joint: int, figure: str | None = None, tr: Translator = _identity) -> alt.Chart:
    """Motor torque of one joint with its lower and upper bound (Fig. 8; eqs. 22, 35, 36).

    Solid lines are the torques, thin dashed lines the bounds of the same case (with the
    speed–torque line of eq. 36 the bounds move with the motor speed).  ``joint`` is 1 … n;
    ``figure`` is the title's figure label (default the paper's "Fig. 8" for two joints, none
    otherwise; "" for none).
    """
    return torque_parts(cases, joint, figure, tr).chart()


def torque_parts(cases: Any, joint: int, figure: str | None = None,
                 tr: Translator = _identity) -> ChartParts:
    """:func:`torque` as its data and its drawing (:class:`ChartParts`)."""
    n = joints_of(cases)
    j = _joint_index(joint, n)
    if figure is None:
        figure = "Fig. 8" if n == 2 else ""
    head = tr("joint {joint}: torque {u} and its bounds").format(joint=joint, u=f"u{joint}")
    title = tr("{figure} — {title}").format(figure=tr(figure), title=head) if figure else head
    cases = as_cases(cases)
    if not cases:
        return _empty_parts(title, tr)
    frames = []
    for label, sol in cases.items():
        idx = _samples(sol.t.size, 3 * len(cases))  # an overlay of many cases: fewer samples each
        for series, values in (("torque", sol.u[j]), ("upper bound", sol.u_upper[j]),
                               ("lower bound", sol.u_lower[j])):
            frames.append(pd.DataFrame({"t": sol.t[idx], "value": values[idx], "case": label,
                                        "series": series}))
    data = pd.concat(frames, ignore_index=True)
    arcs = _bound_arcs(next(iter(cases.values())), j)
    return _parts("torque", (title, f"u{joint} (N·m)", tuple(cases), arcs is not None),
                  [data] + ([arcs] if arcs is not None else []), _draw_torque, tr, lines=(0,))


def _bound_arcs(sol: Any, j: int) -> pd.DataFrame | None:
    """Where the torque of joint ``j`` rides a bound, from the solution's Pontryagin certificate
    (:mod:`flexjoint.solvers.certificate`): rows start, end, side; None without a certificate."""
    cert = getattr(sol, "certificate", None)
    if cert is None:
        return None
    rows = [{"start": a.start, "end": a.end, "side": a.side} for a in cert.arcs if a.joint == j]
    return pd.DataFrame(rows, columns=["start", "end", "side"])


def _draw_torque(shape: tuple, tr: Translator, data: Mapping[str, Any]) -> alt.LayerChart:
    title, y_title, labels, shaded = shape
    labels = list(labels)
    base = alt.Chart(data["data-0"]).encode(
        x=time_x(tr),
        y=alt.Y("value:Q", title=y_title),
        color=_color(labels),
        detail="series:N",
        tooltip=[alt.Tooltip("case:N"), alt.Tooltip("series:N"),
                 alt.Tooltip("t:Q", title="t (s)", format=".3f"),
                 alt.Tooltip("value:Q", title="N·m", format=".4g")])
    torques = base.transform_filter(alt.datum.series == "torque").mark_line(strokeWidth=2.5)
    bounds = (base.transform_filter(alt.datum.series != "torque")
              .mark_line(strokeWidth=1.5, strokeDash=[6, 4], opacity=0.8))
    layers = [bounds, torques]
    subtitle = tr("solid: torque; dashed: lower and upper bound")
    if shaded:
        # the intervals on which the torque rides a bound (Pontryagin's certificate), under the lines
        names = {"upper": tr("rides its upper bound"), "lower": tr("rides its lower bound")}
        for side, colour in (("upper", "#d62728"), ("lower", "#1f77b4")):
            layers.insert(0, alt.Chart(data["data-1"]).transform_filter(alt.datum.side == side)
                          .mark_rect(opacity=0.12, color=colour)
                          .encode(x="start:Q", x2="end:Q",
                                  tooltip=[alt.Tooltip("start:Q", title=names[side], format=".3f"),
                                           alt.Tooltip("end:Q", title="…", format=".3f")]))
        subtitle = tr("solid: torque; dashed: its bounds; shaded: where it rides one")
    chart = alt.layer(*layers, title=alt.Title(title, subtitle=subtitle)).properties(
        width="container", height=_HEIGHT)
    return style(chart)


def _reach(sol: Any) -> float:
    """The reach of the arm, L1 + … + Ln (m)."""
    return float(sum(getattr(sol.scenario, "L", (1.0, 1.0))))


def _reach_text(n: int) -> str:
    """"L1 + L2" for the paper's arm; the sum of the n link lengths in general."""
    return " + ".join(f"L{i}" for i in range(1, n + 1))


_MARKER_NAMES = ("start (t = 0)", "end (t = tf)", "base joint")


def _markers(cases: dict[str, Any], tr: Translator = _identity) -> pd.DataFrame:
    first = next(iter(cases.values()))
    return pd.DataFrame({
        "x": [first.tip[0, 0], first.tip[0, -1], 0.0],
        "y": [first.tip[1, 0], first.tip[1, -1], 0.0],
        "marker": [tr(m) for m in _MARKER_NAMES],
    })


def _marker_scale(tr: Translator) -> dict:
    return dict(domain=[tr(m) for m in _MARKER_NAMES], range=["#2ca02c", "#c0392b", "#333333"])


def _marker_shapes(tr: Translator) -> dict:
    return dict(domain=[tr(m) for m in _MARKER_NAMES], range=["circle", "square", "triangle-up"])


def _workspace_axes(reach: float, half: float | None = None, fields: tuple[str, str] = ("x", "y")
                    ) -> tuple[alt.X, alt.Y]:
    """x and y at one scale, whatever the plot's size: the shorter side spans ±1.05 of the reach
    (or ±``half``) and the longer one as much more as it is longer (Vega's ``width`` and ``height``
    signals are the plot's size as drawn, also when the page fits the chart to its column).
    ``fields``: the data's columns for x and y."""
    r = reach * 1.05 if half is None else float(half)
    x_half = f"{r!r} * max(1, width / height)"
    y_half = f"{r!r} * max(1, height / width)"
    axis = alt.Axis(labelOverlap="greedy", tickMinStep=0.5)   # a wide plot: no crowded ticks
    fx, fy = fields
    return (alt.X(f"{fx}:Q", title="x (m)", axis=axis, scale=alt.Scale(domainMin=alt.ExprRef(f"-{x_half}"),
                                                                       domainMax=alt.ExprRef(x_half), nice=False)),
            alt.Y(f"{fy}:Q", title="y (m)", axis=axis, scale=alt.Scale(domainMin=alt.ExprRef(f"-{y_half}"),
                                                                       domainMax=alt.ExprRef(y_half), nice=False)))


def _circle_frame(reach: float) -> pd.DataFrame:
    a = np.linspace(0.0, 2.0 * np.pi, 181)
    return pd.DataFrame({"x": reach * np.cos(a), "y": reach * np.sin(a), "order": np.arange(a.size)})


def _reach_circle(reach: float, circle: Any = None, half: float | None = None) -> alt.Chart:
    """The reach circle, dashed (its points: ``circle``, by default :func:`_circle_frame`; ``half``:
    as for :func:`_workspace_axes`)."""
    x, y = _workspace_axes(reach, half)
    return (alt.Chart(_circle_frame(reach) if circle is None else circle)
            .mark_line(color="#bbbbbb", strokeDash=[3, 3], strokeWidth=1)
            .encode(x=x, y=y, order="order:Q"))


def workspace(cases: Any, size: int = 480, tr: Translator = _identity) -> alt.Chart:
    """End-effector path in the workspace (m), start and end marked, reach circle dashed.

    The plot fills its column, ``size`` px high, with x and y at one scale (the path and the
    reach circle undistorted at any width).
    """
    return workspace_parts(cases, size, tr).chart()


def workspace_parts(cases: Any, size: int = 480, tr: Translator = _identity) -> ChartParts:
    """:func:`workspace` as its data and its drawing (:class:`ChartParts`)."""
    title = tr("End-effector path in the workspace")
    cases = as_cases(cases)
    if not cases:
        return _empty_parts(title, tr)
    reach = max(_reach(s) for s in cases.values())
    frames = [pd.DataFrame({"x": s.tip[0], "y": s.tip[1], "t": s.t, "case": label})
              for label, s in cases.items()]
    data = pd.concat(frames, ignore_index=True)
    shape = (title, tr("dashed circle: reach {reach}").format(reach=_reach_text(joints_of(cases))),
             tuple(cases), reach, size)
    return _parts("workspace", shape, [_circle_frame(reach), data, _markers(cases, tr)], _draw_workspace, tr)


def _draw_workspace(shape: tuple, tr: Translator, data: Mapping[str, Any]) -> alt.LayerChart:
    title, subtitle, labels, reach, size = shape
    labels = list(labels)
    x, y = _workspace_axes(reach)
    path = (alt.Chart(data["data-1"]).mark_line(strokeWidth=2.5)
            .encode(x=x, y=y, order="t:Q", color=_color(labels),
                    strokeDash=alt.StrokeDash("case:N", legend=None,
                                              scale=alt.Scale(domain=labels,
                                                              range=_dashes(len(labels)))),
                    tooltip=[alt.Tooltip("case:N"), alt.Tooltip("t:Q", title="t (s)",
                                                                format=".3f"),
                             alt.Tooltip("x:Q", format=".3f"), alt.Tooltip("y:Q", format=".3f")]))
    marks = (alt.Chart(data["data-2"]).mark_point(size=160, filled=True, opacity=1)
             .encode(x=x, y=y,
                     color=alt.Color("marker:N", title=None, scale=alt.Scale(**_marker_scale(tr)),
                                     legend=alt.Legend(orient="bottom", direction="horizontal")),
                     shape=alt.Shape("marker:N", title=None,
                                     scale=alt.Scale(**_marker_shapes(tr))),
                     tooltip=["marker:N", alt.Tooltip("x:Q", format=".3f"),
                              alt.Tooltip("y:Q", format=".3f")]))
    chart = (alt.layer(_reach_circle(reach, data["data-0"]), path, marks,
                       title=alt.Title(title, subtitle=[subtitle, " "]))
             .resolve_scale(color="independent", shape="independent")
             .properties(width="container", height=size))
    return style(chart)


def _point_names(n: int) -> tuple[str, ...]:
    """Names of the drawn points of an ``n``-joint arm: the base, the joints after it, the tip
    (the paper's arm: base, elbow, tip)."""
    if n == 2:
        return ("base", "elbow", "tip")
    return ("base", *(f"joint {i}" for i in range(2, n + 1)), "tip")


def _link_ends(sol: Any) -> np.ndarray:
    """Ends of the links, shape (n, 2, m) (the last one is the tip)."""
    joints = getattr(sol, "joints", None)
    if joints is not None and np.size(joints):
        return np.asarray(joints)
    return np.stack([sol.elbow, sol.tip])


def pose_table(cases: Any, frames: int = 101) -> pd.DataFrame:
    """Long-format table of arm poses: one row per case, instant and point.

    Columns: ``case``, ``t`` (s), ``point`` (0 base, 1 … n−1 the joints after it, n the tip; the
    paper's arm: 0 base, 1 elbow, 2 tip), ``name``, ``x``, ``y`` (m).  ``frames`` instants are taken
    evenly from each solution's samples.
    """
    rows = []
    for label, sol in as_cases(cases).items():
        idx = np.unique(np.linspace(0, sol.t.size - 1, max(int(frames), 2)).round().astype(int))
        t = sol.t[idx]
        ends = _link_ends(sol)[:, :, idx]
        xs = np.vstack([np.zeros(idx.size), ends[:, 0]])
        ys = np.vstack([np.zeros(idx.size), ends[:, 1]])
        for point, name in enumerate(_point_names(ends.shape[0])):
            rows.append(pd.DataFrame({"case": label, "t": t, "point": point, "name": name,
                                      "x": xs[point], "y": ys[point]}))
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(
        columns=["case", "t", "point", "name", "x", "y"])


def arm_scrubber(cases: Any, frames: int = 101, size: int = 480, tr: Translator = _identity) -> alt.Chart:
    """The arm drawn at one instant; a range slider under the plot picks the instant.

    The whole motion is embedded as a long-format pose table (:func:`pose_table`); the
    slider is an Altair parameter ``t_now`` and the chart filters the rows whose time is
    within half a frame of it, so scrubbing runs in the browser without a server rerun.
    The tip path is drawn faintly behind the arm, the payload as a square at the tip.
    """
    return arm_scrubber_parts(cases, frames, size, tr).chart()


def arm_scrubber_parts(cases: Any, frames: int = 101, size: int = 480,
                       tr: Translator = _identity) -> ChartParts:
    """:func:`arm_scrubber` as its data and its drawing (:class:`ChartParts`)."""
    title = tr("The arm at time t")
    cases = as_cases(cases)
    if not cases:
        return _empty_parts(title, tr)
    poses = pose_table(cases, frames)
    tf = float(poses["t"].max())
    step = tf / (max(int(frames), 2) - 1)
    reach = max(_reach(s) for s in cases.values())
    paths = pd.concat([pd.DataFrame({"x": s.tip[0], "y": s.tip[1], "t": s.t, "case": label})
                       for label, s in cases.items()], ignore_index=True)
    shape = (title, tuple(cases), reach, tf, step, joints_of(cases), size)
    return _parts("arm_scrubber", shape, [_circle_frame(reach), paths, poses], _draw_arm_scrubber, tr)


def _draw_arm_scrubber(shape: tuple, tr: Translator, data: Mapping[str, Any]) -> alt.LayerChart:
    title, labels, reach, tf, step, n, size = shape   # point n is the tip
    labels = list(labels)
    t_now = alt.param(name="t_now", value=0.0,
                      bind=alt.binding_range(min=0.0, max=tf, step=step, name=tr(_TIME_TITLE) + " "))
    x, y = _workspace_axes(reach)
    now = alt.expr.abs(alt.datum.t - t_now) < step / 2
    ghost = (alt.Chart(data["data-1"]).mark_line(strokeWidth=1.5, opacity=0.35)
             .encode(x=x, y=y, order="t:Q", color=_color(labels)))
    base = alt.Chart(data["data-2"]).transform_filter(now)
    links = base.mark_line(strokeWidth=6, opacity=0.9).encode(
        x=x, y=y, order="point:O", color=_color(labels), detail="case:N")
    joints = base.transform_filter(alt.datum.point < n).mark_point(
        size=110, filled=True, color="#222222", opacity=1).encode(x=x, y=y)
    payload = base.transform_filter(alt.datum.point == n).mark_square(
        size=220, color="#222222", opacity=1).encode(
        x=x, y=y, tooltip=[alt.Tooltip("case:N"), alt.Tooltip("t:Q", title="t (s)", format=".3f"),
                           alt.Tooltip("x:Q", format=".3f"), alt.Tooltip("y:Q", format=".3f")])
    clock = (base.transform_filter(alt.datum.point == n)
             .transform_aggregate(t="min(t)")
             .transform_calculate(label="'t = ' + format(datum.t, '.2f') + ' s'")
             .mark_text(align="left", baseline="top", fontSize=18, fontWeight="bold")
             .encode(x=alt.value(8), y=alt.value(8), text="label:N"))
    chart = (alt.layer(_reach_circle(reach, data["data-0"]), ghost, links, joints, payload, clock,
                       title=alt.Title(title, subtitle=[tr("drag the slider under the plot"),
                                                        tr("square: payload; faint line: tip path")]))
             .add_params(t_now)
             .properties(width="container", height=size))
    return style(chart)


def _costate_names(sol: Any, tr: Translator) -> list[str]:
    """The panels' names of the costates of ``sol`` (flexible: with the state each belongs to)."""
    lay = layout.layout(joints_of(sol))
    n = sol.costate.shape[0]
    if getattr(sol, "model", "flexible" if n == lay.n_states else "rigid") == "flexible":
        return [tr("{costate} (costate of {state}: {label})").format(
            costate=lay.costate_names[i], state=f"x{i + 1}", label=tr(lay.state_labels[i])) for i in range(n)]
    return [tr("costate of {state}").format(state=tr(lay.rigid_state_labels[i])) for i in range(n)]


def _costates_title(sol: Any, tr: Translator) -> str:
    joints = joints_of(sol) if sol is not None else 2
    return tr("Costates {first} … {last} (ψ = ∂J/∂x: the price of each state)").format(
        first=f"x{4 * joints + 1}", last=f"x{8 * joints}")


def _costate_line(data: pd.DataFrame, tr: Translator) -> alt.Chart:
    return (alt.Chart(data)
            .mark_line(strokeWidth=2, color=CASE_COLORS[0])
            .encode(x=time_x(tr),
                    y=alt.Y("value:Q", title=tr("costate")),
                    tooltip=[alt.Tooltip("costate:N"), alt.Tooltip("t:Q", format=".3f"),
                             alt.Tooltip("value:Q", format=".4g")]))


def costates(sol: Any, columns: int = 2, width: int = 330, tr: Translator = _identity) -> alt.Chart:
    """The 4n costates (x9 … x16 for the paper's two joints; ψ' = −∂H/∂x, exact eq. 33), one small
    panel each, in one figure (the file to download; the page shows :func:`costate_panel` s).

    Each panel has its own y scale: the costates differ by orders of magnitude.
    """
    title = _costates_title(sol, tr)
    if sol is None or np.size(sol.t) == 0:
        return _empty(title, tr)
    names = _costate_names(sol, tr)
    n = len(names)
    idx = _samples(sol.t.size, n)  # 16 costates of four joints: every second sample
    data = pd.concat([pd.DataFrame({"t": sol.t[idx], "value": sol.costate[i][idx], "costate": names[i],
                                    "order": i}) for i in range(n)], ignore_index=True)
    chart = (_costate_line(data, tr)
             .properties(width=width, height=130)
             .facet(facet=alt.Facet("costate:N", title=None, sort=names,
                                    header=alt.Header(labelFontSize=13, labelLimit=260)),
                    columns=columns, title=alt.Title(title))
             .resolve_scale(y="independent"))
    return style(chart)


def costate_panel(sol: Any, i: int, height: int = 200, tr: Translator = _identity, direct: Any = None) -> alt.Chart:
    """Costate ``i`` (0-based: x9 is 0 for two joints) of ``sol`` alone, as wide as its column: the
    page lays the panels out in columns that stack on a phone.

    ``direct``: a :class:`~flexjoint.solvers.direct.DirectResult` of the same problem whose costate
    estimates (its defect multipliers, at the interval midpoints) are drawn dashed over the line.
    """
    if sol is None or np.size(sol.t) == 0:
        return _empty(_costates_title(sol, tr), tr)
    names = _costate_names(sol, tr)
    if not 0 <= int(i) < len(names):
        raise ValueError(f"i = {i!r} is not allowed: must be 0 … {len(names) - 1} (one of the {len(names)} costates)")
    data = pd.DataFrame({"t": sol.t, "value": sol.costate[i], "costate": names[i]})
    title = alt.Title(names[i], fontSize=14, fontWeight="normal")
    if direct is None or getattr(direct, "costate", None) is None:
        return style(_costate_line(data, tr).properties(width="container", height=height, title=title))
    methods = [tr("indirect (this solution)"), tr("direct method (its multipliers)")]
    both = pd.concat([data.assign(method=methods[0]),
                      pd.DataFrame({"t": direct.costate_t, "value": direct.costate[i], "costate": names[i],
                                    "method": methods[1]})], ignore_index=True)
    chart = (alt.Chart(both).mark_line(strokeWidth=2)
             .encode(x=time_x(tr), y=alt.Y("value:Q", title=tr("costate")),
                     color=alt.Color("method:N", title=None, sort=methods,
                                     scale=alt.Scale(domain=methods, range=[CASE_COLORS[0], CASE_COLORS[1]]),
                                     legend=alt.Legend(orient="top", direction="vertical")),
                     strokeDash=alt.StrokeDash("method:N", sort=methods, legend=None,
                                               scale=alt.Scale(domain=methods, range=[[1, 0], [6, 3]])),
                     tooltip=[alt.Tooltip("method:N"), alt.Tooltip("t:Q", format=".3f"),
                              alt.Tooltip("value:Q", format=".4g")])
             .properties(width="container", height=height, title=title))
    return style(chart)


# ---------------------------------------------------------------- payload and stiffness
def _history_frame(result: Any, tr: Translator = _identity) -> pd.DataFrame:
    rows = [{"step": int(getattr(s, "index", i)), "payload": float(s.payload),
             "outcome": tr("converged") if s.converged else tr("did not converge"),
             "message": str(getattr(s, "message", ""))}
            for i, s in enumerate(getattr(result, "history", None) or [])]
    return pd.DataFrame(rows, columns=["step", "payload", "outcome", "message"])


def _reference_rules(result: Any, paper: Mapping[str, float] | None, tr: Translator) -> list[alt.Chart]:
    """Dashed horizontal rules at the payload found and, when given, the paper's values."""
    refs = []
    found = getattr(result, "payload", None)
    if found is not None and np.isfinite(found):
        refs.append({"label": tr("found: {payload}").format(payload=f"{found:.2f} kg"), "payload": float(found)})
    for label, value in (paper or {}).items():
        refs.append({"label": f"{label}: {value:g} kg", "payload": float(value)})
    if not refs:
        return []
    return [alt.Chart(pd.DataFrame(refs)).mark_rule(strokeDash=[6, 4], strokeWidth=1.5).encode(
        y="payload:Q",
        stroke=alt.Stroke("label:N", title=tr("reference"),
                          scale=alt.Scale(range=["#1f5fa8", "#7570b3", "#e7298a"])))]


#: IPOPT's primal infeasibility below which an iterate counts as meeting the constraints (its
#: acceptable constraint violation, ``constr_viol_tol``'s default order).
_IPOPT_FEASIBLE = 1e-4


def _direct_history(result: Any, direct: Any, paper: Mapping[str, float] | None,
                    tr: Translator) -> alt.Chart:
    """The direct method's search: the payload of IPOPT's iterate at each iteration, marked by
    whether the iterate met the constraints (the path the NLP took to its maximum)."""
    title = tr("Direct method: the payload at each IPOPT iteration")
    payload = np.asarray(direct.iterate_payload, float)
    infeasibility = np.asarray(getattr(direct, "iterate_infeasibility", None)
                               if getattr(direct, "iterate_infeasibility", None) is not None
                               else np.full(payload.size, np.nan), float)
    outcomes = [tr("constraints met"), tr("constraints not yet met")]
    data = pd.DataFrame({"iteration": np.arange(payload.size), "payload": payload,
                         "infeasibility": infeasibility[:payload.size],
                         "outcome": np.where(infeasibility[:payload.size] <= _IPOPT_FEASIBLE,
                                             outcomes[0], outcomes[1])})
    data = data[np.isfinite(data["payload"])]
    x = alt.X("iteration:Q", title=tr("IPOPT iteration"), scale=alt.Scale(nice=False),
              axis=alt.Axis(tickMinStep=1, format="d"))
    y = alt.Y("payload:Q", title=tr("payload of the iterate mp (kg)"))
    line = alt.Chart(data).mark_line(color="#999999", strokeWidth=1.5).encode(x=x, y=y)
    points = alt.Chart(data).mark_point(size=70, filled=True, opacity=1).encode(
        x=x, y=y,
        color=alt.Color("outcome:N", title=tr("the iterate"),
                        scale=alt.Scale(domain=outcomes, range=["#1b9e77", "#c0392b"]),
                        legend=alt.Legend(orient="bottom", direction="vertical")),   # a phone: not off the side
        shape=alt.Shape("outcome:N", title=tr("the iterate"),
                        scale=alt.Scale(domain=outcomes, range=["circle", "cross"]),
                        legend=alt.Legend(orient="bottom", direction="vertical")),
        tooltip=[alt.Tooltip("iteration:Q", title=tr("IPOPT iteration")),
                 alt.Tooltip("payload:Q", title=tr("payload (kg)"), format=".3f"),
                 alt.Tooltip("infeasibility:Q", title=tr("primal infeasibility"), format=".2e"), "outcome:N"])
    subtitle = tr("{n} iterations from the guess to the maximum; an iterate meets the constraints when "
                  "IPOPT's primal infeasibility is at most {tol}").format(n=payload.size - 1,
                                                                         tol=f"{_IPOPT_FEASIBLE:g}")
    chart = (alt.layer(line, points, *_reference_rules(result, paper, tr),
                       title=alt.Title(_fit_title(title), subtitle=_wrapped(subtitle)))
             .resolve_scale(color="independent", shape="independent")
             .properties(width="container", height=_HEIGHT))
    return style(chart)


def search_history(result: Any, paper: Mapping[str, float] | None = None,
                   tr: Translator = _identity) -> alt.Chart:
    """Payload tried at each step of the search (Fig. 3), green if the BVP converged.

    Horizontal rules mark the maximum found and, when given, the paper's values.  The direct
    method (one NLP, not a sequence of trials) draws the payload of IPOPT's iterate at each
    iteration instead (:func:`_direct_history`); a search of a single trial draws no chart of one
    dot but says so.
    """
    title = tr("Maximum-payload search: payload tried at each step")
    if getattr(result, "method", None) == "direct":
        direct = (getattr(result, "details", None) or {}).get("result")
        path = getattr(direct, "iterate_payload", None)
        if path is not None and np.isfinite(np.asarray(path, float)).sum() >= 2:
            return _direct_history(result, direct, paper, tr)
        return _empty(tr("Direct method: the payload at each IPOPT iteration"), tr,
                      tr("no IPOPT iterations recorded for this result"))
    data = _history_frame(result, tr)
    if data.empty:
        return _empty(title, tr)
    if len(data) < 2:
        return _empty(title, tr, tr("one trial only: {payload}, {outcome}").format(
            payload=f"{data['payload'].iloc[0]:g} kg", outcome=data["outcome"].iloc[0]))
    outcomes = [tr("converged"), tr("did not converge")]
    outcome = alt.Color("outcome:N", title=tr("BVP at this payload"),
                        scale=alt.Scale(domain=outcomes, range=["#1b9e77", "#c0392b"]))
    line = alt.Chart(data).mark_line(color="#999999", strokeWidth=1.5).encode(
        x=alt.X("step:Q", title=tr("search step"), axis=alt.Axis(tickMinStep=1, format="d")),
        y=alt.Y("payload:Q", title=tr("payload mp (kg)")))
    points = alt.Chart(data).mark_point(size=110, filled=True, opacity=1).encode(
        x="step:Q", y="payload:Q", color=outcome,
        shape=alt.Shape("outcome:N", title=tr("BVP at this payload"),
                        scale=alt.Scale(domain=outcomes, range=["circle", "cross"])),
        tooltip=["step:Q", alt.Tooltip("payload:Q", title=tr("payload (kg)"), format=".3f"),
                 "outcome:N", "message:N"])
    chart = (alt.layer(line, points, *_reference_rules(result, paper, tr), title=alt.Title(title))
             .resolve_scale(color="independent", shape="independent")
             .properties(width="container", height=_HEIGHT))
    return style(chart)


def _study_joints(study: Any) -> int:
    """The number of joints of a stiffness study (the length of its points' peak deflections)."""
    for p in getattr(study, "points", None) or []:
        if np.isfinite(p.stiffness):
            return max(len(tuple(p.peak_deflection)), 1)
    return 2


def _study_frame(study: Any) -> pd.DataFrame:
    n = _study_joints(study)
    deflections = [f"deflection_{i}" for i in range(1, n + 1)]
    rows = []
    for p in getattr(study, "points", None) or []:
        if not np.isfinite(p.stiffness):
            continue  # the rigid arm, shown as a reference line
        peaks = (tuple(p.peak_deflection) + (np.nan,) * n)[:n]
        rows.append({"stiffness": float(p.stiffness), "max_payload": float(p.max_payload),
                     "success": bool(p.success),
                     **{name: float(d) * _DEG for name, d in zip(deflections, peaks)},
                     "vibration_rms": float(p.vibration_rms),
                     "message": str(getattr(p, "message", ""))})
    return pd.DataFrame(rows, columns=["stiffness", "max_payload", "success", *deflections,
                                       "vibration_rms", "message"])


_K_TITLE = "joint stiffness k (N·m/rad, log scale)"


def _k_x(data: pd.DataFrame, tr: Translator = _identity) -> alt.X:
    """Log stiffness axis spanning the data (a little padding either side)."""
    lo, hi = float(data["stiffness"].min()), float(data["stiffness"].max())
    return alt.X("stiffness:Q", scale=alt.Scale(type="log", domain=[lo / 1.15, hi * 1.15],
                                                nice=False), title=tr(_K_TITLE))


def payload_vs_stiffness(study: Any, tr: Translator = _identity) -> alt.Chart:
    """Maximum payload against joint stiffness (log x), the rigid arm as a dashed rule."""
    title = tr("Maximum payload against joint stiffness")
    data = _study_frame(study)
    data = data[np.isfinite(data["max_payload"])] if not data.empty else data
    if data.empty:
        return _empty(title, tr)
    x = _k_x(data, tr)
    line = alt.Chart(data).mark_line(point=alt.OverlayMarkDef(size=90, filled=True,
                                                              color=CASE_COLORS[0]),
                                     strokeWidth=2.5, color=CASE_COLORS[0]).encode(
        x=x, y=alt.Y("max_payload:Q", title=tr("maximum payload mp (kg)"),
                     scale=alt.Scale(zero=False, padding=20)),
        tooltip=[alt.Tooltip("stiffness:Q", title="k (N·m/rad)", format=",.0f"),
                 alt.Tooltip("max_payload:Q", title=tr("max payload (kg)"), format=".3f"),
                 "message:N"])
    layers = [line]
    rigid = getattr(study, "rigid_max_payload", None)
    subtitle = tr("points: flexible joints (the axis does not start at 0)")
    if rigid is not None and np.isfinite(rigid):
        ref = pd.DataFrame({"payload": [float(rigid)],
                            "label": [tr("rigid arm: {payload}").format(payload=f"{float(rigid):.2f} kg")]})
        layers.append(alt.Chart(ref).mark_rule(strokeDash=[8, 4], strokeWidth=2).encode(
            y="payload:Q", stroke=alt.Stroke("label:N", title=tr("reference"),
                                             scale=alt.Scale(range=["#c0392b"]))))
        subtitle = tr("points: flexible joints (the axis does not start at 0); dashed line: the rigid arm (k → ∞)")
    chart = (alt.layer(*layers, title=alt.Title(title, subtitle=subtitle))
             .properties(width="container", height=_HEIGHT + 20))
    return style(chart)


def _study_log_line(long: pd.DataFrame, data: pd.DataFrame, field: str, y_title: str,
                    series: str | None, title: alt.Title, tr: Translator = _identity) -> alt.Chart:
    """Points joined by lines on log–log axes: ``field`` against stiffness, one line per
    value of ``series`` (or a single line)."""
    tooltip = [alt.Tooltip("stiffness:Q", title="k (N·m/rad)", format=",.0f")]
    tooltip += [f"{series}:N"] if series else []
    tooltip += [alt.Tooltip(f"{field}:Q", title=y_title, format=".4g")]
    encoding = dict(x=_k_x(data, tr), y=alt.Y(f"{field}:Q", title=y_title, scale=alt.Scale(type="log")),
                    tooltip=tooltip)
    if series:
        encoding["color"] = alt.Color(f"{series}:N", title=tr(series),
                                      scale=alt.Scale(range=list(CASE_COLORS[:max(2, long[series].nunique())])))
        mark = dict(point=alt.OverlayMarkDef(size=90, filled=True))
    else:
        mark = dict(color=CASE_COLORS[1],
                    point=alt.OverlayMarkDef(size=90, filled=True, color=CASE_COLORS[1]))
    chart = (alt.Chart(long, title=title).mark_line(strokeWidth=2.5, **mark)
             .encode(**encoding).properties(width="container", height=_HEIGHT))
    return style(chart)


def deflection_vs_stiffness(study: Any, tr: Translator = _identity) -> alt.Chart:
    """Peak joint deflections |x5|, |x7| (deg) against stiffness at the study's payload."""
    payload = getattr(study, "payload", None)
    title = tr("Peak joint deflection against stiffness")
    subtitle = tr("at the fixed payload {payload}").format(payload=f"{payload:g} kg") if payload is not None else ""
    data = _study_frame(study)
    if data.empty:
        return _empty(title, tr)
    n = _study_joints(study)
    rows = layout.layout(n).deflection
    long = data.melt(id_vars=["stiffness", "success"],
                     value_vars=[f"deflection_{i}" for i in range(1, n + 1)],
                     var_name="joint", value_name="deflection")
    long["joint"] = long["joint"].map({f"deflection_{i + 1}": tr("joint {joint}: max {x}").format(
                                           joint=i + 1, x=f"|x{r + 1}|") for i, r in enumerate(rows)})
    long = long[np.isfinite(long["deflection"])]
    return _study_log_line(long, data, "deflection", tr("peak deflection (deg)"), "joint",
                           alt.Title(title, subtitle=subtitle), tr)


def vibration_vs_stiffness(study: Any, tr: Translator = _identity) -> alt.Chart:
    """RMS vibration (the deflections and their rates together, x5..x8 for two joints, as in the cost)
    against stiffness."""
    payload = getattr(study, "payload", None)
    lay = layout.layout(_study_joints(study))
    title = tr("RMS vibration against stiffness")
    data = _study_frame(study)
    data = data[np.isfinite(data["vibration_rms"])] if not data.empty else data
    if data.empty:
        return _empty(title, tr)
    first = (tr("at the fixed payload {payload}; RMS over time of {deflections} (rad)").format(
                 payload=f"{payload:g} kg", deflections=_names(lay.deflection)) if payload is not None
             else tr("RMS over time of {deflections} (rad)").format(deflections=_names(lay.deflection)))
    return _study_log_line(data, data, "vibration_rms", tr("RMS vibration"), None, alt.Title(
        title, subtitle=[first, tr("and of their rates {rates} (rad/s) together").format(
            rates=_names(lay.deflection_rate))]), tr)


def _names(rows: Any) -> str:
    """The paper's names of state rows, e.g. "x5, x7"."""
    return ", ".join(f"x{r + 1}" for r in rows)


# ------------------------------------------------------------------ sweeps and the workspace map
# (flexjoint.studies.sweep, flexjoint.studies.workspace)
_SWEEP_LABELS = {
    "max_payload": "maximum payload mp (kg)",
    "direct_max_payload": "maximum payload, direct method (kg)",
    "cost": "total cost J",
    "peak_deflection": "peak deflection max(|x5|, |x7|) (rad)",
    "vibration_rms": "RMS vibration of x5..x8",
    "peak_torque": "peak motor torque max |u| (N·m)",
}


def _sweep_labels(result: Any) -> dict[str, str]:
    """Axis titles of the sweep's columns, with the state names of its arm of n joints."""
    n = getattr(getattr(result, "scenario", None), "n", 2)
    if n == 2:
        return _SWEEP_LABELS
    lay = layout.layout(n)
    peaks = ", ".join(f"|x{r + 1}|" for r in lay.deflection)
    return {**_SWEEP_LABELS, "peak_deflection": f"peak deflection max({peaks}) (rad)",
            "vibration_rms": f"RMS vibration of x{2 * n + 1}..x{4 * n}"}


def key_title(key: str, tr: Translator = _identity) -> str:
    """An axis or column title of a swept scenario key: its quantity, the key and its unit, e.g.
    "final time (motion.tf, s)"; a map's end point "x (m)", "y (m)"."""
    from flexjoint.model.scenario import FIELD_SPECS

    spec = FIELD_SPECS.get(key)
    if spec is None:
        return f"{key} (m)" if key in ("x", "y") else key
    if spec.unit:
        return tr("{what} ({key}, {unit})").format(what=tr(spec.what), key=key, unit=spec.unit)
    return tr("{what} ({key})").format(what=tr(spec.what), key=key)


def spring_energy(exchanges: Mapping[str, Any], tr: Translator = _identity) -> alt.Chart:
    """Energy held by the joint springs over the motion, ½ Σ k_i δ_i² (J), one line per case
    (``{label: SpringExchange}``, :func:`flexjoint.studies.stiffness.spring_exchange`)."""
    title = tr("Energy stored in the joint springs")
    if not exchanges:
        return _empty(title, tr)
    data = pd.concat([pd.DataFrame({"t": e.t, "energy": e.energy, "case": label})
                      for label, e in exchanges.items()], ignore_index=True)
    labels = list(exchanges)
    chart = (alt.Chart(data).mark_line(strokeWidth=2.5)
             .encode(x=time_x(tr),
                     y=alt.Y("energy:Q", title="½ Σ kᵢ δᵢ² (J)"),
                     color=_color(labels, tr("stiffness")),
                     tooltip=[alt.Tooltip("case:N"), alt.Tooltip("t:Q", title="t (s)", format=".3f"),
                              alt.Tooltip("energy:Q", title="J", format=".4g")])
             .properties(title=alt.Title(title, subtitle=tr("what the springs take up and give back "
                                                             "during the motion")),
                         width="container", height=_HEIGHT))
    return style(chart)


def _sweep_frame(result: Any, column: str) -> pd.DataFrame:
    rows = []
    for p in result.points:
        row = {key: float(v) for key, v in zip(result.keys, p.values)}
        row.update(value=float(getattr(p, column)), status=p.state, message=p.message)
        rows.append(row)
    return pd.DataFrame(rows)


def _axis_scale(values: Any) -> alt.Scale:
    """Log scale for a grid that is log-spaced (positive, constant ratio), else linear."""
    v = np.sort(np.asarray(values, float))
    if v.size >= 3 and v[0] > 0 and np.allclose(np.diff(np.log(v)), np.log(v[1] / v[0]), rtol=1e-6) \
            and not np.allclose(np.diff(v), v[1] - v[0], rtol=1e-6):
        return alt.Scale(type="log")
    return alt.Scale(zero=False, nice=False)


def sweep_line(result: Any, column: str | None = None, tr: Translator = _identity) -> alt.Chart:
    """A 1-D sweep: ``column`` (default the sweep's metric) against the swept key; points that did not
    converge are left out (they are in the table)."""
    column = column or result.column
    labels = _sweep_labels(result)
    key = result.keys[0]
    label = tr(labels.get(column, column))
    title = tr("{metric} against {key}").format(metric=label, key=key)
    data = _sweep_frame(result, column)
    data = data[np.isfinite(data["value"])] if not data.empty else data
    if data.empty:
        return _empty(title, tr)
    field = key.replace(".", "_").replace("[", "_").replace("]", "")
    data = data.rename(columns={key: field})
    chart = (alt.Chart(data).mark_line(point=alt.OverlayMarkDef(size=80, filled=True, color=CASE_COLORS[0]),
                                       strokeWidth=2.5, color=CASE_COLORS[0])
             .encode(x=alt.X(f"{field}:Q", title=key_title(key, tr), scale=_axis_scale(result.axes[0]),
                             axis=_spaced_axis()),
                     y=alt.Y("value:Q", title=label, scale=alt.Scale(zero=False)),
                     tooltip=[alt.Tooltip(f"{field}:Q", title=key_title(key, tr), format=".4g"),
                              alt.Tooltip("value:Q", title=column, format=".4f"), "status:N", "message:N"])
             .properties(title=alt.Title(title, subtitle=tr("points: converged grid points")),
                         width="container", height=_HEIGHT))
    return style(chart)


def sweep_heatmap(result: Any, column: str | None = None, tr: Translator = _identity) -> alt.Chart:
    """A 2-D sweep: ``column`` over the grid of the two keys, one cell per point (grey: no answer)."""
    column = column or result.column
    labels = _sweep_labels(result)
    k1, k2 = result.keys
    label = tr(labels.get(column, column))
    title = tr("{metric} over {keys}").format(metric=label, keys=f"{k1} × {k2}")
    data = _sweep_frame(result, column)
    if data.empty:
        return _empty(title, tr)
    f1, f2 = (k.replace(".", "_").replace("[", "_").replace("]", "") for k in (k1, k2))
    data = data.rename(columns={k1: f1, k2: f2})
    data[f1 + "_label"] = [f"{v:.4g}" for v in data[f1]]
    data[f2 + "_label"] = [f"{v:.4g}" for v in data[f2]]
    order1 = [f"{v:.4g}" for v in result.axes[0]]
    order2 = [f"{v:.4g}" for v in result.axes[1]][::-1]
    base = alt.Chart(data).encode(x=alt.X(f"{f1}_label:O", title=key_title(k1, tr), sort=order1),
                                  y=alt.Y(f"{f2}_label:O", title=key_title(k2, tr), sort=order2))
    ok = data[np.isfinite(data["value"])]
    bad = data[~np.isfinite(data["value"])]
    layers = [base.mark_rect().encode(
        color=alt.Color("value:Q", title=label, scale=alt.Scale(scheme="viridis")),
        tooltip=[alt.Tooltip(f"{f1}:Q", title=key_title(k1, tr), format=".4g"),
                 alt.Tooltip(f"{f2}:Q", title=key_title(k2, tr), format=".4g"),
                 alt.Tooltip("value:Q", title=column, format=".4f"), "status:N"]).transform_filter(
        "isFinite(datum.value)")]
    if not bad.empty:
        layers.append(base.mark_rect(color="#cccccc").encode(tooltip=["status:N", "message:N"])
                      .transform_filter("!isFinite(datum.value)"))
    del ok
    chart = alt.layer(*layers, title=alt.Title(title, subtitle=tr("grey: no converged answer"))).properties(
        width="container", height=_HEIGHT + 40)
    return style(chart)


#: What the map's markers and outlined cells mean (its second legend, in this order).
_MAP_KINDS = ("start pose: the arm and its tip", "no converged answer", "unreachable (outside the reach)")


def _fit_title(text: str, px_per_char: float = 10.0) -> alt.ExprRef:
    """A title that wraps to the plot's width (Vega's ``width`` signal): the whole text on one line
    where it fits, else broken at spaces into lines that do (``px_per_char``: the font's width of a
    character, generous for a 17 px bold title)."""
    import json
    import textwrap

    def lines(chars: int) -> str:
        return json.dumps(textwrap.wrap(text, max(int(chars), 12)) or [text], ensure_ascii=False)

    expr = lines(16)
    for chars in sorted({c for c in (20, 26, 34, 44, 56) if c < len(text)} | {len(text)}):
        expr = f"width >= {chars * px_per_char:g} ? {lines(chars)} : ({expr})"
    return alt.ExprRef(expr)


def _wrapped(text: str, chars: int = 40) -> list[str]:
    """``text`` broken at spaces into lines of at most ``chars`` characters (a subtitle that fits a
    phone's plot)."""
    import textwrap
    return textwrap.wrap(text, chars) or [text]


def workspace_map(result: Any, size: int = 640, tr: Translator = _identity) -> alt.Chart:
    """The load-capacity map: the maximum payload from the start pose to each end point of the grid.

    The plot fills its column, ``size`` px high, with x and y at one scale at any width (the reach
    circles round): each grid point is a cell one grid step wide and high, coloured by its payload
    in kg (a colour scale with its legend), outlined red where the search gave no converged answer;
    points outside the reachable annulus (its circles dashed) are small grey dots; the arm is drawn
    in its start pose.  A second legend names the markers.
    """
    title = tr("Maximum payload from the start pose to each end point")
    sc = result.scenario
    L = tuple(sc.L[:2])
    r_min, r_max = (float(v) for v in result.details.get("reach", (abs(L[0] - L[1]), L[0] + L[1])))
    data = _sweep_frame(result, "max_payload")
    if data.empty:
        return _empty(title, tr)
    axis_values = np.asarray(result.axes[0], float)
    step = float(axis_values[1] - axis_values[0]) if axis_values.size > 1 else 2.0 * r_max
    half = max(r_max, float(np.max(np.abs(data[["x", "y"]].to_numpy())))) + step / 2.0 + 0.03 * r_max
    x, y = _workspace_axes(r_max, half)
    x0, y0 = _workspace_axes(r_max, half, ("x0", "y0"))
    data = data.assign(x0=data["x"] - step / 2, x1=data["x"] + step / 2,
                       y0=data["y"] - step / 2, y1=data["y"] + step / 2)
    converged = data[np.isfinite(data["value"]) & (data["status"] == "converged")]
    unreachable = data[data["status"] == "unreachable"]
    failed = data[~data.index.isin(converged.index) & ~data.index.isin(unreachable.index)]
    kinds = [tr(k) for k in _MAP_KINDS]
    kg = tr("maximum payload mp (kg)")
    where = [alt.Tooltip("x:Q", title="x (m)", format=".3f"), alt.Tooltip("y:Q", title="y (m)", format=".3f")]
    layers = []
    if not converged.empty:
        layers.append(alt.Chart(converged).mark_rect(stroke="#ffffff", strokeWidth=0.5).encode(
            x=x0, x2="x1:Q", y=y0, y2="y1:Q",
            color=alt.Color("value:Q", title=kg, scale=alt.Scale(scheme="viridis"),
                            legend=alt.Legend(orient="top", direction="horizontal", gradientLength=220,
                                              titleLimit=400, format=".3~g")),
            tooltip=[*where, alt.Tooltip("value:Q", title=kg, format=".3f")]))
    if not failed.empty:
        inset = failed.assign(x0=failed["x"] - 0.42 * step, x1=failed["x"] + 0.42 * step,
                              y0=failed["y"] - 0.42 * step, y1=failed["y"] + 0.42 * step)
        layers.append(alt.Chart(inset).mark_rect(fill="#c0392b", fillOpacity=0.12, stroke="#c0392b",
                                                 strokeWidth=1.5).encode(
            x=x0, x2="x1:Q", y=y0, y2="y1:Q", tooltip=[*where, "status:N", "message:N"]))
    # the reachable annulus over the cells: its outer circle (and the inner one, when L1 ≠ L2)
    layers += [_reach_circle(r, half=half).mark_line(color="#888888", strokeDash=[4, 3], strokeWidth=1.5)
               for r in (r_max, r_min) if r > 1e-9]
    th1, th3 = sc.start_joints()
    from flexjoint.model.kinematics import forward_kinematics
    elbow, tip = forward_kinematics(th1, th3, L)
    arm = pd.DataFrame({"x": [0.0, float(elbow[0]), float(tip[0])], "y": [0.0, float(elbow[1]), float(tip[1])],
                        "order": [0, 1, 2]})
    layers.append(alt.Chart(arm).mark_line(color="#222222", strokeWidth=5, opacity=0.85,
                                           point=alt.OverlayMarkDef(color="#222222", size=70, filled=True))
                  .encode(x=x, y=y, order="order:Q"))
    marks = pd.concat([
        pd.DataFrame({"x": [float(tip[0])], "y": [float(tip[1])], "kind": [kinds[0]], "status": [""]}),
        failed[["x", "y", "status"]].assign(kind=kinds[1]),
        unreachable[["x", "y", "status"]].assign(kind=kinds[2])], ignore_index=True)
    layers.append(alt.Chart(marks).mark_point(filled=True, opacity=1, size=70).encode(
        x=x, y=y,
        color=alt.Color("kind:N", title=None, scale=alt.Scale(domain=kinds, range=["#222222", "#c0392b", "#999999"]),
                        legend=alt.Legend(orient="bottom", direction="vertical", labelLimit=400)),
        shape=alt.Shape("kind:N", title=None,
                        scale=alt.Scale(domain=kinds, range=["diamond", "cross", "circle"])),
        size=alt.Size("kind:N", legend=None, scale=alt.Scale(domain=kinds, range=[150, 60, 18])),
        tooltip=["kind:N", *where, "status:N"]))
    subtitle = _wrapped(tr("end poses by inverse kinematics, elbow {elbow}; {tf}; cells one grid step "
                           "({step}) wide; dashed: the limits of the reach").format(elbow=tr(str(result.details.get("elbow", ""))),
                                                  tf=f"tf = {sc.tf:g} s", step=f"{step:.3g} m"))
    chart = (alt.layer(*layers, title=alt.Title(_fit_title(title), subtitle=subtitle))
             .resolve_scale(color="independent", shape="independent")
             .properties(width="container", height=size))
    return style(chart)
