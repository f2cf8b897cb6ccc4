"""AppTest: the "Sweeps and maps" page — a small sweep run as a background job, its chart, table and
CSV, and a bad grid refused with the key named before anything runs."""
from __future__ import annotations

import json

import pytest

from app_helpers import button, charts, open_page, run_until, texts


@pytest.mark.slow
def test_a_sweep_of_the_final_time_draws_its_line_table_and_csv():
    at = open_page("sweeps")
    at.slider(key="fj.sweeps.first.n.motion.tf").set_value(2).run()
    at.selectbox(key="fj.sweeps.metric").set_value("cost").run()
    assert "2 points: motion.tf = 0.8, 1.2" in texts(at.caption)
    button(at, "Run").click().run()
    run_until(at, lambda a: any(h.value == "Results" for h in a.header))
    assert not at.exception
    (chart,) = charts(at)
    # the swept key with its quantity and unit, on the axis and over the table's column (issue 26.10)
    spec = json.loads(chart.proto.spec)
    assert spec["encoding"]["x"]["title"] == "final time (motion.tf, s)"
    table = at.dataframe[-1].value
    assert len(table) == 2 and {"final time (motion.tf, s)", "cost", "status"} <= set(table.columns)
    assert list(table["status"]) == ["converged", "converged"]
    # no column of nothing: a sweep of the cost has no maximum payload, and shows no "None" for it
    assert "max payload (kg)" not in table.columns
    assert not table.isna().any().any(), table
    assert [d for d in at.get("download_button") if "one row per point" in str(d.proto.label)]


def test_a_decimal_comma_is_read_as_a_point_and_letters_are_refused_naming_the_key():
    """Issue 26.9 on the sweeps page: the browser's number input took "2,5" for 25."""
    at = open_page("sweeps")
    at.text_input(key="fj.sweeps.first.lo.motion.tf").input("0,9").run()
    at.text_input(key="fj.sweeps.first.hi.motion.tf").input("۱٫۱").run()     # Persian digits and separator
    assert not at.exception and not texts(at.error)
    caption = texts(at.caption)
    assert "motion.tf = 0.9, 0.95, 1, 1.05, 1.1" in caption, caption
    at.text_input(key="fj.sweeps.first.hi.motion.tf").input("1.1x").run()
    assert "motion.tf" in texts(at.error) and "1.1x" in texts(at.error)
    assert not [b for b in at.button if b.label == "Run"]


def test_a_value_outside_the_keys_range_is_named_before_anything_runs():
    at = open_page("sweeps")
    at.text_input(key="fj.sweeps.first.lo.motion.tf").input("-1").run()
    assert "motion.tf" in texts(at.error) and "final time must be" in texts(at.error)
    assert not [b for b in at.button if b.label == "Run"]


def test_a_visitor_cannot_name_a_scheduler(monkeypatch):
    """No field for an address (any visitor could make the server connect to any host and port); without
    the operator's FLEXJOINT_SCHEDULER there is no cluster choice at all."""
    monkeypatch.delenv("FLEXJOINT_SCHEDULER", raising=False)
    at = open_page("sweeps")
    assert {t.label for t in at.text_input} == {"from", "to"}, [t.label for t in at.text_input]  # the range only
    assert not [c for c in at.checkbox if "Dask" in c.label]


@pytest.mark.slow
def test_the_operators_silent_cluster_ends_the_job_with_the_reason(monkeypatch, silent_scheduler):
    """The operator's scheduler accepts and never answers: the sweep ends FAILED within the 5 s limit with the
    reason (it held the search worker for good, and every other visitor's searches behind it)."""
    monkeypatch.setenv("FLEXJOINT_SCHEDULER", silent_scheduler)
    at = open_page("sweeps")
    at.slider(key="fj.sweeps.first.n.motion.tf").set_value(2).run()
    [box] = [c for c in at.checkbox if c.label == "Run on this server's Dask cluster"]
    box.check().run()
    button(at, "Run").click().run()
    run_until(at, lambda a: "did not answer within 5 s" in texts(a.error), timeout=60)
    assert "The sweep failed" in texts(at.error)


def test_a_sweeps_table_shows_no_column_of_nothing_and_no_none():
    """The grid writes "None" for a missing number: a column computed nowhere is left out, and a
    column missing at some points shows "—" there (issue 26.10)."""
    from flexjoint.app import figures

    nan = float("nan")
    rows = [{"final time (motion.tf, s)": 0.8, "max payload (kg)": 4.67153, "cost": nan, "status": "converged"},
            {"final time (motion.tf, s)": 1.2, "max payload (kg)": None, "cost": nan, "status": "stalled"}]
    table = figures.table(rows).data
    assert list(table.columns) == ["final time (motion.tf, s)", "max payload (kg)", "status"]
    assert list(table["max payload (kg)"]) == ["4.6715", "—"]
    assert list(table["final time (motion.tf, s)"]) == [0.8, 1.2]      # a full column stays numeric
    assert not table.isna().any().any()
