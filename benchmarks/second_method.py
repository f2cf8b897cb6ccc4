"""The paper's optimal motions (case 4-1, Figs. 5–8) by two independent methods.

The indirect method (``flexjoint.solvers.solve.solve``: Pontryagin's conditions, banded collocation)
against the direct one (``flexjoint.solvers.direct.optimal_direct``: the same cost, dynamics, end states
and torque bounds transcribed with Hermite–Simpson and solved by IPOPT), for least effort and
least vibration, without the eq. 24 ramps, on 100, 200 and 400 intervals. Printed per run: the
largest torque difference (N·m, and relative to the peak torque), the largest state difference
relative to each state's peak (worst state), the two costs, and the wall times.

    python benchmarks/second_method.py
"""
from __future__ import annotations

import time

from flexjoint.solvers.direct import optimal_direct, trajectory_difference
from flexjoint.model.kernels import kernels
from flexjoint.files.presets import load_preset
from flexjoint.solvers.solve import solve

CASES = ("case41a_least_effort", "case41b_least_vibration")


def main() -> None:
    kernels()
    for name in CASES:
        sc = load_preset(name).replace(ramp=0.0)
        t0 = time.perf_counter()
        s = solve(sc)
        t_ind = time.perf_counter() - t0
        print(f"{name} (no ramps): indirect cost {s.cost['total']:.6f}, {s.nodes} nodes, "
              f"{t_ind:.2f} s; {s.message}")
        for n in (100, 200, 400):
            t0 = time.perf_counter()
            d = optimal_direct(sc, intervals=n)
            t_dir = time.perf_counter() - t0
            diff = trajectory_difference(s, d)
            print(f"  direct N = {n:3d}: cost {d.cost:.6f} ({diff['cost_rel']:+.1e}); "
                  f"max |Δu| {diff['torque_max']:.4f} N·m ({diff['torque_rel']:.2%} of the peak); "
                  f"max |Δx| / peak {diff['state_rel']:.1e} ({diff['state_worst']}); {d.iterations} "
                  f"IPOPT iterations, {t_dir:.2f} s{'' if d.success else '; ' + d.message}")


if __name__ == "__main__":
    main()
