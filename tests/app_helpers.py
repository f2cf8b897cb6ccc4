"""Helpers shared by the AppTest tests of the Streamlit app (``tests/test_app_*.py``)."""
from __future__ import annotations

import re
from pathlib import Path

from streamlit.testing.v1 import AppTest

APP = str(Path(__file__).resolve().parent.parent / "app.py")
#: Seconds one AppTest run may take: a first solve or search starts the worker processes.
TIMEOUT = 180


def open_page(page: str | None = None, scenario=None) -> AppTest:
    """The app run once, on ``app_pages/<page>.py`` (or Home), with an optional session scenario."""
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    if scenario is not None:
        at.session_state["fj.scenario"] = scenario
        at.session_state["fj.preset"] = scenario.name
        at.session_state["fj.edited"] = True
        at.session_state["fj.version"] = 0
        at.session_state["fj.flash"] = []
        at.session_state["fj.preset_picker"] = scenario.name
    if page is not None:
        at.switch_page(f"app_pages/{page}.py")
    at.run()
    assert not at.exception, [e.value for e in at.exception]
    return at


def button(at: AppTest, label: str):
    """The button (or form submit button) with this label."""
    matches = [b for b in at.button if b.label == label]
    assert matches, f"no button {label!r}; buttons: {[b.label for b in at.button]}"
    return matches[0]


def charts(at: AppTest) -> list:
    """The Vega-Lite charts on the page."""
    return list(at.get("vega_lite_chart"))


def texts(elements) -> str:
    """All values of a list of text elements, joined, Markdown escapes removed (for ``in``)."""
    return re.sub(r"\\(.)", r"\1", "\n".join(str(e.value) for e in elements))


def number_input(at: AppTest, label: str, index: int = 0):
    matches = [n for n in at.number_input if n.label == label]
    assert matches, f"no number input {label!r}; inputs: {[n.label for n in at.number_input]}"
    return matches[index]


def run_until(at: AppTest, done, timeout: float = TIMEOUT, every: float = 0.5) -> AppTest:
    """Rerun the app (as the page's live progress does) until ``done(at)`` or ``timeout``."""
    import time
    deadline = time.time() + timeout
    while not done(at):
        assert time.time() < deadline, "timed out waiting for the page"
        assert not at.exception, [e.value for e in at.exception]
        time.sleep(every)
        at.run()
    return at


def has_metric(label: str):
    """A ``run_until`` condition: a metric with this label is shown."""
    return lambda at: any(m.label == label for m in at.metric)
