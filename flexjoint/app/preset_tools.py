"""Renaming and deleting the user's presets (the scenario panel's "Rename or delete" tool) and the
session's "Undo" of the last rename or delete (in the sidebar and in that tool).

The files are moved by :mod:`flexjoint.files.presets` (one ``os.replace`` each, under the folder's
lock); a deleted preset goes to the trash of the presets folder, so Undo can bring it back.  The
shipped presets (the paper's) can be neither renamed nor deleted: the tool offers to save a copy.
When the preset shown is deleted, the scenario stays on screen, unsaved, and the picker says so.

Session state (keys start with ``fj.``): ``fj.manage.target`` the preset chosen in the tool,
``fj.rename.new`` the new name typed, ``fj.rename.overwrite`` a pending ``(old, new)`` that asks
to overwrite, ``fj.delete.confirm`` the preset whose delete awaits its second click,
``fj.presets.undo`` the last rename or delete (what Undo reverses), ``fj.preset.deleted`` the name
of the preset shown when it was deleted, ``fj.manage.notes`` the messages of the tool's buttons,
shown in the tool (a message at the top of the page is out of sight when the panel is scrolled
to), ``fj.manage.from`` where the last button was pressed.
"""
from __future__ import annotations

from typing import Any

import streamlit as st

from flexjoint.app import state
from flexjoint.app.i18n import _, labelled, ltr
from flexjoint.app.state import KEY, flash
from flexjoint.app.text import error_text, md
from flexjoint.files.presets import (PresetExistsError, PresetMissingError, ShippedPresetError,
                                     delete_user_preset, list_presets, load_preset, preset_problems,
                                     rename_user_preset, restore_user_preset)
from flexjoint.model.scenario import ScenarioError, validate_name

__all__ = ["rename_delete_tool", "undo_notice", "deleted_label", "UNDO", "DELETED"]

TARGET, NEW_NAME, OVERWRITE, CONFIRM = (KEY + "manage.target", KEY + "rename.new",
                                        KEY + "rename.overwrite", KEY + "delete.confirm")
#: The last rename or delete of this session: ``{"kind": "delete", "name", "entry"}`` or
#: ``{"kind": "rename", "old", "new", "replaced"}`` (entries are :class:`TrashedPreset`).
UNDO = KEY + "presets.undo"
#: The name of the preset shown when it was deleted (the scenario stays, unsaved).
DELETED = KEY + "preset.deleted"
#: Messages of the tool's buttons, shown in the tool (beside what was clicked) on the next run,
#: and where the button pressed last was ("panel" or "sidebar": there, messages are flashed).
_NOTES, _FROM = KEY + "manage.notes", KEY + "manage.from"


def _say(kind: str, text: str) -> None:
    """A message (safe Markdown) of a button: in the tool if it was pressed there, else flashed at
    the top of the page."""
    if st.session_state.get(_FROM) == "panel":
        st.session_state.setdefault(_NOTES, []).append((kind, text))
    else:
        flash(kind, text)


def _pressed(where: str) -> None:
    st.session_state[_FROM] = where


def _name_rule() -> str:
    return _("1 to 64 characters from a–z, 0–9, _ and -, starting with a letter or digit")


def _gone_text(name: str) -> str:
    return _("Preset **{name}** is not in your presets folder any more: another session (or another "
             "tab) renamed or deleted it a moment ago. Nothing changed here; the list is up to date.").format(
        name=ltr(md(name)))


def _failed_write(what: str, exc: OSError) -> str:
    return what + " " + _("The presets folder could not be written ({error}).").format(
        error=md(exc.strerror or type(exc).__name__))


def _attempt(call: Any, name: str, failed: str, passes: tuple[type[Exception], ...] = ()) -> Any:
    """``call()``, or None with the reason said (:func:`_say`): the preset ``name`` vanished (another
    session), a refused value, an unwritable folder (``failed``: "Not renamed." …).  ``passes`` are
    re-raised."""
    try:
        return call()
    except passes:
        raise
    except PresetMissingError:
        _say("warning", _gone_text(name))
    except ScenarioError as exc:
        _say("error", failed + " " + error_text(exc))
    except OSError as exc:
        _say("error", _failed_write(failed, exc))
    return None


def _follow_rename(old: str, new: str) -> None:
    """The session's scenario follows a rename of the preset it shows."""
    ss = st.session_state
    if ss.get(KEY + "preset") == old:
        state.set_scenario(state.scenario().replace(name=new), preset=new,
                           edited=bool(ss.get(KEY + "edited")))
        ss[KEY + "preset_picker"] = new
        if ss.get(DELETED) == old:
            ss.pop(DELETED, None)


def _rename(overwrite: bool = False) -> None:
    ss = st.session_state
    _pressed("panel")
    old, new = ss.get(TARGET), str(ss.get(NEW_NAME, "")).strip()
    ss.pop(OVERWRITE, None)
    try:
        validate_name(new)
    except ScenarioError:
        _say("error", _("Not renamed (nothing changed): **New name** = {value} is not allowed: {rule}.").format(
            value=ltr(md(repr(new))), rule=_name_rule()))
        return
    if new == old:
        _say("info", _("**{name}** has that name already: nothing to rename.").format(name=ltr(md(new))))
        return
    try:
        done = _attempt(lambda: rename_user_preset(old, new, overwrite=overwrite), old, _("Not renamed."),
                        passes=(ShippedPresetError, PresetExistsError))
    except ShippedPresetError:
        _say("error", _("Not renamed: **{name}** is the name of a shipped preset, and shipped presets cannot "
                         "be overwritten. Choose another name.").format(name=ltr(md(new))))
        return
    except PresetExistsError:
        ss[OVERWRITE] = (old, new)
        _say("warning", _("A preset named **{name}** exists already. Nothing was renamed: choose another name, "
                           "or confirm below to overwrite it (the one it replaces goes to the trash, and "
                           "Undo brings it back).").format(name=ltr(md(new))))
        return
    if done is None:
        return
    if overwrite and ss.get(KEY + "preset") == new:
        ss[KEY + "edited"] = True  # the preset shown was replaced: what is shown is not saved any more
    _follow_rename(old, new)
    ss[TARGET] = new
    ss[NEW_NAME] = ""
    ss[UNDO] = {"kind": "rename", "old": old, "new": new, "replaced": done.replaced}
    _say("success", _("Renamed preset **{old}** to **{new}**.").format(old=ltr(md(old)), new=ltr(md(new)))
          + (" " + _("The preset it replaced is in the trash.") if done.replaced else ""))


def _on_rename() -> None:
    _rename()


def _on_rename_overwrite() -> None:
    _rename(overwrite=True)


def _on_rename_keep() -> None:
    st.session_state.pop(OVERWRITE, None)


def _on_ask_delete(name: str) -> None:
    st.session_state[CONFIRM] = name


def _on_cancel_delete() -> None:
    st.session_state.pop(CONFIRM, None)


def _on_delete(name: str) -> None:
    ss = st.session_state
    _pressed("panel")
    ss.pop(CONFIRM, None)
    entry = _attempt(lambda: delete_user_preset(name), name, _("Not deleted."))
    if entry is None:
        return
    ss[UNDO] = {"kind": "delete", "name": name, "entry": entry}
    shown = ss.get(KEY + "preset") == name
    if shown:
        ss[KEY + "edited"] = True
        ss[DELETED] = name
        # the picker's label of it changes: set its value again, so that the browser, which keeps
        # a choice by its label, is sent the new one (see i18n.labelled)
        ss[KEY + "preset_picker"] = name
    _say("success", _("Deleted preset **{name}**: its file is in the trash of your presets folder. "
                       "**Undo** (here or in the sidebar) brings it back.").format(name=ltr(md(name)))
          + (" " + _("The scenario shown stays as it was, now unsaved: save it to keep it.") if shown else ""))


def _undo_text(undo: dict[str, Any]) -> str:
    if undo["kind"] == "delete":
        return _("Deleted preset **{name}**.").format(name=ltr(md(undo["name"])))
    return _("Renamed **{old}** to **{new}**.").format(old=ltr(md(undo["old"])), new=ltr(md(undo["new"])))


def _undo_delete(undo: dict[str, Any]) -> bool:
    name = undo["name"]
    try:
        restore_user_preset(undo["entry"])
    except PresetExistsError:
        _say("warning", _("Not restored: a preset named **{name}** was saved since. Rename that one first, "
                           "then Undo again.").format(name=ltr(md(name))))
        return False
    except PresetMissingError:
        _say("warning", _("Nothing to undo: the deleted preset **{name}** was restored already (in another "
                           "tab or session).").format(name=ltr(md(name))))
        return True
    ss = st.session_state
    if ss.get(KEY + "preset") == name:
        ss.pop(DELETED, None)
        try:
            ss[KEY + "edited"] = state.scenario() != load_preset(name)
        except ScenarioError:
            ss[KEY + "edited"] = True
        ss[KEY + "preset_picker"] = name
    _say("success", _("Restored preset **{name}**.").format(name=ltr(md(name))))
    return True


def _undo_rename(undo: dict[str, Any]) -> bool:
    old, new = undo["old"], undo["new"]
    try:
        rename_user_preset(new, old)
    except PresetExistsError:
        _say("warning", _("Not undone: a preset named **{name}** was saved since. Rename that one first, "
                           "then Undo again.").format(name=ltr(md(old))))
        return False
    except PresetMissingError:
        _say("warning", _gone_text(new))
        return True
    _follow_rename(new, old)
    if undo["replaced"] is not None:
        try:
            restore_user_preset(undo["replaced"])
        except ScenarioError:
            pass  # restored or retaken elsewhere meanwhile; the rename itself is undone
    _say("success", _("Undone: preset **{new}** is called **{old}** again.").format(
        old=ltr(md(old)), new=ltr(md(new))))
    return True


def _on_undo(where: str) -> None:
    ss = st.session_state
    _pressed(where)
    undo = ss.get(UNDO)
    if not undo:
        return
    done = _attempt(lambda: _undo_delete(undo) if undo["kind"] == "delete" else _undo_rename(undo),
                    undo.get("name") or undo["new"], _("Not undone."))
    if done:
        ss.pop(UNDO, None)


def _on_dismiss() -> None:
    st.session_state.pop(UNDO, None)


def undo_notice(where: str) -> None:
    """The session's last rename or delete, with "Undo" (and "Dismiss"); nothing if there is none.
    ``where`` keeps the buttons' keys apart (sidebar, panel)."""
    undo = st.session_state.get(UNDO)
    if not undo:
        return
    with st.container(border=True):
        st.markdown(_undo_text(undo))
        with st.container(horizontal=True):
            st.button(_("Undo"), on_click=_on_undo, args=(where,), key=f"{KEY}undo.{where}",
                      icon=":material/undo:",
                      help=_("Bring the deleted preset back from the trash, or give back the old name."))
            st.button(_("Dismiss"), on_click=_on_dismiss, key=f"{KEY}undo.dismiss.{where}")


def deleted_label(name: str) -> str | None:
    """The picker's label of the preset shown if it was deleted in this session, else None."""
    if st.session_state.get(DELETED) == name:
        return _("{name} (deleted, not saved)").format(name=name)
    return None


def _shipped_text(name: str) -> str:
    return _("**{name}** is a shipped preset (one of the paper's cases, in presets/): it cannot be renamed "
             "or deleted. Save a copy under a new name instead; the copy is yours to rename or "
             "delete.").format(name=ltr(md(name)))


def _copy_name(name: str, taken: set[str]) -> str:
    """A free name for a copy of ``name``: ``<name>_copy``, ``<name>_copy2``, … (at most 64)."""
    for i in range(1, 1000):
        suffix = "_copy" if i == 1 else f"_copy{i}"
        candidate = name[: 64 - len(suffix)] + suffix
        if candidate not in taken:
            return candidate
    return name[:59] + "_copy"


def _on_save_copy(copy_name: str, save_tool: str) -> None:
    ss = st.session_state
    ss[KEY + "save_name"] = copy_name
    ss[KEY + "save_title"] = _("{title} (copy)").format(title=state.scenario().title)
    ss[KEY + "panel.tool"] = save_tool


def rename_delete_tool(save_tool: str) -> None:
    """The panel's tool: rename or delete one of the user's presets; "Save a copy" of a shipped one
    (``save_tool``: the panel's Save tool, opened with the copy's name filled in)."""
    ss = st.session_state
    rows = list_presets()
    names = {n for n, _t, _s in rows}
    shipped = {n for n, _t, s in rows if s}
    titles = {n: f"{n} — {t}" for n, t, s in rows if not s}
    # files that cannot be read can be renamed or deleted too (they are listed in the sidebar)
    titles.update((n, _("{name} — cannot be read").format(name=n)) for n, _why in preset_problems())
    mine = sorted(titles)
    current = ss.get(KEY + "preset")
    for kind, text in ss.pop(_NOTES, []):
        getattr(st, kind, st.info)(text)
    undo_notice("panel")
    if current in shipped:
        st.info(_shipped_text(current))
        st.button(_("Save a copy…"), on_click=_on_save_copy, args=(_copy_name(current, names), save_tool),
                  key=f"{KEY}manage.copy", icon=":material/content_copy:")
    if not mine:
        st.caption(_("You have no saved presets yet. Save one with 'Save, reset, download'; then it can be "
                     "renamed or deleted here."))
        return
    if ss.get(TARGET) not in mine:
        ss[TARGET] = current if current in mine else mine[0]
    target = st.selectbox(_("Your preset"), mine, key=TARGET,
                          format_func=labelled(mine, titles.get, key=TARGET),
                          help=_("Your saved presets (the shipped ones cannot be renamed or deleted)."))
    rename, delete = st.columns(2, gap="medium")
    with rename:
        _rename_inputs(target)
    with delete:
        _delete_buttons(target)


def _rename_inputs(target: str) -> None:
    ss = st.session_state
    st.markdown(_("**Rename**"))
    st.text_input(_("New name"), key=NEW_NAME, placeholder=_("e.g. my_case_5kg"),
                  help=_("{rule}. The title stays as it is.").format(rule=_name_rule()))
    pending = ss.get(OVERWRITE)
    if pending and pending == (target, str(ss.get(NEW_NAME, "")).strip()):
        with st.container(horizontal=True):
            st.button(_("Overwrite {name}").format(name=ltr(pending[1])), on_click=_on_rename_overwrite,
                      key=f"{KEY}rename.yes", type="primary")
            st.button(_("Keep both"), on_click=_on_rename_keep, key=f"{KEY}rename.no")
    st.button(_("Rename"), on_click=_on_rename, key=f"{KEY}rename", icon=":material/edit:")


def _delete_buttons(target: str) -> None:
    st.markdown(_("**Delete**"))
    if st.session_state.get(CONFIRM) == target:
        st.warning(_("Delete preset **{name}**? Its file goes to the trash of your presets folder, and "
                     "Undo brings it back.").format(name=ltr(md(target))))
        with st.container(horizontal=True):
            st.button(_("Yes, delete {name}").format(name=ltr(target)), on_click=_on_delete, args=(target,),
                      key=f"{KEY}delete.yes", type="primary", icon=":material/delete:")
            st.button(_("Cancel"), on_click=_on_cancel_delete, key=f"{KEY}delete.no")
    else:
        st.button(_("Delete {name}…").format(name=ltr(target)), on_click=_on_ask_delete, args=(target,),
                  key=f"{KEY}delete", icon=":material/delete:",
                  help=_("Asks once more; the file goes to the trash, and Undo brings it back."))
