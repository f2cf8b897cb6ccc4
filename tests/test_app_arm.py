"""The moving arm on a page (flexjoint.app.arm_view), through Streamlit's AppTest."""
import json

from streamlit.testing.v1 import AppTest


def _page(two):
    from flexjoint.app.arm_view import show_arm
    from flexjoint.files.presets import load_preset
    from flexjoint.model.scenario import with_weighting
    from flexjoint.solvers.solve import solve

    sc = load_preset("table1_base")
    cases = {"least effort": solve(sc)}
    if two:
        cases["least vibration"] = solve(with_weighting(sc, "least vibration"))
    show_arm(cases, token=f"test-{len(cases)}")


def _run(two):
    at = AppTest.from_function(_page, args=(two,), default_timeout=120)
    at.run()
    return at


def _figures(at):
    return [json.loads(el.proto.spec) for el in at.get("plotly_chart")]


def test_one_case_is_one_animated_figure_with_equal_scale():
    at = _run(False)
    assert not at.exception
    figs = _figures(at)
    assert len(figs) == 1
    fig = figs[0]
    assert len(fig["frames"]) == 61 and fig["layout"]["yaxis"]["scaleanchor"] == "x"
    assert at.slider(key="fj.arm.exaggeration").value == 20
    assert not at.get("radio")                       # one case: nothing to choose
    assert any("GIF" in b.proto.label for b in at.get("download_button"))


def test_two_cases_ghost_or_side_by_side():
    at = _run(True)
    assert not at.exception
    assert len(_figures(at)) == 1                    # ghost: one drawing
    at.radio(key="fj.arm.mode").set_value("side by side").run()
    assert len(_figures(at)) == 2
    at.slider(key="fj.arm.exaggeration").set_value(60).run()
    titles = {f["layout"]["title"]["text"] for f in _figures(at)}
    assert titles == {"deflections drawn ×60"}
