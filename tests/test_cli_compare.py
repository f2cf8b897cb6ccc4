"""``python -m flexjoint compare``: several cases solved and printed side by side, a CSV row each."""
import csv

import pytest

from flexjoint import cli


@pytest.fixture(autouse=True)
def user_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(tmp_path_factory.mktemp("user-presets")))


def run(capsys, *argv):
    capsys.readouterr()
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_compare_prints_the_cases_side_by_side_and_writes_a_row_each(capsys, tmp_path):
    path = tmp_path / "cmp.csv"
    code, out, err = run(capsys, "compare", "--preset", "table1_base", "--vary", "payload.mass=5",
                         "--vary", "payload.mass=1 arm.k=2000,2000", "--label", "base", "--csv", str(path))
    assert code == 0, err
    assert "least effort, 5 kg, k 10000, 1 s: payload.mass 2 -> 5 (against base)" in out
    assert "arm.k 10000, 10000 -> 2000, 2000" in out
    header = [line for line in out.splitlines() if line.strip().startswith("base")][0]
    assert "least effort, 1 kg, k 2000, 1 s" in header
    rows = list(csv.DictReader(path.open()))
    assert [r["label"] for r in rows] == ["base", "least effort, 5 kg, k 10000, 1 s",
                                          "least effort, 1 kg, k 2000, 1 s"]
    assert [float(r["payload"]) for r in rows] == [2.0, 5.0, 1.0]
    # more payload, more effort; a softer joint deflects more
    assert float(rows[1]["cost_effort"]) > float(rows[0]["cost_effort"])
    assert float(rows[2]["peak_deflection_1"]) > float(rows[0]["peak_deflection_1"])


def test_compare_two_presets(capsys):
    code, out, err = run(capsys, "compare", "--preset", "case41a_least_effort", "--preset",
                         "case41b_least_vibration", "--label", "effort", "--label", "vibration")
    assert code == 0, err
    assert "weights.W2 0, 0, 0, 0 -> 1, 1, 100, 100" in out
    line = [s for s in out.splitlines() if s.startswith("RMS vibration")][0]
    effort, vibration = map(float, line.split()[-2:])
    assert vibration < effort


@pytest.mark.parametrize("argv, words", [
    (["compare"], "at least two cases"),
    (["compare", "--vary", "payload.mass=-1"], "--vary 'payload.mass=-1': payload.mass = -1"),
    (["compare", "--vary", "payload.mass=3", "--label", "a", "--label", "a"], "--label: label = 'a'"),
    (["compare", "--vary", "payload.mass=3", "--label", "a", "--label", "b", "--label", "c"], "at most one per case"),
    (["compare", "--preset", "no_such_preset", "--vary", "payload.mass=3"], "--preset 'no_such_preset'"),
    (["compare", "--vary", "nonsense"], "--vary 'nonsense'"),
])
def test_bad_compare_input_is_one_line_naming_the_flag(capsys, argv, words):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_compare_check_solves_nothing(capsys):
    code, out, err = run(capsys, "compare", "--vary", "payload.mass=3", "--check")
    assert code == 0 and "case 'least effort, 3 kg, k 10000, 1 s':" in out and "mesh nodes" not in out
