"""Benchmark: what checking Pontryagin's conditions adds to a solve (flexjoint.solvers.certificate).

For each preset, in turn in one process (solve, certify, solve, certify, …, so machine drift hits
both alike): the median wall time of :func:`flexjoint.solvers.solve.solve` (warm kernels), of
:func:`flexjoint.solvers.certificate.certify` on its result, and the median of the pairwise
ratios certify/solve.  Target (issue 27): at most 0.1 s added per solve for n = 2.

    python benchmarks/certify_speed.py [--repeats 9] [--preset NAME ...]
"""
from __future__ import annotations

import argparse
import statistics
import time

DEFAULT_PRESETS = ("table1_base", "case41a_least_effort", "case41b_least_vibration",
                   "case42a_max_payload_least_effort", "one_link_flexible", "three_link_flexible")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="rounds per preset (default 9)")
    parser.add_argument("--preset", action="append", metavar="NAME",
                        help=f"a preset (repeat; default {', '.join(DEFAULT_PRESETS)})")
    args = parser.parse_args(argv)

    from flexjoint.files.presets import load_preset
    from flexjoint.solvers.certificate import certify
    from flexjoint.solvers.solve import solve

    print(f"{'preset':34s} {'n':>2s} {'points':>6s} {'solve p50':>10s} {'certify p50':>12s} "
          f"{'max':>8s} {'ratio p50':>10s}  passed")
    for name in args.preset or DEFAULT_PRESETS:
        sc = load_preset(name)
        solve(sc)  # warm: kernels compiled, caches filled
        solves, checks, ratios = [], [], []
        cert = None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            sol = solve(sc)
            t1 = time.perf_counter()
            cert = certify(sol)
            t2 = time.perf_counter()
            solves.append(t1 - t0)
            checks.append(t2 - t1)
            ratios.append((t2 - t1) / (t1 - t0))
        print(f"{name:34s} {sc.n:2d} {cert.t.size:6d} {statistics.median(solves):9.3f}s "
              f"{statistics.median(checks):11.4f}s {max(checks):7.4f}s {statistics.median(ratios):10.3f}  "
              f"{cert.passed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
