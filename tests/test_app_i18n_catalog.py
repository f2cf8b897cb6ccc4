"""The app's languages (issue 14): the catalogs, the core texts the app shows, errors and status
messages in Persian with their keys as they are, the charts' translator.

* every text of the app's sources (Babel's extractor, the keywords of ``scripts/i18n.py``) has a
  Persian translation: not empty, not fuzzy, not the English left as it was, written in Persian
  letters, with the same ``{parameters}`` — apart from :data:`SAME_IN_BOTH`, texts that read the
  same in both languages (templates of parameters only);
* the catalog holds nothing the sources do not use, and the committed ``.pot`` is the extraction;
* every core text that reaches the screen as data (field names, statuses, the solver's details,
  metrics, chart quantities, shipped preset titles) is marked in :mod:`flexjoint.app.vocabulary`;
* outside a Streamlit run everything is English (the CLI and the core stay English).
"""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
from babel.messages.pofile import read_po

from flexjoint.app import i18n, text, vocabulary
from flexjoint.model.errors import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("i18n_script", ROOT / "scripts" / "i18n.py")
script = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(script)

#: Templates of parameters only: their Persian is the English with a right-to-left mark (U+200F).
SAME_IN_BOTH = {"{figure} — {title}"}
ARABIC = re.compile(r"[\u0600-\u06FF]")
PARAM = re.compile(r"\{(\w*)\}")


@pytest.fixture(scope="module")
def catalog():
    with i18n.catalog_path("fa").open("rb") as f:
        return read_po(f, locale="fa")


@pytest.fixture(scope="module")
def extracted():
    return [m for m in script.extract() if m.id]


def _forms(value):
    return value if isinstance(value, tuple) else (value,)


def test_every_text_of_the_sources_has_a_persian_translation(catalog, extracted):
    assert len(extracted) > 400  # the whole app, not a sample
    bad = []
    for message in extracted:
        ours = catalog.get(message.id)
        english = _forms(message.id)
        if ours is None:
            bad.append(("missing", english[0]))
            continue
        for form in _forms(ours.string):
            if not form or ours.fuzzy:
                bad.append(("empty or fuzzy", english[0]))
            elif english[0] in SAME_IN_BOTH:
                if form != "\u200f" + english[0]:
                    bad.append(("no right-to-left mark", english[0]))
            elif form in english:
                bad.append(("left in English", english[0]))
            elif not ARABIC.search(form):
                bad.append(("not in Persian letters", english[0]))
            elif sorted(PARAM.findall(form)) != sorted(PARAM.findall(english[0])):
                bad.append(("parameters differ", english[0]))
    assert not bad, bad[:20]


def test_the_catalog_holds_only_texts_of_the_sources(catalog, extracted):
    used = {m.id for m in extracted}
    stale = [m.id for m in catalog if m.id and m.id not in used]
    assert not stale, stale[:10]
    assert not catalog.obsolete


def test_the_committed_template_is_the_extraction(extracted):
    with script.POT.open("rb") as f:
        pot = read_po(f)
    assert {m.id for m in pot if m.id} == {m.id for m in extracted}


def test_the_script_check_passes():
    assert script.missing("fa") == []


def _marked() -> set[str]:
    return {m.id for m in script.extract() if isinstance(m.id, str)}


def test_every_core_text_the_app_shows_is_marked():
    from flexjoint.files import charts
    from flexjoint.files.presets import list_presets
    from flexjoint.model import layout
    from flexjoint.model.scenario import FIELD_SPECS, WEIGHTINGS
    from flexjoint.solvers.solve import CODE_MESSAGES
    from flexjoint.status import Status
    from flexjoint.studies.sweep import METRIC_LABELS

    marked = _marked()
    core = {spec.what for spec in FIELD_SPECS.values()}
    core |= set(WEIGHTINGS) | set(CODE_MESSAGES.values()) | set(METRIC_LABELS.values())
    core |= {s.lead for s in Status} | {str(s) for s in Status}
    core |= set(layout.STATE_LABELS) | set(layout.RIGID_STATE_LABELS)
    core |= {q["what"] for q in charts.QUANTITIES.values()} | {q["figure"] for q in charts.QUANTITIES.values() if q["figure"]}
    core |= {title for _name, title, shipped in list_presets() if shipped}
    core.add(ScenarioError.TEMPLATE)
    missing = sorted(core - marked)
    assert not missing, missing


@pytest.mark.slow
def test_every_derivation_title_is_translated():
    """Each row title of the derivation (numbered ones by their pattern) comes out in Persian."""
    from flexjoint.model.derivation import derive
    fa = i18n.tr_for("fa")
    rows = [r for g in (False, True) for b in ("speed", "constant") for r in derive().equations(gravity=g, bounds=b)]
    heads = {title.partition(": ")[0] for _eq, title, _latex in rows}
    i18n_current = i18n.current
    try:
        i18n.current = lambda: "fa"   # as in a Persian session
        shown = {h: vocabulary.derivation_title(h) for h in heads}
    finally:
        i18n.current = i18n_current
    english = [h for h, t in shown.items() if not ARABIC.search(t)]
    assert not english, english
    assert fa("Hamiltonian") == "تابع همیلتونین"


def test_outside_a_streamlit_run_everything_is_english():
    assert i18n.current() == "en"
    assert i18n._("Single solve") == "Single solve"
    assert i18n.ltr("5 kg") == "5 kg" and i18n.chart_text("costate") == "costate"
    assert i18n.tr_for("fa")("Single solve") == "حل تکی"


def test_terms_are_the_papers(catalog):
    """The glossary's terms, taken from the paper, are the catalog's."""
    fa = i18n.tr_for("fa")
    assert fa("costate") == "شبه‌حالت"
    assert fa("least effort") == "کمترین تلاش" and fa("least vibration") == "کمترین ارتعاشات"
    assert fa("Maximum payload") == "ماکزیمم ظرفیت حمل بار"
    assert "مسئلهٔ مقدار مرزی" in fa("BVP at this payload")
    assert "کنترل بهینه" in fa("Optimal control, ∂H/∂u = 0")
    assert "مفاصل انعطاف‌پذیر" in fa("Flexjoint: optimal motion of robot arms with flexible joints")
    glossary = (ROOT / "docs" / "GLOSSARY-fa.md").read_text(encoding="utf-8")
    for term in ("شبه‌حالت", "کمترین تلاش", "کمترین ارتعاشات", "کنترل بهینه", "مفصل انعطاف‌پذیر",
                 "ماکزیمم ظرفیت حمل بار دینامیکی", "مسئلهٔ مقدار مرزی"):
        assert term in glossary and term in catalog.header_comment


@pytest.fixture
def persian(monkeypatch):
    """The app's functions as in a Persian session."""
    monkeypatch.setattr(i18n, "current", lambda: "fa")


def test_an_error_is_translated_around_its_key_and_value(persian):
    exc = ScenarioError("arm.k[1]", -5.0, "> 0 and ≤ 1e+09 N·m/rad")
    assert exc.template == ScenarioError.TEMPLATE and exc.params["value"] == "-5"
    shown = re.sub(r"\\(.)", r"\1", text.error_text(exc)).replace("\u00a0", " ")  # escapes, no-break spaces
    assert "arm.k[1]" in shown and "-5" in shown and "1e+09 N·m/rad" in shown
    assert "مجاز نیست" in shown and " و " in shown                  # "is not allowed", "and"
    assert "not allowed" not in shown and " and " not in shown
    assert "\u2066" in shown                                           # keys and values as LTR islands


def test_an_error_written_out_by_its_caller_keeps_its_words_as_an_island(persian):
    exc = ScenarioError("file", "TOML", "", message="file is not a preset: x (y)")
    assert exc.template is None
    assert text.error_text(exc).endswith("\u2069")


def test_a_result_message_is_translated_by_its_status(persian):
    from flexjoint.solvers.solve import code_message
    shown = text.message_text(code_message(1), markdown=False)
    assert shown.startswith("همگرا نشد") and "solver.max" in shown and "mesh cap" not in shown
    assert "پیش از آن‌که" in shown
    odd = text.message_text("converged: 412 nodes, residual 3e-4", markdown=False).replace("\u00a0", " ")
    assert odd.startswith("همگرا شد") and "412 nodes" in odd          # an unknown detail as it is


def test_in_english_errors_and_messages_read_as_the_core_wrote_them():
    exc = ScenarioError("payload.mass", 2000.0, "≥ 0 and ≤ 1000 kg")
    # the field as the editors label it in bold, then the core's message, which names the key
    assert re.sub(r"\\(.)", r"\1", text.error_text(exc)) == f"**payload (kg)**: {exc}"
    assert text.message_text("converged: fine", markdown=False) == "converged: fine"


def test_charts_take_a_translator_and_stay_english_by_default():
    from flexjoint.files import charts
    from flexjoint.status import Status
    from flexjoint.studies.payload import PayloadResult, SearchStep
    steps = [SearchStep(index=i, payload=p, step=1.0, status=Status.CONVERGED, code=0, message="m",
                        end_error=0.0, nodes=10, wall_time=0.1) for i, p in enumerate((0.5, 1.0))]
    result = PayloadResult(method="paper", status=Status.CONVERGED, payload=1.0, message="converged",
                           history=steps)
    english = charts.search_history(result).to_dict()
    assert english["title"]["text"] == "Maximum-payload search: payload tried at each step"
    persian = charts.search_history(result, tr=i18n.tr_for("fa")).to_dict()
    assert persian["title"]["text"] == "جست‌وجوی ماکزیمم ظرفیت حمل بار: بار آزموده‌شده در هر گام"
    values = [d for ds in persian["datasets"].values() for d in ds]
    assert {d["outcome"] for d in values if "outcome" in d} == {"همگرا شد"}
    assert "found: 1.00 kg" not in str(values) and "1.00 kg" in str(values)


def test_a_chart_title_of_parameters_only_reads_right_to_left(persian):
    from flexjoint.files import charts
    assert i18n.chart_text("{figure} — {title}").startswith("\u2067\u200f")
    title = charts.time_series({}, "deflection", 1, tr=i18n.chart_text).to_dict()["title"]
    title = title if isinstance(title, str) else title["text"]
    assert title.startswith("\u2067\u200f\u2067شکل 5")        # the whole title is one RTL isolate


def test_a_search_message_with_numbers_is_translated_around_them(persian):
    from flexjoint.solvers.solve import code_message
    detail = (f"the step fell below e = 0.01 kg: the solver converges at 10.617 kg; the last failure was "
              f"at 10.625 kg ({code_message(1)})")
    shown = text.message_text(f"converged: {detail}", markdown=False).replace("\u00a0", " ")
    assert shown.startswith("همگرا شد: گام از") and "\u206610.617 kg\u2069" in shown
    assert "mesh cap" not in shown and "پیش از آن‌که" in shown          # the nested message too
    robust = text.message_text("converged: the maximum lies in [12.0397, 12.0441] kg (certified gap "
                               "0.036% ≤ 0.100%)", markdown=False).replace("\u00a0", " ")
    assert "\u2066[12.0397, 12.0441] kg\u2069" in robust and "maximum lies" not in robust


def test_a_persian_chart_title_keeps_its_numbers_and_units_left_to_right(persian):
    label = i18n.chart_text("found: {payload}").format(payload="1.50 kg")
    assert label == "\u2067یافته‌شده: \u20661.50 kg\u2069\u2069"
    nested = i18n.chart_text("joint {joint}: {what}").format(joint=1, what=i18n.chart_text("deflection"))
    assert "\u20661\u2069" in nested and "\u2067انحراف\u2069" in nested   # a translated word stays RTL


def test_the_moving_arms_deflection_reads_in_persian(catalog):
    """The moving arm's colour bar, its help and its caption say |deflection| in Persian (it stayed
    English, as a left-to-right island, issue 26.10)."""
    from flexjoint.files.animation import arm_figure
    from flexjoint.solvers.solve import solve
    from flexjoint.files.presets import load_preset

    texts = [m for m in catalog if m.id and "|deflection|" in str(m.id)]
    assert len(texts) >= 3
    for m in texts:
        assert "deflection" not in m.string and "|انحراف|" in m.string, m.string
    fa = i18n.tr_for("fa")
    fig = arm_figure(solve(load_preset("table1_base")), tr=lambda s: i18n.rtl(fa(s)))
    bar = next(t for t in fig.data if t.marker.showscale).marker.colorbar.title.text
    assert "انحراف" in bar and "deflection" not in bar
