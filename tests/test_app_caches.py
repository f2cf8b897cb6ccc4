"""The app's caches keep answers only: a failed or late result is never cached (issue 26, point 3)."""
from __future__ import annotations

from types import SimpleNamespace

import pytest
from app_helpers import open_page, texts

from flexjoint.app import figures, job_widgets
from flexjoint.app.jobs import JobResult
from flexjoint.status import Status


class _Job:
    def __init__(self, result):
        self._result = result

    def result(self, timeout=None):
        return self._result


class _Runner:
    """A job runner that answers the home picture's solve with ``results``, one per submission."""

    def __init__(self, results):
        self.results, self.asked = list(results), 0

    def submit(self, kind, scenario, **options):
        assert kind == "solve" and scenario.name == job_widgets.HOME_CASE and options == {"modified_law": False}
        self.asked += 1
        return _Job(self.results.pop(0))


@pytest.fixture
def fresh_picture():
    job_widgets._home_picture.clear()
    yield
    job_widgets._home_picture.clear()


def test_a_late_or_failed_solve_is_not_kept_and_a_later_one_draws_the_picture(monkeypatch, fresh_picture):
    converged = SimpleNamespace(success=True)
    runner = _Runner([
        None,                                                                   # still solving after the wait
        JobResult("solve", Status.FAILED, "the worker process stopped unexpectedly"),
        JobResult("solve", Status.STALLED, "stalled", SimpleNamespace(success=False)),
        JobResult("solve", Status.CONVERGED, "converged", converged),
    ])
    monkeypatch.setattr(job_widgets, "runner", lambda: runner)
    drawn = []
    monkeypatch.setattr("flexjoint.files.animation.arm_picture",
                        lambda sol, **kw: drawn.append(sol) or b"picture")
    assert [job_widgets.home_picture() for _ in range(3)] == [None, None, None]
    assert runner.asked == 3 and not drawn           # each view asked again: nothing was kept
    assert job_widgets.home_picture() == b"picture"
    assert drawn == [converged]
    # drawn once, then kept: no more solves, no more drawing
    assert job_widgets.home_picture() == b"picture" and runner.asked == 4 and len(drawn) == 1


def test_a_failed_font_registration_is_tried_again(monkeypatch):
    import vl_convert
    calls = []

    def register(path):
        calls.append(path)
        if len(calls) == 1:
            raise RuntimeError("busy")

    def forget():      # the process's memory of the registration, wherever it is kept
        for f in vars(figures).values():
            if callable(getattr(f, "cache_clear", None)):
                f.cache_clear()

    monkeypatch.setattr(vl_convert, "register_font_directory", register)
    forget()
    try:
        figures._register_fonts()          # fails: the file renders without them, nothing kept
        figures._register_fonts()          # tried again, and kept
        figures._register_fonts()
    finally:
        forget()
    assert calls == [str(figures.FONT_DIR)] * 2


def test_the_home_page_shows_its_picture_after_a_first_solve_failed(monkeypatch, fresh_picture):
    """A first solve that fails (here: a mesh too small to converge, 0.1 s) leaves the first view
    without the picture; the next view solves again and shows it."""
    from flexjoint.files import presets
    real = presets.load_preset
    first = [True]

    def load_preset(name, *args, **kw):
        sc = real(name, *args, **kw)
        if name == job_widgets.HOME_CASE and first[0]:
            first[0] = False
            return sc.replace(max_nodes=10, nodes=10, tol=1e-8)
        return sc

    monkeypatch.setattr(presets, "load_preset", load_preset)
    monkeypatch.setattr(job_widgets, "HOME_WAIT", 600.0, raising=False)   # however slow the workers start
    at = open_page()
    assert not first[0] and not at.get("image")
    assert "being drawn" in texts(at.caption)    # and the page looks again (a polling fragment)
    at = open_page()
    images = at.get("image")
    assert len(images) == 1 and "five instants" in images[0].proto.imgs[0].caption
