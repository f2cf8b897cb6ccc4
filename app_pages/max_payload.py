"""Maximum payload: the paper's search (Fig. 3), the robust feasibility limit, a direct check."""
import hashlib
import math

import pandas as pd
import streamlit as st

from flexjoint.app import editors, figures, job_widgets, router, state, text
from flexjoint.files import charts, export
from flexjoint.model.scenario import WEIGHTINGS, weighting_of, with_weighting
from flexjoint.status import Status
from flexjoint.studies.payload import PAPER_RESULTS as PAPER

router.require_router()

METHODS = {
    "paper": "Paper's algorithm (Fig. 3): raise the payload while the BVP converges",
    "robust": "Robust: the feasibility limit (payload as an unknown, certified bracket)",
    "direct": "Check with a second method: direct transcription solved by IPOPT",
}

#: Short names of the methods for the comparison table.
METHOD_NAMES = {"paper": "paper's algorithm", "robust": "robust", "direct": "direct (IPOPT)"}

st.title("Maximum payload")
st.markdown(
    "The **maximum payload** is the largest tip mass the arm can carry from the start to the "
    "end pose in the final time tf without any motor torque leaving its bounds (section 2-5 of "
    "the paper). The paper finds it with the algorithm of Fig. 3: start from a small payload, "
    "raise it by a step while the boundary value problem still converges, halve the step when "
    "it does not, and stop when the step is below the accuracy e. Case 4-2 of the paper "
    "(k = 5000 N·m/rad, constant bounds ±104 N·m) reports **11.3 kg** with least-effort "
    "weights and **11.1 kg** with least-vibration weights.")

editors.scenario_panel()
sc = state.scenario()

bounds = (f"constant bounds ±{sc.tau_s[0]:g} N·m" if sc.bounds == "constant"
          else "speed–torque bounds (eq. 36)")
st.markdown(
    f"**This search:** {text.md(sc.title)} — {sc.n} joint{'s' if sc.n > 1 else ''}, stiffness "
    f"{', '.join(f'{k:g}' for k in sc.k)} N·m/rad; "
    f"{bounds}; "
    f"tf = {sc.tf:g} s; weights: {weighting_of(sc)}. Paper's algorithm: start "
    f"{sc.search_start:g} kg, step {sc.search_step:g} kg, accuracy e = {sc.search_accuracy:g} kg, "
    f"BVP tolerance ε = {sc.tol:g} (change them in the Scenario panel).")

method = st.radio("Method", list(METHODS), format_func=METHODS.get, key="fj.payload.method")

def start():
    st.session_state.pop("fj.payload.both_result", None)
    job_widgets.start_payload_job(sc, method)


job_widgets.job_buttons("payload", "Find the maximum payload",
               "Stops after the step that is running; the best payload so far is kept.", start)
job, job_sc = job_widgets.session_job("payload")


def step_rows(steps):
    rows = []
    for s in steps:
        step = getattr(s, "step", math.nan)
        upper = getattr(s, "upper_bound", math.nan)
        rows.append({"step": s.index, "payload (kg)": s.payload,
                     "step size (kg)": step if math.isfinite(step) else None,
                     "upper bound (kg)": upper if math.isfinite(upper) else None,
                     "converged": "yes" if s.converged else "no", "mesh nodes": s.nodes,
                     "time (s)": s.wall_time, "message": s.message})
    return pd.DataFrame(rows).dropna(axis="columns", how="all")


def progress_of(job, p):
    """Fraction done (a guess from the step sizes or the bracket) and a text."""
    steps, elapsed = p.steps, p.elapsed
    method = job.options.get("method", "robust")
    if not steps:
        return 0.02, f"starting … {elapsed:.0f} s"
    last = steps[-1]
    if method == "paper":
        s0, e = job_sc.search_step, job_sc.search_accuracy
        step = last.step if math.isfinite(last.step) and last.step > 0 else s0
        frac = math.log(s0 / step) / math.log(s0 / e) if s0 > e else 1.0
        text = (f"step {last.index}: {last.payload:.3f} kg "
                f"{'converged' if last.converged else 'did not converge'}; step size "
                f"{step:.3g} kg (stops below {e:g}) — {elapsed:.0f} s")
    elif method == "robust":
        ub = getattr(last, "upper_bound", float("nan"))
        if math.isfinite(ub) and last.payload > 0:
            gap0 = max((getattr(steps[0], "upper_bound", ub) - steps[0].payload)
                       / max(steps[0].payload, 1e-9), 2e-3)
            gap = max((ub - last.payload) / last.payload, 1e-6)
            frac = math.log(gap0 / gap) / math.log(gap0 / 1e-3)
            text = (f"continuation step {last.index}: between {last.payload:.3f} and "
                    f"{ub:.3f} kg — {elapsed:.0f} s")
        else:
            frac = 0.1
            text = f"step {last.index}: {last.payload:.3f} kg — {elapsed:.0f} s"
    else:
        frac = min(0.9, elapsed / 60)
        text = f"solving the nonlinear program … {elapsed:.0f} s"
    return frac, text


def compare_methods(sc, result, status):
    """The results of every method this session ran on ``sc``, side by side with their times."""
    runs = st.session_state.setdefault("fj.payload.compare", {})
    mine = runs.setdefault(sc.canonical_toml, {})
    lo = result.details.get("lower_bound") if result.details else None
    hi = result.details.get("upper_bound") if result.details else None
    mine[result.method] = {
        "maximum payload (kg)": f"{result.payload:.4f}" if math.isfinite(result.payload) else "—",
        "certified bracket (kg)": f"[{lo:.4f}, {hi:.4f}]" if lo is not None and hi is not None else "—",
        "time (s)": f"{result.wall_time:.2f}",
        "steps": str(len(result.history)) if result.history else "—",
        "status": str(status.value if hasattr(status, "value") else status),
    }
    order = [m for m in METHODS if m in mine]
    st.subheader("The methods side by side")
    table = pd.DataFrame({m: mine[m] for m in order})
    table.columns = [METHOD_NAMES[m] for m in order]
    st.table(table)
    missing = [METHOD_NAMES[m] for m in METHODS if m not in mine]
    if missing:
        st.caption("Choose another Method above and run it to add it here: " + ", ".join(missing) + ".")


if job is not None:
    st.header("Search")
    st.caption(f"Method: {METHODS.get(job.options.get('method'), '')}")
    outcome = job_widgets.follow_job(job, progress_of, step_rows, "search")
    result = outcome.value
    found = result.payload
    if outcome.status is Status.CANCELLED:
        st.warning(f"Stopped. Best payload so far: **{found:.3f} kg**.")
    elif outcome.status is Status.BUDGET:
        st.warning(f"The time budget ran out. Best payload so far: **{found:.3f} kg**.")
    st.header("Result")
    m1, m2, m3, m4 = st.columns(4)
    stopped = outcome.status in (Status.CANCELLED, Status.BUDGET)
    have = result.success or (stopped and math.isfinite(found) and found > 0)
    paper_arm = result.success and job_sc.n == 2  # the paper's numbers are of two joints
    weighting = weighting_of(job_sc)
    m1.metric("best payload so far" if stopped else "maximum payload found",
              f"{found:.2f} kg" if have else "none",
              # the difference to the paper's value of this weighting sits under our number
              delta=(f"{found - PAPER[weighting]:+.2f} kg against the paper"
                     if paper_arm and weighting in PAPER else None),
              delta_color="off", help=f"method: {result.method}; {result.wall_time:.1f} s")
    m2.metric("paper, least effort", f"{PAPER['least effort']} kg")
    m3.metric("paper, least vibration", f"{PAPER['least vibration']} kg")
    m4.metric("search time", f"{result.wall_time:.1f} s",
              help=f"{len(result.history)} steps")
    compare_methods(job_sc, result, outcome.status)
    st.markdown(f"**Why it stopped:** {text.md(result.message)}")
    numbers = {k: v for k, v in (result.details or {}).items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if numbers:
        st.caption("Details: " + text.md(", ".join(f"{k} = {v:.6g}" for k, v in numbers.items())))
    if job_sc.n != 2:
        st.caption(f"Your arm has {job_sc.n} joint{'s' if job_sc.n > 1 else ''}; the paper's case 4-2 "
                   "is of two joints (k = 5000 N·m/rad, constant bounds), so its numbers are not "
                   "directly comparable.")
    elif job_sc.k != (5000.0, 5000.0) or job_sc.bounds != "constant":
        st.caption("Your scenario is not the paper's case 4-2 (k = 5000 N·m/rad, constant "
                   "bounds), so its numbers are not directly comparable.")
    st.info(
        "**One number for both weightings.** Whether a torque history inside the bounds "
        "exists that carries the payload does not depend on the weights of the cost: the "
        "weights only choose *which* admissible motion is the optimum. So the true maximum is "
        "the same for least effort and least vibration. The paper's two values (11.3 and "
        "11.1 kg) come from where its indirect search stopped converging: near the limit the "
        "boundary value problem gets hard, and harder with the vibration weights. Compare the "
        "paper's algorithm with the robust search and the direct method here.")

    st.subheader("Search history")
    history = figures.chart_specs(f"history|{job.key}", lambda: {"history": charts.search_history(
        result, {f"{k} (paper)": v for k, v in PAPER.items()})})
    figures.show_chart(history["history"], "payload_search", "fig.search")
    figures.download("CSV: search steps", lambda: export.table_csv(result.table()),
                f"payload_search_{result.method}.csv", "text/csv", key="csv.search")

    st.header("Trajectories at the maximum (Figs. 9–11)")
    if result.solution is not None and result.solution.t.size:
        st.caption(f"The trajectory the {result.method} search ended on "
                   f"({result.solution.payload:.3f} kg).")
    default = math.floor(max(found, 0.0) * 100) / 100 if result.success else job_sc.payload
    c1, c2 = st.columns([1, 2])
    payload = c1.number_input("payload for both weightings (kg)", value=float(default),
                              step=0.05, format="%g", key=f"fj.payload.at.{job.key[-12:]}",
                              help="Solves least effort and least vibration at this payload. "
                                   "Right at the limit a solve may not converge: try a little "
                                   "less.")
    if c2.button("Solve both weightings at this payload", key="fj.payload.both"):
        try:
            base = job_sc.replace(payload=payload)
        except Exception as exc:  # a ScenarioError naming payload.mass
            text.show_error(exc)
        else:
            scen = {name: with_weighting(base, name) for name in WEIGHTINGS}
            with st.spinner("Solving both weightings …"):
                sols = job_widgets.solve_many(scen)
            token = hashlib.sha256("".join(s.canonical_toml for s in scen.values())
                                   .encode()).hexdigest()
            st.session_state["fj.payload.both_result"] = {"cases": sols, "token": token,
                                                   "payload": payload}
    both = st.session_state.get("fj.payload.both_result")
    cases = {}
    if both is not None:
        for label, solved in both["cases"].items():
            job_widgets.show_status(f"{label} at {both['payload']:g} kg", solved)
        cases = {f"{k}, {both['payload']:g} kg": v for k, v in job_widgets.shown(both["cases"]).items()}
        token = both["token"]
    elif result.solution is not None and result.solution.t.size:
        cases = {f"{result.method} search, {result.solution.payload:.2f} kg": result.solution}
        token = f"search|{job.key}"
    if cases:
        n = charts.joints_of(cases)

        def build():
            out = {}
            for j in range(1, n + 1):
                out[f"deflection_{j}"] = charts.time_series(cases, "deflection", j, figure="")
                out[f"torque_{j}"] = charts.torque(cases, j, figure="")
                out[f"motor_speed_{j}"] = charts.time_series(cases, "motor_speed", j, figure="")
            return out

        specs = figures.chart_specs(token, build)
        for name, title in (("torque", "Torques and bounds"), ("deflection", "Joint deflections"),
                            ("motor_speed", "Motor speeds")):
            figures.chart_pair(specs, name, "max_payload_", title, joints=n)
        cols = st.columns(len(cases))
        for i, (label, sol) in enumerate(cases.items()):
            with cols[i]:
                figures.download(f"CSV: {label}", lambda sol=sol: export.solution_csv(sol),
                            f"max_payload_{i + 1}.csv", "text/csv", key=f"csv.mp.{i}")
else:
    st.info("Choose a method and press **Find the maximum payload**. The paper's algorithm "
            "and the robust search take from a few seconds to a few minutes; you can stop "
            "them at any time. For the paper's numbers pick the preset 'Case 4-2'.")
