"""Preset files: list, load, save and delete scenarios stored as TOML.

Shipped presets live in the repository folder ``presets/`` and are read-only: no function
here writes or deletes them, and a user preset may not take a shipped name.  User presets
live in the folder named by the environment variable ``FLEXJOINT_USER_PRESETS``
(default ``~/.local/share/flexjoint/presets``), read at every call.

A preset's name is its file stem (``[a-z0-9_-]``, 1..64 characters, see
:func:`flexjoint.model.scenario.validate_name`); the ``meta.name`` inside the file is replaced
by it on loading.  Files are parsed with :mod:`tomllib` only and written with
``tomli_w`` behind a comment header that documents the units.  Saving is atomic: the text
goes to a temporary file in the same folder, is flushed and fsynced, then
``os.replace``-d over the old file, all under an ``fcntl.flock`` lock on
``<folder>/.lock``, so two concurrent saves leave one complete file and a failed save
leaves the old one untouched.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import tomli_w

from flexjoint.model.scenario import Scenario, ScenarioError, validate_name

__all__ = [
    "DEFAULT_PRESET",
    "MAX_PRESET_BYTES",
    "USER_PRESETS_ENV",
    "shipped_preset_dir",
    "user_preset_dir",
    "list_presets",
    "load_preset",
    "save_preset",
    "delete_user_preset",
    "scenario_from_toml_bytes",
    "scenario_to_toml",
]

DEFAULT_PRESET = "table1_base"
MAX_PRESET_BYTES = 1024 * 1024  # 1 MiB, the same as the app's upload limit
USER_PRESETS_ENV = "FLEXJOINT_USER_PRESETS"
_SHIPPED_DIR = Path(__file__).resolve().parents[2] / "presets"
_SUFFIX = ".toml"

TOML_HEADER = """\
# Flexjoint scenario: two-link flexible-joint arm, point-to-point motion.
# M. Salehi, A. Nikoobin, "Optimal trajectory planning of flexible joint manipulator:
# maximum load carrying capacity - minimum vibration" (Table 1, eqs. 9, 24, 36, 37).
# Lists hold one value per joint (joint 1, joint 2) unless said otherwise.
# [meta]         name = file stem ([a-z0-9_-]), title, description
# [arm]          L link length m, m link mass kg, I link inertia about its centre of
#                mass kg*m^2, Lc centre-of-mass distance from the joint m (<= L),
#                J motor inertia kg*m^2, k joint stiffness N*m/rad
# [payload]      mass: tip point mass, kg
# [environment]  g: gravity along -y, m/s^2 (0 = horizontal plane)
# [bounds]       kind "constant" (+-tau_s) or "speed" (eq. 36 on motor speeds x2, x4);
#                tau_s stall torque N*m, omega_s no-load speed rad/s
# [weights]      W1 on (x1, x3, x5, x7), W2 on (x2, x4, x6, x8), R = (r1, r2) on the
#                torques (eq. 9); Wp, Wv weights of the end position/velocity error
# [motion]       tf final time s; ramp s of the modified law (eq. 24), 0 = off, < tf/2
# [motion.start] / [motion.end]: kind "joints" with joints_deg = (theta1, theta3) in
#                degrees (theta3 relative to link 1), or kind "point" with point = (x, y)
#                in m and elbow "down" (theta3 <= 0) or "up"; at rest (eq. 37)
# [solver]       tol collocation tolerance (paper 1e-3), bc_tol boundary tolerance,
#                max_nodes mesh cap, nodes initial mesh nodes
# [search]       payload search (Fig. 3): start kg, step kg, accuracy e kg
# [study]        stiffness study: k_min, k_max N*m/rad, n values, payload kg

"""


def shipped_preset_dir() -> Path:
    """Folder of the read-only presets shipped with the repository."""
    return _SHIPPED_DIR


def user_preset_dir() -> Path:
    """Folder of user presets: ``$FLEXJOINT_USER_PRESETS`` or the XDG default."""
    env = os.environ.get(USER_PRESETS_ENV)
    if env:
        return Path(env).expanduser()
    return Path.home() / ".local" / "share" / "flexjoint" / "presets"


def _shipped_path(name: str) -> Path:
    return shipped_preset_dir() / f"{name}{_SUFFIX}"


def _user_path(name: str) -> Path:
    return user_preset_dir() / f"{name}{_SUFFIX}"


def _names_in(folder: Path) -> list[str]:
    if not folder.is_dir():
        return []
    names = []
    for path in folder.glob(f"*{_SUFFIX}"):
        try:
            validate_name(path.stem)
        except ScenarioError:
            continue  # not a preset this package could have written
        if path.is_file():
            names.append(path.stem)
    return sorted(names)


def _title_of(path: Path) -> str:
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8")).get("meta", {})
        title = meta.get("title") if isinstance(meta, dict) else None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return f"{path.stem} (unreadable file)"
    return title if isinstance(title, str) and title.strip() else path.stem


def list_presets() -> list[tuple[str, str, bool]]:
    """All presets as ``(name, title, shipped)``: shipped ones first, each group by name.

    A user file with a shipped name is hidden (the shipped preset wins).  A user file
    that cannot be parsed is listed with "(unreadable file)" in its title;
    :func:`load_preset` then explains what is wrong with it.
    """
    shipped = _names_in(shipped_preset_dir())
    rows = [(n, _title_of(_shipped_path(n)), True) for n in shipped]
    rows += [(n, _title_of(_user_path(n)), False)
             for n in _names_in(user_preset_dir()) if n not in shipped]
    return rows


def load_preset(name: str) -> Scenario:
    """Load a shipped or user preset by name (shipped first).

    Raises
    ------
    ScenarioError
        Invalid name (field ``meta.name``), no such preset, or an invalid file.
    """
    validate_name(name)
    for path in (_shipped_path(name), _user_path(name)):
        if path.is_file():
            try:
                return _scenario_from_bytes(path.read_bytes(), name=name)
            except ScenarioError as exc:
                raise ScenarioError(exc.field, exc.value, exc.allowed,
                                    message=f"preset {name!r} ({path}): {exc}") from None
    known = ", ".join(n for n, _, _ in list_presets())
    raise ScenarioError("meta.name", name, f"no preset has this name; presets: {known}")


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder/.lock`` (serialises saves and deletes)."""
    fd = os.open(folder / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _write_text(handle: IO[str], text: str) -> None:
    """Write the whole text to an open file (a seam for tests of failed saves)."""
    handle.write(text)


def _atomic_write(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` atomically; on any error the old file stays."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            _write_text(handle, text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)  # make the rename itself durable
    finally:
        os.close(dir_fd)


def _refuse_shipped(name: str, action: str) -> None:
    if _shipped_path(name).exists():
        raise ScenarioError("meta.name", name,
                            f"{name!r} is a shipped preset and cannot be {action}; "
                            f"choose another name")


def save_preset(scenario: Scenario, name: str | None = None) -> Path:
    """Save ``scenario`` as a user preset; return the file's path.

    Parameters
    ----------
    scenario : Scenario
        What to save; its ``name`` is replaced by ``name``.
    name : str, optional
        Preset name (file stem); default ``scenario.name``.

    Raises
    ------
    ScenarioError
        Invalid name, or the name of a shipped preset (field ``meta.name``).
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", scenario, "must be a Scenario")
    name = validate_name(scenario.name if name is None else name)
    _refuse_shipped(name, "overwritten")
    scenario = scenario.replace(name=name)
    text = scenario_to_toml(scenario)
    folder = user_preset_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}{_SUFFIX}"
    with _locked(folder):
        _atomic_write(path, text)
    return path


def delete_user_preset(name: str) -> None:
    """Delete a user preset.

    Raises
    ------
    ScenarioError
        Invalid name, a shipped preset, or no user preset of that name.
    """
    validate_name(name)
    _refuse_shipped(name, "deleted")
    folder = user_preset_dir()
    path = folder / f"{name}{_SUFFIX}"
    if not path.is_file():
        raise ScenarioError("meta.name", name, "no user preset has this name")
    with _locked(folder):
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def scenario_from_toml_bytes(data: bytes | bytearray | memoryview | str) -> Scenario:
    """Parse an uploaded preset file.

    Missing keys take the defaults of :class:`~flexjoint.model.scenario.Scenario` (Table 1);
    a missing ``meta.name`` is ``"custom"``.

    Raises
    ------
    ScenarioError
        More than 1 MiB, binary or not UTF-8 (field ``file``), malformed TOML (the
        message gives the line), or any invalid value (its dotted key).
    """
    return _scenario_from_bytes(data)


def _scenario_from_bytes(data: Any, name: str | None = None) -> Scenario:
    if isinstance(data, str):
        data = data.encode("utf-8", errors="surrogatepass")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ScenarioError("file", type(data).__name__, "must be the bytes of a TOML file")
    data = bytes(data)
    if len(data) > MAX_PRESET_BYTES:
        raise ScenarioError("file", f"{len(data) / 1024 / 1024:.2f} MiB",
                            "a preset file must be at most 1 MiB",
                            message=f"file is {len(data):,} bytes: a preset file must be "
                                    f"at most 1 MiB ({MAX_PRESET_BYTES:,} bytes)")
    if b"\x00" in data:
        raise ScenarioError("file", "binary data", "must be a UTF-8 TOML text file",
                            message="file is binary (it contains NUL bytes): a preset "
                                    "must be a UTF-8 TOML text file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError("file", f"byte {exc.start}", "must be UTF-8 text",
                            message=f"file is not UTF-8 text (bad byte at offset "
                                    f"{exc.start}): a preset must be a UTF-8 TOML "
                                    f"text file") from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("file", "TOML", "must be valid TOML",
                            message=f"file is not valid TOML: {exc}") from None
    if name is not None:
        meta = d.setdefault("meta", {})
        if isinstance(meta, dict):
            meta["name"] = name
    return Scenario.from_toml_dict(d)


# tomli_w puts every array item on its own line; arrays of plain numbers read better
# on one line ("k = [5000.0, 5000.0]").  Items here can only be numbers.
_NUMBER_ARRAY = re.compile(r"\[\n((?: +[-+0-9.eE]+,\n)+)\]")


def scenario_to_toml(scenario: Scenario) -> str:
    """TOML text of ``scenario``: the units header, then every key of the layout."""
    text = tomli_w.dumps(scenario.to_toml_dict())
    text = _NUMBER_ARRAY.sub(
        lambda m: "[" + ", ".join(v.strip().rstrip(",") for v in m.group(1).splitlines()) + "]",
        text)
    return TOML_HEADER + text
