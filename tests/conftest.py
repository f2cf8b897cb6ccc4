"""Shared fixtures: compiled kernels, the symbolic derivation, presets, and solves shared by tests.

Solves are expensive (0.2–4 s each on the 2-core test machine), so every test that needs the
same converged solution gets it from one session-wide memo (:func:`solved`) instead of solving
again.  Each fixture documents what it returns.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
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
    for port in range(8670, 8680):
        s = socket.socket()
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            s.close()
            continue
        s.listen(16)
        try:
            yield f"tcp://127.0.0.1:{port}"
        finally:
            s.close()
        return
    pytest.skip("no free port in 8670-8679")
