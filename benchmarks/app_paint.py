"""First paint of every page in a real browser, and cached-rerun times with AppTest.

    .venv/bin/python benchmarks/app_paint.py [--repeat 5]

1. Starts ``streamlit run app.py`` on a free localhost port (user presets in a temporary
   folder) and warms it: every page opened once, one single solve on the default preset —
   a *warm server*, as in a classroom after the teacher's first look.
2. First paint: for each page, ``--repeat`` fresh browser sessions (new Chromium contexts,
   Debian's ``/usr/bin/chromium``) open the page URL; the time from navigation to the page's
   last element (its script has run to the end and the browser shows it) is recorded.
3. Cached rerun: for each page, ``streamlit.testing.v1.AppTest`` runs the app, then reruns
   it ``--repeat`` times with nothing changed (the single-solve page after a Solve, so its
   figures come from the caches); the wall time of each rerun is recorded.

Prints the median (and max) per page.  Targets (issue 4): first paint ≤ 2 s, rerun ≤ 0.3 s.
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
    "derivation": "9. The rigid arm",
    "single_solve": "to compute the optimal motion of the current scenario",
    "max_payload": "Choose a method and press",
    "stiffness": "Each stiffness is a maximum-payload search",
}
TARGET_PAINT, TARGET_RERUN = 2.0, 0.3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(presets: str) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = dict(os.environ, FLEXJOINT_USER_PRESETS=presets)
    proc = subprocess.Popen(
        [sys.executable, "-m", "streamlit", "run", "app.py", "--server.headless", "true",
         "--server.port", str(port), "--server.address", "127.0.0.1"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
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


def paint_times(url: str, repeat: int) -> dict[str, list[float]]:
    from playwright.sync_api import sync_playwright
    times: dict[str, list[float]] = {p: [] for p in PAGES}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        # warm-up: every page once, then a single solve (kernels, derivation, workers)
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        page = ctx.new_page()
        for path, marker in PAGES.items():
            page.goto(f"{url}/{path}")
            page.wait_for_selector(f"text={marker}", timeout=180_000)
        page.goto(f"{url}/single_solve")
        page.wait_for_selector(f"text={PAGES['single_solve']}", timeout=60_000)
        page.get_by_role("button", name="Solve", exact=True).click()
        page.wait_for_selector(".vega-embed canvas, .vega-embed svg", timeout=180_000)
        ctx.close()
        for _ in range(repeat):
            for path, marker in PAGES.items():
                ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
                page = ctx.new_page()
                t0 = time.perf_counter()
                page.goto(f"{url}/{path}")
                page.wait_for_selector(f"text={marker}", timeout=60_000)
                times[path].append(time.perf_counter() - t0)
                ctx.close()
        browser.close()
    return times


def rerun_times(repeat: int) -> dict[str, list[float]]:
    from streamlit.testing.v1 import AppTest
    times: dict[str, list[float]] = {}
    for path in PAGES:
        at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=180)
        if path:
            at.switch_page(f"pages/{path}.py")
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="samples per page (default 5)")
    args = parser.parse_args()
    if not Path(CHROMIUM).exists():
        raise SystemExit(f"{CHROMIUM} is missing: install Debian's chromium")
    with tempfile.TemporaryDirectory() as presets:
        os.environ["FLEXJOINT_USER_PRESETS"] = presets
        proc, url = start_server(presets)
        try:
            paint = paint_times(url, args.repeat)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
        rerun = rerun_times(args.repeat)
    report("First paint in Chromium on a warm server (fresh session per sample)", paint,
           TARGET_PAINT)
    report("Cached rerun with AppTest (nothing changed)", rerun, TARGET_RERUN)


if __name__ == "__main__":
    main()
