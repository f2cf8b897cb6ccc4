"""Text that is safe to show: user and file text escaped for Markdown, errors without tracebacks."""
from __future__ import annotations

from typing import Any

import streamlit as st

from flexjoint.model.scenario import ScenarioError

__all__ = ["md", "show_error"]

_MD_SPECIAL = set("\\`*_{}[]()<>#+-.!|~$:=")


def md(text: Any) -> str:
    """Escape user or file text for ``st.markdown`` & co., so it shows literally.

    Every Markdown special character (and ``$`` for LaTeX, ``:`` for emoji shortcodes) gets
    a backslash; control characters become spaces.  HTML is never enabled anywhere.
    """
    out = []
    for ch in str(text):
        if ch in _MD_SPECIAL:
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("  \n")
        elif ord(ch) < 32 or 0x7F <= ord(ch) < 0xA0:
            out.append(" ")
        else:
            out.append(ch)
    return "".join(out)


def show_error(exc: BaseException, where: Any = None, prefix: str = "") -> None:
    """Show a :class:`ScenarioError` (field named in bold) or another error, without traceback."""
    target = where if where is not None else st
    if isinstance(exc, ScenarioError):
        target.error(f"{md(prefix)}**{md(exc.field)}**: {md(exc)}")
    else:
        target.error(f"{md(prefix)}{md(type(exc).__name__)}: {md(exc)}")
