"""The session's scenario, shared by every page, and messages shown once after a rerun.

Session state (keys start with ``fj.``):

``fj.session``   an id of the browser session (the owner of its background jobs);
``fj.scenario``  the current :class:`~flexjoint.model.scenario.Scenario`;
``fj.preset``    name of the preset it came from; ``fj.edited`` whether it was edited since;
``fj.version``   bumped whenever the scenario is replaced, so editor widgets re-read it;
``fj.flash``     messages to show once after the next rerun.
"""
from __future__ import annotations

import uuid

import streamlit as st

from flexjoint.app.text import error_text, md
from flexjoint.files.presets import DEFAULT_PRESET, load_preset
from flexjoint.model.scenario import Scenario, ScenarioError

__all__ = ["KEY", "init", "scenario", "set_scenario", "version", "session_id", "load",
           "flash", "show_flash"]

#: Prefix of every session-state key of the app.
KEY = "fj."


def init() -> None:
    """Create the session's scenario (the default preset) on first use."""
    ss = st.session_state
    if KEY + "session" not in ss:
        ss[KEY + "session"] = uuid.uuid4().hex
    if KEY + "scenario" not in ss:
        try:
            sc = load_preset(DEFAULT_PRESET)
        except ScenarioError:
            sc = Scenario()
        ss[KEY + "scenario"] = sc
        ss[KEY + "preset"] = sc.name
        ss[KEY + "edited"] = False
        ss[KEY + "version"] = 0
        ss[KEY + "flash"] = []
        ss[KEY + "preset_picker"] = sc.name


def scenario() -> Scenario:
    """The session's current scenario."""
    init()
    return st.session_state[KEY + "scenario"]


def set_scenario(sc: Scenario, *, preset: str | None = None, edited: bool = True) -> bool:
    """Replace the session's scenario (an arm of any number of joints the scenario allows);
    editors re-read it on the next run.  Returns True (the scenario was set)."""
    ss = st.session_state
    ss[KEY + "scenario"] = sc
    if preset is not None:
        ss[KEY + "preset"] = preset
    ss[KEY + "edited"] = edited
    ss[KEY + "version"] = ss.get(KEY + "version", 0) + 1
    _sync_link()
    return True


def _sync_link() -> None:
    """Write the new scenario into the page's link at once (see :mod:`flexjoint.app.link`): a
    change made in a page's body may be followed by ``st.stop()``, after which nothing more can
    be sent to the browser in that run."""
    from flexjoint.app import link  # link reads this module: imported when first needed
    try:
        link.sync()
    except Exception:  # noqa: BLE001 - the link is a convenience; the change itself stands
        pass


def version() -> int:
    """How often the scenario was replaced (part of the editor widgets' keys)."""
    return st.session_state.get(KEY + "version", 0)


def session_id() -> str:
    """The id of this browser session."""
    init()
    return st.session_state[KEY + "session"]


def load(name: str | None) -> bool:
    """Make the saved preset ``name`` the session's scenario; flash why not if it fails."""
    if not name:
        return False
    try:
        sc = load_preset(name)
    except ScenarioError as exc:
        flash("error", error_text(exc))
        return False
    return set_scenario(sc, preset=name, edited=False)


def flash(kind: str, text: str) -> None:
    """Queue a message (already-safe Markdown) to show once at the top of the next run."""
    st.session_state.setdefault(KEY + "flash", []).append((kind, text))


def show_flash() -> None:
    """Show and forget the queued messages (kept for this run: :func:`rerun_keeping_flash`)."""
    shown = st.session_state.get(KEY + "flash", [])
    for kind, text in shown:
        getattr(st, kind, st.info)(text)
    st.session_state[KEY + "flash"] = []
    st.session_state[KEY + "flash.shown"] = list(shown)


def rerun_keeping_flash() -> None:
    """``st.rerun()``, with the messages this run showed queued again: a rerun in the middle of a
    run (an editor redrawing its form) must not swallow a one-time notice, e.g. "restored from the
    link" after a server restart."""
    ss = st.session_state
    ss[KEY + "flash"] = list(ss.get(KEY + "flash.shown", [])) + list(ss.get(KEY + "flash", []))
    ss[KEY + "flash.shown"] = []
    st.rerun()
