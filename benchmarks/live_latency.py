"""Latency of the single-solve page in a real browser: a first Solve click, and live-mode slider steps.

    .venv/bin/python benchmarks/live_latency.py [--preset table1_base] [--solves 9] [--steps 20] [--rounds 3]
    git worktree add /tmp/before <commit>
    .venv/bin/python benchmarks/live_latency.py --against /tmp/before     # A/B in one run, with ratios

Starts ``streamlit run app.py`` (as ``benchmarks/app_paint.py`` does) and warms it: the page
opened once and one Solve (the workers started, the kernels loaded), and the derivation page opened
once (the sympy derivation a server starts in the background is done) — a *warm server*.  Then,
in Debian's Chromium:

1. **First Solve click → all charts.**  ``--solves`` times: a new browser context opens the page
   (a new session), the payload is set to a value not solved before, Solve is clicked, and the
   clock stops when every chart of the page is drawn (the Vega charts and the moving arm).
2. **Live slider step → charts redrawn.**  Live mode on, then ``--steps`` times the payload
   slider is moved one step (0.1 kg, by the arrow key) and the clock stops when the page shows
   the new position's peak deflection and its charts are drawn again.  Steps go up and then
   down, so the second half revisits positions solved before (the memory of the live solver).
   A step comes once the page has rested for 0.4 s (see :data:`QUIET_MS`): time in which the
   server solves the slider's next position either way ahead (``LiveSolver.prefetch``), so the
   steps up are mostly answered from that, and the summary says where each step was solved.

Each time runs on the page's own clock (``performance.now()``): from the click or key press as
the page receives it to the moment the page shows the new result and has drawn it: the later of
the moment the result's text shows and the end of the page's last long animation frame or long
task (50 ms or more of scripts, style, layout and paint, as Chromium reports them) before it rests
for 0.4 s.  Playwright's own work
before it dispatches a click (it waits until the button is visible, stable and not covered,
tens of ms on a busy page) is not the app's latency; its median is printed apart.

Prints the median (p50) and the 95th percentile (p95) of each, beside the targets of issue 13
(first Solve ≤ 1 s p50; a slider step ≤ 0.3 s p50), and where the time went: from the page's
websocket, when the first and the last message of the server came after the click, and how long
the browser drew after the last.  The measurements run in ``--rounds`` rounds (each round's slider
steps start from another payload, so that its first half is new to the server).  With
``--against`` a second checkout is served too, and the rounds take the two in turn (the machine's
load falls on both alike); the ratios of their p50s close the report.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from app_paint import CHROMIUM, CHROMIUM_ARGS, ROOT, start_server  # noqa: E402

TARGET_SOLVE, TARGET_STEP = 1.0, 0.3
#: charts on the single-solve page of a two-joint arm: Figs. 5-8 and link angles for both joints,
#: the arm scrubber and the tip path (Vega; the costates are drawn when opened), and the moving arm (Plotly)
VEGA_CHARTS = 12
#: a drawn Vega chart has a canvas or an svg in its embed
DRAWN = ".vega-embed canvas, .vega-embed svg"


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


#: the page's clock at the visitor's last press of a pointer or a key, as the page receives it
INPUT_CLOCK = """
window.__fjInput = null;
for (const type of ['pointerdown', 'keydown'])
  document.addEventListener(type, () => { window.__fjInput = performance.now(); }, true);
// the end of the page's last long piece of work: its long animation frames (a frame of 50 ms or
// more: scripts, style, layout and paint) and long tasks (the same for a task), as the browser
// reports them, and any canvas cleared for a new picture; cheap, unlike watching every change of
// the page's elements (which cost the page a fifth more work)
window.__fjDrawn = 0;
const drawn = (t) => { window.__fjDrawn = Math.max(window.__fjDrawn, t); };
const types = PerformanceObserver.supportedEntryTypes || [];
for (const type of ['long-animation-frame', 'longtask'])
  if (types.includes(type))
    new PerformanceObserver((list) => { for (const e of list.getEntries()) drawn(e.startTime + e.duration); })
      .observe({type, buffered: false});
const clear = CanvasRenderingContext2D.prototype.clearRect;
CanvasRenderingContext2D.prototype.clearRect = function (...args) { drawn(performance.now()); return clear.apply(this, args); };
"""
#: how long the page must draw nothing more before the last drawing counts as the end (ms)
QUIET_MS = 400
ALL_CHARTS = (f"document.querySelectorAll('{DRAWN}').length >= {VEGA_CHARTS} && "
              "document.querySelector('.js-plotly-plot .main-svg') !== null"
              " && !document.querySelector('[data-testid=stStatusWidget]')")
#: the text of the metric whose label contains ``label`` ('' if none), in the page: its
#: ``textContent``, which needs no layout (``innerText`` does: asked at every animation frame while
#: the page is rebuilt, it made the page lay itself out each time, work no visitor causes)
METRIC = ("((label) => { const m = [...document.querySelectorAll('[data-testid=stMetric]')]"
          ".find(e => e.textContent.includes(label)); return m ? m.textContent : ''; })")


def _new_context(browser):
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    ctx.add_init_script(INPUT_CLOCK)
    return ctx


def _wait_until(page, condition: str, arg=None, timeout=180_000) -> float:
    """Wait until the JavaScript expression ``condition`` (of ``arg``) holds and then the page has
    drawn nothing for :data:`QUIET_MS`; returns the seconds on the page's clock from the last
    pointer or key press to the later of the moment it held and the page's last drawing (a chart
    that takes its new data after the text changed is counted in)."""
    held = page.wait_for_function(
        f"(arg) => ({condition}) ? performance.now() : false", arg=arg, timeout=timeout,
        polling="raf").json_value()
    page.wait_for_function(f"() => performance.now() - window.__fjDrawn > {QUIET_MS}", timeout=timeout,
                           polling=50)
    pressed, drawn = page.evaluate("() => [window.__fjInput, window.__fjDrawn]")
    return (max(held, drawn) - pressed) / 1000.0


def _all_charts(page, timeout=180_000) -> None:
    page.wait_for_function(f"() => {ALL_CHARTS}", timeout=timeout)


class Frames:
    """Times of the messages the page's websocket receives (for the breakdown of a click)."""

    def __init__(self, page):
        self.times: list[float] = []
        page.on("websocket", lambda ws: ws.on("framereceived", lambda _f: self.times.append(time.perf_counter())))

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """Seconds from ``t0`` to the first and to the last message received from ``t0`` to ``t1``."""
        after = [t - t0 for t in self.times if t0 < t <= t1]
        return (after[0], after[-1]) if after else (float("nan"), float("nan"))


def _log() -> dict[str, list]:
    """Per click: (first message, last message) in seconds after Playwright was told to click, the
    time on the page's clock (all drawn), and Playwright's own time before the click."""
    return {"solve": [], "step": []}


def first_solves(browser, url: str, preset: str, n: int, start: int = 0, log: dict | None = None) -> list[float]:
    """``n`` first Solve clicks (the ``start + 1``-th … ``start + n``-th payload of a series, 1.137 kg
    and up by 0.137 kg, that no one solved before)."""
    log = _log() if log is None else log
    out = []
    for i in range(start, start + n):
        ctx = _new_context(browser)
        page = ctx.new_page()
        frames = Frames(page)
        page.goto(f"{url}/single_solve?preset={preset}")
        page.wait_for_selector(DRAWN, timeout=180_000)   # opened from a link: solved once
        _all_charts(page)
        # the payload field: a text field now, a number field in checkouts before the text fields (so
        # that --against can measure those too)
        box = page.locator("[data-testid=stTextInput] input[aria-label=\"payload (kg)\"], "
                           "[data-testid=stNumberInput] input[aria-label=\"payload (kg)\"]").first
        box.fill(f"{1.0 + 0.137 * (i + 1):.3f}")          # a payload no one solved before
        label = "peak deflection |x5|"
        before = _metric(page, label)
        t0 = time.perf_counter()
        page.get_by_role("button", name="Solve", exact=True).click()
        # the cheap checks first: while the server still runs, the metric is not even looked at
        out.append(_wait_until(page, f"{ALL_CHARTS} && {METRIC}(arg[0]) !== arg[1]", arg=[label, before]))
        log["solve"].append((*frames.between(t0, time.perf_counter()), out[-1], _harness(page, t0)))
        ctx.close()
    return out


def _harness(page, t0: float) -> float:
    """Seconds from ``t0`` (just before Playwright was told to click or press) to the press as the
    page received it: Playwright's own work, not the app's."""
    since = page.evaluate("() => performance.now() - window.__fjInput") / 1000.0
    return max(0.0, time.perf_counter() - t0 - since)


def _metric(page, label: str) -> str:
    """The text of the metric whose label contains ``label`` ('' if none)."""
    return page.evaluate(f"(label) => {METRIC}(label)", label)


def live_steps(browser, url: str, preset: str, n: int, payload: float | None = None,
               log: dict | None = None) -> tuple[list[float], list[str]]:
    """``n`` slider steps in live mode, from the preset (its payload set to ``payload`` if given:
    another series of positions)."""
    log = _log() if log is None else log
    ctx = _new_context(browser)
    page = ctx.new_page()
    frames = Frames(page)
    page.goto(f"{url}/single_solve?preset={preset}" + (f"&payload.mass={payload:g}" if payload is not None else ""))
    page.wait_for_selector(DRAWN, timeout=180_000)
    page.get_by_text("Live mode:").first.click()
    page.wait_for_function("() => [...document.querySelectorAll('[data-testid=stMetric]')]"
                           ".some(e => e.innerText.includes('peak deflection, joint 1'))", timeout=120_000)
    slider = page.locator("[data-testid=stSlider] input").first   # the payload slider
    times, where = [], []
    for i in range(n):
        key = "ArrowRight" if i < n // 2 else "ArrowLeft"
        label = "peak deflection, joint 1"
        before = _metric(page, label)
        slider.focus()
        t0 = time.perf_counter()
        page.keyboard.press(key)
        times.append(_wait_until(
            page, f"!document.querySelector('[data-testid=stStatusWidget]') && {METRIC}(arg[0]) !== arg[1]"
                  f" && document.querySelectorAll('{DRAWN}').length >= 4", arg=[label, before], timeout=60_000))
        log["step"].append((*frames.between(t0, time.perf_counter()), times[-1], _harness(page, t0)))
        where.append(page.locator("[data-testid=stAlert]").first.inner_text()[:120])
    ctx.close()
    return times, where


def warm_derivation(browser, url: str) -> None:
    """Open the derivation page and wait for its last element: the server's start-up derivation
    (sympy, in a background thread of the server, 10-20 s) is done and no longer competes with
    the measured runs for the server's interpreter."""
    ctx = _new_context(browser)
    page = ctx.new_page()
    page.goto(f"{url}/derivation")
    page.wait_for_selector("text=Next step", timeout=300_000)
    ctx.close()


def report(name: str, solves: list[float], steps: list[float], halves: list[tuple[list[float], list[float]]],
           log: dict, where: list[str]) -> None:
    print(f"{name}:")
    print(f"  first Solve click -> all {VEGA_CHARTS} charts and the moving arm: p50 {statistics.median(solves):.3f} s, "
          f"p95 {pct(solves, 0.95):.3f} s (n = {len(solves)}; target p50 <= {TARGET_SOLVE} s)")
    print(f"  live slider step -> charts redrawn: p50 {statistics.median(steps):.3f} s, p95 {pct(steps, 0.95):.3f} s "
          f"(n = {len(steps)}; target p50 <= {TARGET_STEP} s)")
    new = [t for a, _b in halves for t in a]
    old = [t for _a, b in halves for t in b]
    print(f"    steps up (positions new to the session) p50 {statistics.median(new):.3f} s; "
          f"steps back down (revisited) p50 {statistics.median(old):.3f} s")
    for what, rows in (("first Solve", log["solve"]), ("slider step", log["step"])):
        if rows:
            harness = statistics.median(r[3] for r in rows)
            first, last = (statistics.median(r[i] - r[3] for r in rows) for i in range(2))
            drawn = statistics.median(r[2] for r in rows)
            print(f"    {what}, p50 after the key or click: first message from the server {first:.3f} s, "
                  f"last {last:.3f} s, all drawn {drawn:.3f} s (browser after the last message {drawn - last:.3f} s); "
                  f"Playwright's own time before the click {harness:.3f} s (not counted)")
    kinds = [w.split('(')[-1].rstrip(')') for w in where]
    print("    where the steps were solved: " + "; ".join(f"{k} {kinds.count(k)}" for k in sorted(set(kinds))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="table1_base")
    ap.add_argument("--solves", type=int, default=9, help="first Solve clicks per checkout")
    ap.add_argument("--steps", type=int, default=20, help="slider steps per checkout")
    ap.add_argument("--rounds", type=int, default=3, help="rounds, each checkout in turn")
    ap.add_argument("--against", type=Path, default=None,
                    help="another checkout (e.g. a git worktree of an earlier commit), measured in the "
                         "same run, round by round in turn with this one; prints the ratios")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    trees = {"this checkout": ROOT} | ({f"against {args.against}": args.against.resolve()} if args.against else {})
    per_round_solves = max(1, math.ceil(args.solves / args.rounds))
    per_round_steps = max(2, 2 * math.ceil(args.steps / args.rounds / 2))
    results = {name: {"solves": [], "steps": [], "halves": [], "where": [], "log": _log()} for name in trees}
    with tempfile.TemporaryDirectory() as presets, sync_playwright() as p:
        servers = {}
        try:
            for name, root in trees.items():
                servers[name] = start_server(presets, root)
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            for name, (_proc, url) in servers.items():
                first_solves(browser, url, args.preset, 1, start=40)        # warm-up: workers, kernels
                warm_derivation(browser, url)
            for r in range(args.rounds):
                order = list(servers.items())
                for name, (_proc, url) in (order if r % 2 == 0 else order[::-1]):
                    res = results[name]
                    res["solves"] += first_solves(browser, url, args.preset, per_round_solves,
                                                  start=r * per_round_solves, log=res["log"])
                    print(f"round {r + 1}: {name}", flush=True)
                    steps, where = live_steps(browser, url, args.preset, per_round_steps,
                                              payload=2.0 + 1.0 * r, log=res["log"])
                    res["steps"] += steps
                    res["halves"].append((steps[: len(steps) // 2], steps[len(steps) // 2:]))
                    res["where"] += where
            browser.close()
        finally:
            for proc, _url in servers.values():
                proc.terminate()
    print(f"preset {args.preset}, warm servers, Chromium {CHROMIUM}, {args.rounds} rounds")
    for name, res in results.items():
        report(name, res["solves"], res["steps"], res["halves"], res["log"], res["where"])
    if args.against:
        a, b = results.values()
        for what in ("solves", "steps"):
            ratio = statistics.median(a[what]) / statistics.median(b[what])
            print(f"ratio of the p50s, this checkout / against: {'first Solve' if what == 'solves' else 'slider step'} "
                  f"{ratio:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
