"""Real-browser test: the app served by ``streamlit run`` on localhost, driven by Playwright
with Debian's Chromium.  Opens every page, runs a single solve on the default preset, checks
that a chart rendered and that the CSV download has the expected columns, and saves
screenshots into ``artifacts/``.
"""
from __future__ import annotations

import csv
import io
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
PAGES = [("", "Flexjoint"), ("derivation", "Model derivation"), ("single_solve", "Single solve"),
         ("max_payload", "Maximum payload"), ("stiffness", "Stiffness study")]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(),
                       reason=f"{CHROMIUM} is missing (install Debian's chromium package)"),
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``streamlit run app.py`` on a free localhost port; yields the base URL."""
    port = free_port()
    env = dict(os.environ, FLEXJOINT_USER_PRESETS=str(tmp_path_factory.mktemp("presets")))
    log = open(tmp_path_factory.mktemp("log") / "streamlit.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "streamlit", "run", "app.py", "--server.headless", "true",
         "--server.port", str(port), "--server.address", "127.0.0.1",
         "--browser.gatherUsageStats", "false"],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                if urllib.request.urlopen(url + "/_stcore/health", timeout=2).read() == b"ok":
                    break
            except OSError:
                time.sleep(0.3)
        else:
            pytest.fail("the Streamlit server did not start")
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


@pytest.fixture(scope="module")
def page():
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        context = browser.new_context(viewport={"width": 1400, "height": 1000},
                                      accept_downloads=True)
        pg = context.new_page()
        pg.errors = []      # the page's uncaught errors (e.g. Streamlit's own, before a blank page)
        pg.on("pageerror", lambda e: pg.errors.append(str(e)))
        yield pg
        context.close()
        browser.close()


def artifact(name: str) -> Path:
    folder = ROOT / "artifacts"
    folder.mkdir(exist_ok=True)
    return folder / name


@pytest.mark.slow
def test_every_page_opens_under_the_router(server, page):
    for path, title in PAGES:
        page.goto(f"{server}/{path}")
        page.wait_for_selector(f"h1:has-text('{title}')", timeout=60_000)
        # the router's sidebar: page links and the preset picker
        page.wait_for_selector("[data-testid=stSidebar] [data-testid=stSelectbox]",
                               timeout=30_000)
        assert page.locator("[data-testid=stException]").count() == 0
        page.screenshot(path=str(artifact(f"browser_{path or 'home'}.png")))


@pytest.mark.slow
def test_single_solve_draws_charts_and_downloads_csv(server, page):
    page.goto(f"{server}/single_solve")
    page.wait_for_selector("h1:has-text('Single solve')", timeout=60_000)
    page.get_by_role("button", name="Solve", exact=True).click()
    page.wait_for_selector(".vega-embed canvas, .vega-embed svg", timeout=180_000)
    assert page.locator("[data-testid=stException]").count() == 0
    assert page.get_by_text("converged: the collocation residual").count() >= 1
    assert page.locator(".vega-embed").count() >= 10
    # the arm's time slider is a browser-side input of the chart (no server round trip)
    slider = page.locator(".vega-embed .vega-bindings input[type=range]")
    assert slider.count() == 1
    arm = page.locator(".vega-embed", has=page.locator(".vega-bindings input[type=range]"))
    slider.scroll_into_view_if_needed()
    slider.evaluate("e => { e.value = 0.5; e.dispatchEvent(new Event('input', {bubbles: true})); }")
    page.wait_for_function(
        "el => [...el.querySelectorAll('text')].some(t => t.textContent === 't = 0.50 s')",
        arg=arm.element_handle(), timeout=10_000)
    arm.screenshot(path=str(artifact("browser_arm_at_half_time.png")))
    with page.expect_download(timeout=60_000) as info:
        page.get_by_role("button", name="CSV: least effort (all time series)").click()
    text = Path(info.value.path()).read_text(encoding="utf-8")
    header = next(csv.reader(io.StringIO(text)))
    for col in ["t"] + [f"x{i}" for i in range(1, 9)] + ["u1", "u2"]:
        assert col in header
    assert len(text.splitlines()) > 100
    page.locator(".vega-embed").first.scroll_into_view_if_needed()
    page.screenshot(path=str(artifact("browser_single_solve_solved.png")))


@pytest.mark.slow
def test_a_shared_link_opens_solved_and_the_arm_plays_in_the_browser(server, page):
    page.goto(f"{server}/single_solve?preset=case41b_least_vibration&payload.mass=3&arm.k=8000,8000")
    page.wait_for_selector("h1:has-text('Single solve')", timeout=60_000)
    # solved without a click: the page was opened from a link
    page.wait_for_selector(".js-plotly-plot", timeout=180_000)
    assert page.locator("[data-testid=stException]").count() == 0
    assert page.get_by_text("converged: the collocation residual").count() >= 1
    # the sidebar's copy-link box carries the changed keys
    page.get_by_text("Copy link to this scenario").click()
    code = page.locator("[data-testid=stSidebar] code").first
    code.wait_for(timeout=10_000)
    url = code.inner_text()
    assert "preset=case41b_least_vibration" in url and "payload.mass=3.0" in url and "arm.k=8000.0,8000.0" in url
    assert url.startswith(server + "/single_solve?")
    # the moving arm: equal scales, and Play moves it in the browser (no rerun of the app)
    plot = page.locator(".js-plotly-plot").first
    plot.scroll_into_view_if_needed()
    ratio = plot.evaluate("el => { const l = el._fullLayout; "
                          "return (l.xaxis._length / (l.xaxis.range[1] - l.xaxis.range[0])) / "
                          "(l.yaxis._length / (l.yaxis.range[1] - l.yaxis.range[0])); }")
    assert abs(ratio - 1) < 0.02
    tip = "el => { const d = el.data.find(t => t.mode === 'markers' && t.marker.symbol === 'square'); return d.x[0]; }"
    before = plot.evaluate(tip)
    plot.get_by_text("▶ 2×").click()
    page.wait_for_timeout(700)
    assert plot.evaluate(tip) != before
    # a frame only moves the traces: their widths, names and colour scale stay as first drawn
    kept = plot.evaluate("el => el.data.map(t => [t.name, t.mode, t.line && t.line.width, "
                         "t.marker && t.marker.colorscale ? 1 : 0])")
    assert any(mode == "lines" and width == 9 for _name, mode, width, _s in kept)
    assert any(name == "motors" and scale for name, _m, _w, scale in kept)
    plot.screenshot(path=str(artifact("browser_arm_playing.png")))


@pytest.mark.slow
def test_on_a_phone_the_sidebar_starts_closed_and_the_page_fits(server, page):
    phone = page.context.browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True,
                                             has_touch=True)
    try:
        small = phone.new_page()
        small.goto(f"{server}/single_solve?preset=case41a_least_effort")
        small.wait_for_selector(".vega-embed", timeout=180_000)   # opened from a link: solved at once
        box = small.locator("[data-testid=stSidebar]").bounding_box()
        assert small.locator("[data-testid=stSidebar]").get_attribute("aria-expanded") != "true"
        assert box is None or box["x"] + box["width"] <= 1          # closed: off the screen
        assert small.evaluate("document.documentElement.scrollWidth") <= 390
        # every chart fits the screen: the time series, the arm and its path, the costates (opened:
        # their columns of two stack); and the moving arm with its play and pause buttons
        small.wait_for_function("document.querySelectorAll('.vega-embed').length >= 12", timeout=120_000)
        small.get_by_text("Costates x9 … x16").first.click()
        small.wait_for_function("document.querySelectorAll('.vega-embed').length >= 20", timeout=120_000)
        rights = small.evaluate("[...document.querySelectorAll('.vega-embed')].map(e => e.getBoundingClientRect().right)")
        assert len(rights) >= 20 and max(rights) <= 390, rights
        small.wait_for_selector(".js-plotly-plot .updatemenu-button", timeout=60_000)
        buttons = small.evaluate("[...document.querySelectorAll('.js-plotly-plot .updatemenu-button')]"
                                 ".map(e => e.getBoundingClientRect().right)")
        assert buttons and max(buttons) <= 390, buttons
        small.screenshot(path=str(artifact("browser_phone_single_solve.png")))
    finally:
        phone.close()


@pytest.mark.slow
def test_a_pinned_result_is_drawn_under_a_later_solve(server, page):
    """Compare (issue 13.4): pin a result under a label, change the payload, solve again — the pin's
    curve and label are on the charts and its column in the table."""
    page.goto(f"{server}/single_solve?preset=table1_base")
    page.wait_for_selector(".vega-embed svg", timeout=180_000)       # opened from a link: solved
    label = page.get_by_role("textbox", name="label (on the charts and in the table)")
    label.fill("before, 2 kg")
    label.press("Enter")
    page.get_by_role("button", name="Pin", exact=True).click()
    page.get_by_text("1 pinned result, drawn on the charts below:").wait_for(timeout=60_000)
    payload = page.get_by_role("textbox", name="payload (kg)")   # a text input (flexjoint/app/fields.py)
    payload.fill("5")      # (Enter would submit the form at once: the click below is the Solve)
    page.get_by_role("button", name="Solve", exact=True).click()
    page.get_by_text("payload.mass: 2 → 5").wait_for(timeout=180_000)
    page.wait_for_function(
        "() => [...document.querySelectorAll('.vega-embed svg text')]"
        ".filter(t => t.textContent === 'before, 2 kg').length >= 10", timeout=60_000)
    assert page.locator("[data-testid=stException]").count() == 0
    assert page.get_by_text("before, 2 kg (pinned)").count() >= 1          # the table's column
    chart = page.locator(".vega-embed").first
    chart.scroll_into_view_if_needed()
    chart.screenshot(path=str(artifact("browser_pinned_overlay.png")))


@pytest.mark.slow
def test_live_mode_slider_step_resolves_and_redraws_in_the_browser(server, page):
    """Live mode (issue 13.1): a slider step is solved at once (warm) and the figures follow."""
    page.goto(f"{server}/single_solve?preset=table1_base")
    page.wait_for_selector(".vega-embed svg", timeout=180_000)
    page.errors.clear()
    page.get_by_text("Live mode:").first.click()
    metric = "[...document.querySelectorAll('[data-testid=stMetric]')].find(e => e.innerText.includes('peak deflection, joint 1'))"
    try:
        page.wait_for_function(f"() => {metric} !== undefined && !document.querySelector('[data-testid=stStatusWidget]')",
                               timeout=120_000)
    except Exception:   # noqa: BLE001 - Playwright's timeout: say what the page says
        page.screenshot(path=str(artifact("live_mode_failed.png")))
        pytest.fail(f"live mode gave no answer in 120 s; the page's errors: {page.errors}")
    assert not page.errors, page.errors     # the blank page of "Cannot set a node at a delta path"
    before = page.evaluate(f"() => {metric}.innerText")
    slider = page.locator("[data-testid=stSlider] input").first      # the payload slider
    slider.focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")                               # 0.1 kg a step
    page.wait_for_function(f"(old) => {{ const m = {metric}; return m && m.innerText !== old"
                           " && !document.querySelector('[data-testid=stStatusWidget]'); }",
                           arg=before, timeout=60_000)
    assert page.locator("[data-testid=stException]").count() == 0 and not page.errors, page.errors
    assert sum(page.get_by_text(where).count() for where in ("(warm start)", "(solved before",
                                                               "(solved ahead")) >= 1
    assert page.locator(".vega-embed svg").count() >= 4            # deflections and torques, both joints
    # the sidebar and the link follow the sliders
    assert "payload.mass=2.3" in page.url
    side = page.locator("[data-testid=stSidebar]").inner_text()
    assert "payload: 2.3 kg" in side, side


#: The moving arm's plot square, its colour bar and the tool buttons against the title (px).
_ARM_GEOMETRY = """el => { const l = el._fullLayout, r = el.getBoundingClientRect();
  const box = s => { const b = el.querySelector(s).getBoundingClientRect(); return [b.left - r.left, b.top - r.top, b.right - r.left, b.bottom - r.top]; };
  return {side: Math.min(l.xaxis._length, l.yaxis._length), right: l.xaxis._offset + l.xaxis._length,
          bar: box('.colorbar'), toolbar: box('.modebar'), title: box('.gtitle'), bottom: r.bottom}; }"""


@pytest.mark.slow
def test_the_moving_arm_fills_its_space_at_every_size(server, page):
    """Issue 26.8: at 1920 × 1080 the arm was a 296 px square in a 1460 px figure, its colour bar
    1 000 px to its right; on a phone Plotly's tool buttons covered the title."""
    for (w, h), least in (((1920, 1080), 600), ((1280, 720), 330), ((390, 844), 190)):
        ctx = page.context.browser.new_context(viewport={"width": w, "height": h}, is_mobile=w < 500)
        try:
            small = ctx.new_page()
            small.goto(f"{server}/single_solve?preset=table1_base")
            small.wait_for_selector(".js-plotly-plot .updatemenu-button", timeout=180_000)
            plot = small.locator(".js-plotly-plot").first
            plot.scroll_into_view_if_needed()
            g = plot.evaluate(_ARM_GEOMETRY)
            assert g["side"] >= least, (w, g)                          # the square fills its figure
            assert 0 <= g["bar"][0] - g["right"] <= 60, (w, g)          # the colour bar beside the arm
            assert g["toolbar"][3] <= g["title"][1], (w, g)            # the tool buttons above the title
            assert plot.bounding_box()["height"] <= h, (w, g)           # the whole figure on the screen
            small.screenshot(path=str(artifact(f"browser_arm_{w}x{h}.png")))
        finally:
            ctx.close()
