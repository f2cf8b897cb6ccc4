"""Torque bounds of the DC motors (paper eqs. 11, 22, 23, 36), written once.

The speed–torque line of a DC motor: at motor speed ω the torque available lies in the band
``[c − τs, c + τs]`` around the centre ``c = −(τs/ωs)·ω`` (eq. 36 — acting on the *motor* speeds
x2, x4, where the printed eq. 36 has the deflection rates x6, x8); with constant bounds the centre
is 0 (``±τs``).  Plain arithmetic, so the same lines serve sympy (the derivation), NumPy (the
robust search's bracket) and CasADi (the direct transcription).
"""
from __future__ import annotations

from typing import Any

__all__ = ["BOUND_KINDS", "band_centre", "torque_bounds"]

#: ``bounds.kind`` values: ±τs, or the speed–torque line of eq. 36.
BOUND_KINDS = ("constant", "speed")


def band_centre(kind: str, tau_s: Any, omega_s: Any, motor_speed: Any) -> Any:
    """Centre ``c`` of the admissible torque band: ``−(τs/ωs)·ω`` (eq. 36) or 0 (constant bounds).

    For constant bounds the result is ``0 · motor_speed``, so arrays keep their shape.
    """
    if kind == "speed":
        return -tau_s / omega_s * motor_speed
    if kind == "constant":
        return 0 * motor_speed
    raise ValueError(f"bounds.kind = {kind!r} is not allowed: must be one of {', '.join(BOUND_KINDS)}")


def torque_bounds(kind: str, tau_s: Any, omega_s: Any, motor_speed: Any) -> tuple[Any, Any]:
    """``(U⁻, U⁺) = (c − τs, c + τs)``: eq. 22 (constant) or eqs. 23/36 (speed–torque line)."""
    c = band_centre(kind, tau_s, omega_s, motor_speed)
    return c - tau_s, c + tau_s
