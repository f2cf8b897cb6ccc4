"""The session's scenario, shared by every page, and messages shown once after a rerun.

Session state (keys start with ``fj.``):

``fj.session``   an id of the browser session (the owner of its background jobs);
``fj.scenario``  the current :class:`~flexjoint.model.scenario.Scenario`;
``fj.preset``    name of the preset it came from; ``fj.edited`` whether it was edited since;
``fj.version``   bumped whenever the scenario is replaced, so editor widgets re-read it;
``fj.flash``     messages to show once after the next rerun; ``fj.flash.run`` the latest run
                 (:func:`whole_run`): the messages it showed and whether it came to its end.

A message counts as shown once a run that showed it comes to its end.  A run that a newer one
replaces half-way has not: the newer run shows its messages again.  That happens after a server
restart: a tab whose run the restart cut off asks the new server for that run again when it
reconnects (the new session's first run, which says the scenario was restored from the link),
and a click that arrives while that run still works replaces it — Streamlit starts the click's
run at once, in a new thread, and stops the old one at its next element (``runner.fastReruns``).
"""
from __future__ import annotations

import functools
import inspect
import threading
import uuid
from collections.abc import Callable
from typing import Any, TypeVar

import streamlit as st
from streamlit.runtime.scriptrunner import RerunException, StopException

from flexjoint.app.text import error_text, md
from flexjoint.files.presets import DEFAULT_PRESET, load_preset
from flexjoint.model.scenario import Scenario, ScenarioError

__all__ = ["KEY", "init", "scenario", "set_scenario", "version", "session_id", "load",
           "flash", "show_flash", "rerun_keeping_flash", "whole_run"]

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


def set_scenario(sc: Scenario, *, preset: str | None = None, edited: bool = True,
                 version: int | None = None) -> bool:
    """Replace the session's scenario (an arm of any number of joints the scenario allows);
    editors re-read it on the next run.  ``version`` is the edit count it gets (a restored
    link's own), one more than before if None.  Returns True (the scenario was set).

    The page's link is written last: writing it sends a message to the browser, where a rerun
    may stop the run, so every value of the session is set before."""
    ss = st.session_state
    ss[KEY + "scenario"] = sc
    if preset is not None:
        ss[KEY + "preset"] = preset
    ss[KEY + "edited"] = edited
    ss[KEY + "version"] = ss.get(KEY + "version", 0) + 1 if version is None else version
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
    """Show and forget the queued messages (the next run shows them again if this one does not
    come to its end: :func:`whole_run`)."""
    ss = st.session_state
    shown = list(ss.get(KEY + "flash", []))
    for kind, text in shown:
        getattr(st, kind, st.info)(text)
    ss[KEY + "flash"] = []
    run = getattr(_this_run, "record", None)
    if run is not None:
        run["shown"].extend(shown)


def rerun_keeping_flash() -> None:
    """``st.rerun()`` in the middle of a run (an editor redrawing its form): the messages this run
    showed, e.g. "restored from the link" after a server restart, are shown by the next run, as
    they are after every run that does not come to its end (:func:`whole_run`)."""
    st.rerun()


#: The record (in ``fj.flash.run``) of the run of the app in this thread.
_this_run = threading.local()
_RUN = KEY + "flash.run"
_F = TypeVar("_F", bound=Callable[..., Any])


def _stopped_by_the_script(exc: StopException) -> bool:
    """Whether the script itself called ``st.stop()`` (it is done): not a stop from outside,
    such as Streamlit's when a newer run replaces this one."""
    stop = inspect.unwrap(st.stop).__code__
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code is stop:
            return True
        tb = tb.tb_next
    return False


def whole_run(run: _F) -> _F:
    """Decorator of a whole run of the app (the router's): a run that does not come to its end —
    ``st.rerun()``, or replaced by the visitor's next click while it still works — leaves the
    messages it showed to the run after it, which shows them again.  A run comes to its end when
    it returns, calls ``st.stop()`` or fails (its page says so).

    The run's record is a dict in the session state, marked in place at the end: once a run is
    stopped, every use of ``st.session_state`` raises Streamlit's stop again."""
    @functools.wraps(run)
    def decorated(*args: Any, **kwargs: Any) -> Any:
        ss = st.session_state
        last = ss.get(_RUN)
        if last is not None and not last["ended"] and last["shown"]:
            ss[KEY + "flash"] = list(last["shown"]) + list(ss.get(KEY + "flash", []))
        record: dict[str, Any] = {"shown": [], "ended": False}
        ss[_RUN] = _this_run.record = record
        ended = True
        try:
            return run(*args, **kwargs)
        except RerunException:
            ended = False
            raise
        except StopException as exc:
            ended = _stopped_by_the_script(exc)
            raise
        finally:
            _this_run.record = None
            record["ended"] = ended
    return decorated  # type: ignore[return-value]
