"""The app helpers (flexjoint.app.job_widgets, derivation_cache, router) run inside a Streamlit
script (AppTest.from_function, AppTest.from_file)."""
from __future__ import annotations

import pytest
from streamlit.testing.v1 import AppTest


def _stop_script(stopped: bool) -> None:
    """A page that holds a fake payload job in its session and presses Stop once."""
    import streamlit as st

    from flexjoint.app import job_widgets

    class FakeJob:
        def __init__(self, result):
            self.result, self.calls = result, []

        def cancel(self, owner=None):
            self.calls.append(owner)
            return self.result

    ss = st.session_state
    if "fj.job.payload" not in ss and "pressed" not in ss:
        ss["fj.job.payload"] = FakeJob(stopped)
        ss["fj.job.payload.scenario"] = "the scenario"
        ss["fj.job.study"] = FakeJob(True)  # another kind's job is left alone
        ss["pressed"] = True
        ss["returned"] = job_widgets.stop_job(ss["fj.job.payload"])


@pytest.mark.parametrize("stopped", [False, True])
def test_stop_job_drops_a_job_it_no_longer_follows(stopped):
    """cancel() False (the job had already finished, or others still watch it): the session
    forgets the job and its scenario; True: the job stays, so the page shows it stopping."""
    at = AppTest.from_function(_stop_script, args=(stopped,), default_timeout=60)
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert at.session_state["returned"] is stopped
    assert ("fj.job.payload" in at.session_state) is stopped
    assert ("fj.job.payload.scenario" in at.session_state) is stopped
    assert "fj.job.study" in at.session_state
    if stopped:
        job = at.session_state["fj.job.payload"]
        assert job.calls == [at.session_state["fj.session"]]  # cancelled as this session


def test_derivation_tex_holds_the_compact_and_the_expanded_forms(derivation):
    from flexjoint.app import derivation_cache
    from flexjoint.model.derivation import costate_differences

    rows = derivation.equations(gravity=False, bounds="speed")
    tex = derivation_cache.derivation_tex(rows, gravity=False, bounds="speed",
                            differs=costate_differences(False)).decode("utf-8")
    assert tex.startswith(r"\documentclass") and tex.rstrip().endswith(r"\end{document}")
    assert "Equation 29" not in tex  # named and expanded rows sit in the eq. 29 section
    state = tex[tex.index(r"\section*{State space (eq. 29)}"):tex.index(r"\section*{Running cost")]
    assert "d_{11} =" in state and r"\Delta =" in state
    assert state.index("State equation for x6}") < state.index("State equation for x6, expanded")
    costates = tex[tex.index(r"\section*{Costate equations"):tex.index(r"\section*{Optimal control")]
    assert r"\mu_{1} =" in costates and "exact minus printed" in costates
    assert costates.count("differs from the exact line") == 6


def test_every_page_view_starts_the_background_derivation(monkeypatch):
    """``warm_up`` (run by the router on every page view) starts the derivation for the
    derivation page's default view, so its first visitor does not wait ~9 s for sympy."""
    from flexjoint.app import derivation_cache

    calls = []
    monkeypatch.setattr(derivation_cache, "derive_in_background", lambda: calls.append(1))
    at = AppTest.from_file("../app.py", default_timeout=120)
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    assert calls


def test_background_derivation_fills_the_pages_caches(monkeypatch):
    """After the thread, the default view's rows and costate comparison come from the cache:
    deriving again would raise here."""
    from flexjoint.model import derivation
    from flexjoint.app import derivation_cache

    thread = derivation_cache.derive_in_background()
    assert thread.name == "flexjoint-derivation"
    thread.join(300)
    assert not thread.is_alive()

    def no_more(*args, **kwargs):
        raise AssertionError("derived again: the background thread did not fill the cache")

    monkeypatch.setattr(derivation.Derivation, "equations", no_more)
    monkeypatch.setattr(derivation, "costate_differences", no_more)
    rows = derivation_cache.derivation_rows(False, "speed")
    assert rows and all(len(r) == 3 for r in rows)
    assert sum(derivation_cache.costate_differences(False).values()) == 6  # 6 of the 8 printed eq. 33 lines differ


def test_rows_of_one_joint_follow_the_papers_steps_and_are_kept_on_disk(tmp_path, monkeypatch):
    """The derivation of an arm of n != 2 joints (here one, seconds of sympy) in the row kinds of the
    paper's steps, without the printed eq. 33; derived once, then read from the disk cache."""
    from flexjoint.app import derivation_cache

    monkeypatch.setattr(derivation_cache, "rows_cache_dir", lambda: tmp_path)
    first = derivation_cache._derive_rows(1, False, "speed")
    kinds = {eq for eq, _, _ in first.rows}
    assert {"energies", "2", "26", "29-named", "29", "31", "32", "33-named", "33-exact", "34", "36", "35",
            "rigid", "rigid-named"} <= kinds
    assert not kinds & {"33-printed", "33-omitted"}  # the comparison is of two joints
    exact = [latex for eq, _, latex in first.rows if eq == "33-exact"]
    assert len(exact) == 4 and exact[0].startswith(r"\dot x_{5} =")
    assert not first.from_disk and len(list(tmp_path.glob("derivation-rows-n1-*.json"))) == 1
    again = derivation_cache._derive_rows(1, False, "speed")
    assert again.from_disk and again.rows == first.rows
    # a damaged file is derived again, never shown
    next(tmp_path.glob("derivation-rows-n1-*.json")).write_text("[1, 2")
    assert not derivation_cache._derive_rows(1, False, "speed").from_disk


def test_derivation_tex_of_one_joint_names_the_arm():
    from flexjoint.app.derivation_cache import joint_rows
    from flexjoint.model.derivation import derive
    from flexjoint.files import export

    tex = export.derivation_tex(joint_rows(derive(1), False, "speed"), gravity=False, bounds="speed", n=1)
    assert "1-link flexible-joint arm" in tex and "motor speeds $x_2$)" in tex
    assert "Costate equations: exact}" in tex and "as printed" not in tex
    assert "?" not in tex.split(r"\begin{document}")[1]  # every symbol of the titles typeset
