"""Preset files: list, load, save, rename, delete and restore scenarios stored as TOML.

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
leaves the old one untouched.  A save never replaces an existing preset unless asked to
(``overwrite=True``): of two saves racing for one new name, one wins and the other gets a
:class:`PresetExistsError`.  Temporary files of saves interrupted by a crash are removed the
next time the folder is read (:func:`sweep_interrupted_saves`); saved files get the mode the
user's umask allows.

Renaming and deleting are moves, never rewrites, and never lose a file: :func:`rename_user_preset`
is one ``os.replace`` in the folder; :func:`delete_user_preset` moves the file into the folder's
trash, ``<folder>/.trash/<name>.<ns>.toml`` (the suffix is the time of deletion in nanoseconds),
from where :func:`restore_user_preset` moves it back ("Undo").  A rename that replaces another
user preset (``overwrite=True``) first moves that one to the trash too, so a crash between the two
moves leaves both files.  Both run under the folder's lock; a preset that another process renamed
or deleted first gives a :class:`PresetMissingError`, and the shipped presets give a
:class:`ShippedPresetError`.  The trash is never emptied by this package.

Reading is bounded and isolated: a file is checked against :data:`READ_LIMITS` (size, nesting
depth, number of values, digits of an integer, length of a string) before and while it is
parsed, and *any* failure of the parser becomes a :class:`~flexjoint.model.errors.ScenarioError`
of the field ``file`` — no parser exception (RecursionError, ValueError, MemoryError…) ever
leaves this module.  A listing never fails because of one file: an unreadable user file is left
out of :func:`list_presets` and reported by :func:`preset_problems` as ``"unreadable: <reason>"``.
A file's kind and size are checked before a byte of it is read (:func:`_read_file`: a 3 GB file, a
FIFO or a link to ``/dev/zero`` is refused at once), and a ``.toml`` entry that is no preset (a name
this package would not write, a dangling or looping link, a folder, a FIFO, a shipped name) is
reported by :func:`ignored_presets` with the reason.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import stat
import tempfile
import time
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NamedTuple

import tomli_w

from flexjoint.model.scenario import Scenario, ScenarioError, validate_name
from flexjoint.model.toml_limits import READ_LIMITS, check_shape

__all__ = [
    "DEFAULT_PRESET",
    "MAX_PRESET_BYTES",
    "READ_LIMITS",
    "PresetExistsError",
    "PresetMissingError",
    "ShippedPresetError",
    "TrashedPreset",
    "RenamedPreset",
    "preset_problems",
    "ignored_presets",
    "IGNORED_REASONS",
    "sweep_interrupted_saves",
    "plain_text",
    "USER_PRESETS_ENV",
    "shipped_preset_dir",
    "user_preset_dir",
    "list_presets",
    "load_preset",
    "save_preset",
    "delete_user_preset",
    "rename_user_preset",
    "restore_user_preset",
    "trashed_presets",
    "trash_dir",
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


class PresetExistsError(ScenarioError):
    """A user preset of that name exists already (save with ``overwrite=True`` to replace it)."""


class PresetMissingError(ScenarioError):
    """No user preset (or trashed preset) of that name: never saved, or renamed, deleted or restored
    by another process (another session of the app) a moment before."""


class ShippedPresetError(ScenarioError):
    """The name is a shipped (read-only) preset's: it cannot be saved over, renamed or deleted."""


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


#: Why a ``.toml`` entry of the user folder is not a preset (:func:`ignored_presets`): fixed texts, so
#: that the app can show them translated (``flexjoint.app.vocabulary``).
IGNORED_REASONS = {
    "suffix": "the suffix must be .toml, in lowercase",
    "long": "the name is longer than 64 characters",
    "name": "a name holds only a-z, 0-9, _ and - (no capitals, spaces, accents or lookalike letters) "
            "and starts with a letter or digit",
    "dangling": "a symbolic link to nothing",
    "loop": "a symbolic link that loops",
    "folder": "a folder, not a file",
    "fifo": "a FIFO, not a file",
    "device": "a device, not a file",
    "special": "a socket or other special file, not a file",
    "shipped": "a shipped preset has this name (the shipped one is used): rename the file",
    "unstatable": "its kind cannot be read",
}
#: At most this many entries of the user folder are looked at by :func:`ignored_presets`.
MAX_FOLDER_ENTRIES = 10_000


def _ignored_reason(folder: Path, filename: str, shipped: set[str]) -> str | None:
    """The :data:`IGNORED_REASONS` key of a ``*.toml`` entry that is no preset, or None (a preset
    name of a regular file, readable or not: see :func:`preset_problems`)."""
    stem = filename[:-len(_SUFFIX)]
    if not filename.endswith(_SUFFIX):
        return "suffix"
    try:
        validate_name(stem)
    except ScenarioError:
        return "long" if len(stem) > 64 else "name"
    path = folder / filename
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "dangling"
    except OSError as exc:
        return "loop" if exc.errno == errno.ELOOP else "unstatable"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISFIFO(mode):
        return "fifo"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "device"
    if not stat.S_ISREG(mode):
        return "special"
    if stem in shipped:
        return "shipped"
    return None


def ignored_presets() -> list[tuple[str, str]]:
    """Entries of the user folder named ``*.toml`` (any case) that are not listed as presets, as
    ``(file name, reason)`` (reason one of :data:`IGNORED_REASONS`' texts), by file name; never raises.
    A user who saved ``MyCase.toml`` by hand learns why it is missing.  File names are plain text."""
    folder = user_preset_dir()
    shipped = set(_names_in(shipped_preset_dir()))
    out = []
    try:
        with os.scandir(folder) as entries:
            for count, entry in enumerate(entries):
                if count >= MAX_FOLDER_ENTRIES:
                    break
                name = entry.name
                if name.startswith(".") or not name.lower().endswith(_SUFFIX):
                    continue
                why = _ignored_reason(folder, name, shipped)
                if why is not None:
                    out.append((plain_text(name, 80), IGNORED_REASONS[why]))
    except OSError:
        return []
    return sorted(out)


_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def plain_text(text: Any, max_len: int = 200) -> str:
    """``text`` safe to print on a terminal or show as plain text: control characters (ANSI
    escapes, carriage returns, NUL…) removed, newlines and tabs as spaces, at most ``max_len``."""
    text = _CONTROL.sub("", str(text)).replace("\n", " ").replace("\t", " ").replace("\x1b", "")
    return text if len(text) <= max_len else text[:max_len - 1] + "…"


# the listing reads every file on every call (every page view of the app): remember what a file
# said, by its path, size and modification time
_READ_CACHE: dict[tuple, tuple[str | None, str | None]] = {}


def _read_file(path: Path) -> bytes:
    """The bytes of a preset file, its kind and size checked before any is read: a FIFO, a device
    (a link to ``/dev/zero``) or a folder is refused, and so is a file over :data:`MAX_PRESET_BYTES`
    (at most that many bytes and one more are ever read).  ``ScenarioError`` of the field ``file``."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))  # a FIFO opens at once
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(info.st_mode) else "a folder" if stat.S_ISDIR(info.st_mode)
                    else "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
                    else "a special file")
            raise ScenarioError("file", kind, "must be a regular file",
                                message=f"file is {kind}, not a regular file: a preset must be a UTF-8 "
                                        "TOML text file")
        if info.st_size > MAX_PRESET_BYTES:
            raise _too_big(info.st_size)
        chunks, left = [], MAX_PRESET_BYTES + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _too_big(size: int) -> ScenarioError:
    return ScenarioError("file", f"{size / 1024 / 1024:.2f} MiB", "a preset file must be at most 1 MiB",
                         message=f"file is {size:,} bytes: a preset file must be "
                                 f"at most 1 MiB ({MAX_PRESET_BYTES:,} bytes)")


def _read_title(path: Path) -> tuple[str | None, str | None]:
    """``(title, None)`` of a readable preset file, or ``(None, reason)``; never raises."""
    try:
        st = path.stat()
        key = (str(path), st.st_size, st.st_mtime_ns)
    except OSError as exc:
        return None, f"cannot be read ({type(exc).__name__})"
    if key in _READ_CACHE:
        return _READ_CACHE[key]
    try:
        sc = _scenario_from_bytes(_read_file(path), name=path.stem)
        out = (plain_text(sc.title) if sc.title.strip() else path.stem, None)
    except ScenarioError as exc:
        out = (None, plain_text(str(exc), 300))
    except Exception as exc:  # noqa: BLE001 - a listing never fails because of one file
        out = (None, f"cannot be read ({type(exc).__name__})")
    if len(_READ_CACHE) > 512:
        _READ_CACHE.clear()
    _READ_CACHE[key] = out
    return out


def list_presets() -> list[tuple[str, str, bool]]:
    """All readable presets as ``(name, title, shipped)``: shipped ones first, each group by name.

    A user file with a shipped name is hidden (the shipped preset wins).  A user file that cannot
    be read or is not a valid preset is left out (see :func:`preset_problems`); the listing itself
    never raises.  Titles are plain text (:func:`plain_text`).
    """
    sweep_interrupted_saves()
    shipped = _names_in(shipped_preset_dir())
    rows = []
    for n in shipped:
        title, _ = _read_title(_shipped_path(n))
        rows.append((n, title or n, True))
    for n in _names_in(user_preset_dir()):
        if n in shipped:
            continue
        title, problem = _read_title(_user_path(n))
        if problem is None:
            rows.append((n, title, False))
    return rows


def preset_problems() -> list[tuple[str, str]]:
    """User preset files that cannot be used, as ``(name, "unreadable: <reason>")``; never raises."""
    shipped = set(_names_in(shipped_preset_dir()))
    out = []
    for n in _names_in(user_preset_dir()):
        if n in shipped:
            continue
        _, problem = _read_title(_user_path(n))
        if problem is not None:
            out.append((n, f"unreadable: {problem}"))
    return out


_SWEPT: set[str] = set()


def sweep_interrupted_saves(force: bool = False) -> int:
    """Remove the temporary files of saves that a crash interrupted (``.<name>.*.tmp``).

    Done under the folder's lock, so a save in progress (which holds the lock) is never touched;
    once per folder and process unless ``force``. Returns how many files were removed.
    """
    folder = user_preset_dir()
    if (str(folder) in _SWEPT and not force) or not folder.is_dir():
        return 0
    _SWEPT.add(str(folder))
    removed = 0
    try:
        with _locked(folder):
            for tmp in folder.glob(".*.tmp"):
                with contextlib.suppress(OSError):
                    tmp.unlink()
                    removed += 1
    except OSError:
        pass  # a read-only folder: nothing to clean, nothing ever saved there
    return removed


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
                return _scenario_from_bytes(_read_file(path), name=name)
            except OSError as exc:
                raise ScenarioError("file", type(exc).__name__, "must be a readable file",
                                    message=f"preset {name!r} ({path}) cannot be read ({type(exc).__name__})") from None
            except ScenarioError as exc:
                raise ScenarioError(exc.field, exc.value, exc.allowed,
                                    message=f"preset {name!r} ({path}): {exc}") from None
    known = ", ".join(n for n, _, _ in list_presets())
    raise ScenarioError("meta.name", name, f"no preset has this name; presets: {known}")


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder/.lock`` (serialises saves and deletes)."""
    fd = os.open(folder / ".lock", os.O_RDWR | os.O_CREAT, 0o666)  # the umask applies
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _write_text(handle: IO[str], text: str) -> None:
    """Write the whole text to an open file (a seam for tests of failed saves)."""
    handle.write(text)


def _fsync_dir(folder: Path) -> None:
    """Make renames in ``folder`` durable."""
    dir_fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def _atomic_write(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` atomically; on any error the old file stays."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600: give the mode a new file would get
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            _write_text(handle, text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)  # make the rename itself durable


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _refuse_shipped(name: str, action: str, instead: str = "choose another name") -> None:
    if _shipped_path(name).exists():
        raise ShippedPresetError("meta.name", name,
                                 f"{name!r} is a shipped preset and cannot be {action}; {instead}")


_SAVE_A_COPY = "save a copy under a new name instead"


def save_preset(scenario: Scenario, name: str | None = None, *, overwrite: bool = False) -> Path:
    """Save ``scenario`` as a user preset; return the file's path.

    Parameters
    ----------
    scenario : Scenario
        What to save; its ``name`` is replaced by ``name``.
    name : str, optional
        Preset name (file stem); default ``scenario.name``.
    overwrite : bool
        Replace a user preset of that name. Without it an existing name is refused — decided under
        the folder's lock, so of two saves racing for one new name exactly one wins.

    Raises
    ------
    PresetExistsError
        A user preset of that name exists and ``overwrite`` is false (field ``meta.name``).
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
        if path.exists() and not overwrite:
            raise PresetExistsError("meta.name", name, "a user preset of this name exists",
                                    message=f"a user preset named {name!r} exists already (saved just now "
                                            "or earlier): choose another name, or confirm to overwrite it")
        _atomic_write(path, text)
    return path


def trash_dir() -> Path:
    """Folder of deleted user presets, ``<user presets>/.trash`` (on the same file system, so a
    delete and an undo are single renames)."""
    return user_preset_dir() / ".trash"


@dataclass(frozen=True)
class TrashedPreset:
    """A deleted user preset, kept in :func:`trash_dir`.

    Attributes
    ----------
    name : str
        The preset's name when it was deleted.
    path : Path
        Its file in the trash, ``<name>.<ns>.toml``.
    deleted_ns : int
        When it was deleted (``time.time_ns()``).
    """

    name: str
    path: Path
    deleted_ns: int


def _trashed(path: Path) -> TrashedPreset | None:
    """The trash entry of ``path``, or None if the file name is not one this module writes."""
    stem, _dot, ns = path.name[: -len(_SUFFIX)].rpartition(".")
    try:
        return TrashedPreset(validate_name(stem), path, int(ns))
    except (ScenarioError, ValueError):
        return None


def trashed_presets(name: str | None = None) -> list[TrashedPreset]:
    """The deleted user presets (all, or those of ``name``), newest first; never raises."""
    folder = trash_dir()
    if not folder.is_dir():
        return []
    entries = [e for e in map(_trashed, folder.glob(f"*{_SUFFIX}")) if e is not None]
    return sorted((e for e in entries if name is None or e.name == name),
                  key=lambda e: (e.deleted_ns, e.path.name), reverse=True)


def _vanished(name: str, what: str = "user preset") -> PresetMissingError:
    return PresetMissingError("meta.name", name, f"no {what} has this name",
                              message=f"there is no {what} named {name!r} (any more): it was never saved, "
                                      "or another session renamed, deleted or restored it a moment ago")


def _move_to_trash(path: Path, name: str) -> TrashedPreset:
    """Move the user preset file ``path`` into the trash (caller holds the lock)."""
    folder = trash_dir()
    folder.mkdir(exist_ok=True)
    ns = time.time_ns()
    while (folder / f"{name}.{ns}{_SUFFIX}").exists():
        ns += 1
    target = folder / f"{name}.{ns}{_SUFFIX}"
    try:
        os.replace(path, target)
    except FileNotFoundError:
        raise _vanished(name) from None
    _fsync_dir(folder)
    _fsync_dir(path.parent)
    return TrashedPreset(name, target, ns)


def _user_file(name: str, action: str) -> tuple[Path, Path]:
    """``(folder, file)`` of the user preset ``name``, checked for ``action`` (not under the lock:
    callers check again once they hold it)."""
    validate_name(name)
    _refuse_shipped(name, action, _SAVE_A_COPY)
    folder = user_preset_dir()
    path = folder / f"{name}{_SUFFIX}"
    if not path.is_file():
        raise _vanished(name)
    return folder, path


def delete_user_preset(name: str) -> TrashedPreset:
    """Delete a user preset: move its file to the trash (:func:`trash_dir`); return the entry that
    :func:`restore_user_preset` takes to undo it.

    Raises
    ------
    ShippedPresetError
        ``name`` is a shipped preset (field ``meta.name``).
    PresetMissingError
        No user preset of that name, e.g. deleted or renamed by another session just before.
    ScenarioError
        Invalid name (field ``meta.name``).
    """
    folder, path = _user_file(name, "renamed or deleted")
    with _locked(folder):
        if not path.is_file():
            raise _vanished(name)
        return _move_to_trash(path, name)


class RenamedPreset(NamedTuple):
    """What :func:`rename_user_preset` did: the new file, and the preset it replaced (in the trash)."""

    path: Path
    replaced: TrashedPreset | None


def rename_user_preset(old: str, new: str, *, overwrite: bool = False) -> RenamedPreset:
    """Rename the user preset ``old`` to ``new`` (one ``os.replace``); return the new file's path
    and, with ``overwrite``, the trash entry of the preset it replaced (None if there was none).

    The file is moved as it is: its ``meta.name`` is replaced by the file stem on loading.  With
    ``overwrite`` a user preset named ``new`` is first moved to the trash (recoverable with
    :func:`restore_user_preset`).

    Raises
    ------
    ShippedPresetError
        ``old`` or ``new`` is a shipped preset's name (field ``meta.name``).
    PresetExistsError
        A user preset named ``new`` exists and ``overwrite`` is false — decided under the lock.
    PresetMissingError
        No user preset ``old`` (any more).
    ScenarioError
        An invalid name, or ``new == old`` (field ``meta.name``).
    """
    validate_name(new)
    folder, path = _user_file(old, "renamed or deleted")
    _refuse_shipped(new, "overwritten")
    if new == old:
        raise ScenarioError("meta.name", new, "must differ from the preset's current name")
    target = folder / f"{new}{_SUFFIX}"
    taken = PresetExistsError("meta.name", new, "a user preset of this name exists",
                              message=f"a user preset named {new!r} exists already: choose another name, "
                                      "or confirm to overwrite it")
    with _locked(folder):
        replaced = _move_in(path, target, overwrite=overwrite, taken=taken, gone=_vanished(old))
    return RenamedPreset(target, replaced)


def _move_in(source: Path, target: Path, *, overwrite: bool, taken: ScenarioError,
             gone: ScenarioError) -> TrashedPreset | None:
    """Move ``source`` to the user preset file ``target`` (the caller holds the lock).  A preset at
    ``target`` is refused (``taken``) or, with ``overwrite``, moved to the trash first (its entry is
    returned); a missing ``source`` raises ``gone``."""
    if not source.is_file():
        raise gone
    replaced = None
    if target.exists():
        if not overwrite:
            raise taken
        replaced = _move_to_trash(target, target.stem)
    try:
        os.replace(source, target)
    except FileNotFoundError:
        raise gone from None
    _fsync_dir(target.parent)
    if source.parent != target.parent:
        _fsync_dir(source.parent)
    return replaced


def restore_user_preset(entry: TrashedPreset | str, *, overwrite: bool = False) -> Path:
    """Undo a delete: move a trashed preset back under its name; return the file's path.

    Parameters
    ----------
    entry : TrashedPreset or str
        The entry :func:`delete_user_preset` returned, or a preset name (its newest trashed copy).
    overwrite : bool
        If a user preset of that name was saved since, move that one to the trash instead of
        refusing.

    Raises
    ------
    PresetExistsError
        A user preset of that name exists and ``overwrite`` is false.
    PresetMissingError
        Nothing of that name in the trash (restored already, e.g. by another session).
    ScenarioError
        Invalid name, or a shipped preset's name (field ``meta.name``).
    """
    if isinstance(entry, TrashedPreset):
        name = validate_name(entry.name)
        source = trash_dir() / entry.path.name  # always inside this trash, whatever path it carries
    else:
        name = validate_name(entry)
        newest = trashed_presets(name)
        if not newest:
            raise _vanished(name, "deleted preset")
        source = newest[0].path
    _refuse_shipped(name, "restored", "a shipped preset always exists")
    if not source.is_file():  # checked again under the lock
        raise _vanished(name, "deleted preset")
    folder = user_preset_dir()
    target = folder / f"{name}{_SUFFIX}"
    taken = PresetExistsError("meta.name", name, "a user preset of this name exists",
                              message=f"a user preset named {name!r} was saved since: rename it first, "
                                      "or confirm to overwrite it (it goes to the trash)")
    with _locked(folder):
        _move_in(source, target, overwrite=overwrite, taken=taken, gone=_vanished(name, "deleted preset"))
    return target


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
        raise _too_big(len(data))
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
    _check_shape(text)
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("file", "TOML", "must be valid TOML",
                            message=f"file is not valid TOML: {plain_text(exc, 300)}") from None
    except Exception as exc:  # noqa: BLE001 - RecursionError, ValueError (int digits), MemoryError, …
        raise ScenarioError("file", "TOML", "must be a readable TOML file",
                            message=f"file cannot be read as TOML ({type(exc).__name__}): "
                                    f"{plain_text(exc, 200)}") from None
    _check_values(d)
    if name is not None:
        meta = d.setdefault("meta", {})
        if isinstance(meta, dict):
            meta["name"] = name
    return Scenario.from_toml_dict(d)


def _refuse(what: str, limit: str) -> ScenarioError:
    return ScenarioError("file", what, limit, message=f"file is not a preset: {what} ({limit})")


def _check_shape(text: str) -> None:
    """Bounds checked before parsing: nesting depth, number of values, digits of an integer."""
    check_shape(text, _refuse)


def _check_values(d: Any) -> None:
    """Bounds checked on the parsed tables: number of values, string lengths (iteratively)."""
    lim = READ_LIMITS
    stack, seen = [d], 0
    while stack:
        node = stack.pop()
        items = node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
        for v in items:
            seen += 1
            if seen > lim["values"]:
                raise _refuse(f"more than {lim['values']:,} values", f"a preset has at most {lim['values']:,}")
            if isinstance(v, (dict, list)):
                stack.append(v)
            elif isinstance(v, str) and len(v) > lim["string_length"]:
                raise _refuse(f"a text of {len(v):,} characters",
                              f"texts have at most {lim['string_length']:,} characters")
        if isinstance(node, dict):
            for k in node:
                if len(k) > lim["string_length"]:
                    raise _refuse(f"a key of {len(k):,} characters",
                                  f"keys have at most {lim['string_length']:,} characters")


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
