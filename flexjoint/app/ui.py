"""Shared Streamlit helpers of the Flexjoint app: session scenario, sidebar, editors, charts
with exports, cached resources and background jobs.

This is the only module of the package that imports Streamlit; the numerical modules never
do.  Pages call these helpers and one function of the package each; no numerics here.

Session state (keys start with ``fj.``):

``fj.scenario``  the current :class:`~flexjoint.model.scenario.Scenario`, shared by all pages;
``fj.preset``    name of the preset it came from; ``fj.edited`` whether it was edited since;
``fj.version``   bumped whenever the scenario is replaced, so editor widgets re-read it;
``fj.flash``     messages to show once after the next rerun.

Heavy work runs only on a button, in worker processes: the server's
:class:`~flexjoint.app.jobs.JobRunner` (held with ``st.cache_resource``), so that one long solve
does not freeze the pages of other sessions; identical jobs (same scenario up to its
``[meta]`` texts) are computed once and shared, and the runner's memory of jobs is bounded.
Charts are serialised once per result (``st.cache_resource`` with ``max_entries``).
"""
from __future__ import annotations

import json
import logging
import math
import os
import threading
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import streamlit as st

from flexjoint.files import export
from flexjoint.app.jobs import Job, JobRunner
from flexjoint.files.presets import (DEFAULT_PRESET, list_presets, load_preset, save_preset,
                      scenario_from_toml_bytes, scenario_to_toml)
from flexjoint.model.scenario import FIELD_SPECS, Scenario, ScenarioError

__all__ = [
    "WEIGHTINGS", "md", "require_router", "init", "scenario", "set_scenario", "sidebar",
    "show_flash", "flash", "scenario_panel", "quick_editor", "weighting_buttons",
    "weighting_of", "with_weighting", "show_error", "show_chart", "chart_pair", "chart_specs",
    "download", "runner", "warm_up", "solve_key", "Solved", "solve_cached", "solve_many",
    "show_status", "shown", "HINTS",
    "derivation", "derivation_rows", "costate_differences", "derivation_tex", "start_payload_job",
    "start_study_job", "session_job", "stop_job", "job_buttons", "follow_job",
]

# ------------------------------------------------------------------ settings
#: Seconds one single solve may take before it stops (status 5, "time budget").
SOLVE_BUDGET = float(os.environ.get("FLEXJOINT_SOLVE_BUDGET", "120"))
#: Seconds one payload search may take.
PAYLOAD_BUDGET = float(os.environ.get("FLEXJOINT_PAYLOAD_BUDGET", "600"))
#: Seconds per solve inside a stiffness study.
STUDY_BUDGET = float(os.environ.get("FLEXJOINT_STUDY_BUDGET", "300"))

#: The paper's two weightings (case 4-1): least effort, least vibration (eq. 9 / 31).
WEIGHTINGS: dict[str, dict[str, tuple[float, ...]]] = {
    "least effort": {"W1": (0.0, 0.0, 0.0, 0.0), "W2": (0.0, 0.0, 0.0, 0.0)},
    "least vibration": {"W1": (1.0, 1.0, 1.0, 1.0), "W2": (1.0, 1.0, 100.0, 100.0)},
}

_K = "fj."
_APP_DIR = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------ text safety
_MD_SPECIAL = set("\\`*_{}[]()<>#+-.!|~$:=")


def md(text: Any) -> str:
    """Escape user or file text for ``st.markdown`` & co., so it shows literally.

    Every Markdown special character (and ``$`` for LaTeX, ``:`` for emoji shortcodes) gets
    a backslash; control characters become spaces.  HTML is never enabled anywhere.
    """
    out = []
    for ch in str(text):
        if ch in _MD_SPECIAL:
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("  \n")
        elif ord(ch) < 32 or 0x7F <= ord(ch) < 0xA0:
            out.append(" ")
        else:
            out.append(ch)
    return "".join(out)


def show_error(exc: BaseException, where: Any = None, prefix: str = "") -> None:
    """Show a :class:`ScenarioError` (field named in bold) or another error, without traceback."""
    target = where if where is not None else st
    if isinstance(exc, ScenarioError):
        target.error(f"{md(prefix)}**{md(exc.field)}**: {md(exc)}")
    else:
        target.error(f"{md(prefix)}{md(type(exc).__name__)}: {md(exc)}")


# ------------------------------------------------------------------ routing
def require_router() -> None:
    """Make sure a page runs under ``app.py``'s router (first line of every page).

    Streamlit treats an app with a ``pages/`` folder as an old-style multipage app until
    ``st.navigation`` has run once in the process: a fresh server's first visitor of a page
    URL would get that page alone, without the router's sidebar and shared scenario.  In
    that case this runs ``app.py`` in its place (which switches the process to
    ``st.navigation`` and runs the page under it) and stops the bare run.
    """
    from streamlit.runtime.pages_manager import PagesManager
    if not PagesManager.uses_pages_directory:
        return
    PagesManager.uses_pages_directory = False
    run_router()
    st.stop()


# ------------------------------------------------------------------ session scenario
def init() -> None:
    """Create the session's scenario (the default preset) on first use."""
    ss = st.session_state
    if _K + "session" not in ss:
        ss[_K + "session"] = uuid.uuid4().hex
    if _K + "scenario" not in ss:
        try:
            sc = load_preset(DEFAULT_PRESET)
        except ScenarioError:
            sc = Scenario()
        ss[_K + "scenario"] = sc
        ss[_K + "preset"] = sc.name
        ss[_K + "edited"] = False
        ss[_K + "version"] = 0
        ss[_K + "flash"] = []
        ss[_K + "preset_picker"] = sc.name


def scenario() -> Scenario:
    """The session's current scenario."""
    init()
    return st.session_state[_K + "scenario"]


def set_scenario(sc: Scenario, *, preset: str | None = None, edited: bool = True) -> None:
    """Replace the session's scenario; editors re-read it on the next run."""
    ss = st.session_state
    ss[_K + "scenario"] = sc
    if preset is not None:
        ss[_K + "preset"] = preset
    ss[_K + "edited"] = edited
    ss[_K + "version"] = ss.get(_K + "version", 0) + 1


def _version() -> int:
    return st.session_state.get(_K + "version", 0)


def flash(kind: str, text: str) -> None:
    """Queue a message (already-safe Markdown) to show once at the top of the next run."""
    st.session_state.setdefault(_K + "flash", []).append((kind, text))


def show_flash() -> None:
    """Show and forget the queued messages."""
    for kind, text in st.session_state.get(_K + "flash", []):
        getattr(st, kind, st.info)(text)
    st.session_state[_K + "flash"] = []


def weighting_of(sc: Scenario) -> str:
    """"least effort", "least vibration" or "custom weights" (W1, W2 of eq. 9 / 31)."""
    for name, w in WEIGHTINGS.items():
        if tuple(sc.W1) == w["W1"] and tuple(sc.W2) == w["W2"]:
            return name
    return "custom weights"


def with_weighting(sc: Scenario, name: str) -> Scenario:
    """The same scenario with the paper's least-effort or least-vibration weights."""
    return sc.replace(**WEIGHTINGS[name])


# ------------------------------------------------------------------ sidebar
def _preset_title(rows: Sequence[tuple[str, str, bool]]) -> dict[str, str]:
    return {n: (t if shipped else f"{t} (yours)") for n, t, shipped in rows}


def _load(name: str | None) -> bool:
    """Make the saved preset ``name`` the session's scenario; flash why not if it fails."""
    if not name:
        return False
    try:
        sc = load_preset(name)
    except ScenarioError as exc:
        flash("error", f"**{md(exc.field)}**: {md(exc)}")
        return False
    set_scenario(sc, preset=name, edited=False)
    return True


def _on_pick() -> None:
    _load(st.session_state.get(_K + "preset_picker"))


def _fmt(x: float) -> str:
    return f"{x:g}"


def _pair(v: Sequence[float]) -> str:
    return ", ".join(_fmt(a) for a in v)


def _endpoint_text(ep: Any, joints: tuple[float, float]) -> str:
    deg = ", ".join(f"{math.degrees(a):.1f}°" for a in joints)
    if ep.kind == "point":
        return f"tip ({_pair(ep.point)}) m, elbow {ep.elbow} → θ = ({deg})"
    return f"θ = ({deg})"


def key_values(sc: Scenario) -> list[tuple[str, str]]:
    """The scenario's key values as (name, value with unit) rows for the sidebar."""
    w = weighting_of(sc)
    if w == "custom weights":
        weights = f"custom: W1 = ({_pair(sc.W1)}), W2 = ({_pair(sc.W2)})"
    else:
        weights = w
    bounds = (f"speed–torque line (eq. 36), τs = {_pair(sc.tau_s)} N·m, "
              f"ωs = {_pair(sc.omega_s)} rad/s" if sc.bounds == "speed"
              else f"constant ±τs = ±{_pair(sc.tau_s)} N·m")
    return [
        ("payload", f"{_fmt(sc.payload)} kg"),
        ("stiffness k1, k2", f"{_pair(sc.k)} N·m/rad"),
        ("torque bounds", bounds),
        ("weights", f"{weights}; R = ({_pair(sc.R)})"),
        ("final time tf", f"{_fmt(sc.tf)} s"),
        ("ramps (eq. 24)", "off" if sc.ramp == 0 else f"{_fmt(sc.ramp)} s"),
        ("gravity", "horizontal plane (g = 0)" if sc.g == 0 else f"g = {_fmt(sc.g)} m/s²"),
        ("start", _endpoint_text(sc.start, sc.start_joints())),
        ("end", _endpoint_text(sc.end, sc.end_joints())),
    ]


def sidebar() -> None:
    """Preset picker and the current scenario's key values (every page)."""
    init()
    ss = st.session_state
    rows = list_presets()
    titles = _preset_title(rows)
    names = [n for n, _, _ in rows]
    current = ss.get(_K + "preset")
    if current not in names and current is not None:
        names.append(current)
        titles[current] = f"{current} (not on disk)"
    if ss.get(_K + "preset_picker") not in names:
        ss[_K + "preset_picker"] = current if current in names else names[0]
    with st.sidebar:
        st.selectbox("Preset", names, key=_K + "preset_picker",
                     format_func=lambda n: titles.get(n, n),
                     on_change=_on_pick,
                     help="Shipped presets are the paper's cases; yours are saved in your presets "
                          "folder. Edit and save in the 'Scenario and presets' panel of any page.")
        sc = scenario()
        state = "edited, not saved" if ss.get(_K + "edited") else "as saved"
        st.markdown(f"**Current scenario** ({state})  \n{md(sc.title)}")
        lines = "\n".join(f"- **{name}**: {md(value)}" for name, value in key_values(sc))
        st.markdown(lines)
        st.caption("Salehi & Nikoobin, optimal trajectories of a flexible-joint arm. "
                   "Angles in degrees on screen, radians in CSV files.")


# ------------------------------------------------------------------ editor widgets
_STEPS = {
    "arm.L": 0.1, "arm.m": 0.5, "arm.I": 0.01, "arm.Lc": 0.05, "arm.J": 0.1, "arm.k": 1000.0,
    "payload.mass": 0.5, "environment.g": 0.5, "bounds.tau_s": 1.0, "bounds.omega_s": 0.1,
    "weights.W1": 1.0, "weights.W2": 1.0, "weights.R": 0.001, "weights.Wp": 1.0,
    "weights.Wv": 1.0, "motion.tf": 0.1, "motion.ramp": 0.01, "solver.tol": 1e-4,
    "solver.bc_tol": 1e-7, "solver.max_nodes": 1000, "solver.nodes": 10, "search.start": 0.5,
    "search.step": 0.5, "search.accuracy": 0.01, "study.k_min": 100.0, "study.k_max": 1000.0,
    "study.n": 1, "study.payload": 0.5,
}
_ATTR = {"arm.L": "L", "arm.m": "m", "arm.I": "I", "arm.Lc": "Lc", "arm.J": "J", "arm.k": "k",
         "payload.mass": "payload", "environment.g": "g", "bounds.tau_s": "tau_s",
         "bounds.omega_s": "omega_s", "weights.W1": "W1", "weights.W2": "W2", "weights.R": "R",
         "weights.Wp": "Wp", "weights.Wv": "Wv", "motion.tf": "tf", "motion.ramp": "ramp",
         "solver.tol": "tol", "solver.bc_tol": "bc_tol", "solver.max_nodes": "max_nodes",
         "solver.nodes": "nodes", "search.start": "search_start", "search.step": "search_step",
         "search.accuracy": "search_accuracy", "study.k_min": "study_k_min",
         "study.k_max": "study_k_max", "study.n": "study_n", "study.payload": "study_payload"}


_WEIGHT_LABELS = {
    "weights.W1": ["w1 on x1", "w3 on x3", "w5 on x5", "w7 on x7"],
    "weights.W2": ["w2 on x2", "w4 on x4", "w6 on x6", "w8 on x8"],
    "weights.R": ["r1 on u1", "r2 on u2"],
}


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
    value = getattr(sc, _ATTR[key])
    unit = f" ({spec.unit})" if spec.unit else ""
    help_text = f"{spec.what}: allowed {spec.range_text()}. Preset key: {key}"
    base = f"{_K}w{_version()}.{scope}.{key}"
    if not spec.size:
        return _number_widget(f"{spec.what}{unit}", value, key, spec, help_text, base)
    labels = _element_labels(key)
    cols = st.columns(columns or spec.size)
    out = []
    for i, (label, v) in enumerate(zip(labels, value)):
        with cols[i % len(cols)]:
            text = (f"{key.split('.')[1]}: {label}" if key in _WEIGHT_LABELS
                    else f"{spec.what}, {label}{unit}")
            out.append(_number_widget(text, v, key, spec, f"{help_text}[{i}]", f"{base}[{i}]"))
    return out


def endpoint_inputs(which: str, sc: Scenario, scope: str = "quick") -> dict[str, Any]:
    """Start or end pose: given as joint angles (deg) or as a tip point (m) with an elbow branch."""
    ep = getattr(sc, which)
    joints = getattr(sc, f"{which}_joints")()
    prefix = f"{_K}w{_version()}.{scope}.motion.{which}"
    st.markdown(f"**{'Start' if which == 'start' else 'End'} pose** (at rest, eq. 37)")
    kind = st.radio("given as", ["joints", "point"], index=0 if ep.kind == "joints" else 1,
                    key=prefix + ".kind", horizontal=True,
                    format_func=lambda k: "joint angles" if k == "joints" else "tip point",
                    help="Joint angles θ1 (link 1 from the x axis) and θ3 (link 2 relative to "
                         "link 1), or a tip position solved by inverse kinematics.")
    c1, c2 = st.columns(2)
    deg = ep.joints_deg if ep.joints_deg is not None else tuple(math.degrees(a) for a in joints)
    if ep.point is not None:
        point = ep.point
    else:
        from flexjoint.model.kinematics import tip_position
        tip = tip_position(joints[0], joints[1], sc.L)
        point = (round(float(tip[0]), 4), round(float(tip[1]), 4))
    help_j = "joint angle in degrees, allowed −360 … 360. Used when 'given as' is joint angles."
    help_p = "tip position in m, must be reachable. Used when 'given as' is tip point."
    with c1:
        th1 = st.number_input("θ1 (deg)", value=float(deg[0]), step=5.0, format="%g",
                              key=prefix + ".th1", help=help_j)
        px = st.number_input("tip x (m)", value=float(point[0]), step=0.05, format="%g",
                             key=prefix + ".px", help=help_p)
    with c2:
        th3 = st.number_input("θ3 (deg)", value=float(deg[1]), step=5.0, format="%g",
                              key=prefix + ".th3", help=help_j)
        py = st.number_input("tip y (m)", value=float(point[1]), step=0.05, format="%g",
                             key=prefix + ".py", help=help_p)
    elbow = st.radio("elbow branch (for a tip point)", ["down", "up"],
                     index=0 if ep.elbow == "down" else 1, key=prefix + ".elbow", horizontal=True,
                     help="down: θ3 ≤ 0 as in the paper's case; up: θ3 ≥ 0")
    if kind == "joints":
        return {"kind": "joints", "joints_deg": [th1, th3], "elbow": elbow}
    return {"kind": "point", "point": [px, py], "elbow": elbow}


def _apply(values: Mapping[str, Any], where: Any = None) -> Scenario | None:
    """Validate edits against the current scenario; store and return it, or show the error."""
    try:
        sc = scenario().with_values(values)
    except ScenarioError as exc:
        show_error(exc, where, prefix="Not applied (nothing was solved or saved). ")
        return None
    if sc != scenario():
        set_scenario(sc, edited=True)
    return sc


QUICK_KEYS = ("payload.mass", "arm.k", "weights.W1", "weights.W2", "weights.R", "motion.tf",
              "motion.ramp")


def quick_editor(submit_label: str = "Solve") -> tuple[bool, Scenario | None]:
    """The single-solve editor (a form: nothing runs while typing).

    Returns ``(submitted, scenario)``: ``scenario`` is the validated new scenario, or None if
    the form was not submitted or a value was refused (the error is shown).
    """
    sc = scenario()
    with st.form(f"{_K}quick.{_version()}", border=True):
        c1, c2, c3 = st.columns([1, 1, 1])
        values: dict[str, Any] = {}
        with c1:
            values["payload.mass"] = field_inputs("payload.mass", sc)
            values["arm.k"] = field_inputs("arm.k", sc)
            values["motion.tf"] = field_inputs("motion.tf", sc)
            values["motion.ramp"] = field_inputs("motion.ramp", sc)
            values["bounds.kind"] = st.selectbox(
                "torque bounds", ["speed", "constant"], index=0 if sc.bounds == "speed" else 1,
                key=f"{_K}w{_version()}.bounds.kind",
                format_func=lambda k: ("speed–torque line of the motor (eq. 36)" if k == "speed"
                                       else "constant ±τs (eq. 22)"))
        with c2:
            values["weights.W1"] = field_inputs("weights.W1", sc, columns=2)
            values["weights.W2"] = field_inputs("weights.W2", sc, columns=2)
            values["weights.R"] = field_inputs("weights.R", sc, columns=2)
        with c3:
            values["motion.start"] = endpoint_inputs("start", sc)
            values["motion.end"] = endpoint_inputs("end", sc)
        b1, b2, _ = st.columns([1, 1, 3])
        solve_now = b1.form_submit_button(submit_label, type="primary")
        apply_only = b2.form_submit_button("Apply without solving")
    if not (solve_now or apply_only):
        return False, None
    new = _apply(values)
    return bool(solve_now and new is not None), new


def _set_weighting(name: str) -> None:
    set_scenario(with_weighting(scenario(), name), edited=True)


def weighting_buttons() -> None:
    """Two buttons filling in the paper's weightings (case 4-1 a / b)."""
    c1, c2, c3 = st.columns([1, 1, 2])
    c1.button("Least-effort weights (W = 0)", on_click=_set_weighting, args=("least effort",),
              key=f"{_K}wt.effort")
    c2.button("Least-vibration weights", on_click=_set_weighting, args=("least vibration",),
              key=f"{_K}wt.vibration",
              help="W1 = diag(1, 1, 1, 1), W2 = diag(1, 1, 100, 100): penalise the joint "
                   "deflections and, strongly, their rates (case 4-1 b)")
    c3.caption(f"Current weighting: {weighting_of(scenario())}")


_FULL_GROUPS = (
    ("Arm (Table 1, eqs. 27–28)", ("arm.L", "arm.m", "arm.I", "arm.Lc", "arm.J", "arm.k")),
    ("Payload and gravity", ("payload.mass", "environment.g")),
    ("Torque bounds (eqs. 11, 22, 36)", ("bounds.tau_s", "bounds.omega_s")),
    ("Cost weights (eq. 9 / 31)", ("weights.W1", "weights.W2", "weights.R", "weights.Wp",
                                   "weights.Wv")),
    ("Motion", ("motion.tf", "motion.ramp")),
    ("Solver (solve_bvp, like MATLAB's bvp4c)", ("solver.tol", "solver.bc_tol",
                                                "solver.max_nodes", "solver.nodes")),
    ("Maximum-payload search (Fig. 3)", ("search.start", "search.step", "search.accuracy")),
    ("Stiffness study", ("study.k_min", "study.k_max", "study.n", "study.payload")),
)


def _full_editor() -> None:
    sc = scenario()
    with st.form(f"{_K}full.{_version()}", border=False):
        values: dict[str, Any] = {}
        values["meta.title"] = st.text_input("title", value=sc.title, max_chars=200,
                                             key=f"{_K}w{_version()}.meta.title")
        values["meta.description"] = st.text_area("description", value=sc.description,
                                                  max_chars=5000, height=80,
                                                  key=f"{_K}w{_version()}.meta.description")
        for title, keys in _FULL_GROUPS:
            st.markdown(f"**{title}**")
            for key in keys:
                size = FIELD_SPECS[key].size
                values[key] = field_inputs(key, sc, columns=2 if size == 4 else None,
                                           scope="full")
            if title.startswith("Torque bounds"):
                values["bounds.kind"] = st.selectbox(
                    "bound type", ["speed", "constant"], index=0 if sc.bounds == "speed" else 1,
                    key=f"{_K}w{_version()}.full.bounds.kind",
                    format_func=lambda k: ("speed–torque line (eq. 36)" if k == "speed"
                                           else "constant ±τs"))
            if title == "Motion":
                c1, c2 = st.columns(2)
                with c1:
                    values["motion.start"] = endpoint_inputs("start", sc, scope="full")
                with c2:
                    values["motion.end"] = endpoint_inputs("end", sc, scope="full")
        applied = st.form_submit_button("Apply", type="primary")
    if applied and _apply(values) is not None:
        flash("success", "Scenario updated.")
        st.rerun()


def _save(name: str) -> None:
    try:
        path = save_preset(scenario(), name)
    except ScenarioError as exc:
        flash("error", f"Not saved. **{md(exc.field)}**: {md(exc)}")
        return
    except OSError as exc:
        flash("error", f"Not saved: the presets folder could not be written ({md(exc.strerror)}).")
        return
    sc = scenario().replace(name=name)
    set_scenario(sc, preset=name, edited=False)
    st.session_state[_K + "preset_picker"] = name
    flash("success", f"Saved as preset **{md(name)}** ({md(path.name)} in your presets folder).")


def _on_save() -> None:
    _save(str(st.session_state.get(f"{_K}save_name", "")).strip())


def _on_reset() -> None:
    name = st.session_state.get(_K + "preset")
    if _load(name):
        flash("info", f"Back to the saved values of preset **{md(name)}**.")


def apply_upload(data: bytes) -> bool:
    """Replace the scenario by an uploaded preset file; show why it is refused otherwise."""
    try:
        sc = scenario_from_toml_bytes(data)
    except ScenarioError as exc:
        flash("error", f"Upload refused (nothing changed). **{md(exc.field)}**: {md(exc)}")
        return False
    set_scenario(sc, edited=True)
    flash("success", f"Loaded **{md(sc.title)}** from the file (not saved yet: use 'Save as').")
    return True


PANEL_TOOLS = ("Edit every field", "Save, reset, download", "Upload a preset file")


def scenario_panel(expanded: bool = False) -> None:
    """Expander on every page: edit any field, save / reset / download, upload a preset.

    Only the chosen tool is drawn (none until one is picked), so the panel costs a page
    almost nothing until it is used.
    """
    sc = scenario()
    with st.expander("Scenario and presets: edit every field, save, download, upload",
                     expanded=expanded):
        tool = st.radio("Tool", PANEL_TOOLS, index=None, horizontal=True, key=f"{_K}panel.tool",
                        label_visibility="collapsed")
        if tool == PANEL_TOOLS[0]:
            st.caption("Every value of the scenario with its unit; hover over ? for its allowed "
                       "range. 'Apply' checks them all and names any value it refuses.")
            _full_editor()
        elif tool == PANEL_TOOLS[1]:
            st.text_input("Save as preset name", key=f"{_K}save_name",
                          placeholder="e.g. my_case_5kg",
                          help="1 to 64 characters from a–z, 0–9, _ and -, starting with a letter "
                               "or digit. Shipped presets cannot be overwritten.")
            with st.container(horizontal=True):
                st.button("Save as new preset", on_click=_on_save, key=f"{_K}save",
                          type="primary")
                st.button("Reset to saved values", on_click=_on_reset, key=f"{_K}reset",
                          help="Reload the preset this scenario came from.")
                download("Download scenario (TOML)", lambda: export.scenario_toml(sc),
                         f"{sc.name}.toml", "application/toml", key=f"{_K}dl.toml")
        elif tool == PANEL_TOOLS[2]:
            up = st.file_uploader("Preset file (.toml, at most 1 MiB)", type=["toml"],
                                  key=f"{_K}upload.{_version()}",
                                  help="The file is read as TOML and checked field by field; "
                                       "it is not saved until you choose 'Save as new preset'.")
            if up is not None:
                if apply_upload(up.getvalue()):
                    st.rerun()
                show_flash()


# ------------------------------------------------------------------ charts and downloads
def download(label: str, data: Callable[[], bytes] | bytes, file_name: str, mime: str,
             key: str, icon: str | None = None) -> None:
    """A download button; a callable ``data`` is produced only when clicked (no rerun)."""
    st.download_button(label, data=data, file_name=file_name, mime=mime, key=key,
                        on_click="ignore", icon=icon)


def _spec_json(chart: Any) -> str:
    if isinstance(chart, str):
        return chart
    return json.dumps(chart if isinstance(chart, dict) else chart.to_dict())


@dataclass(frozen=True)
class ChartSpec:
    """A chart ready to show: full Vega-Lite JSON (for exports), the spec without its data
    and the data sets as Arrow IPC bytes (what Streamlit sends to the browser)."""

    text: str
    light: str
    datasets: dict


def prepare_chart(chart: Any) -> ChartSpec:
    """Serialise a chart once: later reruns only copy bytes (no Altair validation)."""
    from streamlit import dataframe_util
    text = _spec_json(chart)
    spec = json.loads(text)
    datasets = {name: dataframe_util.convert_anything_to_arrow_bytes(values)
                for name, values in spec.pop("datasets", {}).items()}
    return ChartSpec(text=text, light=json.dumps(spec), datasets=datasets)


def show_chart(chart: Any, name: str, key: str) -> None:
    """Render a chart (Altair chart, spec dict/JSON or :class:`ChartSpec`) with PNG / SVG
    download buttons.

    The files are rendered server-side by :mod:`flexjoint.files.export` only when a button is
    clicked.
    """
    prepared = chart if isinstance(chart, ChartSpec) else prepare_chart(chart)
    spec = json.loads(prepared.light)
    if prepared.datasets:
        spec["datasets"] = dict(prepared.datasets)
    stretch = spec.get("width") == "container"
    st.vega_lite_chart(spec=spec, theme=None, width="stretch" if stretch else "content",
                       key=f"{key}.chart")
    text = prepared.text
    with st.container(horizontal=True, gap="small"):
        download("PNG", lambda: export.chart_png(text), f"{name}.png", "image/png",
                 key=f"{key}.png")
        download("SVG", lambda: export.chart_svg(text), f"{name}.svg", "image/svg+xml",
                 key=f"{key}.svg")


def chart_pair(specs: Mapping[str, Any], name: str, file_prefix: str, title: str,
               caption: str = "") -> None:
    """Joint 1 and joint 2 of one figure side by side (``specs[name_1]``, ``specs[name_2]``)."""
    st.subheader(title)
    if caption:
        st.caption(caption)
    for joint, column in zip((1, 2), st.columns(2)):
        with column:
            show_chart(specs[f"{name}_{joint}"], f"{file_prefix}{name}_joint{joint}",
                       f"fig.{file_prefix}{name}.{joint}")


@st.cache_resource(max_entries=48, show_spinner=False)
def _specs(token: str, _build: Callable[[], dict[str, Any]]) -> dict[str, ChartSpec]:
    return {name: prepare_chart(chart) for name, chart in _build().items()}


def chart_specs(token: str, build: Callable[[], dict[str, Any]]) -> dict[str, ChartSpec]:
    """A set of charts serialised once per ``token`` and shared by sessions.

    Building and validating Altair charts costs tens of ms each; the cached form makes a
    rerun cheap.  ``token`` must identify the data (e.g. the solve keys).
    """
    return _specs(token, build)


# ------------------------------------------------------------------ cached resources
@st.cache_resource(show_spinner="Loading the compiled model …")
def kernels() -> Any:
    """The generated NumPy kernels, compiled once per server process."""
    from flexjoint.model.kernels import kernels as build
    return build()


@st.cache_resource(show_spinner="Deriving the model with sympy (a few seconds, once) …")
def derivation() -> Any:
    """The sympy derivation, once per server process."""
    from flexjoint.model.derivation import derive
    return derive()


@st.cache_resource(max_entries=8, show_spinner="Writing the equations …")
def derivation_rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    """``derive().equations(gravity, bounds)`` rows, cached per option pair."""
    return derivation().equations(gravity=gravity, bounds=bounds)


@st.cache_resource(max_entries=4, show_spinner="Comparing the exact costate equations with "
                                                "the printed eq. 33 …")
def costate_differences(gravity: bool) -> dict[int, bool]:
    """:func:`flexjoint.model.derivation.costate_differences` (costate 9..16 -> whether the exact
    line differs from the printed eq. 33), once per server process and option."""
    derivation()  # with its own spinner, if it is not derived yet
    from flexjoint.model.derivation import costate_differences as compare
    return compare(gravity)


def derivation_tex(rows: Sequence[tuple[str, str, str]], *, gravity: bool, bounds: str,
                   differs: Mapping[int, bool]) -> bytes:
    """The whole derivation (``derivation_rows``: compact and expanded forms) as a LaTeX
    document, UTF-8 (runs when the download is clicked, outside the page's script)."""
    return export.derivation_tex(rows, gravity=gravity, bounds=bounds, differs=differs).encode("utf-8")


# ------------------------------------------------------------------ background work
@st.cache_resource(show_spinner=False)
def runner() -> JobRunner:
    """The server's :class:`~flexjoint.app.jobs.JobRunner`: worker processes shared by every
    session (single solves in one pool, searches and studies in another); identical jobs
    are computed once and shared."""
    return JobRunner(budgets={"solve": SOLVE_BUDGET, "max_payload": PAYLOAD_BUDGET,
                              "stiffness": STUDY_BUDGET})


def warm_up() -> None:
    """Start the worker processes, and derive the model for the derivation page's default view,
    in the background (cheap after the first call)."""
    runner().warm_up()
    _derive_in_background()


_DERIVE_THREAD = "flexjoint-derivation"


@st.cache_resource(show_spinner=False)
def _derive_in_background() -> threading.Thread:
    """Once per server process: a thread that fills the derivation page's caches for its default
    view (horizontal plane, speed–torque line) — about 9 s of sympy that the first visitor of that
    page would otherwise wait for.  A page that asks meanwhile waits for the same computation
    (``st.cache_resource`` computes each entry once)."""
    def work() -> None:
        try:
            derivation_rows(False, "speed")
            costate_differences(False)
        except Exception:  # noqa: BLE001 - the page computes it itself, with its own message
            pass

    # the cached functions ask for a session's context, which this thread has not: Streamlit's
    # warning about that says nothing useful in the server log
    logging.getLogger("streamlit.runtime.scriptrunner_utils.script_run_context").addFilter(
        lambda record: record.threadName != _DERIVE_THREAD)
    thread = threading.Thread(target=work, name=_DERIVE_THREAD, daemon=True)
    thread.start()
    return thread


def _session_id() -> str:
    init()
    return st.session_state[_K + "session"]


def solve_key(sc: Scenario) -> str:
    """A scenario's identity for caches: its TOML text without the descriptive ``[meta]``."""
    return scenario_to_toml(sc.replace(name="custom", title="", description=""))


@dataclass
class Solved:
    """A single solve as the pages show it: the :class:`~flexjoint.solvers.solve.Solution` (or None
    when the worker failed) and the job's plain-language message."""

    solution: Any
    status: str
    message: str


def solve_many(scenarios: Mapping[str, Scenario]) -> dict[str, Solved]:
    """Solve several scenarios on the workers (in parallel) and wait for all of them."""
    jobs = {label: runner().submit("solve", solve_key(sc), owner=_session_id())
            for label, sc in scenarios.items()}
    out = {}
    for label, job in jobs.items():
        res = job.result()
        out[label] = Solved(res.value, res.status, res.message)
    return out


def direct_check(sc: Scenario) -> Solved:
    """The paper's problem of ``sc`` (no ramps) by direct transcription, on a worker
    (:func:`flexjoint.solvers.direct.optimal_direct`, 200 intervals); identical scenarios are shared."""
    res = runner().submit("direct_check", solve_key(sc), owner=_session_id(), intervals=200).result()
    return Solved(res.value, res.status, res.message)


#: What to try when a solve does not converge, by :data:`flexjoint.solvers.solve.STATUS_MESSAGES` status.
HINTS = {
    1: "Try a smaller payload, a longer final time, a looser solver tolerance, or a larger "
       "mesh cap (solver.max_nodes in the Scenario panel).",
    2: "Try a smaller payload or a longer final time: the torques are on their bounds too long.",
    3: "Loosen solver.tol in the Scenario panel.",
    4: "Try a smaller payload, a longer final time or a smaller step between start and end.",
    5: "The solve took too long. Try a looser tolerance or a smaller payload; when many people "
       "solve at once, try again in a minute.",
    6: "Loosen solver.bc_tol or raise solver.max_nodes in the Scenario panel.",
}


def show_status(label: str, solved: Solved) -> None:
    """One line per solve: converged (green), not converged with a hint (yellow), failed."""
    sol = solved.solution
    if sol is None:
        st.error(f"**{md(label)}**: {md(solved.message)}")
    elif sol.success:
        st.success(f"**{md(label)}**: {md(sol.message)}.")
    else:
        last = (" The curves below are the solver's last iterate, not an optimum."
                if sol.t.size else "")
        st.warning(f"**{md(label)}**: {md(sol.message)}. {HINTS.get(sol.status, '')}{last}")


def shown(solved: Mapping[str, Solved]) -> dict[str, Any]:
    """The solutions that have time series to plot, by label."""
    return {label: s.solution for label, s in solved.items()
            if s.solution is not None and s.solution.t.size}


def solve_cached(sc: Scenario) -> Solved:
    """Solve one scenario on the workers (shared with every session that asks the same)."""
    return solve_many({"": sc})[""]


def start_payload_job(sc: Scenario, method: str) -> Job:
    """Start (or join) the maximum-payload search of ``sc`` by ``method`` on the workers."""
    job = runner().submit("max_payload", solve_key(sc), owner=_session_id(), method=method)
    st.session_state[_K + "job.payload"] = job
    st.session_state[_K + "job.payload.scenario"] = sc
    return job


def start_study_job(sc: Scenario) -> Job:
    """Start (or join) the stiffness study of ``sc`` on the workers."""
    job = runner().submit("stiffness", solve_key(sc), owner=_session_id())
    st.session_state[_K + "job.study"] = job
    st.session_state[_K + "job.study.scenario"] = sc
    return job


def session_job(kind: str) -> tuple[Job | None, Scenario | None]:
    """The job this session started last for ``kind`` ("payload" or "study") and the
    scenario it runs on (the session's scenario may have changed since)."""
    return (st.session_state.get(f"{_K}job.{kind}"),
            st.session_state.get(f"{_K}job.{kind}.scenario"))


def stop_job(job: Job) -> bool:
    """This session stops watching; the job is cancelled if nobody else watches it.

    Returns what ``job.cancel`` returns: whether a stop was requested.  If not (the job had
    already finished, or other sessions still watch it), the session forgets the job, so that
    its page does not keep showing a job it no longer follows.
    """
    stopped = job.cancel(_session_id())
    if not stopped:
        ss = st.session_state
        for kind in ("payload", "study"):
            if ss.get(f"{_K}job.{kind}") is job:
                del ss[f"{_K}job.{kind}"]
                ss.pop(f"{_K}job.{kind}.scenario", None)
    return stopped


def job_buttons(kind: str, run_label: str, stop_help: str, start: Callable[[], Any]) -> None:
    """Run and Stop buttons of a background job.

    Run calls ``start`` (which starts or joins the job) and reruns, so that Stop is enabled
    at once; Stop detaches this session and cancels the job if nobody else watches it.
    """
    job, _ = session_job(kind)
    running = job is not None and not job.done() and not job.cancel_requested
    with st.container(horizontal=True):
        run = st.button(run_label, type="primary", disabled=running, key=f"{_K}{kind}.run")
        stop = st.button("Stop", disabled=not running, key=f"{_K}{kind}.stop", help=stop_help)
    if run:
        start()
        st.rerun()
    if stop and job is not None:
        stop_job(job)
        st.rerun()


def follow_job(job: Job, progress: Callable[[Job, Any], tuple[float, str]],
               table: Callable[[Sequence], Any], what: str) -> Any:
    """Progress of a background job, then its :class:`~flexjoint.app.jobs.JobResult`.

    While the job runs, a fragment refreshes the progress bar and the step table every
    half second in the browser without rerunning the page (the buttons stay usable), and the
    page stops drawing here; when the job ends the fragment reruns the whole page.  A job
    that produced nothing (``value`` None) is reported as "The ``what`` failed: …" and the
    page stops; otherwise the result is returned.
    """
    if job.done():
        res = job.result(0)
        p = job.progress
        st.progress(1.0, text=f"finished after {p.elapsed:.{1 if p.elapsed < 10 else 0}f} s — {res.status}")
        if p.steps:
            st.dataframe(table(p.steps), width="stretch", hide_index=True)
        if res.value is None:
            st.error(f"The {md(what)} failed: {md(res.message)}")
            st.stop()
        return res

    @st.fragment(run_every=0.5)
    def live() -> None:
        if job.done():
            st.rerun(scope="app")
        p = job.progress
        if p.state == "queued":
            st.progress(0.0, text=f"waiting for a free worker … {p.elapsed:.0f} s")
        else:
            fraction, text = progress(job, p)
            if not math.isfinite(fraction):  # e.g. a first search step that did not converge
                fraction = 0.02
            st.progress(min(max(fraction, 0.02), 0.99), text=text)
        if job.cancel_requested:
            st.info("Stopping after the step that is running …")
        if p.steps:
            st.dataframe(table(p.steps), width="stretch", hide_index=True)

    live()
    st.stop()


# ------------------------------------------------------------------ the router (app.py)
PAGES = (
    ("pages/home.py", "Home", None),
    ("pages/derivation.py", "Model derivation", "derivation"),
    ("pages/single_solve.py", "Single solve", "single_solve"),
    ("pages/max_payload.py", "Maximum payload", "max_payload"),
    ("pages/stiffness.py", "Stiffness study", "stiffness"),
)


def run_router() -> None:
    """The app: page config, ``st.navigation`` over :data:`PAGES`, shared sidebar, the page."""
    st.set_page_config(page_title="Flexjoint — flexible-joint arm", page_icon="🦾", layout="wide",
                       initial_sidebar_state="expanded")
    pages = [st.Page(str(_APP_DIR / path), title=title, default=url is None,
                     **({"url_path": url} if url else {})) for path, title, url in PAGES]
    page = st.navigation(pages, position="sidebar")
    init()
    warm_up()
    sidebar()
    show_flash()
    page.run()
