"""Compare solved cases side by side: a pinned result against later ones (issue 13, point 4).

A comparison is a mapping of labels (the user's words) to solutions:

- :func:`check_label` validates a label: 1 to :data:`LABEL_MAX` characters, printable, not one
  already in use (a refused label raises :class:`~flexjoint.model.errors.ScenarioError` naming
  the field ``label`` and what is allowed);
- :func:`suggest_label` proposes a short label from the scenario (weighting, payload, stiffness,
  final time), made unique against the labels in use;
- :func:`summary` gives one solution's figures of merit under stable names (:data:`METRICS`),
  :func:`comparison` all of them side by side, one column per label;
- :func:`differences` lists the scenario keys (the dotted keys of ``--set``) in which two cases
  differ, with both values, so that a table of results says what was changed between them.

The app's single-solve page pins results and overlays them on later solves; the command line's
``compare`` solves several presets and prints :func:`comparison` (and writes it as CSV).
"""
from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable, Mapping
from typing import Any

from flexjoint.model.errors import ScenarioError
from flexjoint.model.scenario import FIELD_KEYS, Endpoint, Scenario, weighting_of

__all__ = ["LABEL_MAX", "LABEL_RULE", "TAKEN_RULE", "METRICS", "check_label", "suggest_label", "summary", "comparison",
           "comparison_rows", "differences", "compatible"]

#: Longest label of a compared case (characters): it becomes a chart legend entry.
LABEL_MAX = 40
LABEL_RULE = f"1 to {LABEL_MAX} printable characters"
TAKEN_RULE = "a label not used by another case or pin"

#: The figures of merit of one solution, by stable name: (what it is, unit).
METRICS: dict[str, tuple[str, str]] = {
    "converged": ("converged", ""),
    "payload": ("payload", "kg"),
    "tf": ("final time", "s"),
    "cost_total": ("cost: total", ""),
    "cost_effort": ("cost: effort", ""),
    "cost_state": ("cost: states", ""),
    "peak_deflection": ("peak deflection per joint", "deg"),
    "vibration_rms": ("RMS vibration", ""),
    "peak_torque": ("peak torque per joint", "N·m"),
    "nodes": ("mesh nodes", ""),
    "wall_time": ("solve time", "s"),
}


def check_label(label: Any, taken: Iterable[str] = ()) -> str:
    """``label`` stripped, if it is 1 to :data:`LABEL_MAX` printable characters and not in
    ``taken`` (compared without case); else a :class:`ScenarioError` on the field ``label``."""
    if not isinstance(label, str):
        raise ScenarioError("label", label, LABEL_RULE)
    text = " ".join(label.split())
    if not text or len(text) > LABEL_MAX or any(unicodedata.category(ch)[0] == "C" for ch in text):
        raise ScenarioError("label", label, LABEL_RULE)
    if text.casefold() in {t.casefold() for t in taken}:
        raise ScenarioError("label", text, TAKEN_RULE)
    return text


def _number(x: float) -> str:
    return f"{x:.4g}"


def suggest_label(scenario: Scenario, taken: Iterable[str] = ()) -> str:
    """A short label for ``scenario``: weighting, payload, stiffness and final time, e.g.
    ``"least effort, 2 kg, k 10000, 1 s"``; ``" (2)"``, ``" (3)"`` … added when already taken."""
    k = scenario.k
    stiffness = f"{k[0]:.6g}" if len(set(k)) == 1 else "/".join(f"{v:.6g}" for v in k)
    base = (f"{weighting_of(scenario)}, {_number(scenario.payload)} kg, k {stiffness}, "
            f"{_number(scenario.tf)} s")
    if len(base) > LABEL_MAX:
        base = base[:LABEL_MAX - 1] + "…"
    used = {t.casefold() for t in taken}
    label, i = base, 1
    while label.casefold() in used:
        i += 1
        tail = f" ({i})"
        label = base[:LABEL_MAX - len(tail)] + tail
    return label


def summary(sol: Any) -> dict[str, Any]:
    """Figures of merit of one solution (:data:`METRICS`); NaN where it has no trajectory."""
    sc = sol.scenario
    has = bool(getattr(sol, "t", ()).size)
    nan_joints = (math.nan,) * sc.n
    return {
        "converged": bool(sol.success),
        "payload": float(sc.payload),
        "tf": float(sc.tf),
        "cost_total": float(sol.cost["total"]) if has else math.nan,
        "cost_effort": float(sol.cost["effort"]) if has else math.nan,
        "cost_state": float(sol.cost["state"]) if has else math.nan,
        "peak_deflection": tuple(math.degrees(v) for v in sol.peak_deflection) if has else nan_joints,
        "vibration_rms": float(sol.vibration_rms) if has else math.nan,
        "peak_torque": tuple(float(v) for v in sol.peak_torque) if has else nan_joints,
        "nodes": int(sol.nodes),
        "wall_time": float(sol.wall_time),
    }


def comparison(cases: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """:func:`summary` of every case, by label (insertion order kept)."""
    return {label: summary(sol) for label, sol in cases.items()}


def comparison_rows(cases: Mapping[str, Any]) -> list[dict[str, Any]]:
    """:func:`comparison` as flat rows, one per case (a CSV's rows): ``label`` first, the
    per-joint figures as ``peak_deflection_1`` … ``peak_deflection_n`` (deg) and ``peak_torque_1`` …"""
    rows = []
    for label, figures in comparison(cases).items():
        row: dict[str, Any] = {"label": label}
        for name, value in figures.items():
            if isinstance(value, tuple):
                row.update({f"{name}_{i + 1}": v for i, v in enumerate(value)})
            else:
                row[name] = value
        rows.append(row)
    return rows


def _value_text(value: Any) -> str:
    if isinstance(value, Endpoint):
        if value.kind == "point":
            return f"tip at ({_value_text(value.point)}) m, elbow {value.elbow}"
        return f"joints ({', '.join(f'{v:.4g}°' for v in value.joints_deg)})"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return ", ".join(_value_text(v) for v in value)
    return str(value)


def differences(a: Scenario, b: Scenario) -> dict[str, tuple[str, str]]:
    """The dotted scenario keys in which ``a`` and ``b`` differ, with the value of each
    (``{"payload.mass": ("2", "5")}``); the ``meta`` texts are left out."""
    out = {}
    for attr, key in FIELD_KEYS.items():
        if key.startswith("meta."):
            continue
        va, vb = getattr(a, attr), getattr(b, attr)
        if va != vb:
            out[key] = (_value_text(va), _value_text(vb))
    return out


def compatible(a: Any, b: Any) -> bool:
    """Whether two solutions (or a solution and a scenario) can share the time charts: the same
    number of joints."""
    return getattr(a, "scenario", a).n == getattr(b, "scenario", b).n
