"""A small load test in CI: 5 real browser sessions and 1 robust search against ``streamlit run``.

The full test (30 sessions) is ``benchmarks/load_test.py``; this runs the same code, smaller.  It
checks that nothing fails and that the server stays healthy, with limits that a busy shared
machine meets (its five sessions all timed out at 240 s on one): two sessions solve at a time, the
whole run may take 15 minutes, a health check may take 10 s, and the browsers keep their ordinary
priority.  The benchmark lowers the browsers' scheduling group to nice 10 so that its figures measure
the server; beside other users' work (each in a group of its own, at nice 0) that group got 37 s of
CPU in 15 minutes and no page opened within 640 s.  How fast it all is (times to result, memory, the
2 s health limit) is the benchmark's to measure, not this test's.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")

#: Seconds the whole load test may take (its own hard limit); pytest's is a minute beyond.
LOAD_TIMEOUT = 900
pytestmark = [pytest.mark.browser, pytest.mark.slow]


def load_test_module():
    spec = importlib.util.spec_from_file_location("load_test", ROOT / "benchmarks" / "load_test.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


# quiet: five Chromium sessions, a Streamlit server and a search share the machine. Its limits are
# ones a busy machine meets (it passed at load 21-27 in 395 s), but it is the suite's longest test:
# skip it on a busy laptop with -m "not quiet"; its own timeout: the run's limit and a minute more
@pytest.mark.quiet
@pytest.mark.timeout(LOAD_TIMEOUT + 60)
def test_five_sessions_and_a_search_all_finish_with_the_server_healthy(tmp_path, capsys):
    if not CHROMIUM.exists():
        # local runs only: under CI (set by .ci/run) conftest.py fails the session instead
        pytest.skip("Debian's Chromium is not installed at /usr/bin/chromium (apt-get install chromium)")
    pytest.importorskip("playwright.async_api", reason="playwright is not installed (the 'test' extra)")
    lt = load_test_module()
    args = lt.parse_args(["--sessions", "5", "--searches", "1", "--timeout", str(LOAD_TIMEOUT),
                          "--concurrency", "2", "--open-concurrency", "2", "--health-timeout", "10",
                          "--browser-nice", "0",
                          "--json", str(tmp_path / "load.json"), "--server-log", str(tmp_path / "server.log")])
    r = lt.run(args)
    report = capsys.readouterr().out
    assert r["started"] == 5 and r["peak_open_sessions"] == 5, report
    assert r["finished"] == 5 and r["failed"] == 0, report
    assert r["searches_finished"] == 1, report
    assert r["health_failures"] == 0, report
    # the five identical solves were computed once: every session shows the same solve time
    assert len(r["distinct_solve_time_metrics"]) == 1, report
    assert r["server_exceptions"] == 0, report


def test_monitor_lowers_only_a_browser_session_group(tmp_path):
    """The browsers' niceness must reach their autogroup (Linux shares the CPU between sessions
    first): a process leading a session of its own gets it; a process of the test's own session
    (shared with its shell) is never touched."""
    import os
    import subprocess

    lt = load_test_module()
    autogroup = Path("/proc/self/autogroup").exists()
    own = subprocess.Popen(["sleep", "30"], start_new_session=True)
    same = subprocess.Popen(["sleep", "30"])
    try:
        before = Path(f"/proc/{same.pid}/autogroup").read_text() if autogroup else None
        mon = lt.Monitor(os.getpid(), browser_nice=7)
        for proc in (own, same):
            mon.lower_group(lt.psutil.Process(proc.pid))
        if not autogroup:
            # a kernel without the autogroup scheduler: nothing to lower, and no error
            assert mon.groups_lowered == set()
            return
        assert Path(f"/proc/{own.pid}/autogroup").read_text().split()[-1] == "7"
        assert mon.groups_lowered == {own.pid}
        assert Path(f"/proc/{same.pid}/autogroup").read_text() == before
    finally:
        own.kill()
        same.kill()
        own.wait()
        same.wait()
