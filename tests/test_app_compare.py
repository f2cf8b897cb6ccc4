"""AppTest: pin a result under a label and overlay it on later solves (issue 13, point 4)."""
from __future__ import annotations

import pytest
from app_helpers import button, charts, number_input, open_page, texts

from flexjoint.app.pins import MAX_PINS

PINS = "fj.pins"


def _label_input(at, prefix="fj.solve.pins.label."):
    matches = [t for t in at.text_input if str(t.key).startswith(prefix)]
    assert matches, [t.key for t in at.text_input]
    return matches[0]


def _chart_labels(at) -> str:
    return "\n".join(c.proto.spec for c in charts(at))


def test_pin_then_solve_again_overlays_the_pin_in_charts_and_table():
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    assert "Pin" not in texts(at.error)
    # the suggested label describes the scenario
    assert _label_input(at).value == "least effort, 2 kg, k 10000, 1 s"
    _label_input(at).set_value("stiff, 2 kg")
    button(at, "Pin").click().run()
    assert not at.exception
    assert list(at.session_state[PINS]) == ["stiff, 2 kg"]
    assert "Pinned" in texts(at.success)
    # a later solve with another payload: the pin is drawn over and beside it
    number_input(at, "payload (kg)").set_value(5.0)
    button(at, "Solve").click().run()
    assert not at.exception
    table = at.table[0].value
    assert list(table.columns) == ["least effort", "stiff, 2 kg (pinned)"]
    peaks = table.loc["peak deflection |x5| (deg)"].astype(float)
    assert peaks["least effort"] > peaks["stiff, 2 kg (pinned)"]     # 5 kg deflects more than 2 kg
    spec = _chart_labels(at)
    assert spec.count("stiff, 2 kg") >= 11       # Figs. 5–8 and the link angles of both joints, the tip path
    assert any(d.label.startswith("CSV: comparison") for d in at.get("download_button"))
    # the list says what differs from the current scenario
    shown = texts(at.markdown)
    assert "stiff, 2 kg" in shown and "payload.mass: 2 → 5" in shown
    # remove it: gone from the table and the charts
    button(at, "Remove").click().run()
    assert not at.session_state[PINS]
    assert list(at.table[0].value.columns) == ["least effort"]
    assert "stiff, 2 kg" not in _chart_labels(at)


def test_bad_or_taken_labels_are_refused_with_the_field_named():
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    # (longer than 40 characters cannot be typed: the field has max_chars; the package test checks it)
    for bad, words in (("   ", "1 to 40 printable characters"), ("Least effort", "not used by another case or pin")):
        _label_input(at).set_value(bad)
        button(at, "Pin").click().run()
        assert not at.exception
        errors = texts(at.error)
        assert "Not pinned" in errors and "label" in errors and words in errors, errors
        assert not at.session_state[PINS]
    # a good label after the refusals is kept
    _label_input(at).set_value("fine")
    button(at, "Pin").click().run()
    assert list(at.session_state[PINS]) == ["fine"] and "Not pinned" not in texts(at.error)
    _label_input(at).set_value("fine")
    button(at, "Pin").click().run()
    assert "not used by another case" in texts(at.error) and list(at.session_state[PINS]) == ["fine"]


def test_at_most_four_pins_and_the_button_says_so():
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    for i in range(MAX_PINS):
        _label_input(at).set_value(f"pin {i}")
        button(at, "Pin").click().run()
    assert len(at.session_state[PINS]) == MAX_PINS
    assert button(at, "Pin").disabled
    assert len([b for b in at.button if b.label == "Remove"]) == MAX_PINS


def test_a_pin_of_another_arm_is_listed_but_not_drawn():
    from flexjoint.files.presets import load_preset
    at = open_page("single_solve", scenario=load_preset("one_link_flexible"))
    button(at, "Solve").click().run()
    _label_input(at).set_value("one joint")
    button(at, "Pin").click().run()
    at.session_state["fj.scenario"] = load_preset("case41a_least_effort")
    at.session_state["fj.version"] = at.session_state["fj.version"] + 1
    at.run()
    button(at, "Solve").click().run()
    assert not at.exception
    assert "not drawn: 1 joints" in texts(at.markdown)
    assert "one joint" not in _chart_labels(at)
    table = at.table[0].value
    assert "one joint (pinned)" in table.columns
    assert table.loc["peak deflection |x7| (deg)", "one joint (pinned)"] == "—"


def test_live_mode_pins_a_position_and_overlays_it():
    at = open_page("single_solve")
    at.toggle(key="fj.live").set_value(True).run()
    assert not at.exception
    _label_input(at, "fj.live.pins.label.").set_value("before")
    button(at, "Pin").click().run()
    assert list(at.session_state[PINS]) == ["before"]
    payload = [s for s in at.slider if s.label == "payload (kg)"][0]
    payload.set_value(3.3).run()      # (4.0 kg is test_app_live's new position: the live memory is the process's)
    assert not at.exception
    assert "before" in _chart_labels(at)
    # the pin is the session's: the normal mode draws it too
    at.toggle(key="fj.live").set_value(False).run()
    button(at, "Solve").click().run()
    assert "before (pinned)" in at.table[0].value.columns


def test_the_label_rules_the_package_gives_are_in_the_catalog():
    from flexjoint.app import pins, vocabulary
    from flexjoint.studies import compare
    for rule in (compare.LABEL_RULE, compare.TAKEN_RULE, pins.PINS_RULE):
        assert rule in vocabulary.CORE_TEXTS


def test_the_comparison_csv_holds_every_pin_and_the_current_case():
    """Issue 26, point 2: Solve, pin "A", payload 4, Solve, pin "B", payload 6, Solve: the
    comparison CSV, made as the server makes it (outside the script run), has a row for each pin
    and for the current case, the same cases as the table."""
    import csv
    import io

    from app_helpers import Downloads
    with Downloads() as downloads:
        at = open_page("single_solve")
        button(at, "Solve").click().run()
        for label, payload in (("A", 4.0), ("B", 6.0)):
            _label_input(at).set_value(label)
            button(at, "Pin").click().run()
            number_input(at, "payload (kg)").set_value(payload)
            button(at, "Solve").click().run()
            assert not at.exception
        assert list(at.session_state[PINS]) == ["A", "B"]
        assert list(at.table[0].value.columns) == ["least effort", "A (pinned)", "B (pinned)"]
        rows = list(csv.DictReader(io.StringIO(downloads.file("comparison.csv").decode())))
        # the page's other tables and the scenario are made without the session too
        for name in [n for n in downloads.made if n.endswith((".csv", ".toml"))]:
            assert downloads.file(name)
    assert [r["label"] for r in rows] == ["least effort", "A (pinned)", "B (pinned)"]
    assert [float(r["payload"]) for r in rows] == [6.0, 2.0, 4.0]
    # the figures are those of the table's columns
    table = at.table[0].value
    for row, column in zip(rows, table.columns):
        assert float(row["peak_deflection_1"]) == pytest.approx(
            float(table.loc["peak deflection |x5| (deg)", column]), rel=1e-3)
