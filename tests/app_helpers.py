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


def chart_titles(at: AppTest) -> list[str]:
    """The title text of every Vega-Lite chart on the page."""
    import json
    out = []
    for chart in charts(at):
        title = json.loads(chart.proto.spec).get("title", "")
        out.append(title.get("text", "") if isinstance(title, dict) else str(title))
    return out


def texts(elements) -> str:
    """All values of a list of text elements, joined, Markdown escapes removed (for ``in``)."""
    return re.sub(r"\\(.)", r"\1", "\n".join(str(e.value) for e in elements))


class NumberField:
    """A number field handled as a number: the editors' fields are text inputs (the browser's number
    input reads "2,5" as 25, see ``flexjoint/app/fields.py``), so ``set_value`` writes a number as its
    text and ``value`` reads the text as a number (or gives the text when it is not one)."""

    def __init__(self, widget):
        self.widget = widget

    def __getattr__(self, name):
        return getattr(self.widget, name)

    @property
    def value(self):
        value = self.widget.value
        try:
            return float(value) if isinstance(value, str) else value
        except ValueError:
            return value

    def set_value(self, value):
        text = value if isinstance(value, str) or self.widget.type != "text_input" else format(value, ".15g")
        return self.widget.set_value(text)


def number_inputs(at: AppTest) -> list[NumberField]:
    """Every number field on the page: the editors' text inputs and the pages' number inputs."""
    return [NumberField(w) for w in (*at.text_input, *at.number_input)]


def number_input(at: AppTest, label: str, index: int = 0) -> NumberField:
    matches = [n for n in number_inputs(at) if n.label == label]
    assert matches, f"no number field {label!r}; fields: {[n.label for n in number_inputs(at)]}"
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


def replay_as_browser(at: AppTest, tree: dict | None = None) -> dict:
    """Apply the last run's messages, in the order the server would send them (AppTest's queue,
    with Streamlit's merging of two deltas at one path), to a tree as the browser builds it, and
    fail where the browser would: a delta under a place that is not a block (a block replaced by
    one of another kind loses what it held, as in the browser).  The browser then throws "Cannot
    set a node at a delta path" and the whole page goes blank.

    ``tree``: the tree the browser holds from the run before (a rerun of a fragment alone starts
    from it; the browser keeps what is outside the fragment).  Returns the tree, with the number of
    deltas this run applied as ``tree["applied"]``."""
    tree = {"roots": {}} if tree is None else tree
    root: dict[int, dict] = tree["roots"]   # root container -> block {"kids": [...]}; an element is None
    applied = 0
    for msg in at._last_run_msgs:
        if not msg.HasField("delta"):
            continue
        path = list(msg.metadata.delta_path)
        kind = msg.delta.WhichOneof("type")
        node = {"kids": [], "type": msg.delta.add_block.WhichOneof("type")} if kind == "add_block" else None
        block = root.setdefault(path[0], {"kids": [], "type": None})
        for depth, index in enumerate(path[1:-1], start=1):
            kids = block["kids"]
            if index >= len(kids) or kids[index] is None:
                raise AssertionError(f"delta {applied} ({kind} at {path}) lands under {path[:depth + 1]}, "
                                     "which is not a block in the browser's tree")
            block = kids[index]
        kids, index = block["kids"], path[-1]
        if index > len(kids):
            raise AssertionError(f"delta {applied} ({kind} at {path}): index past the end of its block")
        if index == len(kids):
            kids.append(node)
        else:
            old = kids[index]
            if node is not None and old is not None and old["type"] == node["type"]:
                node["kids"] = old["kids"]      # a block of the same kind keeps what it holds
            kids[index] = node
        applied += 1
    tree["applied"] = applied
    return tree


class Downloads:
    """The files of the app's download buttons, made as the server makes them.

    A button given a callable (``st.download_button(data=callable)``) registers it with the
    runtime's media file manager, and the server calls it when the button is clicked: in a thread
    of its own, outside the script run, where ``st.session_state`` and the session's language are
    not there.  ``Downloads`` records every callable (while it is entered, as a context manager) by
    its file name; :meth:`file` calls the last one registered under that name from the test's
    thread, which has no script run either, so a file that reads the session gets what the server
    would give."""

    def __enter__(self) -> "Downloads":
        from streamlit.runtime.media_file_manager import MediaFileManager
        self.made: dict[str, object] = {}
        self._real = real = MediaFileManager.add_deferred
        made = self.made

        def add_deferred(mgr, data_callable, mimetype, coordinates, file_name=None, **kw):
            made[file_name] = data_callable
            return real(mgr, data_callable, mimetype, coordinates, file_name, **kw)

        MediaFileManager.add_deferred = add_deferred
        return self

    def __exit__(self, *exc) -> None:
        from streamlit.runtime.media_file_manager import MediaFileManager
        MediaFileManager.add_deferred = self._real

    def file(self, file_name: str) -> bytes:
        """The bytes of the file ``file_name`` as a click on its button gives them now; fails
        when making it asks for the script run (Streamlit's "missing ScriptRunContext" warning:
        the file read the session, where the server has none)."""
        import logging
        assert file_name in self.made, f"no download {file_name!r}; downloads: {sorted(self.made)}"
        seen: list[str] = []
        handler = logging.Handler()
        handler.emit = lambda record: seen.append(record.getMessage())
        loggers = [logging.getLogger(name) for name in (
            "streamlit.runtime.scriptrunner_utils.script_run_context",
            "streamlit.runtime.state.session_state_proxy")]
        for logger in loggers:
            logger.addHandler(handler)
        try:
            data = self.made[file_name]()
        finally:
            for logger in loggers:
                logger.removeHandler(handler)
        assert not seen, f"{file_name} was made from the session: {seen}"
        return data.encode() if isinstance(data, str) else bytes(data)
