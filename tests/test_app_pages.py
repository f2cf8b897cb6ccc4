"""AppTest: every page loads without an exception and shows its main elements."""
from __future__ import annotations

import pytest

from app_helpers import button, charts, open_page, replay_as_browser, texts


def test_home_has_router_sidebar_and_citation():
    at = open_page()
    assert at.title[0].value.startswith("Flexjoint")
    picker = at.sidebar.selectbox[0]
    assert picker.label == "Preset" and picker.value == "table1_base"
    side = texts(at.sidebar.markdown)
    for name in ("payload", "stiffness k1, k2", "torque bounds", "weights", "final time tf"):
        assert name in side
    body = texts(at.markdown) + texts(at.code)
    assert "Salehi" in body and "Nikoobin" in body
    assert "eq. 33" in body and "eq. 36" in body  # the known defects, in plain words


@pytest.mark.parametrize("page, title", [
    ("derivation", "Model derivation"),
    ("single_solve", "Single solve"),
    ("max_payload", "Maximum payload"),
    ("stiffness", "Stiffness study"),
])
def test_page_loads_under_the_router(page, title):
    at = open_page(page)
    assert at.title[0].value == title
    assert at.sidebar.selectbox[0].label == "Preset"  # app.py's sidebar ran first
    assert any(e.label.startswith("Scenario and presets") for e in at.expander)
    assert not charts(at)  # nothing computed before a button is pressed
    assert replay_as_browser(at)["applied"] > 10  # the browser could build the page from the messages sent


def test_picking_a_preset_changes_the_scenario_on_every_page():
    at = open_page("single_solve")
    at.sidebar.selectbox[0].select("case42a_max_payload_least_effort").run()
    assert "5000, 5000 N·m/rad" in texts(at.sidebar.markdown)
    at.switch_page("app_pages/max_payload.py").run()
    assert "stiffness 5000, 5000 N·m/rad" in texts(at.markdown)
    assert at.sidebar.selectbox[0].value == "case42a_max_payload_least_effort"


def test_derivation_page_steps_through_and_marks_the_printed_costate_lines():
    at = open_page("derivation")
    assert at.header[0].value == "1. Energies" and len(at.header) == 1  # one step at a time
    assert [c for c in at.caption if "A long expression" in c.value]  # T_links: on request
    assert not at.code  # LaTeX sources are sent only when their expander is opened
    button(at, "Next step: 2. Equations of motion").click().run()
    assert at.header[0].value.startswith("2. Equations of motion")
    at.radio(key="fj.derivation.step").set_value("All steps").run()
    assert not at.exception
    assert len(at.latex) > 20 and len(at.header) == 9
    at.radio(key="fj.derivation.step").set_value("7. Costates (eq. 33)").run()
    # horizontal plane: x9 and x13 lines agree, six lines differ (docs/method.md §6)
    warnings = [w.value for w in at.warning if "differs" in w.value]
    successes = [s.value for s in at.success if "same" in s.value]
    assert len(warnings) == 6 and len(successes) == 2
    # compact form: the named quantities in their own block, every costate block short
    assert "Named quantities" in texts(at.markdown)
    assert any(r"\mu_{1} =" in e.value for e in at.latex)
    blocks = [e.value for e in at.latex if "eq. 33 as printed" in e.value]
    assert len(blocks) == 8 and max(len(b) for b in blocks) < 2500
    assert all(r"\text{difference:}" in b for b in blocks)
    labels = [e.label for e in at.expander]
    assert any(label.startswith("Fully expanded exact costate") for label in labels)
    assert any(label.startswith("LaTeX source") for label in labels)
    assert not [e for e in at.latex if len(e.value) > 5000]
    at.session_state["fj.derivation.expanded.33"] = True  # open the expanded form
    at.session_state["fj.derivation.src.33"] = True       # and the LaTeX source
    at.run()
    assert not at.exception
    assert [e for e in at.latex if len(e.value) > 5000]
    assert len(at.code) == 1 and "d_{11}" in at.code[0].value
    tex = [d for d in at.get("download_button") if d.label.startswith("Download the whole")]
    assert tex
    at.radio(key="fj.derivation.gravity").set_value(True).run()  # gravity: x9 and x13 miss the ∂G/∂x terms too
    assert not at.exception
    assert len([w for w in at.warning if "differs" in w.value]) == 8


def test_derivation_page_state_space_in_named_quantities():
    at = open_page("derivation")
    at.radio(key="fj.derivation.step").set_value("4. State space (eq. 29)").run()
    assert not at.exception
    named = [e.value for e in at.latex if "d_{11} =" in e.value]
    assert len(named) == 1 and r"\Delta =" in named[0]
    equations = [e.value for e in at.latex if r"\dot x_{6} =" in e.value]
    assert len(equations) == 1 and len(equations[0]) < 1000
    assert any(e.label.startswith("Fully expanded state equations") for e in at.expander)
