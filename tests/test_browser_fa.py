"""Real-browser test of the Persian app (issue 14): every page opened with ``?lang=fa`` in Debian's
Chromium (headless, no font with Persian letters of its own beyond what the system has) is
right to left, its text is Persian outside equations, code, numbers, units and keys, its font
is Vazirmatn loaded from the app's own server, and nothing is requested from another server.
Screenshots at 1280×720 go to ``artifacts/fa_*.png``.

The server and the browser are started as in :mod:`test_browser`.
"""
from __future__ import annotations

import re

import pytest
from test_browser import CHROMIUM, CHROMIUM_ARGS, artifact, server  # noqa: F401 - the server fixture

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PAGES = [("", "Flexjoint: حرکت بهینهٔ"), ("derivation", "استخراج مدل"), ("single_solve", "حل تکی"),
         ("max_payload", "ماکزیمم ظرفیت حمل بار"), ("stiffness", "مطالعهٔ سفتی"),
         ("sweeps", "پیمایش‌ها و نقشه‌ها")]

#: Latin words a Persian page may show outside equations, code, keys and numbers with units:
#: names of programs, methods, file formats and people's software, units, symbols and the
#: switch's "English".
ALLOWED = {
    # names
    "Flexjoint", "sympy", "scipy", "IPOPT", "MATLAB", "LaTeX", "amsmath", "pdflatex", "Dask",
    "DC", "English", "Hermite", "Simpson", "flexjoint", "RMS", "NaN",
    # file formats
    "TOML", "CSV", "PNG", "SVG", "tex", "toml",
    # units
    "kg", "rad", "deg", "MiB", "s", "m", "N",
    # symbols of the paper that appear as words in labels
    "tf", "diag", "theta1", "theta3", "mp", "max", "dt", "PNG",
}
#: A symbol: a letter or two, optionally with digits or an index (x5, W1, tf, d11, J_r1, k1).
SYMBOL = re.compile(r"^[A-Za-z]{1,2}(_?[A-Za-z]?\d*)?'*$")

#: The visible text outside equations (KaTeX), code, citations, charts, tables of numbers and
#: inputs, with the left-to-right islands (U+2066 … U+2069: keys, numbers with units) removed.
TEXT_JS = """() => {
  const skip = 'code, pre, .katex, blockquote, .vega-embed, [data-testid="stDataFrame"], input, textarea,'
             + ' [data-testid="stSelectbox"] [data-baseweb="select"], [data-testid="stTooltipIcon"], [data-testid="stIconMaterial"], script, style';
  const out = [];
  for (const root of document.querySelectorAll('[data-testid="stMain"], [data-testid="stSidebar"]')) {
    const w = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
    let n;
    while ((n = w.nextNode())) {
      const el = n.parentElement;
      if (!el || el.closest(skip) || !el.getClientRects().length) continue;
      if (getComputedStyle(el).fontFamily.includes('Material')) continue;  // an icon's ligature name
      out.push(n.data);
    }
  }
  return out.join(' ');
}"""

STATE_JS = """() => {
  const main = document.querySelector('[data-testid="stMain"] [data-testid="stMarkdownContainer"] p')
            || document.querySelector('[data-testid="stMain"] h1');
  const side = document.querySelector('[data-testid="stSidebar"] [data-testid="stMarkdownContainer"]');
  const faces = [...document.fonts].filter(f => f.family.replace(/"/g, '') === 'Vazirmatn');
  const resources = performance.getEntriesByType('resource').map(r => r.name);
  return {main: getComputedStyle(main).direction, side: side ? getComputedStyle(side).direction : null,
          family: getComputedStyle(main).fontFamily,
          loaded: faces.filter(f => f.status === 'loaded').length,
          fontFiles: resources.filter(u => u.includes('Vazirmatn')),
          resources, origin: location.origin,
          persianInFont: document.fonts.check('16px Vazirmatn', 'ماکزیمم')};
}"""


#: Every left-to-right island (U+2066 … U+2069) on the page whose characters do not run left to
#: right on screen (a key, a unit or a number read backwards inside a Persian sentence).
ISLANDS_JS = """() => {
  const bad = []; let seen = 0;
  for (const root of document.querySelectorAll('[data-testid="stMain"], [data-testid="stSidebar"]')) {
  const w = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
  let n;
  while ((n = w.nextNode())) {
    if (!n.parentElement.getClientRects().length) continue;
    for (const m of n.data.matchAll(/\u2066([^\u2069]*)\u2069/g)) {
      seen++;
      const xs = [];
      for (let k = m.index + 1; k < m.index + 1 + m[1].length; k++) {
        if (n.data[k] === ' ' || n.data[k] === '\u00a0') continue;
        const r = document.createRange(); r.setStart(n, k); r.setEnd(n, k + 1);
        const b = r.getBoundingClientRect(); xs.push([b.x, b.y]);
      }
      for (let k = 1; k < xs.length; k++)
        if (Math.abs(xs[k][1] - xs[k - 1][1]) < 2 && xs[k][0] < xs[k - 1][0]) { bad.push(m[1]); break; }
    }
  }
  }
  return {seen, bad};
}"""


def latin_words(text: str) -> list[str]:
    text = re.sub("\u2066[^\u2069]*\u2069", " ", text)                 # LTR islands: keys, units, numbers
    words = re.findall(r"[A-Za-z][A-Za-z0-9_']*", text)
    return [w for w in words if w not in ALLOWED and not SYMBOL.match(w)]


@pytest.fixture(scope="module")
def page():
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        context = browser.new_context(viewport={"width": 1280, "height": 720}, accept_downloads=True)
        yield context.new_page()
        context.close()
        browser.close()


def _open(page, server, path, title):
    page.goto(f"{server}/{path}?lang=fa")
    page.wait_for_selector(f"h1:has-text('{title}')", timeout=60_000)
    if path == "derivation":
        # derived with sympy on a fresh server (about 10 s, more on a busy machine); then the
        # whole derivation on one page, so that every step's prose is read
        page.wait_for_selector("h2:has-text('۱. انرژی‌ها')", timeout=240_000)
        page.get_by_text("همهٔ گام‌ها", exact=True).click()
        page.wait_for_selector("h2:has-text('۹. بازوی صلب')", timeout=120_000)
    page.wait_for_timeout(800)


def test_every_page_in_persian_is_right_to_left_in_vazirmatn_from_this_server(server, page):  # noqa: F811
    leftovers = {}
    for path, title in PAGES:
        _open(page, server, path, title)
        assert page.locator("[data-testid=stException]").count() == 0
        state = page.evaluate(STATE_JS)
        assert state["main"] == "rtl" and state["side"] == "rtl", (path, state)
        assert "Vazirmatn" in state["family"] and state["loaded"] >= 1 and state["persianInFont"], state
        assert state["fontFiles"] and all(u.startswith(state["origin"] + "/app/static/fonts/")
                                          for u in state["fontFiles"]), state["fontFiles"]
        outside = [u for u in state["resources"] if not u.startswith((state["origin"], "data:", "blob:"))]
        assert not outside, outside
        islands = page.evaluate(ISLANDS_JS)
        assert islands["seen"] > 0 and not islands["bad"], (path, islands)
        words = latin_words(page.evaluate(TEXT_JS))
        if words:
            leftovers[path or "home"] = sorted(set(words))
        page.screenshot(path=str(artifact(f"fa_{path or 'home'}.png")))
    assert not leftovers, leftovers


def test_equations_and_code_stay_left_to_right(server, page):  # noqa: F811
    _open(page, server, "", PAGES[0][1])
    directions = page.evaluate("""() => [...document.querySelectorAll(
        '[data-testid="stMain"] code, [data-testid="stMain"] .katex')].map(e => getComputedStyle(e).direction)""")
    assert directions and set(directions) == {"ltr"}


def test_the_switch_keeps_the_choices_and_goes_into_the_link(server, page):  # noqa: F811
    page.goto(f"{server}/max_payload")
    page.wait_for_selector("h1:has-text('Maximum payload')", timeout=60_000)
    page.get_by_text("Robust: the feasibility limit", exact=False).click()
    assert page.get_by_role("radio", name=re.compile("^Robust")).is_checked()
    page.wait_for_timeout(800)
    page.locator("[data-testid=stSidebar]").get_by_text("فارسی", exact=True).click()
    page.wait_for_selector("h1:has-text('ماکزیمم ظرفیت حمل بار')", timeout=30_000)
    page.wait_for_function("() => location.search.includes('lang=fa')", timeout=10_000)
    page.wait_for_timeout(2000)
    robust = page.get_by_role("radio", name=re.compile("^مقاوم"))
    assert robust.count() == 1 and robust.is_checked()                  # the choice survived the switch
    page.goto(f"{server}/stiffness?lang=fa")                 # a new session from the link: Persian
    page.wait_for_selector("h1:has-text('مطالعهٔ سفتی')", timeout=60_000)


def test_a_persian_solve_draws_charts_with_persian_titles(server, page):  # noqa: F811
    _open(page, server, "single_solve", "حل تکی")
    page.get_by_role("button", name="حل", exact=True).click()
    page.wait_for_selector(".vega-embed svg, .vega-embed canvas", timeout=180_000)
    page.wait_for_timeout(1500)
    assert page.locator("[data-testid=stException]").count() == 0
    assert page.get_by_text("همگرا شد", exact=False).count() >= 1
    titles = page.evaluate("""() => [...document.querySelectorAll('.vega-embed text')]
        .map(t => [t.textContent, getComputedStyle(t).fontFamily || t.getAttribute('font-family')])""")
    persian = [t for t in titles if re.search("[\u0600-\u06ff]", t[0])]
    assert persian, titles[:10]
    assert all("Vazirmatn" in (family or "") for _text, family in persian), persian[:5]
    # titles, axis titles and legends in Persian: no Latin word outside symbols, units and keys
    # (tick labels are numbers; axis symbols such as "x5 = θ1 − θ2 (deg)" are symbols and units)
    words = sorted({w for text_, _family in titles for w in latin_words(text_)})
    assert not words, words
    page.locator(".vega-embed").first.scroll_into_view_if_needed()
    page.screenshot(path=str(artifact("fa_single_solve_solved.png")))
