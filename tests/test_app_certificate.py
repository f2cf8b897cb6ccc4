"""AppTest: the single-solve page's "Check Pontryagin's conditions" section (issue 27, part 1):
closed, it computes nothing; opened, a table of every condition with its residual, tolerance and
verdict, H(t) and ∂H/∂u per joint (bound-riding intervals shaded), one sentence per joint on its
bounds and a CSV, for n = 1 … 4, and in Persian."""
from __future__ import annotations

import json

import pytest
from app_helpers import APP, TIMEOUT, button, chart_titles, charts, open_page, replay_as_browser, texts
from streamlit.testing.v1 import AppTest

from flexjoint.files.presets import load_preset
from flexjoint.solvers.certificate import CONDITIONS

KEY = "fj.solve.certificate"


def _solved(name, payload=None):
    sc = load_preset(name)
    if payload is not None:
        sc = sc.replace(payload=payload)
    at = open_page("single_solve", sc)
    button(at, "Solve").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert "converged" in texts(at.success)
    return at


@pytest.mark.slow
@pytest.mark.parametrize("name, n", [("one_link_flexible", 1), ("table1_base", 2),
                                     ("three_link_flexible", 3), ("four_link_flexible", 4)])
def test_the_section_checks_every_condition_for_n_joints(name, n):
    at = _solved(name)
    assert "Check Pontryagin's conditions: why this motion is optimal" in [e.label for e in at.expander]
    before = len(charts(at))
    assert not [t for t in chart_titles(at) if "Hamiltonian" in t]          # closed: nothing computed
    at.session_state[KEY] = True
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    replay_as_browser(at)
    assert "All 8 conditions hold within their tolerances." in texts(at.success)
    table = at.dataframe[-1].value
    assert list(table["holds"]) == ["✓"] * len(CONDITIONS)
    assert len(table) == len(CONDITIONS)
    titles = chart_titles(at)
    assert len(charts(at)) == before + 1 + n
    assert "Hamiltonian H(t): constant on the optimal arc" in titles
    assert [t for t in titles if t.endswith(": ∂H/∂u")] == [f"joint {j}: ∂H/∂u" for j in range(1, n + 1)]
    sentences = [line for line in texts(at.markdown).splitlines() if line.startswith("- Joint ")]
    assert len(sentences) == n
    assert "CSV: the conditions" in [d.label for d in at.get("download_button")]


@pytest.mark.slow
def test_a_torque_riding_the_speed_line_is_named_and_shaded():
    at = _solved("table1_base", payload=8.0)
    at.session_state[KEY] = True
    at.run()
    assert not at.exception
    lines = texts(at.markdown)
    assert "- Joint 1 rides the speed–torque line (eq. 36): upper bound from 0.000 to 0.4" in lines
    # the first joint's ∂H/∂u chart shades its arc
    spec = next(json.loads(c.proto.spec) for c in charts(at)
                if json.loads(c.proto.spec).get("title", {}).get("text") == "joint 1: ∂H/∂u")
    assert any(layer.get("mark", {}).get("type") == "rect" for layer in spec["layer"])


@pytest.mark.slow
def test_the_section_in_persian():
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.query_params["lang"] = "fa"
    at.switch_page("app_pages/single_solve.py")
    at.run()
    button(at, "حل").click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert "وارسی شرایط پونتریاگن: چرا این حرکت بهینه است" in [e.label for e in at.expander]
    at.session_state[KEY] = True
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert "هر 8 شرط در حد تلورانس خود برقرارند." in texts(at.success)
    assert list(at.dataframe[-1].value.columns)[:4] == ["شرط", "باقیمانده", "تلورانس", "برقرار"]
    assert "All 8 conditions" not in texts(at.success)


@pytest.mark.slow
def test_the_second_method_shows_its_costates_dashed_over_the_indirect_ones():
    """Issue 27, part 2: after 'Check with a second method' the table gives the largest costate
    difference, and the costates' panels draw the direct method's estimates dashed."""
    at = _solved("table1_base")
    button(at, "Check with a second method (direct transcription, IPOPT)").click().run()
    assert not at.exception, [e.value for e in at.exception]
    table = at.table[-1].value if "largest costate difference" in at.table[-1].value.index else at.table[0].value
    cell = table.loc["largest costate difference"].iloc[0]
    share = float(cell.split("%")[0].strip("\u2066\u2069 "))
    assert share < 2.0, cell                                 # 200 intervals: within 2 % of the peak
    at.session_state["fj.solve.costates"] = True
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert "Dashed: the direct method's estimates" in texts(at.caption)
    panels = [json.loads(c.proto.spec) for c in charts(at)
              if "(costate of x" in str(json.loads(c.proto.spec).get("title", ""))]
    assert len(panels) == 8
    for spec in panels:
        assert spec["encoding"]["strokeDash"]["field"] == "method"
