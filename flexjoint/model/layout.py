"""The state layout, written once (paper eqs. 3, 26), for an arm of ``n`` flexible joints.

Every kernel, table column and chart reads the meaning of an index from here.  The paper's
two-link order generalises joint by joint — motor angles and speeds first, then deflections and
deflection rates — so for ``n = 2`` it is exactly the paper's ``x1 .. x8``:

==============  ==========================  =============================================
row (0-based)   paper name (n = 2)          meaning
==============  ==========================  =============================================
2i              x1 = θ2, x3 = θ4            motor i+1 angle, rad
2i + 1          x2 = θ2', x4 = θ4'          motor i+1 speed, rad/s
2n + 2i         x5 = θ1 − θ2, x7 = θ3 − θ4  joint i+1 deflection (link − motor), rad
2n + 2i + 1     x6 = x5', x8 = x7'          joint i+1 deflection rate, rad/s
==============  ==========================  =============================================

Costates follow in the same order (``x_{4n+1}`` is the costate of ``x1``).  Link angles are
``θ_link,i = x[2i] + x[2n+2i]``, each relative to the link before (as the paper's θ3).

Rigid arm (stiffness → ∞): states ``[θ1, θ1', θ3, θ3', …]`` (link angle and speed per joint, the
paper's odd θ numbering) and costates after them.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

__all__ = [
    "Layout", "layout", "MAX_JOINTS",
    "N_STATES", "STATE_NAMES", "COSTATE_NAMES", "STATE_LABELS", "STATE_UNITS",
    "MOTOR_ANGLE", "MOTOR_SPEED", "DEFLECTION", "DEFLECTION_RATE",
    "RIGID_STATE_NAMES", "RIGID_STATE_LABELS", "CONTROL_NAMES",
]

#: Arms of 1 … MAX_JOINTS flexible joints are supported.
MAX_JOINTS = 4


@dataclass(frozen=True)
class Layout:
    """Rows and names of the states of an ``n``-joint arm (see the module docstring)."""

    n: int

    @property
    def n_states(self) -> int:
        return 4 * self.n

    @property
    def motor_angle(self) -> tuple[int, ...]:
        return tuple(2 * i for i in range(self.n))

    @property
    def motor_speed(self) -> tuple[int, ...]:
        return tuple(2 * i + 1 for i in range(self.n))

    @property
    def deflection(self) -> tuple[int, ...]:
        return tuple(2 * self.n + 2 * i for i in range(self.n))

    @property
    def deflection_rate(self) -> tuple[int, ...]:
        return tuple(2 * self.n + 2 * i + 1 for i in range(self.n))

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(f"x{i}" for i in range(1, 4 * self.n + 1))

    @property
    def costate_names(self) -> tuple[str, ...]:
        return tuple(f"x{i}" for i in range(4 * self.n + 1, 8 * self.n + 1))

    @property
    def state_labels(self) -> tuple[str, ...]:
        motors = [f"motor {i} {w}" for i in range(1, self.n + 1) for w in ("angle", "speed")]
        joints = [f"joint {i} {w}" for i in range(1, self.n + 1) for w in ("deflection", "deflection rate")]
        return tuple(motors + joints)

    @property
    def state_units(self) -> tuple[str, ...]:
        return ("rad", "rad/s") * (2 * self.n)

    @property
    def rigid_state_names(self) -> tuple[str, ...]:
        return tuple(name for i in range(self.n) for name in (f"theta{2 * i + 1}", f"theta{2 * i + 1}_dot"))

    @property
    def rigid_state_labels(self) -> tuple[str, ...]:
        return tuple(f"link {i} {w}" for i in range(1, self.n + 1) for w in ("angle", "speed"))

    @property
    def control_names(self) -> tuple[str, ...]:
        return tuple(f"u{i}" for i in range(1, self.n + 1))

    @property
    def link_angle_names(self) -> tuple[str, ...]:
        """CSV names of the link angles: the paper's θ1, θ3 (odd numbers) for each joint."""
        return tuple(f"theta{2 * i + 1}" for i in range(self.n))


@lru_cache(maxsize=None)
def layout(n: int = 2) -> Layout:
    """The layout of an arm of ``n`` joints (1 … :data:`MAX_JOINTS`)."""
    if not (isinstance(n, int) and 1 <= n <= MAX_JOINTS):
        raise ValueError(f"arm.n = {n!r} is not allowed: the number of joints must be 1 to {MAX_JOINTS}")
    return Layout(n)


# The paper's two-link arm, by name (x1 .. x8).
_PAPER = layout(2)
N_STATES = _PAPER.n_states
STATE_NAMES = _PAPER.state_names
COSTATE_NAMES = _PAPER.costate_names
STATE_LABELS = _PAPER.state_labels
STATE_UNITS = _PAPER.state_units
MOTOR_ANGLE = _PAPER.motor_angle
MOTOR_SPEED = _PAPER.motor_speed
DEFLECTION = _PAPER.deflection
DEFLECTION_RATE = _PAPER.deflection_rate
RIGID_STATE_NAMES = _PAPER.rigid_state_names
RIGID_STATE_LABELS = _PAPER.rigid_state_labels
CONTROL_NAMES = _PAPER.control_names
