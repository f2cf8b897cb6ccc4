"""Fault injection: hostile preset files, racing saves, interrupted saves, the umask, terminal escapes,
runaway CLI jobs (issues "faults and hostile files" and "faults, second list").

Every hostile file of the probe's kinds is put into the user presets folder; the listing, loading
and the command line must refuse it with a message naming ``file`` and never raise a parser's own
exception.  The app-side faults (pages, workers, the job runner) are in ``test_app_faults.py``.
"""
from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from flexjoint import cli
from flexjoint.files import presets as P
from flexjoint.model.errors import ScenarioError

REPO = Path(__file__).resolve().parent.parent

#: The probe's hostile files: name -> bytes (each at most 1 MiB, the size limit is tested apart).
HOSTILE = {
    "deep_arrays": ("[arm]\nk = " + "[" * 10_000 + "]" * 10_000 + "\n").encode(),
    "deep_tables": ("x = " + "{a = " * 5_000 + "1" + "}" * 5_000 + "\n").encode(),
    "deep_headers": ("".join(f"[{'.'.join(['t'] * d)}]\n" for d in range(1, 40))).encode(),
    "huge_int": ("[payload]\nmass = " + "9" * 5_000 + "\n").encode(),
    "many_keys": "\n".join(f"k{i} = 1" for i in range(100_000)).encode()[: P.MAX_PRESET_BYTES],
    "long_array": ("[arm]\nk = [" + ",".join(["1"] * 400_000) + "]\n").encode()[: P.MAX_PRESET_BYTES - 2] + b"]\n",
    "control_title": b'[meta]\ntitle = "\\u001b[31mred\\u001b[0m"\n',
    "nul_bytes": b"[payload]\nmass = 3.0\n\x00\x00",
    "not_utf8": b"[meta]\ntitle = \"\xff\xfe\"\n",
    "bad_toml": b"[payload\nmass = = 3\n",
    "long_string": ('[meta]\ndescription = "' + "x" * 900_000 + '"\n').encode(),
    "wrong_types": b'[arm]\nk = "stiff"\n',
    "nan": b"[payload]\nmass = nan\n",
    "unknown_key": b"[arm]\nspring = 3\n",
}
BOM_OK = "\ufeff[payload]\nmass = 3.0\n".encode()


@pytest.fixture(autouse=True)
def user_dir(tmp_path, monkeypatch):
    folder = tmp_path / "user-presets"
    folder.mkdir()
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    P._SWEPT.discard(str(folder))
    return folder


def _put(folder, name, data):
    (folder / f"{name}.toml").write_bytes(data)


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_a_hostile_file_is_refused_naming_the_file_never_a_parser_exception(kind):
    with pytest.raises(ScenarioError) as info:
        P.scenario_from_toml_bytes(HOSTILE[kind])
    assert isinstance(info.value.field, str) and info.value.field   # names what is wrong
    assert "Traceback" not in str(info.value) and "\x1b" not in str(info.value)


def test_a_bom_is_read():
    assert P.scenario_from_toml_bytes(BOM_OK).payload == 3.0


def test_one_bad_file_never_takes_the_listing_down(user_dir, capsys):
    for kind, data in HOSTILE.items():
        _put(user_dir, kind.replace("_", "-"), data)
    _put(user_dir, "good", BOM_OK)
    rows = P.list_presets()                       # never raises
    names = {n for n, _, _ in rows}
    assert "good" in names and "table1_base" in names
    assert not names & {k.replace("_", "-") for k in HOSTILE}
    problems = dict(P.preset_problems())
    assert set(problems) == {k.replace("_", "-") for k in HOSTILE}
    assert all(r.startswith("unreadable: ") for r in problems.values())
    # the command line lists them as unreadable, as plain text, exit 0
    code = cli.main(["presets"])
    out = capsys.readouterr().out
    assert code == 0 and "good" in out and "unreadable: " in out
    assert "\x1b" not in out and "\x00" not in out
    print(f"hostile files tried: {len(HOSTILE)}, refused cleanly: {len(problems)}")


def test_a_title_with_escapes_is_plain_text_in_the_listing_and_the_cli(user_dir, capsys):
    # a title the validator refuses is never printed raw; one it accepts is shown as plain text
    _put(user_dir, "ansi", HOSTILE["control_title"])
    _put(user_dir, "html", b'[meta]\ntitle = "<img src=x onerror=alert(1)> [x](javascript:alert(1))"\n')
    assert cli.main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out
    line = next(x for x in out.splitlines() if x.startswith("html"))
    assert "<img src=x onerror=alert(1)> [x](javascript:alert(1))" in line   # text, shown as text
    assert P.plain_text("a\x1b[31mb\rc\x00d\ne") == "a[31mbcd e"


def test_racing_saves_for_one_new_name_one_wins_the_others_are_told(user_dir, preset):
    base = preset("table1_base")
    results, barrier = {}, threading.Barrier(5)

    def save(i):
        barrier.wait()
        try:
            P.save_preset(base.replace(title=f"version {i}"), "samename")
            results[i] = "saved"
        except P.PresetExistsError as exc:
            results[i] = str(exc)

    threads = [threading.Thread(target=save, args=(i,)) for i in range(5)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [i for i, r in results.items() if r == "saved"]
    assert len(winners) == 1, results
    assert all("exists already" in r and "samename" in r for i, r in results.items() if i not in winners)
    assert P.load_preset("samename").title == f"version {winners[0]}"   # the winner's work, whole
    # overwriting needs to be asked for
    P.save_preset(base.replace(title="replaced"), "samename", overwrite=True)
    assert P.load_preset("samename").title == "replaced"
    print(f"saves lost silently: 0 of {len(results)}")


def test_temporary_files_of_interrupted_saves_are_removed_and_never_listed(user_dir):
    (user_dir / ".samename.abc123.tmp").write_text("[payload]\nmass = 1\n")
    (user_dir / ".other.x.tmp").write_text("partial")
    assert all(not n.startswith(".") for n, _, _ in P.list_presets())
    assert not list(user_dir.glob(".*.tmp"))


def test_saved_presets_respect_the_umask(user_dir, preset):
    old = os.umask(0o077)
    try:
        path = P.save_preset(preset("table1_base"), "private")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    old = os.umask(0o022)
    try:
        path = P.save_preset(preset("table1_base"), "shared")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_a_kill_mid_save_leaves_the_old_file_and_no_listed_temp(user_dir, preset, monkeypatch):
    P.save_preset(preset("table1_base").replace(title="old"), "keep")

    def crash(handle, text):
        handle.write(text[:10])
        raise KeyboardInterrupt  # stands for the process dying mid-write

    with monkeypatch.context() as m:
        m.setattr(P, "_write_text", crash)
        with pytest.raises(KeyboardInterrupt):
            P.save_preset(preset("table1_base").replace(title="new"), "keep", overwrite=True)
    assert P.load_preset("keep").title == "old"
    assert not list(user_dir.glob(".*.tmp"))


# ----------------------------------------------------------------------------------------------
# runaway command-line jobs
# ----------------------------------------------------------------------------------------------
def test_cli_time_budget_stops_with_status_budget(capsys):
    code = cli.main(["solve", "--time-budget", "0.002"])
    out, err = capsys.readouterr()
    assert code == 1
    assert "time budget ran out after" in out and "status: budget" in out
    assert "Traceback" not in err


def test_cli_time_budget_is_checked(capsys):
    assert cli.main(["solve", "--time-budget", "-3"]) == 2
    assert "--time-budget" in capsys.readouterr().err


def test_cli_refuses_a_paper_search_step_that_would_take_hours(capsys):
    code = cli.main(["max-payload", "--method", "paper", "--preset", "case42a_max_payload_least_effort",
                     "--set", "search.step=0.001"])
    err = capsys.readouterr().err
    assert code == 2
    assert "search.step = 0.001 kg is not allowed" in err and " h at " in err and "search.step ≥" in err


def test_cli_refuses_a_mesh_beyond_the_memory_limit(capsys):
    code = cli.main(["solve", "--set", "solver.nodes=100000", "--set", "solver.max_nodes=1000000",
                     "--set", "solver.tol=1e-8", "--set", "payload.mass=8"])
    err = capsys.readouterr().err
    assert code == 2
    assert "solver.max_nodes = 1,000,000 is not allowed" in err and "GiB" in err


def test_cli_presets_survives_every_hostile_file_as_a_subprocess(user_dir):
    for kind, data in HOSTILE.items():
        _put(user_dir, kind.replace("_", "-"), data)
    out = subprocess.run([sys.executable, "-m", "flexjoint", "presets"], capture_output=True, text=True,
                         cwd=REPO, timeout=120, env={**os.environ, "FLEXJOINT_USER_PRESETS": str(user_dir)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("unreadable: ") == len(HOSTILE) and "\x1b" not in out.stdout
