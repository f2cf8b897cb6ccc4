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
