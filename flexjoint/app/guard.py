"""Guards around the parts every page shares (the sidebar, the scenario panel), so that one
unexpected error there — a preset file nobody foresaw, a folder that cannot be read — shows a
short message in its place and the page goes on.

Streamlit's own ``st.stop()`` and ``st.rerun()`` raise ``BaseException`` subclasses, which the
guards let through; only ``Exception`` is caught.  The traceback goes to the server log, never
to the visitor.
"""
from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from typing import Any, TypeVar

import streamlit as st

from flexjoint.app.i18n import _
from flexjoint.app.text import md

__all__ = ["guarded", "guarded_call", "problem_text"]

_log = logging.getLogger("flexjoint.app")

F = TypeVar("F", bound=Callable[..., Any])


def problem_text(what: str, exc: BaseException) -> str:
    """The visitor's message about an unexpected error in ``what`` (safe Markdown, one line)."""
    detail = " ".join(str(exc).split())[:200]
    kind = type(exc).__name__
    return _("The {what} could not be shown ({error}). The rest of the page works; reload the page "
             "to try again.").format(what=md(_(what)),
                                     error=md(kind) + (": " + md(detail) if detail else ""))


def guarded_call(what: str, draw: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Run ``draw(*args, **kwargs)`` in a placeholder of the current container; if it raises an
    ``Exception``, the placeholder shows :func:`problem_text` instead and None is returned."""
    slot = st.empty()
    try:
        with slot.container():
            return draw(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - the point: one part never takes the page down
        _log.exception("flexjoint: the %s failed", what)
        slot.warning(problem_text(what, exc))
        return None


def guarded(what: str) -> Callable[[F], F]:
    """Decorator form of :func:`guarded_call` (for a function that draws one part of a page)."""
    def wrap(draw: F) -> F:
        @functools.wraps(draw)
        def run(*args: Any, **kwargs: Any) -> Any:
            return guarded_call(what, draw, *args, **kwargs)
        return run  # type: ignore[return-value]
    return wrap
