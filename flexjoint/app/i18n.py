"""The app's languages: English (the source text) and Persian, with gettext catalogs.

Every text the app shows is written in English in the source and wrapped in :func:`_`
(``gettext``), :func:`ngettext` or, for texts defined before a language is known (module-level
tables), :func:`N_` (marks the text for extraction; translated where it is shown).  The catalogs:

=====================================================  ===========================================
``flexjoint/locale/flexjoint.pot``                     the template, extracted from the sources
                                                       (``python scripts/i18n.py extract``)
``flexjoint/locale/fa/LC_MESSAGES/flexjoint.po``       the Persian catalog, with the glossary in
                                                       its header (also ``docs/GLOSSARY-fa.md``)
=====================================================  ===========================================

Compiling: **lazily, at first use, in memory.**  The first text asked for in a language reads its
``.po`` with Babel (:mod:`babel.messages.pofile`), writes the compiled catalog into memory
(:mod:`babel.messages.mofile`) and keeps the :class:`gettext.GNUTranslations` for the life of
the process.  No ``.mo`` file is committed or built, so a fresh ``pip install -e .`` (and a
wheel, which ships the ``.po`` as package data) always runs on the catalog as it is in the
source tree, and nothing is written into the package folder.

The language of a session is ``st.session_state["fj.lang"]``: read from the link's ``lang``
parameter when the session starts (``?lang=fa``), changed by the switch in the sidebar
(:func:`language_switch`), written back into the link on every run (:func:`sync_link`).  English
is the default.  Outside a Streamlit run (the CLI, the tests of the core) every function here
answers in English.

Right to left: :func:`apply_direction` injects the app's fixed CSS for Persian (the page and the
sidebar right to left; equations, code, charts, number inputs left to right).  Inside a Persian
sentence, left-to-right islands (dotted keys, numbers with units, file names) are wrapped by
:func:`ltr` in Unicode isolates (U+2066 … U+2069), which read correctly wherever HTML cannot be
used (Markdown, widget labels, chart titles).
"""
from __future__ import annotations

import functools
import gettext as _gettext
import io
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["LANGUAGES", "DEFAULT", "RTL", "LOCALE_DIR", "DOMAIN", "N_", "_", "gettext", "ngettext",
           "current", "is_rtl", "translations", "catalog_path", "set_language", "init",
           "language_switch", "sync_link", "apply_direction", "ltr", "rtl", "chart_text",
           "labelled", "tr_for", "KEY"]

#: The languages of the app: code -> its own name (what the switch shows).
LANGUAGES = {"en": "English", "fa": "فارسی"}
#: The language of a new session without ``?lang=``.
DEFAULT = "en"
#: Languages written right to left.
RTL = frozenset({"fa"})
#: Session-state key of the session's language (and the link's parameter name is ``lang``).
KEY = "fj.lang"
_PARAM = "lang"
_PICKER = "fj.lang.picker"
#: Session-state key of the keys of the choice widgets whose labels are translated (:func:`labelled`).
_RELABELLED = "fj.lang.relabelled"
#: gettext domain and catalog folder.
DOMAIN = "flexjoint"
LOCALE_DIR = Path(__file__).resolve().parent.parent / "locale"

_LRI, _RLI, _PDI = "\u2066", "\u2067", "\u2069"
#: The right-to-left mark: a template of parameters only (``{figure} — {title}``) carries it in
#: its Persian form, so that it reads right to left (:func:`rtl`).
_RLM = "\u200f"
_ARABIC = re.compile(r"[\u0600-\u06FF\uFB50-\uFDFF\uFE70-\uFEFF]")


def N_(message: str) -> str:
    """Mark ``message`` for extraction without translating it (module-level tables)."""
    return message


def catalog_path(lang: str) -> Path:
    """The ``.po`` file of ``lang``."""
    return LOCALE_DIR / lang / "LC_MESSAGES" / f"{DOMAIN}.po"


@functools.lru_cache(maxsize=None)
def translations(lang: str) -> _gettext.NullTranslations:
    """The catalog of ``lang``, compiled from its ``.po`` in memory on first use (English, or a
    language without a catalog: the source texts)."""
    path = catalog_path(lang)
    if lang == DEFAULT or not path.exists():
        return _gettext.NullTranslations()
    from babel.messages.mofile import write_mo
    from babel.messages.pofile import read_po
    with path.open("rb") as f:
        catalog = read_po(f, locale=lang, domain=DOMAIN)
    buf = io.BytesIO()
    write_mo(buf, catalog, use_fuzzy=False)
    buf.seek(0)
    return _gettext.GNUTranslations(buf)


def _session() -> Any:
    """``st.session_state`` inside a Streamlit run, else None."""
    try:
        from streamlit.runtime.scriptrunner import get_script_run_ctx
        if get_script_run_ctx(suppress_warning=True) is None:
            return None
        import streamlit as st
        return st.session_state
    except Exception:  # noqa: BLE001 - no Streamlit (the core, the CLI): English
        return None


def current() -> str:
    """The session's language code (``"en"`` outside a Streamlit run)."""
    ss = _session()
    if ss is None:
        return DEFAULT
    lang = ss.get(KEY, DEFAULT)
    return lang if lang in LANGUAGES else DEFAULT


def is_rtl(lang: str | None = None) -> bool:
    """Whether ``lang`` (default: the session's) is written right to left."""
    return (lang or current()) in RTL


def gettext(message: str) -> str:
    """``message`` in the session's language."""
    if not message:
        return message
    return translations(current()).gettext(message)


_ = gettext


def ngettext(singular: str, plural: str, n: int) -> str:
    """The singular or plural form for ``n``, in the session's language."""
    return translations(current()).ngettext(singular, plural, n)


def labelled(options: Any, label: Callable[[Any], str] | None = None, *,
             key: str | None = None) -> Callable[[Any], str]:
    """A choice widget's ``format_func`` showing each of ``options`` by ``label`` (default: its
    translation), worked out now, in this run's language: Streamlit may call a format function
    again later, outside the run (its testing tool does), when the session's language is unknown.

    ``key``, the widget's key: the browser keeps a choice by its shown label, which a language
    switch changes; :func:`language_switch` gives such widgets their value again, so that the
    choice stays (and is shown) in the other language."""
    label = label or gettext
    shown = {option: label(option) for option in options}
    ss = _session()
    if key is not None and ss is not None:
        ss.setdefault(_RELABELLED, set()).add(key)
    return lambda option: shown.get(option, str(option))


def tr_for(lang: str) -> Callable[[str], str]:
    """A translator of one fixed language (for code that runs outside the session, e.g. tests)."""
    return translations(lang).gettext


#: Islands up to this many characters do not break over two lines (:func:`ltr`).
_NOWRAP = 24


def ltr(text: Any, nowrap: bool | None = None) -> str:
    """``text`` as a left-to-right island of a Persian sentence (a key, a number with its unit, a
    file name): wrapped in Unicode isolates when the session is right to left, as it is otherwise.
    ``nowrap``: its spaces do not break (an island split over two lines is read with its halves in
    each other's place, e.g. "tf = 1" at the end of a line and "s" at the start of the next);
    default: for islands of up to 24 characters."""
    text = str(text)
    if not text or not is_rtl():
        return text
    if nowrap is None:
        nowrap = len(text) <= _NOWRAP
    if nowrap:
        text = text.replace(" ", "\u00a0")
    return f"{_LRI}{text}{_PDI}"


def rtl(text: Any) -> str:
    """``text`` as a right-to-left isolate when it holds Persian letters or a right-to-left mark
    (for places whose base direction is left to right: chart titles and legends)."""
    text = str(text)
    if not (_ARABIC.search(text) or _RLM in text):
        return text
    return f"{_RLI}{text}{_PDI}"


class _ChartTemplate(str):
    """A chart's translated template whose ``format`` puts each Latin parameter (a number with its
    unit, a symbol, a key) in a left-to-right isolate, so that "5 kg" reads "5 kg" inside a Persian
    title; parameters with Persian letters (translated words) are left as they are."""

    def format(self, *args: Any, **kwargs: Any) -> str:  # noqa: A003 - str.format's name
        def island(value: Any) -> Any:
            text = str(value)
            return value if _ARABIC.search(text) or not text else f"{_LRI}{text}{_PDI}"
        return str.format(self, *map(island, args), **{k: island(v) for k, v in kwargs.items()})


def chart_text(message: str) -> str:
    """The translator the charts get (:mod:`flexjoint.files.charts` ``tr=``): the translation,
    as a right-to-left isolate when Persian (the charts' own direction stays left to right), whose
    Latin parameters become left-to-right isolates when it is formatted."""
    shown = rtl(gettext(message))
    return _ChartTemplate(shown) if is_rtl() and shown != message else shown


def set_language(lang: str) -> None:
    """Make ``lang`` the session's language (unknown codes are ignored)."""
    ss = _session()
    if ss is not None and lang in LANGUAGES:
        ss[KEY] = lang


def _link_lang() -> str | None:
    import streamlit as st
    value = st.query_params.get(_PARAM)
    value = value[0] if isinstance(value, list) and value else value
    return value if value in LANGUAGES else None


def init() -> None:
    """Once per session: the language from the link's ``lang`` parameter, else English."""
    ss = _session()
    if ss is None or KEY in ss:
        return
    try:
        lang = _link_lang()
    except Exception:  # noqa: BLE001 - a link that cannot be read: the default
        lang = None
    ss[KEY] = lang or DEFAULT


def sync_link() -> None:
    """Write the session's language into the link (``lang=fa``; ``lang=en`` only when the link
    already carries a language, so English links stay as they were)."""
    import streamlit as st
    lang = current()
    now = st.query_params.get(_PARAM)
    if now == lang:
        return
    if lang != DEFAULT or now is not None:
        st.query_params[_PARAM] = lang


def _on_switch() -> None:
    import streamlit as st
    ss = st.session_state
    set_language(ss.get(_PICKER, DEFAULT))
    # a choice is kept in the browser by its label: set each value again, so that the next run
    # sends it with its label in the new language (else the browser would show no choice)
    for key in ss.get(_RELABELLED, ()):
        if key in ss:
            ss[key] = ss[key]


def language_switch() -> None:
    """The language switch (the sidebar's first widget): English / فارسی."""
    import streamlit as st
    init()
    st.session_state[_PICKER] = current()
    st.radio("Language / زبان", list(LANGUAGES), key=_PICKER, format_func=LANGUAGES.get,
             horizontal=True, on_change=_on_switch, label_visibility="collapsed")


def apply_direction() -> None:
    """For a right-to-left language: the app's fixed CSS (no user text) that turns the page and the
    sidebar right to left and keeps equations, code, charts and number fields left to right."""
    if not is_rtl():
        return
    import streamlit as st
    st.html("""<style>
[data-testid="stMain"], [data-testid="stSidebar"], [data-testid="stHeader"],
[data-testid="stToast"], [data-testid="stDialog"], div[data-baseweb="popover"],
[data-testid="stTooltipContent"] { direction: rtl; }
[data-testid="stMarkdownContainer"], [data-testid="stCaptionContainer"],
[data-testid="stWidgetLabel"], [data-testid="stTable"], [data-testid="stMetric"],
[data-testid="stAlert"], [data-testid="stExpander"] summary, h1, h2, h3, h4, p, li, td, th, label {
  text-align: right; }
[data-testid="stMarkdownContainer"] ul, [data-testid="stMarkdownContainer"] ol {
  padding-right: 1.5em; padding-left: 0; }
blockquote { border-left: none !important; border-right: 0.2rem solid rgba(49, 51, 63, 0.2);
  padding-left: 0 !important; padding-right: 1rem; }
code, pre, kbd, .katex, .katex-display, [data-testid="stCode"], [data-testid="stCodeBlock"],
[data-testid="stVegaLiteChart"], [data-testid="stArrowVegaLiteChart"], .vega-embed,
[data-testid="stDataFrame"], input[type="number"] { direction: ltr; unicode-bidi: isolate; }
[data-testid="stCode"] pre, [data-testid="stCodeBlock"] pre { text-align: left; }
p code, li code, td code { white-space: nowrap !important; }
.katex-display { text-align: center; }
</style>""")
