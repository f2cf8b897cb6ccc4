"""A banded 4th-order collocation BVP solver: scipy's ``solve_bvp`` algorithm, faster linear algebra.

:func:`solve_banded_bvp` runs the algorithm of :func:`scipy.integrate.solve_bvp` step for step —
the same 3-stage Lobatto IIIA collocation (the method of MATLAB's ``bvp4c``, which the paper used),
the same damped Newton iteration with Jacobian reuse and Armijo backtracking, the same residual
estimate (5-point Lobatto quadrature of the continuous residual) and the same mesh refinement — so it
converges to the same discrete solution on the same meshes. What differs is only how the Newton
system is built and solved. ``solve_bvp`` assembles a COO sparse matrix, converts it to CSC and
factorises it with SuperLU; here the boundary conditions are *separated* (each depends on ``y(a)``
or on ``y(b)`` only — true of every problem in this project), so with the rows ordered

    [ BCs at a | collocation, interval 0 | … | interval N−2 | BCs at b ]

and the columns ``y_0, y_1, …, y_{N−1}`` the matrix is banded with ``na + m − 1`` sub- and
``max(2m − 1 − na, m − 1)`` super-diagonals (``m`` unknowns per node, ``na`` conditions at ``a``).
The blocks are written straight into LAPACK band storage and factorised with ``gbtrf`` (partial
pivoting), about 4× cheaper than SuperLU on this structure, with no sparse-matrix conversions.

Unknown parameters ``p`` (as in ``solve_bvp(..., p=...)``) are carried as extra constant unknowns
(``p' = 0``) at every node; a boundary condition on ``p`` belongs to whichever end it also depends
on. Problems whose boundary conditions are not separated are handed to ``solve_bvp`` unchanged.

Adapted from SciPy's ``scipy/integrate/_bvp.py`` (BSD-3-Clause, © the SciPy developers); the
parameter handling, the banded system and the combined Jacobian evaluation are ours.
"""
from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_bvp
from scipy.integrate._bvp import BVPResult, TERMINATION_MESSAGES, create_spline
from scipy.linalg import get_lapack_funcs

__all__ = ["solve_banded_bvp", "separated_rows", "nodes_to_insert", "insert_nodes", "keep_heap_pages"]

_GBTRF, _GBTRS = get_lapack_funcs(("gbtrf", "gbtrs"), (np.empty((1, 1)),))


#: Freed memory glibc keeps at the top of the heap for the next allocation (its M_TOP_PAD), bytes.
HEAP_TOP_PAD = 64 * 2 ** 20


@lru_cache(maxsize=1)
def keep_heap_pages() -> bool:
    """Let glibc keep :data:`HEAP_TOP_PAD` of freed memory instead of handing it back to the system.

    Every Newton iteration allocates and frees arrays of megabytes (the Jacobians at the nodes, the
    band matrix). By default glibc returns such memory to the system as soon as it is freed, and the
    next iteration's arrays fault their pages in and have them zeroed again: about a quarter of a
    solve's time (case 4-2 (a): 45 ms → 35 ms of CPU time with the pad, three joints 234 → 186 ms).
    Called once by :func:`solve_banded_bvp`; a no-op (False) where the C library is not glibc.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(-2, HEAP_TOP_PAD))  # M_TOP_PAD = -2 in glibc's malloc.h
    except (OSError, AttributeError):
        return False


def separated_rows(dbc_dya, dbc_dyb):
    """Split boundary conditions by the end they depend on, from their Jacobians.

    Returns ``(rows_a, rows_b)`` index arrays, or ``None`` if some condition depends on both ends.
    A condition on ``p`` alone goes to ``a``.
    """
    on_a = np.any(dbc_dya != 0, axis=1)
    on_b = np.any(dbc_dyb != 0, axis=1)
    if np.any(on_a & on_b):
        return None
    rows_b = np.flatnonzero(on_b)
    rows_a = np.flatnonzero(~on_b)
    return rows_a, rows_b


class _System:
    """The augmented problem on one mesh: unknowns ``z = [y; p]`` (m = n + k rows) per node."""

    def __init__(self, fun, bc, fun_jac, bc_jac, n, k, rows_a, rows_b, x):
        self.fun, self.bcf, self.fun_jac, self.bc_jac = fun, bc, fun_jac, bc_jac
        self.n, self.k, self.m = n, k, n + k
        self.rows_a, self.rows_b = rows_a, rows_b
        self.na = rows_a.size
        self.x = x
        self.h = np.diff(x)
        self.x_mid = x[:-1] + 0.5 * self.h
        self.N = x.size
        m, na = self.m, self.na
        self.l = na + m - 1
        self.u = max(2 * m - 1 - na, m - 1)
        self.M = self.N * m
        self.width = 2 * self.l + self.u + 1

    def _band_views(self, abT):
        """Writable views of the three kinds of block inside the band storage ``abT`` (shape (M, W)).

        LAPACK's band storage holds ``A[i, j]`` at ``ab[l + u + i − j, j]``; ``ab`` is kept in Fortran
        order (so ``gbtrf`` factorises it in place), i.e. flat index ``j·W + (l + u + i − j)``. Each
        block is then a strided array in that flat buffer — entry (ii, jj) of interval i's block (rows
        na + m·i + ii, columns m·i + jj) sits at ``m·W·i + jj·(W − 1) + ii + na + l + u`` — so it is
        written with one strided copy, without index arrays:

        - ``col``: (N − 1, m, 2m), the collocation block of each interval;
        - ``a``: (na, m), the conditions at ``a`` on the columns of node 0;
        - ``b``: (m − na, m), the conditions at ``b`` on the columns of node N − 1.
        """
        m, na, l, u, M, W = self.m, self.na, self.l, self.u, self.M, self.width
        flat = abT.reshape(-1)
        e = flat.itemsize
        view = np.lib.stride_tricks.as_strided
        col = view(flat[na + l + u:], shape=(self.N - 1, m, 2 * m), strides=(m * W * e, e, (W - 1) * e),
                   writeable=True)
        a = view(flat[l + u:], shape=(na, m), strides=(e, (W - 1) * e), writeable=True)
        b = view(flat[(M - m) * (W - 1) + M - (m - na) + l + u:], shape=(m - na, m), strides=(e, (W - 1) * e),
                 writeable=True)
        return col, a, b

    def split(self, z):
        return z[: self.n], z[self.n:, 0]

    def f(self, x, z):
        y, p = self.split(z)
        F = np.asarray(self.fun(x, y, p), float)
        if self.k:
            F = np.vstack([F, np.zeros((self.k, z.shape[1]))])
        return F

    def collocation(self, z):
        h = self.h
        F = self.f(self.x, z)
        z_mid = 0.5 * (z[:, 1:] + z[:, :-1]) - 0.125 * h * (F[:, 1:] - F[:, :-1])
        F_mid = self.f(self.x_mid, z_mid)
        res = z[:, 1:] - z[:, :-1] - h / 6 * (F[:, :-1] + F[:, 1:] + 4 * F_mid)
        return res, z_mid, F, F_mid

    def bc(self, z):
        ya, pa = self.split(z[:, :1])
        yb = z[: self.n, -1]
        r = np.asarray(self.bcf(ya[:, 0], yb, pa), float)
        return np.concatenate([r[self.rows_a], r[self.rows_b]])

    def residual(self, z):
        """Newton residual in the banded row order, plus what the caller reuses."""
        col, z_mid, F, F_mid = self.collocation(z)
        bc = self.bc(z)
        na = self.na
        res = np.concatenate([bc[:na], col.ravel(order="F"), bc[na:]])
        return res, col, bc, z_mid, F, F_mid

    def _node_jac(self, x, z):
        """∂F/∂z at the points ``x``: (points, m, m)."""
        y, p = self.split(z)
        if not self.k:
            return np.ascontiguousarray(np.moveaxis(np.asarray(self.fun_jac(x, y, p), float), 2, 0))
        df_dy, df_dp = self.fun_jac(x, y, p)
        J = np.zeros((x.size, self.m, self.m))
        J[:, : self.n, : self.n] = np.moveaxis(np.asarray(df_dy, float), 2, 0)
        J[:, : self.n, self.n:] = np.moveaxis(np.asarray(df_dp, float), 2, 0)
        return J

    def jacobian(self, z, z_mid):
        """The Newton matrix in LAPACK band storage (before factorisation)."""
        m, N, n = self.m, self.N, self.n
        pts = np.concatenate([self.x, self.x_mid])
        Jall = self._node_jac(pts, np.hstack([z, z_mid]))
        Jn, Jm = Jall[:N], Jall[N:]
        h = self.h[:, None, None]
        h6, h12 = h / 6, h ** 2 / 12
        eye = np.eye(m)
        abT = np.zeros((self.M, self.width))  # C order: its transpose is the Fortran-ordered band
        blocks, band_a, band_b = self._band_views(abT)
        # the blocks −I − h/6 (J_i + 2 J_mid) − h²/12 J_mid J_i and I − h/6 (J_i+1 + 2 J_mid) + h²/12 J_mid J_i+1,
        # each operation in place (the same roundings as the written-out expressions, fewer temporaries)
        J2 = 2 * Jm
        for half, Jside, sign in ((blocks[:, :, :m], Jn[:-1], -1.0), (blocks[:, :, m:], Jn[1:], 1.0)):
            t = np.add(Jside, J2)
            t *= h6
            np.subtract(sign * eye, t, out=t)
            T = np.matmul(Jm, Jside)
            T *= h12
            if sign < 0:
                t -= T
            else:
                t += T
            half[...] = t
        ya, pa = self.split(z[:, :1])
        out = self.bc_jac(ya[:, 0], z[:n, -1], pa)
        dya, dyb = np.asarray(out[0], float), np.asarray(out[1], float)
        if np.any(dyb[self.rows_a] != 0) or np.any(dya[self.rows_b] != 0):
            # the split was read from the first Jacobian; a condition that later couples both ends
            # cannot be represented in the band
            raise ValueError("boundary conditions are not separated at this point")
        Ba = np.zeros((n + self.k, m))
        Bb = np.zeros((n + self.k, m))
        Ba[:, :n] = dya
        Bb[:, :n] = dyb
        if self.k:
            dp = np.asarray(out[2], float)
            Ba[self.rows_a, n:] = dp[self.rows_a]
            Bb[self.rows_b, n:] = dp[self.rows_b]
        band_a[...] = Ba[self.rows_a]
        band_b[...] = Bb[self.rows_b]
        return abT.T

    def factor(self, ab):
        lu, piv, info = _GBTRF(ab, self.l, self.u, overwrite_ab=True)
        return None if info != 0 else (lu, piv)

    def step(self, LU, res):
        x, info = _GBTRS(LU[0], self.l, self.u, res, LU[1])
        return x.reshape((self.N, self.m)).T


def _newton(S: _System, z, bvp_tol, bc_tol):
    """scipy's ``solve_newton`` with the banded system (same constants, same acceptance rules).

    Returns ``(z, singular, converged, parts)``: ``converged`` says whether it stopped because the
    collocation and boundary residuals met their tolerances (not on its iteration limits);
    ``parts`` is :meth:`_System.residual` at the returned ``z`` (the last one evaluated), so the
    caller need not evaluate it again.
    """
    tol_r = 2 / 3 * S.h * 5e-2 * bvp_tol
    max_njev, max_iter, sigma, tau, n_trial = 4, 8, 0.2, 0.5, 4
    parts = S.residual(z)
    res, col, bc, z_mid, _, F_mid = parts
    njev, singular, recompute, converged = 0, False, True, False
    LU = step = cost = None
    for _ in range(max_iter):
        if recompute:
            LU = S.factor(S.jacobian(z, z_mid))
            njev += 1
            if LU is None:
                singular = True
                break
            step = S.step(LU, res)
            cost = float(np.vdot(step, step))
        alpha = 1.0
        for trial in range(n_trial + 1):
            z_new = z - alpha * step
            parts = S.residual(z_new)
            res, col, bc, z_mid, _, F_mid = parts
            step_new = S.step(LU, res)
            cost_new = float(np.vdot(step_new, step_new))
            if cost_new < (1 - 2 * alpha * sigma) * cost:
                break
            if trial < n_trial:
                alpha *= tau
        z = z_new
        if njev == max_njev:
            break
        if np.all(np.abs(col) < tol_r * (1 + np.abs(F_mid))) and np.all(np.abs(bc) < bc_tol):
            converged = True
            break
        if alpha == 1:
            step, cost, recompute = step_new, cost_new, False
        else:
            recompute = True
    return z, singular, converged, parts


def _rms_residuals(S: _System, sol, col, F_mid):
    """scipy's ``estimate_rms_residuals`` (relative residual, 5-point Lobatto quadrature)."""
    h, xm = S.h, S.x_mid
    s = 0.5 * h * (3 / 7) ** 0.5
    x12 = np.concatenate([xm + s, xm - s])
    z12 = sol(x12)
    F12 = S.f(x12, z12)
    r12 = (sol(x12, 1) - F12) / (1 + np.abs(F12))
    r12 = np.sum(r12 * r12, axis=0)
    r1, r2 = r12[: h.size], r12[h.size:]
    r_mid = 1.5 * col / h / (1 + np.abs(F_mid))
    r_mid = np.sum(r_mid * r_mid, axis=0)
    return (0.5 * (32 / 45 * r_mid + 49 / 90 * (r1 + r2))) ** 0.5


def nodes_to_insert(rms, tol, extra_node_at=(100.0,)):
    """How many nodes mesh refinement puts into each interval, from its rms residual ``rms`` (shape
    (N − 1,)): none where ``rms ≤ tol``, else one plus one for every ``c`` in ``extra_node_at`` with
    ``rms ≥ c·tol``. ``(100,)`` is scipy's rule (one node, two from 100 tol up)."""
    counts = (rms > tol).astype(int)
    for c in extra_node_at:
        counts += rms >= c * tol
    return counts


def insert_nodes(x, counts):
    """The mesh ``x`` with ``counts[i]`` nodes spread evenly inside interval i. One and two nodes
    are placed by scipy's ``modify_mesh`` formulas (the midpoint; the thirds), so with scipy's rule
    the mesh is exactly ``solve_bvp``'s."""
    parts = [x]
    for c in np.unique(counts[counts > 0]):
        i = np.flatnonzero(counts == c)
        a, b = x[i], x[i + 1]
        if c == 1:
            parts.append(0.5 * (a + b))
        elif c == 2:
            parts += [(2 * a + b) / 3, (a + 2 * b) / 3]
        else:
            parts += [a + (b - a) * (j / (c + 1)) for j in range(1, c + 1)]
    return np.sort(np.concatenate(parts))


def solve_banded_bvp(fun, bc, x, y, p=None, *, fun_jac, bc_jac, tol=1e-3, max_nodes=1000, bc_tol=None,
                     extra_node_at=(100.0,), newton_passes=1):
    """Drop-in for :func:`scipy.integrate.solve_bvp` (``S = None``, analytic Jacobians required).

    ``fun(x, y[, p])``, ``bc(ya, yb[, p])``, ``fun_jac`` and ``bc_jac`` have ``solve_bvp``'s
    signatures and return conventions; so does the result (``sol``, ``p``, ``x``, ``y``, ``yp``,
    ``rms_residuals``, ``niter``, ``status`` 0–3, ``message``, ``success``). Exceptions raised by
    the callables propagate, as in ``solve_bvp``.

    ``extra_node_at`` sets how many nodes an interval gets in mesh refinement
    (:func:`nodes_to_insert`); the default is scipy's rule. Inserting more nodes at once where the
    residual is far above ``tol`` (e.g. ``(4, 30)``) saves refinement rounds on a solution with sharp
    features; problems handed to ``solve_bvp`` always refine by scipy's rule.

    ``newton_passes`` is how many times the damped Newton iteration may run on one mesh. scipy runs
    it once (the default, 1): when it stops on its iteration limits (4 Jacobians, 8 steps) with the
    residual still above tolerance, the mesh is refined from that unconverged iterate — wherever the
    residual is large, i.e. nearly everywhere after a poor start guess, so the mesh about doubles.
    With ``newton_passes > 1`` such an iteration is run again from where it stopped (a fresh
    Jacobian) before the mesh is refined; a singular Jacobian or a converged pass ends it as before.
    With a poor start guess (the three-joint arm from the rigid arm's guess) one more pass converges
    on the first mesh and the refined mesh stays about half as large. Meshes and iterates are
    scipy's wherever the first pass converges.
    """
    x = np.asarray(x, float)
    y = np.array(y, float)
    if x.ndim != 1 or y.ndim != 2 or y.shape[1] != x.size or np.any(np.diff(x) <= 0):
        raise ValueError("x must be strictly increasing, y of shape (n, x.size)")
    keep_heap_pages()
    if int(newton_passes) < 1:
        raise ValueError(f"newton_passes = {newton_passes} is not allowed: at least 1 Newton pass per mesh")
    k = 0 if p is None else np.asarray(p).size
    n = y.shape[0]
    bc_tol = tol if bc_tol is None else bc_tol
    if k:
        p = np.asarray(p, float).ravel()
        fun_p, bc_p, jac_p, bcj_p = fun, bc, fun_jac, bc_jac
    else:
        p = np.zeros(0)
        fun_p = lambda t, Y, _p: fun(t, Y)  # noqa: E731
        bc_p = lambda a, b, _p: bc(a, b)  # noqa: E731
        jac_p = lambda t, Y, _p: fun_jac(t, Y)  # noqa: E731
        bcj_p = lambda a, b, _p: bc_jac(a, b)  # noqa: E731
    jac0 = bcj_p(y[:, 0], y[:, -1], p)
    rows = separated_rows(np.asarray(jac0[0]), np.asarray(jac0[1]))
    if rows is None:
        return solve_bvp(fun, bc, x, y, p=p if k else None, fun_jac=fun_jac, bc_jac=bc_jac,
                         tol=tol, max_nodes=max_nodes, bc_tol=bc_tol)
    z = np.vstack([y, np.repeat(p[:, None], x.size, axis=1)]) if k else y
    status, iteration, max_iteration = 0, 0, 10
    while True:
        S = _System(fun_p, bc_p, jac_p, bcj_p, n, k, rows[0], rows[1], x)
        z, singular, converged, parts = _newton(S, z, tol, bc_tol)
        for _ in range(int(newton_passes) - 1):
            if singular or converged:
                break
            z, singular, converged, parts = _newton(S, z, tol, bc_tol)
        _, col, bcr, _, F, F_mid = parts
        iteration += 1
        sol = create_spline(z, F, x, S.h)
        rms = _rms_residuals(S, sol, col, F_mid)
        max_bc = float(np.max(np.abs(bcr)))
        if singular:
            status = 2
            break
        counts = nodes_to_insert(rms, tol, extra_node_at)
        added = int(counts.sum())
        if x.size + added > max_nodes:
            status = 1
            break
        if added > 0:
            x = insert_nodes(x, counts)
            z = sol(x)
        elif max_bc <= bc_tol:
            break
        elif iteration >= max_iteration:
            status = 3
            break
    if k:
        # the spline of the state rows only, as solve_bvp returns it
        sol = create_spline(z[:n], F[:n], x, np.diff(x))
    return BVPResult(sol=sol, p=z[n:, 0].copy() if k else None, x=x, y=z[:n], yp=F[:n],
                     rms_residuals=rms, niter=iteration, status=status,
                     message=TERMINATION_MESSAGES[status], success=status == 0)
