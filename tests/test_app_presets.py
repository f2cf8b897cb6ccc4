"""AppTest: presets in the app — save, refuse shipped and bad names, reset, upload, reject."""
from __future__ import annotations

import pytest

from flexjoint.files.presets import scenario_to_toml
from app_helpers import APP, TIMEOUT, button, number_inputs, open_page, texts
from streamlit.testing.v1 import AppTest


@pytest.fixture(autouse=True)
def user_presets(tmp_path, monkeypatch):
    folder = tmp_path / "presets"
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    return folder


def tool(at, name):
    at.radio(key="fj.panel.tool").set_value(name).run()
    return at


def save_as(at, name):
    tool(at, "Save, reset, download")
    at.text_input(key="fj.save_name").set_value(name).run()
    button(at, "Save as new preset").click().run()
    assert not at.exception


def test_save_a_new_preset_and_pick_it(user_presets):
    at = open_page("single_solve")
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=3.5)
    save_as(at, "my_case")
    assert (user_presets / "my_case.toml").is_file()
    assert "Saved as preset" in texts(at.success)
    assert at.sidebar.selectbox[0].value == "my_case"
    assert "my_case" in at.sidebar.selectbox[0].options or any(
        "(yours)" in o for o in at.sidebar.selectbox[0].options)


def test_saving_over_an_existing_preset_asks_first_and_keeps_the_title(user_presets):
    at = open_page("single_solve")
    save_as(at, "shared")
    first = (user_presets / "shared.toml").read_text()
    # a second save to the same name (another student, or a second click) changes nothing …
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=4.5)
    at.text_input(key="fj.save_title").set_value("Heavier, 4.5 kg").run()
    button(at, "Save as new preset").click().run()
    assert (user_presets / "shared.toml").read_text() == first
    assert "exists already" in texts(at.warning) and "Nothing was saved" in texts(at.warning)
    # … until the overwrite is confirmed
    button(at, "Overwrite shared").click().run()
    assert not at.exception
    saved = (user_presets / "shared.toml").read_text()
    assert saved != first and "mass = 4.5" in saved and 'title = "Heavier, 4.5 kg"' in saved
    assert "Overwrote preset" in texts(at.success)
    # keeping the saved one drops the question
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=5.5)
    button(at, "Save as new preset").click().run()
    button(at, "Keep the saved one").click().run()
    assert not [b for b in at.button if b.label.startswith("Overwrite")]
    assert "mass = 4.5" in (user_presets / "shared.toml").read_text()


@pytest.mark.parametrize("name, why", [
    ("table1_base", "shipped preset"),
    ("../evil", "meta.name"),
    ("<b>x</b>", "meta.name"),
])
def test_shipped_and_bad_names_are_refused(user_presets, name, why):
    at = open_page()
    save_as(at, name)
    assert why in texts(at.error)
    assert not user_presets.exists() or not any(user_presets.glob("*.toml"))


def test_reset_returns_to_the_saved_values():
    at = open_page("single_solve")
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=7.0)
    at.session_state["fj.edited"] = True
    tool(at, "Save, reset, download")
    button(at, "Reset to saved values").click().run()
    assert at.session_state["fj.scenario"].payload == 2.0
    assert "as saved" in texts(at.sidebar.markdown)


def test_upload_valid_file_replaces_the_scenario():
    at = open_page()
    sc = at.session_state["fj.scenario"].replace(payload=4.25, title="Uploaded case")
    tool(at, "Upload a preset file")
    at.file_uploader[0].set_value(("case.toml", scenario_to_toml(sc).encode(), "application/toml"))
    at.run()
    assert not at.exception
    assert at.session_state["fj.scenario"].payload == 4.25
    assert "4.25 kg" in texts(at.sidebar.markdown)


@pytest.mark.parametrize("content, field", [
    (b"[arm]\nk = [-5.0, 5000.0]\n", "arm.k[0]"),
    (b"[arm]\nspring = 3\n", "arm.spring"),
    (b"\x00\x01binary", "file"),
    (b"[arm\n", "file"),
    (b"x" * (2 * 1024 * 1024), "file"),
])
def test_bad_upload_is_rejected_with_the_field_named(content, field):
    at = open_page()
    before = at.session_state["fj.scenario"]
    tool(at, "Upload a preset file")
    at.file_uploader[0].set_value(("bad.toml", content, "application/toml"))
    at.run()
    assert not at.exception
    assert field in texts(at.error)
    assert at.session_state["fj.scenario"] == before


def test_edit_every_field_applies_or_names_the_refused_value():
    at = tool(open_page(), "Edit every field")
    inputs = {n.label: n for n in number_inputs(at)}
    assert "stiffness, joint 1 (N·m/rad)" in inputs and "maximum number of mesh nodes" in inputs
    inputs["motor inertia, joint 2 (kg·m²)"].set_value(0.0)
    button(at, "Apply").click().run()
    assert "arm.J[1]" in texts(at.error) and "≥ 0.0001" in texts(at.error)
    assert at.session_state["fj.scenario"].J == (2.0, 2.0)
    inputs = {n.label: n for n in number_inputs(at)}
    inputs["motor inertia, joint 2 (kg·m²)"].set_value(3.0)
    button(at, "Apply").click().run()
    assert at.session_state["fj.scenario"].J == (2.0, 3.0)
    assert "edited, not saved" in texts(at.sidebar.markdown)


# ------------------------------------------------------------------ rename, delete, undo
def plain(elements):
    """The texts without bold marks."""
    return texts(elements).replace("**", "")


def manage(at):
    return tool(at, "Rename or delete")


def saved(at, name, payload=3.5):
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=payload)
    save_as(at, name)
    return manage(at)


def user_files(folder):
    return sorted(p.name for p in folder.glob("*.toml"))


def rename_to(at, new):
    at.text_input(key="fj.rename.new").set_value(new).run()
    button(at, "Rename").click().run()
    assert not at.exception
    return at


def test_rename_a_saved_preset_and_the_picker_follows(user_presets):
    at = saved(open_page("single_solve"), "mine")
    rename_to(at, "renamed")
    assert user_files(user_presets) == ["renamed.toml"]
    assert "Renamed preset mine to renamed" in plain(at.success)
    assert at.sidebar.selectbox[0].value == "renamed" and at.session_state["fj.preset"] == "renamed"
    assert at.session_state["fj.scenario"].name == "renamed" and at.session_state["fj.scenario"].payload == 3.5
    assert "as saved" in plain(at.sidebar.markdown)
    # Undo gives the old name back
    button(at, "Undo").click().run()
    assert user_files(user_presets) == ["mine.toml"] and at.sidebar.selectbox[0].value == "mine"
    assert "called mine again" in plain(at.success)


@pytest.mark.parametrize("new", ["../evil", "Upper Case", "", "x" * 65])
def test_rename_refuses_a_bad_name_naming_the_field_and_the_allowed_form(user_presets, new):
    at = rename_to(saved(open_page(), "mine"), new)
    error = plain(at.error)
    assert "Not renamed" in error and "New name" in error
    # shown in the tool, beside the button (the top of the page may be scrolled out of sight)
    panel = next(e for e in at.expander if e.label.startswith("Scenario and presets"))
    assert "Not renamed" in plain(panel.error)
    assert "1 to 64 characters from a–z, 0–9, _ and -" in error
    assert user_files(user_presets) == ["mine.toml"]


def test_rename_onto_another_preset_asks_and_undo_brings_both_back(user_presets):
    at = saved(open_page(), "other", payload=7.0)
    at = saved(at, "mine", payload=3.5)
    at.selectbox(key="fj.manage.target").set_value("mine").run()
    rename_to(at, "other")
    assert "exists already" in plain(at.warning) and "Nothing was renamed" in plain(at.warning)
    assert user_files(user_presets) == ["mine.toml", "other.toml"]
    button(at, "Overwrite other").click().run()
    assert user_files(user_presets) == ["other.toml"] and "mass = 3.5" in (user_presets / "other.toml").read_text()
    assert "replaced is in the trash" in plain(at.success)
    button(at, "Undo").click().run()
    assert user_files(user_presets) == ["mine.toml", "other.toml"]
    assert "mass = 7.0" in (user_presets / "other.toml").read_text()


def test_delete_asks_once_more_then_moves_the_file_to_the_trash_and_undo_restores_it(user_presets):
    at = saved(open_page(), "keeper")
    at = saved(at, "mine")
    at.selectbox(key="fj.manage.target").set_value("keeper").run()
    before = (user_presets / "keeper.toml").read_bytes()
    button(at, "Delete keeper…").click().run()
    assert user_files(user_presets) == ["keeper.toml", "mine.toml"]  # the first click only asks
    assert "Delete preset keeper?" in plain(at.warning)
    button(at, "Cancel").click().run()
    assert not [b for b in at.button if b.label.startswith("Yes, delete")]
    button(at, "Delete keeper…").click().run()
    button(at, "Yes, delete keeper").click().run()
    assert user_files(user_presets) == ["mine.toml"]
    assert "Deleted preset keeper" in plain(at.success) and "Undo" in plain(at.success)
    assert [p.read_bytes() for p in (user_presets / ".trash").iterdir()] == [before]
    assert "Deleted preset keeper" in plain(at.sidebar.markdown)  # with Undo beside it
    assert not any("keeper" in o for o in at.sidebar.selectbox[0].options)
    button(at, "Undo").click().run()
    assert (user_presets / "keeper.toml").read_bytes() == before
    assert "Restored preset keeper" in plain(at.success)
    assert not [b for b in at.button if b.label == "Undo"]


def test_deleting_the_preset_shown_keeps_the_scenario_unsaved_and_the_picker_says_so(user_presets):
    at = saved(open_page("single_solve"), "mine", payload=4.5)
    button(at, "Delete mine…").click().run()
    button(at, "Yes, delete mine").click().run()
    assert not at.exception
    assert at.session_state["fj.scenario"].payload == 4.5 and at.session_state["fj.preset"] == "mine"
    picker = at.sidebar.selectbox[0]
    assert picker.value == "mine"
    assert "mine (deleted, not saved)" in picker.options
    assert "edited, not saved" in plain(at.sidebar.markdown) and "4.5 kg" in plain(at.sidebar.markdown)
    assert "now unsaved" in plain(at.success)
    button(at, "Undo").click().run()
    assert "as saved" in plain(at.sidebar.markdown)
    assert not any("deleted" in o for o in at.sidebar.selectbox[0].options)


def test_a_shipped_preset_cannot_be_renamed_or_deleted_and_a_copy_is_offered(user_presets):
    at = manage(open_page())
    info = plain(at.info)
    assert "table1_base is a shipped preset" in info and "cannot be renamed or deleted" in info
    assert "Save a copy" in info
    assert not [b for b in at.button if b.label in ("Rename",) or b.label.startswith("Delete")]
    button(at, "Save a copy…").click().run()
    assert at.radio(key="fj.panel.tool").value == "Save, reset, download"
    assert at.text_input(key="fj.save_name").value == "table1_base_copy"
    button(at, "Save as new preset").click().run()
    assert user_files(user_presets) == ["table1_base_copy.toml"]
    manage(at)
    assert [b for b in at.button if b.label == "Delete table1_base_copy…"]


def test_a_preset_another_session_deleted_gets_a_clear_message(user_presets):
    from flexjoint.files.presets import delete_user_preset, restore_user_preset
    at = saved(open_page(), "mine")
    at.text_input(key="fj.rename.new").set_value("renamed").run()
    entry = delete_user_preset("mine")  # another session, between drawing the page and the click
    button(at, "Rename").click().run()
    assert "not in your presets folder any more" in plain(at.warning) and "another session" in plain(at.warning)
    restore_user_preset(entry)
    at.run()
    button(at, "Delete mine…").click().run()
    delete_user_preset("mine")
    button(at, "Yes, delete mine").click().run()
    assert not at.exception and "another session" in plain(at.warning)
    # Undo of a delete that another tab undid already
    restore_user_preset("mine")
    at.run()
    button(at, "Delete mine…").click().run()
    button(at, "Yes, delete mine").click().run()
    restore_user_preset("mine")
    button(at, "Undo").click().run()
    assert not at.exception and "Nothing to undo" in plain(at.warning)
    assert user_files(user_presets) == ["mine.toml"]


def test_an_unreadable_preset_file_can_be_deleted_and_saving_the_shown_one_again_clears_deleted(user_presets):
    at = saved(open_page(), "mine")
    (user_presets / "broken.toml").write_text("[arm\n")
    at.run()
    target = at.selectbox(key="fj.manage.target")
    assert "broken — cannot be read" in target.options
    target.set_value("broken").run()
    button(at, "Delete broken…").click().run()
    button(at, "Yes, delete broken").click().run()
    assert user_files(user_presets) == ["mine.toml"] and "cannot be used" not in plain(at.sidebar.caption)
    # the preset shown, deleted, then saved again under its name: a preset like any other
    at.selectbox(key="fj.manage.target").set_value("mine").run()
    button(at, "Delete mine…").click().run()
    button(at, "Yes, delete mine").click().run()
    assert "mine (deleted, not saved)" in at.sidebar.selectbox[0].options
    save_as(at, "mine")
    assert user_files(user_presets) == ["mine.toml"]
    assert not any("deleted" in o for o in at.sidebar.selectbox[0].options)
    assert "as saved" in plain(at.sidebar.markdown)


def test_a_file_the_listing_ignores_is_named_in_the_sidebar_with_why(user_presets):
    """``MyCase.toml`` saved by hand is no preset name: the sidebar says so, in English and in Persian
    (it was left out without a word)."""
    import os
    user_presets.mkdir()
    (user_presets / "MyCase.toml").write_text("[payload]\nmass = 3.0\n")
    os.mkfifo(user_presets / "fifo.toml")
    at = open_page()
    side = plain(at.sidebar.caption)
    assert "MyCase.toml — ignored: a name holds only a-z, 0-9, _ and -" in side, side
    assert "fifo.toml — ignored: a FIFO, not a file" in side, side
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["lang"] = "fa"
    at.run()
    side = plain(at.sidebar.caption)
    assert "MyCase.toml" in side and "ignored" not in side and "FIFO, not a file" not in side, side
