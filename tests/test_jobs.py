"""The shared job runner (flexjoint.app.jobs): results, sharing, progress, cancel, failures.

Most tests share one runner with a single worker process (starting a worker costs a few
seconds: it imports scipy and loads the kernels).  The tests that break a worker on purpose
use a runner of their own.
"""
from __future__ import annotations

import math
import os
import pickle
import sys
import time
import types
from pathlib import Path

import pytest

from flexjoint.app import jobs
from flexjoint.app.jobs import JobResult, JobRunner, portable
from flexjoint.status import Status
from flexjoint.files.presets import load_preset, scenario_to_toml

ROOT = Path(__file__).resolve().parent.parent
BASE = load_preset("table1_base")
TOML = scenario_to_toml(BASE)


def toml_of(**fields) -> str:
    return scenario_to_toml(BASE.replace(**fields))


def wait_for(predicate, timeout: float, every: float = 0.1) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(every)
    return predicate()


@pytest.fixture(scope="module")
def runner():
    """One runner for this module: one solve worker, one search worker."""
    r = JobRunner(workers=1, search_workers=1)
    r.warm_up()
    yield r
    r.shutdown(wait=True)


# ------------------------------------------------------------------ in-process parts (fast)
def test_work_turns_every_failure_into_a_result():
    """_work is what the worker runs: bad TOML, bad values and internal errors are results."""
    cases = {
        "x = [": ("file", {}),
        toml_of().replace("k = [10000.0, 10000.0]", "k = [-5.0, 10000.0]"): ("arm.k[0]", {}),
        TOML: ("internal error (TypeError", {"bogus": 1}),
    }
    for text, (needle, options) in cases.items():
        res = jobs._work("solve", text, options, 5.0, None, None)
        assert isinstance(res, JobResult) and res.status is Status.FAILED and res.value is None
        assert needle in res.message and "Traceback" not in res.message and "\n" not in res.message


def test_work_reports_a_bad_method_by_name():
    res = jobs._work("max_payload", TOML, {"method": "guess"}, 5.0, None, None)
    assert res.status is Status.FAILED and "method" in res.message and "robust" in res.message


def test_portable_drops_scipy_objects_and_unpicklable_details():
    from flexjoint.solvers.solve import solve
    from flexjoint.status import Status
    from flexjoint.studies.payload import PayloadResult

    sol = solve(BASE, time_budget=30)
    assert sol.sol is not None
    with pytest.raises(Exception):
        pickle.dumps(sol)
    light = portable(sol)
    assert light.sol is None and sol.sol is not None  # the original is untouched
    assert pickle.loads(pickle.dumps(light)).cost == pytest.approx(sol.cost)
    pr = PayloadResult(method="robust", status=Status.CONVERGED, payload=1.0, message="r", solution=sol,
                       details={"lower_bound": 1.0, "f": lambda: 0, "inner": sol})
    out = pickle.loads(pickle.dumps(portable(pr)))
    assert out.solution.sol is None and out.details["inner"].sol is None
    assert set(out.details) == {"lower_bound", "inner"}
    assert portable(3) == 3 and portable(PayloadResult) is PayloadResult


def test_identical_scenarios_have_one_key_whatever_their_titles():
    renamed = BASE.replace(name="mine", title="My copy", description="x")
    assert jobs._scenario_text(BASE) == jobs._scenario_text(renamed) == BASE.canonical_toml
    key = jobs._job_key("solve", jobs._scenario_text(BASE), {}, 60.0)
    assert key == jobs._job_key("solve", jobs._scenario_text(renamed), {}, 60.0)
    assert jobs._scenario_text("x = 1") == "x = 1"
    with pytest.raises(ValueError, match="Scenario or TOML"):
        jobs._scenario_text(3)
    assert jobs._job_key("solve", TOML, {}, 60.0) != jobs._job_key("solve", toml_of(payload=3.0), {}, 60.0)
    assert jobs._job_key("solve", TOML, {}, 60.0) != jobs._job_key("solve", TOML, {"payload": 1.0}, 60.0)
    assert jobs._job_key("solve", TOML, {}, 60.0) != jobs._job_key("max_payload", TOML, {}, 60.0)
    assert jobs._job_key("solve", "not toml", {}, 60.0) == jobs._job_key("solve", "not toml", {}, 60.0)


def _only_builtins(value) -> bool:
    if isinstance(value, (tuple, list)):
        return all(_only_builtins(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _only_builtins(v) for k, v in value.items())
    return type(value) in (str, int, float, bool, type(None))


def test_progress_events_travel_as_plain_data_and_come_back_equal():
    """The manager process unpickles what its queues hold: progress records must not make it
    import the package (that cost the first search of every server ~0.7 s)."""
    import numpy as np

    from flexjoint.status import Status
    from flexjoint.studies.payload import SearchStep
    from flexjoint.studies.stiffness import StiffnessPoint
    step = SearchStep(index=np.int64(3), payload=np.float64(12.04), step=float("nan"),
                      status=Status.CONVERGED, code=np.int64(0), message="converged", end_error=1e-9,
                      nodes=151, wall_time=0.02, eps=np.float64(3e-4), upper_bound=12.044)
    point = StiffnessPoint(stiffness=500.0, max_payload=np.float64(12.54), status=Status.CONVERGED,
                           peak_deflection=(np.float64(0.14), np.float64(0.02)), vibration_rms=0.96,
                           solve_status=Status.STALLED)
    for obj in (step, point):
        record = jobs._event_record(obj)
        assert _only_builtins(record), record
        # a pickle that names no module but the builtins: the manager imports nothing to read it
        assert b"flexjoint" not in pickle.dumps(record) and b"numpy" not in pickle.dumps(record)
        back = jobs._from_record(record)
        assert type(back) is type(obj)
        assert repr(back) == repr(type(obj)(**{k: jobs._builtin(v) for k, v in vars(obj).items()}))
    assert jobs._from_record(jobs._event_record(step)).payload == 12.04
    assert jobs._from_record(jobs._event_record(point)).solve_status is Status.STALLED


def test_spawn_guard_keeps_workers_from_running_the_app(monkeypatch):
    """The folders given as ``guard_dirs`` (the app passes its own and ``app_pages/``) are never a
    worker's ``__main__``, even as ``sys.argv[0]``; other scripts only if they are argv[0]."""
    from multiprocessing import spawn

    monkeypatch.setattr(jobs, "_GUARDED_DIRS", set())
    jobs._install_spawn_guard((ROOT, ROOT / "pages"))
    fake = types.ModuleType("__main__")
    fake.__file__ = str(ROOT / "pages" / "single_solve.py")
    monkeypatch.setitem(sys.modules, "__main__", fake)
    monkeypatch.setattr(sys, "argv", [fake.__file__])
    assert "init_main_from_path" not in spawn.get_preparation_data("w")   # a page: even as argv[0]
    fake.__file__ = str(ROOT / "app.py")
    assert "init_main_from_path" not in spawn.get_preparation_data("w")
    script = ROOT / "benchmarks" / "load_test.py"
    fake.__file__ = str(script)   # a script that is not sys.argv[0]: dropped
    assert "init_main_from_path" not in spawn.get_preparation_data("w")
    from multiprocessing import process
    relative = os.path.relpath(script, process.ORIGINAL_DIR)   # argv[0] as typed: relative to the start dir
    monkeypatch.setattr(sys, "argv", [relative, "--sessions", "5"])
    assert spawn.get_preparation_data("w")["init_main_from_path"] == str(script)   # the real one is kept
    for argv in ([], [""], ["-c"]):
        monkeypatch.setattr(sys, "argv", argv)
        assert "init_main_from_path" not in spawn.get_preparation_data("w")


def test_the_runner_knows_no_app_paths_but_those_it_is_given(monkeypatch):
    """Without ``guard_dirs`` a page script that is ``sys.argv[0]`` is kept (the runner does not
    know the app); the runner passes its ``guard_dirs`` to the guard when it starts a pool."""
    from multiprocessing import spawn

    monkeypatch.setattr(jobs, "_GUARDED_DIRS", set())
    jobs._install_spawn_guard()
    page = ROOT / "pages" / "single_solve.py"
    fake = types.ModuleType("__main__")
    fake.__file__ = str(page)
    monkeypatch.setitem(sys.modules, "__main__", fake)
    monkeypatch.setattr(sys, "argv", [str(page)])
    assert spawn.get_preparation_data("w")["init_main_from_path"] == str(page)
    assert not hasattr(jobs, "_APP_DIR")
    r = JobRunner(workers=1, guard_dirs=(ROOT / "pages",))
    assert r.guard_dirs == ((ROOT / "pages").resolve(),)
    installed = []
    monkeypatch.setattr(jobs, "_install_spawn_guard", lambda dirs=(): installed.append(dirs))
    r._executor("solve")
    r.shutdown(wait=True)
    assert installed == [r.guard_dirs]


def test_the_app_guards_its_router_and_pages():
    """The app's runner (``job_widgets.runner``) guards the folder of app.py and app_pages/."""
    from flexjoint.app import APP_ROOT, PAGES_DIR, job_widgets

    assert (APP_ROOT / "app.py").is_file() and (PAGES_DIR / "home.py").is_file()
    r = job_widgets.runner()
    try:
        assert set(r.guard_dirs) == {APP_ROOT.resolve(), PAGES_DIR.resolve()}
    finally:
        job_widgets.runner.clear()
        r.shutdown(wait=True)


def _spawn() -> None:
    import multiprocessing

    p = multiprocessing.get_context("spawn").Process(target=os.getpid)
    p.start()
    p.join(60)
    assert p.exitcode == 0


def test_spawned_process_never_runs_a_main_that_is_not_argv0(monkeypatch, tmp_path):
    """A real spawn: a ``__main__`` file that is not ``sys.argv[0]`` (as Streamlit or an embedding
    program may set) is not executed in the child; the same file as the real script is (the test
    would see it)."""
    marker = tmp_path / "ran"
    script = tmp_path / "not_the_real_main.py"
    script.write_text(f"open({str(marker)!r}, 'a').write('x')\n")
    jobs._install_spawn_guard()
    fake = types.ModuleType("__main__")
    fake.__file__ = str(script)
    monkeypatch.setitem(sys.modules, "__main__", fake)
    _spawn()
    assert not marker.exists()
    monkeypatch.setattr(sys, "argv", [str(script)])
    _spawn()
    assert marker.read_text() == "x"


def test_unknown_kind_is_a_programming_error():
    r = JobRunner(workers=1)  # no pool is started for a refused submission
    with pytest.raises(ValueError, match="kind"):
        r.submit("optimise", TOML)
    assert not r._pools


# ------------------------------------------------------------------ through the worker pool
def test_solve_job_returns_a_plain_solution(runner):
    job = runner.submit("solve", TOML)
    res = job.result(120)
    assert res.ok and res.status is Status.CONVERGED and res.kind == "solve"
    sol = res.value
    assert sol.success and sol.sol is None and sol.x.shape[0] == 8
    assert res.message == sol.message and res.wall_time > 0
    assert job.done() and job.progress.state == "finished"
    assert job.result(0) is res  # the same object every time


def test_identical_submissions_share_one_job(runner):
    renamed = BASE.replace(name="shared-copy", title="another title")
    a = runner.submit("solve", BASE, owner="s1")
    b = runner.submit("solve", renamed, owner="s2")
    c = runner.submit("solve", BASE.replace(payload=1.5))
    assert a is b and a is not c
    assert a.result(120).ok and c.result(120).ok
    assert c.result().value.payload == pytest.approx(1.5)


def test_failures_come_back_as_results_and_are_not_shared(runner):
    bad = runner.submit("solve", TOML, bogus=True)
    res = bad.result(60)
    assert res.status is Status.FAILED and "bogus" in res.message and res.value is None
    again = runner.submit("solve", TOML, bogus=True)
    assert again is not bad  # a failure is computed again, not served from the map
    invalid = runner.submit("solve", TOML.replace("tf = 1.0", "tf = -1.0")).result(60)
    assert invalid.status is Status.FAILED and invalid.message.startswith("motion.tf")


def test_time_budget_gives_timed_out_and_is_not_shared(runner):
    job = runner.submit("solve", toml_of(payload=4.0), time_budget=1e-4)
    res = job.result(60)
    assert res.status is Status.BUDGET and res.value.status == "budget" and "time budget" in res.message
    assert runner.submit("solve", toml_of(payload=4.0), time_budget=1e-4) is not job


def test_search_reports_progress_and_its_result(runner):
    job = runner.submit("max_payload", TOML, method="robust")
    assert job.kind == "max_payload" and job.time_budget == jobs.DEFAULT_BUDGETS["max_payload"]
    res = job.result(240)
    assert res.status is Status.CONVERGED, res.message
    pr = res.value
    assert pr.success and pr.method == "robust" and 10.0 < pr.payload < 11.5
    assert pr.solution is not None and pr.solution.sol is None
    steps = job.progress.steps
    assert len(steps) == len(pr.history) and steps[-1].payload == pytest.approx(pr.history[-1].payload)
    assert job.worker_pid is not None and job.progress.total is None
    import psutil
    assert psutil.Process(job.worker_pid).nice() >= psutil.Process().nice() + runner.worker_nice


def test_cancel_stops_a_running_search_between_steps(runner):
    job = runner.submit("max_payload", toml_of(search_step=0.25), method="paper", owner="a")
    runner.submit("max_payload", toml_of(search_step=0.25), method="paper", owner="b")
    assert wait_for(lambda: len(job.progress.steps) >= 2, 120)
    assert job.cancel(owner="a") is False  # "b" still watches
    assert not job.cancel_requested
    assert job.cancel(owner="b") is True
    res = job.result(120)
    assert res.status is Status.CANCELLED and res.value.status == "cancelled" and "stopped by the user" in res.message
    assert res.value.payload > 0  # the best payload so far is kept
    assert job not in runner.jobs()


def test_cancel_before_start_never_runs(runner):
    # a stiff arm keeps the one solve worker busy until its 2 s budget runs out (it would
    # diverge after about 3.5 s)
    blocker = runner.submit("solve", toml_of(k=(1e9, 1e9)), time_budget=2.0)
    queued = [runner.submit("solve", toml_of(payload=p)) for p in (0.5, 0.75, 1.25)]
    last = queued[-1]
    assert last.cancel() is True
    res = last.result(60)
    assert res.status is Status.CANCELLED and res.value is None and "before it started" in res.message
    assert blocker.result(60).status is Status.BUDGET
    assert all(j.result(120).ok for j in queued[:-1])


def test_a_long_search_does_not_hold_up_solves(runner):
    search = runner.submit("max_payload", toml_of(search_step=0.2), method="paper")
    assert wait_for(lambda: search.progress.state == "running", 120)
    solved = runner.submit("solve", toml_of(payload=2.25)).result(60)
    assert solved.ok and not search.done()
    search.cancel()
    assert search.result(120).status is Status.CANCELLED


@pytest.mark.slow
def test_stiffness_study_runs_its_points_in_the_worker(runner):
    job = runner.submit("stiffness", TOML, k_values=[3000.0, 30000.0])
    res = job.result(240)
    assert res.status is Status.CONVERGED, res.message
    study = res.value
    assert [p.stiffness for p in study.points] == [3000.0, 30000.0]
    assert math.isfinite(study.rigid_max_payload) and study.details["rigid"].solution.sol is None
    p = job.progress
    assert (p.done, p.total) == (3, 3) and p.fraction == 1.0 and len(p.steps) == 3


def test_map_of_jobs_is_bounded():
    r = JobRunner(workers=1, search_workers=0, max_jobs=2)
    try:
        js = [r.submit("solve", toml_of(payload=p)) for p in (0.5, 1.0, 1.5, 2.5)]
        assert all(j.result(120).ok for j in js)
        r.submit("solve", toml_of(payload=3.0)).result(120)
        assert len(r.jobs()) == 2 and r.jobs()[-1].result(0).value.payload == 3.0
    finally:
        r.shutdown(wait=True)


@pytest.mark.slow
def test_a_worker_that_dies_is_a_failed_result_and_the_runner_recovers():
    import psutil

    r = JobRunner(workers=1, search_workers=1)
    try:
        job = r.submit("max_payload", toml_of(search_step=0.2), method="paper")
        assert wait_for(lambda: job.progress.state == "running" and job.worker_pid is not None, 120)
        psutil.Process(job.worker_pid).kill()
        res = job.result(60)
        assert res.status is Status.FAILED and "stopped unexpectedly" in res.message
        after = r.submit("max_payload", TOML, method="robust").result(240)  # on a fresh search pool
        assert after.ok and after.value.success
    finally:
        r.shutdown(wait=True)


def test_stop_during_a_running_solve_ends_it_cancelled(runner):
    """Stop acts inside the running step: a solve that needs seconds (tol 1e-8, a 60 000-node mesh
    cap, eq. 24 re-solves) stops inside its collocation loop — its own result says CANCELLED (code 7),
    not "stopped before it started" — once the manager that holds the stop flags runs."""
    assert wait_for(lambda: runner.manager_pid is not None, 60)
    hard = load_preset("case41b_least_vibration").replace(tol=1e-8, max_nodes=60000)
    job = runner.submit("solve", hard)
    assert job._cancel_event is not None  # a quick job gets a stop flag from the running manager
    assert wait_for(lambda: job.progress.state == "running", 120)
    assert job.cancel() is True
    res = job.result(120)
    assert res.status is Status.CANCELLED and res.value is not None, res.message
    assert res.value.code == 7 and res.message == "stopped by the user: the solve was stopped before it converged"
    assert job not in runner.jobs()


def test_stop_during_a_running_direct_check_ends_it_cancelled(runner):
    assert wait_for(lambda: runner.manager_pid is not None, 60)
    job = runner.submit("direct_check", BASE.replace(payload=1.75), intervals=600)
    assert wait_for(lambda: job.progress.state == "running", 120)
    assert job.cancel() is True
    res = job.result(120)
    assert res.status is Status.CANCELLED and res.value is not None, res.message
    assert res.value.solver_status == "User_Requested_Stop"



def test_a_warm_up_whose_worker_cannot_start_is_tried_again(monkeypatch):
    """A worker start that fails (BrokenPipeError) left the runner marked warm for good; it is tried
    again at the next call.  No process is started: the pool is a stand-in that fails."""
    r = JobRunner(workers=1, search_workers=0)
    calls = []

    def broken(lane="solve"):
        calls.append(lane)
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(r, "_executor", broken)
    for _ in range(2):
        with pytest.raises(BrokenPipeError):
            r.warm_up()
    assert calls == ["solve", "solve"]
    r.shutdown()
