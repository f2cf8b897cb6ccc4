"""The compact form of the derivation (named quantities) against the expanded expressions,
and the comparison of the exact costate equations with the printed eq. 33.

Identity check: every component of the compact form, with the definitions substituted back
(:meth:`CompactForm.expand`), equals the derived expression *exactly* at seeded random
rational points.  Rational angles would leave ``cos(3/7)`` unevaluated, so each angle variable
gets a rational point of the unit circle instead, ``cos x = (1 − t²)/(1 + t²)``,
``sin x = 2t/(1 + t²)``, and the sine and cosine of a sum of angles follow exactly from
``e^{i(x + y)} = e^{ix} e^{iy}``; every value is then a rational number and the difference must
be exactly 0.  (The states also appear outside the trigonometric functions; there they get
independent rational values, which is valid because ``x``, ``cos x`` and ``sin x`` satisfy no
algebraic relation but ``cos² + sin² = 1``.)
"""
from __future__ import annotations

import random

import pytest
import sympy as sp

from flexjoint.model.derivation import Named, costate_differences

SEEDS = (11, 12)


def _exact_point(der, seed: int):
    """Rational values of every parameter, state, costate and torque, and exact (cos, sin)
    of every state, as a function of an expression's trigonometric atoms."""
    rng = random.Random(seed)
    values = {}
    for name, sym in der.params.items():
        values[sym] = sp.Rational(rng.randint(1, 40), rng.randint(1, 17))
    for sym in list(der.x) + list(der.psi) + list(der.u):
        values[sym] = sp.Rational(rng.randint(-40, 40), rng.randint(1, 17))
    unit = {}
    for sym in der.x:
        t = sp.Rational(rng.randint(-30, 30), rng.randint(1, 13))
        unit[sym] = ((1 - t ** 2) + 2 * t * sp.I) / (1 + t ** 2)  # e^{ix}, exactly on the circle
    return values, unit


def _value(expr, point):
    values, unit = point
    trig = {}
    for atom in expr.atoms(sp.sin, sp.cos):
        z = sp.Integer(1)
        for sym, n in atom.args[0].as_coefficients_dict().items():
            assert sym in unit and n.is_integer, atom
            z *= unit[sym] ** int(n)
        z = sp.expand(z)
        trig[atom] = sp.re(z) if isinstance(atom, sp.cos) else sp.im(z)
    value = expr.xreplace(trig).xreplace(values)
    assert value.is_Rational, value
    return value


def _named_symbols(cf):
    return {n.symbol for n in cf.definitions}


def test_definitions_use_only_earlier_names(derivation):
    cf = derivation.compact
    seen = set()
    for named in cf.definitions:
        assert isinstance(named, Named)
        assert not (named.definition.free_symbols & (_named_symbols(cf) - seen)), named.symbol
        seen.add(named.symbol)
    assert len(seen) == len(cf.definitions)  # no name defined twice


@pytest.mark.parametrize("part", ["f", "costate_rhs", "printed_eq33"])
def test_compact_form_expands_to_the_derived_expressions(derivation, part):
    """Substituting the definitions back gives eq. 29, the exact −∂H/∂x and the printed eq. 33
    exactly, component by component, at two seeded rational points."""
    der, cf = derivation, derivation.compact
    full = getattr(der, part)
    expanded = cf.expand(getattr(cf, part))
    assert not (expanded.free_symbols & _named_symbols(cf))
    for seed in SEEDS:
        point = _exact_point(der, seed)
        for i in range(8):
            assert _value(expanded[i], point) == _value(full[i], point), (part, i, seed)


def test_omitted_terms_are_exact_minus_printed(derivation):
    der, cf = derivation, derivation.compact
    point = _exact_point(der, SEEDS[0])
    for i in range(8):
        assert (_value(cf.expand(cf.omitted[i]), point)
                == _value(der.costate_rhs[i] - der.printed_eq33[i], point))


def test_compact_costates_are_short_and_show_what_eq33_leaves_out(derivation):
    der, cf, p = derivation, derivation.compact, derivation.params
    g0 = {p["g"]: 0}
    for i in range(8):
        assert len(sp.latex(cf.costate_rhs[i])) < 800
        assert len(sp.latex(der.costate_rhs[i])) > len(sp.latex(cf.costate_rhs[i]))
    omitted = cf.omitted.subs(g0)
    assert omitted[0] == 0 and omitted[4] == 0  # x9 and x13 are complete in the horizontal plane
    assert all(omitted[i] != 0 for i in (1, 2, 3, 5, 6, 7))
    assert p["J1"] in omitted[6].free_symbols and p["J2"] in omitted[6].free_symbols  # J1 for J2
    assert cf.omitted[0].has(p["g"]) and cf.omitted[4].has(p["g"])  # with gravity: ∂G/∂x


@pytest.mark.slow
def test_rows_show_the_compact_form_and_keep_the_expanded_one(derivation):
    from flexjoint.model.derivation import tex_rows

    rows = derivation.equations(gravity=False, bounds="speed")
    kinds = [eq for eq, _, _ in rows]
    for kind, n in (("29", 8), ("29-expanded", 8), ("33-exact", 8), ("33-printed", 8),
                    ("33-omitted", 8), ("33-expanded", 8)):
        assert kinds.count(kind) == n, kind
    assert "29-named" in kinds and "33-named" in kinds
    named = " ".join(tex for eq, _, tex in rows if eq == "29-named")
    for name in ("d_{11}", "d_{12}", "d_{22}", r"\Delta", "a_{1}"):
        assert name in named
    assert "a_{4}" not in named  # a4, a5 only in the gravity terms, not shown for g = 0
    exact = [tex for eq, _, tex in rows if eq == "33-exact"]
    assert max(len(t) for t in exact) < 800
    assert max(len(t) for eq, _, t in rows if eq == "33-expanded") > 5000
    assert {eq for eq, _, _ in tex_rows(rows)} >= {"29", "33-exact"}
    assert not {eq for eq, _, _ in tex_rows(rows)} & {"29-named", "29-expanded"}
    with_g = " ".join(t for eq, _, t in derivation.equations(gravity=True) if eq == "29-named")
    assert "a_{4}" in with_g and r"\theta_{1} =" in with_g


def test_costate_differences_horizontal_and_with_gravity(derivation):
    """Horizontal plane: the printed x9 and x13 lines are complete, the six others differ;
    with gravity all eight differ (docs/method.md §6)."""
    assert costate_differences(False) == {9: False, 10: True, 11: True, 12: True, 13: False,
                                          14: True, 15: True, 16: True}
    assert costate_differences(True) == {i: True for i in range(9, 17)}


# --- the rigid arm ----------------------------------------------------------------------------
def _rigid_point(der, seed: int):
    """As :func:`_exact_point`, for the rigid arm's states y1..y4, costates y5..y8, torques."""
    rng = random.Random(seed)
    r = der.rigid
    values = {sym: sp.Rational(rng.randint(1, 40), rng.randint(1, 17)) for sym in der.params.values()}
    for sym in list(r["x"]) + list(r["psi"]) + list(r["u"]):
        values[sym] = sp.Rational(rng.randint(-40, 40), rng.randint(1, 17))
    unit = {}
    for sym in r["x"]:
        t = sp.Rational(rng.randint(-30, 30), rng.randint(1, 13))
        unit[sym] = ((1 - t ** 2) + 2 * t * sp.I) / (1 + t ** 2)
    return values, unit


def test_rigid_compact_form_expands_to_the_derived_rigid_arm(derivation):
    """M = D + J, the state equations and the optimal control of the rigid arm in named
    quantities give the derived expressions exactly; a wrong term would be caught."""
    der, rc = derivation, derivation.rigid["compact"]
    names = {n.symbol for n in rc.definitions}
    seen = set()
    for named in rc.definitions:  # every definition uses only earlier names
        assert not (named.definition.free_symbols & (names - seen)), named.symbol
        seen.add(named.symbol)
    pairs = [(rc.M, der.rigid["D"]), (rc.f, der.rigid["f"]), (rc.u_star, der.rigid["u_star"])]
    for seed in SEEDS:
        point = _rigid_point(der, seed)
        for compact, full in pairs:
            expanded = rc.expand(compact)
            assert not (expanded.free_symbols & names)
            for c, e in zip(expanded, full):
                assert _value(c, point) == _value(e, point), (compact, seed)
    # the check can fail: the motor inertia of the wrong joint in m22 changes the value
    wrong = rc.expand(rc.f).xreplace({der.params["J2"]: der.params["J1"]})
    point = _rigid_point(der, SEEDS[0])
    assert _value(wrong[1], point) != _value(der.rigid["f"][1], point)


def test_rigid_rows_are_short_and_keep_the_expanded_forms(derivation):
    rows = derivation.equations(gravity=False, bounds="speed")
    rigid = [(eq, tex) for eq, _, tex in rows if eq == "rigid"]
    assert len(rigid) == 6 and max(len(t) for _, t in rigid) < 300
    named = " ".join(tex for eq, _, tex in rows if eq == "rigid-named")
    for name in ("m_{11}", "m_{12}", "m_{22}", r"\Delta", r"\nu_{1}", "J_{1}"):
        assert name in named
    expanded = [tex for eq, _, tex in rows if eq == "rigid-expanded"]
    assert len(expanded) == 6 and max(len(t) for t in expanded) > 1000
