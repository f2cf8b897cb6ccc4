"""Live mode of the single-solve page: sliders for payload, stiffness, final time and weighting,
each change solved at once and the main figures redrawn.

A change is solved in the server's own process when its nearest solved neighbour took under
:data:`IN_PROCESS_BELOW` seconds (no worker round trip), warm-started from that neighbour
(:class:`flexjoint.solvers.live.LiveSolver`, one per server, shared by the sessions); otherwise on
a worker.  The previous figures stay on screen, faded by the browser, while the page says
"solving …"; a change that does not converge keeps the last converged figures and says why.
Every change also becomes the session's scenario, so the sidebar and the page's link follow the
sliders.  While an answer is on screen, the moved control's next position either way is solved
ahead (:meth:`LiveSolver.prefetch <flexjoint.solvers.live.LiveSolver.prefetch>`, :func:`next_positions`).
"""
from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from concurrent.futures import Future, ThreadPoolExecutor, wait

import numpy as np
import streamlit as st

from flexjoint.app import arm_view, figures, guard, i18n, job_widgets, pins, sidebar, state, text
from flexjoint.app.i18n import N_, _, chart_text, labelled, ltr
from flexjoint.files import charts
from flexjoint.model.errors import ScenarioError
from flexjoint.model.scenario import WEIGHTINGS, weighting_of, with_weighting
from flexjoint.solvers.live import LiveSolver
from flexjoint.status import Status
from flexjoint.studies.explain import explain_failure

__all__ = ["show_live", "live_solver", "stiffness_steps", "next_positions", "draws_summary", "LIVE_KEY",
           "IN_PROCESS_BELOW"]

#: Session key of the single-solve page's live-mode toggle.
LIVE_KEY = "fj.live"
_K = "fj.live."
#: Solve in the server process when the nearest neighbour took less than this (s).
IN_PROCESS_BELOW = 1.0
#: Solve before drawing the panel (no "solving …" shown) when the nearest neighbour took less (s).
QUICK_BELOW = 0.3
#: Seconds after a live answer before the next positions are solved ahead (the answer's messages,
#: sent by the server's event loop, would otherwise share the interpreter with that solve).
AHEAD_AFTER = 0.25
#: Frames of the live panel's moving arm (its figure is built and sent on every step: 31 frames
#: instead of the normal mode's 61 halve that).
ARM_FRAMES = 31
#: Time budget of one live solve (s).
LIVE_BUDGET = 30.0
#: Time budget of the search for a failed step's maximum payload (s).
EXPLAIN_BUDGET = 20.0
#: Seconds a live solve runs before its motion's maximum payload is searched beside it: a payload
#: far beyond it can take the solve 20 s to fail, the search about 0.5 s.
EXPLAIN_AFTER = QUICK_BELOW
#: Where a live solution solved in this step came from.
_WHERE = {"warm": N_("warm start"), "cold": N_("cold start"), "worker": N_("on a worker")}
#: A solution shown from the memory ({s}: how long its own solve took, not this step's 0 s).
_FROM_MEMORY = {"cache": N_("converged (solved before in {s}, shown from memory)"),
                "ahead": N_("converged (solved ahead in {s} while the last position was shown)")}


@st.cache_resource(show_spinner=False)
def live_solver() -> LiveSolver:
    """The server's live solver (its memory of solved scenarios is shared by every session)."""
    return LiveSolver(capacity=96)


class _Explanations:
    """The server's explanations of failed live steps, one per motion (the scenario without its
    payload: the maximum-payload search does not depend on it), the last ``capacity`` kept, and the
    searches of them, in a thread of the server (0.4-0.6 s on table 1 at 0.85-1 s: a worker would
    first have to start, 15 s or more beside the other sessions)."""

    def __init__(self, capacity: int = 64):
        self.capacity = capacity
        self._memory: OrderedDict[str, object] = OrderedDict()
        self._running: dict[str, Future] = {}
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexjoint-live-explain")

    @staticmethod
    def key(sc) -> str:
        return sc.replace(payload=0.0).canonical_toml

    def get(self, sc):
        """The explanation of ``sc``'s payload on its motion, or None when it was not searched."""
        with self._lock:
            known = self._memory.get(self.key(sc))
        return None if known is None else known.for_payload(sc.payload)

    def search(self, sc) -> Future:
        """The search of ``sc``'s motion (one per motion at a time); its result is remembered
        when it found an answer (not stopped by its budget)."""
        key = self.key(sc)
        with self._lock:
            if key not in self._running:
                self._running[key] = self._pool.submit(self._search, key, sc.replace(payload=0.0))
            return self._running[key]

    def _search(self, key: str, motion):
        try:
            deadline = time.monotonic() + EXPLAIN_BUDGET         # the direct fall-back has no budget
            found = explain_failure(motion, time_budget=EXPLAIN_BUDGET,
                                    cancel=lambda: time.monotonic() > deadline)
            if found.status not in (Status.BUDGET, Status.CANCELLED):
                with self._lock:
                    self._memory[key] = found
                    self._memory.move_to_end(key)
                    while len(self._memory) > self.capacity:
                        self._memory.popitem(last=False)
            return found
        finally:
            with self._lock:
                self._running.pop(key, None)


@st.cache_resource(show_spinner=False)
def explanations() -> _Explanations:
    """The server's memory of live mode's explanations (shared by the sessions)."""
    return _Explanations()


def stiffness_steps(current) -> list[float]:
    """The stiffness slider's positions: 4 per decade from 100 to 1e6 N·m/rad, and the scenario's."""
    steps = {float(f"{v:.3g}") for v in np.geomspace(100.0, 1e6, 17)}
    steps.update(float(k) for k in current)
    return sorted(steps)


def _epoch(sc) -> int:
    """A number that changes when the scenario was replaced from outside live mode (a preset, the
    editor, a link), so that the sliders start again from it; live changes keep it."""
    ss = st.session_state
    if ss.get(_K + "set") != sc:
        ss[_K + "epoch"] = ss.get(_K + "epoch", 0) + 1
        ss[_K + "set"] = sc
    return ss[_K + "epoch"]


def _controls_scenario(base, e):
    """The scenario the live controls of epoch ``e`` describe (their values in the session state,
    the scenario's where a control is not drawn yet).  Raises ScenarioError."""
    ss = st.session_state
    if base.n > 1 and ss.get(f"{_K}{e}.each", False):
        k = tuple(float(ss.get(f"{_K}{e}.k{i}", base.k[i])) for i in range(base.n))
    else:
        k = (float(ss.get(f"{_K}{e}.k", base.k[0])),) * base.n
    sc = base.replace(payload=float(ss.get(f"{_K}{e}.payload", base.payload)), k=k,
                      tf=float(ss.get(f"{_K}{e}.tf", base.tf)))
    weighting = ss.get(f"{_K}{e}.w", weighting_of(base))
    return sc if weighting == "custom" else with_weighting(sc, weighting)


def _on_change(e):
    """A control moved: the session's scenario follows before the page runs, so that the sidebar
    and the page's link drawn in this run are of the new position (no second run)."""
    base = state.scenario()
    try:
        sc = _controls_scenario(base, e)
    except ScenarioError:
        return                       # the run shows the message (see _sliders)
    if sc != base:
        st.session_state[_K + "moved"] = _moved(base, sc)
        state.set_scenario(sc, edited=True)
        st.session_state[_K + "set"] = sc


def _moved(before, after) -> str | None:
    """Which control a change moved: "payload", "tf", "k" (every joint), "k1" … (one), or None."""
    if after.payload != before.payload:
        return "payload"
    if after.tf != before.tf:
        return "tf"
    changed = [i for i, (a, b) in enumerate(zip(before.k, after.k)) if a != b]
    if changed:
        return "k" if len(changed) == after.n and len(set(after.k)) == 1 else f"k{changed[0] + 1}"
    return None


def next_positions(sc, moved: str | None) -> list:
    """The scenarios one step either way of the control that moved last (the payload's slider
    when none has yet): where the lecturer's next step most likely goes, solved ahead."""
    moved = moved or "payload"
    out = []
    if moved == "payload":
        out = [sc.replace(payload=round(sc.payload + d, 6)) for d in (0.1, -0.1) if sc.payload + d >= 0.0]
    elif moved == "tf":
        out = [sc.replace(tf=round(sc.tf + d, 6)) for d in (0.05, -0.05) if sc.tf + d >= 0.3]
    else:
        steps = stiffness_steps(sc.k)
        joints = range(sc.n) if moved == "k" else [int(moved[1:]) - 1]
        i = steps.index(float(sc.k[next(iter(joints))]))
        for j in (i + 1, i - 1):
            if 0 <= j < len(steps):
                k = list(sc.k)
                for joint in joints:
                    k[joint] = steps[j]
                out.append(sc.replace(k=tuple(k)))
    return out


def _sliders(base):
    """The live controls; returns the scenario they describe (or None: a value was refused)."""
    e = _epoch(base)
    moved = dict(on_change=_on_change, args=(e,))
    c1, c2, c3, c4 = st.columns([3, 3, 3, 2])
    c1.slider(_("payload (kg)"), 0.0, float(max(20.0, math.ceil(2 * base.payload))),
              float(base.payload), 0.1, key=f"{_K}{e}.payload", **moved)
    c3.slider(_("final time tf (s)"), 0.3, float(max(3.0, base.tf)), float(base.tf), 0.05,
              key=f"{_K}{e}.tf", format="%.2f", **moved)
    steps = stiffness_steps(base.k)
    each = base.n > 1 and c2.checkbox(_("each joint separately"), key=f"{_K}{e}.each", **moved)
    fmt = labelled(steps, lambda v: f"{v:,.0f}")
    if each:
        for i in range(base.n):
            c2.select_slider(_("stiffness k{i} (N·m/rad, log scale)").format(i=i + 1), steps,
                             value=float(base.k[i]), key=f"{_K}{e}.k{i}", format_func=fmt, **moved)
    else:
        c2.select_slider(_("stiffness k, every joint (N·m/rad, log scale)"), steps,
                         value=float(base.k[0]), key=f"{_K}{e}.k", format_func=fmt, **moved)
    current = weighting_of(base)
    options = list(WEIGHTINGS) + (["custom"] if current == "custom" else [])
    c4.radio(_("weighting"), options, index=options.index(current), key=f"{_K}{e}.w",
             format_func=labelled(options, lambda w: _(w), key=f"{_K}{e}.w"), **moved)
    try:
        sc = _controls_scenario(base, e)        # the values just drawn, from the session state
    except ScenarioError as exc:
        text.show_error(exc, prefix=_("Not applied (nothing was solved or saved). "))
        return None
    return sc


def _solve(sc):
    """Solve ``sc`` in this process when quick, else on a worker: (Solution or None, where, s).
    A payload that a search of its motion proved too heavy is not solved (where: "too heavy")."""
    if _too_heavy(sc):
        return None, "too heavy", 0.0
    solver = live_solver()
    hit = solver.cached(sc)
    if hit is not None:
        return hit, ("ahead" if solver.solved_ahead(sc) else "cache"), 0.0
    expected = solver.expected_time(sc)
    t0 = time.perf_counter()
    if expected is None or expected < IN_PROCESS_BELOW:
        # waits for it if it is being solved ahead; stopped when a search beside it proves it too heavy
        r = solver.solve(sc, time_budget=LIVE_BUDGET, cancel=_Watch(sc))
        if r.solution.status is Status.CANCELLED and _too_heavy(sc):
            return None, "too heavy", time.perf_counter() - t0
        where = "ahead" if solver.solved_ahead(sc) else "warm" if r.warm else "cold"
        return r.solution, where, time.perf_counter() - t0
    solved = job_widgets.solve_many({"live": sc})["live"]
    if solved.solution is not None:
        solver.remember(sc, solved.solution)
    return solved.solution, "worker", time.perf_counter() - t0


def _specs(sol):
    """The live figures of ``sol`` (its deflections and torques, with the pins), built once."""
    n = sol.scenario.n
    cases, _skipped = pins.overlay({chart_text(_(weighting_of(sol.scenario))): sol}, sol, tr=i18n.rtl)
    token = sol.scenario.canonical_toml + pins.token()

    def build():
        out = {}
        for j in range(1, n + 1):
            out[f"deflection_{j}"] = charts.time_series_parts(cases, "deflection", j, tr=chart_text)
            out[f"torque_{j}"] = charts.torque_parts(cases, j, tr=chart_text)
        return out

    return figures.chart_specs(f"live|{token}", build)


def _arm_cases(sol):
    """The moving arm's cases of ``sol`` and their token (the figure is built once per position)."""
    return {chart_text(_(weighting_of(sol.scenario))): sol}, "live|" + sol.scenario.canonical_toml


def _draw_figures(specs, last):
    n = last.scenario.n
    figures.chart_pair(specs, "deflection", "live_", _("Joint deflections"), joints=n)
    figures.chart_pair(specs, "torque", "live_", _("Motor torques with their bounds"), joints=n)
    st.subheader(_("The arm, moving"))
    arm_view.show_arm(*_arm_cases(last), frames=ARM_FRAMES)


def show_live() -> None:
    """The live panel (the page stops after it).

    It is a fragment of the page (``st.fragment``): a move of one of its controls reruns the
    panel alone — not the router, the sidebar and the top of the page, and the browser redraws
    the panel only.  So the panel itself writes what follows the sliders outside it: the page's
    link (:func:`~flexjoint.app.state.set_scenario`) and the sidebar's scenario summary
    (:func:`~flexjoint.app.sidebar.redraw_summary`, in every run of the panel; the router has the
    sidebar leave its place empty, :func:`draws_summary`)."""
    _live_panel()


def draws_summary(url_path: str | None) -> bool:
    """Whether this run's page is in live mode, whose panel draws the sidebar's scenario summary
    (so the sidebar leaves its place empty: see :func:`flexjoint.app.sidebar.sidebar`)."""
    return url_path == "single_solve" and bool(st.session_state.get(LIVE_KEY))


@st.fragment
def _live_panel() -> None:
    state.show_flash()      # a callback's message in a rerun of the panel alone (a pin)
    summary = {"drawn": False}
    guard.guarded_call(N_("live mode"), _panel, summary)
    if not summary["drawn"]:       # the panel failed before it: the sidebar still shows the scenario
        guard.guarded_call(N_("sidebar"), sidebar.redraw_summary)


def _panel(summary: dict) -> None:
    """The controls, the solve of their position, its numbers and figures.  A quick solve (from
    the memory, or expected under :data:`QUICK_BELOW`) runs before anything is drawn, and its
    figures are built before too: the browser gets the whole panel in one burst and lays it out
    once.  A slower one draws the controls and "solving …" first."""
    base = state.scenario()
    try:
        sc = _controls_scenario(base, _epoch(base))   # the controls' values, before they are drawn
    except ScenarioError:
        sc = None                                     # _sliders shows the message
    if sc is not None and sc != base:
        state.set_scenario(sc, edited=True)
        st.session_state[_K + "set"] = sc           # a live change: the sliders keep their place
    quick = sc is not None and _quick(sc)
    if quick:
        answer, specs = _solved(sc)
    st.caption(_("Each change is solved at once, warm-started from the nearest scenario solved "
                 "before; the sidebar and the page's link follow the sliders."))
    drawn = _sliders(state.scenario())
    sidebar.redraw_summary()                          # the sidebar left its place empty
    summary["drawn"] = True
    if drawn is None or sc is None:
        return
    status, why = st.empty(), st.empty()
    if not quick:
        status.info(_("solving …"), icon=":material/hourglass_top:")
        answer, specs = _solved(sc)
    sol, where, seconds = answer
    ss = st.session_state
    if sol is not None and sol.success:
        status.success(_converged_text(sol, where, seconds))
    else:
        if where == "too heavy":
            status.warning(_("Not solved: more than this arm can carry on this motion. The figures "
                             "below are of the last converged position."))
        else:
            reason = text.message_text(sol.message) if sol is not None else _("the solve failed")
            status.warning(_("Not converged: {reason}. The figures below are of the last converged "
                             "position.").format(reason=reason))
        if sol is None or sol.status not in (Status.BUDGET, Status.CANCELLED):
            _explain(sc, why)
    last = ss.get(_K + "last")
    if last is None:
        return
    n = last.scenario.n
    cols = st.columns(n + 2)
    for i, (col, peak) in enumerate(zip(cols, last.peak_deflection)):
        col.metric(_("peak deflection, joint {i}").format(i=i + 1), f"{math.degrees(peak):.3f}°")
    cols[n].metric(_("RMS vibration"), f"{last.vibration_rms:.3g}")
    cols[n + 1].metric(_("peak torque"), f"{max(last.peak_torque):.1f} N·m")
    with st.expander(_("Compare: pin this position"), expanded=bool(pins.pinned()), icon=":material/push_pin:"):
        label = weighting_of(last.scenario)
        pins.controls({label: last}, last.scenario, "fj.live.pins", taken=[label, _(label)])
    _draw_figures(specs, last)
    if sol is not None and sol.success and where != "worker":
        # the next step either way of the control moved last, solved while this one is on screen
        # (after AHEAD_AFTER: this run's messages are sent first)
        live_solver().prefetch(next_positions(sc, ss.get(_K + "moved")), time_budget=5.0, delay=AHEAD_AFTER)


def _converged_text(sol, where: str, seconds: float) -> str:
    """The status line of a converged step: this step's solve time and where it was solved, or,
    for an answer from the memory, how long its own solve took (this step's is none)."""
    if where in _FROM_MEMORY:
        return _(_FROM_MEMORY[where]).format(s=ltr(f"{sol.wall_time:.2f} s"))
    return _("converged in {s} ({where})").format(s=ltr(f"{seconds:.2f} s"), where=_(_WHERE[where]))


def _too_heavy(sc) -> bool:
    """Whether a search of ``sc``'s motion (live mode's memory) proved its payload too heavy."""
    known = explanations().get(sc)
    return known is not None and known.reason == "too_heavy"


class _Watch:
    """The stop flag of a live solve (asked inside its collocation loop, at most every 50 ms):
    after :data:`EXPLAIN_AFTER` s it has the maximum payload of the motion searched beside the
    solve, unless the memory has it, and it stops the solve when that proves the payload too heavy
    (the failure that takes longest: the solver's iterate diverging, 20 s or more)."""

    def __init__(self, sc):
        self.sc, self.start, self.search = sc, time.monotonic(), None

    def __call__(self) -> bool:
        if time.monotonic() - self.start < EXPLAIN_AFTER:
            return False
        if self.search is None:
            if explanations().get(self.sc) is not None:
                return _too_heavy(self.sc)
            self.search = explanations().search(self.sc)
        return self.search.done() and _too_heavy(self.sc)


def _explain(sc, place) -> None:
    """Why ``sc`` failed, in numbers, in ``place``: its payload against its motion's maximum (as a
    normal Solve says it), from the memory, else searched and then remembered.  While it is
    searched, the panel says so; a move of a control meanwhile reruns the panel at once (the
    search goes on, and the next step of this motion takes its answer)."""
    known = explanations().get(sc)
    if known is None:
        search = explanations().search(sc)
        while not search.done():
            # written again at each poll: each write lets Streamlit stop this run for a newer one
            place.info(_("Finding how much this arm can carry on this motion …"),
                       icon=":material/hourglass_top:")
            wait([search], timeout=0.1)
        known = explanations().get(sc)
        if known is None:            # the search found no answer in its budget, or failed
            place.empty()
            return
    place.info(job_widgets.explanation_text(known), icon=":material/lightbulb:")


def _quick(sc) -> bool:
    """Whether ``sc`` is solved before (in the memory), expected in under :data:`QUICK_BELOW`, or
    known to be too heavy (not solved)."""
    if _too_heavy(sc):
        return True
    solver = live_solver()
    if solver.cached(sc) is not None:
        return True
    expected = solver.expected_time(sc)
    return expected is not None and expected < QUICK_BELOW


def _solved(sc):
    """Solve ``sc`` (see :func:`_solve`), keep it as the last converged position if it converged,
    and build the figures of the last converged position: ((solution, where, s), chart specs)."""
    answer = _solve(sc)
    sol = answer[0]
    ss = st.session_state
    if sol is not None and sol.success:
        ss[_K + "last"] = sol
    last = ss.get(_K + "last")
    if last is None:
        return answer, None
    arm_view.prepare(*_arm_cases(last), frames=ARM_FRAMES)
    return answer, _specs(last)
