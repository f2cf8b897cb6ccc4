"""Benchmark: the workspace load-capacity map of case 4-2 and warm against cold starts per point.

1. A ``--grid`` × ``--grid`` map (default 15 × 15) of ``case42a_max_payload_least_effort`` on a local
   pool of ``--workers`` processes (default 2), no cache, ``--repeats`` times: median wall time
   (target ≤ 60 s on a 2-core machine), points converged / stalled / unreachable.
2. Per-point time of the robust maximum payload along the map's columns (chains), in one process:
   each point warm-started from its neighbour against every point cold; medians over the points both
   converged, and the largest payload difference between the two.

    python benchmarks/sweep_speed.py [--grid 15] [--repeats 3] [--workers 2] [--columns 3]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from flexjoint.files.presets import load_preset
from flexjoint.model.kernels import kernels
from flexjoint.model.kinematics import is_reachable
from flexjoint.studies.sweep import PointCache, evaluate_chain, local_executor
from flexjoint.studies.workspace import map_grid, workspace_map

PRESET = "case42a_max_payload_least_effort"


def _load_kernels(_=None) -> None:
    kernels()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=15)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--columns", type=int, default=3, help="map columns timed warm vs cold")
    args = ap.parse_args(argv)
    kernels()
    sc = load_preset(PRESET)
    times = []
    for _ in range(args.repeats):
        with local_executor(args.workers) as ex:
            list(ex.map(_load_kernels, range(args.workers)))  # workers started (not timed: a server keeps them)
            t = time.perf_counter()
            m = workspace_map(sc, args.grid, executor=ex, cache=PointCache())
            times.append(time.perf_counter() - t)
        states = [p.state for p in m.points]
        print(f"map {args.grid}×{args.grid}: {time.perf_counter() - t:.1f} s; "
              + ", ".join(f"{s} {states.count(s)}" for s in sorted(set(states))), flush=True)
    print(f"workspace map {args.grid}×{args.grid} of {PRESET}, {args.workers} workers: median "
          f"{statistics.median(times):.1f} s (min {min(times):.1f}, max {max(times):.1f}) over {len(times)} runs")

    xs, ys = map_grid(sc, args.grid)
    warm_t, cold_t, diffs, n_warm, n_both = [], [], [], 0, 0
    picks = np.linspace(1, len(xs) - 2, args.columns).round().astype(int)
    for i in picks:
        items = []
        for j, y in enumerate(ys):
            if is_reachable((xs[i], y), sc.L):
                items.append(((int(i), j), (float(xs[i]), float(y)),
                              sc.with_values({"motion.end": {"kind": "point", "point": [float(xs[i]), float(y)],
                                                             "elbow": "down"}})))
        cold = evaluate_chain(items, "max-payload", warm=False)
        warm = evaluate_chain(items, "max-payload", warm=True)
        for c, w in zip(cold, warm):
            if c["status"] == "converged" and w["status"] == "converged":
                n_both += 1
                cold_t.append(c["wall_time"])
                warm_t.append(w["wall_time"])
                n_warm += bool(w["warm"])
                diffs.append(abs(w["max_payload"] - c["max_payload"]) / c["max_payload"])
    print(f"per point along {len(picks)} map columns ({n_both} points converged both ways, {n_warm} of them "
          f"warm-started): warm median {statistics.median(warm_t):.3f} s (mean {statistics.mean(warm_t):.3f}), "
          f"cold median {statistics.median(cold_t):.3f} s (mean {statistics.mean(cold_t):.3f}); "
          f"ratio of sums cold/warm {sum(cold_t) / sum(warm_t):.2f}; largest payload difference {max(diffs):.3%}")


if __name__ == "__main__":
    main()
