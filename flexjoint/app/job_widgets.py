"""Solves and background jobs as the pages use them: the server's job runner, single solves
shared by every session, Run / Stop buttons and the live progress of a search or study.

Heavy work runs only on a button, in worker processes: the server's
:class:`~flexjoint.app.jobs.JobRunner` (held with ``st.cache_resource``), so that one long solve
does not freeze the pages of other sessions; identical jobs (same scenario up to its
``[meta]`` texts) are computed once and shared, and the runner's memory of jobs is bounded.

Session state: ``fj.job.payload`` / ``fj.job.study`` hold the job this session started last of
each kind, ``fj.job.payload.scenario`` / ``fj.job.study.scenario`` the scenario it runs on.
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import streamlit as st

from flexjoint.app import APP_ROOT, PAGES_DIR
from flexjoint.app.jobs import Job, JobRunner
from flexjoint.app.state import KEY as _K
from flexjoint.app.state import session_id as _session_id
from flexjoint.app.i18n import N_, _, ltr
from flexjoint.app.text import md, message_text
from flexjoint.model.scenario import Scenario
from flexjoint.status import Status

__all__ = ["SOLVE_BUDGET", "PAYLOAD_BUDGET", "STUDY_BUDGET", "runner", "Solved",
           "solve_many", "direct_check", "HOME_CASE", "HOME_WAIT", "HOME_POLL", "home_picture", "show_home_picture", "HINTS", "show_status", "shown", "start_payload_job",
           "start_study_job", "session_job", "stop_job", "job_buttons", "follow_job", "paper_search_progress"]

#: Seconds one single solve may take before it stops (status 5, "time budget").
SOLVE_BUDGET = float(os.environ.get("FLEXJOINT_SOLVE_BUDGET", "120"))
#: Seconds one payload search may take.
PAYLOAD_BUDGET = float(os.environ.get("FLEXJOINT_PAYLOAD_BUDGET", "600"))
#: Seconds one whole stiffness study may take.
STUDY_BUDGET = float(os.environ.get("FLEXJOINT_STUDY_BUDGET", "300"))


@st.cache_resource(show_spinner=False)
def runner() -> JobRunner:
    """The server's :class:`~flexjoint.app.jobs.JobRunner`: worker processes shared by every
    session (single solves in one pool, searches and studies in another); identical jobs
    are computed once and shared.  Its workers never run the app's scripts (``app.py`` and
    the pages), which Streamlit runs as ``__main__``."""
    return JobRunner(budgets={"solve": SOLVE_BUDGET, "max_payload": PAYLOAD_BUDGET,
                              "stiffness": STUDY_BUDGET},
                     guard_dirs=(APP_ROOT, PAGES_DIR))


@dataclass
class Solved:
    """A single solve as the pages show it: the :class:`~flexjoint.solvers.solve.Solution` (or None
    when the worker failed) and the job's plain-language message."""

    solution: Any
    status: Status
    message: str


def solve_many(scenarios: Mapping[str, Scenario]) -> dict[str, Solved]:
    """Solve several scenarios on the workers (in parallel) and wait for all of them."""
    jobs = {label: runner().submit("solve", sc, owner=_session_id())
            for label, sc in scenarios.items()}
    out = {}
    for label, job in jobs.items():
        res = job.result()
        out[label] = Solved(res.value, res.status, res.message)
    return out


def direct_check(sc: Scenario) -> Solved:
    """The paper's problem of ``sc`` (no ramps) by direct transcription, on a worker
    (:func:`flexjoint.solvers.direct.optimal_direct`, 200 intervals); identical scenarios are shared."""
    res = runner().submit("direct_check", sc, owner=_session_id(), intervals=200).result()
    return Solved(res.value, res.status, res.message)


#: The home page's picture: this preset solved without the ramps of eq. 24 (case 4-1 (a), the
#: paper's arm); the seconds a page view waits for that solve, and then how often it looks again.
HOME_CASE = "case41a_least_effort"
HOME_WAIT = 20.0
HOME_POLL = 2.0


class _NotDrawn(Exception):
    """The home picture is not there this time: its solve is still running after the wait, or it
    did not converge.  Raised out of the cached function, so that it is never cached."""


@st.cache_resource(show_spinner=False)
def _home_picture(_wait: float) -> bytes:
    from flexjoint.files.animation import arm_picture
    from flexjoint.files.presets import load_preset
    res = runner().submit("solve", load_preset(HOME_CASE), modified_law=False).result(timeout=_wait)
    if res is None:
        raise _NotDrawn(f"still solving after {_wait:g} s")
    if res.value is None or not res.value.success:
        raise _NotDrawn(res.message)
    return arm_picture(res.value, instants=5, size=420)


def home_picture(wait: float | None = None) -> bytes | None:
    """The home page's picture (PNG): five instants of :data:`HOME_CASE`, drawn once per server, or
    None when it is not there yet.  The solve runs on the workers, shared as every solve; this
    waits for it at most ``wait`` s (:data:`HOME_WAIT`).  Only a drawn picture is kept: a solve
    still running after the wait goes on (a later call gets its picture), a failed one is solved
    again by the next call (the runner never shares a failed or timed-out job)."""
    try:
        return _home_picture(HOME_WAIT if wait is None else wait)
    except _NotDrawn:
        return None


def show_home_picture(caption: str) -> None:
    """The home picture with its caption; while its solve still runs after :data:`HOME_WAIT` s (a
    cold or busy server), a line saying so, and a look every :data:`HOME_POLL` s that shows the
    picture once it is drawn.  A solve that failed is tried again at the next look."""
    picture = home_picture()
    if picture is not None:
        st.image(picture, caption=caption)
        return

    @st.fragment(run_every=HOME_POLL)
    def waiting() -> None:
        if home_picture(wait=0.0) is not None:
            st.rerun(scope="app")
        st.caption(_("The picture of the paper's arm is being drawn; it appears here when its solve "
                     "is done."))

    waiting()


def explain_failures(scenarios: Mapping[str, Scenario], solved: Mapping[str, Solved]) -> dict[str, Any]:
    """For every solve that failed (not stopped by a budget or the user): why, in words and
    numbers — the motion's maximum payload against the payload asked for, found on the workers
    (:func:`flexjoint.studies.explain.explain_failure`); ``{label: Explanation}``."""
    jobs = {}
    for label, s in solved.items():
        sol = s.solution
        status = sol.status if sol is not None else s.status
        if (sol is not None and sol.success) or status in (Status.BUDGET, Status.CANCELLED):
            continue
        if label in scenarios:
            jobs[label] = runner().submit("explain", scenarios[label], owner=_session_id())
    out = {}
    for label, job in jobs.items():
        res = job.result()
        if res.value is not None:
            out[label] = res.value
    return out


def show_explanation(label: str, explanation: Any) -> None:
    """The explanation of a failed solve, under its status line."""
    st.info(f"**{md(label)}**: {explanation_text(explanation)}", icon=":material/lightbulb:")


#: The explanation of a failed solve by its reason (:class:`flexjoint.studies.explain.Explanation`):
#: the catalog's template; the numbers are filled in as the core writes them.
_EXPLANATIONS = {
    "too_heavy": N_("with these bounds this arm can carry at most {most} from start to end in {tf}; you "
                    "asked for {asked} ({method} search)"),
    "at_limit": N_("{asked} is at the limit of what this arm can carry from start to end in {tf} (the "
                   "maximum lies between {low} and {high}): no motion stays inside the bounds with any "
                   "margin; try a slightly lighter payload"),
    "not_payload": N_("this arm can carry up to {most} from start to end in {tf}, so {asked} is within "
                      "reach: the solver failed for another reason (try a looser tolerance, more mesh "
                      "nodes, or the least-effort weighting first)"),
    "no_motion": N_("not even the arm without a payload can move from start to end in {tf} within these "
                    "torque and speed bounds: allow more time or larger bounds"),
    "soft_joint": N_("joint {joint} is too soft for this motion: its spring ({k} on a motor of {J}) swings "
                     "once in {period}, longer than the whole motion ({tf}), so the motor cannot steer the "
                     "link and the solve diverges; stiffen it to {k_needed} or allow {tf_needed}"),
}


def explanation_text(e: Any) -> str:
    """An explanation in the session's language (Markdown-safe); its English is ``e.text``."""
    template = _EXPLANATIONS.get(getattr(e, "reason", None))
    if template is None or _(template) == template:
        return md(e.text)
    from flexjoint.studies.explain import _two_decimals
    lo, hi = e.bracket
    soft = {"joint": getattr(e, "joint", 0), "k": ltr(f"k = {getattr(e, 'k', 0):g} N·m/rad"),
            "J": ltr(f"J = {getattr(e, 'J', 0):g} kg·m²"), "period": ltr(f"{getattr(e, 'period', 0):.3g} s"),
            "k_needed": ltr(f"k ≥ {getattr(e, 'k_needed', 0):.3g} N·m/rad"),
            "tf_needed": ltr(f"tf ≥ {getattr(e, 'period', 0):.3g} s")}
    return md(_(template).format(most=ltr(f"{_two_decimals(e.maximum, hi):.2f} kg"), tf=ltr(f"{e.tf:g} s"),
                                 asked=ltr(f"{e.asked:g} kg"), method=_(str(e.method)),
                                 low=ltr(f"{lo:.4f} kg"), high=ltr(f"{hi:.4f} kg"), **soft))


#: What to try when a solve does not converge, by its collocation code (``Solution.code``,
#: :data:`flexjoint.solvers.solve.CODE_MESSAGES`).
HINTS = {
    1: N_("Try a smaller payload, a longer final time, a looser solver tolerance, or a larger "
          "mesh cap (solver.max_nodes in the Scenario panel)."),
    2: N_("Try a smaller payload or a longer final time: the torques are on their bounds too long."),
    3: N_("Loosen solver.tol in the Scenario panel."),
    4: N_("Try a smaller payload, a longer final time or a smaller step between start and end."),
    5: N_("The solve took too long. Try a looser tolerance or a smaller payload; when many people "
          "solve at once, try again in a minute."),
    6: N_("Loosen solver.bc_tol or raise solver.max_nodes in the Scenario panel."),
}


def show_status(label: str, solved: Solved) -> None:
    """One line per solve: converged (green), not converged with a hint (yellow), failed."""
    sol = solved.solution
    if sol is None:
        st.error(f"**{md(label)}**: {message_text(solved.message)}")
    elif sol.success:
        how = (" " + _("Solved by the indirect method from the direct solution: the cold start did not "
                       "converge, the direct method's answer (its mesh, states and costates) did.")
               if getattr(sol, "started_from", "cold") == "direct" else "")
        st.success(f"**{md(label)}**: {message_text(sol.message)}.{how}")
    else:
        last = (" " + _("The curves below are the solver's last iterate, not an optimum.")
                if sol.t.size else "")
        hint = _(HINTS[sol.code]) if sol.code in HINTS else ""
        st.warning(f"**{md(label)}**: {message_text(sol.message)}. {hint}{last}")


def shown(solved: Mapping[str, Solved]) -> dict[str, Any]:
    """The solutions that have time series to plot, by label."""
    return {label: s.solution for label, s in solved.items()
            if s.solution is not None and s.solution.t.size}


def start_payload_job(sc: Scenario, method: str) -> Job:
    """Start (or join) the maximum-payload search of ``sc`` by ``method`` on the workers."""
    job = runner().submit("max_payload", sc, owner=_session_id(), method=method)
    st.session_state[_K + "job.payload"] = job
    st.session_state[_K + "job.payload.scenario"] = sc
    return job


def start_study_job(sc: Scenario) -> Job:
    """Start (or join) the stiffness study of ``sc`` on the workers."""
    job = runner().submit("stiffness", sc, owner=_session_id())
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
    job, _sc = session_job(kind)
    running = job is not None and not job.done() and not job.cancel_requested
    with st.container(horizontal=True):
        run = st.button(run_label, type="primary", disabled=running, key=f"{_K}{kind}.run")
        stop = st.button(_("Stop"), disabled=not running, key=f"{_K}{kind}.stop", help=stop_help)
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
        st.progress(1.0, text=_("finished after {seconds} — {status}").format(
            seconds=ltr(f"{p.elapsed:.{1 if p.elapsed < 10 else 0}f} s"), status=_(str(res.status))))
        if p.steps:
            st.dataframe(table(p.steps), width="stretch", hide_index=True)
        if res.value is None:
            st.error(_("The {what} failed: {message}").format(what=md(_(what)),
                                                              message=message_text(res.message)))
            st.stop()
        return res

    @st.fragment(run_every=0.5)
    def live() -> None:
        if job.done():
            st.rerun(scope="app")
        p = job.progress
        if p.state == "queued":
            st.progress(0.0, text=_("waiting for a free worker … {seconds}").format(
                seconds=ltr(f"{p.elapsed:.0f} s")))
        else:
            fraction, text = progress(job, p)
            if not math.isfinite(fraction):  # e.g. a first search step that did not converge
                fraction = 0.02
            st.progress(min(max(fraction, 0.02), 0.99), text=text)
        if job.cancel_requested:
            st.info(_("Stopping …"))
        if p.steps:
            st.dataframe(table(p.steps), width="stretch", hide_index=True)

    live()
    st.stop()


def paper_search_progress(steps: Sequence[Any], sc: Scenario, elapsed: float) -> tuple[float, str]:
    """The progress bar of the paper's search (Fig. 3) on ``sc``: the share of its trials done
    (:func:`flexjoint.studies.payload.paper_progress`: the trials so far against those still to
    come from the step and the bracket) and what it is doing, in words."""
    from flexjoint.studies.payload import paper_progress
    p = paper_progress(steps, sc.search_accuracy)
    last = steps[-1]
    words = dict(done=p.done, expected=p.expected, payload=ltr(f"{last.payload:.3f} kg"),
                 outcome=_("converged") if last.converged else _("did not converge"),
                 e=ltr(f"{sc.search_accuracy:g} kg"), seconds=ltr(f"{elapsed:.0f} s"))
    if p.phase == "climbing":
        text = _("trial {done} of at least {expected}: {payload} {outcome}; raising the payload by {step} "
                 "until a solve fails, then halving the step down to {e} — {seconds}").format(
            step=ltr(f"{p.step:.3g} kg"), **words)
    elif p.phase == "restarting":
        text = _("trial {done}: {payload} {outcome}; starting again from 0 kg — {seconds}").format(**words)
    elif p.failed is not None:
        text = _("trial {done} of {expected}: {payload} {outcome}; the maximum is between {low} and {high}, "
                 "halving the step down to {e} — {seconds}").format(
            low=ltr(f"{p.best:.3f}"), high=ltr(f"{p.failed:.3f} kg"), **words)
    else:
        text = _("trial {done}: {payload} {outcome} — {seconds}").format(**words)
    return p.fraction, text
