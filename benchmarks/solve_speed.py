"""Benchmark: case 4-1 single solve, generated kernels + analytic Jacobian vs a plain baseline.

A — :func:`flexjoint.solvers.solve.solve` (CSE-generated vectorised kernels, analytic 16×16 Jacobian,
    the banded collocation solver of :mod:`flexjoint.solvers.collocation`).
A' — the same, but with scipy's own ``solve_bvp`` (SuperLU) instead of the banded solver: shows how
    much of A's lead is the kernels + Jacobian and how much the linear algebra.
B — the same BVP, same initial guess, same mesh and tolerances, but with the right-hand side
    built by a plain ``sympy.lambdify`` of the derived expressions (no CSE) and ``solve_bvp``'s
    default finite-difference Jacobian.

Runs A, A' and B in turn (A A' B A A' B …) in one process so machine drift hits them alike, and
prints the median wall time of each and the medians of the pairwise ratios B/A and B/A'.

    python benchmarks/solve_speed.py [--repeats 9] [--preset case41a_least_effort]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_bvp

from flexjoint.solvers import solve as S
from flexjoint.model.derivation import PARAM_NAMES, derive
from flexjoint.model.kernels import kernels, param_vector
from flexjoint.files.presets import load_preset


def baseline_problem(scenario):
    """The plain formulation: lambdified expressions, no CSE, no analytic Jacobian."""
    der = derive()
    Y = list(der.x) + list(der.psi)
    params = [der.params[n] for n in PARAM_NAMES]
    F = list(der.f) + list(der.costate_rhs)
    f_rhs = sp.lambdify([Y, list(der.u), params], F, modules="numpy", cse=False)
    f_ustar = sp.lambdify([Y, params], list(der.u_star), modules="numpy", cse=False)
    f_lo = sp.lambdify([Y, params], list(der.u_lower[scenario.bounds]), modules="numpy", cse=False)
    f_hi = sp.lambdify([Y, params], list(der.u_upper[scenario.bounds]), modules="numpy", cse=False)
    p = param_vector(scenario)
    x0, xf = S.boundary_states(scenario)

    def stack(rows, m):
        return np.vstack([np.broadcast_to(np.asarray(r, float), (m,)) for r in rows])

    def fun(t, y):
        m = y.shape[1]
        u = np.clip(stack(f_ustar(y, p), m), stack(f_lo(y, p), m), stack(f_hi(y, p), m))
        return stack(f_rhs(y, u, p), m)

    def bc(ya, yb):
        return np.concatenate([ya[:8] - x0, yb[:8] - xf])

    return fun, bc, x0, xf


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--preset", default="case41a_least_effort")
    args = ap.parse_args(argv)
    sc = load_preset(args.preset)
    kernels()  # compile once (cached on disk), outside the timing
    fun_b, bc_b, x0, xf = baseline_problem(sc)
    mesh, Y0 = S._rigid_guess(sc, x0, xf, sc.nodes, None)

    def run_a():
        t = time.perf_counter()
        s = S.solve(sc, modified_law=False)
        return time.perf_counter() - t, s.success, s.nodes

    def run_a_scipy():
        t = time.perf_counter()
        S.solve_banded_bvp = lambda *a, newton_passes, **kw: solve_bvp(*a, **kw)  # n = 2: one pass, scipy's own
        try:
            s = S.solve(sc, modified_law=False)
        finally:
            S.solve_banded_bvp = banded
        return time.perf_counter() - t, s.success, s.nodes

    def run_b():
        t = time.perf_counter()
        # the baseline also starts from the rigid-arm guess, so only kernels and Jacobian differ
        m, Yg = S._rigid_guess(sc, x0, xf, sc.nodes, None)
        with np.errstate(all="ignore"):
            r = solve_bvp(fun_b, bc_b, m, Yg, tol=sc.tol, max_nodes=sc.max_nodes, bc_tol=sc.bc_tol)
        return time.perf_counter() - t, r.status == 0, r.x.size

    banded = S.solve_banded_bvp
    run_a(), run_a_scipy(), run_b()  # warm-up
    ta, ts, tb, ratios, ratios_s = [], [], [], [], []
    for _ in range(args.repeats):
        a, oka, na = run_a()
        a2, oks, ns = run_a_scipy()
        b, okb, nb = run_b()
        ta.append(a)
        ts.append(a2)
        tb.append(b)
        ratios.append(b / a)
        ratios_s.append(b / a2)
    print(f"case: {args.preset} (payload {sc.payload} kg, k = {sc.k[0]:g} N·m/rad, {sc.bounds} bounds, "
          f"tol {sc.tol:g}), {args.repeats} rounds, A A' B in turn in one process")
    print(f"A generated kernels + analytic Jacobian: median {statistics.median(ta) * 1e3:8.1f} ms  "
          f"(min {min(ta) * 1e3:.1f}, max {max(ta) * 1e3:.1f}), converged={oka}, nodes={na}")
    print(f"A' same, scipy solve_bvp (SuperLU):     median {statistics.median(ts) * 1e3:8.1f} ms  "
          f"(min {min(ts) * 1e3:.1f}, max {max(ts) * 1e3:.1f}), converged={oks}, nodes={ns}")
    print(f"B lambdify + finite-difference Jacobian:  median {statistics.median(tb) * 1e3:8.1f} ms  "
          f"(min {min(tb) * 1e3:.1f}, max {max(tb) * 1e3:.1f}), converged={okb}, nodes={nb}")
    print(f"ratio B/A (pairwise): median {statistics.median(ratios):.2f}  "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f});  B/A': median {statistics.median(ratios_s):.2f}")
    # eq. 24 (the paper's case 4-1 uses it): as printed, the unmodified solve and one re-solve (a
    # three-phase BVP); by default, re-solves until the torque is continuous (Anderson-mixed)
    for label, passes in (("as printed: two solves", 1), ("continuous: re-solved to the fixed point", None)):
        tm = []
        for _ in range(max(3, args.repeats // 3)):
            t = time.perf_counter()
            s = S.solve(sc, modified_law=True, ramp=0.05, **({} if passes is None else {"ramp_passes": passes}))
            tm.append(time.perf_counter() - t)
        print(f"A with the modified law of eq. 24 (0.05 s ramps, {label}): median "
              f"{statistics.median(tm) * 1e3:.1f} ms, converged={s.success}, nodes={s.nodes}, "
              f"re-solves={getattr(s, 'ramp_passes_done', 1)}")

if __name__ == "__main__":
    main()
