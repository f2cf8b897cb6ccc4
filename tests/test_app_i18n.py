"""The language switch of the app (issue 14), with Streamlit's AppTest: English by default, the
link's ``?lang=fa`` read when a session starts, the sidebar's switch changing every text and
going into the link, and the language kept across pages."""
from __future__ import annotations

import re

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


def _widget_texts(at: AppTest) -> list[str]:
    """The labels, help texts and choices of every widget, and every text element, of a run
    (the citation, a quote of the paper's English title, left out)."""
    out = []
    for kind in ("button", "checkbox", "radio", "selectbox", "number_input", "text_input", "text_area",
                 "slider", "expander", "metric"):
        for e in at.get(kind):
            label = getattr(e.proto, "label", "")
            if label and label != "Language / زبان":          # the switch's hidden label: both languages
                out.append(label)
            if getattr(e.proto, "help", ""):
                out.append(e.proto.help)
            if kind == "radio" or (kind == "selectbox" and not e.proto.label.endswith(("کلید نخست", "کلید دوم"))):
                out += list(getattr(e.proto, "options", []))       # (a sweep's choices are dotted keys)
    for kind in ("markdown", "caption", "info", "warning", "error", "success", "header", "subheader", "title"):
        out += [str(e.value) for e in at.get(kind) if not str(e.value).startswith(">")]
    return out


@pytest.mark.slow  # 24 runs of the app: about 20 s
def test_every_widget_and_text_of_every_page_and_panel_tool_is_persian():
    from test_browser_fa import latin_words
    from flexjoint.app.editors import PANEL_TOOLS
    leftovers = {}
    for page in (None, "derivation", "single_solve", "max_payload", "stiffness", "sweeps"):
        for tool in (None, *PANEL_TOOLS):
            at = AppTest.from_file(APP, default_timeout=TIMEOUT)
            at.query_params["lang"] = "fa"
            if page:
                at.switch_page(f"app_pages/{page}.py")
            at.run()
            if tool:
                at.session_state["fj.panel.tool"] = tool
                at.run()
            assert not at.exception, [e.value for e in at.exception]
            words = set()
            for text in _widget_texts(at):
                text = re.sub(r"\$[^$]*\$|`[^`]*`", " ", text)     # equations and code stay as they are
                words |= set(latin_words(re.sub(r"\\(.)", r"\1", text)))
            words -= {"my_case_5kg"}                                  # the name field's example
            if words:
                leftovers[f"{page}/{tool}"] = sorted(words)
    assert not leftovers, leftovers
