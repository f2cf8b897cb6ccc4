"""The language switch of the app (issue 14), with Streamlit's AppTest: English by default, the
link's ``?lang=fa`` read when a session starts, the sidebar's switch changing every text and
going into the link, and the language kept across pages."""
from __future__ import annotations

import pytest
from app_helpers import APP, TIMEOUT, open_page, texts
from streamlit.testing.v1 import AppTest

PICKER = "fj.lang.picker"


def _lang(at: AppTest):
    value = at.query_params.get("lang")
    return value[0] if isinstance(value, list) else value


def test_english_is_the_default_and_the_link_carries_no_language():
    at = open_page()
    assert at.title[0].value.startswith("Flexjoint: optimal motion")
    assert at.radio(key=PICKER).value == "en"
    assert _lang(at) is None


@pytest.mark.slow  # the first run of the single-solve page: about 6 s
def test_the_link_lang_fa_opens_the_app_in_persian():
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["lang"] = "fa"
    at.switch_page("app_pages/single_solve.py")
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert at.title[0].value == "حل تکی"
    assert at.radio(key=PICKER).value == "fa"
    side = texts(at.sidebar.markdown)
    assert "سناریوی کنونی" in side and "Current scenario" not in side
    assert any(b.label == "حل" for b in at.button)                  # the form's Solve button
    assert _lang(at) == "fa"


def test_an_unknown_language_in_the_link_is_english():
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["lang"] = "xx"
    at.run()
    assert not at.exception
    assert at.title[0].value.startswith("Flexjoint: optimal motion")


def test_the_switch_changes_the_texts_goes_into_the_link_and_survives_page_changes():
    at = open_page()
    at.radio(key=PICKER).set_value("fa").run()
    assert not at.exception, [e.value for e in at.exception]
    assert at.title[0].value.startswith("Flexjoint: حرکت بهینهٔ")
    assert _lang(at) == "fa"
    at.switch_page("app_pages/max_payload.py").run()
    assert at.title[0].value == "ماکزیمم ظرفیت حمل بار"
    assert at.session_state["fj.payload.method"] == "paper"              # values stay the same
    assert "یافتن ماکزیمم ظرفیت حمل بار" in [b.label for b in at.button]
    # (AppTest cannot re-send a radio whose option labels changed, so the switch back is made on
    # a page without one; the browser test switches on every page)
    at.switch_page("app_pages/stiffness.py").run()
    assert at.title[0].value == "مطالعهٔ سفتی"
    at.radio(key=PICKER).set_value("en").run()
    assert at.title[0].value == "Stiffness study"
    assert _lang(at) == "en"                                              # a language once set stays in the link
    at.switch_page("app_pages/max_payload.py").run()
    assert at.title[0].value == "Maximum payload"


def test_a_refused_value_is_named_by_its_key_in_persian():
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["lang"] = "fa"
    at.query_params["payload.mass"] = "-3"
    at.run()
    assert not at.exception
    shown = texts(at.error)
    assert "payload.mass" in shown and "مجاز نیست" in shown and "not allowed" not in shown
