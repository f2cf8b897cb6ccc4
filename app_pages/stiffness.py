"""Stiffness study: maximum payload and vibration against joint stiffness, rigid arm as reference."""
import math

import numpy as np
import pandas as pd
import streamlit as st

from flexjoint.app import editors, figures, job_widgets, router, state, text
from flexjoint.files import charts, export
from flexjoint.model.layout import layout
from flexjoint.model.scenario import weighting_of
from flexjoint.status import Status
from flexjoint.studies.stiffness import spring_exchange

router.require_router()

st.title("Stiffness study")
alike = "both joints alike" if state.scenario().n == 2 else "every joint alike"
st.markdown(
    f"How much does joint flexibility cost? For several joint stiffnesses k ({alike}, "
    "log-spaced) the study finds the **maximum payload** (robust search, the "
    "feasibility limit) and, at a fixed payload, the **peak deflections** and the **RMS "
    "vibration** of the optimal motion. The **rigid arm** (k → ∞, motor inertia added to the "
    "links) is the reference: as k grows the flexible arm should approach it. The paper "
    "announces this comparison but does not print it.")

editors.scenario_panel()
sc = state.scenario()
values = np.geomspace(sc.study_k_min, sc.study_k_max, sc.study_n)
st.markdown(
    f"**This study:** {sc.study_n} stiffness values from {sc.study_k_min:g} to "
    f"{sc.study_k_max:g} N·m/rad ({', '.join(f'{v:,.0f}' for v in values)}); fixed payload "
    f"{sc.study_payload:g} kg for the vibration; weights: {weighting_of(sc)}; "
    f"{'constant' if sc.bounds == 'constant' else 'speed–torque'} bounds; tf = {sc.tf:g} s. "
    "Change the range in the Scenario panel (Stiffness study).")

job_widgets.job_buttons("study", "Run the study",
               "Stops after the points that are running; finished points are kept.",
               lambda: job_widgets.start_study_job(sc))
job, job_sc = job_widgets.session_job("study")


def point_rows(points):
    rows = []
    deflections = [f"x{r + 1}" for r in layout(job_sc.n).deflection]  # x5, x7 for two joints
    for p in sorted(points, key=lambda p: p.stiffness):
        rigid = not math.isfinite(p.stiffness)
        row = {"stiffness (N·m/rad)": "rigid arm" if rigid else f"{p.stiffness:,.0f}",
               "max payload (kg)": p.max_payload}
        for i, name in enumerate(deflections):
            row[f"peak |{name}| (deg)"] = (math.degrees(p.peak_deflection[i])
                                           if not rigid and i < len(p.peak_deflection) else None)
        row.update({
            "RMS vibration": p.vibration_rms if not rigid else None,
            "time (s)": p.wall_time,
            "message": p.message,
        })
        rows.append(row)
    # the rigid arm has no joint deflection: a dash, not "None"
    return pd.DataFrame(rows).style.format(na_rep="—", precision=4)


if job is None:
    st.info("Press **Run the study**. Each stiffness is a maximum-payload search plus one "
            "solve; the points run one after another on one of the server's workers, so that "
            "other sessions keep the rest (5–10 s for the default 8 stiffnesses).")
    st.stop()

st.header("Progress")


def progress_of(job, p):
    total = p.total or (job_sc.study_n + 1)
    return (p.done / total,
            f"{p.done} of {total} points (the rigid arm counts as one) — {p.elapsed:.0f} s")


outcome = job_widgets.follow_job(job, progress_of, point_rows, "study")
study = outcome.value
if outcome.status.stopped:
    st.warning(f"{'Stopped' if outcome.status is Status.CANCELLED else 'The time budget ran out'}: "
               f"{len(study.points)} of {job_sc.study_n} stiffness values finished.")

st.header("Results")
m1, m2, m3 = st.columns(3)
m1.metric("rigid arm: maximum payload", f"{study.rigid_max_payload:.2f} kg"
          if math.isfinite(study.rigid_max_payload) else "not computed",
          help=text.md(getattr(study, "rigid_message", "")))
ok = [p for p in study.points if math.isfinite(p.max_payload)]
if ok:
    stiffest = max(ok, key=lambda p: p.stiffness)
    m2.metric(f"flexible, k = {stiffest.stiffness:,.0f}", f"{stiffest.max_payload:.2f} kg")
m3.metric("study time", f"{study.wall_time:.0f} s")

specs = figures.chart_specs(f"study|{job.key}|{len(study.points)}|{outcome.status}", lambda: {
    "payload": charts.payload_vs_stiffness(study),
    "deflection": charts.deflection_vs_stiffness(study),
    "vibration": charts.vibration_vs_stiffness(study),
})
figures.show_chart(specs["payload"], "max_payload_vs_stiffness", "fig.study.payload")
left, right = st.columns(2)
with left:
    figures.show_chart(specs["deflection"], "deflection_vs_stiffness", "fig.study.deflection")
with right:
    figures.show_chart(specs["vibration"], "vibration_vs_stiffness", "fig.study.vibration")
figures.download("CSV: the study (one row per stiffness)", lambda: export.table_csv(study.table()),
            "stiffness_study.csv", "text/csv", key="csv.study")
st.caption("CSV: stiffness in N·m/rad, payloads in kg, deflections in rad, rates in rad/s.")

st.header("Why the curve is not monotone")
st.markdown(
    "A joint spring is an energy store between motor and link. The optimal motion winds the soft "
    "springs up while it accelerates and lets them give the energy back to the link later, so a "
    "soft arm can carry *more* than the rigid one. As k grows the springs hold less and less and "
    "the arm becomes the rigid one. In between, where the curve dips, the springs store little "
    "but still twist enough that their vibration has to be kept inside the torque bounds. The "
    "button below solves the softest, the dip and the stiffest k of the study at one payload "
    "near their common limit, and shows the energy the springs hold.")
finished = sorted((p for p in study.points if math.isfinite(p.stiffness) and math.isfinite(p.max_payload)),
                  key=lambda p: p.stiffness)
if len(finished) >= 3:
    interior = finished[1:-1]
    dip = min(interior, key=lambda p: p.max_payload)
    chosen = [finished[0], dip, finished[-1]]
    common = 0.98 * min(p.max_payload for p in chosen)
    if st.button(f"Show the springs' energy at k = {', '.join(f'{p.stiffness:,.0f}' for p in chosen)} "
                 f"(payload {common:.2f} kg)", key="fj.study.energy"):
        base = job_sc.replace(payload=round(common, 2))
        scen = {f"k = {p.stiffness:,.0f}": base.replace(k=(p.stiffness,) * base.n) for p in chosen}
        with st.spinner("Solving three stiffnesses …"):
            sols = job_widgets.solve_many(scen)
        st.session_state["fj.study.energy_result"] = {"key": job.key, "cases": sols,
                                                      "points": chosen, "payload": round(common, 2)}
    energy = st.session_state.get("fj.study.energy_result")
    if energy is not None and energy["key"] == job.key:
        for label, solved in energy["cases"].items():
            if not (solved.solution is not None and solved.solution.success):
                job_widgets.show_status(label, solved)
        exchanges = {label: spring_exchange(s.solution) for label, s in energy["cases"].items()
                     if s.solution is not None and s.solution.success}
        if exchanges:
            especs = figures.chart_specs(f"energy|{job.key}|{energy['payload']}",
                                         lambda: {"energy": charts.spring_energy(exchanges)})
            figures.show_chart(especs["energy"], "spring_energy", "fig.study.energy")
            rows = {label: {"maximum payload (kg)": f"{p.max_payload:.3f}",
                            "most energy held (J)": f"{e.peak_energy:.3g}",
                            "energy given back over the motion (J)": f"{e.returned:.3g}"}
                    for (label, e), p in zip(exchanges.items(), energy["points"])}
            st.table(pd.DataFrame(rows))
            st.caption(f"At {energy['payload']:g} kg. Energy given back: the sum of every decrease of "
                       "the springs' energy during the motion.")
else:
    st.caption("Needs at least three finished stiffness values.")
