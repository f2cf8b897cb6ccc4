"""Anderson mixing of the eq. 24 re-solves (flexjoint.solvers.fixed_point)."""
import numpy as np

from flexjoint.solvers.fixed_point import Anderson


def _iterate(F, u, step, tol=1e-10, most=500):
    for k in range(1, most + 1):
        g = F(u)
        if np.max(np.abs(g - u)) <= tol:
            return k, g
        u = step(u, g)
    return most, u


def test_anderson_beats_plain_iteration_on_a_linear_contraction():
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    A = Q @ np.diag([0.9, 0.6, -0.45, 0.3]) @ Q.T      # contraction, spectral radius 0.9
    b = rng.normal(size=4)
    F = lambda u: A @ u + b                             # noqa: E731
    exact = np.linalg.solve(np.eye(4) - A, b)
    plain, u_plain = _iterate(F, np.zeros(4), lambda u, g: g)
    acc = Anderson(memory=4)
    fast, u_fast = _iterate(F, np.zeros(4), acc.step)
    assert np.allclose(u_plain, exact, atol=1e-8) and np.allclose(u_fast, exact, atol=1e-8)
    assert plain > 150 and fast <= 8                    # 4 unknowns, memory 4: nearly exact after 5


def test_first_step_is_plain_and_wild_proposals_fall_back():
    acc = Anderson()
    assert np.array_equal(acc.step([0.0, 0.0], [1.0, 2.0]), [1.0, 2.0])
    # a history whose differences are nearly parallel would extrapolate far: the plain step is kept
    acc = Anderson(max_growth=2.0)
    acc.step([0.0, 0.0], [1.0, 1.0])
    nxt = acc.step([1.0, 1.0], [1.0 + 1e-9, 1.0 + 1.0])
    assert np.linalg.norm(nxt - [1.0, 1.0]) <= 2.0 * np.linalg.norm([1e-9, 1.0]) + 1e-12
