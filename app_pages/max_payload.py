"""Maximum payload: the paper's search (Fig. 3), the robust feasibility limit, a direct check."""
import hashlib
import math

import pandas as pd
import streamlit as st

from flexjoint.app import editors, fields, figures, i18n, job_widgets, router, state, text
from flexjoint.app.i18n import N_, _, chart_text, labelled, ltr, ngettext
from flexjoint.files import charts, export
from flexjoint.model.scenario import WEIGHTINGS, weighting_of, with_weighting
from flexjoint.status import Status
from flexjoint.studies.payload import PAPER_RESULTS as PAPER

router.require_router()

METHODS = {
    "paper": N_("Paper's algorithm (Fig. 3): raise the payload while the BVP converges"),
    "robust": N_("Robust: the feasibility limit (payload as an unknown, certified bracket)"),
    "direct": N_("Check with a second method: direct transcription solved by IPOPT"),
}

#: Short names of the methods for the comparison table.
METHOD_NAMES = {"paper": N_("paper's algorithm"), "robust": N_("robust"), "direct": N_("direct (IPOPT)")}

st.title(_("Maximum payload"))
st.markdown(_(
    "The **maximum payload** is the largest tip mass the arm can carry from the start to the "
    "end pose in the final time tf without any motor torque leaving its bounds (section 2-5 of "
    "the paper). The paper finds it with the algorithm of Fig. 3: start from a small payload, "
    "raise it by a step while the boundary value problem still converges, halve the step when "
    "it does not, and stop when the step is below the accuracy e. Case 4-2 of the paper "
    "(k = 5000 N·m/rad, constant bounds ±104 N·m) reports **11.3 kg** with least-effort "
    "weights and **11.1 kg** with least-vibration weights."))

editors.scenario_panel()
sc = state.scenario()

bounds = (_("constant bounds {tau}").format(tau=ltr(f"±{sc.tau_s[0]:g} N·m")) if sc.bounds == "constant"
          else _("speed–torque bounds (eq. 36)"))
st.markdown(_(
    "**This search:** {title} — {joints}, stiffness {k}; {bounds}; {tf}; weights: {weighting}. Paper's "
    "algorithm: start {start}, step {step}, accuracy {accuracy}, BVP tolerance {tol} (change them "
    "in the Scenario panel).").format(
    title=text.md(_(sc.title)), joints=ngettext("{n} joint", "{n} joints", sc.n).format(n=sc.n),
    k=ltr(f"{', '.join(f'{k:g}' for k in sc.k)} N·m/rad"), bounds=bounds,
    tf=ltr(f"tf = {sc.tf:g} s"), weighting=_(weighting_of(sc)), start=ltr(f"{sc.search_start:g} kg"),
    step=ltr(f"{sc.search_step:g} kg"), accuracy=ltr(f"e = {sc.search_accuracy:g} kg"),
    tol=ltr(f"ε = {sc.tol:g}")))

method = st.radio(_("Method"), list(METHODS), format_func=labelled(METHODS, lambda m: _(METHODS[m]), key="fj.payload.method"),
                  key="fj.payload.method")

def start():
    st.session_state.pop("fj.payload.both_result", None)
    job_widgets.start_payload_job(sc, method)


job_widgets.job_buttons("payload", _("Find the maximum payload"),
               _("Stops after the step that is running; the best payload so far is kept."), start)
job, job_sc = job_widgets.session_job("payload")


def step_rows(steps):
    rows = []
    for s in steps:
        step = getattr(s, "step", math.nan)
        upper = getattr(s, "upper_bound", math.nan)
        rows.append({_("step"): s.index, _("payload (kg)"): s.payload,
                     _("step size (kg)"): step if math.isfinite(step) else None,
                     _("upper bound (kg)"): upper if math.isfinite(upper) else None,
                     _("converged"): _("yes") if s.converged else _("no"), _("mesh nodes"): s.nodes,
                     _("time (s)"): s.wall_time, _("message"): text.message_text(s.message, markdown=False)})
    return pd.DataFrame(rows).dropna(axis="columns", how="all")


def progress_of(job, p):
    """Fraction done (a guess from the step sizes or the bracket) and a text."""
    steps, elapsed = p.steps, p.elapsed
    method = job.options.get("method", "robust")
    if not steps:
        return 0.02, _("starting … {seconds}").format(seconds=ltr(f"{elapsed:.0f} s"))
    last = steps[-1]
    if method == "paper":
        frac, text = job_widgets.paper_search_progress(steps, job_sc, elapsed)
    elif method == "robust":
        ub = getattr(last, "upper_bound", float("nan"))
        if math.isfinite(ub) and last.payload > 0:
            gap0 = max((getattr(steps[0], "upper_bound", ub) - steps[0].payload)
                       / max(steps[0].payload, 1e-9), 2e-3)
            gap = max((ub - last.payload) / last.payload, 1e-6)
            frac = math.log(gap0 / gap) / math.log(gap0 / 1e-3)
            text = _("continuation step {index}: between {low} and {high} — {seconds}").format(
                index=last.index, low=ltr(f"{last.payload:.3f}"), high=ltr(f"{ub:.3f} kg"),
                seconds=ltr(f"{elapsed:.0f} s"))
        else:
            frac = 0.1
            text = _("step {index}: {payload} — {seconds}").format(
                index=last.index, payload=ltr(f"{last.payload:.3f} kg"), seconds=ltr(f"{elapsed:.0f} s"))
    else:
        frac = min(0.9, elapsed / 60)
        text = _("solving the nonlinear program … {seconds}").format(seconds=ltr(f"{elapsed:.0f} s"))
    return frac, text


def compare_methods(sc, result, status):
    """The results of every method this session ran on ``sc``, side by side with their times."""
    runs = st.session_state.setdefault("fj.payload.compare", {})
    mine = runs.setdefault(sc.canonical_toml, {})
    lo = result.details.get("lower_bound") if result.details else None
    hi = result.details.get("upper_bound") if result.details else None
    mine[result.method] = {
        N_("maximum payload (kg)"): f"{result.payload:.4f}" if math.isfinite(result.payload) else "—",
        N_("certified bracket (kg)"): f"[{lo:.4f}, {hi:.4f}]" if lo is not None and hi is not None else "—",
        N_("time (s)"): f"{result.wall_time:.2f}",
        N_("steps"): str(len(result.history)) if result.history else "—",
        N_("status"): str(status.value if hasattr(status, "value") else status),
    }
    order = [m for m in METHODS if m in mine]
    st.subheader(_("The methods side by side"))
    # kept in English in the session, shown in the session's language
    table = pd.DataFrame({_(METHOD_NAMES[m]): {_(k): (_(v) if k == "status" else v) for k, v in mine[m].items()}
                          for m in order})
    st.table(table)
    missing = [_(METHOD_NAMES[m]) for m in METHODS if m not in mine]
    if missing:
        st.caption(_("Choose another Method above and run it to add it here: {methods}.").format(
            methods=("، " if i18n.is_rtl() else ", ").join(missing)))


if job is not None:
    st.header(_("Search"))
    st.caption(_("Method: {method}").format(method=_(METHODS.get(job.options.get("method"), ""))))
    outcome = job_widgets.follow_job(job, progress_of, step_rows, N_("search"))
    result = outcome.value
    found = result.payload
    if outcome.status is Status.CANCELLED:
        st.warning(_("Stopped. Best payload so far: **{payload}**.").format(payload=ltr(f"{found:.3f} kg")))
    elif outcome.status is Status.BUDGET:
        st.warning(_("The time budget ran out. Best payload so far: **{payload}**.").format(
            payload=ltr(f"{found:.3f} kg")))
    st.header(_("Result"))
    m1, m2, m3, m4 = st.columns(4)
    stopped = outcome.status in (Status.CANCELLED, Status.BUDGET)
    have = result.success or (stopped and math.isfinite(found) and found > 0)
    paper_arm = result.success and job_sc.n == 2  # the paper's numbers are of two joints
    weighting = weighting_of(job_sc)
    m1.metric(_("best payload so far") if stopped else _("maximum payload found"),
              f"{found:.2f} kg" if have else _("none"),
              # the difference to the paper's value of this weighting sits under our number
              delta=(_("{difference} against the paper").format(difference=f"{found - PAPER[weighting]:+.2f} kg")
                     if paper_arm and weighting in PAPER else None),
              delta_color="off", help=_("method: {method}; {seconds}").format(
                  method=_(result.method), seconds=ltr(f"{result.wall_time:.1f} s")))
    m2.metric(_("paper, least effort"), f"{PAPER['least effort']} kg")
    m3.metric(_("paper, least vibration"), f"{PAPER['least vibration']} kg")
    m4.metric(_("search time"), f"{result.wall_time:.1f} s",
              help=_("{n} steps").format(n=len(result.history)))
    compare_methods(job_sc, result, outcome.status)
    st.markdown(_("**Why it stopped:** {message}").format(message=text.message_text(result.message)))
    numbers = {k: v for k, v in (result.details or {}).items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if numbers:
        st.caption(_("Details: ") + i18n.ltr(text.md(", ".join(f"{k} = {v:.6g}" for k, v in numbers.items()))))
    if job_sc.n != 2:
        st.caption(ngettext("Your arm has {n} joint; the paper's case 4-2 is of two joints (k = 5000 "
                            "N·m/rad, constant bounds), so its numbers are not directly comparable.",
                            "Your arm has {n} joints; the paper's case 4-2 is of two joints (k = 5000 "
                            "N·m/rad, constant bounds), so its numbers are not directly comparable.",
                            job_sc.n).format(n=job_sc.n))
    elif job_sc.k != (5000.0, 5000.0) or job_sc.bounds != "constant":
        st.caption(_("Your scenario is not the paper's case 4-2 (k = 5000 N·m/rad, constant "
                     "bounds), so its numbers are not directly comparable."))
    st.info(_(
        "**One number for both weightings.** Whether a torque history inside the bounds "
        "exists that carries the payload does not depend on the weights of the cost: the "
        "weights only choose *which* admissible motion is the optimum. So the true maximum is "
        "the same for least effort and least vibration. The paper's two values (11.3 and "
        "11.1 kg) come from where its indirect search stopped converging: near the limit the "
        "boundary value problem gets hard, and harder with the vibration weights. Compare the "
        "paper's algorithm with the robust search and the direct method here."))

    st.subheader(_("Search history"))
    history = figures.chart_specs(f"history|{job.key}", lambda: {"history": charts.search_history(
        result, {chart_text(_("{weighting} (paper)").format(weighting=_(k))): v for k, v in PAPER.items()},
        tr=chart_text)})
    figures.show_chart(history["history"], "payload_search", "fig.search")
    figures.download(_("CSV: search steps"), lambda: export.table_csv(result.table()),
                f"payload_search_{result.method}.csv", "text/csv", key="csv.search")

    st.header(_("Trajectories at the maximum (Figs. 9–11)"))
    if result.solution is not None and result.solution.t.size:
        st.caption(_("The trajectory the {method} search ended on ({payload}).").format(
            method=_(result.method), payload=ltr(f"{result.solution.payload:.3f} kg")))
    default = math.floor(max(found, 0.0) * 100) / 100 if result.success else job_sc.payload
    c1, c2 = st.columns([1, 2])
    # a text field read by the editors' rule ("2,5" is 2.5; a letter is refused, naming payload.mass)
    typed = c1.text_input(_("payload for both weightings (kg)"), value=fields.shown(default),
                          key=f"fj.payload.at.{job.key[-12:]}",
                          help=_("Solves least effort and least vibration at this payload. "
                                 "Right at the limit a solve may not converge: try a little "
                                 "less."))
    if c2.button(_("Solve both weightings at this payload"), key="fj.payload.both"):
        try:
            payload = fields.read_inputs({"payload.mass": typed})["payload.mass"]
            base = job_sc.replace(payload=payload)
        except Exception as exc:  # a ScenarioError naming payload.mass
            text.show_error(exc)
        else:
            scen = {name: with_weighting(base, name) for name in WEIGHTINGS}
            with st.spinner(_("Solving both weightings …")):
                sols = job_widgets.solve_many(scen)
            token = hashlib.sha256("".join(s.canonical_toml for s in scen.values())
                                   .encode()).hexdigest()
            st.session_state["fj.payload.both_result"] = {"cases": sols, "token": token,
                                                   "payload": payload}
    both = st.session_state.get("fj.payload.both_result")
    cases = {}
    if both is not None:
        for label, solved in both["cases"].items():
            job_widgets.show_status(_("{label} at {payload}").format(
                label=_(label), payload=ltr(f"{both['payload']:g} kg")), solved)
        cases = {i18n.rtl(_("{label}, {payload}").format(label=_(k), payload=ltr(f"{both['payload']:g} kg"))): v
                 for k, v in job_widgets.shown(both["cases"]).items()}
        token = both["token"]
    elif result.solution is not None and result.solution.t.size:
        cases = {i18n.rtl(_("{method} search, {payload}").format(
            method=_(result.method), payload=ltr(f"{result.solution.payload:.2f} kg"))): result.solution}
        token = f"search|{job.key}"
    if cases:
        n = charts.joints_of(cases)

        def build():
            out = {}
            for j in range(1, n + 1):
                out[f"deflection_{j}"] = charts.time_series(cases, "deflection", j, figure="", tr=chart_text)
                out[f"torque_{j}"] = charts.torque(cases, j, figure="", tr=chart_text)
                out[f"motor_speed_{j}"] = charts.time_series(cases, "motor_speed", j, figure="",
                                                             tr=chart_text)
            return out

        specs = figures.chart_specs(token, build)
        for name, title in (("torque", N_("Torques and bounds")), ("deflection", N_("Joint deflections")),
                            ("motor_speed", N_("Motor speeds"))):
            figures.chart_pair(specs, name, "max_payload_", _(title), joints=n)
        cols = st.columns(len(cases))
        for i, (label, sol) in enumerate(cases.items()):
            with cols[i]:
                figures.download(_("CSV: {label}").format(label=label), lambda sol=sol: export.solution_csv(sol),
                            f"max_payload_{i + 1}.csv", "text/csv", key=f"csv.mp.{i}")
else:
    st.info(_("Choose a method and press **Find the maximum payload**. The paper's algorithm "
              "and the robust search take from a few seconds to a few minutes; you can stop "
              "them at any time. For the paper's numbers pick the preset 'Case 4-2'."))
