"""The banded collocation solver reproduces scipy's solve_bvp step for step."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.integrate._bvp import compute_jac_indices, construct_global_jac

from flexjoint.solvers import collocation as C


# --- a parameter problem: Mathieu's equation, the eigenvalue as unknown (scipy's own example) ----
def mathieu_fun(x, y, p):
    return np.vstack((y[1], -(p[0] - 10 * np.cos(2 * x)) * y[0]))


def mathieu_jac(x, y, p):
    A = np.zeros((2, 2, x.size))
    A[0, 1] = 1.0
    A[1, 0] = -(p[0] - 10 * np.cos(2 * x))
    B = np.zeros((2, 1, x.size))
    B[1, 0] = -y[0]
    return A, B


def mathieu_bc(ya, yb, p):
    return np.array([ya[1], yb[1], ya[0] - 1.0])


def mathieu_bc_jac(ya, yb, p):
    a, b = np.zeros((3, 2)), np.zeros((3, 2))
    a[0, 1], b[1, 1], a[2, 0] = 1.0, 1.0, 1.0
    return a, b, np.zeros((3, 1))


def mathieu_start():
    x = np.linspace(0, np.pi, 5)
    y = np.zeros((2, 5))
    y[0, 1], y[0, 3] = 1.0, -1.0
    return x, y


def test_parameter_problem_matches_solve_bvp():
    x, y = mathieu_start()
    kw = dict(p=[6.0], fun_jac=mathieu_jac, bc_jac=mathieu_bc_jac, tol=1e-6)
    ref = solve_bvp(mathieu_fun, mathieu_bc, x, y, **kw)
    got = C.solve_banded_bvp(mathieu_fun, mathieu_bc, x, y, **kw)
    assert ref.status == got.status == 0
    assert got.p[0] == pytest.approx(ref.p[0], abs=1e-10)
    np.testing.assert_allclose(got.x, ref.x, atol=1e-14)
    np.testing.assert_allclose(got.y, ref.y, atol=1e-9)
    np.testing.assert_allclose(got.rms_residuals, ref.rms_residuals, rtol=1e-5, atol=1e-12)
    assert got.sol(0.3).shape == (2,)


def test_band_matrix_is_scipys_global_jacobian_reordered():
    rng = np.random.default_rng(3)
    x = np.sort(np.concatenate([[0.0, np.pi], rng.uniform(0, np.pi, 9)]))
    n, k, N = 2, 1, x.size
    y = rng.standard_normal((n, N))
    p = np.array([2.5])
    rows = C.separated_rows(*mathieu_bc_jac(y[:, 0], y[:, -1], p)[:2])
    S = C._System(mathieu_fun, mathieu_bc, mathieu_jac, mathieu_bc_jac, n, k, *rows, x)
    z = np.vstack([y, np.full((1, N), p[0])])
    _, _, _, z_mid, _, _ = S.residual(z)
    band = S.jacobian(z, z_mid)
    M = S.M
    dense = np.zeros((M, M))
    for j in range(M):
        for i in range(max(0, j - S.u), min(M, j + S.l + 1)):
            dense[i, j] = band[S.l + S.u + i - j, j]
    # scipy's matrix: rows [collocation (n·(N−1)), bc (n + k)], columns [y_0 … y_{N−1}, p]
    h = np.diff(x)
    f = mathieu_fun(x, y, p)
    y_mid = 0.5 * (y[:, 1:] + y[:, :-1]) - 0.125 * h * (f[:, 1:] - f[:, :-1])
    A, B = mathieu_jac(x, y, p)
    Am, Bm = mathieu_jac(x[:-1] + 0.5 * h, y_mid, p)
    i_jac, j_jac = compute_jac_indices(n, N, k)
    ref = construct_global_jac(n, N, k, i_jac, j_jac, h, A, Am, B, Bm,
                               *mathieu_bc_jac(y[:, 0], y[:, -1], p)).toarray()
    # our unknowns: [y_0; p], [y_1; p], … — the p column of scipy is the sum of our p columns
    cols_y = np.array([i * (n + k) + j for i in range(N) for j in range(n)])
    cols_p = np.arange(N) * (n + k) + n
    ours_y = dense[:, cols_y]
    ours_p = dense[:, cols_p].sum(axis=1)
    row_order = np.concatenate([n * (N - 1) + rows[0],
                                np.arange(n * (N - 1)),
                                n * (N - 1) + rows[1]])
    # our rows: [bc at a, collocation (n + k per interval, the last k are p_{i+1} − p_i), bc at b]
    keep = np.concatenate([np.arange(rows[0].size),
                           [rows[0].size + i * (n + k) + j for i in range(N - 1) for j in range(n)],
                           M - rows[1].size + np.arange(rows[1].size)])
    np.testing.assert_allclose(ours_y[keep], ref[row_order, : n * N], atol=1e-12)
    np.testing.assert_allclose(ours_p[keep], ref[row_order, n * N], atol=1e-12)


def _linear(n_rows_bad=False):
    """y0' = y1, y1' = −y0 on [0, π/2]; y0(0) = 0, y0(π/2) = 1 → y0 = sin x."""
    def fun(x, y):
        return np.vstack([y[1], -y[0]])

    def jac(x, y):
        A = np.zeros((2, 2, x.size))
        A[0, 1], A[1, 0] = 1.0, -1.0
        return A

    def bc(ya, yb):
        return np.array([ya[0], 2 * ya[0] if n_rows_bad else yb[0] - 1.0])

    def bc_jac(ya, yb):
        a, b = np.zeros((2, 2)), np.zeros((2, 2))
        a[0, 0] = 1.0
        if n_rows_bad:
            a[1, 0] = 2.0
        else:
            b[1, 0] = 1.0
        return a, b

    return fun, bc, jac, bc_jac


def test_linear_problem_exact_and_like_solve_bvp():
    fun, bc, jac, bc_jac = _linear()
    x = np.linspace(0, np.pi / 2, 4)
    y = np.zeros((2, x.size))
    got = C.solve_banded_bvp(fun, bc, x, y, fun_jac=jac, bc_jac=bc_jac, tol=1e-8)
    ref = solve_bvp(fun, bc, x, y, fun_jac=jac, bc_jac=bc_jac, tol=1e-8)
    assert got.status == 0 and got.x.size == ref.x.size
    np.testing.assert_allclose(got.sol(got.x)[0], np.sin(got.x), atol=1e-7)
    np.testing.assert_allclose(got.y, ref.y, atol=1e-12)


def test_singular_system_is_status_2_like_solve_bvp():
    fun, bc, jac, bc_jac = _linear(n_rows_bad=True)
    x = np.linspace(0, np.pi / 2, 4)
    y = np.zeros((2, x.size))
    got = C.solve_banded_bvp(fun, bc, x, y, fun_jac=jac, bc_jac=bc_jac)
    ref = solve_bvp(fun, bc, x, y, fun_jac=jac, bc_jac=bc_jac)
    assert got.status == ref.status == 2
    assert not got.success and "singular" in got.message.lower()


def test_mesh_cap_is_status_1_like_solve_bvp():
    x, y = mathieu_start()
    kw = dict(p=[6.0], fun_jac=mathieu_jac, bc_jac=mathieu_bc_jac, tol=1e-9, max_nodes=12)
    ref = solve_bvp(mathieu_fun, mathieu_bc, x, y, **kw)
    got = C.solve_banded_bvp(mathieu_fun, mathieu_bc, x, y, **kw)
    assert got.status == ref.status == 1
    assert got.x.size == ref.x.size


def test_coupled_boundary_conditions_fall_back_to_solve_bvp():
    """Periodic conditions couple both ends: not banded, handed to solve_bvp unchanged."""
    def fun(x, y):
        return np.vstack([y[1], -y[0] + np.cos(x)])

    def jac(x, y):
        A = np.zeros((2, 2, x.size))
        A[0, 1], A[1, 0] = 1.0, -1.0
        return A

    def bc(ya, yb):
        return ya - yb

    def bc_jac(ya, yb):
        return np.eye(2), -np.eye(2)

    assert C.separated_rows(*bc_jac(None, None)) is None
    x = np.linspace(0, 2 * np.pi, 8)
    y = np.zeros((2, x.size))
    got = C.solve_banded_bvp(fun, bc, x, y + 0.1, fun_jac=jac, bc_jac=bc_jac)
    ref = solve_bvp(fun, bc, x, y + 0.1, fun_jac=jac, bc_jac=bc_jac)
    assert got.status == ref.status
    np.testing.assert_allclose(got.y, ref.y)


def test_flexible_arm_solve_identical_to_solve_bvp(monkeypatch):
    """The project's own 16-unknown BVP (case 4-1, speed bounds active): same mesh, same answer."""
    from flexjoint.solvers import solve as S
    from flexjoint.files.presets import load_preset

    sc = load_preset("case41a_least_effort")
    got = S.solve(sc, modified_law=False)
    # two joints: one Newton pass per mesh, scipy's own algorithm
    monkeypatch.setattr(S, "solve_banded_bvp", lambda *a, newton_passes, **kw: solve_bvp(*a, **kw))
    ref = S.solve(sc, modified_law=False)
    assert got.success and ref.success
    assert got.nodes == ref.nodes
    np.testing.assert_allclose(got.x, ref.x, atol=1e-9)
    np.testing.assert_allclose(got.u, ref.u, atol=1e-7)
    assert got.cost["total"] == pytest.approx(ref.cost["total"], rel=1e-10)


def test_bad_mesh_rejected():
    fun, bc, jac, bc_jac = _linear()
    with pytest.raises(ValueError):
        C.solve_banded_bvp(fun, bc, np.array([0.0, 0.0, 1.0]), np.zeros((2, 3)), fun_jac=jac, bc_jac=bc_jac)


def test_payload_parameter_with_gravity_matches_solve_bvp(monkeypatch):
    """Robust maximum payload in a vertical plane: the boundary states move with the payload
    (static spring deflection), so the conditions at a depend on p too — same answer either way."""
    from flexjoint.studies import payload as P
    from flexjoint.files.presets import load_preset

    sc = load_preset("vertical_plane_demo").replace(bounds="constant")
    monkeypatch.setattr(P, "EXTRA_NODE_AT", (100.0,))  # scipy's refinement rule, so both meshes grow alike
    got = P.robust_max_payload(sc, max_steps=3)
    monkeypatch.setattr(P, "solve_banded_bvp", lambda *a, extra_node_at, **kw: solve_bvp(*a, **kw))
    ref = P.robust_max_payload(sc, max_steps=3)
    assert [h.converged for h in got.history] == [h.converged for h in ref.history]
    assert any(h.converged for h in got.history)
    for a, b in zip(got.history, ref.history):
        if a.converged:
            assert a.payload == pytest.approx(b.payload, rel=1e-7)
            assert a.nodes == b.nodes


def test_conditions_that_couple_the_ends_later_are_refused():
    """A split read from the first Jacobian must hold at every iterate, or the band would drop terms."""
    fun, bc, jac, _ = _linear()

    def bc_jac(ya, yb):
        a, b = np.zeros((2, 2)), np.zeros((2, 2))
        a[0, 0], b[1, 0] = 1.0, 1.0
        b[0, 1] = ya[1]  # zero at the start guess (y = 0), not after the first step
        return a, b

    x = np.linspace(0, np.pi / 2, 4)
    with pytest.raises(ValueError, match="not separated"):
        C.solve_banded_bvp(fun, bc, x, np.zeros((2, x.size)), fun_jac=jac, bc_jac=bc_jac, tol=1e-8)


def _viscous():
    """ε y'' = y − y y' on [0, 1] (a boundary layer), y(0) = −1, y(1) = 1.5, ε = 0.03: from y = 0 on
    11 nodes scipy's Newton iteration stops on its limits with the residual still large."""
    eps = 0.03

    def fun(x, y):
        return np.vstack([y[1], (y[0] - y[0] * y[1]) / eps])

    def jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 0] = (1 - y[1]) / eps
        J[1, 1] = -y[0] / eps
        return J

    def bc(a, b):
        return np.array([a[0] + 1, b[0] - 1.5])

    def bc_jac(a, b):
        A, B = np.zeros((2, 2)), np.zeros((2, 2))
        A[0, 0], B[1, 0] = 1.0, 1.0
        return A, B

    return fun, bc, jac, bc_jac


def test_a_second_newton_pass_converges_on_the_first_mesh_and_keeps_it_smaller():
    fun, bc, jac, bc_jac = _viscous()
    x, y = np.linspace(0, 1, 11), np.zeros((2, 11))
    kw = dict(fun_jac=jac, bc_jac=bc_jac, tol=1e-4, max_nodes=5000)
    one = C.solve_banded_bvp(fun, bc, x, y, **kw)
    assert one.success
    # newton_passes=1 is scipy's algorithm itself: the same meshes and iterates as solve_bvp
    ref = solve_bvp(fun, bc, x, y, **kw)
    assert one.x.size == ref.x.size
    np.testing.assert_allclose(one.y, ref.y, atol=1e-9)
    two = C.solve_banded_bvp(fun, bc, x, y, newton_passes=2, **kw)
    assert two.success and two.x.size < one.x.size
    t = np.linspace(0, 1, 201)
    np.testing.assert_allclose(two.sol(t)[0], one.sol(t)[0], atol=1e-4)
    with pytest.raises(ValueError, match="newton_passes"):
        C.solve_banded_bvp(fun, bc, x, y, newton_passes=0, **kw)


def test_heap_pad_is_set_once_and_says_whether_it_could():
    assert isinstance(C.keep_heap_pages(), bool)
    assert C.keep_heap_pages() is C.keep_heap_pages()
