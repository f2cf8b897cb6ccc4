"""Command line: ``python -m flexjoint SUBCOMMAND …`` (headless use of the package).

Subcommands
-----------
``presets [list | rename OLD NEW [--overwrite] | delete NAME | restore NAME [--overwrite] | trash]``
    List the presets: name, shipped or user, title (``list``, the default).  Rename or delete one of
    the user's presets (:mod:`flexjoint.files.presets`; the shipped ones are read-only): a deleted
    preset goes to the trash of the user presets folder, ``restore`` brings its newest copy back,
    ``trash`` lists what is there.
``solve --preset NAME [--set KEY=VALUE …] [--csv out.csv] [--modified-law | --no-modified-law] [--no-explain]``
    One solve (:func:`flexjoint.solvers.solve.solve`); prints a summary and writes every time series
    (:meth:`flexjoint.solvers.solve.Solution.table`, SI units, angles in rad) to the CSV file.  When it
    does not converge it also says whether the payload is more than the arm can carry
    (:func:`flexjoint.studies.explain.explain_failure`).
``max-payload --preset NAME [--method paper|robust|direct] [--csv history.csv]``
    The maximum payload (:func:`flexjoint.studies.payload.max_payload`, paper §2-5 / Fig. 3) beside the
    paper's 11.3 / 11.1 kg; the CSV holds the search history, one step a row.
``stiffness --preset NAME [--k K …] [--csv out.csv]``
    The stiffness study (:func:`flexjoint.studies.stiffness.stiffness_study`); the CSV holds one row per
    stiffness.
``sweep --preset NAME --key K --values V [--key2 K2 --values2 V2] [--metric M] [--log] [--scheduler ADDRESS]``
    A sweep of one or two keys (:func:`flexjoint.studies.sweep.sweep`); values ``0.8,1.0,1.2`` or
    ``START:STOP:N``; the CSV holds one row per point.
``map --preset NAME --grid N [--elbow down|up] [--scheduler ADDRESS]``
    The workspace load-capacity map (:func:`flexjoint.studies.workspace.workspace_map`).
``compare --preset NAME [--preset NAME2 …] [--vary "KEY=VALUE …" …] [--label L …] [--csv out.csv]``
    Solve several cases and print their figures side by side (:mod:`flexjoint.studies.compare`): each
    ``--preset`` is a case, and each ``--vary`` a case of the first preset with those values changed;
    ``--label`` names the cases in order (default: weighting, payload, stiffness, final time).  The
    CSV holds one row per case.
``animate --preset NAME [--gif out.gif] [--html out.html] [--exaggeration F] [--speed S] [--both]``
    The arm, moving (:mod:`flexjoint.files.animation`): a looping GIF for slides, and/or the
    interactive animation as one self-contained HTML file (needs the app extra).

Every subcommand that takes a preset also takes ``--set KEY=VALUE`` (dotted preset keys, parsed by
:func:`flexjoint.model.scenario.parse_set_options`, never evaluated), ``--check`` (validate the inputs
and the output path, print the scenario, do not compute) and ``--time-budget S`` (wall-clock seconds
for the whole computation, default :data:`DEFAULT_TIME_BUDGET` = 600 s; when it runs out the command
prints "time budget ran out after … s", the best result so far, and exits 1).

Exit status: 0 done; 1 the computation did not converge / the motion is infeasible (the plain
reason is printed); 2 bad input — one line on stderr naming the flag or preset key and what is
allowed; 130 interrupted.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: Seconds a command may compute unless --time-budget says otherwise (10 minutes).
DEFAULT_TIME_BUDGET = 600.0
_K_MAX = 1e9  # N·m/rad, the scenario's stiffness limit


class UsageError(Exception):
    """Bad command-line input; the message is the one line printed to stderr."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as a :class:`UsageError` (one line) instead of exiting."""

    def error(self, message):  # argparse's hook for bad arguments
        raise UsageError(f"{message} (see: {self.prog} --help)")


_COMMANDS = ("presets", "solve", "certify", "compare", "max-payload", "stiffness", "sweep", "map", "animate")


def build_parser() -> argparse.ArgumentParser:
    from flexjoint.files.presets import DEFAULT_PRESET

    parser = _Parser(prog="python -m flexjoint",
                     description="Optimal trajectories of planar arms of 1 to 4 flexible joints, after Salehi & "
                                 "Nikoobin (their two-link arm by default).")
    sub = parser.add_subparsers(dest="command", metavar="{" + ",".join(_COMMANDS) + "}", parser_class=_Parser)
    sub.required = True

    _presets_parser(sub)

    def scenario_options(p, preset=True):
        if preset:
            p.add_argument("--preset", default=DEFAULT_PRESET, metavar="NAME",
                           help=f"preset name (default {DEFAULT_PRESET}); see `python -m flexjoint presets`")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="change one preset value, e.g. --set payload.mass=3 --set arm.k=5000,5000"
                        + (" (in every case)" if not preset else ""))
        p.add_argument("--csv", metavar="PATH", help="write the results to this CSV file")
        p.add_argument("--check", action="store_true",
                       help="only validate the inputs and the CSV path, print the scenario, do not compute")
        p.add_argument("--time-budget", type=float, default=DEFAULT_TIME_BUDGET, metavar="S",
                       help=f"seconds for the whole computation (default {DEFAULT_TIME_BUDGET:g}); when they run "
                            "out, the best result so far is printed")

    p = sub.add_parser("solve", help="one solve: summary and every time series as CSV")
    scenario_options(p)
    p.add_argument("--modified-law", action=argparse.BooleanOptionalAction, default=None,
                   help="use the modified control law of eq. 24 (default: on when motion.ramp > 0)")
    p.add_argument("--explain", action=argparse.BooleanOptionalAction, default=True,
                   help="when the solve does not converge, find the maximum payload of the motion and say "
                        "whether the payload is too heavy (default: on; --no-explain skips it)")

    p = sub.add_parser("certify", help="solve, then check Pontryagin's necessary conditions on the solution "
                                       "(exit 0 when every condition holds, 1 otherwise)")
    scenario_options(p)
    p.add_argument("--direct", action="store_true",
                   help="also compare the costates with the direct method's estimates (its Hermite–Simpson "
                        "multipliers) at 50, 100, 200 and 400 intervals, on the problem without the eq. 24 "
                        "ramps (needs the direct extra)")

    p = sub.add_parser("compare", help="solve several cases and print their figures side by side")
    scenario_options(p, preset=False)
    p.add_argument("--preset", action="append", metavar="NAME", dest="presets", default=[],
                   help=f"a case: this preset (repeat for more; default {DEFAULT_PRESET})")
    p.add_argument("--vary", action="append", default=[], metavar='"KEY=VALUE …"',
                   help='a case: the first preset with these values changed, e.g. --vary "payload.mass=5 '
                        'arm.k=1000,1000" (repeat for more)')
    p.add_argument("--label", action="append", default=[], metavar="LABEL",
                   help="the cases' labels, in order (default: weighting, payload, stiffness, final time)")

    p = sub.add_parser("max-payload", help="maximum payload (paper Fig. 3, robust mode or direct method)")
    scenario_options(p)
    p.add_argument("--method", choices=("paper", "robust", "direct"), default="robust",
                   help="paper: the paper's search; robust: the feasibility limit (default); "
                        "direct: direct transcription with CasADi/IPOPT")

    p = sub.add_parser("stiffness", help="maximum payload and vibration against joint stiffness")
    scenario_options(p)
    p.add_argument("--k", nargs="+", type=float, metavar="K",
                   help="stiffness values, N·m/rad (default: the preset's study.k_min … k_max, study.n values)")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="worker processes (default 2)")
    _sweep_parsers(sub, scenario_options)

    p = sub.add_parser("animate", help="the arm, moving: an animated GIF (for slides) and/or an HTML page")
    scenario_options(p)
    p.add_argument("--gif", metavar="PATH", help="write the animation as a looping GIF")
    p.add_argument("--html", metavar="PATH", help="write the interactive animation (play, loop, scrub) as one "
                                                   "self-contained HTML file")
    p.add_argument("--exaggeration", type=float, default=1.0, metavar="F",
                   help="draw the joint deflections F times larger (1 to 100; default 1)")
    p.add_argument("--speed", type=float, default=1.0, metavar="S", help="GIF speed × real time (0.25 to 2)")
    p.add_argument("--frames", type=int, default=51, metavar="N", help="frames (2 to 400; default 51)")
    p.add_argument("--both", action="store_true",
                   help="draw least effort and least vibration together (the second as a ghost)")
    return parser


# ----------------------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:  # --help / --version
            return int(exc.code or 0) if isinstance(exc.code, (int, type(None))) else EXIT_USAGE
        return _COMMAND_FUNCTIONS[args.command](args)
    except UsageError as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED
    except Exception as exc:  # never a traceback for the user
        if os.environ.get("FLEXJOINT_DEBUG"):
            raise
        _err(f"internal error: {type(exc).__name__}: {_one_line(str(exc))} "
             "(set FLEXJOINT_DEBUG=1 for the traceback)")
        return EXIT_FAILED


def _err(text):
    print(f"flexjoint: {_one_line(text)}", file=sys.stderr)


def _one_line(text):
    return " ".join(str(text).split())


# ----------------------------------------------------------------------------------------------
# inputs
# ----------------------------------------------------------------------------------------------
def _budget(args) -> float:
    budget = args.time_budget
    if not (math.isfinite(budget) and 0 < budget <= 7 * 86400):
        raise UsageError(f"--time-budget {budget:g} is not allowed: must be a number of seconds > 0 and ≤ 604800 "
                         "(a week)")
    return float(budget)


def _budget_line(status, t0) -> str | None:
    from flexjoint.status import Status
    if status is Status.BUDGET:
        return f"time budget ran out after {time.perf_counter() - t0:.1f} s (--time-budget)"
    return None


def _scenario(args):
    """The preset with the --set values applied; a UsageError names the flag and the key."""
    from flexjoint.files.presets import load_preset
    from flexjoint.model.scenario import ScenarioError, parse_set_options

    try:
        sc = load_preset(args.preset)
    except ScenarioError as exc:
        raise UsageError(f"--preset {args.preset!r}: {exc}") from None
    try:
        values = parse_set_options(args.set)
        if values:
            before, sc = sc, sc.with_values(values)
            _note_resized(before, sc, values)
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    return sc


def _note_resized(before, sc, values) -> None:
    """Say which per-joint lists a new arm.n resized (those not given beside it)."""
    if sc.n == before.n:
        return
    how = (f"extended to {sc.n} entries by repeating joint {before.n}'s values" if sc.n > before.n else
           f"cut to {sc.n} entr{'y' if sc.n == 1 else 'ies'}")
    print(f"note: arm.n = {sc.n}: the per-joint lists not given with --set (and the start and end joint "
          f"angles) were {how}; W1 and W2 half by half")


def _csv_path(args) -> Path | None:
    """Check before computing that the CSV file can be written (so no result is lost at the end)."""
    return _out_path(args.csv, "--csv")


def _out_path(text: str | None, flag: str) -> Path | None:
    """Check before computing that the file named by ``flag`` can be written."""
    if text is None:
        return None
    allowed = "must be a file path in an existing folder that you may write to"
    if not text or "\0" in text:
        raise UsageError(f"{flag} {text!r} is not allowed: {allowed}")
    path = Path(text).expanduser()
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UsageError(f"{flag} {text!r} is a folder: {allowed}")
    if not folder.is_dir():
        raise UsageError(f"{flag} {text!r}: the folder {str(folder)!r} does not exist; the path {allowed}")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UsageError(f"{flag} {text!r} cannot be written: the path {allowed}")
    return path


def _write_csv(path: Path | None, data: bytes, flag: str = "--csv") -> str:
    if path is None:
        return ""
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise UsageError(f"{flag} {str(path)!r} cannot be written ({exc.strerror or exc}): the path must be "
                         "a file path in an existing folder that you may write to") from None
    return f"{flag.lstrip('-')}: {path}"


def _announce(args, sc) -> tuple[float, float]:
    """Print the scenario; return the time budget and the start time of the computation."""
    budget = _budget(args)  # a refused budget is said before anything is printed
    for line in _scenario_lines(sc):
        print(line)
    return budget, time.perf_counter()


def _scenario_lines(sc) -> list[str]:
    from flexjoint.files.presets import plain_text
    ramp = f"{sc.ramp:g} s" if sc.ramp > 0 else "off"
    return [
        f"preset: {sc.name} — {plain_text(sc.title)}",
        f"arm: {sc.n} joint{'s' if sc.n > 1 else ''}, k = {_pair(sc.k)} N·m/rad, J = {_pair(sc.J)} kg·m², "
        f"payload {sc.payload:g} kg, g = {sc.g:g} m/s²",
        f"bounds: {sc.bounds} (τs = {_pair(sc.tau_s)} N·m"
        + (f", ωs = {_pair(sc.omega_s)} rad/s)" if sc.bounds == "speed" else ")"),
        f"weights: W1 = {_list(sc.W1)}, W2 = {_list(sc.W2)}, R = {_list(sc.R)}",
        f"motion: tf = {sc.tf:g} s, eq. 24 ramp {ramp}; solver tol {sc.tol:g}, bc_tol {sc.bc_tol:g}, "
        f"max_nodes {sc.max_nodes}",
        f"path: from {_pose(sc.start)} to {_pose(sc.end)}",
    ]


def _pose(ep) -> str:
    """An endpoint as it was given: joint angles, or a tip point with its IK branch."""
    if ep.kind == "point":
        return f"tip point (x, y) = {_pair(ep.point)} m (elbow {ep.elbow})"
    names = ", ".join(f"θ{2 * i + 1}" for i in range(len(ep.joints_deg)))
    return f"joints ({names}) = {_pair(ep.joints_deg)}°"


def _pair(v):
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _list(v):
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _check_only(args, sc, extra=()):
    _budget(args)
    for line in _scenario_lines(sc) + list(extra):
        print(line)
    print("check: inputs are valid; nothing computed (--check)")
    return EXIT_OK


# ----------------------------------------------------------------------------------------------
# subcommands
# ----------------------------------------------------------------------------------------------
def _presets_parser(sub) -> None:
    p = sub.add_parser("presets", help="list the presets (name, shipped/user, title); rename, delete, restore yours")
    actions = p.add_subparsers(dest="action", metavar="{list,rename,delete,restore,trash}", parser_class=_Parser)
    actions.add_parser("list", help="list the presets (the default)")
    a = actions.add_parser("rename", help="rename one of your presets")
    a.add_argument("old", metavar="OLD", help="your preset's name")
    a.add_argument("new", metavar="NEW", help="its new name: 1 to 64 characters from a-z, 0-9, _ and -")
    a.add_argument("--overwrite", action="store_true",
                   help="replace your preset named NEW (it goes to the trash)")
    a = actions.add_parser("delete", help="delete one of your presets (it goes to the trash; "
                                          "`presets restore NAME` brings it back)")
    a.add_argument("name", metavar="NAME", help="your preset's name")
    a = actions.add_parser("restore", help="bring back the newest deleted copy of a preset")
    a.add_argument("name", metavar="NAME", help="the deleted preset's name (see `presets trash`)")
    a.add_argument("--overwrite", action="store_true",
                   help="replace a preset of that name saved since (it goes to the trash)")
    actions.add_parser("trash", help="list the deleted presets, newest first")


def _cmd_presets(args) -> int:
    from flexjoint.files.presets import ignored_presets, list_presets, plain_text, preset_problems

    if args.action not in (None, "list"):
        return _preset_file_action(args)
    rows = list_presets()
    problems = preset_problems()
    ignored = ignored_presets()
    width = max((len(n) for n, _, _ in rows), default=4)
    print(f"{'name':<{width}}  {'kind':<7}  title")
    for name, title, shipped in rows:
        print(f"{name:<{width}}  {'shipped' if shipped else 'user':<7}  {plain_text(title)}")
    for name, reason in problems:
        print(f"{name:<{width}}  {'user':<7}  {plain_text(reason, 300)}")
    for filename, reason in ignored:
        print(f"{filename:<{width}}  {'user':<7}  ignored: {reason}")
    return EXIT_OK


def _preset_file_action(args) -> int:
    """``presets rename | delete | restore | trash``: one line of what was done, or of why not."""
    from datetime import datetime, timezone

    from flexjoint.files import presets
    from flexjoint.model.scenario import ScenarioError, validate_name

    if args.action == "trash":
        entries = presets.trashed_presets()
        width = max((len(e.name) for e in entries), default=4)
        print(f"{'name':<{width}}  {'deleted (UTC)':<19}  file")
        for e in entries:
            when = datetime.fromtimestamp(e.deleted_ns / 1e9, timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
            print(f"{e.name:<{width}}  {when}  {e.path}")
        return EXIT_OK
    names = {"rename": (("OLD", "old"), ("NEW", "new"))}.get(args.action, (("NAME", "name"),))
    try:
        for flag, attr in names:
            validate_name(getattr(args, attr), field=flag)
        if args.action == "rename":
            path, replaced = presets.rename_user_preset(args.old, args.new, overwrite=args.overwrite)
            print(f"renamed {args.old} to {args.new}: {path}")
            if replaced is not None:
                print(f"the preset it replaced is in the trash: {replaced.path}")
        elif args.action == "delete":
            entry = presets.delete_user_preset(args.name)
            print(f"deleted {args.name}: moved to {entry.path}")
            print(f"undo: python -m flexjoint presets restore {args.name}")
        else:
            path = presets.restore_user_preset(args.name, overwrite=args.overwrite)
            print(f"restored {args.name}: {path}")
    except presets.PresetExistsError as exc:
        raise UsageError(f"presets {args.action}: {exc} (--overwrite)") from None
    except ScenarioError as exc:
        raise UsageError(f"presets {args.action}: {exc}") from None
    except OSError as exc:
        _err(f"error: presets {args.action}: the presets folder could not be written "
             f"({exc.strerror or type(exc).__name__}: {exc.filename or presets.user_preset_dir()})")
        return EXIT_FAILED
    return EXIT_OK


def _cmd_solve(args) -> int:
    from flexjoint.files.export import table_csv
    from flexjoint.model.layout import layout
    from flexjoint.solvers.direct import solve_with_direct_start

    sc = _scenario(args)
    path = _csv_path(args)
    modified = args.modified_law if args.modified_law is not None else sc.ramp > 0
    if modified and not 0 < sc.ramp < sc.tf / 2:
        raise UsageError(f"--modified-law needs motion.ramp > 0 and < tf/2 = {sc.tf / 2:g} s (it is {sc.ramp:g}); "
                         "set it, e.g. --set motion.ramp=0.05")
    if args.check:
        return _check_only(args, sc)
    budget, t0 = _announce(args, sc)
    try:
        # a cold start that does not converge is tried again from the direct method's answer
        s = solve_with_direct_start(sc, modified_law=modified, time_budget=budget)
    except ValueError as exc:  # invalid argument combinations are the only errors solve raises
        raise UsageError(str(exc)) from None
    if _budget_line(s.status, t0):
        print(_budget_line(s.status, t0))
    print(f"law: {_law_line(sc, s) if modified else 'optimal (eqs. 22/35)'}")
    print(f"status: {s.status} (collocation code {s.code}) — {s.message}")
    if s.started_from == "direct":
        print("solved by the indirect method from the direct solution (the cold start did not converge; "
              "the direct method's mesh, states and costate estimates did)")
    if s.t.size:
        deg = 180.0 / math.pi
        d, r, u = s.peak_deflection, s.peak_deflection_rate, s.peak_torque
        print(f"cost: effort {s.cost['effort']:.6g}, state {s.cost['state']:.6g}, total {s.cost['total']:.6g}")
        lay = layout(sc.n)
        dn = [f"x{i + 1}" for i in lay.deflection]
        rn = [f"x{i + 1}" for i in lay.deflection_rate]
        print("peak deflection: " + ", ".join(f"|{a}| {v * deg:.4g} deg" for a, v in zip(dn, d)))
        print("peak deflection rate: " + ", ".join(f"|{a}| {v * deg:.4g} deg/s" for a, v in zip(rn, r))
              + " (" + ", ".join(f"{v:.4g}" for v in r) + " rad/s)")
        print("peak torque: " + ", ".join(f"|u{i + 1}| {v:.4g} N·m" for i, v in enumerate(u)) + " (closest approach to a bound "
              f"{s.bound_margin:.3g} N·m)")
        print(f"vibration RMS of {_vibration_states(lay)}: {s.vibration_rms:.4g}")
        print(f"boundary-condition residual: {s.bc_residual:.2e} (tolerance {sc.bc_tol:g})")
        print(f"collocation residual: {s.collocation_residual:.2e} (tolerance {sc.tol:g})")
    print(f"nodes: {s.nodes}")
    print(f"time: {s.wall_time:.3f} s")
    if s.t.size:
        line = _write_csv(path, table_csv(s.table()))
        if line:
            print(line + ("" if s.success else " (not converged: the last iterate of the solver)"))
    if not s.success:
        if args.explain and s.status not in (s.status.BUDGET, s.status.CANCELLED):
            _explain(sc, s, budget, t0)
        _err(s.message)
        return EXIT_FAILED
    return EXIT_OK


def _arc_lines(sc, cert) -> list[str]:
    """One sentence per joint: when its torque rides which bound (the switching structure)."""
    bound = {"constant": "its stall torque", "speed": "the speed–torque line (eq. 36)"}
    lines = []
    for j in range(sc.n):
        arcs = [a for a in cert.arcs if a.joint == j]
        if not arcs:
            lines.append(f"joint {j + 1} never reaches its bound")
            continue
        spans = ", ".join(f"{a.side} {a.start:.3f}–{a.end:.3f} s" for a in arcs)
        lines.append(f"joint {j + 1} rides {bound[sc.bounds]}: {spans}")
    return lines


def _need_casadi(flag: str) -> None:
    try:
        import casadi  # noqa: F401 - only to give a clear message before computing
    except ImportError:
        raise UsageError(f"{flag} needs CasADi: install it with pip install -e '.[direct]'") from None


#: Meshes of `certify --direct`: the difference must fall as the mesh is refined.
DIRECT_COSTATE_INTERVALS = (50, 100, 200, 400)


def _direct_costates(sc, s, t0, budget) -> None:
    """`certify --direct`: the direct method's costate estimates against the indirect ones, per mesh."""
    from flexjoint.solvers.direct import costate_difference, optimal_direct
    from flexjoint.solvers.solve import solve

    plain = sc.replace(ramp=0.0) if sc.ramp > 0 else sc
    indirect = s if plain is sc else solve(plain, time_budget=max(budget - (time.perf_counter() - t0), 1.0))
    note = " (the problem without the eq. 24 ramps: the direct method has none)" if plain is not sc else ""
    if not indirect.success:
        print(f"costates, direct vs indirect: no indirect solution without the ramps to compare with{note}")
        return
    names = [f"x{4 * sc.n + i + 1}" for i in range(4 * sc.n)]
    for intervals in DIRECT_COSTATE_INTERVALS:
        left = budget - (time.perf_counter() - t0)
        if left <= 0:
            print(f"  {intervals} intervals: not computed, the time budget ran out")
            continue
        result = optimal_direct(plain, intervals=intervals, cancel=lambda: time.perf_counter() - t0 > budget)
        if not result.success:
            print(f"  {intervals} intervals: the direct method did not converge ({result.message})")
            continue
        worst = costate_difference(indirect, result)
        print(f"costates, direct vs indirect, {intervals} intervals: largest difference {100 * worst.max():.3g} % "
              f"of the peak ({names[int(worst.argmax())]}){note if intervals == DIRECT_COSTATE_INTERVALS[0] else ''}")


def _cmd_certify(args) -> int:
    from flexjoint.files.export import records_csv
    from flexjoint.solvers.certificate import certify
    from flexjoint.solvers.solve import solve

    sc = _scenario(args)
    path = _csv_path(args)
    if args.direct:
        _need_casadi("--direct")
    if args.check:
        return _check_only(args, sc)
    budget, t0 = _announce(args, sc)
    s = solve(sc, time_budget=budget)
    if _budget_line(s.status, t0):
        print(_budget_line(s.status, t0))
    print(f"status: {s.status} (collocation code {s.code}) — {s.message}")
    cert = certify(s)
    if cert is None:
        _err("no certificate: the solve did not converge, so there is no solution to check")
        return EXIT_FAILED
    ta, tb = cert.interval
    print(f"Pontryagin's conditions on t = {ta:.3f} … {tb:.3f} s ({cert.t.size} points"
          + (", the eq. 24 ramps left out: the torque is prescribed there" if sc.ramp > 0 else "") + "):")
    width = max(len(c.name) for c in cert.conditions)
    for c in cert.conditions:
        where = f" at t = {c.at:.3f} s" if c.residual > 0 and not math.isnan(c.at) else ""
        print(f"  {c.name:<{width}}  residual {c.residual:.2e}  tolerance {c.tolerance:.1e}  "
              f"{'pass' if c.passed else 'FAIL'}{where}  (scale: {c.scale})")
    for line in _arc_lines(sc, cert):
        print("  " + line)
    line = _write_csv(path, records_csv(cert.rows()))
    if line:
        print(line)
    if args.direct:
        _direct_costates(sc, s, t0, budget)
    if not cert.passed:
        _err("not certified: " + ", ".join(cert.failed) + " outside tolerance")
        return EXIT_FAILED
    print("all conditions hold")
    return EXIT_OK


def _compare_cases(args) -> dict:
    """The cases of ``compare``, label -> scenario (every --preset, then every --vary)."""
    from flexjoint.files.presets import DEFAULT_PRESET
    from flexjoint.model.errors import _show
    from flexjoint.model.scenario import ScenarioError, parse_set_options
    from flexjoint.studies.compare import check_label, suggest_label

    scenarios = []
    for name in args.presets or [DEFAULT_PRESET]:
        args.preset = name
        scenarios.append(_scenario(args))
    for text in args.vary:
        try:
            scenarios.append(scenarios[0].with_values(parse_set_options(text.split())))
        except ScenarioError as exc:
            raise UsageError(f"--vary {_show(text)}: {exc}") from None
    if len(scenarios) < 2:
        raise UsageError("compare needs at least two cases: give --preset twice or more, or --vary")
    if len(scenarios) > 12:
        raise UsageError(f"compare takes at most 12 cases ({len(scenarios)} given)")
    if len(args.label) > len(scenarios):
        raise UsageError(f"--label given {len(args.label)} times for {len(scenarios)} cases: at most one per case")
    cases = {}
    for i, sc in enumerate(scenarios):
        try:
            label = check_label(args.label[i], cases) if i < len(args.label) else suggest_label(sc, cases)
        except ScenarioError as exc:
            raise UsageError(f"--label: {exc}") from None
        cases[label] = sc
    return cases


def _cmd_compare(args) -> int:
    from flexjoint.files.export import records_csv
    from flexjoint.solvers.solve import solve
    from flexjoint.studies.compare import METRICS, comparison, comparison_rows, differences

    cases = _compare_cases(args)
    path = _csv_path(args)
    first_label, first = next(iter(cases.items()))
    if args.check:
        for label, sc in cases.items():
            print(f"case {label!r}:")
            print("\n".join("  " + line for line in _scenario_lines(sc)))
        return EXIT_OK
    budget, t0 = _budget(args), time.perf_counter()
    solved = {}
    for label, sc in cases.items():
        left = max(budget - (time.perf_counter() - t0), 1e-3)
        solved[label] = solve(sc, time_budget=left)
    for label, sc in list(cases.items())[1:]:
        diff = differences(first, sc)
        print(f"{label}: " + ("; ".join(f"{k} {a} -> {b}" for k, (a, b) in diff.items()) if diff else
                              "the same scenario") + f" (against {first_label})")
    table = comparison(solved)
    labels = list(table)
    names = {key: f"{what} ({unit})" if unit else what for key, (what, unit) in METRICS.items()}
    width = max(len(v) for v in names.values())
    cells = {label: {key: _cell_text(v) for key, v in figures.items()} for label, figures in table.items()}
    col = {label: max(len(label), *(len(c) for c in cells[label].values())) for label in labels}
    print(f"{'':<{width}}  " + "  ".join(f"{label:>{col[label]}}" for label in labels))
    for key in METRICS:
        print(f"{names[key]:<{width}}  " + "  ".join(f"{cells[label][key]:>{col[label]}}" for label in labels))
    line = _write_csv(path, records_csv(comparison_rows(solved)))
    if line:
        print(line)
    failed = [label for label, s in solved.items() if not s.success]
    for label in failed:
        _err(f"{label}: {solved[label].message}")
    return EXIT_FAILED if failed else EXIT_OK


def _vibration_states(lay) -> str:
    """The states of the RMS vibration: every deflection and deflection rate (``x5..x8`` for two joints)."""
    return f"{lay.state_names[lay.deflection[0]]}..{lay.state_names[lay.deflection_rate[-1]]}"


def _cell_text(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, tuple):
        return ", ".join(_cell_text(v) for v in value)
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _law_line(sc, s) -> str:
    """The modified law of a solve: its ramps, re-solves and the torque jump left at t1, t2."""
    how = "as printed" if sc.ramp_passes == 1 else f"until continuous, at most {sc.ramp_passes}"
    line = f"modified (eq. 24), ramps {sc.ramp:g} s, re-solves {how}"
    if s.ramp_passes_done:
        line += f": {s.ramp_passes_done} made, largest torque jump at t1, t2 {s.ramp_jump:.3g} N·m"
    return line


def _explain(sc, s, budget, t0) -> None:
    """Print why the solve failed: the maximum payload of the motion against the payload asked for."""
    from flexjoint.studies.explain import explain_failure

    left = None if budget is None else max(budget - (time.perf_counter() - t0), 1.0)
    print("explaining: searching the maximum payload of this motion …", flush=True)
    e = explain_failure(sc, s.message, time_budget=left if left is None else min(left, 120.0))
    print(f"explanation: {e.text}")


def _cmd_animate(args) -> int:
    from flexjoint.model.scenario import WEIGHTINGS, weighting_of, with_weighting
    from flexjoint.solvers.solve import solve

    sc = _scenario(args)
    gif, html = _out_path(args.gif, "--gif"), _out_path(args.html, "--html")
    if gif is None and html is None:
        raise UsageError("--gif PATH or --html PATH is needed: where to write the animation")
    from flexjoint.files import animation
    try:
        animation.check_options(args.exaggeration, args.frames, args.speed)
    except ValueError as exc:
        raise UsageError(f"--{exc}") from None
    try:
        if gif is not None:
            import PIL  # noqa: F401 - only to give a clear message before computing
        if html is not None:
            import plotly  # noqa: F401
    except ImportError as exc:
        raise UsageError(f"animate needs the app extra ({exc.name}): pip install -e '.[app]'") from None
    if args.check:
        return _check_only(args, sc)
    budget, t0 = _announce(args, sc)
    cases = ({name: with_weighting(sc, name) for name in WEIGHTINGS} if args.both
             else {weighting_of(sc): sc})
    solved = {}
    for label, case in cases.items():
        left = budget - (time.perf_counter() - t0)
        s = solve(case, time_budget=max(left, 0.001))
        print(f"{label}: {s.status} — {_one_line(s.message)}")
        if not s.success:
            _err(f"{label}: {s.message}")
            return EXIT_FAILED
        solved[label] = s
    if gif is not None:
        data = animation.arm_gif(solved, exaggeration=args.exaggeration, frames=args.frames, speed=args.speed)
        print(_write_csv(gif, data, "--gif"))
    if html is not None:
        fig = animation.arm_figure(solved, exaggeration=args.exaggeration, frames=args.frames)
        print(_write_csv(html, fig.to_html(include_plotlyjs=True, full_html=True).encode(), "--html"))
    return EXIT_OK


def _cmd_max_payload(args) -> int:
    from flexjoint.files.export import table_csv
    from flexjoint.studies.payload import PAPER_RESULTS, max_payload

    sc = _scenario(args)
    path = _csv_path(args)
    if args.method == "direct":
        try:
            import casadi  # noqa: F401 - only to give a clear message before computing
        except ImportError:
            raise UsageError("--method direct needs CasADi: install it with pip install -e '.[direct]' "
                             "(or use --method paper or robust)") from None
    budget = _budget(args)
    if args.check:
        return _check_only(args, sc, [f"method: {args.method}"])
    for line in _scenario_lines(sc):
        print(line)
    print(f"method: {args.method}")
    t0 = time.perf_counter()

    def progress(event):
        step = event.record
        state = "converged" if step.converged else f"{step.status} (code {step.code})"
        extra = f", ε = {step.eps:.3g}" if math.isfinite(step.eps) else ""
        print(f"  step {step.index}: {step.payload:.4f} kg {state}, {step.nodes} nodes{extra}, "
              f"{step.wall_time:.2f} s", flush=True)

    try:
        r = max_payload(sc, method=args.method, progress=progress, time_budget=budget)
    except ValueError as exc:  # a search the inputs make impossible (e.g. a tiny search.step)
        raise UsageError(str(exc)) from None
    if _budget_line(r.status, t0):
        print(_budget_line(r.status, t0))
        print(f"best so far: {r.payload:.4f} kg")
    print(f"maximum payload: {r.payload:.4f} kg (status: {r.status})")
    lo, hi = r.details.get("lower_bound"), r.details.get("upper_bound")
    if lo is not None and hi is not None and np.isfinite(lo) and np.isfinite(hi):
        print(f"certified bracket: [{lo:.4f}, {hi:.4f}] kg")
    print(f"why it ended: {r.message}")
    print("paper (case 4-2): " + ", ".join(f"{v:g} kg {k}" for k, v in PAPER_RESULTS.items())
          + " — the paper's figure is where its solver stopped converging; the feasibility limit does not "
            "depend on the weights")
    print(f"steps: {len(r.history)}")
    print(f"time: {time.perf_counter() - t0:.2f} s")
    line = _write_csv(path, table_csv(r.table()))
    if line:
        print(line)
    if not r.success:
        _err(f"no maximum payload: {r.message}")
        return EXIT_FAILED
    return EXIT_OK


def _stiffness_values(args, sc):
    from flexjoint.studies.stiffness import stiffness_values

    from flexjoint.model.scenario import FIELD_SPECS

    spec = FIELD_SPECS["arm.k"]  # the range of a joint's stiffness, as --set arm.k
    if args.k is not None:
        for k in args.k:
            if not (math.isfinite(k) and spec.contains(k)):
                raise UsageError(f"--k {k:g} is not allowed: stiffness must be a finite number "
                                 f"{spec.range_text()}")
    if not 1 <= args.workers <= 64:
        raise UsageError(f"--workers {args.workers} is not allowed: must be an integer from 1 to 64")
    return stiffness_values(sc, args.k)


def _cmd_stiffness(args) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from flexjoint.files.export import table_csv
    from flexjoint.model.layout import layout
    from flexjoint.studies.stiffness import stiffness_study

    sc = _scenario(args)
    path = _csv_path(args)
    ks = _stiffness_values(args, sc)
    budget = _budget(args)
    ks_text = ", ".join(f"{k:g}" for k in ks)
    if args.check:
        return _check_only(args, sc, [f"stiffness values: {ks_text} N·m/rad"])
    for line in _scenario_lines(sc):
        print(line)
    print(f"stiffness values: {ks_text} N·m/rad; fixed payload of the deflection study {sc.study_payload:g} kg")

    def progress(event):
        point, done, total = event.record, event.done, event.total
        name = "rigid arm" if math.isinf(point.stiffness) else f"k = {point.stiffness:g} N·m/rad"
        print(f"  {done}/{total} {name}: maximum {point.max_payload:.4f} kg"
              + ("" if point.success else f" (not converged: {_one_line(point.message)})"), flush=True)

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        st = stiffness_study(sc, ks, executor=ex, progress=progress, time_budget=budget)
    if _budget_line(st.status, t0):
        print(_budget_line(st.status, t0) + f"; {len(st.points)} of {len(ks)} stiffness values finished")
    deg = 180.0 / math.pi
    lay = layout(sc.n)  # one column per joint's deflection, named by the state layout
    print(" ".join([f"{'k N·m/rad':>12}", f"{'max kg':>9}", f"{'/rigid':>7}"]
                   + [f"{f'|{lay.state_names[row]}| deg':>9}" for row in lay.deflection]
                   + [f"{'RMS ' + _vibration_states(lay):>11}"]))
    for p in st.points:
        ratio = p.max_payload / st.rigid_max_payload if st.rigid_max_payload else float("nan")
        peaks = (tuple(p.peak_deflection) + (math.nan,) * sc.n)[:sc.n]
        print(" ".join([f"{p.stiffness:>12g}", f"{p.max_payload:>9.4f}", f"{ratio:>7.4f}"]
                       + [f"{v * deg:>9.4f}" for v in peaks] + [f"{p.vibration_rms:>11.4g}"]))
    print(f"rigid arm: maximum {st.rigid_max_payload:.4f} kg ({_one_line(st.rigid_message)})")
    print(f"time: {st.wall_time:.2f} s")
    line = _write_csv(path, table_csv(st.table()))
    if line:
        print(line)
    print(f"status: {st.status} — {_one_line(st.message)}")
    failed = [p for p in st.points if not (p.success and p.solve_status.success)]
    if failed or not np.isfinite(st.rigid_max_payload):
        what = ", ".join(f"k = {p.stiffness:g}" for p in failed) or "the rigid arm"
        _err(f"the study did not converge at {what}: " + _one_line(failed[0].message if failed else st.rigid_message))
        return EXIT_FAILED
    return EXIT_OK


# ----------------------------------------------------------------------------------------------
# sweep and map (flexjoint.studies.sweep, flexjoint.studies.workspace)
# ----------------------------------------------------------------------------------------------
def _sweep_parsers(sub, scenario_options):
    def engine_options(p):
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the points on the Dask cluster whose scheduler is at ADDRESS (tcp://host:8786; "
                            "needs the 'cluster' extra); default: a local pool of --workers processes")
        p.add_argument("--workers", type=int, default=2, metavar="N", help="local worker processes (default 2)")
        p.add_argument("--no-cache", action="store_true",
                       help="compute every point again (default: finished points are kept in "
                            "~/.cache/flexjoint, or $FLEXJOINT_CACHE_DIR, and reused)")

    p = sub.add_parser("sweep", help="a sweep of one or two scenario keys over a grid")
    scenario_options(p)
    p.add_argument("--key", required=True, metavar="KEY", help="dotted key to sweep, e.g. motion.tf, arm.k")
    p.add_argument("--values", required=True, metavar="V",
                   help="comma-separated values (0.8,1.0,1.2) or START:STOP:N")
    p.add_argument("--key2", metavar="KEY", help="a second key (a 2-D grid)")
    p.add_argument("--values2", metavar="V", help="values of --key2, as --values")
    p.add_argument("--log", action="store_true", help="log spacing for START:STOP:N")
    p.add_argument("--metric", default="max-payload",
                   choices=("max-payload", "cost", "peak-deflection", "rms-vibration", "peak-torque"),
                   help="what to compute per point (default max-payload, robust mode)")
    p.add_argument("--check-direct", action="store_true", help="with max-payload: also the direct method")
    engine_options(p)

    p = sub.add_parser("map", help="workspace load-capacity map: max payload from the start pose to a grid of ends")
    scenario_options(p)
    p.add_argument("--grid", type=int, default=15, metavar="N", help="points per side (default 15)")
    p.add_argument("--elbow", choices=("down", "up"), help="IK branch of the end poses (default the preset's)")
    engine_options(p)


def _run_grid(args, plan_lines, run):
    from flexjoint.files.export import table_csv
    from flexjoint.studies.sweep import ClusterError, PointCache, default_cache_dir, executor

    path = _csv_path(args)
    budget = _budget(args)
    if not 1 <= args.workers <= 64:
        raise UsageError(f"--workers {args.workers} is not allowed: must be an integer from 1 to 64")
    if args.check:
        return _check_only(args, _scenario(args), plan_lines)
    for line in plan_lines:
        print(line)
    cache = PointCache(None if args.no_cache else default_cache_dir())

    def progress(event):
        p = event.record
        value = f"{p.max_payload:.4f} kg" if math.isfinite(p.max_payload) else p.state
        print(f"  {event.done}/{event.total} {p.values}: {value}{' (cached)' if p.cached else ''}", flush=True)

    t0 = time.perf_counter()
    try:
        with executor(args.scheduler, args.workers) as ex:
            res = run(executor=ex, cache=cache, progress=progress, time_budget=budget)
    except ClusterError as exc:
        raise UsageError(f"--scheduler: {exc}") from None
    if _budget_line(res.status, t0):
        print(_budget_line(res.status, t0))
    print(f"time: {res.wall_time:.2f} s")
    line = _write_csv(path, table_csv(res.table()))
    if line:
        print(line)
    print(f"status: {res.status} — {_one_line(res.message)}")
    return EXIT_OK if res.status in (res.status.CONVERGED, res.status.STALLED) and res.points else EXIT_FAILED


def _cmd_sweep(args) -> int:
    from flexjoint.studies.sweep import plan_sweep, sweep

    from flexjoint.studies.sweep import check_key

    sc = _scenario(args)
    for flag, key in (("--key", args.key), ("--key2", args.key2)):
        try:
            if key is not None:
                check_key(sc, key)
        except ValueError as exc:
            raise UsageError(f"{flag}: {exc}") from None
    try:
        keys, axes, _ = plan_sweep(sc, args.key, args.values, args.key2, args.values2, log=args.log)
    except ValueError as exc:
        raise UsageError(str(exc) if str(exc).startswith("--") else f"--values: {exc}") from None
    lines = _scenario_lines(sc) + [f"sweep: {k} = {', '.join(f'{v:g}' for v in a)}" for k, a in zip(keys, axes)]
    lines.append(f"metric: {args.metric}; {int(np.prod([len(a) for a in axes]))} points")
    return _run_grid(args, lines, lambda **kw: sweep(sc, args.key, args.values, args.key2, args.values2,
                                                       metric=args.metric, log=args.log,
                                                       check_direct=args.check_direct, **kw))


def _cmd_map(args) -> int:
    from flexjoint.studies.workspace import map_grid, workspace_map

    sc = _scenario(args)
    try:
        xs, _ = map_grid(sc, args.grid)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    elbow = args.elbow or sc.end.elbow
    lines = _scenario_lines(sc) + [f"map: {args.grid} × {args.grid} end points, x, y from {xs[0]:g} to {xs[-1]:g} m, "
                                   f"elbow {elbow}; start {_pose(sc.start)}"]
    return _run_grid(args, lines, lambda **kw: workspace_map(sc, args.grid, elbow=elbow, **kw))


_COMMAND_FUNCTIONS = {"presets": _cmd_presets, "solve": _cmd_solve, "certify": _cmd_certify, "compare": _cmd_compare,
                      "max-payload": _cmd_max_payload,
                      "stiffness": _cmd_stiffness, "sweep": _cmd_sweep, "map": _cmd_map,
                      "animate": _cmd_animate}
