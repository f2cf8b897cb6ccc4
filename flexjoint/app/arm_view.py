"""The moving arm on a page: controls, the Plotly animation, the GIF download.

The animation itself (:mod:`flexjoint.files.animation`) plays, loops and scrubs in the browser;
the controls here (exaggeration, side by side or ghost) only change what is drawn.  The figure is
built once per result and set of controls (``st.cache_data`` keyed by the result's token), so a
rerun of the page does not rebuild it.  Its text and background are the page's theme (Streamlit's
Plotly theme); its ink is drawn for the session's light or dark page (``arm_figure(dark=...)``).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import streamlit as st

from flexjoint.app import figures, i18n
from flexjoint.app.i18n import N_, _, labelled
from flexjoint.files import animation

__all__ = ["show_arm", "prepare"]

_K = "fj.arm."
_MODES = (N_("ghost"), N_("side by side"))


@st.cache_resource(max_entries=16, show_spinner=False)
def _figure(token: str, labels: tuple[str, ...], exaggeration: float, font_size: int,
            lang: str, dark: bool, frames: int, _cases: Mapping[str, Any]) -> Any:
    return animation.arm_figure(dict(_cases), exaggeration=exaggeration, font_size=font_size, frames=frames,
                                tr=lambda s: i18n.rtl(i18n.tr_for(lang)(s)), dark=dark)


#: The exaggeration the slider starts at.
EXAGGERATION = 20
#: Frames of the animation (live mode draws fewer: its figure is built and sent on every step).
FRAMES = 61


def _drawn(cases: Mapping[str, Any]) -> dict[str, Any]:
    return {label: sol for label, sol in cases.items() if sol is not None and sol.t.size}


def _font(font_size: int | None) -> int:
    return int(font_size) if font_size is not None else 20 if figures.projector_on() else 14  # projector: larger


def _figures(cases: Mapping[str, Any], token: str, exaggeration: float, mode: str, font_size: int,
             frames: int) -> list:
    """The figures (one, or one per case side by side), built once per result and controls."""
    groups = [cases] if mode == "ghost" or len(cases) < 2 else [{label: sol} for label, sol in cases.items()]
    return [_figure(token, tuple(group), float(exaggeration), font_size, i18n.current(),
                    figures.dark_theme(), int(frames), group) for group in groups]


def prepare(cases: Mapping[str, Any], token: str, *, font_size: int | None = None, frames: int = FRAMES) -> None:
    """Build the figures :func:`show_arm` will show, with the controls as the session holds them,
    without drawing anything (a page that draws its elements in one burst builds them first)."""
    cases = _drawn(cases)
    if cases:
        ss = st.session_state
        _figures(cases, token, ss.get(f"{_K}exaggeration", EXAGGERATION), ss.get(f"{_K}mode", "ghost"),
                 _font(font_size), frames)


def show_arm(cases: Mapping[str, Any], token: str, *, font_size: int | None = None, frames: int = FRAMES) -> None:
    """The arm, moving, for the converged ``cases`` ({label: Solution}); ``token`` names the result;
    ``frames``: of the animation."""
    font_size = _font(font_size)
    cases = _drawn(cases)
    if not cases:
        return
    c1, c2 = st.columns([2, 1])
    with c1:
        exaggeration = st.slider(
            _("deflection drawn × (exaggeration)"), min_value=1, max_value=100, value=EXAGGERATION, step=1,
            key=f"{_K}exaggeration",
            help=_("the joint deflections are a fraction of a degree: drawn this many times larger, so "
                   "that the springs can be seen. The motor colours always show the true |deflection|."))
    mode = "ghost"
    if len(cases) > 1:
        with c2:
            mode = st.radio(_("two weightings"), _MODES, horizontal=True, key=f"{_K}mode",
                            format_func=labelled(_MODES, key=f"{_K}mode"),
                            help=_("ghost: both in one drawing, the second translucent; side by side: "
                                   "one drawing each"))
    drawn = _figures(cases, token, exaggeration, mode, font_size, frames)
    # The moving arm fills the space it is given (the app's fixed CSS, no user text): its figure is
    # as tall as its width allows a square plot (the title, the buttons and the time slider take about
    # 250 px of its height, the axis and the colour bar about 150 px of its width), at most the window's
    # height less Streamlit's header, and no wider than that square needs, so that the colour bar stays
    # beside the arm (it sat 1 000 px to its right at 1920 × 1080). A literal here: st.html gets no
    # other text (tests/test_no_user_code.py)
    st.html("""<style>
[class*="st-key-fj-arm-figure-"] { container-type: inline-size; width: min(100%, calc(100vh - 190px));
  margin-inline: auto; }
div.stVerticalBlock[class*="st-key-fj-arm-figure-"] > div.stElementContainer.element-container[data-testid="stElementContainer"],
[class*="st-key-fj-arm-figure-"] [data-testid="stFullScreenFrame"],
[class*="st-key-fj-arm-figure-"] [data-testid="stPlotlyChart"] {
  height: max(360px, min(calc(100cqw + 130px), calc(100vh - 90px))) !important; flex: 0 0 auto !important; }
</style>""")
    for i, (col, fig) in enumerate(zip(st.columns(len(drawn)), drawn)):
        with col, st.container(key=f"fj-arm-figure-{i}"):
            st.plotly_chart(fig, width="stretch", key=f"{_K}chart.{i}",
                            config={"displaylogo": False})
    figures.download(
        _("GIF of the motion (for slides)"),
        lambda: animation.arm_gif(cases, exaggeration=float(exaggeration), size=560),
        file_name="flexjoint-arm.gif", mime="image/gif", key=f"{_K}gif", icon=":material/animation:")
    st.caption(_("Play at 0.25×–2× real time, loop, pause or drag the time slider: all in the browser. "
                 "Circles are the motors (colour: |deflection| of their joint), the square is the payload, "
                 "the dashed line the tip's true path; x and y are drawn at one scale."))
