"""The sympy derivation of the model, cached once per server process, and the background thread
that derives the derivation page's default view when the server starts.

Deriving takes sympy about 9 s; ``st.cache_resource`` computes each entry once and shares it
with every session, and :func:`derive_in_background` (started by the router on the first page
view) fills the default view's entries before anybody opens the page.
"""
from __future__ import annotations

import logging
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import streamlit as st

from flexjoint.files import export

__all__ = ["derivation", "derivation_rows", "costate_differences", "derivation_tex",
           "derive_in_background", "THREAD_NAME"]


@st.cache_resource(show_spinner="Deriving the model with sympy (a few seconds, once) …")
def derivation() -> Any:
    """The sympy derivation, once per server process."""
    from flexjoint.model.derivation import derive
    return derive()


@st.cache_resource(max_entries=8, show_spinner="Writing the equations …")
def derivation_rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    """``derive().equations(gravity, bounds)`` rows, cached per option pair."""
    return derivation().equations(gravity=gravity, bounds=bounds)


@st.cache_resource(max_entries=4, show_spinner="Comparing the exact costate equations with "
                                                "the printed eq. 33 …")
def costate_differences(gravity: bool) -> dict[int, bool]:
    """:func:`flexjoint.model.derivation.costate_differences` (costate 9..16 -> whether the exact
    line differs from the printed eq. 33), once per server process and option."""
    derivation()  # with its own spinner, if it is not derived yet
    from flexjoint.model.derivation import costate_differences as compare
    return compare(gravity)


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
            derivation_rows(False, "speed")
            costate_differences(False)
        except Exception:  # noqa: BLE001 - the page computes it itself, with its own message
            pass

    # the cached functions ask for a session's context, which this thread has not: Streamlit's
    # warning about that says nothing useful in the server log
    logging.getLogger("streamlit.runtime.scriptrunner_utils.script_run_context").addFilter(
        lambda record: record.threadName != THREAD_NAME)
    thread = threading.Thread(target=work, name=THREAD_NAME, daemon=True)
    thread.start()
    return thread
