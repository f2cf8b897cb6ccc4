"""Planar two-link kinematics: elbow and tip positions, inverse kinematics.

Angles follow the paper's convention (eq. 26): θ1 is the absolute angle of link 1 from
the x axis, θ3 the angle of link 2 relative to link 1, both in radians; positions are in
m.  For the flexible arm the link angles are θ1 = x1 + x5 and θ3 = x3 + x7.

All functions are vectorised: angle arguments broadcast against each other and positions
come back with a leading axis of length 2 holding (x, y).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexjoint.model.errors import ScenarioError

__all__ = [
    "elbow_position",
    "tip_position",
    "forward_kinematics",
    "joint_positions",
    "inverse_kinematics",
    "reach_limits",
    "is_reachable",
]

_EDGE = 1e-12  # relative slack at the annulus edges, for points computed by FK


def elbow_position(theta1: Any, L: tuple[float, float]) -> np.ndarray:
    """Position of joint 2 (the elbow).

    Parameters
    ----------
    theta1 : array_like
        Absolute angle of link 1, rad.
    L : (L1, L2)
        Link lengths, m.

    Returns
    -------
    ndarray, shape (2, *theta1.shape)
        (x, y) of the elbow, m.
    """
    theta1 = np.asarray(theta1, dtype=float)
    return L[0] * np.stack([np.cos(theta1), np.sin(theta1)])


def tip_position(theta1: Any, theta3: Any, L: tuple[float, float]) -> np.ndarray:
    """Position of the tip (end effector, where the payload sits).

    Parameters
    ----------
    theta1, theta3 : array_like
        Link-1 angle and link-2 angle relative to link 1, rad (broadcast together).
    L : (L1, L2)
        Link lengths, m.

    Returns
    -------
    ndarray, shape (2, *broadcast shape)
        (x, y) of the tip, m.
    """
    theta1, theta3 = np.broadcast_arrays(np.asarray(theta1, dtype=float),
                                         np.asarray(theta3, dtype=float))
    absolute2 = theta1 + theta3
    return elbow_position(theta1, L) + L[1] * np.stack([np.cos(absolute2),
                                                        np.sin(absolute2)])


def joint_positions(angles: Any, L: Any) -> np.ndarray:
    """Ends of the links of an arm of any number of joints (the last one is the tip).

    Parameters
    ----------
    angles : array_like, shape (n, ...)
        Joint angles, each relative to the link before (θ1 absolute), rad.
    L : sequence of n floats
        Link lengths, m.

    Returns
    -------
    ndarray, shape (n, 2, ...)
        (x, y) of the end of link 1, 2, …, n, m.
    """
    angles = np.asarray(angles, dtype=float)
    phi = np.cumsum(angles, axis=0)
    steps = np.asarray(L, dtype=float).reshape((-1,) + (1,) * (angles.ndim - 1))[:, None] * \
        np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.cumsum(steps, axis=0)


def forward_kinematics(theta1: Any, theta3: Any, L: tuple[float, float]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions, each of shape (2, *broadcast shape), m."""
    theta1, theta3 = np.broadcast_arrays(np.asarray(theta1, dtype=float),
                                         np.asarray(theta3, dtype=float))
    return elbow_position(theta1, L), tip_position(theta1, theta3, L)


def reach_limits(L: tuple[float, float]) -> tuple[float, float]:
    """Inner and outer radius of the reachable annulus, |L1 − L2| ≤ r ≤ L1 + L2 (m)."""
    return abs(L[0] - L[1]), L[0] + L[1]


def is_reachable(point: Any, L: tuple[float, float]) -> np.ndarray | bool:
    """Whether tip position(s) ``point`` (shape (2, ...)) lie in the reachable annulus."""
    xy = np.asarray(point, dtype=float)
    r = np.hypot(xy[0], xy[1])
    r_min, r_max = reach_limits(L)
    slack = _EDGE * (L[0] + L[1])
    ok = np.isfinite(r) & (r >= r_min - slack) & (r <= r_max + slack)
    return bool(ok) if ok.ndim == 0 else ok


def inverse_kinematics(point: Any, L: tuple[float, float], elbow: str = "down", *,
                       field: str = "point") -> tuple[Any, Any]:
    """Link angles that put the tip at ``point``.

    Parameters
    ----------
    point : array_like, shape (2, ...)
        Tip position(s) (x, y), m.
    L : (L1, L2)
        Link lengths, m.
    elbow : {"down", "up"}
        Branch: ``"down"`` gives θ3 ∈ [−π, 0] (the paper's case, x3 = −120° → −60°),
        ``"up"`` gives θ3 ∈ [0, π].
    field : str
        Key named in the error, e.g. ``"motion.end.point"``.

    Returns
    -------
    (theta1, theta3)
        Radians; floats for one point, arrays of shape ``point.shape[1:]`` otherwise.
        θ1 is in (−π, π].

    Raises
    ------
    ScenarioError
        If a point lies outside |L1 − L2| ≤ r ≤ L1 + L2, or ``elbow`` is not a branch.
    """
    if elbow not in ("down", "up"):
        elbow_field = field.rsplit(".", 1)[0] + ".elbow" if "." in field else "elbow"
        raise ScenarioError(elbow_field, elbow, 'must be "down" or "up"')
    xy = np.asarray(point, dtype=float)
    if xy.ndim == 0 or xy.shape[0] != 2:
        raise ScenarioError(field, point, "must be a point (x, y) in m")
    ok = np.atleast_1d(is_reachable(xy, L))
    if not ok.all():
        bad = xy.reshape(2, -1)[:, int(np.argmin(ok.reshape(-1)))]
        r_min, r_max = reach_limits(L)
        r = math.hypot(bad[0], bad[1])
        raise ScenarioError(
            field, tuple(float(v) for v in bad),
            f"the tip cannot reach it: reachable points have |L1 − L2| ≤ r ≤ L1 + L2, "
            f"i.e. {r_min:g} m ≤ r ≤ {r_max:g} m (this point has r = {r:.6g} m)")
    x, y = xy[0], xy[1]
    cos3 = (x * x + y * y - L[0] ** 2 - L[1] ** 2) / (2.0 * L[0] * L[1])
    theta3 = np.arccos(np.clip(cos3, -1.0, 1.0))
    if elbow == "down":
        theta3 = -theta3
    theta1 = np.arctan2(y, x) - np.arctan2(L[1] * np.sin(theta3), L[0] + L[1] * np.cos(theta3))
    theta1 = np.angle(np.exp(1j * theta1))  # wrap into (−π, π]
    if np.ndim(theta1) == 0:
        return float(theta1), float(theta3)
    return theta1, theta3
