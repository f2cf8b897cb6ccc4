"""First paint of every page in a real browser, and cached-rerun times with AppTest.

    .venv/bin/python benchmarks/app_paint.py [--repeat 5]

1. Starts ``streamlit run app.py`` on a free localhost port (user presets in a temporary
   folder) and warms it: every page opened once, one single solve on the default preset —
   a *warm server*, as in a classroom after the teacher's first look.
2. First paint, Chromium (Debian's ``/usr/bin/chromium``), three ways of arriving at a page,
   ``--repeat`` samples each: a new browser profile (nothing cached: the worst case, a
   student's very first visit), a new tab of the same browser (HTTP cache warm, a new
   Streamlit session), and in-app navigation by the sidebar links (same session).  Recorded
   are the times to the page's title, to its last element (the script has run to the end
   and the browser shows the page, LaTeX included), and to everything: that and the
   sidebar's preset picker.
3. Cached rerun: for each page, ``streamlit.testing.v1.AppTest`` runs the app, then reruns
   it ``--repeat`` times with nothing changed (the single-solve page after a Solve, so its
   figures come from the caches); the wall time of each rerun is recorded.

Prints the median (and max) per page.  Targets (issue 4): first paint ≤ 2 s, rerun ≤ 0.3 s.

With ``--floor`` a second server serves a page with a title and one line of text only, measured
in the same rounds: the part of the time no page can save (Streamlit's own frontend loading,
compiling and connecting), which on a shared, busy machine is itself most of the budget.
"""
from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
#: page URL path -> text of the page's last element (shown once its script has finished)
PAGES = {
    "": "How to cite",
    "derivation": "Next step",
    "single_solve": "to compute the optimal motion of the current scenario",
    "max_payload": "Choose a method and press",
    "stiffness": "Each stiffness is a maximum-payload search",
}
TARGET_PAINT, TARGET_RERUN = 2.0, 0.3
#: the reference page of ``--floor`` and the text its last element shows
FLOOR_APP = 'import streamlit as st\nst.title("Floor")\nst.markdown("end of the floor page")\n'
FLOOR = "floor"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(presets: str, root: Path = ROOT) -> tuple[subprocess.Popen, str]:
    """``streamlit run app.py`` in ``root`` on a free localhost port; returns (process, URL)."""
    port = free_port()
    env = dict(os.environ, FLEXJOINT_USER_PRESETS=presets)
    proc = subprocess.Popen(
        [sys.executable, "-m", "streamlit", "run", "app.py", "--server.headless", "true",
         "--server.port", str(port), "--server.address", "127.0.0.1"],
        cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            if urllib.request.urlopen(url + "/_stcore/health", timeout=2).read() == b"ok":
                return proc, url
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise SystemExit("the Streamlit server did not start")


#: sidebar link text of each page (in-app navigation)
LINKS = {"": "Home", "derivation": "Model derivation", "single_solve": "Single solve",
         "max_payload": "Maximum payload", "stiffness": "Stiffness study"}
MODES = {
    "new browser profile (nothing cached)": "cold",
    "new tab, same browser (its HTTP cache warm, new Streamlit session)": "tab",
    "in-app navigation (sidebar link, same session)": "nav",
}


#: the sidebar's preset picker (on every page; the floor page has no sidebar)
SIDEBAR = '[data-testid="stSidebar"] [data-testid="stSelectbox"]'


def _open(page, url: str, path: str, marker: str, sidebar: bool = True) -> tuple[float, float, float]:
    """Times to the title, to the page's last element, and to everything (sidebar included)."""
    t0 = time.perf_counter()
    page.goto(f"{url}/{path}")
    page.wait_for_selector("h1", timeout=60_000)
    title = time.perf_counter() - t0
    page.wait_for_selector(f"text={marker}", timeout=60_000)
    content = time.perf_counter() - t0
    if sidebar:
        page.wait_for_selector(SIDEBAR, timeout=60_000)
    return title, content, time.perf_counter() - t0


def paint_times(url: str, repeat: int, floor_url: str | None = None
                ) -> dict[str, dict[str, tuple[list[float], list[float], list[float]]]]:
    """mode -> page -> (times to the title, to the page's last element, to everything with
    the sidebar); with ``floor_url`` also the reference page (key :data:`FLOOR`) in the first
    two modes."""
    from playwright.sync_api import sync_playwright
    out = {mode: {p: ([], [], []) for p in PAGES} for mode in MODES.values()}
    targets = [(url, path, marker) for path, marker in PAGES.items()]
    if floor_url:
        targets.append((floor_url, FLOOR, "end of the floor page"))
        for mode in ("cold", "tab"):
            out[mode][FLOOR] = ([], [], [])
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        # warm-up: every page once, then a single solve (kernels, derivation, workers)
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        page = ctx.new_page()
        for path, marker in PAGES.items():
            _open(page, url, path, marker)
        page.goto(f"{url}/single_solve")
        page.wait_for_selector(f"text={PAGES['single_solve']}", timeout=60_000)
        page.get_by_role("button", name="Solve", exact=True).click()
        page.wait_for_selector(".vega-embed canvas, .vega-embed svg", timeout=180_000)
        if floor_url:
            _open(page, floor_url, "", "end of the floor page", sidebar=False)
        for _ in range(repeat):
            for base, path, marker in targets:
                where = "" if path == FLOOR else path
                cold = browser.new_context(viewport={"width": 1400, "height": 1000})
                times = _open(cold.new_page(), base, where, marker, sidebar=path != FLOOR)
                cold.close()
                for i, v in enumerate(times):
                    out["cold"][path][i].append(v)
                tab = ctx.new_page()
                times = _open(tab, base, where, marker, sidebar=path != FLOOR)
                tab.close()
                for i, v in enumerate(times):
                    out["tab"][path][i].append(v)
        # in-app navigation: one session walks the sidebar links
        page.goto(f"{url}/")
        page.wait_for_selector(f"text={PAGES['']}", timeout=60_000)
        order = list(PAGES)
        for _ in range(repeat):
            for path in order[1:] + order[:1]:
                t0 = time.perf_counter()
                page.get_by_test_id("stSidebarNav").get_by_role("link", name=LINKS[path]).click()
                page.wait_for_selector(f"h1:has-text('{LINKS[path] if path else 'Flexjoint'}')",
                                       timeout=60_000)
                out["nav"][path][0].append(time.perf_counter() - t0)
                page.wait_for_selector(f"text={PAGES[path]}", timeout=60_000)
                out["nav"][path][1].append(time.perf_counter() - t0)
                page.wait_for_selector(SIDEBAR, timeout=60_000)
                out["nav"][path][2].append(time.perf_counter() - t0)
        ctx.close()
        browser.close()
    return out


def rerun_times(repeat: int) -> dict[str, list[float]]:
    from streamlit.testing.v1 import AppTest
    times: dict[str, list[float]] = {}
    for path in PAGES:
        at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=180)
        if path:
            at.switch_page(f"app_pages/{path}.py")
        at.run()
        if path == "single_solve":
            [b for b in at.button if b.label == "Solve"][0].click()
            at.run()
        at.run()  # one rerun to settle
        samples = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            at.run()
            samples.append(time.perf_counter() - t0)
        assert not at.exception, [e.value for e in at.exception]
        times[path] = samples
    return times


def report(title: str, times: dict[str, list[float]], target: float) -> None:
    print(f"\n{title}")
    print(f"  {'page':<14} {'median (s)':>10} {'max (s)':>9}  target ≤ {target:g} s")
    for path, samples in times.items():
        med = statistics.median(samples)
        flag = "ok" if med <= target else "SLOW"
        print(f"  {path or 'home':<14} {med:>10.3f} {max(samples):>9.3f}  {flag}")


def report_paint(mode: str, times: dict[str, tuple[list[float], list[float], list[float]]]) -> None:
    print(f"\nFirst paint — {mode}")
    print(f"  {'page':<14} {'title (s)':>10} {'content (s)':>12} {'complete (s)':>13} "
          f"{'max complete':>13}  target ≤ {TARGET_PAINT:g} s")
    for path, (title, content, complete) in times.items():
        med = statistics.median(complete)
        flag = "ok" if med <= TARGET_PAINT else "SLOW"
        if path == FLOOR:
            flag = "(reference: title and one line of text)"
        print(f"  {path or 'home':<14} {statistics.median(title):>10.3f} "
              f"{statistics.median(content):>12.3f} {med:>13.3f} {max(complete):>13.3f}  {flag}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="samples per page (default 5)")
    parser.add_argument("--floor", action="store_true",
                        help="also measure a page with a title and one line (the floor)")
    args = parser.parse_args()
    if not Path(CHROMIUM).exists():
        raise SystemExit(f"{CHROMIUM} is missing: install Debian's chromium")
    with tempfile.TemporaryDirectory() as presets, tempfile.TemporaryDirectory() as floor_dir:
        os.environ["FLEXJOINT_USER_PRESETS"] = presets
        proc, url = start_server(presets)
        floor = None
        try:
            if args.floor:
                (Path(floor_dir) / "app.py").write_text(FLOOR_APP, encoding="utf-8")
                floor = start_server(presets, Path(floor_dir))
            paint = paint_times(url, args.repeat, floor[1] if floor else None)
        finally:
            for server in (proc, floor[0] if floor else None):
                if server is not None:
                    server.terminate()
                    server.wait(timeout=30)
        rerun = rerun_times(args.repeat)
    print(f"warm server; {args.repeat} samples per page; 'title' = the page's title shown, "
          "'content' = its last element shown (LaTeX drawn), 'complete' = that and the "
          "sidebar's preset picker")
    for mode, key in MODES.items():
        report_paint(mode, paint[key])
    report("Cached rerun with AppTest (nothing changed)", rerun, TARGET_RERUN)


if __name__ == "__main__":
    main()
