"""The page's link carries the session's scenario: the preset it came from and the values changed
since, as query parameters with the command line's dotted keys (``--set``), e.g.

    /single_solve?preset=case41b_least_vibration&payload.mass=5&arm.k=1000,1000&v=3

``v`` is the scenario's edit count (:func:`flexjoint.app.state.version`, part of the editor
widgets' keys), so that after a server restart the open tab's widgets are the new session's
widgets and its first click counts.

:func:`sync` writes the parameters on every run; :func:`restore` reads them once, when a
session starts (a server restart, a reload, a shared link): every value is parsed with
:func:`~flexjoint.model.scenario.parse_set_option` and applied by
:meth:`~flexjoint.model.scenario.Scenario.with_values` — never evaluated — and a refused value
is named, as the scenario panel names it, and the preset's own values are kept.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import streamlit as st

from flexjoint.app import i18n, state
from flexjoint.app.state import KEY
from flexjoint.app.i18n import N_, _, ltr, ngettext
from flexjoint.app.text import error_message, md
from flexjoint.files.presets import DEFAULT_PRESET, load_preset, plain_text
from flexjoint.model.scenario import FIELD_KEYS, Endpoint, Scenario, ScenarioError, parse_set_option

__all__ = ["LINK_KEYS", "changed_values", "link_params", "sync", "restore", "RESTORED", "share_url",
           "solve_requested", "solve_done"]

#: The dotted keys a link may carry (every field but the ``[meta]`` texts), by scenario attribute.
LINK_KEYS = {attr: key for attr, key in FIELD_KEYS.items() if not key.startswith("meta.")}
_PRESET, _VERSION = "preset", "v"
#: Longest value text read from a link (a list of four numbers needs well under 200).
_MAX_VALUE = 500
#: Refused values of a link named one by one in its single notice (the rest are counted).
_NAMED_REFUSALS = 3
#: The notice of a session restored from its link.
RESTORED = N_("This tab's session is new (the server restarted, or the page was reloaded or opened "
              "from a link)")


def _number(x: float | int) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return repr(float(x)) if math.isfinite(x) else str(x)


def _text(value: Any) -> str:
    """A value as ``--set`` reads it: ``5.0``, ``1000.0,1000.0``, ``speed``, an inline table."""
    if isinstance(value, Endpoint):
        d = value.to_toml_dict()
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in d.items() if v is not None) + "}"
    if isinstance(value, (tuple, list)):
        return ",".join(_number(v) for v in value)
    if isinstance(value, str):
        return value
    return _number(value)


def _toml(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string for the plain words used here
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_number(x) for x in v) + "]"
    return _number(v)


def changed_values(sc: Scenario, base: Scenario) -> dict[str, str]:
    """The link's text of every value of ``sc`` that differs from ``base``, by dotted key."""
    return {key: _text(getattr(sc, attr)) for attr, key in LINK_KEYS.items()
            if getattr(sc, attr) != getattr(base, attr)}


def _base(name: str | None) -> Scenario | None:
    """The saved preset ``name`` (cached in the session by name), or None if it cannot be read."""
    ss = st.session_state
    cached = ss.get(KEY + "link.base")
    if cached is not None and cached[0] == name:
        return cached[1]
    try:
        sc = load_preset(name) if name else None
    except ScenarioError:
        sc = None
    ss[KEY + "link.base"] = (name, sc)
    return sc


def link_params() -> dict[str, str]:
    """The query parameters of the session's scenario: preset, changed values, edit count."""
    ss = st.session_state
    name = ss.get(KEY + "preset")
    sc = state.scenario()
    base = _base(name)
    out: dict[str, str] = {}
    if name and base is not None:
        out[_PRESET] = name
        out.update(changed_values(sc, base))
    else:  # a preset that is gone (or none): the values against the defaults
        out.update(changed_values(sc, Scenario()))
    if state.version():
        out[_VERSION] = str(state.version())
    return out


def share_url() -> str | None:
    """The page's address with the scenario's parameters (without the edit count ``v``, which
    only matters to this tab): what "Copy link" offers.  None outside a browser session."""
    from urllib.parse import urlencode
    base = st.context.url
    if not base:
        return None
    params = {k: v for k, v in link_params().items() if k != _VERSION}
    if i18n.current() != i18n.DEFAULT:  # the language goes with the link (?lang=fa)
        params["lang"] = i18n.current()
    return base + ("?" + urlencode(params, safe=",{}=") if params else "")


def solve_requested() -> bool:
    """Whether this session's scenario came from its link and has not been solved since (the
    single-solve page then solves it at once).  The request stays until the page has kept a result
    (:func:`solve_done`): a run replaced half-way by the visitor's next click leaves it to the next."""
    return bool(st.session_state.get(KEY + "link.solve", False))


def solve_done() -> None:
    """The single-solve page keeps a result: the link's request to solve is answered."""
    st.session_state.pop(KEY + "link.solve", None)


def sync() -> None:
    """Write :func:`link_params` into the page's query parameters if they changed."""
    wanted = link_params()
    current = st.query_params.to_dict()
    # ours: preset, v and every dotted key (a hand-written ``arm.k[1]`` too: it was read at the
    # session's start and is now part of the scenario); other parameters are left as they are
    mine = {k: v for k, v in current.items() if k in (_PRESET, _VERSION) or "." in k}
    if mine != wanted:
        others = {k: v for k, v in current.items() if k not in mine}
        st.query_params.from_dict({**others, **wanted})


def _restore_values(params: Mapping[str, str]) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """The link's dotted keys parsed as ``--set`` values; refused ones as (key, message).

    Parameters without a dot (``preset``, ``v``, anything a site adds) are not scenario keys
    and are left alone.  The ``[meta]`` texts (``meta.title``…) are the preset's own: a link
    cannot set them (it would put its words under the preset's name)."""
    values: dict[str, Any] = {}
    refused: list[tuple[str, str]] = []
    for key, raw in params.items():
        if "." not in key:
            continue
        if key.startswith("meta."):
            refused.append((key, md(_("{key} cannot come from a link: the preset's texts are its own")
                                    .format(key=plain_text(key, 80)))))
            continue
        if len(raw) > _MAX_VALUE:
            refused.append((key, md(_("{key} is not allowed: the value is longer than {limit} characters")
                                    .format(key=key, limit=_MAX_VALUE))))
            continue
        try:
            k, v = parse_set_option(f"{key}={raw}")
        except ScenarioError as exc:
            refused.append((exc.field, error_message(exc)))
            continue
        values[k] = v
    return values, refused


def _apply_each(base: Scenario, values: Mapping[str, Any],
                refused: list[tuple[str, str]]) -> Scenario:
    """``base`` with every value that is allowed applied, one after another; the others refused."""
    sc = base
    try:
        return base.with_values(values)
    except ScenarioError:
        pass
    for key, value in values.items():
        try:
            sc = sc.with_values({key: value})
        except ScenarioError as exc:
            refused.append((exc.field, error_message(exc)))
    return sc


def restore() -> bool:
    """Once per session: take the scenario from the link, if it carries one.

    Returns whether a scenario was restored.  Flashes a notice that says so (and that the
    server restarted or the page was reloaded), or, for a refused value, the panel's message
    naming the key and that the preset's own values are used.
    """
    ss = st.session_state
    if ss.get(KEY + "link.checked"):
        return False
    ss[KEY + "link.checked"] = True
    params = {k: v for k, v in st.query_params.to_dict().items()}
    name = params.get(_PRESET)
    values, refused = _restore_values(params)
    if not name and not values and not refused:
        return False
    base = None
    if name:
        base = _base(name)
        if base is None:
            state.flash("warning", _("{restored}. The preset **{name}** of this link cannot be "
                                     "read; the default preset **{default}** is used.").format(
                restored=_(RESTORED), name=ltr(md(plain_text(name, 80))), default=ltr(md(DEFAULT_PRESET))))
            name = DEFAULT_PRESET
            base = _base(name)
    if base is None:
        base = state.scenario() if name is None else Scenario()
        name = name or ss.get(KEY + "preset")
    sc = _apply_each(base, values, refused) if values else base
    try:
        version = int(params.get(_VERSION, "0"))
    except ValueError:
        version = 0
    edited = sc != base
    # the session's values and the notice first, the scenario (which writes the link) last:
    # writing the link is where a rerun may stop this run, e.g. the click of a tab that has
    # just reconnected to a restarted server, and the click's run must find all of it
    ss[KEY + "link.solve"] = True
    ss[KEY + "preset_picker"] = name
    if refused:  # one notice, however many: the first few named, the others counted
        named = "; ".join(f"**{ltr(md(plain_text(field, 80)))}**: {message}"
                          for field, message in refused[:_NAMED_REFUSALS])
        more = len(refused) - _NAMED_REFUSALS
        state.flash("error", ngettext("{restored}; {count} value of its link was not applied (the preset's "
                                      "own value is used).",
                                      "{restored}; {count} values of its link were not applied (the "
                                      "preset's own values are used).", len(refused)).format(
            restored=_(RESTORED), count=len(refused)) + " " + named
                    + (" " + _("… and {count} more").format(count=more) if more > 0 else ""))
    if edited:
        keys = ", ".join(changed_values(sc, base))
        state.flash("info", _("{restored}. Your scenario was restored from the link: preset "
                              "**{name}** with your changes to {keys} (not saved yet).").format(
            restored=_(RESTORED), name=ltr(md(name)), keys=ltr(md(keys))))
    elif not refused and (name != DEFAULT_PRESET or version > 0):
        state.flash("info", _("{restored}. Your scenario was restored from the link: preset "
                              "**{name}**, as saved.").format(restored=_(RESTORED), name=ltr(md(name))))
    state.set_scenario(sc, preset=name, edited=edited,
                       version=version if 0 <= version < 10**9 else 0)
    return True
