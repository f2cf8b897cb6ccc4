"""Scenario: every input of one simulated case, validated.

A :class:`Scenario` holds the arm parameters of the paper's Table 1, the payload, the
torque bounds (eq. 11 / 23 / 36), the cost weights (eq. 9 / 31), the boundary data
(eq. 10 / 25 / 37), the modified-law ramp (eq. 24), the solver settings and the settings
of the payload search (Fig. 3) and of the stiffness study.  Source: M. Salehi,
A. Nikoobin, "Optimal trajectory planning of flexible joint manipulator: maximum load
carrying capacity – minimum vibration".

Every field has a dotted TOML key (``arm.k``, ``motion.end.point``, ``solver.tol`` …);
the layout is the one of the preset files in ``presets/``.  Bad input raises
:class:`ScenarioError`, which names that key (with an index for one element of a list,
``arm.k[1]``), the value and the allowed range.

Units: lengths m, masses kg, inertias kg·m², stiffness N·m/rad, torques N·m, speeds
rad/s, times s.  Angles are radians inside the package; the boundary joint angles are
stored in degrees (``joints_deg``) because that is how the paper and the UI show them.

Missing keys in a TOML dictionary take the default of the dataclass field (Table 1, the
least-effort weights, speed-dependent bounds, the paper's solver settings); unknown keys
are an error.  A ``[motion.start]`` / ``[motion.end]`` table that is present must be
complete for its ``kind`` (``joints_deg`` for ``"joints"``, ``point`` for ``"point"``), and may
not give both.  Setting the whole ``motion.end.point`` (or ``…joints_deg``) with
:meth:`Scenario.with_values` / ``--set`` switches that endpoint to that form; one element of the
form it does not use (``motion.end.point[0]`` on a joints endpoint) is an error.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import tomli_w

from flexjoint.model.errors import ScenarioError, _num, _show
from flexjoint.model.kinematics import inverse_kinematics
from flexjoint.model.layout import MAX_JOINTS
from flexjoint.model.toml_limits import check_shape

__all__ = [
    "ScenarioError",
    "Endpoint",
    "Scenario",
    "FieldSpec",
    "FIELD_KEYS",
    "FIELD_SPECS",
    "validate_name",
    "resized",
    "parse_set_option",
    "parse_set_options",
]

NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")
_NAME_RULE = ("a preset name must be 1 to 64 characters from a-z, 0-9, '_' and '-', "
              "starting with a letter or digit")
_TITLE_MAX = 200
_DESCRIPTION_MAX = 5000
_ANGLE_LIMIT_DEG = 360.0
_POINT_LIMIT = 100.0
_SAME_POSE_RAD = 1e-9


# --------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class FieldSpec:
    """Allowed values of one numeric field.

    Attributes
    ----------
    what : str
        Name of the quantity in words (used in messages and as UI help).
    unit : str
        Unit ("" for dimensionless).
    lo, hi : float
        Range limits; ``lo_open`` / ``hi_open`` make them strict.
    size : int
        0 for a scalar, otherwise the required list length for the paper's two joints.
    per : str
        ``"joint"``: one value per joint (``size`` is n); ``"joint2"``: two per joint (the state
        weights, ``size`` is 2n); ``""``: a fixed size.
    integer : bool
        Whole numbers only.
    labels : str
        Meaning of the list elements, e.g. ``"(joint 1, joint 2)"``.
    """

    what: str
    unit: str
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    size: int = 0
    integer: bool = False
    labels: str = ""
    per: str = ""

    def sized(self, n: int) -> FieldSpec:
        """This spec for an arm of ``n`` joints (the list length and its labels)."""
        if not self.per or n == 2:
            return self
        if self.per == "joint":
            size, labels = n, _joint_labels(n)
        else:
            first = self.labels[1:].split(",")[0].strip()  # e.g. "w1" of "(w1, w3, w5, w7)"
            odd = first[1:].isdigit() and int(first[1:]) % 2 == 1
            size = 2 * n
            labels = "(" + ", ".join(f"w{2 * i + (1 if odd else 2)}" for i in range(size)) + ")"
        return dataclasses.replace(self, size=size, labels=labels)

    def range_text(self, hi: float | None = None, hi_name: str = "") -> str:
        """Range in words, e.g. ``"> 0 and ≤ 1e+09 N·m/rad"``."""
        hi = self.hi if hi is None else hi
        lo_op = ">" if self.lo_open else "≥"
        hi_op = "<" if self.hi_open else "≤"
        hi_txt = f"{hi_name} = {_num(hi)}" if hi_name else _num(hi)
        text = f"{lo_op} {_num(self.lo)} and {hi_op} {hi_txt}"
        return f"{text} {self.unit}" if self.unit else text

    def contains(self, x: float, hi: float | None = None) -> bool:
        hi = self.hi if hi is None else hi
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < hi if self.hi_open else x <= hi
        return above and below


def _joint_labels(n: int) -> str:
    return "(" + ", ".join(f"joint {i}" for i in range(1, n + 1)) + ")"


_PAIR = _joint_labels(2)
_J = dict(size=2, labels=_PAIR, per="joint")
#: Dotted TOML key and allowed range of every numeric Scenario field (list sizes for n = 2;
#: :meth:`FieldSpec.sized` gives them for n joints).  The ranges are physical, not only positive: a
#: link of 1 cm to 10 m and 10 g to 1 t, a motor inertia from 1e-4 kg·m², a joint from 1 N·m/rad
#: (softer, the integration diverges: k = 1e-300 was accepted and ended in NaN), a stall torque and a
#: no-load speed from 0.01, a torque weight from 1e-8, a motion of 10 ms to 100 s.
FIELD_SPECS: dict[str, FieldSpec] = {
    "arm.n": FieldSpec("number of joints", "", 1, MAX_JOINTS, integer=True),
    "arm.L": FieldSpec("link length", "m", 0.01, 10, **_J),
    "arm.m": FieldSpec("link mass", "kg", 0.01, 1000, **_J),
    "arm.I": FieldSpec("link inertia about the centre of mass", "kg·m²", 0, 1000, **_J),
    "arm.Lc": FieldSpec("centre-of-mass distance from the joint", "m", 0, 10, **_J),
    "arm.J": FieldSpec("motor inertia", "kg·m²", 1e-4, 1000, **_J),
    "arm.k": FieldSpec("stiffness", "N·m/rad", 1, 1e9, **_J),
    "payload.mass": FieldSpec("payload", "kg", 0, 1000),
    "environment.g": FieldSpec("gravity", "m/s²", 0, 20),
    "bounds.tau_s": FieldSpec("stall torque", "N·m", 0.01, 1e6, **_J),
    "bounds.omega_s": FieldSpec("no-load motor speed", "rad/s", 0.01, 1e4, **_J),
    "weights.W1": FieldSpec("state weights W1 on the odd states (x1, x3, x5, x7 for two joints)", "", 0, 1e8,
                            size=4, labels="(w1, w3, w5, w7)", per="joint2"),
    "weights.W2": FieldSpec("state weights W2 on the even states (x2, x4, x6, x8 for two joints)", "", 0, 1e8,
                            size=4, labels="(w2, w4, w6, w8)", per="joint2"),
    "weights.R": FieldSpec("control weights R", "", 1e-8, 1e8, size=2,
                           labels="(r1, r2)", per="joint"),
    "weights.Wp": FieldSpec("end-position error weight Wp", "", 0, 1e8),
    "weights.Wv": FieldSpec("end-velocity error weight Wv", "", 0, 1e8),
    "motion.tf": FieldSpec("final time", "s", 0.01, 100),
    "motion.ramp": FieldSpec("ramp length", "s", 0, 50, hi_open=True),
    "motion.ramp_passes": FieldSpec("most re-solves of eq. 24 (1 = as printed)", "", 1, 100, integer=True),
    "solver.tol": FieldSpec("collocation tolerance", "", 1e-8, 1e-1),
    "solver.bc_tol": FieldSpec("boundary-condition tolerance", "", 1e-12, 1e-2),
    "solver.max_nodes": FieldSpec("maximum number of mesh nodes", "", 10, 1_000_000,
                                  integer=True),
    "solver.nodes": FieldSpec("initial number of mesh nodes", "", 3, 100_000, integer=True),
    "search.start": FieldSpec("search start payload", "kg", 0, 1000),
    "search.step": FieldSpec("search initial step", "kg", 1e-3, 1000),
    "search.accuracy": FieldSpec("search accuracy e", "kg", 1e-4, 100),
    "study.k_min": FieldSpec("smallest stiffness of the study", "N·m/rad", 1, 1e9),
    "study.k_max": FieldSpec("largest stiffness of the study", "N·m/rad", 1, 1e9),
    "study.n": FieldSpec("number of stiffness values", "", 2, 64, integer=True),
    "study.payload": FieldSpec("payload of the stiffness study", "kg", 0, 1000),
}
_ANGLE_SPEC = FieldSpec("joint angle", "degrees", -_ANGLE_LIMIT_DEG, _ANGLE_LIMIT_DEG,
                        size=2, labels="(θ1, θ3)", per="joint")
_POINT_SPEC = FieldSpec("tip point", "m", -_POINT_LIMIT, _POINT_LIMIT, size=2,
                        labels="(x, y)")

#: Dotted TOML key of every Scenario field (dataclass attribute -> key).
FIELD_KEYS: dict[str, str] = {
    "name": "meta.name", "title": "meta.title", "description": "meta.description",
    "n": "arm.n", "L": "arm.L", "m": "arm.m", "I": "arm.I", "Lc": "arm.Lc", "J": "arm.J", "k": "arm.k",
    "payload": "payload.mass", "g": "environment.g",
    "bounds": "bounds.kind", "tau_s": "bounds.tau_s", "omega_s": "bounds.omega_s",
    "W1": "weights.W1", "W2": "weights.W2", "R": "weights.R",
    "Wp": "weights.Wp", "Wv": "weights.Wv",
    "tf": "motion.tf", "ramp": "motion.ramp", "ramp_passes": "motion.ramp_passes",
    "start": "motion.start", "end": "motion.end",
    "tol": "solver.tol", "bc_tol": "solver.bc_tol",
    "max_nodes": "solver.max_nodes", "nodes": "solver.nodes",
    "search_start": "search.start", "search_step": "search.step",
    "search_accuracy": "search.accuracy",
    "study_k_min": "study.k_min", "study_k_max": "study.k_max",
    "study_n": "study.n", "study_payload": "study.payload",
}
_ENDPOINT_KEYS = ("kind", "joints_deg", "point", "elbow")
_CHOICES = {
    "bounds.kind": ("constant", "speed"),
}


# ---------------------------------------------------------------------- checkers
def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _number(key: str, value: Any, spec: FieldSpec, hi: float | None = None,
            hi_name: str = "") -> float | int:
    """Check one number against ``spec``; return it as float (or int)."""
    kind = "a whole number" if spec.integer else "a finite number"
    allowed = f"{spec.what} must be {kind} {spec.range_text(hi, hi_name)}"
    if not _is_number(value):
        raise ScenarioError(key, value, allowed)
    if spec.integer:
        if isinstance(value, numbers.Integral):
            x = int(value)
        else:
            f = float(value)
            if not (math.isfinite(f) and f.is_integer()):
                raise ScenarioError(key, value, allowed)
            x = int(f)
    else:
        try:
            x = float(value)
        except (OverflowError, ValueError, TypeError):
            raise ScenarioError(key, value, allowed) from None
        if not math.isfinite(x):
            raise ScenarioError(key, value, allowed)
    if not spec.contains(x, hi):
        raise ScenarioError(key, value, allowed)
    return x


def _vector(key: str, value: Any, spec: FieldSpec) -> tuple[float, ...]:
    """Check a list of ``spec.size`` numbers; return a tuple of floats."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != spec.size:
        raise ScenarioError(
            key, value,
            f"{spec.what} needs a list of {spec.size} numbers {spec.labels}, "
            f"each {spec.range_text()}")
    return tuple(float(_number(f"{key}[{i}]", v, spec)) for i, v in enumerate(value))


def _checked(key: str, value: Any, n: int = 2) -> Any:
    spec = FIELD_SPECS[key].sized(n)
    return _vector(key, value, spec) if spec.size else _number(key, value, spec)


def _choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        options = " or ".join(f'"{c}"' for c in choices)
        raise ScenarioError(key, value, f"must be {options}")
    return value


def _text(key: str, value: Any, max_len: int, multiline: bool) -> str:
    allowed = (f"must be text of at most {max_len} characters without control "
               f"characters{' (newlines and tabs are fine)' if multiline else ''}")
    if not isinstance(value, str) or len(value) > max_len:
        raise ScenarioError(key, value, allowed)
    ok = "\n\t" if multiline else ""
    if any((ord(c) < 32 or 0x7F <= ord(c) < 0xA0) and c not in ok for c in value):
        raise ScenarioError(key, value, allowed)
    return value


def validate_name(name: Any, field: str = "meta.name") -> str:
    """Return ``name`` if it is a valid preset name, else raise :class:`ScenarioError`.

    A name is 1..64 characters from ``[a-z0-9_-]`` starting with a letter or digit, so it
    can never contain ``..``, a slash, a control character or HTML.
    """
    if not isinstance(name, str) or NAME_PATTERN.fullmatch(name) is None:
        raise ScenarioError(field, name, _NAME_RULE)
    return name


# ---------------------------------------------------------------------- endpoint
def _endpoint_values(prefix: str, kind: Any, joints_deg: Any, point: Any,
                     elbow: Any) -> tuple[str, Any, Any, str]:
    """Validate and normalise the fields of an :class:`Endpoint` (keys under ``prefix``)."""
    kind = _choice(f"{prefix}.kind", kind, ("joints", "point"))
    elbow = _choice(f"{prefix}.elbow", elbow, ("down", "up"))
    if kind == "joints":
        if joints_deg is None:
            raise ScenarioError(f"{prefix}.joints_deg", None,
                                'is missing: needed when kind = "joints"',
                                message=f'{prefix}.joints_deg is missing: needed when '
                                        f'kind = "joints" (θ1, θ3 in degrees)')
        size = len(joints_deg) if isinstance(joints_deg, (list, tuple)) and \
            1 <= len(joints_deg) <= MAX_JOINTS else 2
        return kind, _vector(f"{prefix}.joints_deg", joints_deg, _ANGLE_SPEC.sized(size)), None, elbow
    if point is None:
        raise ScenarioError(f"{prefix}.point", None, 'is missing: needed when kind = "point"',
                            message=f'{prefix}.point is missing: needed when '
                                    f'kind = "point" (x, y in m)')
    return kind, None, _vector(f"{prefix}.point", point, _POINT_SPEC), elbow


@dataclass(frozen=True)
class Endpoint:
    """Start or end pose of the point-to-point motion (eq. 10 / 25 / 37).

    The arm is at rest there with motor angle = link angle (all deflections and rates
    zero), so the pose is fixed by the two link angles.

    Attributes
    ----------
    kind : {"joints", "point"}
        How the pose is given.
    joints_deg : tuple of 2 floats or None
        Link angles (θ1, θ3) in degrees, θ3 relative to link 1 (``kind="joints"``).
    point : tuple of 2 floats or None
        Tip position (x, y) in m (``kind="point"``); solved by inverse kinematics.
    elbow : {"down", "up"}
        Inverse-kinematics branch: ``"down"`` gives θ3 ≤ 0 as in the paper's case
        (x3 from −120° to −60°), ``"up"`` gives θ3 ≥ 0.

    The field that ``kind`` does not use is set to None.
    """

    kind: str = "joints"
    joints_deg: tuple[float, float] | None = (60.0, -120.0)
    point: tuple[float, float] | None = None
    elbow: str = "down"

    def __post_init__(self) -> None:
        values = _endpoint_values("endpoint", self.kind, self.joints_deg, self.point,
                                  self.elbow)
        for name, value in zip(("kind", "joints_deg", "point", "elbow"), values):
            object.__setattr__(self, name, value)

    def joints(self, L: tuple[float, float], field: str = "endpoint.point"
               ) -> tuple[float, float]:
        """Link angles (θ1, θ3) in radians; inverse kinematics for a point.

        Parameters
        ----------
        L : (L1, L2)
            Link lengths, m.
        field : str
            Key named in the error if the point is unreachable.
        """
        if self.kind == "joints":
            return tuple(math.radians(a) for a in self.joints_deg)
        theta1, theta3 = inverse_kinematics(self.point, L, self.elbow, field=field)
        return float(theta1), float(theta3)

    def to_toml_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind}
        if self.kind == "joints":
            d["joints_deg"] = list(self.joints_deg)
        else:
            d["point"] = list(self.point)
        d["elbow"] = self.elbow
        return d

    @classmethod
    def from_toml_dict(cls, table: Any, prefix: str = "endpoint") -> Endpoint:
        """Build from a TOML table; errors name keys under ``prefix``.

        ``kind`` may be omitted: it is ``"point"`` when only ``point`` is given, else
        ``"joints"``.  ``elbow`` defaults to ``"down"``.
        """
        if not isinstance(table, Mapping):
            raise ScenarioError(prefix, table, f"must be a table with keys "
                                               f"{', '.join(_ENDPOINT_KEYS)}")
        _reject_unknown(prefix, table, _ENDPOINT_KEYS)
        kind = _choice(f"{prefix}.kind", _endpoint_kind(table), ("joints", "point"))
        if "joints_deg" in table and "point" in table:
            # one pose, two answers: never pick one silently
            unused = "point" if kind == "joints" else "joints_deg"
            raise ScenarioError(
                f"{prefix}.{unused}", table[unused], _BOTH_FORMS,
                message=f'{prefix}.{unused} is not used when kind = "{kind}": {_BOTH_FORMS}')
        values = _endpoint_values(prefix, kind, table.get("joints_deg"),
                                  table.get("point"), table.get("elbow", "down"))
        return cls(*values)


#: Endpoint key that holds the pose, by ``kind``.
_POSE_KEY = {"joints": "joints_deg", "point": "point"}
_BOTH_FORMS = ('give either joints_deg = [θ1, θ3] in degrees (kind = "joints") or point = [x, y] in m '
               '(kind = "point"), not both')


def _endpoint_kind(table: Mapping) -> Any:
    """``kind`` of an endpoint table; when omitted, "point" if only ``point`` is given, else "joints"."""
    kind = table.get("kind")
    if kind is None:
        kind = "point" if "point" in table and "joints_deg" not in table else "joints"
    return kind


def _set_endpoint_key(table: dict[str, Any], prefix: str, leaf: str, index: str | None, key: str,
                      value: Any) -> None:
    """Set one key of an endpoint table, keeping its pose form consistent.

    Setting the whole ``point`` (or ``joints_deg``) switches the endpoint to that form (``kind``
    follows and the other form's key is dropped); setting ``kind`` drops the key of the form it
    leaves (its own key must then be given too, else validation says it is missing).  One element
    of the form the endpoint does not use (``motion.end.point[0]`` on a joints endpoint) is an
    error naming the whole key to set instead.
    """
    kind = _endpoint_kind(table)
    kind = kind if isinstance(kind, str) else ""
    if leaf in ("point", "joints_deg"):
        form = "point" if leaf == "point" else "joints"
        if index is not None and form != kind:
            what = "a tip point (x, y) in m" if form == "point" else "joint angles (θ1, θ3) in degrees"
            raise ScenarioError(
                key, value, f"set the whole {prefix}.{leaf}",
                message=f'{key} cannot be set: {prefix} is given with kind = "{kind}", not as {what}; '
                        f'set the whole {prefix}.{leaf} = [{"x, y" if form == "point" else "θ1, θ3"}] to '
                        f"switch it to that form, or set {prefix}.{_POSE_KEY.get(kind, 'joints_deg')}")
        if index is None:
            table[leaf] = value
            leaf, value = "kind", form  # the kind follows the form (and drops the other's key)
    if index is not None:
        _set_element(table, leaf, int(index), key, f"{prefix}.{leaf}", value)
        return
    table[leaf] = value
    if leaf == "kind" and isinstance(value, str) and value in _POSE_KEY:
        table.pop(_POSE_KEY["joints" if value == "point" else "point"], None)


def _set_element(node: dict[str, Any], leaf: str, i: int, key: str, name: str, value: Any) -> None:
    """``node[leaf][i] = value`` for an existing list element, else a ScenarioError naming ``key``."""
    current = node.get(leaf)
    if not isinstance(current, list) or i >= len(current):
        size = len(current) if isinstance(current, list) else 0
        raise ScenarioError(key, value, f"{name} has no element [{i}]"
                                        f"{f' (it has {size})' if size else ''}")
    current[i] = value


def _reject_unknown(prefix: str, table: Mapping, known: tuple[str, ...]) -> None:
    for key in table:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise ScenarioError(where, table[key],
                                f"unknown key; known keys{' in [' + prefix + ']' if prefix else ''}"
                                f" are {', '.join(known)}",
                                message=f"{_show_key(where)} is not a known key; known keys"
                                        f"{' in [' + prefix + ']' if prefix else ''} are "
                                        f"{', '.join(known)}")


def _show_key(key: Any) -> str:
    return key if isinstance(key, str) and len(key) <= 80 else _show(key)


_DEFAULT_START = Endpoint("joints", (60.0, -120.0))
_DEFAULT_END = Endpoint("joints", (120.0, -60.0))


# ---------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    """All inputs of one case: Table 1 arm, payload, bounds, weights, motion, solver.

    Defaults are the paper's Table 1 with ``Lc = L/2``, payload 2 kg, horizontal plane,
    speed-dependent torque bounds (eq. 36), least-effort weights (``W1 = W2 = 0``,
    ``R = diag(0.00961)``), ``tf = 1 s`` from (60°, −120°) to (120°, −60°) (eq. 37),
    no ramp, and the paper's tolerance ε = 1e-3.  Every tuple is per joint
    (joint 1, joint 2) unless said otherwise.  Construction validates every field
    (see :data:`FIELD_SPECS`) and raises :class:`ScenarioError` naming the TOML key.

    Attributes
    ----------
    name, title, description : str
        ``[meta]``: preset id (file stem, ``[a-z0-9_-]``, 1..64 chars), title, text.
    L, m, I, Lc, J, k : tuple of 2 floats
        ``[arm]`` (Table 1, eqs. 27–28): link length m, link mass kg, inertia about the
        centre of mass kg·m², centre-of-mass distance m (≤ L), motor inertia kg·m²,
        joint stiffness N·m/rad (Table 1 prints N/m).
    payload : float
        ``payload.mass``: tip point mass mp, kg.
    g : float
        ``environment.g``: gravity along −y, m/s² (0 = horizontal plane, the paper's case).
    bounds : {"constant", "speed"}
        ``bounds.kind``: ±tau_s, or the speed–torque line of eq. 36 on the motor speeds
        x2, x4: ``U± = ±τs − (τs/ωs)·ω``.
    tau_s, omega_s : tuple of 2 floats
        Stall torque N·m and no-load speed rad/s (Table 1).
    W1, W2 : tuple of 4 floats
        State weights (eq. 9 / 31): W1 = diag(w1, w3, w5, w7) on (x1, x3, x5, x7),
        W2 = diag(w2, w4, w6, w8) on (x2, x4, x6, x8).
    R : tuple of 2 floats
        Control weights (r1, r2), > 0.
    Wp, Wv : float
        Weights of the end-state error in positions and velocities (eq. 7).
    tf : float
        Final time, s.
    start, end : Endpoint
        ``[motion.start]``, ``[motion.end]``: boundary poses at rest (eq. 37).
    ramp : float
        Ramp length t1 = tf − t2 of the modified control law (eq. 24), s; 0 = off;
        must be < tf/2.
    ramp_passes : int
        Most re-solves of eq. 24.  The default re-solves until the torque is continuous at t1 and
        t2 (the fixed point; case 4-1 needs 4 and 9); 1 is the paper's single re-solve, as printed.
    tol, bc_tol : float
        ``solve_bvp`` collocation tolerance (paper ε = 1e-3) and boundary tolerance.
    max_nodes, nodes : int
        Mesh cap and initial mesh size.
    search_start, search_step, search_accuracy : float
        Payload search of Fig. 3: start payload, initial step, accuracy e (kg).
    study_k_min, study_k_max : float
        Stiffness range of the stiffness study, N·m/rad.
    study_n : int
        Number of stiffness values.
    study_payload : float
        Payload of the stiffness study, kg.
    """

    name: str = "custom"
    title: str = "Custom scenario"
    description: str = ""
    n: int = 2
    L: tuple[float, float] = (1.0, 1.0)
    m: tuple[float, float] = (2.0, 2.0)
    I: tuple[float, float] = (0.166, 0.166)
    Lc: tuple[float, float] = (0.5, 0.5)
    J: tuple[float, float] = (2.0, 2.0)
    k: tuple[float, float] = (10000.0, 10000.0)
    payload: float = 2.0
    g: float = 0.0
    bounds: str = "speed"
    tau_s: tuple[float, float] = (104.0, 104.0)
    omega_s: tuple[float, float] = (5.6, 5.6)
    W1: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    W2: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    R: tuple[float, float] = (0.00961, 0.00961)
    Wp: float = 1.0
    Wv: float = 1.0
    tf: float = 1.0
    start: Endpoint = _DEFAULT_START
    end: Endpoint = _DEFAULT_END
    ramp: float = 0.0
    ramp_passes: int = 20
    tol: float = 1e-3
    bc_tol: float = 1e-6
    max_nodes: int = 20000
    nodes: int = 101
    search_start: float = 0.0
    search_step: float = 1.0
    search_accuracy: float = 0.01
    study_k_min: float = 500.0
    study_k_max: float = 1e5
    study_n: int = 8
    study_payload: float = 2.0

    def __post_init__(self) -> None:
        for attr, value in self._normalised().items():
            object.__setattr__(self, attr, value)

    # -- validation
    def _normalised(self) -> dict[str, Any]:
        """Check every field in TOML order; return the normalised values."""
        out: dict[str, Any] = {}
        n = _number("arm.n", self.n, FIELD_SPECS["arm.n"])  # the list sizes below follow it
        for attr, key in FIELD_KEYS.items():
            value = getattr(self, attr)
            if attr == "n":
                out[attr] = n
            elif attr == "name":
                out[attr] = validate_name(value)
            elif attr == "title":
                out[attr] = _text(key, value, _TITLE_MAX, multiline=False)
            elif attr == "description":
                out[attr] = _text(key, value, _DESCRIPTION_MAX, multiline=True)
            elif attr in ("start", "end"):
                if isinstance(value, Mapping):
                    value = Endpoint.from_toml_dict(value, key)
                if not isinstance(value, Endpoint):
                    raise ScenarioError(key, value, "must be an Endpoint")
                out[attr] = value
            elif key in _CHOICES:
                out[attr] = _choice(key, value, _CHOICES[key])
            else:
                out[attr] = _checked(key, value, n)
        for i in range(n):
            _number(f"arm.Lc[{i}]", out["Lc"][i], FIELD_SPECS["arm.Lc"],
                    hi=out["L"][i], hi_name=f"L{i + 1}")
        for which in ("start", "end"):
            _check_pose(f"motion.{which}", out[which], n)
        _number("motion.ramp", out["ramp"], FIELD_SPECS["motion.ramp"],
                hi=out["tf"] / 2, hi_name="tf/2")
        _number("solver.nodes", out["nodes"], FIELD_SPECS["solver.nodes"],
                hi=out["max_nodes"], hi_name="solver.max_nodes")
        if out["study_k_min"] >= out["study_k_max"]:
            raise ScenarioError("study.k_min", out["study_k_min"],
                                f"{FIELD_SPECS['study.k_min'].what} must be < study.k_max"
                                f" = {_num(out['study_k_max'])} N·m/rad")
        start = out["start"].joints(out["L"], "motion.start.point")
        end = out["end"].joints(out["L"], "motion.end.point")
        if max(abs(a - b) for a, b in zip(start, end)) < _SAME_POSE_RAD:
            deg = ", ".join(f"{_num(round(math.degrees(a), 6))}°" for a in end)
            raise ScenarioError(
                "motion.end", out["end"].to_toml_dict(),
                f"the end pose must differ from the start pose (both have joint angles {deg})")
        return out

    def validate(self) -> Scenario:
        """Check every field again (construction already does); return ``self``."""
        self._normalised()
        return self

    # -- derived quantities
    @property
    def state_weights(self) -> tuple[float, ...]:
        """(w1, …, w4n) in state order x1..x4n, interleaving W1 and W2 (eq. 9 / 31)."""
        return tuple(w for pair in zip(self.W1, self.W2) for w in pair)

    def start_joints(self) -> tuple[float, ...]:
        """Start joint angles (θ1, θ3, … — each relative to the link before) in radians (eq. 37; IK
        for a point of a two-joint arm)."""
        return self.start.joints(self.L, "motion.start.point")

    def end_joints(self) -> tuple[float, ...]:
        """End joint angles in radians (eq. 37; IK for a point of a two-joint arm)."""
        return self.end.joints(self.L, "motion.end.point")

    # -- copies
    def replace(self, **fields: Any) -> Scenario:
        """New validated Scenario with some dataclass fields replaced."""
        unknown = [f for f in fields if f not in FIELD_KEYS]
        if unknown:
            raise ScenarioError(str(unknown[0]), fields[unknown[0]],
                                f"unknown field; fields are {', '.join(FIELD_KEYS)}")
        return dataclasses.replace(self, **fields)

    def with_values(self, values: Mapping[str, Any]) -> Scenario:
        """New validated Scenario with some dotted TOML keys set.

        Parameters
        ----------
        values : mapping
            Dotted key -> value, e.g. ``{"payload.mass": 3, "arm.k": [5000, 5000]}``.
            A key may index one list element (``"arm.k[1]"``) or name a whole table
            (``"motion.end"`` -> ``{"kind": "point", "point": [0, 1.73]}``).

        Raises
        ------
        ScenarioError
            For an unknown key or an invalid value; nothing else.
        """
        if not isinstance(values, Mapping):
            raise ScenarioError("values", values, "must be a mapping of dotted keys to values")
        try:
            n = _number("arm.n", values["arm.n"], FIELD_SPECS["arm.n"]) if "arm.n" in values else self.n
        except ScenarioError:
            n = self.n  # refused below, naming arm.n
        # a new number of joints: the lists not given are resized first, as the editor does (else
        # the first list of the old length, arm.L, would be refused though it was not given)
        d = _resized_toml(self, n) if n != self.n else self.to_toml_dict()
        for key, value in values.items():
            _set_dotted(d, key, value)
        return Scenario.from_toml_dict(d)

    # -- TOML
    @functools.cached_property
    def canonical_toml(self) -> str:
        """The one canonical text of what this scenario computes: its TOML without the ``[meta]``
        texts (name, title, description), which change no result.

        Two scenarios that compute the same thing have the same text, so it serves as the key of
        every cache and job (computed once per scenario object).
        """
        d = self.to_toml_dict()
        del d["meta"]
        return tomli_w.dumps(d)

    def to_toml_dict(self) -> dict[str, Any]:
        """Nested dict in the preset layout (lists, not tuples; fresh on every call)."""
        d: dict[str, Any] = {}
        for attr, key in FIELD_KEYS.items():
            value = getattr(self, attr)
            if isinstance(value, Endpoint):
                value = value.to_toml_dict()
            elif isinstance(value, tuple):
                value = list(value)
            table, leaf = key.split(".")
            d.setdefault(table, {})[leaf] = value
        return d

    @classmethod
    def from_toml_dict(cls, d: Any) -> Scenario:
        """Build from a nested dict in the preset layout; missing keys take defaults.

        Raises
        ------
        ScenarioError
            Unknown keys or tables, a table that is not a table, or any invalid value.
        """
        if not isinstance(d, Mapping):
            raise ScenarioError("file", d, "must be a table of tables ([meta], [arm], …)")
        _reject_unknown("", d, _TABLES)
        kwargs: dict[str, Any] = {}
        for table_name in _TABLES:
            table = d.get(table_name, {})
            if not isinstance(table, Mapping):
                raise ScenarioError(table_name, table, f"must be a table [{table_name}]")
            _reject_unknown(table_name, table, _TABLE_KEYS[table_name])
            for leaf, value in table.items():
                attr = _ATTR_OF_KEY[f"{table_name}.{leaf}"]
                if attr in ("start", "end"):
                    value = Endpoint.from_toml_dict(value, f"{table_name}.{leaf}")
                kwargs[attr] = value
        n = kwargs.get("n", 2)
        if isinstance(n, int) and not isinstance(n, bool) and n != 2 and 1 <= n <= MAX_JOINTS:
            # per-joint lists a file leaves out take Table 1's value on every joint, the state weights 0
            for attr, key in FIELD_KEYS.items():
                spec = FIELD_SPECS.get(key)
                if attr not in kwargs and spec is not None and spec.per:
                    default = _DEFAULTS[attr]
                    kwargs[attr] = (default[0],) * spec.sized(n).size
            for which in ("start", "end"):
                if which not in kwargs:
                    raise ScenarioError(f"motion.{which}", None, "is missing",
                                        message=f"motion.{which} is missing: an arm of arm.n = {n} joints needs "
                                                f"[motion.{which}] with joints_deg = a list of {n} angles in degrees")
        return cls(**kwargs)


_ATTR_OF_KEY = {key: attr for attr, key in FIELD_KEYS.items()}


def _resized_toml(sc: Scenario, n: int) -> dict[str, Any]:
    """The TOML dict of ``sc`` as an arm of ``n`` joints (not validated: see :func:`resized`)."""
    def fit(values: Any) -> list[float]:
        values = list(values)
        return values[:n] + [values[-1]] * (n - len(values))

    def halves(values: Any) -> list[float]:
        half = len(values) // 2
        return fit(values[:half]) + fit(values[half:])

    d = sc.to_toml_dict()
    d["arm"]["n"] = n
    for key, spec in FIELD_SPECS.items():
        if spec.per:
            table, leaf = key.split(".")
            value = getattr(sc, _ATTR_OF_KEY[key])
            d[table][leaf] = fit(value) if spec.per == "joint" else halves(value)
    for which in ("start", "end"):
        ep = getattr(sc, which)
        deg = (list(ep.joints_deg) if ep.kind == "joints" else
               [math.degrees(a) for a in getattr(sc, f"{which}_joints")()])
        d["motion"][which] = {"kind": "joints", "joints_deg": fit(deg), "elbow": ep.elbow}
    return d


def resized(sc: Scenario, n: int) -> Scenario:
    """``sc`` as an arm of ``n`` joints: every per-joint list (L, m, I, Lc, J, k, τs, ωs, R, the start
    and end joint angles) is cut to ``n`` entries or extended by repeating its last joint's value;
    W1 and W2 (the angle half and the rate half, see :mod:`flexjoint.model.layout`) likewise, half by
    half.  A tip point becomes its joint angles.  :meth:`Scenario.with_values` does the same to the
    lists it is not given when it is given a new ``arm.n``.  Raises ScenarioError if the result is
    refused (e.g. start and end poses that become equal)."""
    _number("arm.n", n, FIELD_SPECS["arm.n"])
    return Scenario.from_toml_dict(_resized_toml(sc, int(n)))


_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scenario)}


def _check_pose(prefix: str, endpoint: Endpoint, n: int) -> None:
    """An endpoint fits an arm of ``n`` joints: n joint angles, or a tip point for two joints only."""
    if endpoint.kind == "point":
        if n != 2:
            raise ScenarioError(
                f"{prefix}.point", list(endpoint.point), "needs two joints",
                message=f"{prefix}.point = {_show(list(endpoint.point))} is not allowed for arm.n = {n}: a tip point "
                        f"is solved by inverse kinematics for two joints only (arm.n = 2); give {prefix}.joints_deg "
                        f"= a list of {n} joint angles in degrees instead")
    elif len(endpoint.joints_deg) != n:
        raise ScenarioError(
            f"{prefix}.joints_deg", list(endpoint.joints_deg), f"needs {n} joint angles",
            message=f"{prefix}.joints_deg = {_show(list(endpoint.joints_deg))} is not allowed: an arm of arm.n = {n} "
                    f"joints needs a list of {n} joint angles in degrees (each relative to the link before)")
_TABLES: tuple[str, ...] = tuple(dict.fromkeys(k.split(".")[0] for k in FIELD_KEYS.values()))
_TABLE_KEYS: dict[str, tuple[str, ...]] = {
    t: tuple(k.split(".")[1] for k in FIELD_KEYS.values() if k.split(".")[0] == t)
    for t in _TABLES
}
_KEY_PATTERN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)"
                          r"(?:\[(\d{1,3})\])?")


def _set_dotted(d: dict[str, Any], key: Any, value: Any) -> None:
    """Set ``d[a][b]…`` for dotted ``key`` (optionally ``…[i]``) in the preset layout."""
    m = _KEY_PATTERN.fullmatch(key) if isinstance(key, str) else None
    if m is None:
        raise ScenarioError(_show_key(key), value,
                            "a key must be dotted names like arm.k or arm.k[1]",
                            message=f"{_show_key(key)} is not a valid key: use dotted names "
                                    f"like payload.mass, arm.k or arm.k[1]")
    parts = m.group(1).split(".")
    index = m.group(2)
    node: Any = d
    known: tuple[str, ...] = _TABLES
    for depth, part in enumerate(parts):
        prefix = ".".join(parts[:depth])
        if part not in known:
            where = f"{prefix}.{part}" if prefix else part
            raise ScenarioError(key, value, "unknown key",
                                message=f"{where} is not a known key; known keys"
                                        f"{' in [' + prefix + ']' if prefix else ''} are "
                                        f"{', '.join(known)}")
        if depth == len(parts) - 1:
            break
        path = ".".join(parts[:depth + 1])
        child = node.get(part)
        if child is None:
            child = {}
        elif not isinstance(child, Mapping):
            raise ScenarioError(key, value, f"{path} is a value, not a table")
        node[part] = node = dict(child)
        known = _ENDPOINT_KEYS if path in ("motion.start", "motion.end") else \
            _TABLE_KEYS.get(path, ())
        if not known:
            raise ScenarioError(key, value, f"{path} is a value, not a table")
    leaf = parts[-1]
    value = _copy_tree(value)
    endpoint = ".".join(parts[:-1])
    if endpoint in ("motion.start", "motion.end"):
        _set_endpoint_key(node, endpoint, leaf, index, key, value)
    elif index is None:
        node[leaf] = value
    else:
        _set_element(node, leaf, int(index), key, m.group(1), value)


def _copy_tree(value: Any) -> Any:
    """Copy nested mappings and lists so that setting keys never mutates user data."""
    if isinstance(value, Mapping):
        return {k: _copy_tree(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_copy_tree(v) for v in value]
    return value


# ---------------------------------------------------------------------- CLI --set
def parse_set_option(text: str) -> tuple[str, Any]:
    """Parse one ``--set key=value`` option without evaluating anything.

    The value is read as a TOML value (``3``, ``1e4``, ``"text"``, ``[5000, 5000]``,
    ``{kind = "point", point = [0, 1.73]}``) with :mod:`tomllib`; failing that, a
    comma-separated list of such values (``5000,5000``); failing that, plain text
    (``bounds.kind=constant``).

    Returns
    -------
    (key, value)
        Dotted key and parsed value, for :meth:`Scenario.with_values`.
    """
    allowed = "must look like key=value, e.g. arm.k=5000,5000 or payload.mass=3"
    if not isinstance(text, str) or "=" not in text:
        raise ScenarioError("--set", text, allowed)
    if any(ord(c) < 32 or ord(c) == 0x7F for c in text):
        raise ScenarioError("--set", text, "must be one line without control characters")
    key, raw = (s.strip() for s in text.split("=", 1))
    if _KEY_PATTERN.fullmatch(key) is None:
        raise ScenarioError("--set", text, allowed)
    if raw == "":
        raise ScenarioError(key, raw, "a value is needed after '='")
    # the bounds of a preset file's text (a 5000-digit integer, brackets 5000 deep): tomllib would
    # raise a ValueError or RecursionError
    check_shape(raw, lambda what, limit: ScenarioError(key, raw, f"{what}: {limit}"), unit="a value")
    value = _toml_value(key, raw)
    if value is _NOT_TOML and "," in raw:
        items = [_toml_value(key, s.strip()) for s in raw.split(",")]
        value = [s.strip() if v is _NOT_TOML else v for v, s in zip(items, raw.split(","))]
    elif value is _NOT_TOML:
        value = raw
    return key, value


def parse_set_options(texts: Any) -> dict[str, Any]:
    """Parse several ``--set`` options into one mapping (a later key wins)."""
    return dict(parse_set_option(t) for t in (texts or ()))


_NOT_TOML = object()


def _toml_value(key: str, raw: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except (tomllib.TOMLDecodeError, KeyError):
        return _NOT_TOML
    except Exception as exc:  # noqa: BLE001 - beyond the bounds checked before: never an internal error
        raise ScenarioError(key, raw, f"must be a readable value ({type(exc).__name__})") from None


# ------------------------------------------------------------------ the paper's weightings
#: The paper's two weightings of the cost (case 4-1, eq. 9 / 31), as dotted keys for
#: :meth:`Scenario.with_values`: least effort (W1 = W2 = 0) and least vibration
#: (W1 = diag(1), W2 = diag(1, 1, 100, 100)), both with R = diag(0.00961).
def weightings(n: int = 2) -> dict[str, dict[str, list[float]]]:
    """The paper's two weightings (case 4-1) for an arm of ``n`` joints, as dotted keys and values.

    Least effort: W1 = W2 = 0.  Least vibration: W1 = 1 on every angle and deflection, W2 = 1 on the
    motor speeds and 100 on the deflection rates — for n = 2 the paper's W1 = diag(1),
    W2 = diag(1, 1, 100, 100).  R = 0.00961 on every torque.
    """
    r = [0.00961] * n
    return {
        "least effort": {"weights.W1": [0.0] * (2 * n), "weights.W2": [0.0] * (2 * n), "weights.R": r},
        "least vibration": {"weights.W1": [1.0] * (2 * n), "weights.W2": [1.0] * n + [100.0] * n,
                            "weights.R": r},
    }


#: The paper's weightings of the two-joint arm (see :func:`weightings`).
WEIGHTINGS: dict[str, dict[str, list[float]]] = weightings(2)


def weighting_of(scenario: Scenario) -> str:
    """The name in :func:`weightings` whose W1, W2 and R ``scenario`` has, or ``"custom"``."""
    current = {"weights.W1": scenario.W1, "weights.W2": scenario.W2, "weights.R": scenario.R}
    for name, values in weightings(scenario.n).items():
        if all(tuple(current[key]) == tuple(value) for key, value in values.items()):
            return name
    return "custom"


def with_weighting(scenario: Scenario, name: str) -> Scenario:
    """``scenario`` with the W1, W2 and R of the weighting ``name`` (see :func:`weightings`)."""
    table = weightings(scenario.n)
    if name not in table:
        raise ScenarioError("weighting", name, f"must be one of {', '.join(table)}")
    return scenario.with_values(table[name])
