"""Text that is safe to show: user and file text escaped for Markdown, errors without tracebacks,
both in the session's language (:mod:`flexjoint.app.i18n`).

The core's messages are English (the CLI prints them).  The app shows them translated:

* a :class:`ScenarioError` by its template (:attr:`ScenarioError.template`, named parameters):
  the words are translated, the key and the value stay as they are, as left-to-right islands;
  the ``allowed`` part is translated when it is a range (``> 0 and ≤ 1e+09 N·m/rad``) or a text of
  the catalog;
* a result's message (``"did not converge: the mesh cap …"``) by its status's lead
  (:class:`~flexjoint.status.Status`) and its detail, when the detail is a text of the catalog
  (:data:`flexjoint.app.vocabulary.CORE_TEXTS`); a detail that is not (numbers made up on the
  spot, an internal error) is shown as it is, as a left-to-right island.
"""
from __future__ import annotations

import re
from typing import Any

import streamlit as st

from flexjoint.app.fields import field_label
from flexjoint.app.i18n import _, is_rtl, ltr
from flexjoint.model.scenario import ScenarioError
from flexjoint.status import Status

__all__ = ["md", "show_error", "error_text", "error_message", "allowed_text", "message_text"]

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


_RANGE = re.compile(r"^([<>≤≥]) (\S+) and ([<>≤≥]) (.+?)( (?:N·m/rad|N·m|kg·m²|kg|m/s²|rad/s|m|s|degrees))?$")


def _known(text: str) -> str | None:
    """``text`` translated if the catalog has it, else None (English: ``text``)."""
    translated = _(text)
    return translated if (translated != text or not is_rtl()) else None


def allowed_text(allowed: str) -> str:
    """The ``allowed`` part of an error in the session's language (Markdown-safe)."""
    m = _RANGE.match(allowed)
    if m and is_rtl():
        lo_op, lo, hi_op, hi, unit = m.groups()
        return _("{low} and {high}").format(low=ltr(md(f"{lo_op} {lo}")),
                                            high=ltr(md(f"{hi_op} {hi}{unit or ''}")))
    known = _known(allowed)
    return md(known) if known is not None else ltr(md(allowed))


def error_text(exc: BaseException, n: int | None = None) -> str:
    """A :class:`ScenarioError` as the app shows it: the field in bold as the editors label it
    (:func:`flexjoint.app.fields.field_label`, for an arm of ``n`` joints, by default the session's),
    or its key when it has no field of its own, then the message in the session's language, which
    names the key (Markdown-safe).  Other errors: their kind and message."""
    if not isinstance(exc, ScenarioError):
        return f"{md(type(exc).__name__)}: {ltr(md(exc))}"
    label = field_label(exc.field, _joints() if n is None else n)
    head = f"**{md(label)}**" if label else f"**{ltr(md(exc.field))}**"
    return f"{head}: {error_message(exc)}"


def _joints() -> int:
    """The number of joints of the session's scenario (2 outside a session)."""
    from streamlit.runtime.scriptrunner import get_script_run_ctx
    if get_script_run_ctx(suppress_warning=True) is None:
        return 2  # no session (a test, a script): the paper's arm
    from flexjoint.app.state import scenario  # the state shows errors by this module: imported late
    return scenario().n


def error_message(exc: BaseException) -> str:
    """:func:`error_text` without the field in front: the message, naming the key (Markdown-safe)."""
    if not isinstance(exc, ScenarioError):
        return ltr(md(exc))
    template = getattr(exc, "template", None)
    if template is None:
        known = _known(str(exc))
        return md(known) if known is not None else ltr(md(exc))
    params = exc.params
    extra = {"reason": md(_(params["reason"]))} if "reason" in params else {}
    # the template is the catalog's text (no user text): its braces must stay, so it is not escaped
    return _(template).format(field=ltr(md(params["field"])), value=ltr(md(params["value"])),
                              allowed=allowed_text(str(params["allowed"])), **extra)


def show_error(exc: BaseException, where: Any = None, prefix: str = "") -> None:
    """Show a :class:`ScenarioError` (field named in bold) or another error, without traceback."""
    target = where if where is not None else st
    target.error(f"{md(prefix)}{error_text(exc)}")


_LEADS = sorted(((s.lead, s) for s in Status), key=lambda p: -len(p[0]))


def message_text(message: str, markdown: bool = True) -> str:
    """A result's message (``"<status lead>: <detail>"``, :func:`flexjoint.status.message`) in the
    session's language: the lead by its status, the detail if the catalog has it.  Markdown-safe,
    or plain text (a table cell) with ``markdown=False``."""
    esc = md if markdown else str
    message = str(message)
    if not is_rtl():
        return esc(message)
    for lead, _status in _LEADS:
        if message == lead or message.startswith(lead + ": "):
            detail = message[len(lead) + 2:]
            if not detail:
                return esc(_(lead))
            return f"{esc(_(lead))}: {_detail_text(detail, esc)}"
    return _detail_text(message, esc)


def _detail_text(detail: str, esc: Any) -> str:
    """A message's detail: from the catalog, by a pattern of the vocabulary, or as it is (LTR)."""
    known = _known(detail)
    if known is not None:
        return esc(known)
    from flexjoint.app.vocabulary import message_detail  # the vocabulary is the app's, imported late
    shown = message_detail(detail, lambda nested: message_text(nested, markdown=False))
    return esc(shown) if shown is not None else ltr(esc(detail))
