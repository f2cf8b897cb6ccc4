"""Sweeps and maps: any one or two scenario keys over a grid, and the workspace load-capacity map."""
import math

import streamlit as st

from flexjoint.app import editors, fields, figures, job_widgets, jobs, router, state, text
from flexjoint.app.i18n import N_, _, chart_text, labelled, ltr, ngettext
from flexjoint.files import charts, export
from flexjoint.model.scenario import FIELD_SPECS
from flexjoint.status import Status
from flexjoint.studies.sweep import METRIC_LABELS, METRICS, plan_sweep, sweep_keys
from flexjoint.studies.workspace import MAX_GRID, map_grid

router.require_router()
K = state.KEY + "sweeps."

st.title(_("Sweeps and maps"))
st.markdown(_(
    "The paper asks one question at one point. Here the same question is asked over a grid: "
    "**a sweep** varies one or two scenario keys (a per-joint key such as the stiffness `arm.k` alike on "
    "both joints) and computes at every point the **maximum payload** (robust search, optionally checked by "
    "the direct method) or, at the scenario's payload, the **cost**, **peak deflection**, **RMS vibration** "
    "or **peak torque**; **the workspace map** finds the maximum payload in tf from the start pose to every "
    "end point of a grid over the reachable workspace. Finished points are kept, so running a sweep again, "
    "or with more points, computes only the new ones."))

editors.scenario_panel()
sc = state.scenario()

MODES = (N_("Sweep of one or two keys"), N_("Workspace load-capacity map"))
mode = st.radio(_("What"), MODES, horizontal=True, key=K + "mode", format_func=labelled(MODES, key=K + "mode"))
keys = sweep_keys()


def _spec_help(key):
    spec = FIELD_SPECS[key]
    what = _(spec.what)
    if spec.size:
        what = (_("{what} (both joints alike)") if sc.n == 2 else _("{what} (every joint alike)")).format(what=what)
    return f"{what}: {text.allowed_text(spec.range_text())}"


def _current(key):
    v = sc.to_toml_dict()
    for part in key.split("."):
        v = v[part]
    return float(v[0] if isinstance(v, list) else v)


def axis_inputs(which, default_key):
    key = st.selectbox(_("first key") if which == "first" else _("second key"), keys,
                       index=keys.index(default_key), key=K + which + ".key",
                       help=_("a dotted scenario key, as in the Scenario panel and --set"))
    st.caption(_spec_help(key))
    now = _current(key)
    c1, c2, c3 = st.columns(3)
    # text fields read as the editors' number fields are (a decimal comma, Persian digits; what is not
    # one number is refused naming the key): the browser's number input took "2,5" for 25
    lo = c1.text_input(_("from"), value=fields.shown(round(0.8 * now, 6)), key=K + which + f".lo.{key}")
    hi = c2.text_input(_("to"), value=fields.shown(round(1.2 * now, 6)), key=K + which + f".hi.{key}")
    n = c3.slider(_("points"), min_value=1, max_value=30, value=5, step=1, key=K + which + f".n.{key}")
    spec = FIELD_SPECS[key.split("[")[0]]
    try:
        return key, f"{fields.read_number(lo, key, spec)}:{fields.read_number(hi, key, spec)}:{int(n)}"
    except fields.NumberTextError as exc:
        return key, exc


options = None
if mode.startswith("Sweep"):
    left, right = st.columns(2)
    with left:
        key, values = axis_inputs("first", "motion.tf")
    with right:
        two = st.checkbox(_("a second key (a 2-D grid, drawn as a heatmap)"), key=K + "two")
        key2 = values2 = None
        if two:
            key2, values2 = axis_inputs("second", "arm.k")
    c1, c2, c3 = st.columns(3)
    metric = c1.selectbox(_("per point"), list(METRICS), key=K + "metric",
                          format_func=labelled(METRICS, lambda m: _(METRIC_LABELS[METRICS[m]]), key=K + "metric"))
    log = c2.checkbox(_("log spacing"), key=K + "log",
                      help=_("values spaced evenly in log(value); from and to > 0"))
    direct = c3.checkbox(_("check by the direct method"), key=K + "direct", disabled=metric != "max-payload",
                         help=_("also the direct transcription's maximum (IPOPT) at every point"))
    try:
        for typed in (values, values2):
            if isinstance(typed, fields.NumberTextError):
                raise typed
        _plan, axes, _shape = plan_sweep(sc, key, values, key2, values2, log=log)
        problem = None
    except ValueError as exc:
        problem = text.error_message(exc) if hasattr(exc, "field") else text.md(exc)
    if problem:
        st.error(problem)
    else:
        n_points = math.prod(len(a) for a in axes)
        st.caption(_("{n} points:").format(n=n_points) + " " + "; ".join(
            ltr(f"{k} = {', '.join(f'{v:.4g}' for v in a)}") for k, a in zip([key, key2], axes)))
        options = dict(mode="sweep", key=key, values=values, key2=key2, values2=values2, metric=metric,
                       log=log, check_direct=bool(direct and metric == "max-payload"))
elif sc.n != 2:
    st.info(ngettext("The workspace map needs the end points as tip points, which are solved by inverse "
                     "kinematics for two joints only; this arm has {n} joint. Sweep a key instead (e.g. "
                     "motion.tf or arm.k), or pick a two-joint preset.",
                     "The workspace map needs the end points as tip points, which are solved by inverse "
                     "kinematics for two joints only; this arm has {n} joints. Sweep a key instead (e.g. "
                     "motion.tf or arm.k), or pick a two-joint preset.", sc.n).format(n=sc.n))
else:
    c1, c2 = st.columns(2)
    grid = c1.slider(_("grid points per side"), 3, min(MAX_GRID, 41), 15, key=K + "grid")
    elbow = c2.radio(_("elbow branch of the end poses"), ("down", "up"), horizontal=True, key=K + "elbow",
                     index=0 if sc.end.elbow == "down" else 1, format_func=labelled(["down", "up"], key=K + "elbow"))
    xs, _ys = map_grid(sc, grid)
    st.caption(_("{grid} end points from {low} to {high}; start pose and {tf} from the scenario; points "
                 "outside the reach are marked unreachable.").format(
        grid=ltr(f"{grid} × {grid}"), low=ltr(f"x, y = {xs[0]:g}"), high=ltr(f"{xs[-1]:g} m"),
        tf=ltr(f"tf = {sc.tf:g} s")))
    options = dict(mode="map", grid=int(grid), elbow=elbow)

# The cluster is the operator's choice (FLEXJOINT_SCHEDULER), never an address a visitor types.
cluster = jobs.operator_scheduler()
if cluster and st.checkbox(_("Run on this server's Dask cluster"), key=K + "cluster",
                           help=_("The points run on the Dask cluster this server's operator set up, "
                                  "instead of one of the server's workers.")) and options is not None:
    options["scheduler"] = cluster


def start():
    job = job_widgets.runner().submit("sweep", sc, owner=state.session_id(), **options)
    st.session_state[state.KEY + "job.sweep"] = job
    st.session_state[state.KEY + "job.sweep.scenario"] = sc
    return job


if options is not None:
    job_widgets.job_buttons("sweep", _("Run"),
                            _("Stops after the points that are running; finished points are kept."), start)
job, job_sc = job_widgets.session_job("sweep")


def point_rows(points):
    keys = ("x", "y") if job.options.get("mode") == "map" else [k for k in (job.options.get("key"),
                                                                           job.options.get("key2")) if k]
    rows = []
    for p in sorted(points, key=lambda p: p.index):
        row = {charts.key_title(k, _): v for k, v in zip(keys, p.values)}
        row.update({_("max payload (kg)"): p.max_payload, _("cost"): p.cost,
                    _("peak deflection (rad)"): p.peak_deflection, _("RMS vibration"): p.vibration_rms,
                    _("peak torque (N·m)"): p.peak_torque, _("status"): _(str(p.state)),
                    _("cached"): p.cached, _("time (s)"): p.wall_time,
                    _("message"): text.message_text(p.message, markdown=False)})
        rows.append(row)
    return figures.table(rows)


if job is None:
    st.info(_("Press **Run**. Each point is a maximum-payload search (about 0.3 s) or one solve; the points "
              "run one after another on one of the server's workers, or on the server's Dask cluster when "
              "one is set up."))
    st.stop()

st.header(_("Progress"))


def progress_of(job, p):
    total = p.total or 1
    return p.done / total, _("{done} of {total} points — {seconds}").format(
        done=p.done, total=total, seconds=ltr(f"{p.elapsed:.0f} s"))


outcome = job_widgets.follow_job(job, progress_of, point_rows, N_("sweep"))
result = outcome.value
if outcome.status.stopped:
    st.warning(_("{why}: {done} of {total} points finished.").format(
        why=_("Stopped") if outcome.status is Status.CANCELLED else _("The time budget ran out"),
        done=len(result.points), total=result.details.get("total", "?")))
st.caption(text.message_text(result.message))

st.header(_("Results"))
token = f"sweep|{job.key}|{len(result.points)}|{outcome.status}"
if result.kind == "map":
    specs = figures.chart_specs(token, lambda: {"map": charts.workspace_map(result, tr=chart_text)})
    figures.show_chart(specs["map"], "workspace_load_capacity_map", "fig.sweeps.map")
elif len(result.keys) == 1:
    specs = figures.chart_specs(token, lambda: {"line": charts.sweep_line(result, tr=chart_text)})
    figures.show_chart(specs["line"], "sweep", "fig.sweeps.line")
else:
    specs = figures.chart_specs(token, lambda: {"heat": charts.sweep_heatmap(result, tr=chart_text)})
    figures.show_chart(specs["heat"], "sweep_heatmap", "fig.sweeps.heat")
st.dataframe(point_rows(result.points), width="stretch", hide_index=True)
figures.download(_("CSV: one row per point"), lambda: export.table_csv(result.table()),
                 "workspace_map.csv" if result.kind == "map" else "sweep.csv", "text/csv", key="csv.sweeps")
st.caption(_("CSV: the key values (a map: the end point x, y in m), payloads in kg, deflection in rad, torque "
             "in N·m; status 'unreachable' for end points the arm cannot reach."))
