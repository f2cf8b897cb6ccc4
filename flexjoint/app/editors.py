"""The scenario editors: the single-solve form, every field, the paper's weightings, and the
"Scenario and presets" panel (save, reset, download, upload, rename or delete) of every page.

The number fields are text inputs read by :mod:`flexjoint.app.fields` ("2,5" is 2.5, a letter is
refused); no limits are set on them: the scenario's validation judges every value, so that a wrong
one is refused with a message that names the field as labelled, its key and its allowed range.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import streamlit as st

from flexjoint.app import state
from flexjoint.app.fields import angle_names, element_labels, number_label, read_inputs, shown
from flexjoint.app.guard import guarded
from flexjoint.app.i18n import N_, _, labelled, ltr, ngettext
from flexjoint.app.preset_tools import DELETED, rename_delete_tool
from flexjoint.app.figures import download
from flexjoint.app.state import KEY as _K
from flexjoint.app.state import flash, scenario, set_scenario, show_flash
from flexjoint.app.text import allowed_text, error_text, md, show_error
from flexjoint.files import export
from flexjoint.files.presets import (MAX_PRESET_BYTES, PresetExistsError, save_preset,
                                     scenario_from_toml_bytes)
from flexjoint.model.layout import MAX_JOINTS
from flexjoint.model.scenario import (_ANGLE_SPEC, _POINT_SPEC, FIELD_KEYS, FIELD_SPECS, Scenario,
                                      ScenarioError, resized,
                                      weighting_of, with_weighting)

__all__ = ["field_inputs", "endpoint_inputs", "resized", "TIP_TWO_JOINTS", "quick_editor", "solve_kept",
           "weighting_buttons",
           "apply_upload", "upload_too_large", "scenario_panel", "PANEL_TOOLS"]

#: Scenario attribute of each dotted key (``"arm.k"`` -> ``"k"``).
_ATTR_OF_KEY = {key: attr for attr, key in FIELD_KEYS.items()}


def _number_widget(label: str, value: float | int, spec: Any, help_text: str, widget_key: str,
                   disabled: bool = False) -> str:
    """A number field: a text input (the browser's number input reads "2,5" as 25 and drops letters
    unseen, see :mod:`flexjoint.app.fields`), read by :func:`~flexjoint.app.fields.read_inputs`."""
    return st.text_input(label, value=shown(value, spec.integer), key=widget_key, help=help_text,
                         disabled=disabled)


def field_inputs(key: str, sc: Scenario, columns: int | None = None, scope: str = "quick") -> Any:
    """Number input(s) for one dotted key, labelled with units; help gives range and key.

    Returns the value (number or list) in the form :meth:`Scenario.with_values` takes.  No
    limits are set on the widgets: the scenario's validation judges every value, so that a
    wrong one is refused with a message that names the field and its range.
    """
    spec = FIELD_SPECS[key].sized(sc.n)
    value = getattr(sc, _ATTR_OF_KEY[key])
    what = _(spec.what)
    help_text = _("{what}: allowed {range}. Preset key: {key}").format(
        what=what, range=allowed_text(spec.range_text()), key=ltr(key))
    base = _field_key(key, scope)
    if not spec.size:
        return _number_widget(number_label(key, sc.n), value, spec, help_text, base)
    cols = st.columns(columns or spec.size)
    out = []
    for i, v in enumerate(value[:len(element_labels(key, sc.n))]):
        with cols[i % len(cols)]:
            out.append(_number_widget(number_label(key, sc.n, i), v, spec, f"{help_text}{ltr(f'[{i}]')}",
                                      f"{base}[{i}]"))
    return out


def _field_key(key: str, scope: str) -> str:
    """The widget key of a field's input (``[i]`` appended for each element of a vector); it carries
    the editor's generation (:func:`_generation`), so that a new scenario gets new widgets showing
    its values."""
    return f"{_K}w{_generation(scope)}.{scope}.{key}"


#: (the scenario's version, the quick form's generation): the quick form's own Solve made that
#: version, changing only numbers its widgets already showed (see :func:`_generation`).
_QUICK_KEPT = f"{_K}quick.kept"


def _generation(scope: str) -> int:
    """The generation of an editor's widgets (part of their keys): the scenario's version, so that
    a scenario set from anywhere else (a preset, the panel, live mode, a link) gets new widgets
    showing its values — except for the quick form after its own Solve changed only numbers of its
    fields: its widgets show the new values already, and keeping them spares the browser building
    its two dozen inputs again (a sixth of the browser's work on a Solve, measured in Chromium's
    trace: 1.55 s of main-thread tasks against 1.31 s)."""
    version = state.version()
    if scope == "quick":
        kept = st.session_state.get(_QUICK_KEPT)
        if kept is not None and kept[0] == version:
            return kept[1]
    return version


def _read_field(key: str, sc: Scenario, scope: str = "quick") -> Any:
    """What :func:`field_inputs` returned for ``key`` in the last run, read from the session state
    (a form's submit callback runs before the page, with the form's values already stored)."""
    spec = FIELD_SPECS[key].sized(sc.n)
    base = _field_key(key, scope)
    ss = st.session_state
    if not spec.size:
        return ss[base]
    return [ss[f"{base}[{i}]"] for i in range(min(len(element_labels(key, sc.n)),
                                                 len(getattr(sc, _ATTR_OF_KEY[key]))))]


#: Why the tip inputs are off for an arm of other than two joints (the scenario refuses a tip point).
TIP_TWO_JOINTS = N_("A tip point is solved by inverse kinematics for two joints only: for this arm "
                     "give the joint angles.")


def endpoint_inputs(which: str, sc: Scenario, scope: str = "quick") -> dict[str, Any]:
    """Start or end pose: given as joint angles (deg, one per joint) or, for two joints, as a tip
    point (m) with an elbow branch."""
    ep = getattr(sc, which)
    joints = getattr(sc, f"{which}_joints")()
    n = sc.n
    tip_ok = n == 2
    prefix = _endpoint_key(which, scope)
    names = angle_names(n)
    st.markdown(_("**Start pose** (at rest, eq. 37)") if which == "start"
                else _("**End pose** (at rest, eq. 37)"))
    relative = (_("{first} (link 1 from the x axis) and {rest}").format(
                    first=names[0], rest=(_("{second} (link 2 relative to link 1)").format(second=names[1])
                                          if n == 2 else
                                          _("{others} (each link relative to the one before)").format(
                                              others=ltr(", ".join(names[1:])))))
                if n > 1 else _("{first} (the link from the x axis)").format(first=names[0]))
    kind = st.radio(_("given as"), ["joints", "point"], index=0 if ep.kind == "joints" else 1,
                    key=prefix + ".kind", horizontal=True, disabled=not tip_ok,
                    format_func=labelled(["joints", "point"],
                                         lambda k: _("joint angles") if k == "joints" else _("tip point"),
                                         key=prefix + ".kind"),
                    help=(_("Joint angles {relative}, or a tip position solved by inverse kinematics.")
                          .format(relative=relative) if tip_ok else
                          _("Joint angles {relative}, or a tip position solved by inverse kinematics "
                            "(two joints only). {why}").format(relative=relative, why=_(TIP_TWO_JOINTS))))
    deg = ep.joints_deg if ep.joints_deg is not None else tuple(math.degrees(a) for a in joints)
    if ep.point is not None:
        point = ep.point
    else:
        from flexjoint.model.kinematics import joint_positions
        tip = joint_positions(joints, sc.L)[-1]
        point = (round(float(tip[0]), 4), round(float(tip[1]), 4))
    help_j = _("joint angle in degrees, allowed −360 … 360. Used when 'given as' is joint angles.")
    help_p = (_("tip position in m, must be reachable. Used when 'given as' is tip point.") if tip_ok
              else _("the tip of the start values, m. {why}").format(why=_(TIP_TWO_JOINTS)))
    angle_cols = st.columns(2)
    angles = []
    for i, (name, value) in enumerate(zip(names, deg)):
        with angle_cols[i % 2]:
            angles.append(_number_widget(_("{angle} (deg)").format(angle=name), value, _ANGLE_SPEC, help_j,
                                         f"{prefix}.th{2 * i + 1}"))
    c1, c2 = st.columns(2)
    with c1:
        px = _number_widget(_("tip x (m)"), point[0], _POINT_SPEC, help_p, prefix + ".px", disabled=not tip_ok)
    with c2:
        py = _number_widget(_("tip y (m)"), point[1], _POINT_SPEC, help_p, prefix + ".py", disabled=not tip_ok)
    elbow = st.radio(_("elbow branch (for a tip point)"), ["down", "up"],
                     index=0 if ep.elbow == "down" else 1, key=prefix + ".elbow", horizontal=True,
                     disabled=not tip_ok, format_func=labelled(["down", "up"], key=prefix + ".elbow"),
                     help=_("down: θ3 ≤ 0 as in the paper's case; up: θ3 ≥ 0")
                          + ("" if tip_ok else ". " + _(TIP_TWO_JOINTS)))
    if not tip_ok:
        st.caption(_(TIP_TWO_JOINTS))
    return _endpoint_value(kind, angles, px, py, elbow, tip_ok)


def _endpoint_key(which: str, scope: str) -> str:
    """The prefix of the widget keys of a start or end pose (see :func:`_field_key`)."""
    return f"{_K}w{_generation(scope)}.{scope}.motion.{which}"


def _endpoint_value(kind: str, angles: list, px: float, py: float, elbow: str, tip_ok: bool) -> dict[str, Any]:
    if kind == "joints" or not tip_ok:
        return {"kind": "joints", "joints_deg": angles, "elbow": elbow}
    return {"kind": "point", "point": [px, py], "elbow": elbow}


def _read_endpoint(which: str, sc: Scenario, scope: str = "quick") -> dict[str, Any]:
    """What :func:`endpoint_inputs` returned in the last run, read from the session state."""
    prefix, ss = _endpoint_key(which, scope), st.session_state
    angles = [ss[f"{prefix}.th{2 * i + 1}"] for i in range(sc.n)]
    return _endpoint_value(ss[prefix + ".kind"], angles, ss[prefix + ".px"], ss[prefix + ".py"],
                           ss[prefix + ".elbow"], sc.n == 2)


def _apply(values: Mapping[str, Any], where: Any = None) -> Scenario | None:
    """Validate edits against the current scenario; store and return it, or show the error."""
    try:
        sc = scenario().with_values(read_inputs(values))
    except ScenarioError as exc:
        show_error(exc, where, prefix=_("Not applied (nothing was solved or saved). "))
        return None
    if sc != scenario() and not set_scenario(sc, edited=True):
        return None
    return sc


#: Set when a Solve changed the scenario, to the scenario's new version: the run that draws the
#: form of that version solves (see quick_editor), and the page clears it once the result is kept
#: (:func:`solve_kept`) — a run interrupted by a quick second click (Enter in a field submits the
#: form too) leaves it for the next run, so that the Solve is not lost.
_PENDING_SOLVE = f"{_K}quick.pending_solve"


def _solve_pending() -> bool:
    return st.session_state.get(_PENDING_SOLVE) == state.version()


def solve_kept() -> None:
    """The page kept the result of a Solve: a pending one is done."""
    st.session_state.pop(_PENDING_SOLVE, None)


#: The quick editor's fields: the first column of the form, then the weights in the second.
_QUICK_FIRST = ("payload.mass", "arm.k", "motion.tf", "motion.ramp", "motion.ramp_passes")
_QUICK_WEIGHTS = ("weights.W1", "weights.W2", "weights.R")


def _bounds_key() -> str:
    return f"{_K}w{_generation('quick')}.bounds.kind"


def _read_quick(sc: Scenario) -> dict[str, Any]:
    """The quick editor's values as its widgets hold them (see :func:`_read_field`)."""
    values = {key: _read_field(key, sc) for key in (*_QUICK_FIRST, *_QUICK_WEIGHTS)}
    values["bounds.kind"] = st.session_state[_bounds_key()]
    values["motion.start"] = _read_endpoint("start", sc)
    values["motion.end"] = _read_endpoint("end", sc)
    return values


def _on_quick_solve() -> None:
    """The Solve button's callback: apply the form's values before the page runs, so that the run
    the click starts solves at once and draws the sidebar, the form and the link of the new
    scenario (no second run).  A refused value is left to that run, which shows the message beside
    the form."""
    sc = scenario()
    generation = _generation("quick")
    try:
        new = sc.with_values(read_inputs(_read_quick(sc)))
    except (ScenarioError, KeyError):
        return
    if new != sc and set_scenario(new, edited=True):
        st.session_state[_PENDING_SOLVE] = state.version()
        if (new.n, new.bounds, new.start, new.end) == (sc.n, sc.bounds, sc.start, sc.end):
            # only numbers of the form's own fields changed: its widgets stay (poses and the bounds'
            # kind change which inputs are shown, and how: those get new widgets)
            st.session_state[_QUICK_KEPT] = (state.version(), generation)


def quick_editor(submit_label: str = N_("Solve")) -> tuple[bool, Scenario | None]:
    """The single-solve editor (a form: nothing runs while typing).

    Returns ``(submitted, scenario)``: ``scenario`` is the validated new scenario, or None if
    the form was not submitted or a value was refused (the error is shown).
    """
    sc = scenario()
    with st.form(f"{_K}quick.{_generation('quick')}", border=True):
        c1, c2, c3 = st.columns([1, 1, 1])
        values: dict[str, Any] = {}
        with c1:
            for key in _QUICK_FIRST:
                values[key] = field_inputs(key, sc, columns=2 if key == "arm.k" and sc.n > 2 else None)
            values["bounds.kind"] = st.selectbox(
                _("torque bounds"), ["speed", "constant"], index=0 if sc.bounds == "speed" else 1,
                key=_bounds_key(),
                format_func=labelled(["speed", "constant"],
                                     lambda k: (_("speed–torque line of the motor (eq. 36)") if k == "speed"
                                                else _("constant ±τs (eq. 22)")),
                                     key=_bounds_key()))
        with c2:
            for key in _QUICK_WEIGHTS:
                values[key] = field_inputs(key, sc, columns=2)
        with c3:
            values["motion.start"] = endpoint_inputs("start", sc)
            values["motion.end"] = endpoint_inputs("end", sc)
        b1, b2, _rest = st.columns([1, 1, 3])
        solve_now = b1.form_submit_button(_(submit_label), type="primary", on_click=_on_quick_solve)
        apply_only = b2.form_submit_button(_("Apply without solving"))
    if _solve_pending():
        return True, scenario()   # a Solve whose edits were applied (by its callback, or a run before)
    if not (solve_now or apply_only):
        return False, None
    before = state.version()
    new = _apply(values)
    if state.version() != before:
        # redraw at once, so that the sidebar, the editors' keys and the page's link agree: the
        # form's keys carry the scenario's version, and a form drawn with the old keys would
        # swallow the next click (its widgets no longer exist on the run after).  A Solve is
        # carried over to that run.
        if solve_now:
            st.session_state[_PENDING_SOLVE] = state.version()
        state.rerun_keeping_flash()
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
              help=(_("W1 = diag(1, 1, 1, 1), W2 = diag(1, 1, 100, 100): penalise the joint "
                      "deflections and, strongly, their rates; R = diag(0.00961) (case 4-1 b)")
                    if scenario().n == 2 else
                    _("W1 = 1 on every angle and deflection, W2 = 1 on the motor speeds and 100 on "
                      "the deflection rates: penalise the joint deflections and, strongly, their "
                      "rates; R = 0.00961 on every torque (case 4-1 b for n joints)")))
    c3.caption(_("Current weighting: {weighting}").format(weighting=_(weighting_of(scenario()))))


_FULL_GROUPS = (
    (N_("Arm (Table 1, eqs. 27–28)"), ("arm.L", "arm.m", "arm.I", "arm.Lc", "arm.J", "arm.k")),
    (N_("Payload and gravity"), ("payload.mass", "environment.g")),
    (N_("Torque bounds (eqs. 11, 22, 36)"), ("bounds.tau_s", "bounds.omega_s")),
    (N_("Cost weights (eq. 9 / 31)"), ("weights.W1", "weights.W2", "weights.R", "weights.Wp",
                                   "weights.Wv")),
    (N_("Motion"), ("motion.tf", "motion.ramp", "motion.ramp_passes")),
    (N_("Solver (solve_bvp, like MATLAB's bvp4c)"), ("solver.tol", "solver.bc_tol",
                                                "solver.max_nodes", "solver.nodes")),
    (N_("Maximum-payload search (Fig. 3)"), ("search.start", "search.step", "search.accuracy")),
    (N_("Stiffness study"), ("study.k_min", "study.k_max", "study.n", "study.payload")),
)


def _resize_text(sc: Scenario, n: int) -> str:
    """What changing the number of joints of ``sc`` to ``n`` does, in words (Markdown)."""
    if n > sc.n:
        how = (_("extended to {n} entries by repeating joint {last}'s values") if n > sc.n + 1 else
               _("extended to {n} entries: joint {n} repeats joint {last}'s values")).format(n=n, last=sc.n)
    else:
        gone = (_("joint {first}") if n + 1 == sc.n else _("joints {first} … {last}")).format(
            first=n + 1, last=sc.n)
        how = ngettext("cut to {n} entry: the values of {gone} are dropped",
                       "cut to {n} entries: the values of {gone} are dropped", n).format(n=n, gone=gone)
    return (_("Every per-joint list (L, m, I, Lc, J, k, τs, ωs, R and the start and end joint angles) "
              "is {how}; W1 and W2 become {length} long the same way (the angle half and the rate half "
              "each).").format(how=how, length=2 * n)
            + (" " + _("A tip point becomes its joint angles (tip points are for two joints only).")
               if "point" in (sc.start.kind, sc.end.kind) else ""))


def _on_resize(n: int) -> None:
    sc = scenario()
    try:
        new = resized(sc, n)
    except ScenarioError as exc:
        flash("error", _("Not changed to {n} joints.").format(n=n) + " " + error_text(exc))
        return
    text = md(_resize_text(sc, n))
    set_scenario(new, edited=True)
    flash("success", ngettext("The arm has {n} joint now.", "The arm has {n} joints now.", n).format(n=n)
          + f" {text} " + _("Check the values below and Apply, or save the scenario as a preset."))


def _joints_control(sc: Scenario) -> None:
    """The number of joints, outside the form: changing it offers to resize every per-joint list."""
    what = FIELD_SPECS["arm.n"].what
    n = st.selectbox(_("number of joints n"), list(range(1, MAX_JOINTS + 1)), index=sc.n - 1,
                     key=f"{_K}w{state.version()}.full.arm.n",
                     help=_("{what}: allowed {range}. Preset key: {key}").format(
                         what=_(what), range=ltr(f"1 … {MAX_JOINTS}"), key=ltr("arm.n"))
                          + " " + _("Every per-joint list has n entries, the state weights W1, W2 have 2n."))
    if n == sc.n:
        return
    st.info(ngettext("This arm has {n} joint.", "This arm has {n} joints.", sc.n).format(n=sc.n) + " "
            + _("Changing to {n}: {what} Edits in the form below that were not applied are "
                "discarded.").format(n=n, what=md(_resize_text(sc, n))))
    st.button(ngettext("Change to {n} joint", "Change to {n} joints", n).format(n=n), on_click=_on_resize, args=(n,),
              key=f"{_K}resize.{state.version()}", type="primary")


def _full_editor() -> None:
    sc = scenario()
    _joints_control(sc)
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
                state_weights = FIELD_SPECS[key].per == "joint2"
                values[key] = field_inputs(key, sc, columns=sc.n if state_weights and sc.n > 1
                                           else None, scope="full")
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
    st.session_state.pop(DELETED, None)  # saved again: no longer "deleted, not saved"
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


PANEL_TOOLS = (N_("Edit every field"), N_("Save, reset, download"), N_("Upload a preset file"),
               N_("Rename or delete"))


@guarded(N_("scenario panel"))
def scenario_panel(expanded: bool = False) -> None:
    """Expander on every page: edit any field, save / reset / download, upload a preset, rename or
    delete one of the user's presets (:mod:`flexjoint.app.preset_tools`).

    Only the chosen tool is drawn (none until one is picked), so the panel costs a page
    almost nothing until it is used.  Guarded: an unexpected error shows a message in the
    panel's place and the page goes on.
    """
    sc = scenario()
    # keyed: the panel stays open when a notice above it (e.g. "restored from the link") goes away
    with st.expander(_("Scenario and presets: edit every field, save, download, upload, rename, delete"),
                     expanded=expanded, key=f"{_K}panel.open"):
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
        elif tool == PANEL_TOOLS[3]:
            rename_delete_tool(save_tool=PANEL_TOOLS[1])
