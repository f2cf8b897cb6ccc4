"""AppTest: the "Sweeps and maps" page — a small sweep run as a background job, its chart, table and
CSV, and a bad grid refused with the key named before anything runs."""
from __future__ import annotations

import pytest

from app_helpers import button, charts, open_page, run_until, texts


@pytest.mark.slow
def test_a_sweep_of_the_final_time_draws_its_line_table_and_csv():
    at = open_page("sweeps")
    at.number_input(key="fj.sweeps.first.n.motion.tf").set_value(2).run()
    at.selectbox(key="fj.sweeps.metric").set_value("cost").run()
    assert "2 points: motion.tf = 0.8, 1.2" in texts(at.caption)
    button(at, "Run").click().run()
    run_until(at, lambda a: any(h.value == "Results" for h in a.header))
    assert not at.exception
    assert charts(at), "the sweep's line chart"
    table = at.dataframe[-1].value
    assert len(table) == 2 and {"value 1", "cost", "status"} <= set(table.columns)
    assert list(table["status"]) == ["converged", "converged"]
    assert [d for d in at.get("download_button") if "one row per point" in str(d.proto.label)]


def test_a_value_outside_the_keys_range_is_named_before_anything_runs():
    at = open_page("sweeps")
    at.number_input(key="fj.sweeps.first.lo.motion.tf").set_value(-1.0).run()
    assert "motion.tf" in texts(at.error) and "final time must be" in texts(at.error)
    assert not [b for b in at.button if b.label == "Run"]
