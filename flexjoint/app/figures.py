"""Charts and downloads: a chart is serialised once per result and shown with PNG / SVG buttons.

Building and validating an Altair chart costs tens of ms; :func:`chart_specs` keeps the
serialised form per result (``st.cache_resource`` with ``max_entries``), shared by sessions, so
that a rerun only copies bytes.  Files are produced when a download button is clicked.
"""
from __future__ import annotations

import functools
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import streamlit as st

from flexjoint.app import APP_ROOT, i18n
from flexjoint.files import export

#: The app's fonts (static/fonts/): served to the browser, and registered with vl-convert for the
#: PNG / SVG files, so that a Persian chart's titles render there too.
FONT_DIR = APP_ROOT / "static" / "fonts"
#: The charts' font in a right-to-left language: Persian letters in Vazirmatn (its
#: Arabic-script-only cut), Latin ones in the default sans-serif.
RTL_CHART_FONT = "Vazirmatn, sans-serif"

__all__ = ["ChartSpec", "prepare_chart", "show_chart", "chart_pair", "chart_specs", "download", "dark_theme",
           "table"]


def download(label: str, data: Callable[[], bytes] | bytes, file_name: str, mime: str,
             key: str, icon: str | None = None) -> None:
    """A download button; a callable ``data`` is produced only when clicked (no rerun)."""
    st.download_button(label, data=data, file_name=file_name, mime=mime, key=key,
                        on_click="ignore", icon=icon)


def table(rows: list[dict], decimals: int = 4) -> Any:
    """Rows (one dict each) as a table for ``st.dataframe``, numbers to ``decimals`` places.

    A column missing at every row is left out (a sweep of the maximum payload computes no cost); in a
    column missing at some rows the numbers are shown as text and the missing ones as "—" (the grid
    writes "None" for a missing number whatever the styler says)."""
    import math

    import pandas as pd

    def missing(v: Any) -> bool:
        return v is None or (isinstance(v, float) and math.isnan(v))

    frame = pd.DataFrame(rows)
    frame = frame[[c for c in frame.columns if not frame[c].map(missing).all()]]
    for column in frame.columns:
        gaps = frame[column].map(missing)
        if gaps.any():
            frame[column] = ["—" if gap else f"{v:.{decimals}f}" if isinstance(v, float) else str(v)
                             for v, gap in zip(frame[column], gaps)]
    return frame.style.format(precision=decimals)


def _spec_json(chart: Any) -> str:
    if isinstance(chart, str):
        return chart
    # no schema validation here (half the serialising time of a chart): the charts' tests
    # validate every chart function's output (tests/test_charts.py)
    return json.dumps(chart if isinstance(chart, dict) else chart.to_dict(validate=False))


@dataclass(frozen=True)
class ChartSpec:
    """A chart ready to show: the spec without its data (``light``), the data sets as Arrow IPC
    bytes (what Streamlit sends to the browser) and the full Vega-Lite JSON for the files
    (``text``: the data inline; made when first asked for, by ``full`` when it is a callable)."""

    full: str | Callable[[], str]
    light: str
    datasets: dict

    @functools.cached_property
    def text(self) -> str:
        return self.full() if callable(self.full) else self.full


#: Session key of projector mode (the sidebar's switch): larger chart text, thicker lines.
PROJECTOR_KEY = "fj.projector"


def projector_on() -> bool:
    """Whether this session shows charts for a projector."""
    try:
        return bool(st.session_state.get(PROJECTOR_KEY, False))
    except Exception:  # noqa: BLE001 - outside a Streamlit run (tests of the package)
        return False


def dark_theme() -> bool:
    """Whether this session's page is in the dark theme (``st.context.theme``: the browser's
    preference or the menu's choice, as the page's last rerun reported it; light when unknown).

    A switch in Streamlit's menu does not rerun the app: until the next rerun, the text of the
    charts already follows the new theme (Streamlit fills it in, see
    :func:`flexjoint.files.charts.on_screen`), their ink colours not yet.
    """
    try:
        return st.context.theme.type == "dark"
    except Exception:  # noqa: BLE001 - outside a Streamlit run (tests of the package)
        return False


def _for_session(spec: dict) -> dict:
    """A spec in this session's projector mode and script direction (its fonts, line widths)."""
    if projector_on():
        from flexjoint.files.charts import projector
        spec = projector(spec)
    if i18n.is_rtl():
        spec.setdefault("config", {})["font"] = RTL_CHART_FONT
    return spec


@st.cache_resource(max_entries=512, show_spinner=False)
def _skeleton(kind: str, shape: tuple, language: str, projector: bool, _parts: Any) -> str:
    """The spec without its data of every chart of this ``kind`` and ``shape`` (see
    :class:`~flexjoint.files.charts.ChartParts`), in a language and mode: built by Altair once."""
    return json.dumps(_for_session(_parts.skeleton().to_dict(validate=False)))


def _records(frame: Any) -> list[dict]:
    """A data set's rows as Vega-Lite's inline values (a missing number is ``null``)."""
    return frame.astype(object).where(frame.notna(), None).to_dict(orient="records")


def _arrow_bytes(frame: Any) -> bytes:
    """A data set as Arrow IPC bytes, as Streamlit makes them, converted in this thread (pyarrow's
    default starts a pool of threads for each table: a third of the time of a chart's small frame)."""
    import pyarrow as pa
    from streamlit import dataframe_util
    try:
        return dataframe_util.convert_arrow_table_to_arrow_bytes(pa.Table.from_pandas(frame, nthreads=1))
    except (pa.ArrowException, TypeError, ValueError):   # a column pyarrow cannot take as it is
        return dataframe_util.convert_anything_to_arrow_bytes(frame)


def _prepare_parts(parts: Any) -> ChartSpec:
    """A chart from its parts: the skeleton of its kind and shape (cached) and its own data."""
    light = _skeleton(parts.kind, parts.shape, i18n.current(), projector_on(), parts)
    frames = dict(parts.frames)

    def full() -> str:
        return json.dumps({**json.loads(light), "datasets": {name: _records(f) for name, f in frames.items()}})

    # on screen, the lines from fewer rows (the same picture; the files keep every row)
    return ChartSpec(full=full, light=light,
                     datasets={name: _arrow_bytes(f) for name, f in parts.screen_frames().items()})


def prepare_chart(chart: Any) -> ChartSpec:
    """Serialise a chart once: later reruns only copy bytes (no Altair validation).

    ``chart`` is an Altair chart, a spec (dict or JSON) or a chart's
    :class:`~flexjoint.files.charts.ChartParts` — these skip Altair but for a first chart of each
    kind and shape (a new result of the same arm and cases only brings new data).
    """
    from streamlit import dataframe_util

    from flexjoint.files.charts import ChartParts
    if isinstance(chart, ChartParts):
        return _prepare_parts(chart)
    spec = _for_session(json.loads(_spec_json(chart)))
    text = json.dumps(spec)
    raw = spec.pop("datasets", {})
    light = json.dumps(spec)
    # Altair names a data set by the hash of its rows; the browser keeps a drawn chart and only
    # swaps its data when the spec without the data is the same as before (a live slider step),
    # so the names become the data sets' places: "data-0", "data-1", …
    stable = {}
    for i, (name, values) in enumerate(raw.items()):
        light = light.replace(json.dumps(name), json.dumps(f"data-{i}"))
        stable[f"data-{i}"] = dataframe_util.convert_anything_to_arrow_bytes(values)
    return ChartSpec(full=text, light=light, datasets=stable)


def show_chart(chart: Any, name: str, key: str, downloads: bool = True) -> None:
    """Render a chart (Altair chart, spec dict/JSON or :class:`ChartSpec`) with PNG / SVG
    download buttons, in the colours of the page's theme (light or dark).

    The files are rendered server-side by :mod:`flexjoint.files.export` only when a button is
    clicked.
    """
    from flexjoint.files.charts import on_screen
    prepared = chart if isinstance(chart, ChartSpec) else prepare_chart(chart)
    # the page's theme (its text, grid and, on a dark page, light ink); the files keep the
    # colours for a white page (``prepared.text``)
    spec = on_screen(json.loads(prepared.light), dark=dark_theme())
    if prepared.datasets:
        spec["datasets"] = dict(prepared.datasets)
    stretch = spec.get("width") == "container"
    st.vega_lite_chart(spec=spec, theme=None, width="stretch" if stretch else "content",
                       key=f"{key}.chart")
    if downloads:
        file_buttons(prepared, name, key)


def file_buttons(chart: Any, name: str, key: str) -> None:
    """The PNG / SVG download buttons of a chart (its colours for a white page)."""
    prepared = chart if isinstance(chart, ChartSpec) else prepare_chart(chart)
    with st.container(horizontal=True, gap="small"):   # the full spec is made when a file is asked for
        download("PNG", lambda: _with_fonts(export.chart_png, prepared.text), f"{name}.png", "image/png",
                 key=f"{key}.png")
        download("SVG", lambda: _with_fonts(export.chart_svg, prepared.text), f"{name}.svg", "image/svg+xml",
                 key=f"{key}.svg")


def chart_grid(specs: Mapping[str, Any], names: list[str], key: str, columns: int = 2) -> None:
    """Small charts ``specs[name]`` side by side, ``columns`` to a row (a phone stacks them), without
    buttons of their own (the page offers one file of them all)."""
    for first in range(0, len(names), columns):
        for name, column in zip(names[first:first + columns], st.columns(columns)):
            with column:
                show_chart(specs[name], name, f"{key}.{name}", downloads=False)


@functools.lru_cache(maxsize=1)
def _fonts_registered() -> bool:
    """Make the app's fonts known to vl-convert, once per process (a missing folder is no error);
    a failure raises, so that it is not cached and the next file tries again."""
    import vl_convert
    if FONT_DIR.is_dir():
        vl_convert.register_font_directory(str(FONT_DIR))
    return True


def _register_fonts() -> None:
    try:
        _fonts_registered()
    except Exception:  # noqa: BLE001 - without them a file still renders, Persian letters aside
        pass


def _with_fonts(render: Callable[[str], bytes], text: str) -> bytes:
    _register_fonts()
    return render(text)


def chart_pair(specs: Mapping[str, Any], name: str, file_prefix: str, title: str,
               caption: str = "", joints: int = 2) -> None:
    """One figure, one panel per joint (``specs[name_1]`` … ``specs[name_n]``), two side by side
    in a row (the paper's arm: joint 1 and joint 2 side by side)."""
    st.subheader(title)
    if caption:
        st.caption(caption)
    for first in range(1, joints + 1, 2):
        for joint, column in zip(range(first, min(first + 1, joints) + 1), st.columns(2)):
            with column:
                show_chart(specs[f"{name}_{joint}"], f"{file_prefix}{name}_joint{joint}",
                           f"fig.{file_prefix}{name}.{joint}")


@st.cache_resource(max_entries=48, show_spinner=False)
def _specs(token: str, _build: Callable[[], dict[str, Any]]) -> dict[str, ChartSpec]:
    return {name: prepare_chart(chart) for name, chart in _build().items()}


def chart_specs(token: str, build: Callable[[], dict[str, Any]]) -> dict[str, ChartSpec]:
    """A set of charts serialised once per ``token`` and shared by sessions.

    Building and validating Altair charts costs tens of ms each; the cached form makes a
    rerun cheap.  ``token`` must identify the data (e.g. the solve keys); the session's language
    is added to it (a chart's titles and legends are in that language).
    """
    return _specs(f"{token}|{i18n.current()}|{'projector' if projector_on() else 'screen'}", build)
