"""Benchmark: maximum payload of case 4-2 — robust mode vs the direct method; stiffness study.

Robust (A) and direct (B, IPOPT on a 100-interval transcription) are run alternately in one
process for each weighting; the script prints the payloads found (beside the paper's 11.3 / 11.1 kg),
the median times and the median pairwise ratio B/A. The paper's algorithm (Fig. 3) is timed once
per weighting (it is slow by nature: every failed payload runs the BVP up to the mesh cap).
Then the stiffness study (8 stiffness values + the rigid arm, 2 worker processes) is timed once,
and each of its maxima is checked (untimed) by the direct method on 200 intervals.

    python benchmarks/payload_speed.py [--repeats 5] [--skip-paper] [--skip-study]
"""
from __future__ import annotations

import argparse
import statistics
import time

from flexjoint.solvers.direct import max_payload_direct
from flexjoint.model.kernels import kernels
from flexjoint.studies.payload import PAPER_RESULTS, max_payload
from flexjoint.files.presets import load_preset
from flexjoint.studies.stiffness import stiffness_study


def timed(fn):
    t = time.perf_counter()
    r = fn()
    return time.perf_counter() - t, r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-paper", action="store_true")
    ap.add_argument("--skip-study", action="store_true")
    args = ap.parse_args(argv)
    kernels()
    cases = [("case42a_max_payload_least_effort", "least effort"),
             ("case42b_max_payload_least_vibration", "least vibration")]
    for name, label in cases:
        sc = load_preset(name)
        max_payload(sc, "robust"), max_payload(sc, "direct")  # warm-up (imports, caches)
        ta, tb, ratios = [], [], []
        for _ in range(args.repeats):
            a, ra = timed(lambda: max_payload(sc, "robust"))
            b, rb = timed(lambda: max_payload(sc, "direct", intervals=100))
            ta.append(a)
            tb.append(b)
            ratios.append(b / a)
        diff = (ra.payload - rb.payload) / rb.payload
        print(f"case 4-2, {label} ({name}); paper: {PAPER_RESULTS[label]} kg")
        print(f"  A robust: {ra.payload:.4f} kg, bracket [{ra.details['lower_bound']:.4f}, "
              f"{ra.details['upper_bound']:.4f}] kg, median {statistics.median(ta):.3f} s "
              f"(min {min(ta):.3f}, max {max(ta):.3f}), {ra.details['steps']} steps")
        print(f"  B direct (100 intervals): {rb.payload:.4f} kg, median {statistics.median(tb):.3f} s "
              f"(min {min(tb):.3f}, max {max(tb):.3f})")
        print(f"  robust vs direct: {diff:+.3%}; ratio B/A (pairwise) median {statistics.median(ratios):.2f} "
              f"(min {min(ratios):.2f}, max {max(ratios):.2f})")
        if not args.skip_paper:
            tp, rp = timed(lambda: max_payload(sc, "paper"))
            print(f"  paper's algorithm: {rp.payload:.3f} kg in {tp:.1f} s, {len(rp.history)} trials; {rp.message}")
    if not args.skip_study:
        sc = load_preset("stiffness_study")
        ts, st = timed(lambda: stiffness_study(sc))
        print(f"stiffness study: {len(st.points)} stiffness values + rigid in {ts:.2f} s (2 worker processes)")
        print(f"  rigid arm maximum: {st.rigid_max_payload:.4f} kg")
        for p in st.points:
            # the second method at every point (not timed): IPOPT on 200 intervals, enough for the
            # joint vibration up to k = 1e5 (see direct.vibration_steps)
            d = max_payload_direct(sc.replace(k=(p.stiffness, p.stiffness)), intervals=200)
            print(f"  k = {p.stiffness:9.1f} N·m/rad: max payload {p.max_payload:.4f} kg "
                  f"({p.max_payload / st.rigid_max_payload - 1:+.2%} vs rigid; direct {d.payload:.4f} kg, "
                  f"{p.max_payload / d.payload - 1:+.3%}), peak |x5| at "
                  f"{st.payload:g} kg {p.peak_deflection[0]:.2e} rad, RMS vibration {p.vibration_rms:.2e}")


if __name__ == "__main__":
    main()
