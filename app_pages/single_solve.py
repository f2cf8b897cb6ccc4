"""Single solve: edit the scenario, solve the optimal-control problem, see the paper's figures."""
import hashlib
import math

import pandas as pd
import streamlit as st

from flexjoint.app import arm_view, certificate_view, editors, figures, i18n, job_widgets, link, live_view, pins, router, state, text
from flexjoint.app.i18n import _, chart_text, ltr, ngettext
from flexjoint.files import charts, export
from flexjoint.model.layout import layout
from flexjoint.model.scenario import WEIGHTINGS, weighting_of, with_weighting
from flexjoint.solvers import direct
from flexjoint.studies import compare

router.require_router()

st.title(_("Single solve"))
n_states = 4 * state.scenario().n
intro = st.empty()
if st.toggle(_("Live mode: sliders for payload, stiffness, final time and weighting re-solve at once"),
             key=live_view.LIVE_KEY,
             help=_("For a lecture: drag a slider and the figures and the moving arm follow. The full "
                    "figures, the downloads and the editor of every field are in the normal mode.")):
    intro.markdown(_(
        "One optimal point-to-point motion: Pontryagin's conditions ({n} states, {n} costates, "
        "eqs. 29–36) solved as a boundary value problem by collocation. In live mode every move of a "
        "slider solves at once; switch it off for the editor of every field, all the figures and the "
        "downloads.").format(n=n_states))
    live_view.show_live()
    st.stop()
intro.markdown(_(
    "One optimal point-to-point motion: Pontryagin's conditions ({n} states, {n} costates, "
    "eqs. 29–36) solved as a boundary value problem by collocation. Change the values, then "
    "press **Solve** — nothing is computed while you type. Identical scenarios are solved "
    "once and shared by everyone using the app.").format(n=n_states))
editors.scenario_panel()
editors.weighting_buttons()
overlay = st.checkbox(
    _("Overlay least effort and least vibration (solves the same scenario with both weightings)"),
    key="fj.overlay",
    help=_("least effort: W1 = W2 = 0; least vibration: W1 = diag(1), W2 = diag(1, 1, 100, 100) "
           "(case 4-1 of the paper; for n joints W2 = 1 on the motor speeds and 100 on the deflection "
           "rates). Takes effect on the next Solve."))
submitted, sc = editors.quick_editor("Solve")

def cases_for(sc, overlay):
    current = weighting_of(sc)
    if not overlay:
        return {"custom weights" if current == "custom" else current: sc}
    cases = {}
    if current == "custom":
        cases["custom weights"] = sc
    for name in WEIGHTINGS:
        cases[name] = with_weighting(sc, name)
    return cases


if link.solve_requested() and not submitted and "fj.solve.result" not in st.session_state:
    submitted, sc = True, state.scenario()   # a page opened from a link shows its scenario solved
if submitted and sc is not None:
    scenarios = cases_for(sc, overlay)
    with st.spinner(ngettext("Solving {n} problem … a first solve takes from under a "
                             "second to about half a minute",
                             "Solving {n} problems … a first solve takes from under a "
                             "second to about half a minute", len(scenarios)).format(n=len(scenarios))):
        solutions = job_widgets.solve_many(scenarios)
    explanations = {}
    if any(not (s.solution is not None and s.solution.success) for s in solutions.values()):
        with st.spinner(_("The solve did not converge: finding how much this arm can carry on this motion …")):
            explanations = job_widgets.explain_failures(scenarios, solutions)
    token = hashlib.sha256("\n".join(label + "\n" + s.canonical_toml
                                     for label, s in scenarios.items()).encode()).hexdigest()
    st.session_state["fj.solve.result"] = {"cases": solutions, "token": token, "scenario": sc,
                                           "scenarios": scenarios, "explanations": explanations}

result = st.session_state.get("fj.solve.result")
if result is not None:       # a result kept: a pending Solve and the link's request are answered
    editors.solve_kept()
    link.solve_done()
if result is None:
    st.info(_("Press **Solve** to compute the optimal motion of the current scenario."))
    st.stop()

def has_first_pass(sol):
    """Whether ``sol`` has a first pass without the ramps of eq. 24 to draw."""
    return sol.first_pass is not None and bool(sol.first_pass.t.size)


def first_cases(shown, with_first_pass):
    """The cases of the time-series charts: the solutions, and their first passes without the
    ramps of eq. 24 when asked for."""
    out = {charts.case_label(label, sol.scenario, chart_text): sol for label, sol in shown.items()}
    if with_first_pass:
        for label, sol in shown.items():
            if has_first_pass(sol):
                out[i18n.rtl(_("{label}, no ramps").format(label=_(label)))] = sol.first_pass
    return out


def figure_cases(shown, plot_cases, result_token, with_first_pass, as_printed):
    """(cases of the arm, of the time series, of the tip path, the figures' token): with the pins
    drawn over by this result (the same number of joints only)."""
    shown_cases = {charts.case_label(label, sol.scenario, chart_text): sol for label, sol in shown.items()}
    plot_cases, _skipped = pins.overlay(plot_cases, next(iter(shown.values())), tr=i18n.rtl)
    path_cases, _skipped = pins.overlay(shown_cases, next(iter(shown.values())), tr=i18n.rtl)
    token = (result_token + ("|first" if with_first_pass else "") + ("|printed" if as_printed else "")
             + pins.token())
    return shown_cases, plot_cases, path_cases, token


def chart_builder(plot_cases, path_cases, shown_cases, n):
    def build():
        out = {}
        for q in ("deflection", "deflection_rate", "motor_speed", "link_angle"):
            for j in range(1, n + 1):
                out[f"{q}_{j}"] = charts.time_series_parts(plot_cases, q, j, tr=chart_text)
        for j in range(1, n + 1):
            out[f"torque_{j}"] = charts.torque_parts(plot_cases, j, tr=chart_text)
        out["workspace"] = charts.workspace_parts(path_cases, tr=chart_text)
        out["arm"] = charts.arm_scrubber_parts(shown_cases, tr=chart_text)
        return out
    return build


def prepare_figures(result):
    """Build this result's charts and moving arm (cached by their token) before the first element
    of the result is drawn: the browser then gets the whole result in one burst and lays the page
    out a few times, not once for every pause of the script (each time about 0.1-0.3 s of React
    work for the page's hundred-odd elements).  The options are those of the widgets below, as
    the session holds them; the law as printed needs a solve of its own and is left to its place."""
    if st.session_state.get("fj.as_printed"):
        return
    shown = job_widgets.shown(result["cases"])
    if not shown:
        return
    with_first_pass = bool(st.session_state.get("fj.first_pass")) and any(map(has_first_pass, shown.values()))
    shown_cases, plot_cases, path_cases, token = figure_cases(
        shown, first_cases(shown, with_first_pass), result["token"], with_first_pass, False)
    figures.chart_specs(token, chart_builder(plot_cases, path_cases, shown_cases, charts.joints_of(shown)))
    arm_view.prepare(shown_cases, token)


prepare_figures(result)
if result["scenario"] != state.scenario():
    st.caption(_("The results below are of the scenario as it was when you last pressed Solve."))

st.header(_("Result"))
for label, solved in result["cases"].items():
    job_widgets.show_status(_(label), solved)
    if label in result.get("explanations", {}):
        job_widgets.show_explanation(_(label), result["explanations"][label])
# a failed solve without a trajectory has no figures to show (and no table of NaN)
solutions = {label: s.solution for label, s in result["cases"].items()
             if s.solution is not None and s.solution.t.size}
if not solutions:
    st.stop()


def deg(x):
    return math.degrees(x)


def deflection_names(n):
    """The paper's names of the joint deflections of an arm of n joints (x5, x7 for two)."""
    return [f"x{r + 1}" for r in layout(n).deflection]


def metrics_table(solutions):
    rows = {}
    for label, sol in solutions.items():
        n = sol.scenario.n
        f = compare.summary(sol)    # the figures of merit, NaN without a trajectory
        effort = " + ".join(f"r{i} u{i}²" for i in range(1, n + 1))
        row = {
            _("converged"): _("yes") if sol.success else _("no ({status})").format(status=_(str(sol.status))),
            _("cost: total"): f["cost_total"],
            _("cost: effort {integral}").format(integral=ltr(f"½∫({effort}) dt")): f["cost_effort"],
            _("cost: states {integral}").format(integral=ltr("½∫Σ wi xi² dt")): f["cost_state"],
        }
        for name, peak in zip(deflection_names(n), f["peak_deflection"]):
            row[_("peak deflection {x} (deg)").format(x=ltr(f"|{name}|"))] = peak
        row.update({
            _("RMS vibration ({states})").format(states=ltr(f"x{2 * n + 1} … x{4 * n}")): f["vibration_rms"],
            _("peak torque {torques} (N·m)").format(torques=ltr(", ".join(f"|u{i}|" for i in range(1, n + 1)))):
                ", ".join(f"{v:.1f}" for v in f["peak_torque"]) if sol.t.size else "",
            _("boundary-condition residual"): sol.bc_residual,
            _("collocation residual (max RMS)"): sol.collocation_residual,
            _("mesh nodes"): f["nodes"],
            _("solve time (s, when first computed)"): f["wall_time"],
        })
        rows[_(label)] = row
    frame = pd.DataFrame(rows)
    # a pin of another number of joints has no value in another arm's rows: "—", not "nan"
    return frame.map(lambda v: "—" if isinstance(v, float) and math.isnan(v) else
                     f"{v:.4g}" if isinstance(v, float) else str(v))


first_label, first = next(iter(solutions.items()))
n = first.scenario.n
# the paper's arm: one row of six; more joints: the peak deflections in a row of their own
cols = st.columns(4 + n) if n <= 2 else st.columns(4) + st.columns(n)
deflection_cols, rest = (cols[1:1 + n], cols[1 + n:]) if n <= 2 else (cols[4:], cols[1:4])
cols[0].metric(_("converged"), _("yes") if first.success else _("no"),
               help=text.message_text(first.message))
if first.t.size:
    for i, (column, name, peak) in enumerate(zip(deflection_cols, deflection_names(n),
                                                 first.peak_deflection)):
        column.metric(_("peak deflection {x}").format(x=ltr(f"|{name}|")), f"{deg(peak):.3f}°",
                      help=_("joint {i}").format(i=i + 1))
    rest[0].metric(_("RMS vibration"), f"{first.vibration_rms:.3g}",
                   help=_("RMS over time of {states} together (rad and rad/s, as in the cost)").format(
                       states=ltr(f"x{2 * n + 1} … x{4 * n}")))
    rest[1].metric(_("cost (total)"), f"{first.cost['total']:.4g}",
                   help=_("effort {effort} + states {states}").format(
                       effort=f"{first.cost['effort']:.4g}", states=f"{first.cost['state']:.4g}"))
rest[2].metric(_("solve time"), f"{first.wall_time:.2f} s",
               help=_("{n} mesh nodes").format(n=first.nodes))

st.subheader(_("Compare"))
st.caption(_("Pin a result to keep it: every later solve — other values, the other weighting, live "
             "mode — is drawn over it on the charts and beside it in the table, under the label you "
             "give it."))
shown_labels = [_(label) for label in solutions]
pins.controls({label: sol for label, sol in solutions.items() if sol.success}, result["scenario"],
              "fj.solve.pins", taken=[*solutions, *shown_labels])
st.caption(_("Metrics above: **{label}**. All cases:").format(label=_(first_label)))
st.table(metrics_table(pins.with_pins(solutions, _("{label} (pinned)"))))


def vibration_note(solutions):
    """Peak versus RMS, with this result's own numbers when both weightings were solved."""
    lines = [_(
        "**Peak deflection** is the largest twist of a joint's spring at any instant: how far the link "
        "strays from where its motor puts it at the worst moment. **RMS vibration** is the root mean "
        "square over the whole motion of every deflection and deflection rate together — what the "
        "least-vibration weights W1, W2 make small, because the cost integrates their squares. The two "
        "need not fall together: an optimum may accept a few larger swings for calmer motion everywhere "
        "else, and the printed law of eq. 24 adds a torque jump that kicks the springs (see below the "
        "figures).")]
    effort, vibration = solutions.get("least effort"), solutions.get("least vibration")
    if effort is not None and vibration is not None and effort.success and vibration.success:
        names = deflection_names(effort.scenario.n)
        peaks = ", ".join(ltr(f"|{x}| {b / a - 1:+.0%}") for x, a, b in
                          zip(names, effort.peak_deflection, vibration.peak_deflection))
        lines.append(_("Here least vibration changes the RMS vibration by {rms} and the peak deflections "
                       "by {peaks}, against least effort.").format(
            rms=ltr(f"{vibration.vibration_rms / effort.vibration_rms - 1:+.0%}"), peaks=peaks))
    return "\n\n".join(lines)


with st.expander(_("Peak or RMS: what the vibration numbers say"), icon=":material/help:"):
    st.markdown(vibration_note(solutions))

st.markdown(_(
    "**Second method.** The same problem — the paper's cost, the dynamics, the rest states at "
    "both ends and the torque bounds — transcribed directly (200 Hermite–Simpson intervals) and "
    "solved by IPOPT, without costates; the multipliers of its defect constraints estimate them "
    "(drawn dashed in the costates' section). Where the two agree, the figures below are the optimum, "
    "not an artefact of one method. (The transcription has no eq. 24 ramps: with ramps it is "
    "compared with the first pass, the optimum without them.)"))
if st.button(_("Check with a second method (direct transcription, IPOPT)"), key="fj.solve.check"):
    with st.spinner(_("Solving the same problem by direct transcription …")):
        checks = {label: job_widgets.direct_check(result.get("scenarios", {}).get(label, result["scenario"]))
                  for label in solutions}
    st.session_state["fj.solve.check_result"] = {"token": result["token"], "checks": checks}
check = st.session_state.get("fj.solve.check_result")
if check is not None and check["token"] == result["token"]:
    rows = {}
    for label, checked in check["checks"].items():
        sol = solutions[label]
        ref = sol.first_pass if has_first_pass(sol) else sol
        if checked.solution is None or not checked.solution.success:
            rows[_(label)] = {_("direct method"): text.message_text(checked.message)}
            continue
        d = direct.trajectory_difference(ref, checked.solution)
        rows[_(label)] = {
            _("compared with"): _("the first pass (no ramps)") if ref is not sol else _("this solution"),
            _("cost, this method"): f"{d['cost_indirect']:.6g}",
            _("cost, direct method"): ltr(f"{d['cost_direct']:.6g} ({d['cost_rel']:+.3%})"),
            _("largest torque difference"): _("{torque} ({share} of the peak)").format(
                torque=ltr(f"{d['torque_max']:.3g} N·m"), share=ltr(f"{d['torque_rel']:.2%}")),
            _("largest state difference"): _("{share} of the peak of {state}").format(
                share=ltr(f"{d['state_rel']:.2%}"), state=ltr(d["state_worst"])),
            _("largest costate difference"): _("{share} of the peak of {state}").format(
                share=ltr(f"{d['costate_rel']:.2%}"), state=ltr(d["costate_worst"])),
            _("direct method"): text.message_text(checked.message),
        }
    st.table(pd.DataFrame(rows))

shown = job_widgets.shown(result["cases"])
if not shown:
    st.stop()
with_first_pass = False
if any(map(has_first_pass, shown.values())):
    with_first_pass = st.checkbox(
        _("Also show the first pass without the ramps of eq. 24 (its torques jump at t = 0 and tf)"),
        key="fj.first_pass")
plot_cases = first_cases(shown, with_first_pass)

# eq. 24: what the printed law (one re-solve) leaves at t1, t2, and the law as printed beside ours
ramped = {label: sol for label, sol in shown.items() if sol.ramp_passes_done}
as_printed = False
if ramped:
    with st.expander(_("The torque jump of the printed law (eq. 24)"), icon=":material/help:"):
        st.markdown(_(
            "Eq. 24 replaces the torque on [0, t1] and [t2, tf] by ramps from zero to the values of the "
            "optimal law at t1 and t2, and solves the problem again between them. The paper re-solves "
            "once. But the new solution's torque at t1 and t2 is not the value the ramps were drawn to, "
            "so the torque **jumps** there — in case 4-1 by 10–24 N·m — and each jump kicks the "
            "springs: that is why, with the law as printed, least vibration can end with a larger peak "
            "deflection than least effort. Re-solving until the ramps end where the torque goes on (the "
            "fixed point, found here with Anderson mixing) removes the jumps; the panel's *most "
            "re-solves of eq. 24* sets how many passes are allowed (1 = as printed)."))
        for label, sol in ramped.items():
            st.markdown(_("**{label}**: {passes} re-solves; the largest torque jump left at t1, t2 is "
                          "{jump}.").format(label=_(label), passes=sol.ramp_passes_done,
                                            jump=ltr(f"{sol.ramp_jump:.3g} N·m")))
        if any(sol.scenario.ramp_passes > 1 for sol in ramped.values()):
            as_printed = st.checkbox(_("Also draw the law as printed (one re-solve) on the charts"),
                                     key="fj.as_printed")
if as_printed:
    scenarios = {label: sol.scenario.replace(ramp_passes=1) for label, sol in ramped.items()
                 if sol.scenario.ramp_passes > 1}
    with st.spinner(_("Solving with the law as printed …")):
        printed = job_widgets.solve_many(scenarios)
    for label, solved in printed.items():
        if solved.solution is not None and solved.solution.t.size:
            plot_cases[i18n.rtl(_("{label}, as printed").format(label=_(label)))] = solved.solution
            st.caption(_("**{label}, as printed**: the torque jumps by {jump} at t1, t2.").format(
                label=_(label), jump=ltr(f"{solved.solution.ramp_jump:.3g} N·m")))
shown_cases, plot_cases, path_cases, token = figure_cases(shown, plot_cases, result["token"],
                                                          with_first_pass, as_printed)
n = charts.joints_of(shown)
joints = range(1, n + 1)
build = chart_builder(plot_cases, path_cases, shown_cases, n)


def direct_costates():
    """The direct check's result for the first case shown, when it is of the same problem (no ramps)."""
    label, first = next(iter(shown.items()))
    if check is None or check["token"] != result["token"] or has_first_pass(first):
        return None
    checked = check["checks"].get(label)
    ok = checked is not None and checked.solution is not None and checked.solution.success
    return checked.solution if ok and checked.solution.costate is not None else None


def build_costates():
    first = next(iter(shown.values()))
    out = {"costates": charts.costates(first, tr=chart_text)}        # the file: all in one figure
    for i in range(first.costate.shape[0]):
        out[f"costate_{i}"] = charts.costate_panel(first, i, tr=chart_text, direct=direct_costates())
    return out


specs = figures.chart_specs(token, build)


def pair(name, title, caption=""):
    figures.chart_pair(specs, name, "", title, caption, joints=n)


def names(rows):
    """The paper's names of state rows (x5, x7 for the deflections of two joints)."""
    return ", ".join(f"x{r + 1}" for r in rows)


lay = layout(n)
# the paper's figure numbers belong to its two-joint arm
fig = ((lambda number: " " + _("(Fig. {number})").format(number=number)) if n == 2 else
       (lambda number: " " + _("(as Fig. {number} for two joints)").format(number=number)))
pair("deflection", _("Joint deflections {states}").format(states=ltr(names(lay.deflection))) + fig(5),
     _("The spring twist between motor and link: what least-vibration weights reduce."))
pair("deflection_rate", _("Deflection rates {states}").format(states=ltr(names(lay.deflection_rate))) + fig(6))
pair("motor_speed", _("Motor speeds {states}").format(states=ltr(names(lay.motor_speed))) + fig(7),
     _("With speed-dependent bounds the torque limit falls as the motor speeds up (eq. 36)."))
pair("torque", _("Motor torques with their bounds") + fig(8))
pair("link_angle", _("Link angles {angles}").format(angles=ltr(", ".join(
    f"θ{2 * i + 1} = x{a + 1} + x{d + 1}" for i, (a, d) in enumerate(zip(lay.motor_angle, lay.deflection))))))

st.subheader(_("The arm, moving"))
arm_view.show_arm(shown_cases, token)

st.subheader(_("The arm and its tip path"))
left, right = st.columns(2)
with left:
    figures.show_chart(specs["arm"], "arm_pose", "fig.arm")
with right:
    figures.show_chart(specs["workspace"], "tip_path", "fig.workspace")

# the costates are drawn when their section is opened: 4n more charts would hold back the first
# paint of every solve (the browser draws each one)
costates_box = st.expander(_("Costates {states}: the price of each state").format(
    states=ltr(f"x{4 * n + 1} … x{8 * n}")), key="fj.solve.costates", on_change="rerun",
    icon=":material/show_chart:")
with costates_box:
    if costates_box.open:
        st.caption(_("Of **{label}**. The costate of a state is the sensitivity of the optimal cost to it; "
                     "the torques follow from {costates} (eq. 34).").format(
            label=_(next(iter(shown))),
            costates=ltr(names(4 * n + r for r in sorted(lay.motor_speed + lay.deflection_rate)))))
        with_direct = direct_costates()
        if with_direct is not None:
            worst = direct.costate_difference(next(iter(shown.values())), with_direct)
            st.caption(_("Dashed: the direct method's estimates, from the multipliers of its defect constraints "
                         "({intervals} intervals); the largest difference is {share} of the peak of {state}.").format(
                intervals=with_direct.intervals, share=ltr(f"{worst.max():.2%}"),
                state=ltr(f"x{4 * n + int(worst.argmax()) + 1}")))
        costate_specs = figures.chart_specs(token + ("|costates|direct" if with_direct is not None else "|costates"),
                                            build_costates)
        figures.chart_grid(costate_specs, [f"costate_{i}" for i in range(4 * n)], "fig.costates")
        st.caption(_("All the costates in one figure:"))
        figures.file_buttons(costate_specs["costates"], "costates", "fig.costates")

certificate_view.section(shown, token, n)

st.subheader(_("Downloads"))
cols = st.columns(len(shown) + 1)
for i, (label, sol) in enumerate(shown.items()):
    with cols[i]:
        figures.download(_("CSV: {label} (all time series)").format(label=_(label)), lambda sol=sol: export.solution_csv(sol),
                    f"solve_{label.replace(' ', '_')}.csv", "text/csv", key=f"csv.{i}")
if pins.pinned():
    st.caption(_("With pins:"))
    figures.download(_("CSV: comparison, every case and pin side by side (one row each)"),
                     lambda cases=pins.with_pins(shown): export.records_csv(compare.comparison_rows(cases)),
                     "comparison.csv", "text/csv", key="csv.compare")
with cols[-1]:
    figures.download(_("Scenario (TOML)"), lambda: export.scenario_toml(result["scenario"]),
                f"{result['scenario'].name}.toml", "application/toml", key="toml.solved")
st.caption(_("CSV columns: {t}; {states} and their costates; {torques} with their bounds (N·m); "
             "link angles {angles}; {positions}. Angles in radians.").format(
    t=ltr("t (s)"), states=ltr(f"x1 … x{4 * n}"), torques=ltr(", ".join(f"u{i}" for i in joints)),
    angles=ltr(", ".join(lay.link_angle_names)),
    positions=(_("tip and elbow positions (m)") if n == 2 else
               _("tip position (m)") if n == 1 else _("tip and joint positions (m)"))))
