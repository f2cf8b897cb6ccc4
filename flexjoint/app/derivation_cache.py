"""The sympy derivation of the model, cached once per server process, and the background thread
that derives the derivation page's default view when the server starts.

Deriving takes sympy about 9 s; ``st.cache_resource`` computes each entry once and shares it
with every session, and :func:`derive_in_background` (started by the router on the first page
view) fills the default view's entries before anybody opens the page.

The cached functions show no spinner of their own (a cache's spinner text is fixed when the
function is defined): the public ones show it in the session's language the first time this
process computes an entry (:func:`_spinning`).
"""
from __future__ import annotations

import logging
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import streamlit as st

from flexjoint.app.i18n import N_, _
from flexjoint.files import export

__all__ = ["derivation", "derivation_rows", "costate_differences", "derivation_tex",
           "derive_in_background", "THREAD_NAME"]


#: The entries this process has computed (their spinner is not shown again).
_DONE: set[tuple] = set()


def _spinning(message: str, key: tuple, compute: Any) -> Any:
    """``compute()``, under a spinner saying ``message`` (translated) the first time for ``key``."""
    if key in _DONE:
        return compute()
    with st.spinner(_(message)):
        out = compute()
    _DONE.add(key)
    return out


@st.cache_resource(show_spinner=False)
def _derivation() -> Any:
    from flexjoint.model.derivation import derive
    return derive()


@st.cache_resource(max_entries=8, show_spinner=False)
def _rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    return _derivation().equations(gravity=gravity, bounds=bounds)


@st.cache_resource(max_entries=4, show_spinner=False)
def _differences(gravity: bool) -> dict[int, bool]:
    _derivation()
    from flexjoint.model.derivation import costate_differences as compare
    return compare(gravity)


def derivation() -> Any:
    """The sympy derivation, once per server process."""
    return _spinning(N_("Deriving the model with sympy (a few seconds, once) …"), ("derive",),
                     _derivation)


def derivation_rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    """``derive().equations(gravity, bounds)`` rows, cached per option pair."""
    derivation()  # with its own spinner, if it is not derived yet
    return _spinning(N_("Writing the equations …"), ("rows", gravity, bounds),
                     lambda: _rows(gravity, bounds))


def costate_differences(gravity: bool) -> dict[int, bool]:
    """:func:`flexjoint.model.derivation.costate_differences` (costate 9..16 -> whether the exact
    line differs from the printed eq. 33), once per server process and option."""
    derivation()  # with its own spinner, if it is not derived yet
    return _spinning(N_("Comparing the exact costate equations with the printed eq. 33 …"),
                     ("differences", gravity), lambda: _differences(gravity))


def derivation_tex(rows: Sequence[tuple[str, str, str]], *, gravity: bool, bounds: str,
                   differs: Mapping[int, bool]) -> bytes:
    """The whole derivation (``derivation_rows``: compact and expanded forms) as a LaTeX
    document, UTF-8 (runs when the download is clicked, outside the page's script)."""
    return export.derivation_tex(rows, gravity=gravity, bounds=bounds, differs=differs).encode("utf-8")


#: Name of the background derivation thread.
THREAD_NAME = "flexjoint-derivation"


@st.cache_resource(show_spinner=False)
def derive_in_background() -> threading.Thread:
    """Once per server process: a thread that fills the derivation page's caches for its default
    view (horizontal plane, speed–torque line) — about 9 s of sympy that the first visitor of that
    page would otherwise wait for.  A page that asks meanwhile waits for the same computation
    (``st.cache_resource`` computes each entry once)."""
    def work() -> None:
        try:
            _rows(False, "speed")
            _differences(False)
        except Exception:  # noqa: BLE001 - the page computes it itself, with its own message
            pass

    # the cached functions ask for a session's context, which this thread has not: Streamlit's
    # warning about that says nothing useful in the server log
    logging.getLogger("streamlit.runtime.scriptrunner_utils.script_run_context").addFilter(
        lambda record: record.threadName != THREAD_NAME)
    thread = threading.Thread(target=work, name=THREAD_NAME, daemon=True)
    thread.start()
    return thread
