"""AppTest: the single-solve page solves on the button only, shows metrics and figures,
refuses bad values with the field named, and overlays the two weightings."""
from __future__ import annotations

import json

from app_helpers import button, charts, number_input, open_page, replay_as_browser, texts


def test_solve_shows_metrics_and_the_papers_figures():
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    assert not at.exception
    assert replay_as_browser(at)["applied"] > 150        # the browser builds the result from the messages
    assert "converged" in texts(at.success)
    labels = [m.label for m in at.metric]
    for label in ("converged", "peak deflection |x5|", "peak deflection |x7|", "RMS vibration",
                  "cost (total)", "solve time"):
        assert label in labels
    table = at.table[0].value
    for row in ("cost: effort ½∫(r1 u1² + r2 u2²) dt", "boundary-condition residual",
                "collocation residual (max RMS)", "mesh nodes"):
        assert row in table.index
    # Figs. 5–8 for both joints, link angles, arm, path; the costates are drawn when opened
    assert len(charts(at)) == 12
    # the case's legend entry says which values it was solved at (issue 26.10)
    legend = "least effort (mp = 2 kg, k = 10000 N·m/rad, tf = 1 s)"
    assert json.loads(charts(at)[0].proto.spec)["encoding"]["color"]["scale"]["domain"] == [legend]
    downloads = [d.label for d in at.get("download_button")]
    assert downloads.count("PNG") == 12 and downloads.count("SVG") == 12
    assert any(label.startswith("CSV: least effort") for label in downloads)
    subheaders = texts(at.subheader)
    for fig in ("Fig. 5", "Fig. 6", "Fig. 7", "Fig. 8"):
        assert fig in subheaders
    # a rerun with nothing changed is served from the caches: same page, no new solve
    at.run()
    assert len(charts(at)) == 12 and not at.exception
    # opened, the costates: one small chart each (columns of two stack on a phone), one file of all
    at.session_state["fj.solve.costates"] = True
    at.run()
    assert len(charts(at)) == 12 + 8 and not at.exception
    downloads = [d.label for d in at.get("download_button")]
    assert downloads.count("PNG") == 13
    titles = [json.loads(c.proto.spec).get("title", {}) for c in charts(at)]
    assert sum("costate of x" in str(t) for t in titles) == 8


def test_bad_value_is_refused_with_its_field_and_nothing_is_solved():
    at = open_page("single_solve")
    number_input(at, "payload (kg)").set_value(-3.0)
    button(at, "Solve").click().run()
    assert not at.exception
    errors = texts(at.error)
    assert "payload.mass" in errors and "≥ 0" in errors
    assert "fj.solve.result" not in at.session_state
    assert not charts(at)
    # the session stays usable: a good value solves
    number_input(at, "payload (kg)").set_value(1.0)
    button(at, "Solve").click().run()
    assert "converged" in texts(at.success)
    assert at.session_state["fj.scenario"].payload == 1.0


def test_overlay_solves_both_weightings():
    at = open_page("single_solve")
    at.checkbox(key="fj.overlay").check().run()
    button(at, "Solve").click().run()
    assert not at.exception
    assert list(at.table[0].value.columns) == ["least effort", "least vibration"]
    # the vibration weights shrink the deflections (case 4-1, Figs. 5–6)
    peak = at.table[0].value.loc["peak deflection |x5| (deg)"].astype(float)
    assert peak["least vibration"] < peak["least effort"]


def test_second_method_check_agrees_with_the_solution():
    """'Check with a second method' solves the same problem by direct transcription (IPOPT)
    on a worker and shows how far apart the two are: on the default preset (least effort, no
    ramps) the torques agree within 1 % of their peak and the costs within 0.1 %."""
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    assert not [b for b in at.button if b.label.startswith("Check with a second method")][0].value
    button(at, "Check with a second method (direct transcription, IPOPT)").click().run()
    assert not at.exception
    table = at.table[-1].value
    assert "largest torque difference" in table.index and "cost, direct method" in table.index
    column = table.iloc[:, 0]
    assert column["compared with"] == "this solution"
    torque = float(column["largest torque difference"].split("(")[1].split("%")[0])
    assert torque < 1.0, column["largest torque difference"]
    cost = float(column["cost, direct method"].split("(")[1].split("%")[0])
    assert abs(cost) < 0.1, column["cost, direct method"]
    at.run()  # a rerun keeps the check (same solve)
    assert at.table[-1].value.equals(table)


def test_too_heavy_a_payload_is_explained_with_the_maximum_and_no_nan_table():
    at = open_page("single_solve")
    number_input(at, "payload (kg)").set_value(15.0)
    button(at, "Solve").click().run()
    assert not at.exception
    info = texts(at.info)
    assert "with these bounds this arm can carry at most 10.74 kg" in info and "you asked for 15 kg" in info
    assert not at.table and not charts(at) and not at.get("plotly_chart")
    # the session stays usable: a payload within reach solves and the moving arm is drawn
    number_input(at, "payload (kg)").set_value(2.0)
    button(at, "Solve").click().run()
    assert "converged" in texts(at.success) and "at most" not in texts(at.info)
    figs = at.get("plotly_chart")
    assert len(figs) == 1 and '"scaleanchor":"x"' in figs[0].proto.spec.replace(" ", "")


def test_a_page_opened_from_a_link_is_solved_at_once():
    from app_helpers import APP, TIMEOUT
    from streamlit.testing.v1 import AppTest

    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["preset"] = "case41b_least_vibration"
    at.query_params["payload.mass"] = "3"
    at.switch_page("app_pages/single_solve.py")
    at.run()
    assert not at.exception
    assert at.session_state["fj.scenario"].payload == 3.0
    assert "converged" in texts(at.success) and at.get("plotly_chart")
    # once: the next run does not solve again, and a reload of the result keeps it
    token = at.session_state["fj.solve.result"]["token"]
    at.run()
    assert at.session_state["fj.solve.result"]["token"] == token


def test_projector_mode_enlarges_every_chart():
    import json

    at = open_page("single_solve")
    button(at, "Solve").click().run()
    small = json.loads(at.get("vega_lite_chart")[0].proto.spec)
    at.toggle(key="fj.projector").set_value(True).run()
    assert not at.exception
    big = json.loads(at.get("vega_lite_chart")[0].proto.spec)
    assert small["config"]["axis"]["labelFontSize"] < 16 <= big["config"]["axis"]["labelFontSize"]
    assert big["config"]["title"]["fontSize"] >= 20
    arm = json.loads(at.get("plotly_chart")[0].proto.spec)
    assert arm["layout"]["font"]["size"] >= 20


def test_a_notice_survives_the_rerun_of_a_solve_that_changed_the_scenario():
    at = open_page("single_solve")
    at.session_state["fj.flash"] = [("info", "a one-time notice")]
    number_input(at, "payload (kg)").set_value(2.5)
    button(at, "Solve").click().run()          # the scenario changes: the page reruns, then solves
    assert not at.exception
    assert "a one-time notice" in texts(at.info) and "converged" in texts(at.success)
    at.run()
    assert "a one-time notice" not in texts(at.info)   # once


def _count_reruns(monkeypatch):
    """Record every mid-run rerun of the editors (the second script run a Solve used to need)."""
    from flexjoint.app import state
    calls, real = [], state.rerun_keeping_flash

    def counted():
        calls.append(1)
        real()
    monkeypatch.setattr(state, "rerun_keeping_flash", counted)
    return calls


def test_a_solve_with_edits_applies_them_in_its_callback_and_solves_in_that_run(monkeypatch):
    """Solve's callback reads every kind of the form's inputs (numbers, vectors, the bounds' choice,
    both poses, a tip point) before the page runs: the run the click starts solves the new
    scenario and draws its sidebar — no second run."""
    reruns = _count_reruns(monkeypatch)
    at = open_page("single_solve")
    number_input(at, "payload (kg)").set_value(2.7)
    number_input(at, "stiffness, joint 2 (N·m/rad)").set_value(4000.0)
    number_input(at, "W2: w8 on x8").set_value(50.0)
    number_input(at, "final time (s)").set_value(1.2)
    [bounds] = [s for s in at.selectbox if s.label == "torque bounds"]
    bounds.set_value("constant")
    number_input(at, "θ1 (deg)", 0).set_value(10.0)                 # the start pose's first angle
    [end_kind] = [r for r in at.radio if r.label == "given as"][1:]
    end_kind.set_value("point")
    number_input(at, "tip x (m)", 1).set_value(1.2)
    number_input(at, "tip y (m)", 1).set_value(0.9)
    button(at, "Solve").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert reruns == []
    sc = at.session_state["fj.scenario"]
    assert (sc.payload, sc.k[1], sc.tf, sc.bounds, sc.W2[3]) == (2.7, 4000.0, 1.2, "constant", 50.0)
    assert round(sc.start.joints_deg[0], 9) == 10.0
    assert sc.end.kind == "point" and tuple(sc.end.point) == (1.2, 0.9)
    result = at.session_state["fj.solve.result"]
    assert result["scenario"] == sc and "converged" in texts(at.success)
    assert "2.7 kg" in texts(at.sidebar.markdown) or "2.7 kg" in str([e.value for e in at.sidebar])
    # the form is drawn with the new scenario's values; a second Solve does not re-solve
    assert number_input(at, "payload (kg)").value == 2.7
    version = at.session_state["fj.version"]
    button(at, "Solve").click().run()
    assert at.session_state["fj.version"] == version and reruns == []


def test_a_refused_value_in_the_form_is_named_beside_it_and_nothing_changes(monkeypatch):
    reruns = _count_reruns(monkeypatch)
    at = open_page("single_solve")
    before = at.session_state["fj.scenario"]
    number_input(at, "final time (s)").set_value(-1.0)
    button(at, "Solve").click().run()
    assert not at.exception
    assert "motion.tf" in texts(at.error)
    assert at.session_state["fj.scenario"] == before and reruns == []
    assert "fj.solve.result" not in at.session_state


def test_a_solve_whose_run_is_interrupted_is_done_by_the_next_run(monkeypatch):
    """A second click (or Enter in a field, which submits the form) while the Solve's run is busy
    starts a new run: the Solve must not be lost with the first one."""
    import streamlit as st

    from flexjoint.app import job_widgets
    real, calls = job_widgets.solve_many, []

    def interrupted_once(scenarios, *args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            st.rerun()                # what a new click does to the busy run
        return real(scenarios, *args, **kwargs)
    monkeypatch.setattr(job_widgets, "solve_many", interrupted_once)
    at = open_page("single_solve")
    number_input(at, "payload (kg)").set_value(3.3)
    button(at, "Solve").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert len(calls) == 2
    assert at.session_state["fj.solve.result"]["scenario"].payload == 3.3
    assert "converged" in texts(at.success)
    at.run()                          # done: the next run does not solve again
    assert len(calls) == 2


def test_a_link_solve_whose_run_is_interrupted_is_done_by_the_next_run(monkeypatch):
    """A page opened from a link solves it at once; a click that replaces that run half-way (e.g.
    right after a server restart) must not use up the request: the next run solves."""
    import streamlit as st
    from app_helpers import APP, TIMEOUT
    from streamlit.testing.v1 import AppTest

    from flexjoint.app import job_widgets
    real, calls = job_widgets.solve_many, []

    def interrupted_once(scenarios, *args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            st.rerun()                # what the visitor's click does to the busy run
        return real(scenarios, *args, **kwargs)
    monkeypatch.setattr(job_widgets, "solve_many", interrupted_once)
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["preset"] = "case41b_least_vibration"
    at.query_params["payload.mass"] = "3.1"
    at.switch_page("app_pages/single_solve.py")
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert len(calls) == 2 and at.session_state["fj.solve.result"]["scenario"].payload == 3.1
    assert "fj.link.solve" not in at.session_state       # answered
    at.run()
    assert len(calls) == 2


def test_a_solve_that_changes_only_numbers_keeps_the_forms_widgets():
    """The quick form's own Solve of new numbers keeps its widgets (their keys), which show the new
    values already: the browser updates them instead of building two dozen inputs again.  A new
    pose, or a scenario set from elsewhere (here the weighting buttons), gets new widgets."""
    at = open_page("single_solve")

    def keys():
        return {w.key for w in at.number_input}

    first = keys()
    number_input(at, "payload (kg)").set_value(3.1)
    number_input(at, "W2: w8 on x8").set_value(50.0)
    button(at, "Solve").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert at.session_state["fj.scenario"].payload == 3.1 and "converged" in texts(at.success)
    assert keys() == first                                   # the same widgets, showing the new values
    assert number_input(at, "payload (kg)").value == 3.1
    assert number_input(at, "W2: w8 on x8").value == 50.0
    number_input(at, "payload (kg)").set_value(3.3)          # and the next Solve reads them
    button(at, "Solve").click().run()
    assert at.session_state["fj.scenario"].payload == 3.3 and keys() == first
    # a scenario set from outside the form: new widgets, with its values
    button(at, "Least-vibration weights").click().run()
    assert keys().isdisjoint(first)
    assert number_input(at, "W2: w8 on x8").value == 100.0 and number_input(at, "payload (kg)").value == 3.3
    # a new pose changes which inputs the form shows: new widgets too
    second = keys()
    number_input(at, "θ1 (deg)", 0).set_value(10.0)
    button(at, "Solve").click().run()
    assert not at.exception and keys().isdisjoint(second)
    assert round(at.session_state["fj.scenario"].start.joints_deg[0], 9) == 10.0
