"""The state layout, written once (paper eqs. 3, 26).

Every kernel, table column and chart reads the meaning of an index from here.

Flexible arm, states ``x1 .. x8`` (row ``i - 1`` of every state array):

====  ==========================  =============================================
row   paper name                  meaning
====  ==========================  =============================================
0     x1 = θ2                     motor-1 angle, rad
1     x2 = θ2'                    motor-1 speed, rad/s
2     x3 = θ4                     motor-2 angle, rad
3     x4 = θ4'                    motor-2 speed, rad/s
4     x5 = θ1 − θ2                joint-1 deflection (link 1 − motor 1), rad
5     x6 = x5'                    joint-1 deflection rate, rad/s
6     x7 = θ3 − θ4                joint-2 deflection (link 2 − motor 2), rad
7     x8 = x7'                    joint-2 deflection rate, rad/s
====  ==========================  =============================================

Costates ``ψ = [x9 .. x16]`` follow in the same order (``x9`` is the costate of
``x1``). Link angles are ``θ1 = x1 + x5`` (absolute) and ``θ3 = x3 + x7``
(link 2 relative to link 1).

Rigid arm (stiffness → ∞), states ``[θ1, θ1', θ3, θ3']`` and costates after them.
"""

__all__ = [
    "N_STATES", "STATE_NAMES", "COSTATE_NAMES", "STATE_LABELS", "STATE_UNITS",
    "MOTOR_ANGLE", "MOTOR_SPEED", "DEFLECTION", "DEFLECTION_RATE",
    "RIGID_STATE_NAMES", "RIGID_STATE_LABELS", "CONTROL_NAMES",
]

N_STATES = 8
STATE_NAMES = tuple(f"x{i}" for i in range(1, 9))
COSTATE_NAMES = tuple(f"x{i}" for i in range(9, 17))
STATE_LABELS = (
    "motor 1 angle", "motor 1 speed", "motor 2 angle", "motor 2 speed",
    "joint 1 deflection", "joint 1 deflection rate",
    "joint 2 deflection", "joint 2 deflection rate",
)
STATE_UNITS = ("rad", "rad/s", "rad", "rad/s", "rad", "rad/s", "rad", "rad/s")

#: rows of the motor angles, motor speeds, deflections, deflection rates (joint 1, joint 2)
MOTOR_ANGLE = (0, 2)
MOTOR_SPEED = (1, 3)
DEFLECTION = (4, 6)
DEFLECTION_RATE = (5, 7)

RIGID_STATE_NAMES = ("theta1", "theta1_dot", "theta3", "theta3_dot")
RIGID_STATE_LABELS = ("link 1 angle", "link 1 speed", "link 2 angle", "link 2 speed")
CONTROL_NAMES = ("u1", "u2")
