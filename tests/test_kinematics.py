"""Forward and inverse kinematics of the planar two-link arm (flexjoint.model.kinematics)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexjoint.model.kinematics import (
    elbow_position,
    forward_kinematics,
    inverse_kinematics,
    is_reachable,
    reach_limits,
    tip_position,
)
from flexjoint.model.scenario import ScenarioError

UNIT = (1.0, 1.0)


def test_paper_start_and_end_points():
    """Eq. 37: (60°, −120°) puts the tip at (1, 0); (120°, −60°) at (0, √3)."""
    assert tip_position(math.radians(60), math.radians(-120), UNIT) == \
        pytest.approx([1.0, 0.0], abs=1e-12)
    assert tip_position(math.radians(120), math.radians(-60), UNIT) == \
        pytest.approx([0.0, math.sqrt(3)], abs=1e-12)


def test_ik_of_paper_points_elbow_down():
    t1, t3 = inverse_kinematics((1.0, 0.0), UNIT, "down")
    assert (math.degrees(t1), math.degrees(t3)) == pytest.approx((60.0, -120.0), abs=1e-9)
    t1, t3 = inverse_kinematics((0.0, 1.73), UNIT, "down")
    # docs/method.md §6, §9: IK of the rounded point (0, 1.73) gives 120.12°, −60.23°.
    assert math.degrees(t1) == pytest.approx(120.12, abs=0.005)
    assert math.degrees(t3) == pytest.approx(-60.23, abs=0.005)


def test_ik_elbow_up_mirrors_down():
    t1, t3 = inverse_kinematics((1.0, 0.0), UNIT, "up")
    assert (math.degrees(t1), math.degrees(t3)) == pytest.approx((-60.0, 120.0), abs=1e-9)


def test_forward_shapes_and_elbow():
    theta1 = np.linspace(0, 1, 7)
    theta3 = np.linspace(-1, 0, 7)
    elbow, tip = forward_kinematics(theta1, theta3, (2.0, 0.5))
    assert elbow.shape == tip.shape == (2, 7)
    assert elbow == pytest.approx(elbow_position(theta1, (2.0, 0.5)))
    assert np.hypot(*elbow) == pytest.approx(np.full(7, 2.0))
    assert np.hypot(*(tip - elbow)) == pytest.approx(np.full(7, 0.5))
    # broadcasting a scalar against an array
    assert tip_position(0.3, np.zeros((3, 4)), UNIT).shape == (2, 3, 4)


def test_vectorised_ik_matches_pointwise():
    pts = np.array([[1.0, 0.5, -0.3], [0.0, 1.2, 1.0]])
    t1, t3 = inverse_kinematics(pts, (1.0, 0.8), "down")
    assert t1.shape == t3.shape == (3,)
    for i in range(3):
        assert (t1[i], t3[i]) == pytest.approx(
            inverse_kinematics(pts[:, i], (1.0, 0.8), "down"))


def test_reach_limits():
    assert reach_limits((1.0, 1.0)) == (0.0, 2.0)
    assert reach_limits((1.0, 0.4)) == pytest.approx((0.6, 1.4))
    assert is_reachable((2.0, 0.0), UNIT) and is_reachable((0.0, 0.0), UNIT)
    assert not is_reachable((2.0001, 0.0), UNIT)
    assert not is_reachable((0.5, 0.0), (1.0, 0.4))
    assert list(is_reachable([[0.5, 1.0], [0.0, 0.0]], (1.0, 0.4))) == [False, True]


@pytest.mark.parametrize("point, L", [((2.5, 0.0), UNIT), ((0.0, -3.0), UNIT),
                                      ((0.1, 0.1), (1.0, 0.4)), ((math.nan, 0.0), UNIT)])
def test_unreachable_point_names_field_and_annulus(point, L):
    with pytest.raises(ScenarioError) as e:
        inverse_kinematics(point, L, field="motion.end.point")
    assert e.value.field == "motion.end.point"
    msg = str(e.value)
    assert "|L1 − L2| ≤ r ≤ L1 + L2" in msg
    r_min, r_max = reach_limits(L)
    assert f"{r_min:g} m ≤ r ≤ {r_max:g} m" in msg


def test_bad_elbow_and_shape():
    with pytest.raises(ScenarioError) as e:
        inverse_kinematics((1.0, 0.0), UNIT, "sideways", field="motion.start.point")
    assert e.value.field == "motion.start.elbow"
    with pytest.raises(ScenarioError):
        inverse_kinematics((1.0, 0.0, 0.0), UNIT)


lengths = st.floats(0.1, 5.0)
angles = st.floats(-math.pi, math.pi)


@settings(max_examples=300, deadline=None)
@given(L1=lengths, L2=lengths, theta1=angles, theta3=st.floats(0.01, math.pi - 0.01),
       down=st.booleans())
def test_fk_ik_round_trip(L1, L2, theta1, theta3, down):
    """A reachable tip position: IK on either branch returns a pose FK maps back to it."""
    L = (L1, L2)
    theta3 = -theta3 if down else theta3
    tip = tip_position(theta1, theta3, L)
    t1, t3 = inverse_kinematics(tip, L, "down" if down else "up")
    assert (t3 <= 0) if down else (t3 >= 0)
    assert tip_position(t1, t3, L) == pytest.approx(tip, abs=1e-9 * (L1 + L2))
    # Away from the annulus edges the branch fixes the pose: same angles back.
    if 0.05 < abs(theta3) < math.pi - 0.05:
        assert t3 == pytest.approx(theta3, abs=1e-6)
        assert math.remainder(t1 - theta1, 2 * math.pi) == pytest.approx(0, abs=1e-6)
