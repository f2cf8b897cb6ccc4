"""The single-solve page's "Check Pontryagin's conditions" section (flexjoint.solvers.certificate).

A table condition | residual | tolerance | holds, two plain sentences per condition, H(t), ∂H/∂u per
joint with the bound-riding intervals shaded, when each joint rides which bound, and the table as
CSV.  The certificate is computed when the section is opened, once per result (shared by sessions).
"""
from __future__ import annotations

import math

import pandas as pd
import streamlit as st

from flexjoint.app import figures
from flexjoint.app.i18n import N_, _, chart_text, ltr
from flexjoint.files import certificate_charts, export
from flexjoint.solvers.certificate import Certificate, certify

__all__ = ["section", "certificate_of", "arc_sentences", "CONDITION_NAMES", "CONDITION_MEANINGS"]

#: What each condition is called in the table.
CONDITION_NAMES = {
    "hamiltonian": N_("H constant"),
    "stationarity": N_("∂H/∂u = 0 inside the bounds"),
    "bound_sign": N_("∂H/∂u pushes outward on a bound"),
    "minimum": N_("no admissible torque gives a lower H"),
    "dynamics": N_("state equations x' = f(x, u)"),
    "costate": N_("costate equations ψ' = −∂H/∂x"),
    "boundary": N_("end states"),
    "collocation": N_("collocation residual per interval"),
}
#: Two plain sentences on what each condition means.
CONDITION_MEANINGS = {
    "hamiltonian": N_("The problem does not depend on time and its final time is fixed, so H = L + ψᵀf stays "
                      "constant along an optimal motion. A drifting H would mean that the states and the costates "
                      "do not belong together."),
    "stationarity": N_("Where a torque is strictly inside its bounds it minimises H, so ∂H/∂u = 0 there. That is "
                       "how eq. 34 gives the torques from the costates."),
    "bound_sign": N_("Where a torque rides a bound, H would fall further beyond it: the bound, not the minimum, "
                     "stops the torque. So ∂H/∂u must push outward, at most 0 on the upper bound and at least 0 "
                     "on the lower one."),
    "minimum": N_("The principle itself: at no instant does an admissible torque give a lower H. It is tried "
                  "with 41 torques per joint between that instant's bounds."),
    "dynamics": N_("The states follow the arm's equations of motion (eq. 29) under the torques applied. The "
                   "residual compares the slope of the solution's spline with them."),
    "costate": N_("The costates obey ψ' = −∂H/∂x, exact (not the printed eq. 33). On the speed–torque line "
                  "(eq. 36) the bound depends on the motor speed, which adds a term there."),
    "boundary": N_("The arm starts and ends at rest at the given poses (eq. 37). The end states are fully given, "
                   "so the costates are free at both ends: nothing else is required there."),
    "collocation": N_("The solver's own accuracy, recomputed: the residual of the differential equations over "
                      "each mesh interval. It must stay below the collocation tolerance."),
}
_SIDES = {"upper": N_("upper bound"), "lower": N_("lower bound")}
_KINDS = {"constant": N_("the stall torque"), "speed": N_("the speed–torque line (eq. 36)")}


class _NothingToCheck(Exception):
    """Raised inside the cached function, so that a missing certificate is never cached."""


@st.cache_resource(max_entries=32, show_spinner=False)
def _certified(token: str, label: str, _solution) -> Certificate:
    cert = certify(_solution)
    if cert is None:
        raise _NothingToCheck
    return cert


def certificate_of(token: str, label: str, solution) -> Certificate | None:
    """The certificate of a shown result (once per result token and case, shared by sessions).
    ``None`` (and nothing cached) when the solution has no collocation spline to check."""
    if getattr(solution, "certificate", None) is not None:   # checked where it was solved
        return solution.certificate
    try:
        return _certified(token, label, solution)
    except _NothingToCheck:
        return None


def arc_sentences(cert: Certificate, n: int, kind: str) -> list[str]:
    """One sentence per joint: on which intervals its torque rides which bound."""
    out = []
    for j in range(n):
        arcs = [a for a in cert.arcs if a.joint == j]
        if not arcs:
            out.append(_("Joint {joint} never reaches its bound.").format(joint=j + 1))
            continue
        spans = "; ".join(_("{side} from {start} to {end}").format(
            side=_(_SIDES[a.side]), start=ltr(f"{a.start:.3f}"), end=ltr(f"{a.end:.3f} s")) for a in arcs)
        out.append(_("Joint {joint} rides {bound}: {spans}.").format(joint=j + 1, bound=_(_KINDS[kind]), spans=spans))
    return out


def _table(cert: Certificate) -> pd.DataFrame:
    return pd.DataFrame({
        _("condition"): [_(CONDITION_NAMES[c.name]) for c in cert.conditions],
        _("residual"): [f"{c.residual:.2e}" for c in cert.conditions],
        _("tolerance"): [f"{c.tolerance:.1e}" for c in cert.conditions],
        _("holds"): ["✓" if c.passed else "✗" for c in cert.conditions],
        _("worst at t (s)"): ["" if c.residual <= 0 or math.isnan(c.at) else f"{c.at:.3f}" for c in cert.conditions],
    })


def section(shown: dict, token: str, n: int) -> None:
    """The expander of the single-solve page; computed only when opened."""
    box = st.expander(_("Check Pontryagin's conditions: why this motion is optimal"), key="fj.solve.certificate",
                      on_change="rerun", icon=":material/verified:")
    with box:
        if not box.open:
            return
        labels = list(shown)
        label = labels[0]
        if len(labels) > 1:
            label = st.radio(_("Case"), labels, format_func=_, horizontal=True, key="fj.solve.certificate.case")
        sol = shown[label]
        cert = certificate_of(token, label, sol)
        if cert is None:
            st.info(_("There is nothing to check: this result has no converged collocation solution."))
            return
        ta, tb = cert.interval
        st.markdown(_("The indirect method's answer is a solution of Pontryagin's necessary conditions. Here they "
                      "are checked on **{label}** itself, from its collocation spline, at {points} points of "
                      "{interval}: not taken on the solver's word.").format(
            label=_(label), points=cert.t.size, interval=ltr(f"t = {ta:.3f} … {tb:.3f} s")))
        if sol.scenario.ramp > 0:
            st.caption(_("On the ramps of eq. 24 the torque is prescribed, not optimal, so the conditions apply "
                         "between the ramps only."))
        if cert.passed:
            st.success(_("All {count} conditions hold within their tolerances.").format(count=len(cert.conditions)))
        else:
            st.error(_("Not certified: {names} outside tolerance.").format(
                names=", ".join(_(CONDITION_NAMES[name]) for name in cert.failed)))
        st.dataframe(_table(cert), hide_index=True, width="stretch")
        st.caption(_("Residuals are relative (to the scale each condition names in the CSV); the tolerances "
                     "follow from the solver's tolerances, {tol} and {bc_tol}.").format(
            tol=ltr(f"solver.tol = {sol.scenario.tol:g}"), bc_tol=ltr(f"solver.bc_tol = {sol.scenario.bc_tol:g}")))
        for c in cert.conditions:
            st.markdown(f"**{_(CONDITION_NAMES[c.name])}** {'✓' if c.passed else '✗'} — "
                        f"{_(CONDITION_MEANINGS[c.name])}")

        def build():
            out = {"hamiltonian": certificate_charts.hamiltonian(cert, tr=chart_text)}
            for j in range(n):
                out[f"dHdu_{j}"] = certificate_charts.dH_du(cert, j, tr=chart_text)
            return out

        specs = figures.chart_specs(f"{token}|certificate|{label}", build)
        figures.show_chart(specs["hamiltonian"], "hamiltonian", "fig.certificate.H")
        st.markdown(_("**∂H/∂u per joint.** Zero where the torque is free; shaded where it rides a bound, "
                      "where its sign must push outward."))
        figures.chart_grid(specs, [f"dHdu_{j}" for j in range(n)], "fig.certificate.dHdu")
        for sentence in arc_sentences(cert, n, sol.scenario.bounds):
            st.markdown("- " + sentence)
        figures.download(_("CSV: the conditions"), export.records_csv(cert.rows()),
                         f"pontryagin_{label.replace(' ', '_')}.csv", "text/csv", key="csv.certificate")
