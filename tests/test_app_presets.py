"""AppTest: presets in the app — save, refuse shipped and bad names, reset, upload, reject."""
from __future__ import annotations

import pytest

from flexjoint.files.presets import scenario_to_toml
from app_helpers import button, open_page, texts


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
    inputs = {n.label: n for n in at.number_input}
    assert "stiffness, joint 1 (N·m/rad)" in inputs and "maximum number of mesh nodes" in inputs
    inputs["motor inertia, joint 2 (kg·m²)"].set_value(0.0)
    button(at, "Apply").click().run()
    assert "arm.J[1]" in texts(at.error) and "> 0" in texts(at.error)
    assert at.session_state["fj.scenario"].J == (2.0, 2.0)
    inputs = {n.label: n for n in at.number_input}
    inputs["motor inertia, joint 2 (kg·m²)"].set_value(3.0)
    button(at, "Apply").click().run()
    assert at.session_state["fj.scenario"].J == (2.0, 3.0)
    assert "edited, not saved" in texts(at.sidebar.markdown)
