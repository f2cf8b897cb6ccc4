"""Generated numeric kernels (flexjoint.model.kernels) against sympy ``subs`` of the derivation.

Every kernel is evaluated at seeded random nodes (three columns at once, so the vectorisation over
mesh nodes is exercised) and compared entry by entry with the derivation's expressions evaluated by
sympy at the same numbers: ``|kernel − sympy| ≤ 1e-10 (1 + |sympy|)``. Jacobians are compared with
sympy's own differentiation of the derivation's right-hand sides (not with the kernels' source).
"""
import json
import os

import numpy as np
import pytest
import sympy as sp

from flexjoint.model import kernels as K
from flexjoint.model.derivation import PARAM_NAMES
from flexjoint.model.kernels import param_vector, saturate, total_jacobian

RTOL = 1e-10
NODES = 3


def _params(seed):
    """Physically plausible random parameters (PARAM_NAMES order) and their sympy substitution."""
    rng = np.random.default_rng(seed)
    v = dict(L1=rng.uniform(0.5, 1.5), L2=rng.uniform(0.5, 1.5), m1=rng.uniform(1, 3), m2=rng.uniform(1, 3),
             I1=rng.uniform(0.05, 0.3), I2=rng.uniform(0.05, 0.3), J1=rng.uniform(1, 3), J2=rng.uniform(1, 3),
             k1=rng.uniform(1e3, 2e4), k2=rng.uniform(1e3, 2e4), mp=rng.uniform(0, 5), g=9.81,
             r1=rng.uniform(0.005, 0.02), r2=rng.uniform(0.005, 0.02),
             tau1=rng.uniform(80, 120), tau2=rng.uniform(80, 120), om1=rng.uniform(4, 7), om2=rng.uniform(4, 7),
             **{f"w{i}": rng.uniform(0, 100) for i in range(1, 9)})
    v["Lc1"], v["Lc2"] = 0.45 * v["L1"], 0.55 * v["L2"]
    return tuple(float(v[n]) for n in PARAM_NAMES)


def _subs(der, p, extra=()):
    d = {der.params[n]: sp.Float(val) for n, val in zip(PARAM_NAMES, p)}
    d.update({s: sp.Float(val) for s, val in extra})
    return d


def _ref(exprs, psub, syms, values):
    """sympy values of ``exprs`` (list) at each column of ``values`` (len(syms), m) → (len(exprs), m)."""
    reduced = [sp.sympify(e).xreplace(psub) for e in exprs]
    out = np.empty((len(exprs), values.shape[1]))
    for k in range(values.shape[1]):
        pt = {s: sp.Float(float(v)) for s, v in zip(syms, values[:, k])}
        out[:, k] = [float(e.xreplace(pt)) for e in reduced]
    return out


def _close(got, ref):
    err = np.abs(got - ref) / (1.0 + np.abs(ref))
    assert np.max(err) <= RTOL, f"max relative error {np.max(err):.2e} at {np.unravel_index(np.argmax(err), err.shape)}"


def _model(der, label):
    if label == "flex":
        return dict(x=der.x, psi=der.psi, u=der.u, f=der.f, cost=der.costate_rhs, u_star=der.u_star,
                    u_upper=der.u_upper, u_lower=der.u_lower, G=der.G)
    return dict(der.rigid, cost=der.rigid["costate_rhs"])


def _random_nodes(n, seed, costate_scale=1.0):
    rng = np.random.default_rng(seed)
    Y = rng.uniform(-1.5, 1.5, (n, NODES))
    Y[n // 2:] *= costate_scale
    u = rng.uniform(-100, 100, (2, NODES))
    return Y, u


@pytest.mark.parametrize("label", ["flex", "rigid"])
def test_rhs_and_jacobian_equal_sympy(compiled, derivation, label):
    K, m = compiled[label], _model(derivation, label)
    p = _params(1)
    Y, u = _random_nodes(K.n, 2)
    syms = list(m["x"]) + list(m["psi"])
    F = sp.Matrix(list(m["f"]) + list(m["cost"]))
    psub = _subs(derivation, p)
    Fp = F.xreplace(psub)
    vals = np.vstack([Y, u])
    allsyms = syms + list(m["u"])
    ref = _ref(list(Fp), {}, allsyms, vals)
    _close(K.rhs(Y, u, p)[0], ref)
    # the one-point float kernel (eq. 24 ramp integrations) against sympy too
    scalar = np.array([K.rhs_scalar(Y[:, j].tolist(), u[:, j].tolist(), p) for j in range(NODES)]).T
    assert all(isinstance(v, float) for v in K.rhs_scalar(Y[:, 0].tolist(), u[:, 0].tolist(), p))
    _close(scalar, ref)
    A, B = K.jac(Y, u, p)
    assert A.shape == (K.n, K.n, NODES) and B.shape == (K.n, 2, NODES)
    refA = _ref(list(Fp.jacobian(syms)), {}, allsyms, vals).reshape(K.n, K.n, NODES)
    refB = _ref(list(Fp.jacobian(list(m["u"]))), {}, allsyms, vals).reshape(K.n, 2, NODES)
    _close(A, refA)
    _close(B, refB)
    # one node alone gives the same column (no cross-node mixing in the vectorised code)
    _close(K.rhs(Y[:, 1:2], u[:, 1:2], p)[0][:, 0], K.rhs(Y, u, p)[0][:, 1])


@pytest.mark.parametrize("label", ["flex", "rigid"])
@pytest.mark.parametrize("kind", ["constant", "speed"])
def test_control_kernel_equals_sympy(compiled, derivation, label, kind):
    """eq. 34 (u_star), its Y-derivative, and the bounds of eq. 22 / eq. 36 with their derivatives."""
    K, m = compiled[label], _model(derivation, label)
    p = _params(3)
    Y, _ = _random_nodes(K.n, 4)
    syms = list(m["x"]) + list(m["psi"])
    psub = _subs(derivation, p)
    got = K.control[kind](Y, p)
    exprs = [m["u_star"], m["u_star"].jacobian(syms), m["u_lower"][kind], m["u_upper"][kind],
             m["u_lower"][kind].jacobian(syms), m["u_upper"][kind].jacobian(syms)]
    for g, e in zip(got, exprs):
        ref = _ref(list(e), psub, syms, Y).reshape(g.shape)
        _close(g, ref)


@pytest.mark.parametrize("label", ["flex", "rigid"])
def test_gravity_and_payload_derivative_kernels(compiled, derivation, label):
    K, m = compiled[label], _model(derivation, label)
    p = _params(5)
    Y, u = _random_nodes(K.n, 6)
    syms = list(m["x"]) + list(m["psi"]) + list(m["u"])
    psub = _subs(derivation, p)
    vals = np.vstack([Y, u])
    _close(K.gravity(Y, p)[0], _ref(list(m["G"]), psub, syms, vals))
    dfdp = m["f"].diff(derivation.params["mp"])
    _close(K.dfdp(Y, u, p)[0], _ref(list(dfdp), psub, syms, vals))


@pytest.mark.slow
@pytest.mark.parametrize("label", ["flex", "rigid"])
@pytest.mark.parametrize("kind", ["constant", "speed"])
def test_maxload_kernels_equal_sympy(compiled, derivation, label, kind):
    """Robust mode's regularised BVP: right-hand side, its Jacobian in Y and in mp, and the torque law."""
    K = compiled[label]
    ml = derivation.maxload["flexible" if label == "flex" else "rigid"]
    prob = ml[kind]
    p = _params(7)
    eps = 0.05
    n = K.n + 1
    rng = np.random.default_rng(8)
    Y = rng.uniform(-1.5, 1.5, (n, NODES))
    syms = list(prob["Y"])
    F = prob["F"]
    psub = _subs(derivation, p, [(ml["eps"], eps)])
    pe = p + (eps,)
    _close(K.maxload[kind]["rhs"](Y, pe)[0], _ref(list(F), psub, syms, Y))
    A, B = K.maxload[kind]["jac"](Y, pe)
    _close(A, _ref(list(F.jacobian(syms)), psub, syms, Y).reshape(n, n, NODES))
    # ∂F/∂mp by our own differentiation of F (the parameter of solve_bvp)
    _close(B, _ref(list(F.diff(ml["mp"])), psub, syms, Y).reshape(n, 1, NODES))
    _close(K.maxload[kind]["torque"](Y, pe)[0], _ref(list(prob["u"]), psub, syms, Y))


def test_param_vector_order(preset):
    sc = preset("vertical_plane_demo").replace(payload=3.5, k=(111.0, 222.0))
    p = dict(zip(PARAM_NAMES, param_vector(sc)))
    assert (p["mp"], p["k1"], p["k2"], p["g"]) == (3.5, 111.0, 222.0, sc.g)
    assert (p["L1"], p["J2"], p["r1"], p["tau2"], p["om1"]) == (sc.L[0], sc.J[1], sc.R[0], sc.tau_s[1], sc.omega_s[0])
    assert tuple(p[f"w{i}"] for i in range(1, 9)) == tuple(sc.state_weights)


def test_param_vector_is_the_scenarios_alone_and_cached(preset):
    """The scenario alone decides the vector (no override arguments); equal scenarios share one
    cached tuple, and a varied scenario gets its own."""
    sc = preset("vertical_plane_demo")
    assert param_vector(sc) is param_vector(sc.replace())
    other = param_vector(sc.replace(payload=sc.payload + 1.0))
    assert dict(zip(PARAM_NAMES, other))["mp"] == sc.payload + 1.0
    assert dict(zip(PARAM_NAMES, param_vector(sc)))["mp"] == sc.payload
    with pytest.raises(TypeError):
        param_vector(sc, payload=3.5)


def test_saturate_and_total_jacobian_by_hand():
    """Tiny hand-checkable case: clip (5, −5, 0.5) to [−1, 1]; dF/dY = A + B·du/dY."""
    u, lo, hi = saturate(np.array([[5.0, -5.0, 0.5]]), -np.ones((1, 3)), np.ones((1, 3)))
    assert u.tolist() == [[1.0, -1.0, 0.5]]
    assert lo.tolist() == [[False, True, False]] and hi.tolist() == [[True, False, False]]
    A = np.zeros((2, 2, 1))
    B = np.array([[[1.0, 0.0]], [[0.0, 2.0]]]).reshape(2, 2, 1)  # (n=2, 2 controls, m=1)
    du = np.array([[[3.0, 0.0]], [[0.0, 4.0]]]).reshape(2, 2, 1)
    assert total_jacobian(A, B, du)[:, :, 0].tolist() == [[3.0, 0.0], [0.0, 8.0]]


def test_cached_source_is_read_only_from_a_file_nobody_else_can_change(tmp_path, monkeypatch):
    """The cached kernel text is compiled and run, so a cache file that another user could have
    written (group- or world-writable) is ignored and the source derived afresh."""
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("FLEXJOINT_CACHE", str(folder))
    monkeypatch.setattr(K, "_model_sources", lambda n=2, form=None: {"k": "derived"})
    path = K._cache_dir() / f"kernels-n2-{K._source_key()}.json"
    path.write_text(json.dumps({"k": "cached"}), encoding="utf-8")
    os.chmod(path, 0o600)
    assert K._load_sources() == {"k": "cached"}
    os.chmod(path, 0o666)
    assert K._load_sources() == {"k": "derived"}
    assert os.stat(path).st_mode & 0o077 == 0  # rewritten, private to this user
