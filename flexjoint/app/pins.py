"""Pinned results (issue 13, point 4): keep a solved case under a label of the user's choosing and
overlay it on the charts of every later solve, in the normal and in the live mode of the
single-solve page, until it is removed.

The package does the work (:mod:`flexjoint.studies.compare`: labels, figures of merit, what
differs between two scenarios); this module keeps the pins in the session and draws the controls.

Session state: ``fj.pins`` — label -> :class:`~flexjoint.solvers.solve.Solution`, in the order
pinned, at most :data:`MAX_PINS`; ``fj.pins.error`` — the last refused label's message.
"""
from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from typing import Any

import streamlit as st

from flexjoint.app import state, text
from flexjoint.app.i18n import _, ltr, ngettext
from flexjoint.model.errors import ScenarioError
from flexjoint.studies.compare import LABEL_MAX, check_label, compatible, differences, suggest_label

__all__ = ["KEY", "MAX_PINS", "pinned", "add", "remove", "token", "overlay", "with_pins", "controls"]

KEY = "fj.pins"
#: Pins a session keeps: with the current cases (up to three) a chart stays readable.
MAX_PINS = 4
_ERROR = KEY + ".error"
PINS_RULE = f"at most {MAX_PINS} pins: remove one first"


def pinned() -> dict[str, Any]:
    """The session's pins, label -> solution, in the order they were pinned."""
    return st.session_state.setdefault(KEY, {})


def add(label: Any, sol: Any, taken: Iterable[str] = ()) -> str:
    """Pin ``sol`` under ``label`` (checked by :func:`~flexjoint.studies.compare.check_label`
    against the pins and ``taken``); returns the label as kept.  Raises ScenarioError."""
    pins = pinned()
    if len(pins) >= MAX_PINS:
        raise ScenarioError("label", label, PINS_RULE)
    kept = check_label(label, [*pins, *taken])
    pins[kept] = sol
    return kept


def remove(label: str) -> None:
    """Remove the pin ``label`` (no error if it is gone)."""
    pinned().pop(label, None)


def token() -> str:
    """A short text that changes whenever the pins change (for the charts' cache key)."""
    pins = pinned()
    if not pins:
        return ""
    h = hashlib.sha256()
    for label, sol in pins.items():
        h.update(label.encode() + b"\0" + sol.scenario.canonical_toml.encode() + b"\0")
    return "|pins:" + h.hexdigest()[:16]


def overlay(cases: Mapping[str, Any], shown: Any, tr=lambda s: s) -> tuple[dict[str, Any], list[str]]:
    """``cases`` with every pin that can share their charts added (its label through ``tr``);
    also the labels of the pins left out (another number of joints than ``shown``)."""
    out, skipped = dict(cases), []
    for label, sol in pinned().items():
        if compatible(sol, shown):
            out[tr(label)] = sol
        else:
            skipped.append(label)
    return out, skipped


def with_pins(cases: Mapping[str, Any], pinned_label: str = "{label} (pinned)") -> dict[str, Any]:
    """``cases`` and after them every pin, under ``pinned_label`` (``{label}``: the pin's): the
    cases of the page's table and of its comparison CSV.  The CSV's cases are taken here, in the
    script run: a download's callable runs outside it, where the session has no pins."""
    return {**cases, **{pinned_label.format(label=label): sol for label, sol in pinned().items()}}


def _pin(key: str, label_key: str, candidates: Mapping[str, Any], taken: tuple[str, ...]) -> None:
    """The Pin button's callback (runs before the page, so the page shows the new pin at once)."""
    ss = st.session_state
    ss.pop(_ERROR, None)
    choice = ss.get(f"{key}.which", next(iter(candidates)))
    sol = candidates.get(choice, next(iter(candidates.values())))
    try:
        kept = add(ss.get(label_key, ""), sol, taken)
    except ScenarioError as exc:
        ss[_ERROR] = text.error_text(exc)
        return
    state.flash("success", _("Pinned **{label}**: it stays on the charts of every later solve "
                             "until you remove it.").format(label=text.md(kept)))
    ss.pop(label_key, None)


def controls(candidates: Mapping[str, Any], current: Any, key: str,
             taken: Iterable[str] = ()) -> None:
    """Pin one of ``candidates`` (label -> converged solution) under a label, and the list of pins
    with what each differs in from the scenario ``current`` and a button to remove it.  ``taken``:
    labels already on the charts (the weightings' names)."""
    taken = tuple(taken)
    pins = pinned()
    if candidates:
        first = next(iter(candidates.values()))
        # the label's field starts again with a new suggestion for every new result
        which_key = f"{key}.which"
        label_key = f"{key}.label." + hashlib.sha256(
            "".join(s.scenario.canonical_toml for s in candidates.values()).encode()).hexdigest()[:12]
        if label_key not in st.session_state:
            st.session_state[label_key] = suggest_label(first.scenario, [*pins, *taken])
        cols = st.columns([3, 4, 1.3], vertical_alignment="bottom") if len(candidates) > 1 else \
            [None, *st.columns([7, 1.3], vertical_alignment="bottom")]
        if cols[0] is not None:
            cols[0].selectbox(_("result to pin"), list(candidates), key=which_key,
                              format_func=lambda c: _(c))
        cols[1].text_input(_("label (on the charts and in the table)"), key=label_key,
                           max_chars=LABEL_MAX,
                           help=_("1 to {n} characters, different from the labels already "
                                  "shown").format(n=LABEL_MAX))
        cols[2].button(_("Pin"), key=f"{key}.pin", icon=":material/push_pin:",
                       on_click=_pin, args=(key, label_key, dict(candidates), taken),
                       disabled=len(pins) >= MAX_PINS, width="stretch",
                       help=(_("At most {n} pins: remove one first.").format(n=MAX_PINS)
                             if len(pins) >= MAX_PINS else
                             _("Keep this result: later solves are drawn over it.")))
        if st.session_state.get(_ERROR):
            st.error(_("Not pinned: {reason}").format(reason=st.session_state[_ERROR]))
    if not pins:
        return
    st.caption(ngettext("{n} pinned result, drawn on the charts below:",
                        "{n} pinned results, drawn on the charts below:", len(pins)).format(n=len(pins)))
    for label, sol in list(pins.items()):
        left, right = st.columns([8, 1.3], vertical_alignment="center")
        diff = differences(sol.scenario, current)
        if not diff:
            what = _("the same scenario as the current one")
        else:
            what = _("differs from the current scenario in {changes}").format(changes=", ".join(
                ltr(f"{k}: {a} → {b}") for k, (a, b) in diff.items()))
        if not compatible(sol, current):
            what += " " + _("(not drawn: {n} joints)").format(n=sol.scenario.n)
        left.markdown(f"**{text.md(label)}** — {text.md(what)}")
        right.button(_("Remove"), key=f"{key}.remove.{label}", on_click=remove, args=(label,),
                     icon=":material/close:", width="stretch")

