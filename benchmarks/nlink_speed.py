"""Benchmark: arms of n joints — derivation and code generation from a cold cache, the single
solve, the robust maximum payload and the direct method's (medians), on the shipped presets of one,
two, three (and, with ``--n 4``, four) joints.

    python benchmarks/nlink_speed.py [--repeats 5] [--n 1 2 3 4] [--skip-cold] [--skip-direct]

Per n the solve (A), the robust search (B) and the direct method (C, IPOPT on 100 Hermite–Simpson
intervals) run in turn in every round; the script prints their medians, the robust payload's
difference from the direct one and the median pairwise ratio C/B.

The cold figure runs ``kernels(n)`` in a fresh process with an empty kernel cache (the time a first
user of that n waits once; afterwards the source is read from the cache).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from flexjoint.files.presets import load_preset
from flexjoint.model.kernels import kernels
from flexjoint.solvers.solve import solve
from flexjoint.studies.payload import max_payload, robust_max_payload

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from payload_speed import timed  # noqa: E402 - one timer for the benchmarks of the searches

PRESETS = {1: "one_link_flexible", 2: "case42a_max_payload_least_effort", 3: "three_link_flexible",
           4: "four_link_flexible"}


def cold(n: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", f"from flexjoint.model.kernels import kernels; kernels({n})"],
                       check=True, env={**os.environ, "FLEXJOINT_CACHE": folder})
        return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--skip-cold", action="store_true")
    ap.add_argument("--skip-direct", action="store_true")
    args = ap.parse_args(argv)
    for n in args.n:
        sc = load_preset(PRESETS[n])
        if not args.skip_cold:
            print(f"n = {n}: derivation + code generation, cold cache: {cold(n):.1f} s")
        kernels(n)
        solve(sc), robust_max_payload(sc)  # warm-up
        if not args.skip_direct:
            max_payload(sc, "direct")  # warm-up: builds the NLP of n joints once
        ts, tr, td, ratios = [], [], [], []
        for _ in range(args.repeats):
            a, s = timed(lambda: solve(sc))
            b, r = timed(lambda: robust_max_payload(sc))
            ts.append(a)
            tr.append(b)
            if not args.skip_direct:
                c, d = timed(lambda: max_payload(sc, "direct"))
                td.append(c)
                ratios.append(c / b)
        print(f"n = {n} ({PRESETS[n]}): solve median {statistics.median(ts):.3f} s (min {min(ts):.3f}, "
              f"max {max(ts):.3f}; {s.status}, {s.nodes} nodes); robust maximum payload {r.payload:.4f} kg "
              f"[{r.details.get('lower_bound', float('nan')):.4f}, {r.details.get('upper_bound', float('nan')):.4f}] "
              f"median {statistics.median(tr):.3f} s (min {min(tr):.3f}, max {max(tr):.3f}; {r.status})")
        if td:
            print(f"  direct (100 intervals): {d.payload:.4f} kg, median {statistics.median(td):.3f} s "
                  f"(min {min(td):.3f}, max {max(td):.3f}; {d.status}); robust vs direct "
                  f"{r.payload / d.payload - 1:+.3%}; ratio direct/robust (pairwise) median "
                  f"{statistics.median(ratios):.2f} (min {min(ratios):.2f}, max {max(ratios):.2f})")


if __name__ == "__main__":
    main()
