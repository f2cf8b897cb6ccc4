"""Load test: many real browser sessions against a real ``streamlit run app.py`` on localhost.

    .venv/bin/python benchmarks/load_test.py --sessions 30 --searches 3

What it does, bounded in count and time:

1. starts ``streamlit run app.py --server.headless true`` on 127.0.0.1 and a free port
   (user presets go to a temporary folder), waits for ``/_stcore/health``;
2. opens ``--sessions`` browser sessions (one Chromium from ``/usr/bin/chromium``, one
   context per session, at most ``--open-concurrency`` page loads at a time) on the
   single-solve page and keeps them all open — every session is open at the same time before
   any solve starts;
3. each session presses **Solve** on the default preset and waits until the result is shown
   (the ``converged`` metric); at most ``--concurrency`` sessions wait at once, so 2 cores
   cope with the browsers' chart rendering;
4. the first ``--searches`` sessions then go to the *Maximum payload* page (sidebar link, same
   session), choose the robust method and press *Find the maximum payload*, and wait for the
   ``maximum payload found`` metric;
5. meanwhile a separate process polls the health endpoint every 0.5 s (a check fails if no
   answer comes within ``--health-timeout``, default 2 s), and a thread samples the server's resident memory (its child
   processes — the solver workers — included) and the CPU time of the server and of the
   browsers every 0.5 s.  In class the browsers run on the students' laptops; here
   they share the server's two cores, so they run at a lower priority (``--browser-nice``,
   default 10) and the figures measure the server rather than the test's own browser.

   Linux's autogroup scheduler shares the CPU between *sessions* first and applies a process's
   nice only within its session. Playwright starts Chromium in a session of its own, and
   Chromium (run as root) resets its processes' nice values itself; so the browser's whole
   session — its autogroup, ``/proc/<pid>/autogroup`` — gets the browser niceness (only that
   group, which the test created; never the test's own session, which it shares with its
   shell). The health probe runs in a session of its own, so that the browsers cannot delay
   its checks.

At the end (or at ``--timeout`` seconds, whichever is first) the browser and the server are
stopped and a summary is printed: sessions started / finished / failed, p50 / p95 time to
result, peak server RSS, health-check failures, exceptions in the server's log (an error a
page showed only for a moment counts too), total time.  The exit code is 0 when every session
finished, no health check failed and the server logged no exception.
"""
from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import asdict, dataclass, field
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
SOLVE_BUTTON = "Solve"
SOLVED_METRIC = "converged"
PAYLOAD_PAGE_LINK = "Maximum payload"
ROBUST_RADIO = "Robust: the feasibility limit"
SEARCH_BUTTON = "Find the maximum payload"
SEARCH_METRIC = "maximum payload found"


# ----------------------------------------------------------------------------- server
def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, log_path: Path, presets_dir: Path, workers: int | None) -> subprocess.Popen:
    """``streamlit run app.py`` on 127.0.0.1:``port``, in its own process group."""
    env = dict(os.environ, FLEXJOINT_USER_PRESETS=str(presets_dir), PYTHONUNBUFFERED="1")
    if workers is not None:
        env["FLEXJOINT_WORKERS"] = env["FLEXJOINT_APP_WORKERS"] = str(workers)
    cmd = [sys.executable, "-m", "streamlit", "run", "app.py", "--server.headless", "true",
           "--server.port", str(port), "--server.address", "127.0.0.1",
           "--server.fileWatcherType", "none", "--browser.gatherUsageStats", "false"]
    log = open(log_path, "wb")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop_server(proc: subprocess.Popen) -> None:
    """Terminate the server's process group (the server and its workers), then kill it."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


def health(url: str, timeout: float = 2.0) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:  # noqa: S310 - localhost only
            return r.status == 200
    except Exception:  # noqa: BLE001 - any failure is a failed check
        return False


def wait_healthy(url: str, proc: subprocess.Popen, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            return False
        if health(url, 1.0):
            return True
        time.sleep(0.25)
    return False


#: The health poller, run as its own process so that neither this script's browser driver nor
#: its Python lock can delay a check: every interval, GET the URL; one line per check.
HEALTH_PROBE = """
import sys, time, urllib.request
url, interval, timeout = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
origin = time.monotonic()
while True:
    t0 = time.monotonic()
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            ok = r.status == 200
    except Exception:
        ok = False
    print(f"{t0 - origin:.2f} {int(ok)} {time.monotonic() - t0:.3f}", flush=True)
    time.sleep(max(0.0, interval - (time.monotonic() - t0)))
"""


class HealthProbe:
    """The health endpoint polled every ``interval`` s by a separate process (timeout ``timeout`` s)."""

    def __init__(self, url: str, out_path: Path, interval: float = 0.5, timeout: float = 2.0):
        self.out_path = out_path
        self._out = open(out_path, "w")  # noqa: SIM115 - closed in stop()
        # a session (autogroup) of its own: neither the browsers nor the shell's other jobs delay it
        self.proc = subprocess.Popen([sys.executable, "-c", HEALTH_PROBE, url, str(interval), str(timeout)],
                                     stdout=self._out, stderr=subprocess.DEVNULL, start_new_session=True)
        self.origin = time.monotonic()
        self.checks: list[tuple[float, bool, float]] = []  # (seconds since start, ok, latency)

    def stop(self) -> None:
        self.proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(5)
        self._out.close()
        for line in self.out_path.read_text().splitlines():
            with contextlib.suppress(ValueError):
                t, ok, latency = line.split()
                self.checks.append((float(t), ok == "1", float(latency)))

    @property
    def failures(self) -> list[float]:
        return [t for t, ok, _ in self.checks if not ok]

    @property
    def slow(self) -> list[float]:
        return [t for t, ok, latency in self.checks if ok and latency > 1.0]

    @property
    def worst_latency(self) -> float:
        return max((latency for _, _, latency in self.checks), default=0.0)


class Monitor(threading.Thread):
    """Every ``interval`` s: the resident memory and CPU time of the server and its children
    (the solver workers), and the CPU time of the browsers (which it keeps at ``browser_nice``)."""

    def __init__(self, pid: int, interval: float = 0.5, browser_nice: int = 0, exclude: tuple = ()):
        super().__init__(daemon=True, name="load-monitor")
        self.interval, self.browser_nice, self.exclude = interval, browser_nice, set(exclude)
        self.proc = psutil.Process(pid)
        self.origin = time.monotonic()
        self.peak_rss = self.last_rss = 0
        self.peak_processes = 0
        self.server_cpu: dict[int, float] = {}   # pid -> CPU seconds (last seen)
        self.client_cpu: dict[int, float] = {}   # browsers and the Playwright driver
        # the server's main thread (its event loop): ns running and ns waiting for a free CPU
        self.loop_sched: list[tuple[float, int, int]] = []
        self.stop_event = threading.Event()
        self.groups_lowered: set[int] = set()   # session ids whose autogroup got browser_nice

    def lower_group(self, p: psutil.Process) -> None:
        """Give ``p``'s autogroup the browser niceness, if ``p`` leads a session other than ours."""
        try:
            sid = os.getsid(p.pid)
        except OSError:
            return
        if sid != p.pid or sid == os.getsid(0):
            return   # only a session the browser started; never the test's own (shared) one
        try:
            path = Path(f"/proc/{p.pid}/autogroup")
            if int(path.read_text().split()[-1]) < self.browser_nice:
                path.write_text(str(self.browser_nice))
            self.groups_lowered.add(sid)
        except (OSError, ValueError, IndexError):
            pass

    def sched(self) -> None:
        """Running and run-queue waiting time of the server's main thread (Linux schedstat)."""
        try:
            run, wait, _ = Path(f"/proc/{self.proc.pid}/task/{self.proc.pid}/schedstat").read_text().split()
        except (OSError, ValueError):
            return
        self.loop_sched.append((time.monotonic() - self.origin, int(run), int(wait)))

    def worst_wait(self) -> tuple[float, float]:
        """(largest run-queue wait within one sample interval, s; when, s after the start)."""
        best = (0.0, 0.0)
        for (_, _, w0), (t1, _, w1) in zip(self.loop_sched, self.loop_sched[1:]):
            best = max(best, ((w1 - w0) / 1e9, t1))
        return best

    def sample(self) -> None:
        try:
            server = [self.proc, *self.proc.children(recursive=True)]
        except psutil.Error:
            server = []
        server_pids = {p.pid for p in server} | self.exclude
        try:
            client = [p for p in psutil.Process().children(recursive=True) if p.pid not in server_pids]
        except psutil.Error:
            client = []
        if self.browser_nice:
            # the students' browsers run on their own laptops: here they yield the CPU to the server
            for p in client:
                self.lower_group(p)
                with contextlib.suppress(psutil.Error):
                    if p.nice() < self.browser_nice:
                        p.nice(self.browser_nice)
        rss = 0
        for p in server:
            with contextlib.suppress(psutil.Error):
                rss += p.memory_info().rss
        self.last_rss, self.peak_rss = rss, max(self.peak_rss, rss)
        self.peak_processes = max(self.peak_processes, len(server))
        for group, store in ((server, self.server_cpu), (client, self.client_cpu)):
            for p in group:
                with contextlib.suppress(psutil.Error):
                    t = p.cpu_times()
                    store[p.pid] = t.user + t.system

    def run(self) -> None:
        while not self.stop_event.is_set():
            t0 = time.monotonic()
            self.sample()
            self.sched()
            self.stop_event.wait(max(0.0, self.interval - (time.monotonic() - t0)))


# ----------------------------------------------------------------------------- sessions
@dataclass
class Session:
    index: int
    search: bool
    started: bool = False
    opened: bool = False
    finished: bool = False
    error: str = ""
    open_time: float = float("nan")       # goto → Solve button visible, s
    solve_time: float = float("nan")      # Solve click → result shown, s
    search_time: float = float("nan")     # search click → result shown, s
    solve_metric: str = ""                # the "solve time" metric (same everywhere if shared)
    payload: str = ""                     # the "maximum payload found" metric
    phases: list = field(default_factory=list)  # (what, seconds since the test started)

    def mark(self, what: str, t0: float) -> None:
        self.phases.append((what, round(time.monotonic() - t0, 2)))


ERROR_SELECTOR = '[data-testid="stException"], [data-testid="stAlertContentError"]'


async def metric_value(page, label: str, timeout_ms: float) -> str:
    """Wait for the ``st.metric`` labelled ``label`` and return its value text.

    Raises RuntimeError as soon as the page shows an exception or an error box instead.
    """
    metric = page.locator('[data-testid="stMetric"]').filter(
        has=page.locator('[data-testid="stMetricLabel"]', has_text=re.compile(rf"^\s*{re.escape(label)}\s*$")))
    value = metric.first.locator('[data-testid="stMetricValue"]')
    error = page.locator(ERROR_SELECTOR).first
    await value.or_(error).first.wait_for(state="visible", timeout=timeout_ms)
    await check_no_exception(page)
    return (await value.inner_text()).strip()


async def check_no_exception(page) -> None:
    errors = page.locator(ERROR_SELECTOR)
    if await errors.count():
        text = " ".join((await errors.first.inner_text()).split())
        raise RuntimeError(f"the page shows an error: {text[:150]}")


async def run_session(s: Session, browser, base: str, gates: dict, deadline: float, all_open: asyncio.Event,
                      counters: dict) -> None:
    origin = counters["origin"]
    left_ms = lambda: max(1000.0, (deadline - time.monotonic()) * 1000.0)  # noqa: E731
    context = await browser.new_context(viewport={"width": 1280, "height": 900})
    # every browser action may take until the overall deadline (not Playwright's 30 s default):
    # a slow browser on a busy machine shows in the times to result, not as a failed session
    context.set_default_timeout(left_ms())
    try:
        page = await context.new_page()
        s.started = True
        async with gates["open"]:
            t0 = time.monotonic()
            await page.goto(f"{base}/single_solve", wait_until="domcontentloaded", timeout=left_ms())
            button = page.get_by_role("button", name=SOLVE_BUTTON, exact=True)
            await button.wait_for(state="visible", timeout=left_ms())
            s.open_time = time.monotonic() - t0
        s.opened = True
        s.mark("opened", origin)
        counters["open"] += 1
        counters["peak_open"] = max(counters["peak_open"], counters["open"])
        if counters["open"] + counters["failed_before_open"] >= counters["total"]:
            all_open.set()
        await asyncio.wait_for(all_open.wait(), timeout=max(1.0, deadline - time.monotonic()))

        async with gates["work"]:
            s.mark("solve clicked", origin)
            t0 = time.monotonic()
            await button.click(timeout=left_ms())
            value = await metric_value(page, SOLVED_METRIC, left_ms())
            s.solve_time = time.monotonic() - t0
            await check_no_exception(page)
            if value != "yes":
                raise RuntimeError(f"the solve did not converge (converged = {value!r})")
            s.solve_metric = await metric_value(page, "solve time", left_ms())
            s.mark("solve shown", origin)

            if s.search:  # in the same slot: searches run while the other sessions solve
                await page.get_by_test_id("stSidebarNav").get_by_role(
                    "link", name=PAYLOAD_PAGE_LINK).click(timeout=left_ms())
                await page.get_by_text(ROBUST_RADIO).click(timeout=left_ms())
                s.mark("robust chosen", origin)
                t0 = time.monotonic()
                await page.get_by_role("button", name=SEARCH_BUTTON).click(timeout=left_ms())
                s.payload = await metric_value(page, SEARCH_METRIC, left_ms())
                s.search_time = time.monotonic() - t0
                s.mark("search shown", origin)
                await check_no_exception(page)
                if not s.payload.endswith("kg"):
                    raise RuntimeError(f"the search found no payload ({SEARCH_METRIC} = {s.payload!r})")
        s.finished = True
    except Exception as exc:  # noqa: BLE001 - a failed session is counted, not fatal
        s.error = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:200]
        s.mark("failed", origin)
        if not s.opened:
            counters["failed_before_open"] += 1
            if counters["open"] + counters["failed_before_open"] >= counters["total"]:
                all_open.set()
    finally:
        counters["open"] -= s.opened
        with contextlib.suppress(Exception):
            await context.close()


async def drive(base: str, sessions: list[Session], args, deadline: float, mon: Monitor) -> dict:
    from playwright.async_api import async_playwright

    counters = {"open": 0, "peak_open": 0, "failed_before_open": 0, "total": len(sessions),
                "origin": mon.origin}  # phase times and failed health checks on one clock
    all_open = asyncio.Event()
    gates = {"open": asyncio.Semaphore(args.open_concurrency), "work": asyncio.Semaphore(args.concurrency)}
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=args.chromium, headless=True, args=CHROMIUM_ARGS)
        mon.sample()  # lower the browser's priority before its first renderer starts
        try:
            tasks = [asyncio.create_task(run_session(s, browser, base, gates, deadline, all_open, counters))
                     for s in sessions]
            done, pending = await asyncio.wait(tasks, timeout=max(1.0, deadline - time.monotonic()))
            for t in pending:
                t.cancel()
            for s in sessions:
                if not s.finished and not s.error:
                    s.error = "timed out (overall --timeout)"
        finally:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(browser.close(), 20)
    return counters


# ----------------------------------------------------------------------------- report
def percentile(values: list[float], q: float) -> float:
    v = sorted(x for x in values if x == x)
    if not v:
        return float("nan")
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def server_exceptions(log_path: Path) -> list[str]:
    """The last line (exception type and message) of every traceback in the server's output."""
    try:
        lines = log_path.read_text(errors="replace").splitlines()
    except OSError:
        return []
    out, in_tb = [], False
    for i, line in enumerate(lines):
        if line.startswith("Traceback (most recent call last)"):
            in_tb = True
        elif in_tb and line and not line.startswith((" ", "\t")):
            out.append(line.strip()[:200])
            in_tb = False
    return out


def summary(sessions: list[Session], mon: Monitor, probe: HealthProbe, counters: dict, total: float,
            startup: float, exceptions: list[str]) -> dict:
    solves = [s.solve_time for s in sessions]
    searches = [s.search_time for s in sessions if s.search]
    opens = [s.open_time for s in sessions]
    return {
        "sessions": len(sessions),
        "started": sum(s.started for s in sessions),
        "finished": sum(s.finished for s in sessions),
        "failed": sum(not s.finished for s in sessions),
        "peak_open_sessions": counters.get("peak_open", 0),
        "open_p50_s": percentile(opens, 0.5), "open_p95_s": percentile(opens, 0.95),
        "solve_p50_s": percentile(solves, 0.5), "solve_p95_s": percentile(solves, 0.95),
        "solve_max_s": max((x for x in solves if x == x), default=float("nan")),
        "searches": len(searches), "searches_finished": sum(s.finished for s in sessions if s.search),
        "search_p50_s": percentile(searches, 0.5), "search_p95_s": percentile(searches, 0.95),
        "distinct_solve_time_metrics": sorted({s.solve_metric for s in sessions if s.solve_metric}),
        "payloads_found": sorted({s.payload for s in sessions if s.payload}),
        "peak_server_rss_mib": mon.peak_rss / 2 ** 20, "final_server_rss_mib": mon.last_rss / 2 ** 20,
        "peak_server_processes": mon.peak_processes,
        "health_checks": len(probe.checks), "health_failures": len(probe.failures),
        "health_failure_times_s": probe.failures, "health_slow_times_s": probe.slow,
        "worst_health_latency_s": probe.worst_latency,
        "server_cpu_s": sum(mon.server_cpu.values()), "browser_cpu_s": sum(mon.client_cpu.values()),
        "loop_run_s": (mon.loop_sched[-1][1] - mon.loop_sched[0][1]) / 1e9 if len(mon.loop_sched) > 1 else float("nan"),
        "loop_wait_s": (mon.loop_sched[-1][2] - mon.loop_sched[0][2]) / 1e9 if len(mon.loop_sched) > 1 else float("nan"),
        "loop_worst_wait": mon.worst_wait(),
        "browser_nice": mon.browser_nice, "browser_groups_lowered": len(mon.groups_lowered),
        "server_startup_s": startup, "total_s": total,
        "errors": sorted({s.error for s in sessions if s.error}),
        "server_exceptions": len(exceptions),
        "server_exception_kinds": sorted(set(exceptions)),
    }


def print_summary(r: dict) -> None:
    print(f"sessions started / finished / failed: {r['started']} / {r['finished']} / {r['failed']}"
          f"  (of {r['sessions']}; {r['peak_open_sessions']} open at once at the peak)")
    print(f"time to open the single-solve page: p50 {r['open_p50_s']:.2f} s, p95 {r['open_p95_s']:.2f} s")
    print(f"time to result, single solve:       p50 {r['solve_p50_s']:.2f} s, p95 {r['solve_p95_s']:.2f} s, "
          f"max {r['solve_max_s']:.2f} s")
    if r["searches"]:
        print(f"time to result, robust search:      p50 {r['search_p50_s']:.2f} s, p95 {r['search_p95_s']:.2f} s "
              f"({r['searches_finished']} of {r['searches']} finished; found {', '.join(r['payloads_found']) or '-'})")
    print(f"'solve time' metric across sessions: {', '.join(r['distinct_solve_time_metrics']) or '-'} "
          f"(one value = the scenario was computed once and shared)")
    print(f"peak server RSS (server + workers): {r['peak_server_rss_mib']:.0f} MiB "
          f"(at the end {r['final_server_rss_mib']:.0f} MiB; up to {r['peak_server_processes']} processes)")
    print(f"health-check failures: {r['health_failures']} of {r['health_checks']} "
          f"(slowest answer {r['worst_health_latency_s']:.2f} s; answers slower than 1 s: "
          f"{len(r['health_slow_times_s'])})")
    if r["health_failure_times_s"]:
        print(f"  failed checks at {', '.join(map(str, r['health_failure_times_s']))} s after the start")
    print(f"CPU time used: server and workers {r['server_cpu_s']:.0f} s, browsers {r['browser_cpu_s']:.0f} s "
          f"at nice {r['browser_nice']} (and {r['browser_groups_lowered']} browser scheduling group(s)) "
          f"(of {(os.cpu_count() or 1) * r['total_s']:.0f} core-seconds on {os.cpu_count()} cores)")
    worst, when = r["loop_worst_wait"]
    print(f"server main thread (event loop): {r['loop_run_s']:.1f} s running, {r['loop_wait_s']:.1f} s waiting "
          f"for a free core (at most {worst:.2f} s within one 0.5 s sample, at {when:.0f} s)")
    print(f"server start-up: {r['server_startup_s']:.1f} s; total time: {r['total_s']:.1f} s")
    print(f"exceptions in the server log: {r['server_exceptions']}")
    for e in r["server_exception_kinds"]:
        print(f"  server: {e}")
    for e in r["errors"]:
        print(f"  failure: {e}")


def run(args) -> dict:
    """Run the whole load test; returns the summary dict (also printed)."""
    t_start = time.monotonic()
    deadline = t_start + args.timeout
    port = args.port or free_port()
    base = f"http://127.0.0.1:{port}"
    tmp = Path(tempfile.mkdtemp(prefix="flexjoint-load-"))
    log_path = Path(args.server_log) if args.server_log else tmp / "server.log"
    proc = start_server(port, log_path, tmp / "user_presets", args.workers)
    # a hard stop whatever happens in the browser: kill the server at the deadline
    killer = threading.Timer(args.timeout + 30, stop_server, args=(proc,))
    killer.daemon = True
    killer.start()
    mon = None
    counters: dict = {}
    sessions = [Session(i, search=i < args.searches) for i in range(args.sessions)]
    try:
        if not wait_healthy(f"{base}/_stcore/health", proc, min(120.0, args.timeout)):
            raise SystemExit(f"the server did not become healthy (log: {log_path})")
        startup = time.monotonic() - t_start
        probe = HealthProbe(f"{base}/_stcore/health", tmp / "health.txt", timeout=args.health_timeout)
        mon = Monitor(proc.pid, browser_nice=args.browser_nice, exclude=(probe.proc.pid,))
        mon.origin = probe.origin
        mon.start()
        counters = asyncio.run(drive(base, sessions, args, deadline, mon))
    finally:
        if mon is not None:
            mon.stop_event.set()
            mon.join(5)
            probe.stop()
        stop_server(proc)
        killer.cancel()
    result = summary(sessions, mon, probe, counters, time.monotonic() - t_start, startup,
                     server_exceptions(log_path))
    result["server_log"] = str(log_path)
    print_summary(result)
    if args.json:
        Path(args.json).write_text(json.dumps({"summary": result, "sessions": [asdict(s) for s in sessions]},
                                              indent=2, default=str))
    return result


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--sessions", type=int, default=30, help="browser sessions (default 30)")
    p.add_argument("--searches", type=int, default=3, help="sessions that also run a robust search (default 3)")
    p.add_argument("--timeout", type=float, default=600.0, help="hard limit for the whole test, s (default 600)")
    p.add_argument("--concurrency", type=int, default=6,
                   help="sessions solving or searching at the same moment (default 6)")
    p.add_argument("--open-concurrency", type=int, default=4, help="page loads at the same moment (default 4)")
    p.add_argument("--port", type=int, default=0, help="server port (default: a free one)")
    p.add_argument("--workers", type=int, default=None, help="solver worker processes of the app (default: the app's)")
    p.add_argument("--chromium", default=CHROMIUM, help=f"browser executable (default {CHROMIUM})")
    p.add_argument("--browser-nice", type=int, default=10,
                   help="scheduling niceness of the browser processes (default 10: on this one machine the\n"
                        "browsers, which in class run on the students' laptops, yield the CPU to the server;\n"
                        "0 = same priority as the server)")
    p.add_argument("--health-timeout", type=float, default=2.0,
                   help="a health check fails if no answer comes within this many s (default 2)")
    p.add_argument("--json", default="", help="also write the summary and every session to this JSON file")
    p.add_argument("--server-log", default="", help="write the server's output here (default: a temporary file)")
    args = p.parse_args(argv)
    if not 1 <= args.sessions <= 100:
        p.error("--sessions must be from 1 to 100")
    if not 0 <= args.searches <= args.sessions:
        p.error("--searches must be from 0 to --sessions")
    if not 10 <= args.timeout <= 3600:
        p.error("--timeout must be from 10 to 3600 s")
    if not 0.1 <= args.health_timeout <= 60:
        p.error("--health-timeout must be from 0.1 to 60 s")
    if args.concurrency < 1 or args.open_concurrency < 1:
        p.error("--concurrency and --open-concurrency must be at least 1")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    if not Path(args.chromium).exists():
        print(f"no browser at {args.chromium}", file=sys.stderr)
        return 2
    r = run(args)
    return 0 if r["failed"] == 0 and r["health_failures"] == 0 and r["server_exceptions"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
