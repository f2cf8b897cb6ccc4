"""AppTest: the stiffness page runs a (small) study and shows the three plots and the CSV."""
from __future__ import annotations

import pyarrow as pa
import pytest

from flexjoint.files.presets import load_preset
from app_helpers import button, charts, has_metric, open_page, run_until, texts


def test_small_study_shows_payload_deflection_and_vibration_against_stiffness():
    sc = load_preset("stiffness_study").replace(study_k_min=2000.0, study_k_max=20000.0,
                                                 study_n=2)
    at = open_page("stiffness", sc)
    assert "2 stiffness values from 2000 to 20000" in texts(at.markdown)
    button(at, "Run the study").click().run()
    run_until(at, has_metric("rigid arm: maximum payload"))
    assert not at.exception, [e.value for e in at.exception]
    metrics = {m.label: m.value for m in at.metric}
    assert metrics["rigid arm: maximum payload"].endswith("kg")
    assert len(charts(at)) == 3
    assert any(d.label.startswith("CSV: the study") for d in at.get("download_button"))
    log = at.dataframe[0].value
    assert list(log["stiffness (N·m/rad)"]) == ["2,000", "20,000", "rigid arm"]
    # the rigid arm has no joint deflection: its cells show a dash, not "None"
    shown = pa.ipc.open_stream(at.dataframe[0].proto.arrow_data.styler.display_values).read_all().to_pandas()
    rigid = shown[shown["stiffness (N·m/rad)"] == "rigid arm"].iloc[0]
    assert rigid["peak |x5| (deg)"] == rigid["peak |x7| (deg)"] == rigid["RMS vibration"] == "—"
    assert shown["max payload (kg)"].str.fullmatch(r"\d+\.\d{4}").all()


@pytest.mark.slow
def test_study_of_one_joint_shows_one_deflection_column_and_its_csv():
    sc = load_preset("one_link_flexible").replace(study_k_min=2000.0, study_k_max=20000.0, study_n=2)
    at = open_page("stiffness", sc)
    assert "every joint alike" in texts(at.markdown)
    button(at, "Run the study").click().run()
    run_until(at, has_metric("rigid arm: maximum payload"))
    assert not at.exception, [e.value for e in at.exception]
    assert len(charts(at)) == 3
    log = at.dataframe[0].value
    assert [c for c in log.columns if c.startswith("peak")] == ["peak |x3| (deg)"]
    from flexjoint.files import export
    study = at.session_state["fj.job.study"].result(0).value
    header = export.table_csv(study.table()).decode().splitlines()[0].split(",")  # the CSV button's bytes
    assert "peak_deflection_x3" in header and "peak_rate_x4" in header


@pytest.mark.slow
def test_the_springs_energy_explains_the_curve():
    sc = load_preset("stiffness_study").replace(study_k_min=500.0, study_k_max=1e5, study_n=3)
    at = open_page("stiffness", sc)
    button(at, "Run the study").click().run()
    run_until(at, has_metric("rigid arm: maximum payload"))
    assert "Why the curve is not monotone" in texts(at.header)
    energy = [b for b in at.button if b.label.startswith("Show the springs' energy")]
    assert energy and "500" in energy[0].label and "100,000" in energy[0].label
    energy[0].click().run()
    assert not at.exception, [e.value for e in at.exception]
    assert len(charts(at)) == 4
    table = at.table[-1].value
    assert list(table.columns) == ["k = 500", "k = 7,071", "k = 100,000"]
    held = table.loc["most energy held (J)"].astype(float)
    back = table.loc["energy given back over the motion (J)"].astype(float)
    # the soft springs hold and return far more energy than the stiff ones
    assert held["k = 500"] > 10 * held["k = 100,000"] and back["k = 500"] > 5 * back["k = 100,000"]


def test_spring_exchange_is_the_energy_of_the_deflections(solved):
    import numpy as np

    from flexjoint.studies.stiffness import spring_exchange

    sol = solved("case41a_least_effort", modified_law=False)
    e = spring_exchange(sol)
    k = np.array(sol.scenario.k)
    d = sol.x[[4, 6]]
    assert np.allclose(e.energy, 0.5 * (k[:, None] * d ** 2).sum(axis=0))
    assert np.allclose(e.spring_torque, k[:, None] * d)
    assert e.returned >= e.peak_energy - e.energy[-1] - 1e-12 and e.energy[0] == pytest.approx(0, abs=1e-9)
    with pytest.raises(ValueError, match="flexible arm"):
        spring_exchange(None)
