"""The sidebar of every page: the preset picker, the Undo of the last rename or delete, the preset
files that cannot be read, and the current scenario's key values.

The router draws it inside ``st.sidebar`` under a guard (:mod:`flexjoint.app.guard`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import streamlit as st

from flexjoint.app import figures, i18n, link, preset_tools, state
from flexjoint.app.i18n import _, ltr, ngettext
from flexjoint.app.state import KEY
from flexjoint.app.text import md
from flexjoint.files.presets import ignored_presets, list_presets, preset_problems
from flexjoint.model.scenario import Scenario, weighting_of

__all__ = ["sidebar", "key_values", "unreadable_presets", "scenario_summary", "redraw_summary", "SUMMARY_SLOT"]


def _preset_title(rows: Sequence[tuple[str, str, bool]]) -> dict[str, str]:
    return {n: (_(t) if shipped else _("{title} (yours)").format(title=t)) for n, t, shipped in rows}


def _on_pick() -> None:
    if not state.load(st.session_state.get(KEY + "preset_picker")):
        # refused (unreadable): the picker shows the scenario kept
        st.session_state[KEY + "preset_picker"] = st.session_state.get(KEY + "preset")


def _fmt(x: float) -> str:
    return f"{x:g}"


def _pair(v: Sequence[float]) -> str:
    return ", ".join(_fmt(a) for a in v)


def _endpoint_text(ep: Any, joints: tuple[float, ...]) -> str:
    deg = ", ".join(f"{math.degrees(a):.1f}°" for a in joints)
    if ep.kind == "point":
        return _("tip {point}, elbow {elbow} → {angles}").format(
            point=ltr(f"({_pair(ep.point)}) m", nowrap=True), elbow=_(ep.elbow), angles=ltr(f"θ = ({deg})", nowrap=True))
    return ltr(f"θ = ({deg})", nowrap=True)


def key_values(sc: Scenario) -> list[tuple[str, str]]:
    """The scenario's key values as (name, value with unit) rows for the sidebar."""
    w = weighting_of(sc)
    if w == "custom":
        weights = _("custom: {w1}, {w2}").format(w1=ltr(f"W1 = ({_pair(sc.W1)})", nowrap=True),
                                                  w2=ltr(f"W2 = ({_pair(sc.W2)})", nowrap=True))
    else:
        weights = _(w)
    bounds = (_("speed–torque line (eq. 36), {tau}, {omega}").format(
                  tau=ltr(f"τs = {_pair(sc.tau_s)} N·m", nowrap=True), omega=ltr(f"ωs = {_pair(sc.omega_s)} rad/s", nowrap=True))
              if sc.bounds == "speed"
              else _("constant {values}").format(values=ltr(f"±τs = ±{_pair(sc.tau_s)} N·m", nowrap=True)))
    stiffness = _("stiffness {keys}").format(keys=ltr(", ".join(f"k{i}" for i in range(1, sc.n + 1))))
    return [
        (_("joints"), ngettext("{n} flexible joint", "{n} flexible joints", sc.n).format(n=sc.n)),
        (_("payload"), ltr(f"{_fmt(sc.payload)} kg", nowrap=True)),
        (stiffness, ltr(f"{_pair(sc.k)} N·m/rad", nowrap=True)),
        (_("torque bounds"), bounds),
        (_("weights"), _("{weights}; {r}").format(weights=weights, r=ltr(f"R = ({_pair(sc.R)})", nowrap=True))),
        (_("final time tf"), ltr(f"{_fmt(sc.tf)} s", nowrap=True)),
        (_("ramps (eq. 24)"), _("off") if sc.ramp == 0 else ltr(f"{_fmt(sc.ramp)} s", nowrap=True)),
        (_("gravity"), _("horizontal plane (g = 0)") if sc.g == 0 else ltr(f"g = {_fmt(sc.g)} m/s²", nowrap=True)),
        (_("start"), _endpoint_text(sc.start, sc.start_joints())),
        (_("end"), _endpoint_text(sc.end, sc.end_joints())),
    ]


def _on_pick_guarded() -> None:
    try:
        _on_pick()
    except Exception as exc:  # noqa: BLE001 - a callback error would take the whole page down
        state.flash("error", _("The preset could not be loaded ({error}).").format(
            error=md(type(exc).__name__)))


def unreadable_presets() -> None:
    """The user preset files that cannot be read, and the ``*.toml`` entries of the folder that are no
    preset (with why: see :func:`~flexjoint.files.presets.ignored_presets`), one plain-text line each
    (never selectable)."""
    try:
        problems = preset_problems()
        problems += [(filename, _("ignored: {why}").format(why=_(why))) for filename, why in ignored_presets()]
    except Exception:  # noqa: BLE001 - the listing never raises; this is belt and braces
        problems = []
    if not problems:
        return
    lines = "  \n".join(f"{md(name)} — {md(reason)}" for name, reason in problems[:50])
    more = ("  \n" + _("… and {count} more").format(count=len(problems) - 50)
            if len(problems) > 50 else "")
    st.caption(_("Preset files in your folder that cannot be used:") + f"  \n{lines}{more}")


def share_link() -> None:
    """"Copy link": the page's address with the scenario in it, in a code box (its copy button
    works over plain http too, and the text can be selected by hand)."""
    url = link.share_url()
    if url is None:
        return
    with st.expander(_("Copy link to this scenario"), icon=":material/link:"):
        st.code(url, language=None, wrap_lines=True)
        st.caption(_("Opening it shows this scenario (on Single solve, solved); nothing is saved."))


#: Session key of the sidebar's place of :func:`scenario_summary` in this run (an ``st.empty``).
SUMMARY_SLOT = KEY + "sidebar.summary"


def scenario_summary() -> None:
    """The session's scenario: its title, whether it is saved, its key values and its link."""
    sc = state.scenario()
    status = _("edited, not saved") if st.session_state.get(KEY + "edited") else _("as saved")
    st.markdown(_("**Current scenario** ({status})").format(status=status) + f"  \n{md(_(sc.title))}")
    lines = "\n".join(f"- **{name}**: {md(value)}" for name, value in key_values(sc))
    st.markdown(lines)
    share_link()


def redraw_summary() -> None:
    """Draw :func:`scenario_summary` in its place in the sidebar: for a fragment, whose own reruns
    do not run the sidebar (Streamlit keeps the fragment's writes there in a place of their own,
    reserved when the fragment wrote there in the whole app's run: call it in every run, and have
    the sidebar leave the place empty, ``sidebar(summary=False)``)."""
    slot = st.session_state.get(SUMMARY_SLOT)
    if slot is None:
        return
    with slot.container():
        scenario_summary()


def sidebar(summary: bool = True) -> None:
    """Preset picker and the current scenario's key values (every page), drawn in the current
    container (the router puts it in ``st.sidebar``).

    ``summary=False``: the scenario summary's place is left empty, for a fragment of the page to
    draw it (live mode, :func:`redraw_summary`).  The sidebar must not draw it first in the same
    run: Streamlit's message queue puts a later delta at a path in the queue slot of an earlier
    one at that path, so the fragment's first block in the place would be sent before the wrapper
    block Streamlit makes for a fragment's writes outside itself — and the browser, finding the
    content of a block it has just replaced, stops with "Cannot set a node at a delta path" and
    a blank page."""
    state.init()
    i18n.language_switch()
    ss = st.session_state
    rows = list_presets()
    titles = _preset_title(rows)
    names = [n for n, _t, _s in rows]
    current = ss.get(KEY + "preset")
    if current not in names and current is not None:
        names.append(current)
        titles[current] = (preset_tools.deleted_label(current)
                           or _("{name} (not on disk)").format(name=current))
    if ss.get(KEY + "preset_picker") not in names:
        ss[KEY + "preset_picker"] = current if current in names else names[0]
    st.selectbox(_("Preset"), names, key=KEY + "preset_picker",
                 format_func=i18n.labelled(names, lambda n: titles.get(n, n), key=KEY + "preset_picker"),
                 on_change=_on_pick_guarded,
                 help=_("Shipped presets are the paper's cases; yours are saved in your presets "
                        "folder. Edit and save in the 'Scenario and presets' panel of any page."))
    preset_tools.undo_notice("sidebar")
    unreadable_presets()
    slot = st.empty()
    ss[SUMMARY_SLOT] = slot          # a fragment that changes the scenario draws it (live mode)
    if summary:
        with slot.container():
            scenario_summary()
    st.toggle(_("Projector: large chart text, thick lines"), key=figures.PROJECTOR_KEY,
              help=_("For a lecture hall: chart text at 18–22 px and lines 1.6× as thick, on every "
                     "page of this session."))
    st.caption(_("Salehi & Nikoobin, optimal trajectories of a flexible-joint arm. "
                 "Angles in degrees on screen, radians in CSV files."))
