"""Mesh convergence and timings of the direct maximum-payload method (flexjoint.solvers.direct).

Prints, as Markdown tables:
  1. the maximum payload against the number of intervals N = 50, 100, 200, 400 for both
     transcription schemes (trapezoidal, Hermite–Simpson), for
       - case 4-2: k = 5000 N·m/rad, constant bounds ±104 N·m (paper, indirect: 11.3 kg),
       - case 4-1 bounds: k = 1e4 N·m/rad, speed-dependent bounds (eq. 36),
       - the rigid limit k = 1e6 N·m/rad with the case 4-2 bounds;
  2. the wall time of one solve at N = 100 (median of 3, `time.perf_counter`), first call
     (which builds and caches the NLP) and repeated calls.

Run:  .venv/bin/python benchmarks/direct_convergence.py [--intervals 50 100 200 400] [--no-timing]
          [--presets one_link_flexible three_link_flexible four_link_flexible]

``--presets`` replaces the three cases by the named presets (any number of joints).

Last run (2-core machine shared with other jobs, so the times are noisy):

    payload, kg            N = 50    N = 100   N = 200   N = 400
    case 4-2  H-S          12.0436   12.0403   12.0407   12.0408 (533 it, 92 s)
    case 4-2  trapezoidal  12.0642   12.0737   12.0448   12.0416
    case 4-1  H-S          10.7359   10.7380   10.7387   10.7391
    case 4-1  trapezoidal  10.6823   10.7377   10.7349   10.7375
    k = 1e6   H-S          12.0996   12.1396   12.1413   12.1423
    k = 1e6   trapezoidal  12.0607   12.0819   12.1350   12.1418

    N = 100, one solve (median of 3): H-S 0.24–0.31 s, trapezoidal 0.08–0.11 s; the first call
    also builds the NLP (0.2–0.7 s).  k = 1e6 is under-resolved below N ≈ 760 (max defect
    6e-3 at N = 400 against 3e-5 for k = 5000).

    --presets one_link_flexible three_link_flexible four_link_flexible --intervals 50 100 200:
    payload, kg            N = 50    N = 100   N = 200
    n = 1  H-S             13.8390   13.8371   13.8371 (0.1–0.2 s)
    n = 1  trapezoidal     13.8645   13.8650   13.8447
    n = 3  H-S              3.4200    3.4197    3.4200 (0.9, 1.8, 5.0 s)
    n = 3  trapezoidal      3.4352    3.4283    3.4217
    n = 4  H-S              5.0293    5.0283    4.8853 (155 it, 62 s: a local maximum; warm-started
                                                      from N = 100 it reaches 5.0283 kg)
    n = 4  trapezoidal      5.0441    5.0329    5.0297
"""
from __future__ import annotations

import argparse
import statistics
import time

from flexjoint.solvers.direct import SCHEMES, _transcription, max_payload_direct
from flexjoint.files.presets import load_preset


def cases(presets=None):
    """(label, Scenario) of the three benchmark cases, or of the named presets."""
    if presets:
        return [(f"{name} (n = {sc.n})", sc) for name, sc in ((p, load_preset(p)) for p in presets)]
    c42 = load_preset("case42a_max_payload_least_effort")
    c41 = load_preset("case41a_least_effort")
    return [
        ("case 4-2 (k = 5000, constant ±104 N·m)", c42),
        ("case 4-1 bounds (k = 1e4, speed eq. 36)", c41),
        ("rigid limit (k = 1e6, constant ±104 N·m)", c42.replace(k=(1e6, 1e6))),
    ]


def convergence_table(intervals, presets=None):
    print("| case | scheme | " + " | ".join(f"N = {n}" for n in intervals) + " |")
    print("|---|---|" + "---|" * len(intervals))
    for label, scenario in cases(presets):
        for scheme in SCHEMES:
            cells = []
            for n in intervals:
                r = max_payload_direct(scenario, intervals=n, scheme=scheme)
                flag = "" if r.success else f" ({r.status}: {r.solver_status})"
                cells.append(f"{r.payload:.4f} kg{flag} [{r.iterations} it, {r.wall_time:.1f} s, "
                             f"defect {r.max_defect:.0e}]")
            print(f"| {label} | {scheme} | " + " | ".join(cells) + " |", flush=True)


def timing_table(n=100, repeats=3, presets=None):
    print(f"\n| case | scheme | first call (builds NLP), s | solve, median of {repeats}, s "
          "| whole call incl. defect check, median, s |")
    print("|---|---|---|---|---|")
    for label, scenario in cases(presets):
        for scheme in SCHEMES:
            _transcription.cache_clear()
            first = max_payload_direct(scenario, intervals=n, scheme=scheme).wall_time
            solve, whole = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                r = max_payload_direct(scenario, intervals=n, scheme=scheme)
                whole.append(time.perf_counter() - t0)
                solve.append(r.wall_time)
            print(f"| {label} | {scheme} | {first:.2f} | {statistics.median(solve):.2f} "
                  f"| {statistics.median(whole):.2f} |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[50, 100, 200, 400])
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--presets", nargs="+", help="presets to run instead of the three cases")
    args = ap.parse_args()
    convergence_table(args.intervals, args.presets)
    if not args.no_timing:
        timing_table(presets=args.presets)


if __name__ == "__main__":
    main()
