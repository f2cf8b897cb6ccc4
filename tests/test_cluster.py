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
