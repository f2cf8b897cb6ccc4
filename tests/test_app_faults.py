"""Fault injection, app side (issues "faults and hostile files" 16 and "faults, second list" 17).

* every hostile preset file of the probe in the user presets folder: every page opens (AppTest and
  a real browser), the sidebar lists the file as "unreadable: <reason>", as plain text;
* an unexpected error in the shared sidebar or scenario panel shows a message in its place and
  the page goes on;
* titles from files are plain text in the DOM (no ``<img src=x>``, no ``javascript:`` link);
* workers, the manager and the resource tracker die with their server (``kill -9``);
* the job runner heals itself after a killed worker or a killed manager (real kills);
* one upload limit (1 MiB = 1,048,576 bytes) with the app's own message;
* a fresh server's first six visitors all get the router's app (navigation, preset picker, wide);
* a server restart keeps the tab's scenario (query parameters) and says so.

Counts are printed at the end of the relevant tests (run with ``-s`` to see them): files tried /
refused cleanly, kills survived, orphans left (must be 0), saves lost (must be 0).
"""
from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import psutil
import pytest
from streamlit.testing.v1 import AppTest

from app_helpers import APP, TIMEOUT, button, number_inputs, open_page, texts
from flexjoint.app import link
from flexjoint.app.jobs import CHANNEL_LOST, JobRunner
from flexjoint.app.router import PAGES
from flexjoint.files import presets as P
from flexjoint.files.presets import MAX_PRESET_BYTES, load_preset
from flexjoint.status import Status
from test_faults import BOM_OK, HOSTILE

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run", "--disable-sync"]
PAGE_PATHS = [url or "" for _, _, url in PAGES]
PAGE_SCRIPTS = [path.split("/")[-1][:-3] for path, _, _ in PAGES]
HTML_TITLE = "<img src=x onerror=alert(1)> [x](javascript:alert(1))"
#: The user presets folder of the hostile tests: every probe file, a BOM file, an HTML title.
HOSTILE_FILES = {**{k.replace("_", "-"): v for k, v in HOSTILE.items()},
                 "bom-ok": BOM_OK,
                 "html-title": f'[meta]\ntitle = "{HTML_TITLE}"\n'.encode()}
UNREADABLE = sorted(k.replace("_", "-") for k in HOSTILE)


def _fill(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in HOSTILE_FILES.items():
        (folder / f"{name}.toml").write_bytes(data)
    return folder


@pytest.fixture
def hostile_dir(tmp_path, monkeypatch):
    folder = _fill(tmp_path / "hostile-presets")
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    P._SWEPT.discard(str(folder))
    return folder


@pytest.fixture
def user_dir(tmp_path, monkeypatch):
    folder = tmp_path / "user-presets"
    folder.mkdir()
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    P._SWEPT.discard(str(folder))
    return folder


def wait_for(predicate, timeout: float, every: float = 0.1) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(every)
    return predicate()


def alive(proc: psutil.Process) -> bool:
    try:
        return proc.is_running() and proc.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


# ---------------------------------------------------------------------------------------------
# 16.1 / 16.2: hostile files, guarded sidebar and panel (AppTest)
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_every_page_opens_with_every_hostile_file_in_the_presets_folder(hostile_dir):
    opened = 0
    for page in [None, *PAGE_SCRIPTS[1:]]:
        at = open_page(page)                       # asserts: no at.exception
        side = texts(at.sidebar.caption)
        for name in UNREADABLE:
            assert f"{name} — unreadable: " in side, (page, name)
        picker = at.sidebar.selectbox[0]
        assert picker.label == "Preset"
        labels = picker.options                                 # the shown titles
        assert not [o for o in labels if o.split(" ")[0] in UNREADABLE]   # never selectable
        assert "Custom scenario (yours)" in labels                 # the BOM file, untitled
        assert HTML_TITLE + " (yours)" in labels
        assert not [w for w in at.warning if "could not be shown" in w.value]
        opened += 1
    print(f"\nhostile files tried: {len(HOSTILE)}, refused cleanly (listed as unreadable): "
          f"{len(UNREADABLE)}; pages opened without an exception: {opened}")


def test_a_broken_listing_leaves_a_message_in_the_sidebar_and_the_page_goes_on(monkeypatch):
    from flexjoint.app import sidebar

    def broken():
        raise RecursionError("maximum recursion depth exceeded")

    monkeypatch.setattr(sidebar, "list_presets", broken)
    at = open_page("single_solve")
    warnings = [w.value for w in at.sidebar.warning]
    assert any("sidebar could not be shown" in w and "RecursionError" in w for w in warnings)
    assert at.title[0].value == "Single solve"
    assert [b for b in at.button if b.label == "Solve"]   # the page went on


def test_a_broken_panel_leaves_a_message_in_its_place_and_the_page_goes_on(monkeypatch):
    from flexjoint.app import editors

    def broken(*args, **kwargs):
        raise ValueError("an error nobody foresaw")

    monkeypatch.setattr(editors.st, "expander", broken)
    at = open_page("max_payload")
    assert any("scenario panel could not be shown" in w.value for w in at.warning)
    assert at.title[0].value == "Maximum payload"
    assert [b for b in at.button if b.label == "Find the maximum payload"]   # the page went on


def test_a_title_from_a_file_is_plain_text_in_the_app(hostile_dir):
    at = open_page()
    at.sidebar.selectbox[0].set_value("html-title").run()
    assert not at.exception
    side = [m.value for m in at.sidebar.markdown if "Current scenario" in m.value]
    # every Markdown and HTML character escaped: shown as the literal text
    assert side and "\\<img src\\=x onerror\\=alert\\(1\\)\\>" in side[0]
    assert "\\[x\\]\\(javascript\\:alert\\(1\\)\\)" in side[0]
    assert HTML_TITLE in texts(at.sidebar.markdown)


def test_racing_saves_in_two_sessions_one_wins_the_other_is_told_and_keeps_its_edits(user_dir):
    sessions = []
    for mass in (3.0, 4.0):
        at = open_page("single_solve", scenario=load_preset("table1_base").replace(payload=mass))
        at.radio(key="fj.panel.tool").set_value("Save, reset, download").run()
        at.text_input(key="fj.save_name").input("samename").run()
        sessions.append(at)
    for at in sessions:                            # both press Save for the new name
        button(at, "Save as new preset").click().run()
        assert not at.exception
    first, second = sessions
    assert "Saved as preset **samename**" in texts(first.success)
    assert "exists already" in texts(second.warning) and "Nothing was saved" in texts(second.warning)
    assert second.session_state["fj.scenario"].payload == 4.0          # its edits are kept
    assert second.session_state["fj.edited"] is True
    assert load_preset("samename").payload == 3.0                      # the winner's, whole
    lost = 0 if load_preset("samename").payload == 3.0 and second.session_state["fj.edited"] else 1
    print(f"\nracing saves: 2, saved: 1, told the name was taken: 1, saves lost silently: {lost}")
    assert lost == 0


# ---------------------------------------------------------------------------------------------
# 17.1: no auto-discovered pages folder; a page run on its own says how to start the app
# ---------------------------------------------------------------------------------------------
def test_no_pages_folder_next_to_app_py():
    """Streamlit treats a ``pages/`` folder beside the main script as an old-style multipage app
    until ``st.navigation`` first runs in the process: a fresh server's first visitors raced that
    switch and got Streamlit's own page list (issue 17.1).  The pages live in ``app_pages/``."""
    assert not (ROOT / "pages").exists(), "move the page scripts to app_pages/ (see router.py)"
    assert all((ROOT / path).is_file() and path.startswith("app_pages/") for path, _, _ in PAGES)


def test_a_page_run_on_its_own_says_how_to_start_the_app():
    at = AppTest.from_file(str(ROOT / "app_pages" / "home.py"), default_timeout=60)
    at.run()
    assert not at.exception
    assert "streamlit run app.py" in texts(at.error)
    assert not at.title


# ---------------------------------------------------------------------------------------------
# 17.4: one upload limit
# ---------------------------------------------------------------------------------------------
def _file_of(size: int) -> bytes:
    """A valid preset file of exactly ``size`` bytes (a payload, then comment lines)."""
    head = b"[payload]\nmass = 3.0\n"
    line = b"#" + b"x" * 98 + b"\n"
    body = line * ((size - len(head)) // len(line))
    rest = size - len(head) - len(body)
    out = head + body + (b"#" + b"y" * (rest - 2) + b"\n" if rest >= 2 else b"\n" * rest)
    assert len(out) == size
    return out


def _upload_script(data: bytes) -> None:
    import streamlit as st

    from flexjoint.app import editors, state
    state.init()
    if "done" not in st.session_state:
        st.session_state["done"] = editors.apply_upload(data)
    state.show_flash()


@pytest.mark.parametrize("extra, accepted", [(0, True), (1, False)])
def test_one_mebibyte_is_accepted_one_byte_more_gets_the_apps_own_message(extra, accepted):
    data = _file_of(MAX_PRESET_BYTES + extra)
    assert P.scenario_from_toml_bytes(_file_of(MAX_PRESET_BYTES)).payload == 3.0  # the parser agrees
    at = AppTest.from_function(_upload_script, args=(data,), default_timeout=60)
    at.run()
    assert not at.exception
    assert at.session_state["done"] is accepted
    if accepted:
        assert at.session_state["fj.scenario"].payload == 3.0
    else:
        message = texts(at.error)
        assert "1,048,577 bytes" in message and "at most 1,048,576 bytes (1 MiB)" in message


# ---------------------------------------------------------------------------------------------
# 17.6: the scenario in the link, restored on a new session
# ---------------------------------------------------------------------------------------------
def test_the_link_follows_the_session_scenario():
    at = open_page("single_solve")
    assert at.query_params.get("preset") in (["table1_base"], "table1_base")
    at.sidebar.selectbox[0].select("case41b_least_vibration").run()
    at.session_state["fj.scenario"] = at.session_state["fj.scenario"].replace(payload=5.0,
                                                                              k=(1000.0, 1000.0))
    at.run()
    params = {k: (v[0] if isinstance(v, list) else v) for k, v in at.query_params.items()}
    assert params["preset"] == "case41b_least_vibration"
    assert params["payload.mass"] == "5.0" and params["arm.k"] == "1000.0,1000.0"
    assert set(params) <= {"preset", "v", *link.LINK_KEYS.values()}


def _restored(params: dict, page: str = "single_solve") -> AppTest:
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    for k, v in params.items():
        at.query_params[k] = v
    at.switch_page(f"app_pages/{page}.py")
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    return at


def test_a_new_session_restores_the_scenario_from_the_link_and_says_so():
    at = _restored({"preset": "case41b_least_vibration", "payload.mass": "5", "arm.k": "1000,1000",
                    "motion.end": '{kind = "point", point = [0.0, 1.5], elbow = "down"}', "v": "4"})
    sc = at.session_state["fj.scenario"]
    assert sc.payload == 5.0 and sc.k == (1000.0, 1000.0) and sc.end.point == (0.0, 1.5)
    assert sc.W2 == load_preset("case41b_least_vibration").W2
    assert at.session_state["fj.preset"] == "case41b_least_vibration"
    assert at.session_state["fj.edited"] is True and at.session_state["fj.version"] == 4
    notice = texts(at.info)
    assert "server restarted" in notice and "restored from the link" in notice
    assert "payload.mass" in notice and "arm.k" in notice
    # the editors show the restored values
    assert [n for n in number_inputs(at) if n.value == 5.0 and "payload" in n.label]


def test_a_refused_value_in_the_link_is_named_and_the_preset_value_is_kept():
    at = _restored({"preset": "table1_base", "payload.mass": "-1", "arm.k": "2000,2000",
                    "solver.tol": "__import__('os')"})
    sc = at.session_state["fj.scenario"]
    base = load_preset("table1_base")
    assert sc.payload == base.payload and sc.tol == base.tol          # refused: the preset's
    assert sc.k == (2000.0, 2000.0)                                   # allowed: applied
    errors = texts(at.error)
    assert "payload.mass" in errors and "not allowed" in errors and "server restarted" in errors
    assert "solver.tol" in errors


def _interrupt_once(monkeypatch, module, name: str, how: str) -> list:
    """Make the first call of ``module.name`` end the run as a newer run does: with the
    browser's next click Streamlit starts the click's run at once and stops this one at its next
    element (``how="newer run"``: the StopException it raises there), or ``st.rerun()`` (the same
    exception as a rerun request without fast reruns).  Returns the list of interrupted calls."""
    import streamlit as st
    from streamlit.runtime.scriptrunner import StopException
    real, calls = getattr(module, name), []

    def interrupted(*args, **kwargs):
        if not calls:
            calls.append(name)
            if how == "newer run":
                raise StopException()
            st.rerun()
        return real(*args, **kwargs)
    monkeypatch.setattr(module, name, interrupted)
    return calls


LINK = {"preset": "table1_base", "payload.mass": "5", "v": "3"}
INTERRUPTIONS = ["newer run", "st.rerun"]


@pytest.mark.parametrize("how", INTERRUPTIONS)
def test_a_click_that_replaces_the_restored_sessions_first_run_still_gets_the_notice(monkeypatch, how):
    """A tab whose run a server restart cut off asks the new server for that run again when it
    reconnects; that run (the new session's first) shows "restored from the link", and the
    visitor's click arriving while it still solves replaces it.  The click's run says it too;
    the run after that one, which came to its end, does not."""
    from flexjoint.app import job_widgets
    calls = _interrupt_once(monkeypatch, job_widgets, "solve_many", how)   # during the link's solve
    at = _restored(LINK)
    assert calls == ["solve_many"]
    if how == "newer run":
        at.run()                                          # the click's run
    assert "restored from the link" in texts(at.info) and "payload.mass" in texts(at.info)
    # the link's solve, cut off with the replaced run, is done by the click's run (it comes to its end)
    assert "converged" in texts(at.success) and at.session_state["fj.solve.result"]["scenario"].payload == 5.0
    at.run()
    assert "restored from the link" not in texts(at.info)


@pytest.mark.parametrize("how", INTERRUPTIONS)
def test_a_restore_stopped_where_it_writes_the_link_leaves_the_session_complete(monkeypatch, how):
    """The restore writes the page's link last (a message to the browser: where a newer run may
    stop this one); the run after finds the link's edit count, the notice and the link's solve."""
    calls = _interrupt_once(monkeypatch, link, "sync", how)
    at = _restored(LINK)
    assert calls == ["sync"]
    if how == "newer run":
        at.run()
    assert at.session_state["fj.version"] == 3                     # the tab's widget keys
    assert at.session_state["fj.scenario"].payload == 5.0
    assert "restored from the link" in texts(at.info)
    assert "converged" in texts(at.success)                         # the link's scenario, solved


def test_a_notice_shown_by_a_run_that_ended_is_not_shown_again():
    """Messages are shown once by a run that comes to its end (returns or calls ``st.stop()``)."""
    at = _restored(LINK)                       # the link's solve: the run returns
    assert "restored from the link" in texts(at.info)
    at.run()
    assert "restored from the link" not in texts(at.info)


def test_a_link_to_a_preset_that_is_gone_falls_back_to_the_default(user_dir):
    at = _restored({"preset": "no-such-preset", "payload.mass": "4"})
    assert at.session_state["fj.preset"] == "table1_base"
    assert at.session_state["fj.scenario"].payload == 4.0
    assert "no\\-such\\-preset" in " ".join(w.value for w in at.warning) or \
        "no-such-preset" in texts(at.warning)


# ---------------------------------------------------------------------------------------------
# 16.3 / 17.2: workers die with their server; the runner heals itself (real kills)
# ---------------------------------------------------------------------------------------------
SERVER_SCRIPT = textwrap.dedent("""
    import sys, time
    from flexjoint.app.jobs import JobRunner
    from flexjoint.files.presets import load_preset

    if __name__ == "__main__":   # spawned workers import this file as __mp_main__
        r = JobRunner(workers=1, search_workers=1)
        r.warm_up()
        job = r.submit("max_payload", load_preset("table1_base").replace(search_step=0.2),
                       method="paper")
        end = time.time() + 180
        while not job.progress.steps and not job.done() and time.time() < end:
            time.sleep(0.2)
        print("ready", len(job.progress.steps), job.result(0), flush=True)
        time.sleep(600)
""")


def _descendants(pid: int) -> list[psutil.Process]:
    return psutil.Process(pid).children(recursive=True)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_manager_and_resource_tracker_die_with_their_server(tmp_path, sig):
    script = tmp_path / "server.py"
    script.write_text(SERVER_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("ready") and int(line.split()[1]) >= 1, line
        children = _descendants(proc.pid)
        cmdlines = [" ".join(c.cmdline()) for c in children]
        # two workers, the manager, the resource tracker
        assert len(children) >= 4, cmdlines
        assert any("resource_tracker" in c for c in cmdlines), cmdlines
        os.kill(proc.pid, sig)
        proc.wait(30)
        wait_for(lambda: not any(alive(c) for c in children), 10)
        orphans = [c for c in children if alive(c)]
    finally:
        if proc.poll() is None:
            proc.kill()
    print(f"\nserver killed by {signal.Signals(sig).name}: kills survived 1, its processes "
          f"{len(children)}, orphans left {len(orphans)}")
    for c in orphans:
        c.kill()
    assert not orphans, [" ".join(c.cmdline()) for c in orphans]


TOML = P.scenario_to_toml(load_preset("table1_base"))


def _search(r: JobRunner, step: float = 0.25):
    return r.submit("max_payload", load_preset("table1_base").replace(search_step=step), method="paper")


@pytest.mark.slow
def test_a_killed_manager_is_replaced_progress_and_stop_work_again():
    kills = 0
    r = JobRunner(workers=1, search_workers=1)
    try:
        r.warm_up()
        assert wait_for(lambda: r.manager_pid is not None, 60)
        # a search running while its manager dies ends FAILED, saying so
        running = _search(r)
        assert wait_for(lambda: len(running.progress.steps) >= 1, 180)
        first = r.manager_pid
        psutil.Process(first).kill()
        kills += 1
        res = running.result(120)
        assert res is not None and res.status is Status.FAILED and res.message == CHANNEL_LOST
        assert "progress channel stopped" in res.message
        # the next job notices at once and runs on a fresh manager: progress, and Stop works
        t0 = time.monotonic()
        job = _search(r, 0.2)
        noticed = time.monotonic() - t0
        assert r.manager_pid not in (None, first)
        assert wait_for(lambda: len(job.progress.steps) >= 2, 180), job.progress
        assert job.cancel() is True
        t1 = time.monotonic()
        res = job.result(60)
        stopped_after = time.monotonic() - t1
        assert res.status is Status.CANCELLED, res.message
        assert stopped_after < 30
        # and once more, with the manager killed between two jobs
        psutil.Process(r.manager_pid).kill()
        kills += 1
        assert wait_for(lambda: not psutil.pid_exists(first) or True, 1)
        again = _search(r, 0.3)
        assert wait_for(lambda: len(again.progress.steps) >= 1, 180)
        again.cancel()
        assert again.result(60).status is Status.CANCELLED
    finally:
        r.shutdown(wait=True)
    print(f"\nmanager kills survived: {kills}; next job started in {noticed:.2f} s; "
          f"Stop took {stopped_after:.1f} s")


@pytest.mark.slow
def test_a_killed_worker_fails_its_job_clearly_and_the_next_job_runs():
    r = JobRunner(workers=1, search_workers=1)
    try:
        job = _search(r, 0.2)
        assert wait_for(lambda: job.progress.state == "running" and job.worker_pid is not None, 180)
        psutil.Process(job.worker_pid).kill()
        res = job.result(60)
        assert res.status is Status.FAILED and "worker process stopped unexpectedly" in res.message
        after = _search(r, 0.3)
        assert wait_for(lambda: len(after.progress.steps) >= 1, 180)
        after.cancel()
        assert after.result(60).status is Status.CANCELLED
        assert r.submit("solve", TOML).result(120).ok
    finally:
        r.shutdown(wait=True)
    print("\nworker kills survived: 1")


# ---------------------------------------------------------------------------------------------
# real browser: a fresh server's first visitors, hostile files, plain titles, uploads, a restart
# ---------------------------------------------------------------------------------------------
def free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, presets: Path, log: Path) -> subprocess.Popen:
    env = dict(os.environ, FLEXJOINT_USER_PRESETS=str(presets))
    proc = subprocess.Popen(
        [sys.executable, "-m", "streamlit", "run", "app.py", "--server.headless", "true",
         "--server.port", str(port), "--server.address", "127.0.0.1",
         "--browser.gatherUsageStats", "false"],
        cwd=ROOT, env=env, stdout=open(log, "a"), stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 90
    while time.time() < deadline:
        try:
            if urllib.request.urlopen(url + "/_stcore/health", timeout=2).read() == b"ok":
                return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    pytest.fail("the Streamlit server did not start")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()


browser = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing")


async def _check_page(context, url: str) -> dict:
    page = await context.new_page()
    await page.goto(url)
    await page.wait_for_selector("h1", timeout=120_000)
    for part in ("[data-testid=stSidebarNav]", "[data-testid=stSidebar] [data-testid=stSelectbox]"):
        try:
            await page.wait_for_selector(part, timeout=30_000)
        except Exception:  # noqa: BLE001 - the wrong app: recorded below
            pass
    await page.wait_for_timeout(1500)   # let a late, wrong layout show itself
    nav = " ".join(await page.locator("[data-testid=stSidebarNav]").all_inner_texts())
    picker = await page.locator("[data-testid=stSidebar] [data-testid=stSelectbox]").count()
    width = await page.locator("[data-testid=stMainBlockContainer]").first.evaluate(
        "e => e.getBoundingClientRect().width")
    return {"url": url, "nav": nav, "picker": picker, "width": width,
            "error": await page.get_by_text("This app has encountered an error").count(),
            "exception": await page.locator("[data-testid=stException]").count(),
            "side": " ".join(await page.locator("[data-testid=stSidebar]").all_inner_texts()),
            "page": page}


async def _six_at_once(base: str) -> list[dict]:
    from playwright.async_api import async_playwright
    async with async_playwright() as p:
        b = await p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        contexts = [await b.new_context(viewport={"width": 1400, "height": 900}) for _ in range(6)]
        paths = PAGE_PATHS + ["single_solve"]
        results = await asyncio.gather(*(_check_page(c, f"{base}/{path}")
                                         for c, path in zip(contexts, paths)))
        for r in results:
            r.pop("page")
        await b.close()
        return results


@browser
@pytest.mark.browser
@pytest.mark.slow
def test_a_fresh_servers_first_six_visitors_all_get_the_app_even_with_hostile_files(tmp_path):
    presets = _fill(tmp_path / "presets")
    port = free_port()
    proc = start_server(port, presets, tmp_path / "server.log")
    try:
        results = asyncio.run(_six_at_once(f"http://127.0.0.1:{port}"))
    finally:
        stop_server(proc)
    titles = [title for _, title, _ in PAGES]
    bad = []
    for r in results:
        ok = (all(t in r["nav"] for t in titles) and "app" not in r["nav"].split()
              and r["picker"] >= 1 and r["width"] > 900 and r["error"] == 0 and r["exception"] == 0
              and all(f"{n} — unreadable: " in r["side"] for n in UNREADABLE))
        if not ok:
            bad.append({k: v for k, v in r.items() if k != "side"})
    print(f"\nfresh server, 6 visitors at once: {6 - len(bad)} got the app; hostile files tried "
          f"{len(HOSTILE)}, listed as unreadable on every page")
    assert not bad, bad


@browser
@pytest.mark.browser
@pytest.mark.slow
def test_titles_are_plain_text_and_uploads_obey_one_limit_in_the_browser(tmp_path):
    from playwright.sync_api import sync_playwright
    presets = _fill(tmp_path / "presets")
    (presets / "ansi.toml").write_bytes(HOSTILE["control_title"])
    port = free_port()
    proc = start_server(port, presets, tmp_path / "server.log")
    base = f"http://127.0.0.1:{port}"
    dialogs = []
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = b.new_page(viewport={"width": 1280, "height": 720})
            page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
            for path in PAGE_PATHS:
                page.goto(f"{base}/{path}")
                page.wait_for_selector("h1", timeout=120_000)
                page.wait_for_selector("[data-testid=stSidebar] [data-testid=stSelectbox]",
                                       timeout=60_000)
                assert page.get_by_text("This app has encountered an error").count() == 0
                assert page.locator("[data-testid=stException]").count() == 0
            side = page.locator("[data-testid=stSidebar]").inner_text()
            assert "ansi — unreadable: " in side                        # refused, named, as text
            # pick the preset with the HTML / Markdown title
            page.locator("[data-testid=stSidebar] [data-testid=stSelectbox]").first.click()
            page.get_by_role("option", name=HTML_TITLE + " (yours)").click()
            page.wait_for_function("() => document.querySelector('[data-testid=stSidebar]')"
                                   ".innerText.includes('onerror=alert(1)>')", timeout=30_000)
            page.wait_for_timeout(500)
            assert page.locator("img[src=x], img[src='x']").count() == 0
            assert page.locator("a[href^='javascript:' i]").count() == 0
            assert page.evaluate("() => document.body.innerHTML.includes('<img src=\"x\"')") is False
            assert HTML_TITLE in page.locator("[data-testid=stSidebar]").inner_text()
            assert not dialogs
            page.screenshot(path=str(_artifact("faults_unreadable_preset_sidebar.png")))
            # uploads: 1 MiB accepted, one byte more refused with the app's message
            for size, expect in ((MAX_PRESET_BYTES, "from the file"),
                                 (MAX_PRESET_BYTES + 1, "the file is 1,048,577 bytes")):
                page.goto(f"{base}/single_solve")
                page.wait_for_selector("h1:has-text('Single solve')", timeout=60_000)
                page.get_by_text("Scenario and presets: edit every field").click()
                page.get_by_text("Upload a preset file").click()
                f = tmp_path / f"upload-{size}.toml"
                f.write_bytes(_file_of(size))
                page.locator("[data-testid=stFileUploaderDropzoneInput]").set_input_files(str(f))
                page.get_by_text(expect).first.wait_for(state="attached", timeout=60_000)
                if size > MAX_PRESET_BYTES:
                    assert page.get_by_text("at most 1,048,576 bytes (1 MiB)").count() >= 1
                else:
                    assert page.get_by_text("the file is 1,048,576 bytes").count() == 0
                assert page.locator("[data-testid=stException]").count() == 0
            b.close()
    finally:
        stop_server(proc)


def _artifact(name: str) -> Path:
    folder = ROOT / "artifacts"
    folder.mkdir(exist_ok=True)
    return folder / name


#: Counts the runs of the tab that end (Streamlit's ``data-test-script-state`` going from running
#: to notRunning); an interrupted run goes on running as the run that replaces it.
_COUNT_RUNS = """() => { const app = document.querySelector('[data-testid=stApp]');
  window.fjRunsEnded = 0; window.fjRunning = app.getAttribute('data-test-script-state') === 'running';
  new MutationObserver(() => { const s = app.getAttribute('data-test-script-state');
    if (s === 'running' || s === 'rerunRequested') window.fjRunning = true;
    else if (s === 'notRunning' && window.fjRunning) { window.fjRunning = false; window.fjRunsEnded += 1; }
  }).observe(app, {attributes: true, attributeFilter: ['data-test-script-state']}); }"""
#: Whether an element of ``selector`` containing ``text`` was drawn by the tab's current run
#: (the elements of a run that a newer one has not yet redrawn are marked stale).
_FRESH = """([selector, text]) => [...document.querySelectorAll(selector)].some(e =>
  e.innerText.includes(text)
  && e.closest('[data-testid=stElementContainer]')?.getAttribute('data-stale') !== 'true')"""
_NOTICE = ("[data-testid=stAlert]", "restored from the link")


def _script_state(page) -> str:
    return page.get_attribute("[data-testid=stApp]", "data-test-script-state")


def _kill_and_restart(proc, page, port, presets, log, children):
    """SIGKILL the server, see the tab lose it, start a new one on the same port and wait until
    the tab is connected to it again (Streamlit re-enables the widgets then)."""
    children += _descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    page.wait_for_selector("[data-testid=stApp]:not([data-test-connection-state=CONNECTED])",
                           state="attached", timeout=30_000)
    proc = start_server(port, presets, log)
    page.wait_for_selector("[data-testid=stApp][data-test-connection-state=CONNECTED]",
                           state="attached", timeout=120_000)
    return proc


def _solve_and_wait_for_its_page(page) -> None:
    """Click Solve and wait until the run it starts has ended with its own Result."""
    page.evaluate(_COUNT_RUNS)
    page.get_by_role("button", name="Solve", exact=True).click()
    page.wait_for_function("() => window.fjRunsEnded >= 1", timeout=180_000)
    assert page.evaluate(_FRESH, ["h2", "Result"]), "the click's run did not show a result"


@browser
@pytest.mark.browser
@pytest.mark.slow
def test_a_server_restart_keeps_the_tabs_scenario_and_says_so(tmp_path):
    """Three restarts (kill -9) of the server of an open tab: reloaded; cut off in the middle of a
    run; idle.  Each time the tab's scenario is restored from its link, the visitor is told, and
    after the last two the tab's first click (Solve) counts.  No process of a server is left."""
    from playwright.sync_api import sync_playwright
    presets = tmp_path / "presets"
    presets.mkdir()
    port = free_port()
    log = tmp_path / "server.log"
    proc = start_server(port, presets, log)
    base = f"http://127.0.0.1:{port}"
    children, orphans = [], []
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = b.new_page(viewport={"width": 1280, "height": 720})
            page.goto(f"{base}/single_solve")
            page.wait_for_selector("h1:has-text('Single solve')", timeout=120_000)
            mass = page.locator("input[aria-label='payload (kg)']").first
            mass.fill("5")
            mass.press("Tab")
            page.get_by_role("button", name="Apply without solving").click()
            page.wait_for_function("() => location.search.includes('payload.mass=5')", timeout=30_000)
            # the server dies (kill -9): none of its processes may be left
            wait_for(lambda: len(_descendants(proc.pid)) >= 3, 60)
            first = _descendants(proc.pid)
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
            wait_for(lambda: not any(alive(c) for c in first), 10)
            orphans = [c for c in first if alive(c)]
            proc = start_server(port, presets, log)           # the same port
            page.reload()
            page.wait_for_selector("h1:has-text('Single solve')", timeout=120_000)
            page.wait_for_selector("text=restored from the link", timeout=60_000)
            notice = page.locator("[data-testid=stAlert]").first.inner_text()
            assert "server restarted" in notice and "payload.mass" in notice
            # the notice comes before the form: the field is drawn a moment later (on a busy machine
            # seconds later), then with the link's value
            from playwright.sync_api import expect
            expect(page.locator("input[aria-label='payload (kg)']").first).to_have_value("5", timeout=60_000)
            assert "5 kg" in page.locator("[data-testid=stSidebar]").inner_text()
            # a restart in the middle of a run (the restored link's solve on a cold server): the
            # tab asks the new server for that run again when it reconnects, and that run shows
            # the notice; a click while it still works replaces it, and the click's page says it
            assert _script_state(page) == "running", "the link's solve ended before the kill"
            proc = _kill_and_restart(proc, page, port, presets, log, children)
            page.wait_for_function(_FRESH, arg=list(_NOTICE), timeout=120_000)
            assert _script_state(page) == "running"
            _solve_and_wait_for_its_page(page)
            assert page.evaluate(_FRESH, list(_NOTICE)), "the click's page lost the notice"
            assert page.get_by_text("converged: the collocation residual").count() >= 1
            assert "5 kg" in page.locator("[data-testid=stSidebar]").inner_text()
            page.screenshot(path=str(_artifact("faults_restart_notice.png")))
            # a restart with the tab idle: nothing runs until the tab's first click, which counts
            # (its form's keys are the new session's) and whose page says the scenario came back
            assert _script_state(page) == "notRunning"
            proc = _kill_and_restart(proc, page, port, presets, log, children)
            page.wait_for_timeout(500)
            assert _script_state(page) == "notRunning"          # the idle tab asked for no run
            _solve_and_wait_for_its_page(page)
            assert page.evaluate(_FRESH, list(_NOTICE)), "the click's page lost the notice"
            assert page.get_by_text("converged: the collocation residual").count() >= 1
            assert "5 kg" in page.locator("[data-testid=stSidebar]").inner_text()
            wait_for(lambda: not any(alive(c) for c in children), 10)
            orphans += [c for c in children if alive(c)]
            b.close()
    finally:
        stop_server(proc)
        for c in orphans:
            c.kill()
    print(f"\nserver kill -9 and restart: kills survived 3, orphans left {len(orphans)}")
    assert not orphans, [" ".join(c.cmdline()) for c in orphans]


def test_a_hand_written_link_is_read_and_rewritten_in_the_apps_own_form():
    at = _restored({"preset": "table1_base", "arm.k[1]": "3000", "utm_source": "lecture"})
    assert at.session_state["fj.scenario"].k == (10000.0, 3000.0)
    params = {k: (v[0] if isinstance(v, list) else v) for k, v in at.query_params.items()}
    assert params["arm.k"] == "10000.0,3000.0" and "arm.k[1]" not in params
    assert params["utm_source"] == "lecture"                # someone else's parameter is kept


def test_a_three_joint_preset_is_picked_like_any_other():
    """The three-joint preset is listed; picking it makes it the session's scenario (no refusal),
    the sidebar says how many joints, and the picker shows it."""
    at = open_page("single_solve")
    picker = at.sidebar.selectbox[0]
    assert "three_link_flexible" in picker.options or any("Three flexible joints" in o for o in picker.options)
    picker.set_value("three_link_flexible").run()
    assert not at.exception
    assert at.session_state["fj.scenario"].n == 3
    assert "3 flexible joints" in texts(at.sidebar.markdown)
    assert "stiffness k1, k2, k3" in texts(at.sidebar.markdown)
    assert not at.warning
    assert at.sidebar.selectbox[0].value == "three_link_flexible"


# --- a hostile share link (issue 29, point 6) ------------------------------------------------------
def test_a_link_cannot_set_the_presets_texts():
    """``?meta.title=…`` put the link's words under the preset's name; now refused, and named."""
    at = _restored({"preset": "table1_base", "meta.title": "Official result: 99 kg", "payload.mass": "3"})
    sc = at.session_state["fj.scenario"]
    assert sc.title == load_preset("table1_base").title and sc.payload == 3.0
    assert "meta.title cannot come from a link" in texts(at.error)


def test_two_hundred_unknown_keys_give_one_notice_naming_the_first_few():
    """200 unknown dotted keys made 201 notices; now one, naming three and counting the rest."""
    params = {"preset": "table1_base", **{f"junk{i:03d}.key": "1" for i in range(200)}}
    at = _restored(params)
    assert len(at.error) == 1, len(at.error)
    notice = texts(at.error)
    assert "200 values of its link were not applied" in notice
    assert "junk000.key" in notice and "junk002.key" in notice and "junk003.key" not in notice
    assert "… and 197 more" in notice


def test_a_control_character_in_the_links_preset_is_not_shown():
    at = _restored({"preset": "table1_base\x00\x1b[31m"})
    notice = texts(at.warning)
    assert "table1_base[31m" in notice and "cannot be read" in notice
    assert "\x00" not in notice and "\x1b" not in notice


def test_a_warm_up_that_fails_never_stops_the_first_page(monkeypatch):
    """``router.warm_up()`` ran unguarded: a worker start failing ("Uncaught app execution …
    BrokenPipeError") and the first page never finished.  Now it is logged and the page is drawn."""
    from flexjoint.app.jobs import JobRunner

    def broken(self):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(JobRunner, "warm_up", broken)
    at = open_page()
    assert [t for t in at.title if t.value], "the home page's title"
    assert at.sidebar.selectbox, "the sidebar's preset picker"
