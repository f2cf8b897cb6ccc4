"""Why a solve failed (flexjoint.studies.explain): the payload asked for against the maximum.

The maximum comes from the robust search (certified bracket); the explanation says "too heavy",
"at the limit", "within reach" or "no motion at all" with the numbers, and the CLI's ``solve``
prints it after a failed solve.
"""
import math

import pytest

from flexjoint import cli
from flexjoint.files.presets import load_preset
from flexjoint.status import Status
from flexjoint.studies.explain import REASONS, Explanation, _two_decimals, explain_failure
from flexjoint.studies.payload import max_payload


@pytest.fixture(scope="module")
def base():
    return load_preset("table1_base")


@pytest.fixture(scope="module")
def limit(base):
    r = max_payload(base, "robust")
    assert r.success
    return r


def test_too_heavy_names_the_maximum_and_the_request(base, limit):
    e = explain_failure(base.replace(payload=15.0))
    assert e.reason == "too_heavy" and e.status is Status.CONVERGED and e.method == "robust"
    lo, hi = e.bracket
    assert lo == pytest.approx(limit.details["lower_bound"]) and hi == pytest.approx(limit.details["upper_bound"])
    assert lo <= e.maximum <= hi < 15.0
    shown = f"{_two_decimals(e.maximum, hi):.2f}"
    assert f"at most {shown} kg" in e.text and "you asked for 15 kg" in e.text and "in 1 s" in e.text
    assert lo - 0.01 < float(shown) <= hi


def test_within_reach_is_not_blamed_on_the_payload(base, limit):
    e = explain_failure(base.replace(payload=2.0, max_nodes=101), "did not converge: the mesh cap")
    assert e.reason == "not_payload"
    # the search uses the default solver settings, not the failed solve's mesh cap
    assert e.maximum == pytest.approx(limit.payload, rel=1e-9)
    assert "2 kg is within reach" in e.text and e.detail.startswith("did not converge")


def test_inside_the_bracket_is_at_the_limit(base, limit):
    lo, hi = limit.details["lower_bound"], limit.details["upper_bound"]
    e = explain_failure(base.replace(payload=(lo + hi) / 2))
    assert e.reason == "at_limit" and f"{lo:.4f}" in e.text and f"{hi:.4f}" in e.text


@pytest.mark.slow
def test_a_motion_too_fast_for_any_payload_is_no_motion(base):
    e = explain_failure(base.replace(tf=0.2, payload=2.0), time_budget=60)
    assert e.reason == "no_motion" and e.status is Status.INFEASIBLE and math.isnan(e.maximum)
    assert "not even the arm without a payload" in e.text and "0.2 s" in e.text


def test_two_decimals_never_claims_more_than_the_bracket():
    assert _two_decimals(12.0397, 12.0441) == 12.04      # rounding stays inside the bracket
    assert _two_decimals(10.7386, 10.7399) == 10.73      # rounding up would leave it: rounded down
    assert math.isnan(_two_decimals(math.nan, 1.0))


def test_every_reason_has_words():
    for reason in REASONS:
        e = Explanation(reason=reason, asked=3.0, maximum=2.5, bracket=(2.5, 2.6), method="robust",
                        status=Status.CONVERGED if reason != "unknown" else Status.STALLED, tf=1.0,
                        joint=1, k=10.0, J=2.0, period=2.81, k_needed=79.0)
        assert e.text and "None" not in e.text and "nan" not in e.text.lower()


def test_cli_solve_explains_an_infeasible_payload(capsys):
    code = cli.main(["solve", "--set", "payload.mass=15"])
    out, err = capsys.readouterr()
    assert code == 1 and "Traceback" not in err
    assert "explanation: with these bounds this arm can carry at most" in out and "you asked for 15 kg" in out


def test_cli_solve_no_explain_skips_the_search(capsys):
    code = cli.main(["solve", "--set", "payload.mass=15", "--no-explain"])
    out, _ = capsys.readouterr()
    assert code == 1 and "explanation:" not in out


@pytest.mark.parametrize("name, k, joint", [("one_link_flexible", (10.0,), 1), ("table1_base", (10.0, 10.0), 1),
                                            ("three_link_flexible", (5000.0, 5000.0, 3.0), 3),
                                            ("four_link_flexible", (5000.0, 20.0, 5000.0, 5000.0), 2)])
def test_a_joint_too_soft_for_the_motion_is_named_without_a_search(monkeypatch, name, k, joint):
    """Issue 29, point 5: on a joint whose spring swings once more slowly than the motion takes
    (k = 10 N·m/rad on J = 2 kg·m², 2.81 s against tf = 1 s) the solve diverges ("NaN"); the explanation
    names the joint and says what would do, at once (the search is never started: it took 25 s)."""
    import flexjoint.studies.explain as explain

    def no_search(*args, **kwargs):
        raise AssertionError("the maximum-payload search was started")

    monkeypatch.setattr(explain, "_search", no_search)
    sc = load_preset(name).replace(k=k)
    e = explain_failure(sc, "failed: the integration produced NaN")
    J, tf = sc.J[joint - 1], sc.tf
    assert e.reason == "soft_joint" and e.joint == joint and e.k == k[joint - 1]
    assert e.period == pytest.approx(2 * math.pi * math.sqrt(J / k[joint - 1]))
    assert e.k_needed == pytest.approx(4 * math.pi ** 2 * J / tf ** 2)
    assert f"joint {joint} is too soft" in e.text and f"tf ≥ {e.period:.3g} s" in e.text


def test_the_advice_for_a_soft_joint_is_sound():
    """What the explanation advises converges: the motion in the spring's period, or k ≥ 4π²J/tf²."""
    from flexjoint.solvers.solve import solve
    sc = load_preset("table1_base").replace(k=(10.0, 10.0))
    assert not solve(sc, time_budget=30).success
    e = explain_failure(sc)
    assert solve(sc.replace(tf=round(e.period + 0.1, 1)), time_budget=60).success
    assert solve(sc.replace(k=(math.ceil(e.k_needed),) * 2), time_budget=60).success


def test_cli_solve_says_which_joint_is_too_soft(capsys):
    code = cli.main(["solve", "--set", "arm.k=10,10"])
    out, err = capsys.readouterr()
    assert code == 1 and "Traceback" not in err
    assert "explanation: joint 1 is too soft for this motion" in out and "k ≥ 79 N·m/rad" in out


def test_one_search_explains_every_payload_of_the_motion(base, limit):
    """The search does not depend on the payload asked for: live mode explains each position of its
    payload slider from one search of the motion (issue 26.4)."""
    lo, hi = limit.details["lower_bound"], limit.details["upper_bound"]
    e = explain_failure(base.replace(payload=0.0))
    assert e.reason == "not_payload" and e.bracket == pytest.approx((lo, hi))
    heavy = e.for_payload(20.0, "failed: NaN")
    assert heavy.reason == "too_heavy" and "you asked for 20 kg" in heavy.text and heavy.detail == "failed: NaN"
    assert heavy.maximum == e.maximum and heavy.bracket == e.bracket
    assert e.for_payload((lo + hi) / 2).reason == "at_limit"
    assert e.for_payload(2.0).reason == "not_payload" and e.for_payload(2.0).detail == e.detail
