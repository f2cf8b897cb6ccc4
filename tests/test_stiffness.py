"""Stiffness study (flexjoint.studies.stiffness): executor passed in, progress, cancellation, the table.

Two stiffness values of the ``stiffness_study`` preset (constant bounds, least effort, 2 kg) keep
the study short (~6 s with two threads).
"""
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from flexjoint.status import ProgressEvent, Status
from flexjoint.studies.stiffness import StiffnessStudy, stiffness_study, stiffness_values

K_VALUES = (5000.0, 500.0)  # given unsorted on purpose


@pytest.fixture(scope="module")
def study(preset):
    calls = []
    with ThreadPoolExecutor(max_workers=2) as ex:
        s = stiffness_study(preset("stiffness_study"), K_VALUES, executor=ex,
                            progress=calls.append)
    return s, calls


def test_study_with_an_executor_passed_in(study):
    s, calls = study
    assert isinstance(s, StiffnessStudy) and s.status is Status.CONVERGED and s.success, s.message
    assert s.message.startswith("converged: 2 stiffness values, 2 with a converged maximum payload")
    assert [p.stiffness for p in s.points] == sorted(K_VALUES)
    np.testing.assert_array_equal(s.stiffness, sorted(K_VALUES))
    assert all(p.success and p.status is Status.CONVERGED and p.solve_status is Status.CONVERGED
               for p in s.points), [p.message for p in s.points]
    assert np.isfinite(s.rigid_max_payload) and s.rigid_max_payload > 0
    assert s.payload == 2.0
    # one progress event per point plus the rigid arm (k = inf), counting up to the total
    assert all(isinstance(e, ProgressEvent) for e in calls)
    assert [e.done for e in calls] == [1, 2, 3] and {e.total for e in calls} == {3}
    assert calls[-1].fraction == 1.0
    assert sorted(e.record.stiffness for e in calls) == sorted(K_VALUES) + [float("inf")]


def test_study_physics_is_sensible(study):
    """Softer joints deflect more at the same payload (k 500 vs 5000: peak |x5| at least 5× larger);
    every maximum lies inside its certified bracket."""
    s, _ = study
    soft, stiff = s.points
    assert soft.peak_deflection[0] >= 5 * stiff.peak_deflection[0]
    assert soft.vibration_rms > stiff.vibration_rms
    for p in s.points:
        lo, hi = p.payload_bracket
        assert lo <= p.max_payload <= hi


def test_study_maxima_agree_with_the_direct_method(study, preset):
    """The study's curve is checked point by point by the second method: IPOPT on a
    200-interval transcription finds the same maximum within 0.3 % at k = 500 (where the soft
    arm carries more than the rigid one) and at k = 5000 (near the dip of the curve)."""
    from flexjoint.solvers.direct import max_payload_direct

    s, _ = study
    sc = preset("stiffness_study")
    for p in s.points:
        d = max_payload_direct(sc.replace(k=(p.stiffness, p.stiffness)), intervals=200)
        assert d.success, d.message
        assert abs(p.max_payload - d.payload) <= 3e-3 * d.payload, (p.stiffness, p.max_payload, d.payload)
    soft = s.points[0]
    assert soft.stiffness == 500.0 and soft.max_payload > s.rigid_max_payload  # spring energy helps


def test_study_table_has_one_row_per_point(study):
    s, _ = study
    table = s.table()
    assert {len(v) for v in table.values()} == {len(K_VALUES)}
    assert table["stiffness"] == sorted(K_VALUES)
    ratio = np.array(table["payload_ratio_to_rigid"])
    np.testing.assert_allclose(ratio, np.array(table["max_payload"]) / s.rigid_max_payload)


def test_cancel_mid_study_returns_partial_results(preset):
    """One worker, four stiffness values; cancel once two results are in: the study returns those
    (fewer points than asked for) with status CANCELLED, and never runs all of them."""
    stop = threading.Event()
    done = []

    def progress(event):
        done.append(event.record)
        if event.done >= 2:
            stop.set()

    ks = (500.0, 1000.0, 2000.0, 5000.0)
    ex = ThreadPoolExecutor(max_workers=1)
    try:
        s = stiffness_study(preset("stiffness_study"), ks, executor=ex, progress=progress, cancel=stop)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
    assert s.status is Status.CANCELLED and not s.success
    assert s.message.startswith("stopped by the user: "), s.message
    assert f"{len(s.points)} stiffness values" in s.message
    assert len(done) == 2
    assert len(s.points) < len(ks)
    assert [p.stiffness for p in s.points] == sorted(p.stiffness for p in s.points)


def test_time_budget_is_for_the_whole_study(preset, monkeypatch):
    """``time_budget`` is wall-clock seconds for the whole study (not per solve): with one worker
    and four stiffness values the study returns the finished points with status BUDGET soon after
    the budget, instead of running every point. Each point's search takes at least 0.6 s here, so
    that the 1 s cannot cover the five searches (the rigid arm's and four) on any machine: a warm,
    quiet one did them all in under 1 s and the study converged."""
    import time

    import flexjoint.studies.stiffness as study

    real = study.robust_max_payload

    def slow(*args, **kwargs):
        time.sleep(0.6)
        return real(*args, **kwargs)

    monkeypatch.setattr(study, "robust_max_payload", slow)
    ks = (500.0, 1000.0, 2000.0, 5000.0)
    ex = ThreadPoolExecutor(max_workers=1)
    try:
        s = stiffness_study(preset("stiffness_study"), ks, executor=ex, time_budget=1.0)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
    assert s.status is Status.BUDGET and not s.success, s.message
    assert s.message.startswith("stopped: the time budget ran out: "), s.message
    assert f"{len(s.points)} stiffness values" in s.message
    assert len(s.points) < len(ks)
    assert s.wall_time < 5.0


@pytest.mark.parametrize("bad", [[], [0.0], [-5.0], [float("nan")]])
def test_bad_stiffness_values_are_refused(preset, bad):
    with pytest.raises(ValueError, match="study.k"):
        stiffness_values(preset("stiffness_study"), bad)


def test_default_values_are_log_spaced(preset):
    sc = preset("stiffness_study")
    k = stiffness_values(sc)
    assert k.size == sc.study_n and k[0] == pytest.approx(sc.study_k_min) and k[-1] == pytest.approx(sc.study_k_max)
    np.testing.assert_allclose(np.diff(np.log(k)), np.log(k[1] / k[0]))


@pytest.mark.parametrize("name, n", [("one_link_flexible", 1), ("three_link_flexible", 3)])
def test_a_point_whose_solve_failed_has_a_value_per_joint(preset, name, n):
    """A point whose fixed-payload solve fails (here far over the arm's maximum payload) keeps one NaN
    per joint, so the table of a one- or three-joint study names that arm's deflection states (it had
    two NaNs and the table then named x5, x7 for any arm)."""
    from flexjoint.model.layout import layout
    from flexjoint.studies.stiffness import study_point

    point = study_point(preset(name, study_payload=60.0, max_nodes=300), 5000.0)
    assert not point.solve_status.success
    assert len(point.peak_deflection) == len(point.peak_deflection_rate) == n
    assert np.all(np.isnan(point.peak_deflection))
    study = StiffnessStudy(stiffness=np.array([5000.0]), points=[point], rigid_max_payload=np.nan, payload=60.0,
                           status=Status.STALLED, message="")
    lay = layout(n)
    assert [c for c in study.table() if c.startswith("peak_")] == (
        [f"peak_deflection_{lay.state_names[r]}" for r in lay.deflection]
        + [f"peak_rate_{lay.state_names[r]}" for r in lay.deflection_rate])
