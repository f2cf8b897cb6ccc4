"""AppTest: arms of one and three joints in the app (issue 12) — the presets load, solve on the
single-solve page with one panel per joint, run the robust maximum payload, and the full editor
changes the number of joints; the derivation page shows a chosen n."""
from __future__ import annotations

import json

import pytest

from app_helpers import (TIMEOUT, button, chart_titles, charts, has_metric, number_input, number_inputs, open_page,
                         run_until, texts)
from flexjoint.files.presets import load_preset, scenario_to_toml


def solve_preset(name):
    at = open_page("single_solve", load_preset(name))
    button(at, "Solve").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert "converged" in texts(at.success)
    return at


def check_single_solve(at, n):
    deflections = [f"x{2 * n + 2 * i + 1}" for i in range(n)]
    labels = [m.label for m in at.metric]
    assert [f"peak deflection |{x}|" for x in deflections] == [l for l in labels if l.startswith("peak")]
    # one panel per joint for Figs. 5–8 and the link angles, then the arm and the path (the
    # costates are drawn when their section is opened)
    assert len(charts(at)) == 5 * n + 2
    titles = chart_titles(at)
    for quantity in ("deflection", "deflection rate", "motor speed", "link angle"):
        assert [t for t in titles if t.endswith(f": {quantity}")] == \
            [f"joint {j}: {quantity}" for j in range(1, n + 1)]
    assert [t for t in titles if "torque u" in t] == [f"joint {j}: torque u{j} and its bounds"
                                                      for j in range(1, n + 1)]
    assert not [t for t in titles if "Fig." in t]  # the paper's figure numbers are of two joints
    subheaders = texts(at.subheader)
    assert f"Joint deflections {', '.join(deflections)} (as Fig. 5 for two joints)" in subheaders
    assert f"Costates x{4 * n + 1} … x{8 * n}: the price of each state" in [e.label for e in at.expander]
    at.session_state["fj.solve.costates"] = True          # opened: one small chart per costate
    at.run()
    titles = [json.loads(c.proto.spec).get("title", {}).get("text", "") for c in charts(at)]
    names = [t for t in titles if "(costate of x" in t]   # in state order
    assert len(names) == 4 * n and names[0].startswith(f"x{4 * n + 1} (costate of x1")
    table = at.table[0].value
    assert [r for r in table.index if r.startswith("peak deflection")] == \
        [f"peak deflection |{x}| (deg)" for x in deflections]
    assert f"RMS vibration (x{2 * n + 1} … x{4 * n})" in table.index
    downloads = [d.label for d in at.get("download_button")]
    assert downloads.count("PNG") == 5 * n + 3          # the costates' one file among them
    assert any(label.startswith("CSV: least effort") for label in downloads)
    # a tip point is for two joints only: its inputs are off, and the form says why
    assert number_input(at, "tip x (m)").disabled and number_input(at, "tip y (m)").disabled
    assert "two joints only" in texts(at.caption)
    angles = {n_.label for n_ in number_inputs(at) if n_.label.startswith("θ")}  # start and end poses
    assert angles == {f"θ{2 * i + 1} (deg)" for i in range(n)}


@pytest.mark.slow
def test_one_link_preset_solves_with_one_panel_per_joint():
    at = solve_preset("one_link_flexible")
    check_single_solve(at, 1)
    assert "1 flexible joint" in texts(at.sidebar.markdown)


@pytest.mark.slow
def test_three_link_preset_solves_with_one_panel_per_joint():
    at = solve_preset("three_link_flexible")
    check_single_solve(at, 3)
    assert "stiffness k1, k2, k3" in texts(at.sidebar.markdown)
    # the second method: a comparison, or (while the direct method is of two joints) a message
    # naming arm.n — never a traceback
    button(at, "Check with a second method (direct transcription, IPOPT)").click().run()
    assert not at.exception, [e.value for e in at.exception]
    column = at.table[-1].value.iloc[:, 0]
    assert "cost, direct method" in column.index or "arm.n" in column["direct method"]


@pytest.mark.slow
@pytest.mark.parametrize("name, n", [("one_link_flexible", 1), ("three_link_flexible", 3)])
def test_robust_maximum_payload_of_one_and_three_joints(name, n):
    at = open_page("max_payload", load_preset(name))
    assert f"{n} joint" in texts(at.markdown)
    at.radio(key="fj.payload.method").set_value("robust").run()
    button(at, "Find the maximum payload").click().run()
    run_until(at, has_metric("maximum payload found"))
    assert not at.exception, [e.value for e in at.exception]
    metrics = {m.label: m.value for m in at.metric}
    found = float(metrics["maximum payload found"].split()[0])
    assert found > 0
    assert "the paper's case 4-2 is of two joints" in texts(at.caption)
    # the trajectory the search ended on: history, then torques, deflections, motor speeds per joint
    assert len(charts(at)) == 1 + 3 * n
    assert any(d.label.startswith("CSV: robust search") for d in at.get("download_button"))


def full_editor(at):
    at.radio(key="fj.panel.tool").set_value("Edit every field").run()
    return at


def joints_box(at):
    return [s for s in at.selectbox if s.label == "number of joints n"][0]


@pytest.mark.slow
def test_changing_the_number_of_joints_resizes_every_list():
    at = full_editor(open_page())  # Home: the full editor's are the only number inputs
    assert joints_box(at).value == 2
    joints_box(at).set_value(3).run()
    # nothing changes before the offer is taken; it says what will happen
    assert at.session_state["fj.scenario"].n == 2
    assert "joint 3 repeats joint 2's values" in texts(at.info)
    button(at, "Change to 3 joints").click().run()
    assert not at.exception, [e.value for e in at.exception]
    sc = at.session_state["fj.scenario"]
    assert sc.n == 3 and sc.k == (10000.0,) * 3 and sc.L == (1.0,) * 3
    assert sc.start.joints_deg == (60.0, -120.0, -120.0) and sc.end.joints_deg == (120.0, -60.0, -60.0)
    assert len(sc.W1) == len(sc.W2) == 6
    assert "The arm has 3 joints now" in texts(at.success)
    assert "3 flexible joints" in texts(at.sidebar.markdown)
    # rows per joint in the editor; a value of the new joint is applied like any other
    full_editor(at)
    inputs = {n.label: n for n in number_inputs(at)}
    assert "stiffness, joint 3 (N·m/rad)" in inputs and "W1: w11 on x11" in inputs
    inputs["stiffness, joint 3 (N·m/rad)"].set_value(4000.0)
    button(at, "Apply").click().run()
    assert at.session_state["fj.scenario"].k == (10000.0, 10000.0, 4000.0)
    # and back down to one joint: the lists are cut
    full_editor(at)
    joints_box(at).set_value(1).run()
    assert "the values of joints 2 … 3 are dropped" in texts(at.info)
    button(at, "Change to 1 joint").click().run()
    sc = at.session_state["fj.scenario"]
    assert sc.n == 1 and sc.k == (10000.0,) and sc.start.joints_deg == (60.0,)


@pytest.mark.slow
def test_least_vibration_weights_survive_a_change_of_joints():
    sc = load_preset("case41b_least_vibration")
    at = full_editor(open_page("single_solve", sc))  # the weighting buttons' caption
    joints_box(at).set_value(3).run()
    button(at, "Change to 3 joints").click().run()
    sc = at.session_state["fj.scenario"]
    assert sc.W2 == (1.0, 1.0, 1.0, 100.0, 100.0, 100.0) and sc.W1 == (1.0,) * 6
    assert "Current weighting: least vibration" in texts(at.caption)


def test_a_change_of_joints_that_the_scenario_refuses_is_named():
    # the two poses differ only in joint 2: one joint would move from the start to itself
    sc = load_preset("table1_base").with_values({"motion.end.joints_deg": [60.0, -60.0]})
    at = full_editor(open_page("single_solve", sc))
    joints_box(at).set_value(1).run()
    button(at, "Change to 1 joint").click().run()
    assert not at.exception
    assert "Not changed to 1 joints" in texts(at.error) and "motion.end" in texts(at.error)
    assert at.session_state["fj.scenario"].n == 2


def tool(at, name):
    at.radio(key="fj.panel.tool").set_value(name).run()
    return at


def test_upload_of_a_three_joint_preset_and_a_list_of_the_wrong_length():
    at = tool(open_page(), "Upload a preset file")
    three = load_preset("three_link_flexible").replace(payload=1.5)
    at.file_uploader[0].set_value(("three.toml", scenario_to_toml(three).encode(), "application/toml"))
    at.run()
    assert not at.exception
    assert at.session_state["fj.scenario"].n == 3 and at.session_state["fj.scenario"].payload == 1.5
    before = at.session_state["fj.scenario"]
    bad = scenario_to_toml(three).replace("k = [5000.0, 5000.0, 5000.0]", "k = [5000.0, 5000.0]")
    assert bad != scenario_to_toml(three)
    tool(at, "Upload a preset file")
    at.file_uploader[0].set_value(("bad.toml", bad.encode(), "application/toml"))
    at.run()
    assert not at.exception
    error = texts(at.error)
    assert "arm.k" in error and "3 numbers" in error
    assert at.session_state["fj.scenario"] == before


def test_download_of_a_three_joint_scenario_reads_back():
    from flexjoint.files.presets import scenario_from_toml_bytes
    at = tool(open_page("single_solve", load_preset("three_link_flexible")), "Save, reset, download")
    assert [d for d in at.get("download_button") if d.label == "Download scenario (TOML)"]
    from flexjoint.files import export  # what the button sends when clicked
    assert scenario_from_toml_bytes(export.scenario_toml(at.session_state["fj.scenario"])) == \
        at.session_state["fj.scenario"]


def test_workspace_map_is_refused_for_other_than_two_joints():
    at = open_page("sweeps", load_preset("one_link_flexible"))
    at.radio(key="fj.sweeps.mode").set_value("Workspace load-capacity map").run()
    assert not at.exception
    assert "two joints only" in texts(at.info)
    assert not [b for b in at.button if b.label == "Run"]


@pytest.mark.slow
def test_derivation_page_shows_one_joint(tmp_path, monkeypatch):
    from flexjoint.app import derivation_cache
    monkeypatch.setattr(derivation_cache, "rows_cache_dir", lambda: tmp_path)
    at = open_page("derivation")
    assert at.radio(key="fj.derivation.n").value == 2  # the paper's arm by default
    at.radio(key="fj.derivation.n").set_value(1).run()
    assert not at.exception
    run_until(at, lambda at: at.header and at.header[0].value == "1. Energies", every=0.5)
    assert "arm of **1 joint**" in "\n".join(m.value for m in at.markdown)
    at.radio(key="fj.derivation.step").set_value("All steps").run()
    assert not at.exception, [e.value for e in at.exception]
    assert len(at.header) == 9
    assert at.header[6].value == "7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14)"
    assert not [w for w in at.warning if "differs" in w.value]  # no eq. 33 comparison for n = 1
    assert any(r"\dot x_{5} =" in e.value for e in at.latex)    # the costate of x1 is x5
    assert list(tmp_path.glob("derivation-rows-n1-*.json"))     # kept on disk for next time
    tex = [d for d in at.get("download_button") if d.label.startswith("Download the whole")]
    assert tex
    at.radio(key="fj.derivation.n").set_value(2).run()  # back to the paper's arm and its comparison
    at.radio(key="fj.derivation.step").set_value("7. Costates (eq. 33)").run()
    assert len([w for w in at.warning if "differs" in w.value]) == 6


@pytest.mark.slow
def test_derivation_page_derives_three_joints_in_the_background(tmp_path, monkeypatch):
    """Cold: the page says it is deriving and returns at once; the steps appear when it is done."""
    from flexjoint.app import derivation_cache
    monkeypatch.setattr(derivation_cache, "rows_cache_dir", lambda: tmp_path)
    at = open_page("derivation")
    at.radio(key="fj.derivation.n").set_value(3).run(timeout=10)  # never blocked by sympy
    assert not at.exception
    if not at.header:  # not derived in this process yet
        assert "Deriving the model of 3 joints" in texts(at.info)
    run_until(at, lambda at: at.header and at.header[0].value == "1. Energies", timeout=TIMEOUT, every=1)
    at.radio(key="fj.derivation.step").set_value("4. State space (eq. 29)").run()
    assert not at.exception
    assert any(r"\dot x_{12} =" in e.value for e in at.latex)
    assert any(r"\ddot\theta_{5}" in e.value for e in at.latex)


@pytest.mark.slow
def test_a_resized_arm_is_restored_from_the_pages_link():
    """After n is changed in the editor, the page's link carries every resized list, so that a new
    session (a reload, a shared link) gets the same arm of three joints."""
    from streamlit.testing.v1 import AppTest

    from app_helpers import APP
    at = full_editor(open_page())
    joints_box(at).set_value(3).run()
    button(at, "Change to 3 joints").click().run()
    sc = at.session_state["fj.scenario"]
    params = {k: (v[0] if isinstance(v, list) else v) for k, v in at.query_params.items()}
    assert params["arm.n"] == "3" and params["preset"] == "table1_base"
    fresh = AppTest.from_file(APP, default_timeout=TIMEOUT)
    for k, v in params.items():
        fresh.query_params[k] = v
    fresh.switch_page("app_pages/single_solve.py")
    fresh.run()
    assert not fresh.exception, [e.value for e in fresh.exception]
    assert fresh.session_state["fj.scenario"] == sc


@pytest.mark.slow
def test_a_sweep_of_the_stiffness_of_three_joints():
    """A per-joint key is swept alike on every joint of a three-joint arm; the peak deflection's
    axis names the arm's deflections."""
    at = open_page("sweeps", load_preset("three_link_flexible"))
    at.selectbox(key="fj.sweeps.first.key").set_value("arm.k").run()
    assert "(every joint alike)" in texts(at.caption)
    at.slider(key="fj.sweeps.first.n.arm.k").set_value(2).run()
    at.selectbox(key="fj.sweeps.metric").set_value("peak-deflection").run()
    button(at, "Run").click().run()
    run_until(at, lambda a: any(h.value == "Results" for h in a.header))
    assert not at.exception, [e.value for e in at.exception]
    table = at.dataframe[-1].value
    assert list(table["status"]) == ["converged", "converged"]
    spec = json.loads(charts(at)[0].proto.spec)
    assert spec["encoding"]["y"]["title"] == "peak deflection max(|x7|, |x9|, |x11|) (rad)"
