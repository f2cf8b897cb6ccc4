"""The command line (flexjoint.cli, ``python -m flexjoint``): summaries, CSV files, exit codes.

In-process through ``cli.main(argv)`` (returns the exit code), once as a subprocess. Bad input
must give exit code 2 and exactly one line on stderr naming the flag or key — never a traceback;
non-convergence exit code 1 with the plain reason. Property tests feed arbitrary ``--set`` strings
and argument lists through paths that stop before computing (``--check``, an unwritable CSV path).
Every command also runs on the shipped arms of 1 … 4 joints, its tables named by the state layout.
"""
import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexjoint import cli
from flexjoint.model.layout import layout
from flexjoint.studies.payload import PAPER_RESULTS
from flexjoint.files.presets import save_preset, shipped_preset_dir

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.stem for p in shipped_preset_dir().glob("*.toml"))
MISSING_DIR = "/nonexistent-flexjoint-folder/out.csv"


@pytest.fixture(autouse=True)
def user_dir(tmp_path_factory, monkeypatch):
    folder = tmp_path_factory.mktemp("user-presets")
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    return folder


def run(capsys, *argv):
    capsys.readouterr()
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _one_error_line(err, *words):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexjoint: error:") and "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


# ----------------------------------------------------------------------------------------------
# presets
# ----------------------------------------------------------------------------------------------
def test_presets_lists_shipped_and_user_presets(capsys, preset, user_dir):
    save_preset(preset("table1_base").replace(title="My own case"), "my_case")
    code, out, err = run(capsys, "presets")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["name", "kind", "title"]
    rows = {line.split()[0]: line.split(None, 2) for line in lines[1:]}
    assert set(rows) == set(SHIPPED) | {"my_case"}
    assert all(rows[n][1] == "shipped" for n in SHIPPED)
    assert rows["my_case"][1:] == ["user", "My own case"]
    assert rows["case41a_least_effort"][2] == preset("case41a_least_effort").title


def test_presets_rename_delete_and_restore_a_user_preset(capsys, preset, user_dir):
    save_preset(preset("table1_base").replace(title="Mine", payload=3.5), "mine")
    before = (user_dir / "mine.toml").read_bytes()
    code, out, err = run(capsys, "presets", "rename", "mine", "renamed")
    assert (code, err) == (0, "") and "renamed mine to renamed" in out
    assert (user_dir / "renamed.toml").read_bytes() == before and not (user_dir / "mine.toml").exists()
    code, out, err = run(capsys, "presets", "delete", "renamed")
    assert (code, err) == (0, "") and "presets restore renamed" in out
    assert not (user_dir / "renamed.toml").exists()
    code, out, _ = run(capsys, "presets", "trash")
    assert code == 0 and out.splitlines()[1].split()[0] == "renamed" and ".trash" in out
    code, out, _ = run(capsys, "presets")
    assert "renamed" not in out
    code, out, err = run(capsys, "presets", "restore", "renamed")
    assert (code, err) == (0, "") and (user_dir / "renamed.toml").read_bytes() == before
    code, out, _ = run(capsys, "presets", "list")
    assert code == 0 and "renamed" in out and "Mine" in out


def test_presets_rename_over_another_asks_for_overwrite_and_keeps_the_old_one(capsys, preset, user_dir):
    save_preset(preset("table1_base").replace(payload=3.5), "mine")
    save_preset(preset("table1_base").replace(payload=7.0), "other")
    code, _, err = run(capsys, "presets", "rename", "mine", "other")
    assert code == 2
    _one_error_line(err, "presets rename", "'other' exists already", "--overwrite")
    code, out, err = run(capsys, "presets", "rename", "mine", "other", "--overwrite")
    assert code == 0 and "replaced is in the trash" in out
    assert "mass = 3.5" in (user_dir / "other.toml").read_text()
    trashed = list((user_dir / ".trash").iterdir())
    assert len(trashed) == 1 and "mass = 7.0" in trashed[0].read_text()


@pytest.mark.parametrize("argv,words", [
    (["presets", "rename", "table1_base", "mine"], ["shipped preset", "save a copy"]),
    (["presets", "delete", "case41a_least_effort"], ["shipped preset", "cannot be renamed or deleted"]),
    (["presets", "rename", "mine", "table1_base"], ["shipped preset"]),
    (["presets", "rename", "mine", "../x"], ["NEW", "1 to 64 characters"]),
    (["presets", "rename", "Bad Name", "x"], ["OLD", "1 to 64 characters"]),
    (["presets", "delete", "../etc"], ["NAME", "1 to 64 characters"]),
    (["presets", "delete", "never_saved"], ["no user preset named 'never_saved'"]),
    (["presets", "rename", "never_saved", "x"], ["no user preset named 'never_saved'"]),
    (["presets", "restore", "never_deleted"], ["no deleted preset named 'never_deleted'"]),
    (["presets", "rename", "mine"], ["NEW"]),
])
def test_presets_refusals_exit_2_with_one_line_and_change_nothing(capsys, preset, user_dir, argv, words):
    save_preset(preset("table1_base"), "mine")
    shipped = {p.name: p.read_bytes() for p in shipped_preset_dir().glob("*.toml")}
    code, _, err = run(capsys, *argv)
    assert code == 2
    _one_error_line(err, *words)
    assert sorted(p.name for p in user_dir.glob("*.toml")) == ["mine.toml"]
    assert not (user_dir / ".trash").exists() or not any((user_dir / ".trash").iterdir())
    assert {p.name: p.read_bytes() for p in shipped_preset_dir().glob("*.toml")} == shipped


# ----------------------------------------------------------------------------------------------
# solve
# ----------------------------------------------------------------------------------------------
def test_solve_prints_the_summary_and_writes_every_time_series(capsys, tmp_path, solved):
    """table1_base: the CSV holds Solution.table() column for column (equal to an independent solve
    to 1e-12) and the summary carries every figure, peak deflections in degrees."""
    path = tmp_path / "out.csv"
    code, out, err = run(capsys, "solve", "--preset", "table1_base", "--csv", str(path))
    assert code == 0, err
    s = solved("table1_base")
    header, rows = _read_csv(path)
    table = s.table()
    assert header == list(table)
    assert len(rows) == s.t.size
    data = np.array(rows, dtype=float)
    for j, name in enumerate(header):
        np.testing.assert_allclose(data[:, j], table[name], rtol=1e-12, atol=1e-12)
    deg = 180 / math.pi
    for text in ("status: converged (collocation code 0)", "cost: effort", "peak deflection: |x5|",
                 f"{s.peak_deflection[0] * deg:.4g} deg", "peak deflection rate", "peak torque: |u1|",
                 f"{s.peak_torque[0]:.4g} N·m", "boundary-condition residual", "collocation residual",
                 f"nodes: {s.nodes}", "time:", f"csv: {path}"):
        assert text in out, text


@pytest.mark.parametrize("flag,law", [("--modified-law", "modified (eq. 24)"), ("--no-modified-law", "optimal")])
def test_solve_modified_law_flags(capsys, flag, law):
    code, out, err = run(capsys, "solve", "--preset", "case41a_least_effort", flag)
    assert code == 0, err
    assert f"law: {law}" in out


def test_solve_set_changes_the_scenario(capsys):
    code, out, err = run(capsys, "solve", "--set", "payload.mass=3", "--set", "arm.k=5000,5000", "--check")
    assert code == 0, err
    assert "payload 3 kg" in out and "k = (5000, 5000)" in out and "nothing computed" in out


def test_set_an_end_point_on_a_joints_endpoint_takes_effect(capsys):
    """``--set motion.end.point=…`` on a preset whose end is given as joint angles switches it to
    the point (it used to be ignored silently); the summary shows both endpoints as given."""
    code, out, err = run(capsys, "solve", "--set", "motion.end.point=0,1.73", "--check")
    assert code == 0, err
    assert "path: from joints (θ1, θ3) = (60, -120)° to tip point (x, y) = (0, 1.73) m (elbow down)" in out
    code, out, err = run(capsys, "solve", "--set", "motion.end.point[0]=0.5", "--check")
    assert code == 2
    _one_error_line(err, "--set", "motion.end.point[0]", 'kind = "joints"', "motion.end.point = [x, y]")


def test_non_convergence_exits_1_with_the_plain_reason(capsys, tmp_path):
    path = tmp_path / "never.csv"
    code, out, err = run(capsys, "solve", "--set", "solver.max_nodes=101", "--csv", str(path))
    assert code == 1
    assert "status: stalled (collocation code 1) — did not converge: the mesh cap" in out
    assert path.exists() and "(not converged" in out   # the last iterate, labelled as such
    assert err.strip().splitlines() == [err.strip()] and "mesh cap" in err and "Traceback" not in err


BAD_INPUT = [
    (["solve", "--preset", "no_such_preset"], ["--preset", "no_such_preset", "table1_base"]),
    (["solve", "--preset", "Bad Name!"], ["--preset", "meta.name"]),
    (["solve", "--set", "arm.k[1]=-5"], ["--set", "arm.k[1]", "≥ 1 and", "1e9"]),
    (["solve", "--set", "payload.mass=heavy"], ["--set", "payload.mass", "1000 kg"]),
    (["solve", "--set", "no-equals-sign"], ["--set", "key=value"]),
    (["solve", "--set", "arm.colour=red"], ["--set", "arm.colour"]),
    (["solve", "--set", "motion.ramp=0.7"], ["--set", "motion.ramp", "tf/2"]),
    (["solve", "--modified-law"], ["--modified-law", "motion.ramp"]),
    (["solve", "--csv", MISSING_DIR], ["--csv", "does not exist"]),
    (["solve", "--csv", "/tmp"], ["--csv", "folder"]),
    (["solve", "--frobnicate"], ["--frobnicate"]),
    (["max-payload", "--method", "guess"], ["--method", "paper", "robust", "direct"]),
    (["max-payload", "--csv", MISSING_DIR], ["--csv"]),
    (["stiffness", "--k", "-5"], ["--k", "≥ 1 and"]),
    (["stiffness", "--k", "0.5"], ["--k", "≥ 1 and", "1e9 N·m/rad"]),
    (["stiffness", "--k", "abc"], ["--k", "abc"]),
    (["stiffness", "--k", "1e12"], ["--k", "1e9"]),
    (["stiffness", "--workers", "0"], ["--workers", "1 to 64"]),
    (["presets", "extra"], ["extra"]),
    ([], ["presets", "solve"]),
    (["fly"], ["fly"]),
]


@pytest.mark.parametrize("argv,words", BAD_INPUT, ids=[" ".join(a) or "(none)" for a, _ in BAD_INPUT])
def test_bad_input_exits_2_with_one_clear_line(capsys, argv, words):
    code, out, err = run(capsys, *argv)
    assert code == 2
    _one_error_line(err, *words)


HOSTILE_SET = [
    (["solve", "--check", "--set", "payload.mass=" + "7" * 5000], ["--set", "payload.mass", "5,000 digits", "30"]),
    (["solve", "--check", "--set", "arm.k=" + "[" * 5000 + "1" + "]" * 5000], ["--set", "arm.k", "8 levels"]),
    (["compare", "--vary", "arm.k=" + "9" * 5000], ["--vary", "arm.k", "5,000 digits"]),
    (["compare", "--vary", "payload.mass=" + "{a=" * 5000 + "1" + "}" * 5000], ["--vary", "payload.mass", "8 levels"]),
    (["solve", "--time-budget", "-1"], ["--time-budget", "604800"]),
    (["solve", "--check", "--time-budget", "-1"], ["--time-budget", "604800"]),
]


@pytest.mark.parametrize("argv,words", HOSTILE_SET, ids=[a[-1][:24] + f"-{i}" for i, (a, _) in enumerate(HOSTILE_SET)])
def test_hostile_set_values_name_the_key_and_nothing_is_printed_first(capsys, argv, words):
    """A 5000-digit integer or brackets 5000 deep in --set / --vary are refused by the preset files'
    bounds, naming the key (they were 'internal error: ValueError / RecursionError'); a refused
    --time-budget is said before the scenario is printed."""
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "", out
    _one_error_line(err, *words)
    assert len(err) < 800


@pytest.mark.parametrize("n", [1, 3, 4])
def test_set_arm_n_resizes_the_lists_as_the_editor_does(capsys, n):
    """--set arm.n=3 on a two-joint preset resizes every per-joint list not given (it was refused
    naming arm.L) and says so; a list given beside it is taken as given."""
    code, out, err = run(capsys, "solve", "--check", "--set", f"arm.n={n}")
    assert code == 0, err
    assert f"note: arm.n = {n}" in out and f"arm: {n} joint" in out
    assert "k = (" + ", ".join(["10000"] * n) + ")" in out
    ks = "[" + ", ".join(str(5000 + i) for i in range(n)) + "]"
    code, out, err = run(capsys, "solve", "--check", "--set", f"arm.n={n}", "--set", f"arm.k={ks}")
    assert code == 0, err
    assert "k = (" + ", ".join(str(5000 + i) for i in range(n)) + ")" in out


def test_help_exits_0(capsys):
    code, out, _ = run(capsys, "solve", "--help")
    assert code == 0 and "--preset" in out and "--set" in out and "--csv" in out


# ----------------------------------------------------------------------------------------------
# max-payload and stiffness
# ----------------------------------------------------------------------------------------------
def test_max_payload_robust_prints_result_and_history(capsys, tmp_path):
    path = tmp_path / "history.csv"
    code, out, err = run(capsys, "max-payload", "--preset", "case42a_max_payload_least_effort", "--csv", str(path))
    assert code == 0, err
    line = next(x for x in out.splitlines() if x.startswith("maximum payload:"))
    assert abs(float(line.split()[2]) - 12.04) <= 0.03   # the feasibility limit, ~12.04 kg
    for text in ("why it ended: converged", "certified bracket", "time:",
                 *(f"{v:g} kg {k}" for k, v in PAPER_RESULTS.items())):
        assert text in out, text
    header, rows = _read_csv(path)
    assert header[:3] == ["index", "payload", "step"]
    steps = [x for x in out.splitlines() if x.strip().startswith("step ")]
    assert len(rows) == len(steps) >= 2


def test_stiffness_prints_table_and_writes_csv(capsys, tmp_path):
    path = tmp_path / "study.csv"
    code, out, err = run(capsys, "stiffness", "--preset", "stiffness_study", "--k", "5000", "500",
                         "--workers", "1", "--csv", str(path))
    assert code == 0, err
    assert "rigid arm: maximum" in out and "1/3" in out and "3/3" in out
    header, rows = _read_csv(path)
    assert "max_payload" in header and [float(r[0]) for r in rows] == [500.0, 5000.0]


def test_stiffness_check_shows_default_values(capsys):
    code, out, err = run(capsys, "stiffness", "--preset", "stiffness_study", "--check")
    assert code == 0, err
    assert "stiffness values: 500, " in out and "100000 N·m/rad" in out


# ----------------------------------------------------------------------------------------------
# as a subprocess
# ----------------------------------------------------------------------------------------------
def test_module_entry_point_as_a_subprocess(tmp_path):
    path = tmp_path / "sub.csv"
    ok = subprocess.run([sys.executable, "-m", "flexjoint", "solve", "--preset", "table1_base", "--csv", str(path)],
                        capture_output=True, text=True, cwd=REPO, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert "status: converged" in ok.stdout and path.stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "flexjoint", "solve", "--set", "arm.k=-1,5"],
                         capture_output=True, text=True, cwd=REPO, timeout=300)
    assert bad.returncode == 2
    _one_error_line(bad.stderr, "--set", "arm.k")


# ----------------------------------------------------------------------------------------------
# properties: never a traceback, exit code in {0, 1, 2}
# ----------------------------------------------------------------------------------------------
FAST = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
KEYS = st.sampled_from(["payload.mass", "arm.k", "arm.k[1]", "arm.k[7]", "arm", "weights.W2", "motion.end",
                        "motion.end.point", "motion.ramp", "bounds.kind", "solver.tol", "solver.max_nodes",
                        "meta.name", "study.n", "x", "a.b.c.d"])
VALUES = st.one_of(st.text(max_size=30), st.floats(allow_nan=True).map(repr), st.integers().map(str),
                   st.lists(st.floats(allow_nan=False, width=32), max_size=5).map(lambda v: ",".join(map(repr, v))),
                   st.sampled_from(["[0, 1.73]", "{kind = \"point\", point = [0, 1.73]}", "constant", "1e400",
                                    "\"x\"", "[[1]]", "inf", "-0", "true"]))


@FAST
@given(text=st.one_of(st.text(max_size=60), st.builds(lambda k, v: f"{k}={v}", KEYS, VALUES)))
def test_any_set_string_is_refused_or_accepted_cleanly(capsys, text):
    """Arbitrary --set text: exit 2 with one line naming --set (bad value) or --csv (the value was
    fine; the unwritable CSV path stops the command before any solve)."""
    code, out, err = run(capsys, "solve", "--set", text, "--csv", MISSING_DIR)
    assert code == 2
    _one_error_line(err)
    assert "--set" in err or "--csv" in err
    assert "internal error" not in err


TOKENS = st.sampled_from(["solve", "max-payload", "stiffness", "presets", "--preset", "table1_base",
                          "vertical_plane_demo", "--set", "payload.mass=3", "--csv", "--k", "500", "-1",
                          "--method", "paper", "direct", "--modified-law", "--no-modified-law", "--workers",
                          "--", "-", "--check", "=", "--help"])


@FAST
@given(argv=st.lists(st.one_of(TOKENS, st.text(max_size=12)), max_size=8),
       command=st.sampled_from(["solve", "max-payload", "stiffness", "presets"]))
def test_any_argument_list_never_raises(capsys, tmp_path, argv, command):
    """Arbitrary argument lists (with --check, so nothing is computed): exit code 0, 1 or 2, never an
    exception or an internal error."""
    code, out, err = run(capsys, command, *argv, "--check")
    assert code in (0, 1, 2)
    assert "Traceback" not in err and "internal error" not in err
    if code == 2:
        _one_error_line(err)


# ----------------------------------------------------------------------------------------------
# every command on arms of n = 1 … 4 joints: each runs, and each printed table and CSV file has the
# columns of the state layout of n joints (flexjoint.model.layout), never the two-joint ones written
# in. Small budgets and grids: one stiffness value, two sweep points, three GIF frames.
# ----------------------------------------------------------------------------------------------
PRESETS = {1: "one_link_flexible", 2: "table1_base", 3: "three_link_flexible", 4: "four_link_flexible"}
# beyond two joints a command's solves take seconds (four joints: a maximum payload ~2 s)
JOINTS = [pytest.param(n, id=f"n{n}", marks=[pytest.mark.slow] if n > 2 else []) for n in PRESETS]
BUDGET = ("--time-budget", "300")


@pytest.fixture(params=JOINTS)
def n(request, kernels_of):
    """The number of joints; its kernels made once for the session, before the first test."""
    kernels_of(request.param)
    return request.param


def _names(lay, rows):
    return [lay.state_names[r] for r in rows]


def _line(out, start):
    return next(line for line in out.splitlines() if line.startswith(start))


def test_stiffness_table_has_a_column_per_joint(capsys, tmp_path, n):
    """The printed table and the CSV name each joint's deflection by the layout (one joint: |x3| and
    x3..x4; it used to end in "internal error: IndexError" after computing every point)."""
    lay, path = layout(n), tmp_path / "study.csv"
    code, out, err = run(capsys, "stiffness", "--preset", PRESETS[n], "--k", "5000", "--workers", "1",
                         "--csv", str(path), *BUDGET)
    assert (code, err) == (0, ""), err
    deflections = _names(lay, lay.deflection)
    head = _line(out, f"{'k N·m/rad':>12}").split()
    assert head[5:] == [w for name in deflections for w in (f"|{name}|", "deg")] + [
        "RMS", f"{deflections[0]}..{lay.state_names[lay.deflection_rate[-1]]}"]
    row = _line(out, f"{5000:>12g}").split()
    assert len(row) == 3 + n + 1 and all(math.isfinite(float(v)) for v in row)
    header, rows = _read_csv(path)
    assert [c for c in header if c.startswith("peak_deflection_")] == [f"peak_deflection_{x}" for x in deflections]
    assert [c for c in header if c.startswith("peak_rate_")] == [
        f"peak_rate_{x}" for x in _names(lay, lay.deflection_rate)]
    # the CSV's peak deflections are the printed ones (rad against deg)
    printed = [float(v) for v in row[3:3 + n]]
    written = [math.degrees(float(rows[0][header.index(f"peak_deflection_{x}")])) for x in deflections]
    assert printed == pytest.approx(written, abs=1e-4)
    if n == 1:
        assert "|x3| deg" in out and "RMS x3..x4" in out and "|x5|" not in out


def test_solve_prints_and_writes_the_states_of_n_joints(capsys, tmp_path, n):
    lay, path = layout(n), tmp_path / "solve.csv"
    code, out, err = run(capsys, "solve", "--preset", PRESETS[n], "--csv", str(path), *BUDGET)
    assert (code, err) == (0, ""), err
    assert _line(out, "peak deflection: ").count("|x") == n
    for name in _names(lay, lay.deflection):
        assert f"|{name}| " in _line(out, "peak deflection: ")
    for name in _names(lay, lay.deflection_rate):
        assert f"|{name}| " in _line(out, "peak deflection rate: ")
    assert _line(out, "peak torque: ").count("|u") == n
    assert (f"vibration RMS of {lay.state_names[lay.deflection[0]]}.."
            f"{lay.state_names[lay.deflection_rate[-1]]}:") in out
    header, rows = _read_csv(path)
    assert header[1:1 + lay.n_states] == list(lay.state_names) and f"x{lay.n_states + 1}" not in header
    assert [c for c in header if c in {f"u{i}" for i in range(1, 6)}] == list(lay.control_names)


def test_max_payload_of_n_joints(capsys, tmp_path, n):
    path = tmp_path / "history.csv"
    code, out, err = run(capsys, "max-payload", "--preset", PRESETS[n], "--csv", str(path), *BUDGET)
    assert (code, err) == (0, ""), err
    assert float(_line(out, "maximum payload:").split()[2]) > 0 and "certified bracket" in out
    header, rows = _read_csv(path)
    assert len(rows) == sum(line.strip().startswith("step ") for line in out.splitlines()) >= 1


def test_compare_of_n_joints_has_a_figure_per_joint(capsys, tmp_path, n):
    path = tmp_path / "cmp.csv"
    code, out, err = run(capsys, "compare", "--preset", PRESETS[n], "--vary", "payload.mass=1",
                         "--label", "a", "--label", "b", "--csv", str(path), *BUDGET)
    assert (code, err) == (0, ""), err
    for start in ("peak deflection per joint (deg)", "peak torque per joint (N·m)"):
        cells = _line(out, start)[len(start):].split()  # "v1, v2, … vn" per case
        assert len(cells) == 2 * n
    header, rows = _read_csv(path)
    assert [c for c in header if c.startswith("peak_deflection_")] == [f"peak_deflection_{j}" for j in range(1, n + 1)]
    assert [r[0] for r in rows] == ["a", "b"]


def test_sweep_of_n_joints(capsys, tmp_path, n):
    path = tmp_path / "sweep.csv"
    code, out, err = run(capsys, "sweep", "--preset", PRESETS[n], "--key", "payload.mass", "--values", "1,2",
                         "--metric", "peak-deflection", "--workers", "1", "--no-cache", "--csv", str(path), *BUDGET)
    assert (code, err) == (0, ""), err
    assert "2 of 2 points finished, 2 converged" in out
    header, rows = _read_csv(path)
    values = [float(r[header.index("peak_deflection")]) for r in rows]
    assert len(values) == 2 and all(0 < v < 1 for v in values)


def test_animate_of_n_joints(capsys, tmp_path, n):
    path = tmp_path / "arm.gif"
    code, out, err = run(capsys, "animate", "--preset", PRESETS[n], "--gif", str(path), "--frames", "3", *BUDGET)
    assert (code, err) == (0, ""), err
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize("n", [1, 3, 4])
def test_map_of_another_n_is_refused_with_one_line_naming_the_key(capsys, n):
    """The map's end points are tip points (inverse kinematics of two joints): any other n is bad
    input (exit 2, one line naming arm.n), not an internal error."""
    code, out, err = run(capsys, "map", "--preset", PRESETS[n], "--grid", "3", "--workers", "1", "--no-cache")
    assert code == 2 and out == ""
    _one_error_line(err, f"arm.n = {n}", "two joints only")


def test_map_of_two_joints_is_planned(capsys):
    code, out, err = run(capsys, "map", "--preset", PRESETS[2], "--grid", "3", "--check")
    assert (code, err) == (0, "") and "map: 3 × 3 end points" in out
