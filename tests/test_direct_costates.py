"""The direct method's costates (issue 27, part 2): the multipliers of its defect constraints,
-ν/s_x at the interval midpoints (flexjoint.solvers.direct._costate_estimates), against the indirect
method's costates of the same problem (the paper's cost, no eq. 24 ramps)."""
from __future__ import annotations

import numpy as np
import pytest

from flexjoint.solvers.direct import costate_difference, optimal_direct
from flexjoint.solvers.solve import solve

pytest.importorskip("casadi")


@pytest.fixture(scope="module")
def indirect(preset):
    memo = {}

    def get(name):
        if name not in memo:
            memo[name] = solve(preset(name, ramp=0.0))
        return memo[name]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("name", ["case41a_least_effort", "case41b_least_vibration", "one_link_flexible",
                                  "three_link_flexible"])
def test_direct_costates_are_within_2_percent_of_the_indirect_ones_at_200_intervals(indirect, name):
    sol = indirect(name)
    result = optimal_direct(sol.scenario, intervals=200)
    assert result.success
    assert result.costate.shape == (sol.costate.shape[0], 200)
    assert result.costate_t == pytest.approx(np.arange(200) / 200 + 1 / 400)
    worst = costate_difference(sol, result)
    assert worst.shape == (sol.costate.shape[0],)
    assert np.max(worst) < 0.02, worst


@pytest.mark.slow
def test_the_difference_falls_as_the_mesh_is_refined(indirect):
    sol = indirect("case41b_least_vibration")
    worst = [float(np.max(costate_difference(sol, optimal_direct(sol.scenario, intervals=n)))) for n in (50, 100, 200)]
    assert worst[0] > worst[1] > worst[2]


def test_the_sign_convention_is_pontryagins(indirect):
    """ψ = −ν/s_x: with the sign flipped the estimates are off by twice the costates' size."""
    sol = indirect("one_link_flexible")
    result = optimal_direct(sol.scenario, intervals=100)
    flipped = type(result)(**{**result.__dict__, "costate": -result.costate})
    assert np.max(costate_difference(sol, result)) < 0.05
    assert np.min(costate_difference(sol, flipped)) > 1.5


def test_the_trapezoidal_scheme_gives_no_estimate_rather_than_a_wrong_one(indirect):
    """Its multipliers oscillate on the stiff deflection states (39 % of the peak at 200 intervals)."""
    sol = indirect("one_link_flexible")
    result = optimal_direct(sol.scenario, intervals=200, scheme="trapezoidal")
    assert result.success and result.costate is None and result.costate_t is None
    with pytest.raises(ValueError, match="no costate estimates"):
        costate_difference(sol, result)


def test_a_costate_panel_draws_the_direct_estimates_dashed(indirect):
    from flexjoint.files import charts

    sol = indirect("one_link_flexible")
    result = optimal_direct(sol.scenario, intervals=100)
    spec = charts.costate_panel(sol, 1, direct=result).to_dict(validate=True)
    assert spec["encoding"]["strokeDash"]["scale"]["range"] == [[1, 0], [6, 3]]
    rows = spec["datasets"][spec["data"]["name"]]
    methods = {r["method"] for r in rows}
    assert methods == {"indirect (this solution)", "direct method (its multipliers)"}
    assert sum(r["method"].startswith("direct") for r in rows) == 100
    # without estimates, the plain panel
    plain = charts.costate_panel(sol, 1).to_dict()
    assert "strokeDash" not in plain.get("encoding", {})
