"""The editors' number fields: their labels, and the text typed into them read as a number.

Labels: :func:`field_label` gives the label the editor shows for a dotted key (``arm.k[0]`` ->
"stiffness, joint 1 (N·m/rad)"), so that a refused value is named on screen as the field it was
typed into (:func:`flexjoint.app.text.error_text`), with its key beside it for the command line and
the files.

Numbers: the fields are text inputs, read by :func:`read_number`.  The browser's own number input
(``<input type="number">``, Streamlit's ``st.number_input``) drops what it cannot read: Chromium
takes "2,5" for 25 (the comma as a thousands separator) and never lets a letter through, so the
server cannot tell what was typed.  Here a decimal comma is a decimal point ("2,5" is 2.5), so are
the Persian decimal separator "٫" and Persian or Arabic-Indic digits ("۲٫۵" is 2.5); what is not
one number (letters, two separators, "1,000" — a thousands separator or a decimal comma?) is
refused with a message that names the field, the key and the allowed range, and nothing is applied.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from flexjoint.app.i18n import N_, _, ltr
from flexjoint.model.scenario import _ANGLE_SPEC, _POINT_SPEC, FIELD_SPECS, FieldSpec, ScenarioError

__all__ = ["weight_labels", "weight_label", "element_labels", "angle_names", "field_label",
           "NumberTextError", "read_number", "read_inputs", "shown"]


# ---------------------------------------------------------------------------------------- labels
def weight_labels(key: str, n: int) -> list[str] | None:
    """Labels of the weights of an ``n``-joint arm: W1 on the odd states x1, x3, …, W2 on the even
    ones, R on the torques (for two joints: "w1 on x1" … "w7 on x7", "r1 on u1", "r2 on u2")."""
    if key == "weights.W1":
        return [f"w{i} on x{i}" for i in range(1, 4 * n, 2)]
    if key == "weights.W2":
        return [f"w{i} on x{i}" for i in range(2, 4 * n + 1, 2)]
    if key == "weights.R":
        return [f"r{i} on u{i}" for i in range(1, n + 1)]
    return None


def weight_label(key: str, label: str) -> str:
    """``"W1: w1 on x1"``: the matrix, the weight and the state it weights (``label``)."""
    weight, state = label.split(" on ")
    return ltr(key.split(".")[1]) + ": " + _("{weight} on {state}").format(weight=ltr(weight),
                                                                          state=ltr(state))


def element_labels(key: str, n: int = 2) -> list[str]:
    weights = weight_labels(key, n)
    if weights is not None:
        return weights
    spec = FIELD_SPECS[key].sized(n)
    if not spec.size:
        return [""]
    inner = spec.labels.strip("()").split(", ")
    if len(inner) == spec.size:
        return inner
    return [str(i + 1) for i in range(spec.size)]


def angle_names(n: int) -> list[str]:
    """The paper's names of the joint angles of an ``n``-joint arm: θ1, θ3, θ5, … (link angles)."""
    return [f"θ{2 * i + 1}" for i in range(n)]


def _unit(spec: FieldSpec) -> str:
    return " " + ltr(f"({spec.unit})") if spec.unit else ""


def number_label(key: str, n: int, i: int | None = None) -> str:
    """The label of the number field of ``key`` (element ``i`` of a list) in the editors."""
    spec = FIELD_SPECS[key].sized(n)
    what = _(spec.what)
    if i is None:
        return f"{what}{_unit(spec)}"
    label = element_labels(key, n)[i]
    if weight_labels(key, n) is not None:
        return weight_label(key, label)
    return _("{what}, {label}").format(what=what, label=_(label)) + _unit(spec)


_FIELD = re.compile(r"(?P<key>[A-Za-z_][\w.]*?)(?:\.(?P<leaf>joints_deg|point))?(?:\[(?P<i>\d{1,3})\])?")
_POSES = {"motion.start": N_("start pose"), "motion.end": N_("end pose")}


def field_label(field: str, n: int = 2) -> str | None:
    """The label the editors show for the dotted key ``field`` of an ``n``-joint arm (``arm.k[0]``:
    "stiffness, joint 1 (N·m/rad)"; ``motion.end.joints_deg[1]``: "end pose, θ3 (deg)"), or None
    for a key that is not one number field (``motion.end``, ``meta.name``, ``file``)."""
    m = _FIELD.fullmatch(str(field))
    if m is None:
        return None
    key, leaf, i = m["key"], m["leaf"], None if m["i"] is None else int(m["i"])
    if leaf is not None:
        if key not in _POSES or i is None:
            return None
        if leaf == "joints_deg":
            if i >= n:
                return None
            name = _("{angle} (deg)").format(angle=angle_names(n)[i])
        else:
            if i > 1:
                return None
            name = _("tip x (m)") if i == 0 else _("tip y (m)")
        return _("{pose}, {field}").format(pose=_(_POSES[key]), field=name)
    if key not in FIELD_SPECS:
        return None
    if i is not None and (not FIELD_SPECS[key].sized(n).size or i >= len(element_labels(key, n))):
        return None
    return number_label(key, n, i)


# --------------------------------------------------------------------------------------- numbers
#: Persian (U+06F0…) and Arabic-Indic (U+0660…) digits, the Persian decimal separator, the minus
#: sign and the Arabic comma, as the ASCII a number is written in.
_TO_ASCII = str.maketrans("۰۱۲۳۴۵۶۷۸۹٠١٢٣٤٥٦٧٨٩٫−،", "01234567890123456789.-,")
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,4})?")
_MAX_CHARS = 40

#: Why a text is not a number (shown after "is not a number: ").
NEEDED = N_("a number is needed")
NOT_A_NUMBER = N_("write digits with at most one decimal point or comma, a sign and an exponent "
                  "(e.g. 2.5, 2,5, ۲٫۵ or 1e-3)")
GROUPING = N_("write it without thousands separators and with one decimal point or comma")
AMBIGUOUS = N_("one comma before three digits may be a thousands separator or a decimal comma: "
               "write it without the comma, or with a decimal point")
TOO_LONG = N_("a number has at most 40 characters")


class NumberTextError(ScenarioError):
    """The text typed into a number field is not one number: names the key, the text, why, and the
    field's allowed range (``params["reason"]`` is a text of the catalog)."""

    TEMPLATE = N_("{field} = {value} is not a number: {reason}; allowed: {allowed}")

    def __init__(self, field: str, text: str, reason: str, spec: FieldSpec):
        allowed = spec.range_text()
        super().__init__(field, text, allowed,
                         message=self.TEMPLATE.format(field=field, value=repr(text)[:60], reason=reason,
                                                      allowed=allowed))
        self.template = self.TEMPLATE
        self.params["reason"] = reason


def read_number(text: Any, field: str, spec: FieldSpec) -> float | int:
    """The number ``text`` says (see the module's notes), for ``spec`` (a whole number stays an int
    for an integer field); a NumberTextError naming ``field`` otherwise.  The range is not checked
    here: the scenario's validation does that."""
    if not isinstance(text, str):
        return text  # a number already (a widget of another kind, a test)
    s = text.strip().translate(_TO_ASCII)

    def refuse(reason: str) -> NumberTextError:
        return NumberTextError(field, text, reason, spec)

    if not s:
        raise refuse(NEEDED)
    if len(s) > _MAX_CHARS:
        raise refuse(TOO_LONG)
    if s.count(",") == 1 and "." not in s:
        whole, tail = s.split(",")
        if re.fullmatch(r"[+-]?[1-9]\d{0,2}", whole) and re.fullmatch(r"\d{3}", tail):
            raise refuse(AMBIGUOUS)
        s = whole + "." + tail
    elif "," in s or "٬" in s or "'" in s or re.search(r"\d\s+\d", s):
        raise refuse(GROUPING)
    if _NUMBER.fullmatch(s) is None:
        raise refuse(NOT_A_NUMBER)
    x = float(s)
    if spec.integer and x.is_integer() and abs(x) < 2 ** 53:
        return int(x)
    return x


def _read(key: str, value: Any, spec: FieldSpec) -> Any:
    if isinstance(value, (list, tuple)):
        return [read_number(v, f"{key}[{i}]", spec) for i, v in enumerate(value)]
    return read_number(value, key, spec)


def read_inputs(values: Mapping[str, Any]) -> dict[str, Any]:
    """The editors' values (dotted key -> text, a list of texts, or a pose's table) with every text
    of a number field read as its number, in the order given; raises :class:`NumberTextError` for
    the first that is not one."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key in FIELD_SPECS:
            value = _read(key, value, FIELD_SPECS[key])
        elif key in _POSES and isinstance(value, Mapping):
            value = dict(value)
            for leaf, spec in (("joints_deg", _ANGLE_SPEC), ("point", _POINT_SPEC)):
                if leaf in value:
                    value[leaf] = _read(f"{key}.{leaf}", value[leaf], spec)
        out[key] = value
    return out


def shown(value: float | int, integer: bool = False) -> str:
    """A number as its field shows it: every digit it has, no trailing zeros (``10000``, ``0.00961``,
    ``1e-06``)."""
    return str(int(value)) if integer else f"{float(value):.12g}"
