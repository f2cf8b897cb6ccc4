"""Shared fixtures: compiled kernels, the symbolic derivation, presets, and solves shared by tests.

Solves are expensive (0.2–4 s each on the 2-core test machine), so every test that needs the
same converged solution gets it from one session-wide memo (:func:`solved`) instead of solving
again.  Each fixture documents what it returns.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import time
from pathlib import Path

import pytest

from flexjoint.files.presets import load_preset


def pytest_sessionstart(session):
    """In CI the browser tests and the LaTeX compile test must run: a missing Chromium or
    pdflatex fails the run instead of skipping them (``scripts/test.sh`` installs Debian's
    packages; only a local run may skip)."""
    if not os.environ.get("CI"):
        return
    if not Path("/usr/bin/chromium").exists():
        raise pytest.UsageError("CI: /usr/bin/chromium is missing, the browser tests would be skipped "
                                "(install Debian's chromium: apt-get install -y chromium)")
    if shutil.which("pdflatex") is None:
        raise pytest.UsageError("CI: pdflatex is missing, the LaTeX export test would be skipped "
                                "(apt-get install -y texlive-latex-base)")
    if importlib.util.find_spec("playwright") is None:
        raise pytest.UsageError("CI: playwright is missing, the browser and load tests would be skipped "
                                "(it is in the 'test' extra: pip install -e '.[test]')")


#: Kernels the session makes once, before its first test (:func:`pytest_collection_finish`): (n, form)
#: of every arm of 1 … 4 joints, and the named form of two joints (compared with the expanded one).
KERNELS = ((1, None), (2, None), (3, None), (4, None), (2, "named"))
_KERNEL_ERRORS: dict[tuple, str] = {}


def pytest_collection_finish(session):
    """The kernels of :data:`KERNELS`, made once for the session before its first test when a
    collected test asks for :func:`kernels_of`: from the disk cache in seconds, derived when it is
    cold (four joints: sympy and code generation, 1–2 min on a quiet 2-core machine and 5 min or
    more at load 20). Outside every test's timeout: a test that timed out deriving them left nothing
    cached, so each later test of four joints derived them again until its own 600 s ran out."""
    if session.config.option.collectonly or not any(
            "kernels_of" in getattr(item, "fixturenames", ()) for item in session.items):
        return
    from flexjoint.model.kernels import kernels

    report = session.config.pluginmanager.get_plugin("terminalreporter")
    for n, form in KERNELS:
        t0 = time.perf_counter()
        try:
            kernels(n, form)
        except Exception as exc:  # every test of these kernels then fails at once, naming it
            _KERNEL_ERRORS[n, form] = f"{type(exc).__name__}: {exc}"
        if report is not None and time.perf_counter() - t0 > 5:
            report.write_line(f"flexjoint: the kernels of {n} joints{f' ({form} form)' if form else ''}, made "
                              f"before the first test, took {time.perf_counter() - t0:.0f} s")


@pytest.fixture(scope="session")
def kernels_of():
    """``kernels_of(n, form=None)`` — ``kernels(n, form)`` of an arm of n = 1 … 4 joints (:data:`KERNELS`),
    made once for the session before the first test (:func:`pytest_collection_finish`); a test that
    needs them fails at once, with the reason, when they could not be made."""
    from flexjoint.model.kernels import kernels

    def get(n: int, form: str | None = None):
        if (n, form) in _KERNEL_ERRORS:
            pytest.fail(f"the kernels of {n} joints could not be made for this session: {_KERNEL_ERRORS[n, form]}")
        return kernels(n, form)

    return get


@pytest.fixture(scope="session")
def compiled():
    """``kernels()`` — ``{"flex": Kernels, "rigid": Kernels}``, compiled once for the session
    (generated source from the on-disk cache; the first run ever generates it, ~1–2 min)."""
    from flexjoint.model.kernels import kernels

    return kernels()


@pytest.fixture(scope="session")
def derivation():
    """``derive()`` — the sympy derivation (takes ~10 s on first use in a process)."""
    from flexjoint.model.derivation import derive

    return derive()


@pytest.fixture(scope="session")
def preset():
    """``preset(name, **fields)`` — a shipped preset, optionally with dataclass fields replaced."""

    def get(name: str, **fields):
        sc = load_preset(name)
        return sc.replace(**fields) if fields else sc

    return get


def _memoised(run, preset):
    """``get(name, **kw)`` → ``run(preset(name), **kw)``, computed once per (name, keyword arguments)."""
    memo = {}

    def get(name: str, **kw):
        key = (name, tuple(sorted(kw.items())))
        if key not in memo:
            memo[key] = run(preset(name), **kw)
        return memo[key]

    return get


@pytest.fixture(scope="session")
def memoised(preset):
    """``memoised(run)`` → ``get(name, **kw)``: ``run(preset(name), **kw)`` computed once per arguments."""
    return lambda run: _memoised(run, preset)


@pytest.fixture(scope="session")
def solved(compiled, preset):
    """``solved(name, **solve_kwargs)`` — :func:`flexjoint.solvers.solve.solve` of a shipped preset, memoised
    for the whole session by (name, keyword arguments), so tests in different modules share solves.
    Keyword values must be hashable (tuples for stiffness)."""
    from flexjoint.solvers.solve import solve

    return _memoised(solve, preset)


@pytest.fixture(scope="session")
def solved_rigid(compiled, preset):
    """``solved_rigid(name, **kwargs)`` — memoised :func:`flexjoint.solvers.solve.solve_rigid` of a preset."""
    from flexjoint.solvers.solve import solve_rigid

    return _memoised(solve_rigid, preset)


@pytest.fixture
def silent_scheduler():
    """``tcp://127.0.0.1:<port>`` (a port of 8670–8679) where a socket listens and never answers: the kernel
    completes the TCP connect from its backlog, and no byte ever comes back.  Closed at the end."""
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))      # any free port: no run can find them all taken
    s.listen(16)
    try:
        yield f"tcp://127.0.0.1:{s.getsockname()[1]}"
    finally:
        s.close()
