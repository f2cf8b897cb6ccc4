"""The scenario editors: the single-solve form, every field, the paper's weightings, and the
"Scenario and presets" panel (save, reset, download, upload) of every page.

No limits are set on the number widgets: the scenario's validation judges every value, so
that a wrong one is refused with a message that names the field and its allowed range.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import streamlit as st

from flexjoint.app import state
from flexjoint.app.guard import guarded
from flexjoint.app.i18n import N_, _, labelled, ltr
from flexjoint.app.figures import download
from flexjoint.app.state import KEY as _K
from flexjoint.app.state import flash, scenario, set_scenario, show_flash
from flexjoint.app.text import allowed_text, error_text, md, show_error
from flexjoint.files import export
from flexjoint.files.presets import (MAX_PRESET_BYTES, PresetExistsError, save_preset,
                                     scenario_from_toml_bytes)
from flexjoint.model.scenario import (FIELD_KEYS, FIELD_SPECS, Scenario, ScenarioError,
                                      weighting_of, with_weighting)

__all__ = ["field_inputs", "endpoint_inputs", "quick_editor", "weighting_buttons",
           "apply_upload", "upload_too_large", "scenario_panel", "PANEL_TOOLS"]

#: Scenario attribute of each dotted key (``"arm.k"`` -> ``"k"``).
_ATTR_OF_KEY = {key: attr for attr, key in FIELD_KEYS.items()}

#: Step of each number widget's +/- buttons.
_STEPS = {
    "arm.L": 0.1, "arm.m": 0.5, "arm.I": 0.01, "arm.Lc": 0.05, "arm.J": 0.1, "arm.k": 1000.0,
    "payload.mass": 0.5, "environment.g": 0.5, "bounds.tau_s": 1.0, "bounds.omega_s": 0.1,
    "weights.W1": 1.0, "weights.W2": 1.0, "weights.R": 0.001, "weights.Wp": 1.0,
    "weights.Wv": 1.0, "motion.tf": 0.1, "motion.ramp": 0.01, "solver.tol": 1e-4,
    "solver.bc_tol": 1e-7, "solver.max_nodes": 1000, "solver.nodes": 10, "search.start": 0.5,
    "search.step": 0.5, "search.accuracy": 0.01, "study.k_min": 100.0, "study.k_max": 1000.0,
    "study.n": 1, "study.payload": 0.5,
}

_WEIGHT_LABELS = {
    "weights.W1": ["w1 on x1", "w3 on x3", "w5 on x5", "w7 on x7"],
    "weights.W2": ["w2 on x2", "w4 on x4", "w6 on x6", "w8 on x8"],
    "weights.R": ["r1 on u1", "r2 on u2"],
}


def _weight_label(key: str, label: str) -> str:
    """``"W1: w1 on x1"``: the matrix, the weight and the state it weights (``label``)."""
    weight, state = label.split(" on ")
    return ltr(key.split(".")[1]) + ": " + _("{weight} on {state}").format(weight=ltr(weight),
                                                                          state=ltr(state))


def _element_labels(key: str) -> list[str]:
    if key in _WEIGHT_LABELS:
        return _WEIGHT_LABELS[key]
    spec = FIELD_SPECS[key]
    if not spec.size:
        return [""]
    inner = spec.labels.strip("()").split(", ")
    if len(inner) == spec.size:
        return inner
    return [str(i + 1) for i in range(spec.size)]


def _number_widget(label: str, value: float | int, key: str, spec: Any, help_text: str,
                   widget_key: str) -> Any:
    if spec.integer:
        return st.number_input(label, value=int(value), step=max(int(_STEPS.get(key, 1)), 1),
                               key=widget_key, help=help_text)
    return st.number_input(label, value=float(value), step=float(_STEPS.get(key, 0.1)),
                           format="%g", key=widget_key, help=help_text)


def field_inputs(key: str, sc: Scenario, columns: int | None = None, scope: str = "quick") -> Any:
    """Number input(s) for one dotted key, labelled with units; help gives range and key.

    Returns the value (number or list) in the form :meth:`Scenario.with_values` takes.  No
    limits are set on the widgets: the scenario's validation judges every value, so that a
    wrong one is refused with a message that names the field and its range.
    """
    spec = FIELD_SPECS[key]
    value = getattr(sc, _ATTR_OF_KEY[key])
    unit = " " + ltr(f"({spec.unit})") if spec.unit else ""
    what = _(spec.what)
    help_text = _("{what}: allowed {range}. Preset key: {key}").format(
        what=what, range=allowed_text(spec.range_text()), key=ltr(key))
    base = f"{_K}w{state.version()}.{scope}.{key}"
    if not spec.size:
        return _number_widget(f"{what}{unit}", value, key, spec, help_text, base)
    labels = _element_labels(key)
    cols = st.columns(columns or spec.size)
    out = []
    for i, (label, v) in enumerate(zip(labels, value)):
        with cols[i % len(cols)]:
            text = (_weight_label(key, label) if key in _WEIGHT_LABELS
                    else _("{what}, {label}").format(what=what, label=_(label)) + unit)
            out.append(_number_widget(text, v, key, spec, f"{help_text}{ltr(f'[{i}]')}", f"{base}[{i}]"))
    return out


def endpoint_inputs(which: str, sc: Scenario, scope: str = "quick") -> dict[str, Any]:
    """Start or end pose: given as joint angles (deg) or as a tip point (m) with an elbow branch."""
    ep = getattr(sc, which)
    joints = getattr(sc, f"{which}_joints")()
    prefix = f"{_K}w{state.version()}.{scope}.motion.{which}"
    st.markdown(_("**Start pose** (at rest, eq. 37)") if which == "start"
                else _("**End pose** (at rest, eq. 37)"))
    kind = st.radio(_("given as"), ["joints", "point"], index=0 if ep.kind == "joints" else 1,
                    key=prefix + ".kind", horizontal=True,
                    format_func=labelled(["joints", "point"],
                                         lambda k: _("joint angles") if k == "joints" else _("tip point"),
                                         key=prefix + ".kind"),
                    help=_("Joint angles θ1 (link 1 from the x axis) and θ3 (link 2 relative to "
                           "link 1), or a tip position solved by inverse kinematics."))
    c1, c2 = st.columns(2)
    deg = ep.joints_deg if ep.joints_deg is not None else tuple(math.degrees(a) for a in joints)
    if ep.point is not None:
        point = ep.point
    else:
        from flexjoint.model.kinematics import tip_position
        tip = tip_position(joints[0], joints[1], sc.L)
        point = (round(float(tip[0]), 4), round(float(tip[1]), 4))
    help_j = _("joint angle in degrees, allowed −360 … 360. Used when 'given as' is joint angles.")
    help_p = _("tip position in m, must be reachable. Used when 'given as' is tip point.")
    with c1:
        th1 = st.number_input(_("θ1 (deg)"), value=float(deg[0]), step=5.0, format="%g",
                              key=prefix + ".th1", help=help_j)
        px = st.number_input(_("tip x (m)"), value=float(point[0]), step=0.05, format="%g",
                             key=prefix + ".px", help=help_p)
    with c2:
        th3 = st.number_input(_("θ3 (deg)"), value=float(deg[1]), step=5.0, format="%g",
                              key=prefix + ".th3", help=help_j)
        py = st.number_input(_("tip y (m)"), value=float(point[1]), step=0.05, format="%g",
                             key=prefix + ".py", help=help_p)
    elbow = st.radio(_("elbow branch (for a tip point)"), ["down", "up"],
                     index=0 if ep.elbow == "down" else 1, key=prefix + ".elbow", horizontal=True,
                     format_func=labelled(["down", "up"], key=prefix + ".elbow"),
                     help=_("down: θ3 ≤ 0 as in the paper's case; up: θ3 ≥ 0"))
    if kind == "joints":
        return {"kind": "joints", "joints_deg": [th1, th3], "elbow": elbow}
    return {"kind": "point", "point": [px, py], "elbow": elbow}


def _apply(values: Mapping[str, Any], where: Any = None) -> Scenario | None:
    """Validate edits against the current scenario; store and return it, or show the error."""
    try:
        sc = scenario().with_values(values)
    except ScenarioError as exc:
        show_error(exc, where, prefix=_("Not applied (nothing was solved or saved). "))
        return None
    if sc != scenario() and not set_scenario(sc, edited=True):
        return None
    return sc


def quick_editor(submit_label: str = N_("Solve")) -> tuple[bool, Scenario | None]:
    """The single-solve editor (a form: nothing runs while typing).

    Returns ``(submitted, scenario)``: ``scenario`` is the validated new scenario, or None if
    the form was not submitted or a value was refused (the error is shown).
    """
    sc = scenario()
    with st.form(f"{_K}quick.{state.version()}", border=True):
        c1, c2, c3 = st.columns([1, 1, 1])
        values: dict[str, Any] = {}
        with c1:
            values["payload.mass"] = field_inputs("payload.mass", sc)
            values["arm.k"] = field_inputs("arm.k", sc)
            values["motion.tf"] = field_inputs("motion.tf", sc)
            values["motion.ramp"] = field_inputs("motion.ramp", sc)
            values["bounds.kind"] = st.selectbox(
                _("torque bounds"), ["speed", "constant"], index=0 if sc.bounds == "speed" else 1,
                key=f"{_K}w{state.version()}.bounds.kind",
                format_func=labelled(["speed", "constant"],
                                     lambda k: (_("speed–torque line of the motor (eq. 36)") if k == "speed"
                                                else _("constant ±τs (eq. 22)")),
                                     key=f"{_K}w{state.version()}.bounds.kind"))
        with c2:
            values["weights.W1"] = field_inputs("weights.W1", sc, columns=2)
            values["weights.W2"] = field_inputs("weights.W2", sc, columns=2)
            values["weights.R"] = field_inputs("weights.R", sc, columns=2)
        with c3:
            values["motion.start"] = endpoint_inputs("start", sc)
            values["motion.end"] = endpoint_inputs("end", sc)
        b1, b2, _rest = st.columns([1, 1, 3])
        solve_now = b1.form_submit_button(_(submit_label), type="primary")
        apply_only = b2.form_submit_button(_("Apply without solving"))
    if not (solve_now or apply_only):
        return False, None
    before = state.version()
    new = _apply(values)
    if apply_only and state.version() != before:
        # redraw at once, so that the sidebar, the editors' keys and the page's link agree
        # (after a server restart, the open tab's first click then finds its widgets)
        st.rerun()
    return bool(solve_now and new is not None), new


def _set_weighting(name: str) -> None:
    set_scenario(with_weighting(scenario(), name), edited=True)


def weighting_buttons() -> None:
    """Two buttons filling in the paper's weightings (case 4-1 a / b)."""
    c1, c2, c3 = st.columns([1, 1, 2])
    c1.button(_("Least-effort weights (W = 0)"), on_click=_set_weighting, args=("least effort",),
              key=f"{_K}wt.effort",
              help=_("W1 = W2 = 0, R = diag(0.00961): the smallest torques (case 4-1 a)"))
    c2.button(_("Least-vibration weights"), on_click=_set_weighting, args=("least vibration",),
              key=f"{_K}wt.vibration",
              help=_("W1 = diag(1, 1, 1, 1), W2 = diag(1, 1, 100, 100): penalise the joint "
                     "deflections and, strongly, their rates; R = diag(0.00961) (case 4-1 b)"))
    c3.caption(_("Current weighting: {weighting}").format(weighting=_(weighting_of(scenario()))))


_FULL_GROUPS = (
    (N_("Arm (Table 1, eqs. 27–28)"), ("arm.L", "arm.m", "arm.I", "arm.Lc", "arm.J", "arm.k")),
    (N_("Payload and gravity"), ("payload.mass", "environment.g")),
    (N_("Torque bounds (eqs. 11, 22, 36)"), ("bounds.tau_s", "bounds.omega_s")),
    (N_("Cost weights (eq. 9 / 31)"), ("weights.W1", "weights.W2", "weights.R", "weights.Wp",
                                   "weights.Wv")),
    (N_("Motion"), ("motion.tf", "motion.ramp")),
    (N_("Solver (solve_bvp, like MATLAB's bvp4c)"), ("solver.tol", "solver.bc_tol",
                                                "solver.max_nodes", "solver.nodes")),
    (N_("Maximum-payload search (Fig. 3)"), ("search.start", "search.step", "search.accuracy")),
    (N_("Stiffness study"), ("study.k_min", "study.k_max", "study.n", "study.payload")),
)


def _full_editor() -> None:
    sc = scenario()
    with st.form(f"{_K}full.{state.version()}", border=False):
        values: dict[str, Any] = {}
        values["meta.title"] = st.text_input(_("title"), value=sc.title, max_chars=200,
                                             key=f"{_K}w{state.version()}.meta.title")
        values["meta.description"] = st.text_area(_("description"), value=sc.description,
                                                  max_chars=5000, height=80,
                                                  key=f"{_K}w{state.version()}.meta.description")
        for title, keys in _FULL_GROUPS:
            st.markdown(f"**{_(title)}**")
            for key in keys:
                size = FIELD_SPECS[key].size
                values[key] = field_inputs(key, sc, columns=2 if size == 4 else None,
                                           scope="full")
            if title.startswith("Torque bounds"):
                values["bounds.kind"] = st.selectbox(
                    _("bound type"), ["speed", "constant"], index=0 if sc.bounds == "speed" else 1,
                    key=f"{_K}w{state.version()}.full.bounds.kind",
                    format_func=labelled(["speed", "constant"],
                                         lambda k: (_("speed–torque line (eq. 36)") if k == "speed"
                                                    else _("constant ±τs")),
                                         key=f"{_K}w{state.version()}.full.bounds.kind"))
            if title == "Motion":
                c1, c2 = st.columns(2)
                with c1:
                    values["motion.start"] = endpoint_inputs("start", sc, scope="full")
                with c2:
                    values["motion.end"] = endpoint_inputs("end", sc, scope="full")
        applied = st.form_submit_button(_("Apply"), type="primary")
    if applied and _apply(values) is not None:
        flash("success", _("Scenario updated."))
        st.rerun()


def _save(name: str, title: str, overwrite: bool = False) -> None:
    st.session_state.pop(_K + "overwrite", None)
    try:
        sc = scenario().replace(title=title.strip() or scenario().title)
        path = save_preset(sc, name, overwrite=overwrite)
    except PresetExistsError:
        # never replace a classmate's (or one's own earlier) preset without asking
        st.session_state[_K + "overwrite"] = name
        flash("warning", _("A preset named **{name}** exists already. Nothing was saved: choose "
                           "another name, or confirm below to overwrite it.").format(name=ltr(md(name))))
        return
    except ScenarioError as exc:
        flash("error", _("Not saved.") + " " + error_text(exc))
        return
    except OSError as exc:
        flash("error", _("Not saved: the presets folder could not be written ({error}).").format(
            error=md(exc.strerror)))
        return
    sc = sc.replace(name=name)
    set_scenario(sc, preset=name, edited=False)
    st.session_state[_K + "preset_picker"] = name
    text = (_("Overwrote preset **{name}** ({file} in your presets folder).") if overwrite
            else _("Saved as preset **{name}** ({file} in your presets folder)."))
    flash("success", text.format(name=ltr(md(name)), file=ltr(md(path.name))))


def _save_inputs() -> tuple[str, str]:
    return (str(st.session_state.get(f"{_K}save_name", "")).strip(),
            str(st.session_state.get(f"{_K}save_title", "")))


def _on_save() -> None:
    _save(*_save_inputs())


def _on_overwrite() -> None:
    _save(*_save_inputs(), overwrite=True)


def _on_keep() -> None:
    st.session_state.pop(_K + "overwrite", None)


def _on_reset() -> None:
    name = st.session_state.get(_K + "preset")
    if state.load(name):
        flash("info", _("Back to the saved values of preset **{name}**.").format(name=ltr(md(name))))


def upload_too_large(size: int) -> str | None:
    """The app's message for an upload of ``size`` bytes over the preset limit, else None.

    The limit is the parser's (:data:`~flexjoint.files.presets.MAX_PRESET_BYTES`, 1 MiB =
    1,048,576 bytes); Streamlit's own upload limit is set above it (``server.maxUploadSize``,
    in units of 10^6 bytes), so that this check, with its words, decides.
    """
    if size <= MAX_PRESET_BYTES:
        return None
    return _("Upload refused (nothing changed): the file is {size} bytes; a preset file may be "
             "at most {limit} bytes (1 MiB).").format(size=ltr(f"{size:,}"),
                                                       limit=ltr(f"{MAX_PRESET_BYTES:,}"))


def apply_upload(data: bytes) -> bool:
    """Replace the scenario by an uploaded preset file; show why it is refused otherwise."""
    too_large = upload_too_large(len(data))
    if too_large:
        flash("error", md(too_large))
        return False
    try:
        sc = scenario_from_toml_bytes(data)
    except ScenarioError as exc:
        flash("error", _("Upload refused (nothing changed).") + " " + error_text(exc))
        return False
    if not set_scenario(sc, edited=True):
        return False
    flash("success", _("Loaded **{title}** from the file (not saved yet: use 'Save as').").format(
        title=md(sc.title)))
    return True


PANEL_TOOLS = (N_("Edit every field"), N_("Save, reset, download"), N_("Upload a preset file"))


@guarded(N_("scenario panel"))
def scenario_panel(expanded: bool = False) -> None:
    """Expander on every page: edit any field, save / reset / download, upload a preset.

    Only the chosen tool is drawn (none until one is picked), so the panel costs a page
    almost nothing until it is used.  Guarded: an unexpected error shows a message in the
    panel's place and the page goes on.
    """
    sc = scenario()
    with st.expander(_("Scenario and presets: edit every field, save, download, upload"),
                     expanded=expanded):
        tool = st.radio(_("Tool"), PANEL_TOOLS, index=None, horizontal=True, key=f"{_K}panel.tool",
                        label_visibility="collapsed", format_func=labelled(PANEL_TOOLS, key=f"{_K}panel.tool"))
        if tool == PANEL_TOOLS[0]:
            st.caption(_("Every value of the scenario with its unit; hover over ? for its allowed "
                         "range. 'Apply' checks them all and names any value it refuses."))
            _full_editor()
        elif tool == PANEL_TOOLS[1]:
            st.text_input(_("Save as preset name"), key=f"{_K}save_name",
                          placeholder=_("e.g. my_case_5kg"),
                          help=_("1 to 64 characters from a–z, 0–9, _ and -, starting with a letter "
                                 "or digit. Shipped presets cannot be overwritten."))
            if f"{_K}save_title" not in st.session_state:
                st.session_state[f"{_K}save_title"] = sc.title
            st.text_input(_("Title"), key=f"{_K}save_title", max_chars=200,
                          help=_("What the preset list shows, e.g. 'Case 4-2 at 5 kg, soft joints'."))
            pending = st.session_state.get(_K + "overwrite")
            if pending and pending == _save_inputs()[0]:
                with st.container(horizontal=True):
                    st.button(_("Overwrite {name}").format(name=ltr(pending)), on_click=_on_overwrite, key=f"{_K}overwrite.yes",
                              type="primary")
                    st.button(_("Keep the saved one"), on_click=_on_keep, key=f"{_K}overwrite.no")
            with st.container(horizontal=True):
                st.button(_("Save as new preset"), on_click=_on_save, key=f"{_K}save",
                          type="primary")
                st.button(_("Reset to saved values"), on_click=_on_reset, key=f"{_K}reset",
                          help=_("Reload the preset this scenario came from."))
                download(_("Download scenario (TOML)"), lambda: export.scenario_toml(sc),
                         f"{sc.name}.toml", "application/toml", key=f"{_K}dl.toml")
        elif tool == PANEL_TOOLS[2]:
            up = st.file_uploader(_("Preset file (.toml, at most 1 MiB)"), type=["toml"],
                                  key=f"{_K}upload.{state.version()}",
                                  help=_("The file is read as TOML and checked field by field; "
                                         "it is not saved until you choose 'Save as new preset'."))
            if up is not None:
                if apply_upload(up.getvalue()):
                    st.rerun()
                show_flash()
