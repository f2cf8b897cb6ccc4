"""How many scenarios the indirect method solves cold, and how many more it solves started from the
direct method's answer (flexjoint.solvers.direct.solve_with_direct_start; issue 27, part 3).

Draws ``--count`` random valid two-joint scenarios from ``--seed`` around Table 1 (payload, joint
stiffness, final time, bound kind, stall torque, end pose) and, for each: the cold indirect solve;
when it does not converge, the direct method (100 Hermite–Simpson intervals) and, when that finds
the motion, the indirect solve from it. Prints one line per scenario and the counts:

    cold   the indirect method converged from its own start
    direct converged only from the direct method's answer
    both-infeasible   the direct method finds no admissible motion either (the payload is too
           heavy for the motion) — no method can solve these
    other  the direct method found the motion, the indirect method not even from it; or either
           stopped undecided

    python benchmarks/direct_start.py [--count 30] [--seed 27] [--budget 30]
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def scenarios(count: int, seed: int):
    """``count`` random valid scenarios (dicts of dotted keys) around Table 1, from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        k = float(10 ** rng.uniform(np.log10(500.0), np.log10(20000.0)))
        end = [float(rng.uniform(90.0, 150.0)), float(rng.uniform(-100.0, -30.0))]
        out.append({
            "payload.mass": round(float(rng.uniform(0.0, 16.0)), 2),
            "arm.k": [round(k, 1), round(k, 1)],
            "motion.tf": round(float(rng.uniform(0.7, 1.4)), 3),
            "bounds.kind": str(rng.choice(["constant", "speed"])),
            "bounds.tau_s": [round(float(rng.uniform(70.0, 130.0)), 1)] * 2,
            "motion.end.kind": "joints",
            "motion.end.joints_deg": [round(end[0], 1), round(end[1], 1)],
        })
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=30, help="scenarios (default 30)")
    parser.add_argument("--seed", type=int, default=27, help="random seed (default 27)")
    parser.add_argument("--budget", type=float, default=30.0, help="seconds per scenario (default 30)")
    args = parser.parse_args(argv)

    from flexjoint.files.presets import load_preset
    from flexjoint.solvers.direct import optimal_direct
    from flexjoint.solvers.direct import solve_with_direct_start
    from flexjoint.status import Status

    base = load_preset("table1_base")
    counts = {"cold": 0, "direct": 0, "both-infeasible": 0, "other": 0}
    for i, values in enumerate(scenarios(args.count, args.seed)):
        sc = base.with_values(values)
        t0 = time.perf_counter()
        sol = solve_with_direct_start(sc, time_budget=args.budget)
        if sol.success:
            kind = sol.started_from
        else:
            found = optimal_direct(sc.replace(ramp=0.0), intervals=100)
            kind = "both-infeasible" if found.status is Status.INFEASIBLE else "other"
        counts[kind] += 1
        print(f"{i + 1:3d} {kind:16s} {time.perf_counter() - t0:6.2f} s  mp {values['payload.mass']:5.2f} kg  "
              f"k {values['arm.k'][0]:8.1f}  tf {values['motion.tf']:.3f} s  {values['bounds.kind']:8s} "
              f"tau_s {values['bounds.tau_s'][0]:5.1f}  end {values['motion.end.joints_deg']}", flush=True)
    print("counts: " + ", ".join(f"{k} {v}" for k, v in counts.items()) + f" (of {args.count}, seed {args.seed})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
