"""Comparing solved cases (flexjoint.studies.compare): labels, figures of merit, differences."""
from __future__ import annotations

import math

import pytest

from flexjoint.files.export import records_csv
from flexjoint.files.presets import load_preset
from flexjoint.model.errors import ScenarioError
from flexjoint.solvers.solve import solve
from flexjoint.studies.compare import (LABEL_MAX, check_label, comparison, comparison_rows, compatible,
                                       differences, suggest_label, summary)


@pytest.fixture(scope="module")
def two():
    a = load_preset("case41a_least_effort")
    return solve(a), solve(a.replace(payload=5.0))


def test_labels_are_checked_with_the_field_named():
    assert check_label("  k = 500,\tstiff  ") == "k = 500, stiff"
    for bad in ("", "   ", "x" * (LABEL_MAX + 1), "bell\x07", None, 3):
        with pytest.raises(ScenarioError) as err:
            check_label(bad)
        assert err.value.field == "label" and str(LABEL_MAX) in err.value.allowed
    with pytest.raises(ScenarioError) as err:
        check_label("Least Effort", taken=["least effort"])
    assert err.value.field == "label" and "not used by another case" in str(err.value)
    assert check_label("x" * LABEL_MAX) == "x" * LABEL_MAX


def test_suggested_labels_describe_the_scenario_and_are_unique():
    sc = load_preset("case41a_least_effort")
    first = suggest_label(sc)
    assert first == "least effort, 2 kg, k 10000, 1 s"
    second = suggest_label(sc, taken=[first])
    assert second == first + " (2)" and suggest_label(sc, [first, second]) == first + " (3)"
    each = suggest_label(sc.replace(k=(500.0, 20000.0)))
    assert "k 500/20000" in each and len(each) <= LABEL_MAX
    assert len(suggest_label(load_preset("four_link_flexible").replace(k=(123456.0, 234567.0, 345678.0, 456789.0)))) <= LABEL_MAX


def test_differences_name_the_changed_keys_with_both_values():
    a = load_preset("case41a_least_effort")
    b = load_preset("case41b_least_vibration")
    d = differences(a, b)
    assert set(d) == {"weights.W1", "weights.W2"}
    assert d["weights.W2"] == ("0, 0, 0, 0", "1, 1, 100, 100")
    assert differences(a, a.replace(title="another title")) == {}
    c = a.replace(payload=5.0, k=(1000.0, 1000.0))
    assert differences(a, c) == {"payload.mass": ("2", "5"), "arm.k": ("10000, 10000", "1000, 1000")}


def test_summary_and_rows_side_by_side(two):
    light, heavy = two
    table = comparison({"2 kg": light, "5 kg": heavy})
    assert list(table) == ["2 kg", "5 kg"]
    assert table["2 kg"]["payload"] == 2.0 and table["5 kg"]["payload"] == 5.0
    # a heavier payload needs more effort and deflects the joints more
    assert table["5 kg"]["cost_effort"] > table["2 kg"]["cost_effort"]
    assert table["5 kg"]["peak_deflection"][0] > table["2 kg"]["peak_deflection"][0]
    assert table["2 kg"]["peak_deflection"][0] == pytest.approx(math.degrees(light.peak_deflection[0]))
    rows = comparison_rows({"2 kg": light})
    assert rows[0]["label"] == "2 kg" and {"peak_deflection_1", "peak_deflection_2", "peak_torque_2"} <= set(rows[0])
    text = records_csv(comparison_rows({"2 kg": light, "5 kg": heavy})).decode()
    header, first, second = text.splitlines()
    assert header.startswith("label,converged,payload") and first.startswith("2 kg,True,2.0")


def test_one_joint_rows_keep_their_per_joint_columns():
    s = solve(load_preset("one_link_flexible"))
    row = comparison_rows({"one": s})[0]
    assert "peak_deflection_1" in row and "peak_torque_1" in row and "peak_deflection_2" not in row


def test_failed_solution_has_nan_figures_and_compatibility_is_by_joints(two):
    light, _ = two
    failed = solve(load_preset("case41a_least_effort"), time_budget=1e-6)
    f = summary(failed)
    assert f["converged"] is False and not failed.t.size
    assert math.isnan(f["cost_total"]) and all(math.isnan(v) for v in f["peak_deflection"])
    assert compatible(light, failed) and compatible(light, light.scenario)
    assert not compatible(light, load_preset("one_link_flexible"))
