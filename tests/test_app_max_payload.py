"""AppTest: the maximum-payload page — a search with live progress, the result beside the
paper's 11.3 / 11.1 kg, trajectories at the maximum for both weightings, and Stop."""
from __future__ import annotations

import json

import pytest

from flexjoint.files.presets import load_preset
from app_helpers import TIMEOUT, button, charts, has_metric, open_page, run_until, texts

CASE = "case42a_max_payload_least_effort"


@pytest.mark.slow
def test_robust_search_and_both_weightings_at_the_maximum():
    at = open_page("max_payload", load_preset(CASE))
    at.radio(key="fj.payload.method").set_value("robust").run()
    button(at, "Find the maximum payload").click().run()
    assert not at.exception, [e.value for e in at.exception]
    # the page follows the job it started: a progress bar at once, and while the search runs
    # Stop is enabled and Run is not; a search that already ended shows its result
    assert at.session_state["fj.job.payload"].options["method"] == "robust"
    bars = at.get("progress")
    assert bars, "no progress bar after pressing Run"
    if bars[0].proto.text.startswith("finished after"):
        assert has_metric("maximum payload found")(at)
    else:
        assert not button(at, "Stop").disabled
        assert button(at, "Find the maximum payload").disabled
    run_until(at, has_metric("maximum payload found"))
    assert "finished after" in at.get("progress")[0].proto.text
    metrics = {m.label: m for m in at.metric}
    found = float(metrics["maximum payload found"].value.split()[0])
    assert 10.0 < found < 14.0  # paper: 11.3 / 11.1 kg (case 4-2)
    assert metrics["paper, least effort"].value == "11.3 kg"
    assert metrics["paper, least vibration"].value == "11.1 kg"
    # the difference to the paper sits under our number, not under the paper's
    assert metrics["maximum payload found"].delta == f"{found - 11.3:+.2f} kg against the paper"
    assert not metrics["paper, least effort"].delta and not metrics["paper, least vibration"].delta
    table = at.table[0].value
    assert list(table.columns) == ["robust"] and table.loc["status", "robust"] == "converged"
    assert table.loc["certified bracket (kg)", "robust"].startswith("[12.03")
    assert "One number for both weightings" in texts(at.info)
    assert at.dataframe, "the step log is shown"
    assert any(d.label == "CSV: search steps" for d in at.get("download_button"))
    assert button(at, "Stop").disabled and not button(at, "Find the maximum payload").disabled
    payload = [n for n in at.text_input if n.label.startswith("payload for both")][0]
    payload.set_value("x").run()                              # a letter: refused, naming the field
    button(at, "Solve both weightings at this payload").click().run(timeout=TIMEOUT)
    assert "**payload (kg)**" in texts(at.error) and "payload.mass = 'x' is not a number" in texts(at.error)
    payload = [n for n in at.text_input if n.label.startswith("payload for both")][0]
    payload.set_value(f"{round(found * 0.98, 2):.2f}".replace(".", ",")).run()   # a decimal comma
    button(at, "Solve both weightings at this payload").click().run(timeout=TIMEOUT)
    assert not at.exception
    assert "least effort" in texts(at.success) and "least vibration" in texts(at.success)
    assert len(charts(at)) == 1 + 6  # history + torques, deflections, motor speeds × 2 joints
    # the direct method joins the table beside the robust result, with its time
    at.radio(key="fj.payload.method").set_value("direct").run()
    button(at, "Find the maximum payload").click().run()
    run_until(at, lambda at: at.table and "direct (IPOPT)" in at.table[0].value.columns)
    table = at.table[0].value
    assert list(table.columns) == ["robust", "direct (IPOPT)"]
    r, d = (float(table.loc["maximum payload (kg)", c]) for c in table.columns)
    assert abs(r - d) <= 3e-4 * d and float(table.loc["time (s)", "direct (IPOPT)"]) > 0
    # its search history: IPOPT's iterations, not one dot at step 0 (issue 26.7)
    history = json.loads(charts(at)[0].proto.spec)
    assert "Direct method: the payload at each IPOPT iteration" in json.dumps(history["title"])
    assert {layer["encoding"]["x"]["title"] for layer in history["layer"] if "x" in layer.get("encoding", {})} \
        == {"IPOPT iteration"}


def test_stop_cancels_a_running_search():
    slow = load_preset(CASE).replace(search_step=0.25, search_accuracy=0.001)
    at = open_page("max_payload", slow)
    at.radio(key="fj.payload.method").set_value("paper").run()
    button(at, "Find the maximum payload").click().run()
    run_until(at, lambda at: at.dataframe)  # the first steps are in the live log
    stop = button(at, "Stop")
    assert not stop.disabled
    stop.click().run()
    run_until(at, has_metric("best payload so far"))
    warning = texts(at.warning)
    assert "Stopped" in warning and "Best payload so far" in warning
    assert not has_metric("maximum payload found")(at)      # a stopped search found no maximum
    assert not button(at, "Find the maximum payload").disabled
    table = at.table[0].value
    assert list(table.columns) == ["paper's algorithm"] and table.loc["status"].iloc[0] == "cancelled"


class _RunningSearch:
    """A paper's search that is running, at the steps it reported so far (what the page reads of
    a :class:`~flexjoint.app.jobs.Job`)."""

    key, kind, cancel_requested = "paper-search-9", "max_payload", False
    options = {"method": "paper"}

    def __init__(self, steps):
        from flexjoint.app.jobs import Progress
        self.progress = Progress(state="running", steps=tuple(steps), elapsed=10.0)

    def done(self):
        return False


@pytest.mark.parametrize("lang", ["en", "fa"])
def test_the_paper_search_bar_follows_its_trials(lang):
    """Issue 26, point 6: at trial 9 of case 4-2's search (made-up physics: converges up to
    11.3 kg; start 0 kg, step 1 kg, e = 0.01 kg, 20 trials in all) the bar stood at 2 %; it shows
    9 of at least 17 trials (the failure to come and 7 halvings), and says so."""
    from flexjoint.status import Status
    from flexjoint.studies.payload import paper_search
    sc = load_preset(CASE).replace(search_start=0.0, search_step=1.0, search_accuracy=0.01)
    _, _, _, history = paper_search(lambda mp: (mp <= 11.3, {"status": Status.CONVERGED if mp <= 11.3
                                                              else Status.STALLED}), 0.0, 1.0, 0.01)
    assert len(history) == 20
    at = open_page("max_payload", sc)
    if lang == "fa":
        at.radio(key="fj.lang.picker").set_value("fa").run()
    at.session_state["fj.job.payload"] = _RunningSearch(history[:9])
    at.session_state["fj.job.payload.scenario"] = sc
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    bar = at.get("progress")[0].proto
    assert bar.value == 52                     # 9 / 17 (the old bar: 2)
    if lang == "en":
        assert bar.text.startswith("trial 9 of at least 17: ")
        assert "8.000 kg" in bar.text and "until a solve fails" in bar.text
    else:
        assert "آزمون 9 از دست‌کم 17" in bar.text and "\u20668.000\xa0kg\u2069" in bar.text
