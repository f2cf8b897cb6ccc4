"""The indirect method started from the direct method's answer (issue 27, part 3):
solve(guess=DirectResult) and solve_with_direct_start, the fallback the app and the CLI use."""
from __future__ import annotations

import numpy as np
import pytest

from flexjoint.solvers import solve as solve_module
from flexjoint.solvers.direct import optimal_direct, solve_with_direct_start
from flexjoint.status import Status

pytest.importorskip("casadi")


@pytest.mark.slow
@pytest.mark.parametrize("name, payload", [("table1_base", None), ("case42a_max_payload_least_effort", 11.9),
                                           ("three_link_flexible", None)])
def test_a_direct_answer_as_the_guess_gives_the_cold_solution(preset, name, payload):
    sc = preset(name) if payload is None else preset(name, payload=payload)
    cold = solve_module.solve(sc)
    warm = solve_module.solve(sc, guess=optimal_direct(sc, intervals=100))
    assert cold.success and warm.success
    assert warm.cost["total"] == pytest.approx(cold.cost["total"], rel=1e-6)
    assert np.max(np.abs(warm.u - cold.u)) < 1e-3 * max(sc.tau_s)


def _failing_cold_start(monkeypatch):
    """solve() as it is, except that a start without a guess does not converge (code 1)."""
    real = solve_module.solve
    calls = []

    def solve(sc, *, guess=None, **kw):
        calls.append(type(guess).__name__)
        if guess is None:
            return solve_module._failed("flexible", 1, 0.0, sc, solve_module.ControlLaw())
        return real(sc, guess=guess, **kw)

    monkeypatch.setattr(solve_module, "solve", solve)
    return calls


def test_a_cold_start_that_fails_is_retried_from_the_direct_answer(preset, monkeypatch):
    calls = _failing_cold_start(monkeypatch)
    sol = solve_with_direct_start(preset("one_link_flexible"), time_budget=120)
    assert calls == ["NoneType", "DirectResult"]
    assert sol.success and sol.started_from == "direct"


def test_when_the_direct_method_finds_no_motion_the_cold_answer_stays(preset, monkeypatch):
    calls = _failing_cold_start(monkeypatch)
    heavy = preset("one_link_flexible", payload=200.0)        # far past its 13.8 kg maximum
    sol = solve_with_direct_start(heavy, time_budget=120)
    assert calls == ["NoneType"]                               # the direct method failed: no retry
    assert not sol.success and sol.started_from == "cold"


def test_a_budget_or_a_stop_is_never_retried(preset, monkeypatch):
    real = solve_module.solve
    calls = []

    def solve(sc, **kw):
        calls.append(kw.get("guess"))
        return real(sc, **kw)

    monkeypatch.setattr(solve_module, "solve", solve)
    sol = solve_with_direct_start(preset("table1_base"), cancel=lambda: True)
    assert sol.status is Status.CANCELLED and calls == [None]



def test_the_command_line_says_when_a_solve_came_from_the_direct_start(preset, monkeypatch, capsys, tmp_path):
    from flexjoint import cli

    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(tmp_path))
    _failing_cold_start(monkeypatch)
    code = cli.main(["solve", "--preset", "one_link_flexible"])
    out = capsys.readouterr().out
    assert code == 0
    assert "solved by the indirect method from the direct solution" in out
