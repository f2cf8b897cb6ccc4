"""AppTest: the home page's "Start here" (issue 26, point 10): first after the title, with a button
to the single-solve page, in English and Persian."""
from __future__ import annotations

import pytest
from app_helpers import button, open_page

START = {"en": ("Start here", "Solve the paper's arm: open the single-solve page", "Single solve", "Salehi"),
         "fa": ("از اینجا شروع کنید", "حل بازوی مقاله: رفتن به صفحهٔ «حل تکی»", "حل تکی", "صالحی")}


def _texts_in_order(node):
    """The page's texts (headings, Markdown, button labels) in the order they are drawn."""
    value = getattr(node, "label", None) if getattr(node, "type", None) == "button" else getattr(node, "value", None)
    out = [value] if isinstance(value, str) else []
    for child in getattr(node, "children", {}).values():
        out += _texts_in_order(child)
    return out


@pytest.mark.parametrize("lang", ["en", "fa"])
def test_start_here_comes_first_and_its_button_opens_the_single_solve_page(lang):
    heading, label, title, paper = START[lang]
    at = open_page()
    if lang == "fa":
        at.radio(key="fj.lang.picker").set_value("fa").run()
    # right after the title and the scenario panel: the heading, then its button, then the paper
    texts = _texts_in_order(at.main)
    described = next(i for i, t in enumerate(texts) if paper in t)
    assert texts.index(heading) < texts.index(label) < described
    assert at.subheader[0].value == heading
    start = button(at, label)
    assert start.proto.type == "primary"
    start.click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert at.title[0].value == title
