"""Arms of one, three and four flexible joints, solved: the shipped presets ``one_link_flexible``,
``three_link_flexible`` and ``four_link_flexible`` through the same solve, eq. 24 and robust search as
the paper's arm (the direct method for these arms: tests/test_nlink_direct.py)."""
from __future__ import annotations

import pytest

from flexjoint.files.presets import load_preset
from flexjoint.model.errors import ScenarioError
from flexjoint.model.scenario import with_weighting
from flexjoint.solvers.solve import solve
from flexjoint.status import Status
from flexjoint.studies.payload import robust_max_payload

PRESETS = {1: "one_link_flexible", 3: "three_link_flexible", 4: "four_link_flexible"}

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module", params=sorted(PRESETS), ids=lambda n: f"n{n}")
def arm(request, kernels_of):
    kernels_of(request.param)  # made once for the session, before its first test
    return request.param, load_preset(PRESETS[request.param])


def test_both_weightings_converge_and_least_vibration_vibrates_less(arm):
    n, sc = arm
    effort, vibration = solve(sc), solve(with_weighting(sc, "least vibration"))
    for s in (effort, vibration):
        assert s.status is Status.CONVERGED, s.message
        assert s.x.shape[0] == 4 * n and s.u.shape[0] == n and s.link_angles.shape[0] == n
        assert s.bc_residual <= sc.bc_tol and s.collocation_residual <= sc.tol
    assert all(v < e for v, e in zip(vibration.peak_deflection, effort.peak_deflection))
    assert vibration.vibration_rms < effort.vibration_rms
    table = effort.table()
    assert {f"u{i}" for i in range(1, n + 1)} <= set(table) and f"x{4 * n}" in table and "tip_x" in table


def test_modified_law_is_continuous_after_its_passes(arm):
    n, sc = arm
    s = solve(sc.replace(ramp=0.05), ramp_passes=8)
    assert s.status is Status.CONVERGED, s.message
    assert s.ramp_jump <= 1e-3 * min(sc.tau_s) * 2 and abs(s.u[:, 0]).max() <= 1e-9  # starts from rest torque


def test_robust_maximum_and_the_rigid_limit(arm):
    """The certified bracket, and as k → ∞ the flexible arm carries what the rigid arm does (≤ 0.5 %)."""
    n, sc = arm
    r = robust_max_payload(sc)
    assert r.status is Status.CONVERGED, r.message
    assert r.details["lower_bound"] <= r.payload <= r.details["upper_bound"] <= 1.002 * r.payload
    if n == 4:
        # the indirect search with k = 1e6 on four joints takes ~150 s (stiff BVP, fine meshes): the rigid
        # limit of four joints is checked by the direct method (tests/test_nlink_direct.py)
        return
    rigid = robust_max_payload(sc, model="rigid")
    stiff = robust_max_payload(sc.replace(k=(1e6,) * n))
    assert rigid.success and stiff.success
    assert abs(stiff.payload / rigid.payload - 1) <= 5e-3, (stiff.payload, rigid.payload)


def test_lists_must_fit_the_number_of_joints():
    sc = load_preset("three_link_flexible")
    with pytest.raises(ScenarioError, match=r"arm\.k = .* needs a list of 3 numbers") as e:
        sc.replace(k=(5000.0, 5000.0))
    assert e.value.field == "arm.k"
    with pytest.raises(ScenarioError, match="for two joints only") as e:
        sc.with_values({"motion.end.point": [1.0, 1.0]})
    assert e.value.field == "motion.end.point"
    with pytest.raises(ScenarioError, match="a list of 3 joint angles") as e:
        sc.with_values({"motion.end.joints_deg": [100.0, -20.0]})
    assert e.value.field == "motion.end.joints_deg"

