"""Sweeps on a real Dask cluster (``distributed``, the ``cluster`` extra): the same numbers as the local
process pool, a worker killed mid-sweep loses no point, a scheduler that does not answer is a clear error
within 10 s."""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from flexjoint.status import Status
from flexjoint.studies.sweep import ClusterError, PointCache, cluster_executor, local_executor, sweep

distributed = pytest.importorskip("distributed")
CASE = "case42a_max_payload_least_effort"


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


@pytest.mark.slow
def test_cluster_gives_the_local_pool_numbers(cluster, preset):
    sc = preset(CASE)
    with local_executor(2) as ex:
        local = sweep(sc, "motion.tf", "0.95,1.0,1.05", executor=ex, cache=PointCache())
    with cluster_executor(cluster.scheduler_address) as ex:
        remote = sweep(sc, "motion.tf", "0.95,1.0,1.05", executor=ex, cache=PointCache())
    assert local.status is Status.CONVERGED and remote.status is Status.CONVERGED, (local.message, remote.message)
    np.testing.assert_allclose(remote.grid(), local.grid(), rtol=1e-9)
    np.testing.assert_allclose(remote.grid("payload_upper"), local.grid("payload_upper"), rtol=1e-9)


@pytest.mark.slow
def test_killed_worker_loses_no_point(cluster, preset):
    """One worker process is killed (SIGKILL) after the first point: the scheduler gives its points to
    the other worker (or to the nanny's fresh one), and every point comes back converged."""
    sc = preset(CASE)
    with distributed.Client(cluster.scheduler_address, timeout="10s", set_as_default=False) as client:
        pids = client.run(os.getpid)
    killed = []

    def progress(event):
        if not killed:
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    values = "0.5:3:8"
    with cluster_executor(cluster.scheduler_address) as ex:
        r = sweep(sc, "payload.mass", values, metric="cost", executor=ex, cache=PointCache(), chain=1,
                  progress=progress)
    assert killed
    assert len(r.points) == 8 and r.status is Status.CONVERGED, r.message
    assert all(p.success and np.isfinite(p.cost) for p in r.points), [p.message for p in r.points]
    assert np.all(np.diff(r.grid("cost")) > 0)  # a heavier payload costs more effort


@pytest.mark.slow
def test_scheduler_that_does_not_answer_is_a_clear_error_within_10_s():
    t0 = time.perf_counter()
    with pytest.raises(ClusterError, match="did not answer within"):
        with cluster_executor("tcp://127.0.0.1:9"):
            pass
    assert time.perf_counter() - t0 < 10.0


@pytest.mark.slow
def test_cli_scheduler_that_does_not_answer(capsys):
    from flexjoint.cli import main
    t0 = time.perf_counter()
    rc = main(["sweep", "--preset", CASE, "--key", "motion.tf", "--values", "0.9,1.0", "--scheduler",
               "tcp://127.0.0.1:9", "--no-cache"])
    assert rc == 2 and time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err
    assert "--scheduler" in err and "did not answer" in err


# --- a scheduler address that accepts a connection and never answers (issue 29, point 6) -----------------
def test_silent_scheduler_is_refused_in_time(silent_scheduler):
    """The connect succeeds, the handshake never ends: ``distributed.Client(timeout=5)`` used to wait for good.
    Run in a thread, so a hang fails the test at 30 s instead of holding the run."""
    import threading
    outcome = []

    def connect():
        try:
            with cluster_executor(silent_scheduler):
                outcome.append("connected")
        except ClusterError as exc:
            outcome.append(exc)

    t = threading.Thread(target=connect, daemon=True)
    t.start()
    t.join(30)
    assert not t.is_alive(), "cluster_executor still waiting on a silent scheduler after 30 s"
    assert len(outcome) == 1 and isinstance(outcome[0], ClusterError), outcome
    assert "did not answer within 5 s" in str(outcome[0])


def _cli(*argv, timeout=60):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "flexjoint", *argv], capture_output=True, text=True,
                          timeout=timeout)


def test_cli_map_on_a_silent_scheduler_ends_with_an_error(silent_scheduler):
    """``map --scheduler`` on a port that never answers: exit 2 with the reason (it was still hanging at 400 s;
    the subprocess's 60 s limit fails the test instead)."""
    r = _cli("map", "--preset", CASE, "--grid", "3", "--no-cache", "--scheduler", silent_scheduler)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "--scheduler" in r.stderr and "did not answer within" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("address", ["hello world", "tcp://", "tcp://host:99999", "http://127.0.0.1:8786"])
def test_cli_scheduler_that_is_no_address_is_one_clean_error(address):
    """Refused before any connection, one message and no ``Client.__del__`` traceback after it."""
    r = _cli("map", "--preset", CASE, "--grid", "3", "--no-cache", "--scheduler", address)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "--scheduler: the scheduler address" in r.stderr and "give it like tcp://host:8786" in r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
