"""Stiffness study: maximum payload and vibration against joint stiffness, rigid arm as reference."""
import math

import numpy as np
import pandas as pd
import streamlit as st

from flexjoint.app import editors, figures, job_widgets, router, state, text
from flexjoint.app.i18n import N_, _, chart_text, ltr
from flexjoint.files import charts, export
from flexjoint.model.layout import layout
from flexjoint.model.scenario import weighting_of
from flexjoint.status import Status
from flexjoint.studies.stiffness import spring_exchange

router.require_router()

st.title(_("Stiffness study"))
alike = _("both joints alike") if state.scenario().n == 2 else _("every joint alike")
st.markdown(_(
    "How much does joint flexibility cost? For several joint stiffnesses k ({alike}, "
    "log-spaced) the study finds the **maximum payload** (robust search, the "
    "feasibility limit) and, at a fixed payload, the **peak deflections** and the **RMS "
    "vibration** of the optimal motion. The **rigid arm** (k → ∞, motor inertia added to the "
    "links) is the reference: as k grows the flexible arm should approach it. The paper "
    "announces this comparison but does not print it.").format(alike=alike))

editors.scenario_panel()
sc = state.scenario()
values = np.geomspace(sc.study_k_min, sc.study_k_max, sc.study_n)
st.markdown(_(
    "**This study:** {n} stiffness values from {low} to {high} ({values}); fixed payload "
    "{payload} for the vibration; weights: {weighting}; {bounds}; {tf}. "
    "Change the range in the Scenario panel (Stiffness study).").format(
    n=sc.study_n, low=ltr(f"{sc.study_k_min:g}"), high=ltr(f"{sc.study_k_max:g} N·m/rad"),
    values=ltr(", ".join(f"{v:,.0f}" for v in values)), payload=ltr(f"{sc.study_payload:g} kg"),
    weighting=_(weighting_of(sc)),
    bounds=_("constant bounds") if sc.bounds == "constant" else _("speed–torque bounds"),
    tf=ltr(f"tf = {sc.tf:g} s")))

job_widgets.job_buttons("study", _("Run the study"),
               _("Stops after the points that are running; finished points are kept."),
               lambda: job_widgets.start_study_job(sc))
job, job_sc = job_widgets.session_job("study")


def point_rows(points):
    rows = []
    deflections = [f"x{r + 1}" for r in layout(job_sc.n).deflection]  # x5, x7 for two joints
    for p in sorted(points, key=lambda p: p.stiffness):
        rigid = not math.isfinite(p.stiffness)
        row = {_("stiffness (N·m/rad)"): _("rigid arm") if rigid else f"{p.stiffness:,.0f}",
               _("max payload (kg)"): p.max_payload}
        for i, name in enumerate(deflections):
            row[_("peak {x} (deg)").format(x=f"|{name}|")] = (
                math.degrees(p.peak_deflection[i]) if not rigid and i < len(p.peak_deflection) else None)
        row.update({
            _("RMS vibration"): p.vibration_rms if not rigid else None,
            _("time (s)"): p.wall_time,
            _("message"): text.message_text(p.message, markdown=False),
        })
        rows.append(row)
    # the rigid arm has no joint deflection: a dash, not "None"
    return pd.DataFrame(rows).style.format(na_rep="—", precision=4)


if job is None:
    st.info(_("Press **Run the study**. Each stiffness is a maximum-payload search plus one "
              "solve; the points run one after another on one of the server's workers, so that "
              "other sessions keep the rest (5–10 s for the default 8 stiffnesses)."))
    st.stop()

st.header(_("Progress"))


def progress_of(job, p):
    total = p.total or (job_sc.study_n + 1)
    return (p.done / total,
            _("{done} of {total} points (the rigid arm counts as one) — {seconds}").format(
                done=p.done, total=total, seconds=ltr(f"{p.elapsed:.0f} s")))


outcome = job_widgets.follow_job(job, progress_of, point_rows, N_("study"))
study = outcome.value
if outcome.status.stopped:
    st.warning(_("{why}: {done} of {total} stiffness values finished.").format(
        why=_("Stopped") if outcome.status is Status.CANCELLED else _("The time budget ran out"),
        done=len(study.points), total=job_sc.study_n))

st.header(_("Results"))
m1, m2, m3 = st.columns(3)
m1.metric(_("rigid arm: maximum payload"), f"{study.rigid_max_payload:.2f} kg"
          if math.isfinite(study.rigid_max_payload) else _("not computed"),
          help=text.message_text(getattr(study, "rigid_message", "")))
ok = [p for p in study.points if math.isfinite(p.max_payload)]
if ok:
    stiffest = max(ok, key=lambda p: p.stiffness)
    m2.metric(_("flexible, {k}").format(k=ltr(f"k = {stiffest.stiffness:,.0f}")),
              f"{stiffest.max_payload:.2f} kg")
m3.metric(_("study time"), f"{study.wall_time:.0f} s")

specs = figures.chart_specs(f"study|{job.key}|{len(study.points)}|{outcome.status}", lambda: {
    "payload": charts.payload_vs_stiffness(study, tr=chart_text),
    "deflection": charts.deflection_vs_stiffness(study, tr=chart_text),
    "vibration": charts.vibration_vs_stiffness(study, tr=chart_text),
})
figures.show_chart(specs["payload"], "max_payload_vs_stiffness", "fig.study.payload")
left, right = st.columns(2)
with left:
    figures.show_chart(specs["deflection"], "deflection_vs_stiffness", "fig.study.deflection")
with right:
    figures.show_chart(specs["vibration"], "vibration_vs_stiffness", "fig.study.vibration")
figures.download(_("CSV: the study (one row per stiffness)"), lambda: export.table_csv(study.table()),
            "stiffness_study.csv", "text/csv", key="csv.study")
st.caption(_("CSV: stiffness in N·m/rad, payloads in kg, deflections in rad, rates in rad/s."))


st.header(_("Why the curve is not monotone"))
st.markdown(_(
    "A joint spring is an energy store between motor and link. The optimal motion winds the soft "
    "springs up while it accelerates and lets them give the energy back to the link later, so a "
    "soft arm can carry *more* than the rigid one. As k grows the springs hold less and less and "
    "the arm becomes the rigid one. In between, where the curve dips, the springs store little "
    "but still twist enough that their vibration has to be kept inside the torque bounds. The "
    "button below solves the softest, the dip and the stiffest k of the study at one payload "
    "near their common limit, and shows the energy the springs hold."))
finished = sorted((p for p in study.points if math.isfinite(p.stiffness) and math.isfinite(p.max_payload)),
                  key=lambda p: p.stiffness)
if len(finished) >= 3:
    interior = finished[1:-1]
    dip = min(interior, key=lambda p: p.max_payload)
    chosen = [finished[0], dip, finished[-1]]
    common = 0.98 * min(p.max_payload for p in chosen)
    if st.button(_("Show the springs' energy at {k} (payload {payload})").format(
            k=ltr(f"k = {', '.join(f'{p.stiffness:,.0f}' for p in chosen)}"), payload=ltr(f"{common:.2f} kg")),
            key="fj.study.energy"):
        base = job_sc.replace(payload=round(common, 2))
        scen = {f"k = {p.stiffness:,.0f}": base.replace(k=(p.stiffness,) * base.n) for p in chosen}
        with st.spinner(_("Solving three stiffnesses …")):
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
                                         lambda: {"energy": charts.spring_energy(
                                             {chart_text(label): e for label, e in exchanges.items()},
                                             tr=chart_text)})
            figures.show_chart(especs["energy"], "spring_energy", "fig.study.energy")
            rows = {label: {_("maximum payload (kg)"): f"{p.max_payload:.3f}",
                            _("most energy held (J)"): f"{e.peak_energy:.3g}",
                            _("energy given back over the motion (J)"): f"{e.returned:.3g}"}
                    for (label, e), p in zip(exchanges.items(), energy["points"])}
            st.table(pd.DataFrame(rows))
            st.caption(_("At {payload}. Energy given back: the sum of every decrease of the springs' "
                         "energy during the motion.").format(payload=ltr(f"{energy['payload']:g} kg")))
else:
    st.caption(_("Needs at least three finished stiffness values."))
