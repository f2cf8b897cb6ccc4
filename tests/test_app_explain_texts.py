"""AppTest: the single-solve page explains peak versus RMS vibration and the printed law's torque
jump (issue 13, point 6), with the result's own numbers."""
from __future__ import annotations

import re

from app_helpers import button, charts, open_page, texts

from flexjoint.files.presets import load_preset


def test_peak_versus_rms_with_both_weightings_gives_this_results_numbers():
    at = open_page("single_solve")
    at.checkbox(key="fj.overlay").check().run()
    button(at, "Solve").click().run()
    assert not at.exception
    note = texts(at.expander[[e.label for e in at.expander].index("Peak or RMS: what the vibration numbers say")].markdown)
    assert "Peak deflection" in note and "RMS vibration" in note
    m = re.search(r"changes the RMS vibration by ([+-]\d+)%", note)
    assert m, note
    table = at.table[0].value
    rms = table.loc["RMS vibration (x5 … x8)"].astype(float)
    assert int(m.group(1)) == round(100 * (rms["least vibration"] / rms["least effort"] - 1))


def test_the_printed_laws_jump_is_explained_and_can_be_drawn_beside_ours():
    at = open_page("single_solve", scenario=load_preset("case41a_least_effort"))
    button(at, "Solve").click().run()
    assert not at.exception
    labels = [e.label for e in at.expander]
    box = at.expander[labels.index("The torque jump of the printed law (eq. 24)")]
    shown = texts(box.markdown)
    assert "re-solves; the largest torque jump left at t1, t2 is" in shown
    ours = float(re.search(r"is ([0-9.e+-]+) N·m", shown).group(1))
    at.checkbox(key="fj.as_printed").check().run()
    assert not at.exception
    caption = texts(at.caption)
    printed = float(re.search(r"as printed\*\*: the torque jumps by ([0-9.e+-]+) N·m", caption).group(1)
                    if "**" in caption else
                    re.search(r"as printed: the torque jumps by ([0-9.e+-]+) N·m", caption).group(1))
    # the paper's single re-solve leaves a jump of N·m; ours is continuous to well under one
    assert printed > 5.0 and ours < 0.1 * printed
    assert any("least effort, as printed" in c.proto.spec for c in charts(at))


def test_no_ramps_no_jump_text():
    at = open_page("single_solve")
    button(at, "Solve").click().run()
    assert "The torque jump of the printed law (eq. 24)" not in [e.label for e in at.expander]


def test_a_soft_joint_is_explained_in_english_and_persian(monkeypatch):
    """Issue 29, point 5: the explanation of a solve that diverges on a joint too soft for the motion,
    in both languages, with its numbers as left-to-right islands."""
    from flexjoint.app import i18n, job_widgets
    from flexjoint.studies.explain import explain_failure

    for n, name in enumerate(("one_link_flexible", "table1_base", "three_link_flexible", "four_link_flexible"), 1):
        e = explain_failure(load_preset(name).replace(k=(10.0,) * n))
        assert e.reason == "soft_joint"
        english = re.sub(r"\\(.)", r"\1", job_widgets.explanation_text(e))
        assert english.startswith("joint 1 is too soft for this motion") and "k ≥ 79 N·m/rad" in english
    monkeypatch.setattr(i18n, "current", lambda: "fa")
    shown = re.sub(r"\\(.)", r"\1", job_widgets.explanation_text(e)).replace("\u00a0", " ")
    assert shown.startswith("مفصل 1") and "too soft" not in shown
    assert "\u2066k ≥ 79 N·m/rad\u2069" in shown and "\u2066tf ≥ 2.81 s\u2069" in shown
