"""AppTest: live mode of the single-solve page — sliders re-solve at once, warm from a neighbour."""
from __future__ import annotations

import re

import pytest

from app_helpers import charts, open_page, replay_as_browser, texts
from flexjoint.files.presets import load_preset


def _live(at):
    at.toggle(key="fj.live").set_value(True).run()
    assert not at.exception, [e.value for e in at.exception]
    return at


def _slider(at, suffix):
    return next(s for s in at.slider if s.key.endswith(suffix))


def test_live_mode_solves_at_once_and_follows_the_sliders():
    at = _live(open_page("single_solve", load_preset("table1_base")))
    # solved now, or (an earlier test of this process solved the same scenario) from the memory
    assert re.search(r"converged (in|\(solved (before|ahead) in) ", texts(at.success)), texts(at.success)
    assert len(charts(at)) == 4                          # deflection and torque, both joints
    intro = texts(at.markdown)
    assert "every move of a slider solves at once" in intro and "press Solve" not in intro
    first = {m.label: m.value for m in at.metric}
    _slider(at, ".payload").set_value(4.0).run()
    assert not at.exception
    assert at.session_state["fj.scenario"].payload == 4.0   # the sidebar and the link follow
    assert "**payload**: 4 kg" in texts(at.sidebar.markdown)   # drawn in this very run
    assert "warm start" in texts(at.success)
    after = {m.label: m.value for m in at.metric}
    assert after["peak deflection, joint 1"] != first["peak deflection, joint 1"]
    # the stiffness slider is logarithmic: its positions are 4 per decade
    k = next(s for s in at.select_slider if s.key.endswith(".k"))
    assert 1000.0 in k.options or "1,000" in k.options
    k.set_value(1000.0).run()
    assert at.session_state["fj.scenario"].k == (1000.0, 1000.0)
    # a position solved before comes from the memory
    _slider(at, ".payload").set_value(2.0).run()
    k = next(s for s in at.select_slider if s.key.endswith(".k"))
    k.set_value(10000.0).run()
    said = texts(at.success)
    assert "solved before" in said
    # not "converged in 0.00 s (solved before)": the time is its own solve's (issue 26.10)
    kept = at.session_state["fj.live.last"]
    assert "0.00 s" not in said and f"solved before in {kept.wall_time:.2f} s" in said, said


def _arm_payload(at):
    """The payload the moving arm (the live panel's Plotly figure) is drawn with, from its hover text."""
    import json
    import re
    figs = [json.loads(el.proto.spec) for el in at.get("plotly_chart")]
    assert len(figs) == 1, len(figs)
    hover = next(t["hovertemplate"] for t in figs[0]["data"] if t.get("marker", {}).get("symbol") == "square")
    return float(re.search(r"payload ([\d.]+) kg", hover).group(1))


def test_live_mode_shows_the_arm_moving_and_it_follows_the_sliders():
    """Issue 26.10: live mode had no moving arm; it is drawn for the last converged position."""
    at = _live(open_page("single_solve", load_preset("table1_base")))
    assert _arm_payload(at) == 2.0
    tree = replay_as_browser(at)
    _slider(at, ".payload").set_value(3.5).run()
    assert not at.exception
    assert _arm_payload(at) == 3.5
    assert replay_as_browser(at, tree)["applied"] > 20


def test_the_browser_can_build_live_mode_from_the_messages_and_the_sidebar_follows():
    """The run that turns live mode on, and a slider step (a rerun of the panel alone), replayed
    as the browser builds its tree from the messages in the server's order.  The sidebar used to
    draw its scenario summary and the panel draw it again in the same run: Streamlit's queue then
    sent a block inside the summary's place before the place itself was replaced, the browser
    stopped at "Cannot set a node at a delta path" and the page went blank (one CI run in four)."""
    at = open_page("single_solve", load_preset("table1_base"))
    assert "**payload**: 2 kg" in texts(at.sidebar.markdown)      # not in live mode: the sidebar's own
    _live(at)
    tree = replay_as_browser(at)
    assert tree["applied"] > 20
    side = texts(at.sidebar.markdown)
    assert side.count("**Current scenario**") == 1 and "**payload**: 2 kg" in side   # drawn once, by the panel
    _slider(at, ".payload").set_value(2.5).run()
    assert not at.exception
    assert replay_as_browser(at, tree)["applied"] > 20              # on the tree the browser holds
    side = texts(at.sidebar.markdown)
    assert side.count("**Current scenario**") == 1 and "**payload**: 2.5 kg" in side
    at.toggle(key="fj.live").set_value(False).run()                  # back: the sidebar draws it again
    assert replay_as_browser(at)["applied"] > 20
    assert texts(at.sidebar.markdown).count("**Current scenario**") == 1


def test_a_change_that_does_not_converge_keeps_the_last_figures():
    at = _live(open_page("single_solve", load_preset("table1_base")))
    _slider(at, ".payload").set_value(15.0).run()
    assert not at.exception
    warned = texts(at.warning)      # failed, or stopped by the search that proved it too heavy
    assert "Not converged" in warned or "Not solved: more than this arm can carry" in warned, warned
    assert len(charts(at)) == 4                          # the last converged position stays
    assert at.session_state["fj.live.last"].payload == 2.0


@pytest.mark.slow
def test_a_payload_too_heavy_is_explained_in_numbers_and_then_not_solved_again(monkeypatch):
    """Issue 26.4: stiffness down 3 steps, tf down 3, payload to 20 kg said only "Not converged:
    failed: the integration produced NaN …".  Live mode now says what a normal Solve says: at most
    X kg in tf s, you asked for Y kg (the maximum searched beside a solve that takes long, which it
    stops when the payload is proved too heavy); and a later step of the same motion that the search
    proved too heavy is answered at once, without a solve."""
    from flexjoint.app import job_widgets
    from flexjoint.solvers.live import LiveSolver
    from flexjoint.studies.explain import _two_decimals
    base = load_preset("table1_base").replace(k=(1780.0, 1780.0), tf=0.85)
    at = _live(open_page("single_solve", base))
    assert "converged in" in texts(at.success)
    tree = replay_as_browser(at)
    _slider(at, ".payload").set_value(20.0).run()
    assert not at.exception, [e.value for e in at.exception]
    assert replay_as_browser(at, tree)["applied"] > 20       # a rerun of the panel alone
    # the solve failed, or the search beside it proved the payload too heavy first and stopped it
    warned = texts(at.warning)
    assert "Not converged" in warned or "Not solved: more than this arm can carry" in warned, warned
    said = texts(at.info)
    assert "this arm can carry at most" in said and "in 0.85 s; you asked for 20 kg" in said, said
    from flexjoint.app.live_view import explanations
    most = explanations().get(at.session_state["fj.scenario"])
    assert most.reason == "too_heavy" and most.bracket[1] < 20.0
    assert f"at most {_two_decimals(most.maximum, most.bracket[1]):.2f} kg" in said   # the search's number
    assert len(charts(at)) == 4 and at.session_state["fj.live.last"].payload == 2.0
    # another payload above the maximum: explained from the memory, not solved again
    solves = []
    for owner, name in ((LiveSolver, "solve"), (job_widgets, "solve_many")):
        original = getattr(owner, name)
        monkeypatch.setattr(owner, name, lambda *a, _f=original, **k: solves.append(a) or _f(*a, **k))
    _slider(at, ".payload").set_value(15.0).run()
    assert not at.exception
    assert "Not solved: more than this arm can carry" in texts(at.warning)
    assert "you asked for 15 kg" in texts(at.info) and not solves
    assert replay_as_browser(at, tree)["applied"] > 20


@pytest.mark.slow
def test_weighting_and_each_joint_in_live_mode():
    at = _live(open_page("single_solve", load_preset("table1_base")))
    at.radio(key=next(r.key for r in at.radio if r.key.endswith(".w"))).set_value("least vibration").run()
    assert at.session_state["fj.scenario"].W2 == (1.0, 1.0, 100.0, 100.0)
    at.checkbox(key=next(c.key for c in at.checkbox if c.key.endswith(".each"))).check().run()
    k2 = next(s for s in at.select_slider if s.key.endswith(".k1"))
    k2.set_value(5620.0).run()
    assert at.session_state["fj.scenario"].k == (10000.0, 5620.0)
    assert "converged in" in texts(at.success)


def test_the_next_step_either_way_is_solved_ahead():
    """After a step, the control's next position either way is solved in the background while the
    answer is on screen; the step there is answered from it (and says so)."""
    from flexjoint.app.live_view import live_solver, next_positions
    at = _live(open_page("single_solve", load_preset("table1_base")))
    _slider(at, ".payload").set_value(3.0).run()
    assert not at.exception
    sc = at.session_state["fj.scenario"]
    ahead = next_positions(sc, "payload")
    assert [a.payload for a in ahead] == [3.1, 2.9]
    assert live_solver().idle(timeout=120)
    assert all(live_solver().cached(a) is not None for a in ahead)
    _slider(at, ".payload").set_value(3.1).run()
    said = texts(at.success)
    assert "solved ahead" in said, said
    ahead_solution = live_solver().cached(ahead[0])
    assert "0.00 s" not in said and f"solved ahead in {ahead_solution.wall_time:.2f} s" in said, said
    # the stiffness slider's neighbours are its own positions (4 per decade), every joint at once
    k = next_positions(sc.replace(k=(10000.0, 10000.0)), "k")
    assert sorted(x.k for x in k) == [(5620.0, 5620.0), (17800.0, 17800.0)]
    one = next_positions(sc.replace(k=(10000.0, 10000.0)), "k2")
    assert sorted(x.k for x in one) == [(10000.0, 5620.0), (10000.0, 17800.0)]
