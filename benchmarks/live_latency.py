"""Latency of the single-solve page in a real browser: a first Solve click, and live-mode slider steps.

    .venv/bin/python benchmarks/live_latency.py [--preset table1_base] [--solves 7] [--steps 20]

Starts ``streamlit run app.py`` (as ``benchmarks/app_paint.py`` does) and warms it: the page
opened once and one Solve (the workers started, the kernels loaded) — a *warm server*.  Then, in
Debian's Chromium:

1. **First Solve click → all charts.**  ``--solves`` times: a new browser context opens the page
   (a new session), the payload is set to a value not solved before, Solve is clicked, and the
   clock stops when every chart of the page is drawn (the Vega charts and the moving arm).
2. **Live slider step → charts redrawn.**  Live mode on, then ``--steps`` times the payload
   slider is moved one step (0.1 kg, by the arrow key) and the clock stops when the page shows
   the new position's peak deflection and its charts are drawn again.  Steps go up and then
   down, so the second half revisits positions solved before (the memory of the live solver).

Prints the median (p50) and the 95th percentile (p95) of each, beside the targets of issue 13
(first Solve ≤ 1 s p50; a slider step ≤ 0.3 s p50).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from app_paint import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402

TARGET_SOLVE, TARGET_STEP = 1.0, 0.3
#: charts on the single-solve page of a two-joint arm: Figs. 5-8 and link angles for both joints,
#: the arm scrubber and the tip path (Vega; the costates are drawn when opened), and the moving arm (Plotly)
VEGA_CHARTS = 12
#: a drawn Vega chart has a canvas or an svg in its embed
DRAWN = ".vega-embed canvas, .vega-embed svg"


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


def _all_charts(page, timeout=180_000) -> None:
    page.wait_for_function(
        f"() => document.querySelectorAll('{DRAWN}').length >= {VEGA_CHARTS} && "
        "document.querySelector('.js-plotly-plot .main-svg') !== null"
        " && !document.querySelector('[data-testid=stStatusWidget]')", timeout=timeout)


class Frames:
    """Times of the messages the page's websocket receives (for the breakdown of a click)."""

    def __init__(self, page):
        self.times: list[float] = []
        page.on("websocket", lambda ws: ws.on("framereceived", lambda _f: self.times.append(time.perf_counter())))

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """Seconds from ``t0`` to the first and to the last message received from ``t0`` to ``t1``."""
        after = [t - t0 for t in self.times if t0 < t <= t1]
        return (after[0], after[-1]) if after else (float("nan"), float("nan"))


#: per click: (first message, last message, all drawn) in seconds after the click
BREAKDOWN: dict[str, list[tuple[float, float, float]]] = {"solve": [], "step": []}


def first_solves(browser, url: str, preset: str, n: int) -> list[float]:
    out = []
    for i in range(n):
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        page = ctx.new_page()
        frames = Frames(page)
        page.goto(f"{url}/single_solve?preset={preset}")
        page.wait_for_selector(DRAWN, timeout=180_000)   # opened from a link: solved once
        _all_charts(page)
        box = page.locator("[data-testid=stNumberInput] input[aria-label=\"payload (kg)\"]").first
        box.fill(f"{1.0 + 0.137 * (i + 1):.3f}")          # a payload no one solved before
        before = _metric(page, "peak deflection |x5|")
        t0 = time.perf_counter()
        page.get_by_role("button", name="Solve", exact=True).click()
        _changed(page, "peak deflection |x5|", before)
        _all_charts(page)
        out.append(time.perf_counter() - t0)
        BREAKDOWN["solve"].append((*frames.between(t0, t0 + out[-1]), out[-1]))
        ctx.close()
    return out


def _metric(page, label: str) -> str:
    """The text of the metric whose label contains ``label`` ('' if none)."""
    return page.evaluate("(label) => { const m = [...document.querySelectorAll('[data-testid=stMetric]')]"
                         ".find(e => e.innerText.includes(label)); return m ? m.innerText : ''; }", label)


def _changed(page, label: str, old: str, timeout=120_000) -> None:
    """Wait until that metric shows another text and the script has finished."""
    page.wait_for_function(
        "([label, old]) => { const m = [...document.querySelectorAll('[data-testid=stMetric]')]"
        ".find(e => e.innerText.includes(label));"
        " return m && m.innerText !== old && !document.querySelector('[data-testid=stStatusWidget]'); }",
        arg=[label, old], timeout=timeout)


def live_steps(browser, url: str, preset: str, n: int) -> tuple[list[float], list[str]]:
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = ctx.new_page()
    frames = Frames(page)
    page.goto(f"{url}/single_solve?preset={preset}")
    page.wait_for_selector(DRAWN, timeout=180_000)
    page.get_by_text("Live mode:").first.click()
    page.wait_for_function("() => [...document.querySelectorAll('[data-testid=stMetric]')]"
                           ".some(e => e.innerText.includes('peak deflection, joint 1'))", timeout=120_000)
    slider = page.locator("[data-testid=stSlider] input").first   # the payload slider
    times, where = [], []
    for i in range(n):
        key = "ArrowRight" if i < n // 2 else "ArrowLeft"
        before = _metric(page, "peak deflection, joint 1")
        slider.focus()
        t0 = time.perf_counter()
        page.keyboard.press(key)
        _changed(page, "peak deflection, joint 1", before, timeout=60_000)
        page.wait_for_function(f"() => document.querySelectorAll('{DRAWN}').length >= 4", timeout=60_000)
        times.append(time.perf_counter() - t0)
        BREAKDOWN["step"].append((*frames.between(t0, t0 + times[-1]), times[-1]))
        where.append(page.locator("[data-testid=stAlert]").first.inner_text()[:60])
    ctx.close()
    return times, where


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="table1_base")
    ap.add_argument("--solves", type=int, default=7)
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as presets:
        proc, url = start_server(presets)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                first_solves(browser, url, args.preset, 1)      # warm-up: workers, kernels
                solves = first_solves(browser, url, args.preset, args.solves)
                steps, where = live_steps(browser, url, args.preset, args.steps)
                browser.close()
        finally:
            proc.terminate()
    print(f"preset {args.preset}, warm server, Chromium {CHROMIUM}")
    print(f"first Solve click -> all {VEGA_CHARTS} charts and the moving arm: p50 {statistics.median(solves):.2f} s, "
          f"p95 {pct(solves, 0.95):.2f} s (n = {len(solves)}; target p50 <= {TARGET_SOLVE} s)")
    print(f"live slider step -> charts redrawn: p50 {statistics.median(steps):.3f} s, p95 {pct(steps, 0.95):.3f} s "
          f"(n = {len(steps)}; target p50 <= {TARGET_STEP} s)")
    first, second = steps[: len(steps) // 2], steps[len(steps) // 2:]
    print(f"  new positions p50 {statistics.median(first):.3f} s; revisited (from memory) p50 "
          f"{statistics.median(second):.3f} s")
    for what, rows in (("first Solve", BREAKDOWN["solve"][1:]), ("slider step", BREAKDOWN["step"])):
        if rows:
            first, last, drawn = (statistics.median(r[i] for r in rows) for i in range(3))
            print(f"  {what}, p50 after the key or click: first message from the server {first:.3f} s, "
                  f"last {last:.3f} s, all drawn {drawn:.3f} s (browser after the last message {drawn - last:.3f} s)")
    print("  where the steps were solved: " + "; ".join(sorted(set(w.split('(')[-1].rstrip(')') for w in where))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
