"""Benchmark: Stop → result through the app's real job runner, and what the cancel checks cost.

Part 1 (latency).  A :class:`flexjoint.app.jobs.JobRunner` as the app makes it (2 solve workers,
1 search worker, warmed up).  For each job kind a long job is started, Stop (``job.cancel()``) is
pressed at a random moment while it runs (inside a step: a search's trial, a study point, an IPOPT
iteration, a collocation solve), and the time from the press to the job's result is measured:

* ``paper search``  — maximum payload of case 4-2 (a) by the paper's algorithm (step 0.2–0.3 kg, e = 0.001 kg)
* ``stiffness``     — the stiffness study preset on 24 random stiffness values + the rigid arm
* ``sweep``         — maximum payload over 48 random values of motion.tf (the sweep cache never answers)
* ``direct check``  — case 4-1 (a) by direct transcription (IPOPT, 600 intervals; the NLP built
                      beforehand in both workers, as on a warm server)
* ``hard solve``    — case 4-1 (b) (with its eq. 24 re-solves) at solver.tol = 1e-8, 60 000-node mesh cap

It prints p50 / p95 / max of Stop → result per kind and overall (target p95 ≤ 1 s), and checks that
every stopped job came back CANCELLED.

Part 2 (overhead).  Case 4-1 (a) and (b) solved in this process alternately without ``cancel``,
with a never-set ``threading.Event`` and with a never-set manager Event (an inter-process round
trip per question, asked at most every 50 ms); medians and the pairwise ratio (≈ 1.00 expected).

    python benchmarks/stop_latency.py [--trials 6] [--repeats 15] [--seed 1] [--skip-latency] [--skip-overhead]
                                      [--only "hard solve"]
"""
from __future__ import annotations

import argparse
import random
import statistics
import threading
import time

from flexjoint.app.jobs import JobRunner
from flexjoint.files.presets import load_preset
from flexjoint.status import Status


def _quantile(values, q):
    s = sorted(values)
    if not s:
        return float("nan")
    i = min(len(s) - 1, max(0, round(q * (len(s) - 1))))
    return s[i]


def _kinds(rng):
    """Each job is varied at random (so no finished job, and no cached sweep point, can answer it)
    and long enough that the press falls while it runs."""
    case42a = load_preset("case42a_max_payload_least_effort")
    case41a = load_preset("case41a_least_effort")
    case41b = load_preset("case41b_least_vibration")
    study = load_preset("stiffness_study")
    u = rng.uniform
    # (label, kind, scenario factory, options factory, latest press after the job started, s)
    return [
        ("paper search", "max_payload",
         lambda: case42a.replace(search_step=round(u(0.2, 0.3), 4), search_accuracy=0.001),
         lambda: {"method": "paper"}, 6.0),
        ("stiffness", "stiffness", lambda: study,
         lambda: {"k_values": sorted(round(10 ** u(2.7, 4.7), 1) for _ in range(24))}, 5.0),
        ("sweep", "sweep", lambda: case42a,
         lambda: {"mode": "sweep", "key": "motion.tf", "values": [round(u(0.9, 1.3), 4) for _ in range(48)],
                  "metric": "max-payload"}, 4.0),
        ("direct check", "direct_check", lambda: case41a.replace(payload=round(u(1.5, 2.5), 4)),
         lambda: {"intervals": 600}, 1.5),
        ("hard solve", "solve", lambda: case41b.replace(payload=round(u(1.5, 2.5), 4), tol=1e-8, max_nodes=60000),
         dict, 6.0),
    ]


def _wait(predicate, timeout, every=0.01):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if predicate():
            return True
        time.sleep(every)
    return predicate()


def latency(trials: int, seed: int, only=None) -> None:
    rng = random.Random(seed)
    runner = JobRunner()
    try:
        runner.warm_up()
        if not _wait(lambda: runner.manager_pid is not None, 60):
            print("the manager process did not start: quick jobs could not be stopped")
        # warm server: both solve workers have compiled the kernels and built the 600-interval NLP
        # (building it takes ~2 s once per worker and cannot be interrupted)
        warm = [runner.submit("direct_check", load_preset("case41a_least_effort").replace(payload=p), intervals=600)
                for p in (1.0, 1.25)]
        for job in warm:
            job.result(300)
        every = []
        print(f"Stop → result through JobRunner ({runner.workers} solve workers, {runner.search_workers} "
              f"search worker), {trials} presses per kind at random moments while the job runs")
        for label, kind, scenario, options, latest in _kinds(rng):
            if only and label not in only:
                continue
            lat, finished, wrong = [], 0, []
            for _ in range(trials):
                opts = options()
                job = runner.submit(kind, scenario(), time_budget=600.0, **opts)
                _wait(lambda: job.progress.state == "running", 120)
                time.sleep(rng.uniform(0.3, latest))
                if job.done():
                    finished += 1
                    continue
                t0 = time.perf_counter()
                job.cancel()
                res = job.result(120)
                dt = time.perf_counter() - t0
                if res is None or res.status is not Status.CANCELLED:
                    wrong.append(res.status if res is not None else "no result in 120 s")
                lat.append(dt)
            every += lat
            print(f"  {label:13s} p50 {_quantile(lat, 0.5):6.3f} s  p95 {_quantile(lat, 0.95):6.3f} s  "
                  f"max {max(lat, default=float('nan')):6.3f} s  ({len(lat)} stopped"
                  f"{f', {finished} finished before the press' if finished else ''}"
                  f"{f'; NOT CANCELLED: {wrong}' if wrong else ''})", flush=True)
        p95 = _quantile(every, 0.95)
        if not only:
            print(f"  {'all':13s} p50 {_quantile(every, 0.5):6.3f} s  p95 {p95:6.3f} s  max {max(every):6.3f} s  "
                  f"({len(every)} presses) — target p95 ≤ 1 s: {'met' if p95 <= 1.0 else 'NOT met'}")
    finally:
        runner.shutdown(wait=True)


def overhead(repeats: int) -> None:
    from multiprocessing.managers import SyncManager

    from flexjoint.solvers.solve import solve

    manager = SyncManager()
    manager.start()
    try:
        flags = {"none": None, "Event": threading.Event(), "manager Event": manager.Event()}
        print(f"\nCost of the cancel checks: case 4-1 solve, {repeats} alternating rounds (never-set cancels)")
        for name in ("case41a_least_effort", "case41b_least_vibration"):
            sc = load_preset(name)
            ref = solve(sc)
            times = {k: [] for k in flags}
            for _ in range(repeats):
                for k, flag in flags.items():
                    t = time.perf_counter()
                    s = solve(sc, cancel=flag)
                    times[k].append(time.perf_counter() - t)
                    assert s.status is ref.status and s.cost == ref.cost  # the same answer, bit for bit
            med = {k: statistics.median(v) for k, v in times.items()}
            ratios = {k: statistics.median(a / b for a, b in zip(times[k], times["none"])) for k in flags if k != "none"}
            print(f"  {name}: median none {med['none'] * 1e3:.1f} ms, Event {med['Event'] * 1e3:.1f} ms, "
                  f"manager Event {med['manager Event'] * 1e3:.1f} ms; pairwise ratio to none: "
                  + ", ".join(f"{k} {r:.3f}" for k, r in ratios.items()))
    finally:
        manager.shutdown()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skip-latency", action="store_true")
    ap.add_argument("--skip-overhead", action="store_true")
    ap.add_argument("--only", action="append", help="a job kind's label (repeatable), e.g. --only sweep")
    args = ap.parse_args(argv)
    if not args.skip_latency:
        latency(args.trials, args.seed, args.only)
    if not args.skip_overhead:
        overhead(args.repeats)


if __name__ == "__main__":
    main()
