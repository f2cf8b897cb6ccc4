"""Preset files: shipped presets, user presets, uploads, atomic saves (flexjoint.files.presets)."""

import multiprocessing
import os
import re
import tomllib
from pathlib import Path

import pytest

from flexjoint.files import presets
from flexjoint.files.presets import (
    DEFAULT_PRESET,
    delete_user_preset,
    list_presets,
    load_preset,
    save_preset,
    scenario_from_toml_bytes,
    scenario_to_toml,
    shipped_preset_dir,
    user_preset_dir,
)
from flexjoint.model.scenario import Scenario, ScenarioError

SHIPPED = sorted(p.stem for p in shipped_preset_dir().glob("*.toml"))


@pytest.fixture(autouse=True)
def user_dir(tmp_path, monkeypatch):
    folder = tmp_path / "user-presets"
    monkeypatch.setenv("FLEXJOINT_USER_PRESETS", str(folder))
    return folder


def test_user_dir_from_environment(user_dir, monkeypatch):
    assert user_preset_dir() == user_dir
    monkeypatch.delenv("FLEXJOINT_USER_PRESETS")
    assert user_preset_dir().parts[-4:] == (".local", "share", "flexjoint", "presets")


def test_expected_presets_are_shipped():
    assert DEFAULT_PRESET == "table1_base"
    for name in ["table1_base", "case41a_least_effort", "case41b_least_vibration",
                 "case42a_max_payload_least_effort", "case42b_max_payload_least_vibration",
                 "stiffness_study", "vertical_plane_demo"]:
        assert name in SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_preset_loads_and_round_trips(name):
    s = load_preset(name)
    assert s.name == name and s.title
    text = scenario_to_toml(s)
    assert text.startswith("#") and "N*m/rad" in text  # the units header
    assert scenario_from_toml_bytes(text.encode()) == s
    raw = tomllib.loads((shipped_preset_dir() / f"{name}.toml").read_text())
    assert raw["meta"]["name"] == name
    # every key is written out in the shipped file, none left to defaults
    assert set(raw) == set(s.to_toml_dict())
    for table, keys in s.to_toml_dict().items():
        assert set(raw[table]) == set(keys), table


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_preset_documents_units(name):
    text = (shipped_preset_dir() / f"{name}.toml").read_text()
    for unit in ["m", "kg", "kg*m^2", "N*m/rad", "N*m", "rad/s", "s", "degrees"]:
        assert f" {unit}" in text


def test_shipped_values_match_the_paper():
    base = load_preset("table1_base")
    assert base == Scenario().replace(name="table1_base", title=base.title,
                                      description=base.description)
    a = load_preset("case41a_least_effort")
    b = load_preset("case41b_least_vibration")
    assert a.ramp == b.ramp == 0.05 and a.bounds == b.bounds == "speed"
    assert a.W1 == a.W2 == (0.0,) * 4 and a.R == (0.00961, 0.00961)
    assert b.W1 == (1.0,) * 4 and b.W2 == (1.0, 1.0, 100.0, 100.0)
    for name in ["case42a_max_payload_least_effort", "case42b_max_payload_least_vibration"]:
        c = load_preset(name)
        assert c.k == (5000.0, 5000.0) and c.bounds == "constant" and c.tau_s == (104.0, 104.0)
        assert (c.search_start, c.search_step, c.search_accuracy) == (0.0, 1.0, 0.01)
    st = load_preset("stiffness_study")
    assert (st.study_k_min, st.study_k_max, st.study_n, st.study_payload) == (500, 1e5, 8, 2)
    v = load_preset("vertical_plane_demo")
    assert v.g == 9.81 and v.payload == 1.0 and v.bounds == "constant"
    for name in SHIPPED:
        s = load_preset(name)
        if s.n == 2:  # the paper's motion (eq. 37)
            assert (s.start.joints_deg, s.end.joints_deg, s.tf) == ((60, -120), (120, -60), 1)
    # the arms of one and three joints (not in the paper): Table 1 links and motors, k = 5000
    one, three = load_preset("one_link_flexible"), load_preset("three_link_flexible")
    assert one.n == 1 and (one.L, one.m, one.I, one.Lc, one.J, one.k) == ((1.0,), (2.0,), (0.166,), (0.5,), (2.0,),
                                                                         (5000.0,))
    assert (one.start.joints_deg, one.end.joints_deg, one.bounds, one.tau_s) == ((0.0,), (90.0,), "constant", (104.0,))
    assert three.n == 3 and three.k == (5000.0,) * 3 and three.J == (2.0,) * 3 and three.bounds == "constant"
    assert (three.start.joints_deg, three.end.joints_deg) == ((60.0, -60.0, -60.0), (120.0, -30.0, -30.0))
    assert one.W1 == one.W2 == (0.0,) * 2 and three.W1 == three.W2 == (0.0,) * 6 and three.tf == one.tf == 1.0


def test_list_presets(user_dir):
    rows = list_presets()
    assert [r[0] for r in rows] == SHIPPED and all(r[2] for r in rows)
    save_preset(load_preset("table1_base").replace(title="Mine"), "mine")
    user_dir.joinpath("broken.toml").write_text("[arm\n")
    user_dir.joinpath("Bad Name.toml").write_text("")
    user_dir.joinpath("table1_base.toml").write_text("")  # shadowing a shipped name
    rows = list_presets()
    # an unreadable user file is left out of the listing and named by preset_problems()
    assert rows[-1:] == [("mine", "Mine", False)] and len(rows) == len(SHIPPED) + 1
    assert "broken" not in [r[0] for r in rows]
    problems = dict(presets.preset_problems())
    assert set(problems) == {"broken"} and problems["broken"].startswith("unreadable: ")
    assert [r[0] for r in rows].count("table1_base") == 1
    assert load_preset("table1_base") == load_preset(DEFAULT_PRESET)


def test_save_load_delete(user_dir):
    s = load_preset("case41b_least_vibration").with_values({"payload.mass": 3.5})
    path = save_preset(s, "my_case")
    assert path == user_dir / "my_case.toml"
    loaded = load_preset("my_case")
    assert loaded == s.replace(name="my_case")
    assert "[motion.start]" in path.read_text()
    delete_user_preset("my_case")
    assert not path.exists()
    with pytest.raises(ScenarioError) as e:
        load_preset("my_case")
    assert e.value.field == "meta.name"
    with pytest.raises(ScenarioError):
        delete_user_preset("my_case")


def test_save_uses_scenario_name_by_default(user_dir):
    path = save_preset(Scenario().replace(name="from_meta"))
    assert path.name == "from_meta.toml" and load_preset("from_meta").name == "from_meta"


def test_load_takes_name_from_file_stem(user_dir):
    user_dir.mkdir(parents=True)
    text = scenario_to_toml(Scenario().replace(name="inside"))
    user_dir.joinpath("outside.toml").write_text(text)
    assert load_preset("outside").name == "outside"


def test_invalid_user_file_error_names_preset_and_field(user_dir):
    user_dir.mkdir(parents=True)
    user_dir.joinpath("bad.toml").write_text("[arm]\nk = [-1, 1]\n")
    with pytest.raises(ScenarioError) as e:
        load_preset("bad")
    assert e.value.field == "arm.k[0]" and "preset 'bad'" in str(e.value)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_preset_cannot_be_overwritten_or_deleted(name):
    path = shipped_preset_dir() / f"{name}.toml"
    before = path.read_bytes()
    with pytest.raises(ScenarioError) as e:
        save_preset(Scenario(), name)
    assert e.value.field == "meta.name" and "shipped" in str(e.value)
    with pytest.raises(ScenarioError):
        delete_user_preset(name)
    assert path.read_bytes() == before


@pytest.mark.parametrize("name", ["../x", "a/b", "<b>", "\x00", "..", "/etc/passwd",
                                  "a\\b", "x\n", "", "x" * 65, "UPPER", "name.toml"])
def test_traversal_and_bad_names_rejected(name, user_dir):
    for call in (lambda: save_preset(Scenario(), name), lambda: load_preset(name),
                 lambda: delete_user_preset(name)):
        with pytest.raises(ScenarioError) as e:
            call()
        assert e.value.field == "meta.name"
    assert not user_dir.exists() or not any(user_dir.iterdir())


# ------------------------------------------------------------------ uploads
def test_upload_round_trip_and_defaults():
    s = scenario_from_toml_bytes(b'[meta]\ntitle = "t"\n[arm]\nk = [5000, 5000]\n')
    assert s.name == "custom" and s.title == "t" and s.k == (5000.0, 5000.0)
    assert s.m == (2.0, 2.0)  # missing keys take Table 1 defaults
    bom = "\ufeff[payload]\nmass = 4\n".encode()
    assert scenario_from_toml_bytes(bom).payload == 4.0


def test_upload_too_large_rejected():
    data = b"# padding\n" * (2 * 1024 * 1024 // 10)
    with pytest.raises(ScenarioError) as e:
        scenario_from_toml_bytes(data)
    assert e.value.field == "file" and "1 MiB" in str(e.value)


@pytest.mark.parametrize("data", [b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"[arm]\x00",
                                  b"\xff\xfe[\x00a\x00]\x00", b"title = \"\xe9\"\n"])
def test_binary_or_non_utf8_upload_rejected(data):
    with pytest.raises(ScenarioError) as e:
        scenario_from_toml_bytes(data)
    assert e.value.field == "file"
    assert "UTF-8" in str(e.value)


def test_malformed_toml_reports_line():
    with pytest.raises(ScenarioError) as e:
        scenario_from_toml_bytes(b'[meta]\ntitle = "x"\n[arm]\nk = [1,, 2]\nm = 1\n')
    assert e.value.field == "file" and "line 4" in str(e.value)


def test_upload_with_unknown_key_rejected():
    with pytest.raises(ScenarioError) as e:
        scenario_from_toml_bytes(b"[arm]\nspring = 3\n")
    assert e.value.field == "arm.spring"


def test_upload_rejects_non_bytes():
    with pytest.raises(ScenarioError):
        scenario_from_toml_bytes(12)


# ------------------------------------------------------------------ atomic saves
def _save_many(folder, payloads, barrier):
    os.environ["FLEXJOINT_USER_PRESETS"] = str(folder)
    barrier.wait()
    base = Scenario()
    for mass in payloads:
        save_preset(base.with_values({"payload.mass": mass, "meta.title": "x" * 150}), "race", overwrite=True)


def test_concurrent_saves_from_two_processes_leave_a_valid_file(user_dir):
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(2)
    first, second = [float(i) for i in range(40)], [100.0 + i for i in range(40)]
    procs = [ctx.Process(target=_save_many, args=(user_dir, p, barrier))
             for p in (first, second)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0]
    s = load_preset("race")
    assert s.payload in (first[-1], second[-1])
    leftovers = [p.name for p in user_dir.iterdir() if p.name not in ("race.toml", ".lock")]
    assert leftovers == []


def test_failed_save_leaves_old_file_intact(user_dir, monkeypatch):
    old = save_preset(Scenario().replace(payload=1.0), "keep")
    before = old.read_bytes()

    def half_then_fail(handle, text):
        handle.write(text[: len(text) // 2])
        handle.flush()
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(presets, "_write_text", half_then_fail)
    with pytest.raises(OSError, match="simulated"):
        save_preset(Scenario().replace(payload=9.0), "keep", overwrite=True)
    assert old.read_bytes() == before
    assert load_preset("keep").payload == 1.0
    assert sorted(p.name for p in user_dir.iterdir()) == [".lock", "keep.toml"]


def test_failed_first_save_leaves_nothing(user_dir, monkeypatch):
    def fail(handle, text):
        raise KeyboardInterrupt

    monkeypatch.setattr(presets, "_write_text", fail)
    with pytest.raises(KeyboardInterrupt):
        save_preset(Scenario(), "never")
    assert [p.name for p in user_dir.iterdir()] == [".lock"]
    assert "never" not in [r[0] for r in list_presets()]


def test_readme_toml_example_is_a_valid_preset():
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", readme, re.S).group(1)
    s = scenario_from_toml_bytes(block.encode())
    assert s.name == "my_case" and s.end.kind == "point"


# ------------------------------------------------------------------ rename, delete (to the trash), restore
def _mine(name="mine", payload=3.5):
    return save_preset(Scenario().replace(payload=payload, title=f"Mine at {payload} kg"), name)


def test_rename_moves_the_file_as_it_is(user_dir):
    old = _mine()
    before = old.read_bytes()
    path, replaced = presets.rename_user_preset("mine", "renamed")
    assert replaced is None and path == user_dir / "renamed.toml" and not old.exists()
    assert path.read_bytes() == before  # one os.replace: the same bytes
    assert load_preset("renamed") == load_preset("renamed").replace(name="renamed")
    assert load_preset("renamed").payload == 3.5
    assert [r[0] for r in list_presets() if not r[2]] == ["renamed"]


@pytest.mark.parametrize("new", ["../x", "Upper", "", "x" * 65, "a b", "a.toml", "<b>"])
def test_rename_refuses_a_bad_new_name_naming_the_field_and_the_rule(user_dir, new):
    _mine()
    with pytest.raises(ScenarioError) as e:
        presets.rename_user_preset("mine", new)
    assert e.value.field == "meta.name" and "1 to 64 characters from a-z, 0-9" in str(e.value)
    assert sorted(p.name for p in user_dir.iterdir()) == [".lock", "mine.toml"]


def test_rename_to_its_own_name_is_refused(user_dir):
    _mine()
    with pytest.raises(ScenarioError, match="must differ"):
        presets.rename_user_preset("mine", "mine")


def test_rename_onto_an_existing_preset_asks_and_keeps_the_replaced_one_in_the_trash(user_dir):
    _mine("mine", 3.5)
    _mine("other", 7.0)
    with pytest.raises(presets.PresetExistsError) as e:
        presets.rename_user_preset("mine", "other")
    assert e.value.field == "meta.name" and "exists already" in str(e.value)
    assert load_preset("other").payload == 7.0 and load_preset("mine").payload == 3.5
    _path, replaced = presets.rename_user_preset("mine", "other", overwrite=True)
    assert load_preset("other").payload == 3.5
    assert presets.trashed_presets() == [replaced] and replaced.name == "other"
    with pytest.raises(presets.PresetExistsError):
        presets.restore_user_preset(replaced)
    presets.rename_user_preset("other", "mine")
    presets.restore_user_preset(replaced)
    assert load_preset("other").payload == 7.0 and load_preset("mine").payload == 3.5


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_presets_cannot_be_renamed_deleted_or_taken_by_a_rename(user_dir, name):
    path = shipped_preset_dir() / f"{name}.toml"
    before = path.read_bytes()
    for call in (lambda: presets.rename_user_preset(name, "my_copy"), lambda: delete_user_preset(name)):
        with pytest.raises(presets.ShippedPresetError) as e:
            call()
        assert e.value.field == "meta.name"
        assert "shipped preset" in str(e.value) and "save a copy" in str(e.value)
    _mine()
    with pytest.raises(presets.ShippedPresetError, match="shipped preset"):
        presets.rename_user_preset("mine", name, overwrite=True)
    assert path.read_bytes() == before and (user_dir / "mine.toml").is_file()


def test_delete_moves_the_file_to_the_trash_and_restore_undoes_it(user_dir):
    path = _mine()
    before = path.read_bytes()
    entry = delete_user_preset("mine")
    assert not path.exists() and entry.name == "mine"
    assert entry.path.parent == presets.trash_dir() == user_dir / ".trash"
    assert entry.path.read_bytes() == before
    assert "mine" not in [r[0] for r in list_presets()] and presets.preset_problems() == []
    assert presets.trashed_presets() == [entry] == presets.trashed_presets("mine")
    assert presets.restore_user_preset(entry) == path
    assert path.read_bytes() == before and presets.trashed_presets() == []
    # undo twice (a second tab, a second click): the entry is gone, said plainly
    with pytest.raises(presets.PresetMissingError) as e:
        presets.restore_user_preset(entry)
    assert e.value.field == "meta.name" and "another session" in str(e.value)


def test_restore_by_name_takes_the_newest_copy_and_asks_before_replacing(user_dir):
    _mine("mine", 1.0)
    first = delete_user_preset("mine")
    _mine("mine", 2.0)
    second = delete_user_preset("mine")
    assert presets.trashed_presets("mine") == [second, first]
    _mine("mine", 3.0)  # saved again since
    with pytest.raises(presets.PresetExistsError, match="saved since"):
        presets.restore_user_preset("mine")
    assert load_preset("mine").payload == 3.0
    presets.restore_user_preset("mine", overwrite=True)
    assert load_preset("mine").payload == 2.0
    # the one it replaced is in the trash, beside the first
    assert sorted(load_preset_from(e.path) for e in presets.trashed_presets("mine")) == [1.0, 3.0]
    with pytest.raises(presets.PresetMissingError):
        presets.restore_user_preset("never_deleted")


def load_preset_from(path):
    return scenario_from_toml_bytes(path.read_bytes()).payload


def test_rename_or_delete_of_a_preset_another_session_removed_says_so(user_dir):
    _mine()
    entry = delete_user_preset("mine")  # "another session"
    for call in (lambda: presets.rename_user_preset("mine", "x"), lambda: delete_user_preset("mine")):
        with pytest.raises(presets.PresetMissingError) as e:
            call()
        assert e.value.field == "meta.name" and "no user preset named 'mine'" in str(e.value)
    assert presets.trashed_presets() == [entry]


def test_the_file_vanishing_between_the_check_and_the_move_is_a_clear_error(user_dir, monkeypatch):
    real = os.replace

    def vanished(src, dst):
        os.unlink(src)  # another process that does not take the lock
        return real(src, dst)

    for call in (lambda: presets.rename_user_preset("mine", "x"), lambda: delete_user_preset("mine")):
        _mine()
        monkeypatch.setattr(presets.os, "replace", vanished)
        with pytest.raises(presets.PresetMissingError):
            call()
        monkeypatch.setattr(presets.os, "replace", real)
        assert [r[0] for r in list_presets() if not r[2]] == []


def test_a_crash_between_the_two_moves_of_an_overwriting_rename_loses_nothing(user_dir, monkeypatch):
    _mine("mine", 3.5)
    _mine("other", 7.0)
    real, calls = os.replace, []

    def die_second(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt  # the server killed between the moves
        return real(src, dst)

    monkeypatch.setattr(presets.os, "replace", die_second)
    with pytest.raises(KeyboardInterrupt):
        presets.rename_user_preset("mine", "other", overwrite=True)
    monkeypatch.setattr(presets.os, "replace", real)
    assert load_preset("mine").payload == 3.5
    (kept,) = presets.trashed_presets("other")
    assert load_preset_from(kept.path) == 7.0


def test_a_failed_delete_leaves_the_preset_in_place(user_dir, monkeypatch):
    path = _mine()
    before = path.read_bytes()

    def fail(src, dst):
        raise OSError("read-only file system (simulated)")

    monkeypatch.setattr(presets.os, "replace", fail)
    with pytest.raises(OSError, match="simulated"):
        delete_user_preset("mine")
    assert path.read_bytes() == before and presets.trashed_presets() == []


def _race(folder, action, count, barrier, results):
    os.environ["FLEXJOINT_USER_PRESETS"] = str(folder)
    barrier.wait()
    for i in range(count):
        try:
            if action == "delete":
                delete_user_preset(f"race{i}")
            else:
                presets.rename_user_preset(f"race{i}", f"moved{i}")
            results.put((action, i, "ok"))
        except presets.PresetMissingError:
            results.put((action, i, "missing"))


def test_two_processes_deleting_and_renaming_the_same_presets_never_crash_or_lose_a_file(user_dir):
    count = 30
    for i in range(count):
        _mine(f"race{i}", float(i))
    ctx = multiprocessing.get_context("fork")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_race, args=(user_dir, a, count, barrier, results)) for a in ("delete", "rename")]
    for p in procs:
        p.start()
    outcomes = [results.get(timeout=60) for _ in range(2 * count)]
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0]
    for i in range(count):
        got = {a: r for a, j, r in outcomes if j == i}
        renamed = got["rename"] == "ok"
        # exactly one of the two acted; the other was told that the preset was gone
        assert sorted(got.values()) == ["missing", "ok"], (i, got)
        assert (user_dir / f"moved{i}.toml").is_file() == renamed
        assert bool(presets.trashed_presets(f"race{i}")) == (not renamed)
        assert not (user_dir / f"race{i}.toml").exists()
        survivor = user_dir / f"moved{i}.toml" if renamed else presets.trashed_presets(f"race{i}")[0].path
        assert load_preset_from(survivor) == float(i)


# --- the presets folder of a careless or hostile user (issue 29, point 6) ---------------------------
def test_a_huge_file_is_refused_by_its_size_before_it_is_read(user_dir):
    """A 300 MB (sparse) preset: listing it and loading it read no more than the 1 MiB limit. In a fresh
    process, whose peak memory is measured: reading the file whole (as before) raised it by 300 MB."""
    import subprocess
    import sys
    user_dir.mkdir()
    code = """if True:
        import resource, sys
        from flexjoint.files.presets import list_presets, load_preset, preset_problems
        from flexjoint.model.scenario import ScenarioError
        list_presets()  # imports and the shipped presets, before the peak is taken
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        with open(sys.argv[1], "wb") as f:
            f.truncate(300 * 1024 * 1024)
        list_presets()
        print(dict(preset_problems()))
        try:
            load_preset("big")
        except ScenarioError as exc:
            print(exc)
        print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) // 1024)
    """
    r = subprocess.run([sys.executable, "-c", code, str(user_dir / "big.toml")], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "FLEXJOINT_USER_PRESETS": str(user_dir)})
    assert r.returncode == 0, r.stderr[-2000:]
    problems, error, grown_mib = r.stdout.strip().splitlines()
    assert "unreadable: file is 314,572,800 bytes: a preset file must be at most 1 MiB" in problems
    assert "314,572,800 bytes" in error and "at most 1 MiB" in error
    assert int(grown_mib) < 50, f"peak memory grew by {grown_mib} MiB"


def test_a_fifo_or_a_device_is_never_read(user_dir):
    """``_read_file`` refuses what is no regular file at once (a FIFO would block, /dev/zero never ends)."""
    user_dir.mkdir()
    os.mkfifo(user_dir / "fifo.toml")
    (user_dir / "zero.toml").symlink_to("/dev/zero")
    for name, kind in (("fifo", "a FIFO"), ("zero", "a device")):
        with pytest.raises(ScenarioError, match=f"file is {kind}, not a regular file"):
            presets._read_file(user_dir / f"{name}.toml")
        with pytest.raises(ScenarioError):
            load_preset(name)


def test_every_ignored_file_of_the_folder_is_listed_with_why(user_dir, capsys):
    """``MyCase.toml`` saved by hand, and the other entries the listing skips, each get a reason — in
    ``ignored_presets()`` and in ``presets`` as "ignored: <why>" (they were skipped without a word)."""
    from flexjoint.cli import main
    user_dir.mkdir()
    text = (shipped_preset_dir() / "table1_base.toml").read_text()
    made = {"MyCase.toml": "name", "my case.toml": "name", "café.toml": "name", "lоokalike.toml": "name",
            "a" * 65 + ".toml": "long", "shout.TOML": "suffix", "table1_base.toml": "shipped"}
    for filename in made:
        (user_dir / filename).write_text(text)
    (user_dir / "dangling.toml").symlink_to(user_dir / "nowhere")
    (user_dir / "loop.toml").symlink_to(user_dir / "loop.toml")
    (user_dir / "dir.toml").mkdir()
    os.mkfifo(user_dir / "fifo.toml")
    (user_dir / "zero.toml").symlink_to("/dev/zero")
    made.update({"dangling.toml": "dangling", "loop.toml": "loop", "dir.toml": "folder", "fifo.toml": "fifo",
                 "zero.toml": "device"})
    (user_dir / "good.toml").write_text(text)
    (user_dir / "notes.txt").write_text("not a preset")
    ignored = dict(presets.ignored_presets())
    assert ignored == {f: presets.IGNORED_REASONS[why] for f, why in made.items()}
    assert [n for n, _t, shipped in list_presets() if not shipped] == ["good"]
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for filename, why in made.items():
        assert re.search(rf"^{re.escape(filename)} +user +ignored: {re.escape(presets.IGNORED_REASONS[why])}$",
                         out, re.M), (filename, out)
