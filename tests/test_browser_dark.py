"""Real-browser test of the two themes (issue 13.8): the app in Debian's Chromium with the browser
set to a dark (``color_scheme="dark"``) or a light colour scheme.

* The page follows the browser: a dark background in a dark browser, a white one in a light
  browser (``.streamlit/config.toml``: ``[theme.light]``, ``[theme.dark]``, no forced base).
* Every chart of the single-solve page is readable on it: every text of every Vega chart (titles,
  subtitles, axis and legend labels, the arm's clock) has a contrast of at least 4.5:1 with the
  chart's background, and its lines and points at least 3:1 (the grid is left out: it is meant
  to be faint); the same for the moving arm (Plotly): its text, its play buttons and the motors'
  rings.
* Streamlit's menu offers the theme choice, and after a switch there the charts' text follows at
  once (no rerun).

Screenshots go to ``artifacts/dark_*.png`` / ``artifacts/light_*.png``.  The server is started
as in :mod:`test_browser`.
"""
from __future__ import annotations

import pytest
from colour_contrast import contrast as _contrast
from colour_contrast import luminance as _luminance
from colour_contrast import rgb as _rgb
from test_browser import CHROMIUM, CHROMIUM_ARGS, artifact, server  # noqa: F401 - the server fixture

pytestmark = [pytest.mark.browser, pytest.mark.slow]


#: Per Vega chart: its background, every text's fill, every line's stroke and point's fill
#: (the marks of the data, legends' symbols; not the grid, ticks or domain), each with whether it is
#: a guide (a thin dashed line: the reach circle).
VEGA_JS = """() => [...document.querySelectorAll('.vega-embed')].map(e => {
  const svg = e.querySelector('svg');
  const paint = (sel, prop) => [...e.querySelectorAll(sel)].map(n => {
    const st = getComputedStyle(n);
    const guide = prop === 'stroke' && parseFloat(st.strokeWidth) <= 1 && st.strokeDasharray !== 'none';
    return [st[prop], n.textContent || '', (n.closest('g[class*=role]') || n).getAttribute('class'), guide];
  });
  return {background: svg ? getComputedStyle(svg).backgroundColor : null,
          texts: paint('text', 'fill'),
          lines: paint('g.role-mark.mark-line path, g.role-mark.mark-rule line', 'stroke'),
          points: paint('g.role-mark.mark-symbol path', 'fill')};
})"""

#: The moving arm (Plotly): its paper, its texts, its buttons, the motors' rings.
PLOTLY_JS = """() => [...document.querySelectorAll('.js-plotly-plot')].map(el => {
  // text drawn fully transparent (the slider's own step labels, hidden for the round times under
  // its rail) is seen by nobody: left out
  const texts = [...el.querySelectorAll('text')].filter(t => t.textContent.trim() && t.getClientRects().length)
    .filter(t => parseFloat(getComputedStyle(t).fillOpacity) > 0 && !/rgba\(.*, 0\)$/.test(getComputedStyle(t).fill))
    .map(t => [getComputedStyle(t).fill, t.textContent, t.closest('g[class]') ? t.closest('g[class]').getAttribute('class') : '']);
  const buttons = [...el.querySelectorAll('g.updatemenu-button')].map(b => [
      getComputedStyle(b.querySelector('rect')).fill, getComputedStyle(b.querySelector('text')).fill]);
  const motors = el.data.filter(t => t.name === 'motors').map(t => t.marker.line.color);
  return {paper: el._fullLayout.paper_bgcolor, texts, buttons, motors};
})"""

APP_BACKGROUND_JS = "() => getComputedStyle(document.querySelector('[data-testid=stApp]')).backgroundColor"


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _solved_page(browser, server, scheme: str):
    context = browser.new_context(viewport={"width": 1400, "height": 1000}, color_scheme=scheme)
    page = context.new_page()
    page.goto(f"{server}/single_solve")
    page.wait_for_selector("h1:has-text('Single solve')", timeout=60_000)
    page.get_by_role("button", name="Solve", exact=True).click()
    page.wait_for_selector(".js-plotly-plot", timeout=180_000)
    page.wait_for_function("document.querySelectorAll('.vega-embed svg').length >= 10", timeout=60_000)
    page.wait_for_timeout(1000)
    return context, page


def _unreadable_vega(charts: list[dict]) -> list[str]:
    """Every text below 4.5:1 and every line or point below 3:1 against its chart's background; a
    guide (a thin dashed line, like the grid meant to stay in the background) below 1.5:1."""
    bad = []
    for i, chart in enumerate(charts):
        bg = chart["background"]
        for kind, floor in (("texts", 4.5), ("lines", 3.0), ("points", 3.0)):
            for colour, text, role, guide in chart[kind]:
                if _rgb(colour) is None:
                    continue
                c = _contrast(colour, bg)
                if c < (1.5 if guide else floor):
                    bad.append(f"chart {i} {kind[:-1]} {text!r} ({role}): {colour} on {bg}, {c:.2f}:1")
    return bad


@pytest.mark.parametrize("scheme", ["dark", "light"])
def test_the_page_and_every_chart_follow_the_browsers_scheme(browser, server, scheme):
    context, page = _solved_page(browser, server, scheme)
    try:
        background = page.evaluate(APP_BACKGROUND_JS)
        if scheme == "dark":
            assert _luminance(background) < 0.02, background
        else:
            assert _luminance(background) > 0.9, background
        charts = page.evaluate(VEGA_JS)
        assert len(charts) >= 10
        for chart in charts:     # each chart is drawn on the page's own background
            assert _contrast(chart["background"], background) < 1.1, (chart["background"], background)
        axis_labels = [colour for chart in charts for colour, _, role, _ in chart["texts"] if "axis-label" in role]
        assert axis_labels and all(_contrast(c, background) >= 4.5 for c in axis_labels)
        if scheme == "dark":     # light text on the dark page
            assert min(_luminance(c) for c in axis_labels) > 0.6
        assert not _unreadable_vega(charts), "\n".join(_unreadable_vega(charts)[:20])
        # the moving arm
        for arm in page.evaluate(PLOTLY_JS):
            paper = arm["paper"]
            assert _contrast(paper, background) < 1.1, (paper, background)
            low = [(c, t) for c, t, _ in arm["texts"] if _contrast(c, paper) < 4.5]
            assert arm["texts"] and not low, low
            # the slider's readout of the time is seen (it inherited the hidden labels' transparent font)
            assert any(t.startswith("t = ") for _, t, _ in arm["texts"]), arm["texts"]
            assert arm["buttons"] and all(_contrast(text, rect) >= 4.5 for rect, text in arm["buttons"]), arm["buttons"]
            assert arm["motors"] and all(_contrast(c, paper) >= 3 for c in arm["motors"]), arm["motors"]
        page.locator(".vega-embed").first.scroll_into_view_if_needed()
        page.screenshot(path=str(artifact(f"{scheme}_single_solve_charts.png")))
        page.locator(".js-plotly-plot").first.scroll_into_view_if_needed()
        page.screenshot(path=str(artifact(f"{scheme}_single_solve_arm.png")))
    finally:
        context.close()


def test_the_menu_switches_the_theme_and_the_charts_text_follows_at_once(browser, server):
    """A light browser, Dark chosen in Streamlit's menu: the page and the charts' text turn at once
    (a switch does not rerun the app; Streamlit fills the text colours the spec leaves to it)."""
    context, page = _solved_page(browser, server, "light")
    try:
        page.locator("[data-testid=stMainMenu]").click()
        for choice in ("System", "Light", "Dark"):
            assert page.locator(f"[data-testid=stMainMenuItem-theme-{choice}]").count() == 1, choice
        page.locator("[data-testid=stMainMenuItem-theme-Dark]").click()
        page.wait_for_function(f"({APP_BACKGROUND_JS})() === 'rgb(14, 17, 23)'", timeout=10_000)
        page.wait_for_timeout(1000)
        charts = page.evaluate(VEGA_JS)
        background = page.evaluate(APP_BACKGROUND_JS)
        for chart in charts:
            assert _contrast(chart["background"], background) < 1.1
            texts = [(c, t) for c, t, role, _ in chart["texts"]
                     if _rgb(c) and ("axis" in role or "title" in role or "legend" in role)]
            assert texts and all(_contrast(c, background) >= 4.5 for c, _ in texts), texts
    finally:
        context.close()
