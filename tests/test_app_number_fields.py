"""The editors' number fields (issue 26, point 9): what is typed is read as one number or refused.

The browser's number input (``st.number_input``) read "2,5" as 25 and dropped letters unseen; the
fields are text inputs read by :mod:`flexjoint.app.fields`: a decimal comma, the Persian decimal
separator and Persian digits are a decimal point and digits, anything else is refused with a message
that names the field as the app labels it, its key and its range, and nothing is applied.
"""
from __future__ import annotations

import pytest
from app_helpers import button, open_page, texts
from streamlit.testing.v1 import AppTest

from flexjoint.app.fields import field_label, read_number
from flexjoint.files.presets import load_preset
from flexjoint.model.scenario import _ANGLE_SPEC, FIELD_SPECS, ScenarioError

PAYLOAD = FIELD_SPECS["payload.mass"]
PRESETS = {1: "one_link_flexible", 2: "table1_base", 3: "three_link_flexible", 4: "four_link_flexible"}


@pytest.mark.parametrize("text, number", [
    ("2,5", 2.5), ("2.5", 2.5), (" 2,5 ", 2.5), ("۲٫۵", 2.5), ("۲,۵", 2.5), ("٢٫٥", 2.5), ("0,125", 0.125),
    ("12,5e2", 1250.0), ("−3", -3.0), ("1e3", 1000.0), ("۱۰۰۰", 1000.0), (".5", 0.5), ("7", 7.0),
])
def test_a_decimal_comma_and_persian_digits_are_read_as_the_number_written(text, number):
    assert read_number(text, "payload.mass", PAYLOAD) == number


@pytest.mark.parametrize("text", ["2x", "x", "", "  ", "1,000", "12,500", "1.000,5", "1,2,3", "1 000", "1٬000",
                                  "nan", "inf", "1_000", "0x10", "2.5.1", "--2", "5" * 41])
def test_what_is_not_one_number_is_refused_naming_the_key_and_the_range(text):
    with pytest.raises(ScenarioError) as e:
        read_number(text, "payload.mass", PAYLOAD)
    assert e.value.field == "payload.mass" and "is not a number" in str(e.value)
    assert "≥ 0 and ≤ 1000 kg" in str(e.value) and e.value.params["reason"]


def test_a_whole_number_stays_whole_for_an_integer_field():
    assert read_number("8", "study.n", FIELD_SPECS["study.n"]) == 8
    assert isinstance(read_number("8,0", "study.n", FIELD_SPECS["study.n"]), int)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_every_field_has_the_label_of_its_input(n):
    assert field_label("payload.mass", n) == "payload (kg)"
    assert field_label(f"arm.k[{n - 1}]", n) == f"stiffness, joint {n} (N·m/rad)"
    assert field_label(f"weights.W2[{2 * n - 1}]", n) == f"W2: w{4 * n} on x{4 * n}"
    assert field_label(f"motion.end.joints_deg[{n - 1}]", n) == f"end pose, θ{2 * n - 1} (deg)"
    assert field_label(f"arm.k[{n}]", n) is None and field_label("motion.end", n) is None
    assert read_number("-45,5", f"motion.end.joints_deg[{n - 1}]", _ANGLE_SPEC) == -45.5


def _field(at: AppTest, key: str):
    """The quick editor's text input of ``key`` (its widget key ends with ``.quick.<key>``)."""
    matches = [t for t in at.text_input if str(t.key).endswith(f".quick.{key}")]
    assert matches, [t.key for t in at.text_input]
    return matches[0]


def test_2_comma_5_typed_for_the_payload_is_2_5_kg():
    at = open_page("single_solve")
    _field(at, "payload.mass").set_value("2,5")
    button(at, "Apply without solving").click().run()
    assert not at.exception and not at.error, texts(at.error)
    assert at.session_state["fj.scenario"].payload == 2.5


def test_persian_digits_and_separator_in_persian():
    at = AppTest.from_file(str(__import__("app_helpers").APP), default_timeout=180)
    at.query_params["lang"] = "fa"
    at.switch_page("app_pages/single_solve.py")
    at.run()
    _field(at, "payload.mass").set_value("۲٫۵")
    _field(at, "arm.k[1]").set_value("۵۰۰۰")
    button(at, "اعمال بدون حل").click().run()
    assert not at.exception and not at.error, texts(at.error)
    sc = at.session_state["fj.scenario"]
    assert sc.payload == 2.5 and sc.k == (10000.0, 5000.0)
    # a letter: refused in Persian, naming the field as labelled and the key
    _field(at, "payload.mass").set_value("2x")
    button(at, "اعمال بدون حل").click().run()
    error = texts(at.error).replace("\xa0", " ")
    assert "بار" in error and "payload.mass" in error and "1000 kg" in error, error
    assert "is not a number" not in error                     # the words are Persian
    assert at.session_state["fj.scenario"].payload == 2.5


def test_letters_are_refused_with_the_field_the_key_and_the_range_and_nothing_is_applied():
    at = open_page("single_solve")
    before = at.session_state["fj.scenario"]
    _field(at, "payload.mass").set_value("2x")
    button(at, "Apply without solving").click().run()
    error = texts(at.error)
    assert "**payload (kg)**" in error and "payload.mass = '2x' is not a number" in error, error
    assert "≥ 0 and ≤ 1000 kg" in error and "Not applied" in error
    assert at.session_state["fj.scenario"] == before
    # a Solve with the letter solves nothing
    button(at, "Solve").click().run()
    assert "payload.mass" in texts(at.error) and "fj.solve.result" not in at.session_state


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_a_negative_stiffness_is_named_as_the_field_is_labelled(n):
    at = open_page("single_solve", scenario=load_preset(PRESETS[n]))
    _field(at, f"arm.k[{n - 1}]").set_value("-5")
    button(at, "Apply without solving").click().run()
    error = texts(at.error)
    assert f"**stiffness, joint {n} (N·m/rad)**: arm.k[{n - 1}] = -5 is not allowed" in error, error
    assert at.session_state["fj.scenario"] == load_preset(PRESETS[n])
