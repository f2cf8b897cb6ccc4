"""The sympy derivation of the model, cached once per server process, and the background threads
that derive it: the derivation page's default view (two joints) when the server starts, other
numbers of joints when the page asks for them.

Deriving the paper's two joints takes sympy about 9 s; ``st.cache_resource`` computes each entry
once and shares it with every session, and :func:`derive_in_background` (started by the router on
the first page view) fills the default view's entries before anybody opens the page.  An arm of
1, 3 or 4 joints (:func:`rows_job`) is derived in a background thread, 20 s or more for three and
four joints, while the page says so and stays usable; its rows are then kept on disk
(:func:`rows_cache_dir`), so that a restarted server shows them at once.

The cached functions show no spinner of their own (a cache's spinner text is fixed when the
function is defined): the public ones show it in the session's language the first time this
process computes an entry (:func:`_spinning`).
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import streamlit as st

from flexjoint.app import heap
from flexjoint.app.i18n import N_, _
from flexjoint.files import export

__all__ = ["derivation", "derivation_rows", "costate_differences", "derivation_tex",
           "derive_in_background", "THREAD_NAME", "joint_rows", "rows_job", "retry", "DerivedRows",
           "rows_cache_dir"]


#: The entries this process has computed (their spinner is not shown again).
_DONE: set[tuple] = set()


def _spinning(message: str, key: tuple, compute: Any) -> Any:
    """``compute()``, under a spinner saying ``message`` (translated) the first time for ``key``."""
    if key in _DONE:
        return compute()
    with st.spinner(_(message)):
        out = compute()
    _DONE.add(key)
    return out


@st.cache_resource(show_spinner=False)
def _derivation() -> Any:
    from flexjoint.model.derivation import derive
    return derive()


@st.cache_resource(max_entries=8, show_spinner=False)
def _rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    return _derivation().equations(gravity=gravity, bounds=bounds)


@st.cache_resource(max_entries=4, show_spinner=False)
def _differences(gravity: bool) -> dict[int, bool]:
    _derivation()
    from flexjoint.model.derivation import costate_differences as compare
    return compare(gravity)


def derivation() -> Any:
    """The sympy derivation, once per server process."""
    return _spinning(N_("Deriving the model with sympy (a few seconds, once) …"), ("derive",),
                     _derivation)


def derivation_rows(gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    """``derive().equations(gravity, bounds)`` rows, cached per option pair."""
    derivation()  # with its own spinner, if it is not derived yet
    return _spinning(N_("Writing the equations …"), ("rows", gravity, bounds),
                     lambda: _rows(gravity, bounds))


def costate_differences(gravity: bool) -> dict[int, bool]:
    """:func:`flexjoint.model.derivation.costate_differences` (costate 9..16 -> whether the exact
    line differs from the printed eq. 33), once per server process and option."""
    derivation()  # with its own spinner, if it is not derived yet
    return _spinning(N_("Comparing the exact costate equations with the printed eq. 33 …"),
                     ("differences", gravity), lambda: _differences(gravity))


def derivation_tex(rows: Sequence[tuple[str, str, str]], *, gravity: bool, bounds: str,
                   differs: Mapping[int, bool], n: int = 2) -> bytes:
    """The whole derivation (``derivation_rows``: compact and expanded forms) as a LaTeX
    document, UTF-8 (runs when the download is clicked, outside the page's script)."""
    return export.derivation_tex(rows, gravity=gravity, bounds=bounds, differs=differs,
                                 n=n).encode("utf-8")


#: Name of the background derivation thread (the start of it, for the threads of other n).
THREAD_NAME = "flexjoint-derivation"


def _quiet_thread_warnings() -> None:
    """The cached functions ask for a session's context, which the background threads have not:
    Streamlit's warning about that says nothing useful in the server log."""
    logging.getLogger("streamlit.runtime.scriptrunner_utils.script_run_context").addFilter(
        lambda record: not record.threadName.startswith(THREAD_NAME))


@st.cache_resource(show_spinner=False)
def derive_in_background() -> threading.Thread:
    """Once per server process: a thread that fills the derivation page's caches for its default
    view (horizontal plane, speed–torque line) — about 9 s of sympy that the first visitor of that
    page would otherwise wait for.  A page that asks meanwhile waits for the same computation
    (``st.cache_resource`` computes each entry once)."""
    def work() -> None:
        try:
            _rows(False, "speed")
            _differences(False)
        except Exception:  # noqa: BLE001 - the page computes it itself, with its own message
            return
        heap.settle("derivation")    # sympy's cached expressions, kept by the server to its end

    _quiet_thread_warnings()
    thread = threading.Thread(target=work, name=THREAD_NAME, daemon=True)
    thread.start()
    return thread


# ------------------------------------------------------------------ rows of an arm of n != 2 joints
def _symbol_names(n: int) -> dict:
    """LaTeX of the named quantities of :func:`flexjoint.model.derivation._named_model` (tags ``d``: the
    flexible arm's D, ``m``: the rigid arm's M = D + J)."""
    import sympy as sp
    out = {}
    for tag, matrix in (("d", "D"), ("m", "M")):
        out[sp.Symbol(f"Delta_{tag}", real=True)] = r"\Delta" if tag == "d" else r"\Delta_M"
        for i in range(1, n + 1):
            out[sp.Symbol(f"nu{tag}_{i}", real=True)] = rf"\nu_{{{i}}}"
            out[sp.Symbol(f"acc{tag}_{i}", real=True)] = rf"\ddot\theta_{{{2 * i - 1}}}"
            for j in range(i, n + 1):
                out[sp.Symbol(f"inv{tag}_{i}{j}", real=True)] = rf"({matrix}^{{-1}})_{{{i}{j}}}"
    return out


def _meanings(tag: str) -> dict[str, str]:
    """What each kind of named quantity is, by the start of its symbol's name."""
    if tag == "d":
        return {"d_": "Entries of the link inertia matrix D (eq. 2)", "Delta_": "Determinant Δ = det D",
                "invd_": "Entries of D⁻¹ = adj D / Δ",
                "nud_": "ν = D⁻¹ (costates of the deflection rates)",
                "accd_": "Link accelerations −D⁻¹ (C + G + K δ)"}
    return {"m_": "Entries of M = D + J (motor inertias added to the links)",
            "Delta_": "Determinant Δ_M = det M", "invm_": "Entries of M⁻¹ = adj M / Δ_M",
            "num_": "ν = M⁻¹ (costates of the link speeds)",
            "accm_": "Link accelerations M⁻¹ (U − C − G)"}


def _defs_rows(kind: str, defs, meanings: dict[str, str], lx) -> list[tuple[str, str, str]]:
    """One row per kind of named quantity: title ``"meaning: symbols"``, LaTeX ``"a = …,\\quad b = …"``."""
    rows = []
    for prefix, meaning in meanings.items():
        items = [(s, e) for s, e in defs if str(s).startswith(prefix)]
        if items:
            rows.append((kind, meaning + ": " + ", ".join(lx(s) for s, _ in items),
                         r",\quad ".join(f"{lx(s)} = {lx(e)}" for s, e in items)))
    return rows


def _accelerations(named: Mapping[str, Any], torque: Any) -> list[tuple[Any, Any]]:
    """The link accelerations of a named form as ``θ''_i = Σ_j (M⁻¹)_ij torque_j``, with the torques
    ``torque`` kept as symbols (their long definitions are the rows of eq. 2)."""
    E, a = named["E"], named["a"]
    return [(a[i], sum(E[i, j] * torque[j] for j in range(E.shape[0]))) for i in range(E.shape[0])]


def joint_rows(der: Any, gravity: bool, bounds: str) -> list[tuple[str, str, str]]:
    """The derivation of an arm of ``der.n`` joints as ``(eq, title, latex)`` rows, in the steps and
    row kinds of :func:`flexjoint.model.derivation.derivation_steps` (the paper's two joints), written
    in the named form of any n (``Derivation.named``: D⁻¹ kept as named quantities); the comparison
    with the printed eq. 33 belongs to two joints and is left out.  Expanded forms are added where the
    derivation writes them out (n = 1)."""
    import sympy as sp
    n, p = der.n, der.params
    sub = {} if gravity else {p["g"]: 0}
    names = _symbol_names(n)

    def lx(e):
        return sp.latex(e.subs(sub) if hasattr(e, "subs") else e, symbol_names=names)

    lay_rows = []
    e = der.energies
    t_links = sp.simplify(e["T_links"]) if n <= 2 else e["T_links"]
    rows = [("energies", "Kinetic energy of the links and payload", r"T_\ell = " + lx(t_links)),
            ("energies", "Kinetic energy of the motor rotors", r"T_m = " + lx(e["T_motors"])),
            ("energies", "Potential energy: gravity", r"V_g = " + lx(e["V_gravity"])),
            ("energies", "Potential energy: joint springs", r"V_k = " + lx(e["V_spring"])),
            ("2", "Link equations (Lagrange): D(q_1)\\ddot q_1 + C + G + K(q_1 - q_2) = 0", r"D = " + lx(der.D)),
            ("2", "Velocity terms", r"C = " + lx(der.C)),
            ("2", "Gravity terms", r"G = " + lx(der.G)),
            ("2", "Motor equations: J\\ddot q_2 + K(q_2 - q_1) = U",
             r"K = " + lx(der.K) + r",\quad J = " + lx(der.J))]
    for i in range(n):
        link, motor = 2 * i + 1, 2 * i + 2
        a, s, d, r = 2 * i + 1, 2 * i + 2, 2 * n + 2 * i + 1, 2 * n + 2 * i + 2
        lay_rows.append(rf"x_{{{a}}}=\theta_{{{motor}}},\ x_{{{s}}}=\dot\theta_{{{motor}}},\ "
                        rf"x_{{{d}}}=\theta_{{{link}}}-\theta_{{{motor}}},\ x_{{{r}}}=\dot x_{{{d}}}")
    rows.append(("26", "State variables", r",\ ".join(lay_rows)))
    named = der.named
    h = sp.Matrix(sp.symbols(" ".join(f"h_{i}" for i in range(1, n + 1)) + ("," if n == 1 else ""),
                             real=True))
    deflections = sp.Matrix([der.x[2 * n + 2 * i] for i in range(n)])
    defs = [(s, ex) for s, ex in named["defs"] if not str(s).startswith(("nud_", "accd_"))]
    rows += _defs_rows("29-named", defs, _meanings("d"), lx)
    rows.append(("29-named", "Link torques h = C + G + K δ: h_{i}",
                 r"h = C + G + K\," + lx(deflections)))
    rows += _defs_rows("29-named", _accelerations(named, -h), _meanings("d"), lx)
    for i, fi in enumerate(named["f"]):
        rows.append(("29", f"State equation for x{i + 1}", rf"\dot x_{{{i + 1}}} = " + lx(fi)))
    if der.f is not None:
        for i, fi in enumerate(der.f):
            rows.append(("29-expanded", f"State equation for x{i + 1}, expanded",
                         rf"\dot x_{{{i + 1}}} = " + lx(fi)))
    m = 4 * n
    rows.append(("31", "Running cost", r"L = " + lx(der.L)))
    rows.append(("32", "Hamiltonian", rf"H = L + \sum_{{i=1}}^{{{m}}} x_{{i+{m}}}\,\dot x_i"))
    rows += _defs_rows("33-named", [(s, ex) for s, ex in named["defs"] if str(s).startswith("nud_")],
                       _meanings("d"), lx)
    for i, ci in enumerate(named["costate_rhs"]):
        rows.append(("33-exact", f"Costate x{i + m + 1} = −∂H/∂x{i + 1} (exact)",
                     rf"\dot x_{{{i + m + 1}}} = " + lx(ci)))
    if der.costate_rhs is not None:
        for i, ci in enumerate(der.costate_rhs):
            rows.append(("33-expanded", f"Costate x{i + m + 1} = −∂H/∂x{i + 1} (exact), expanded",
                         rf"\dot x_{{{i + m + 1}}} = " + lx(ci)))
    rows.append(("34", "Optimal control, ∂H/∂u = 0", r",\quad ".join(
        f"u_{{{i + 1}}} = {lx(ui)}" for i, ui in enumerate(named["u_star"]))))
    speeds = ", ".join(f"x{2 * i + 2}" for i in range(n))
    rows.append(("36" if bounds == "speed" else "22", f"Torque bounds (motor speeds {speeds})",
                 r"U^+ = " + lx(der.u_upper[bounds]) + r",\quad U^- = " + lx(der.u_lower[bounds])))
    rows.append(("35", "Saturated control law", r"U_i = \min\left(U_i^+, \max\left(U_i^-, u_i\right)\right)"))
    rigid, rn = der.rigid, der.rigid["named"]
    rows.append(("rigid", "Rigid arm (k → ∞): (D + J)\\ddot q + C + G = U", r"M = " + lx(rigid["D"])))
    rows += _defs_rows("rigid-named", [(s, ex) for s, ex in rn["defs"] if not str(s).startswith("accm_")],
                       _meanings("m"), lx)
    rows.append(("rigid-named", "Velocity and gravity torques h = C + G (no deflection): h_{i}",
                 r"h = C + G"))
    rows += _defs_rows("rigid-named", _accelerations(rn, rigid["u"] - h), _meanings("m"), lx)
    for i, fi in enumerate(rn["f"]):
        rows.append(("rigid", f"Rigid state equation y{i + 1}", rf"\dot y_{{{i + 1}}} = " + lx(fi)))
    rows.append(("rigid", "Rigid optimal control, ∂H/∂u = 0", r",\quad ".join(
        f"u_{{{i + 1}}} = {lx(ui)}" for i, ui in enumerate(rn["u_star"]))))
    if rigid.get("f") is not None:
        for i, fi in enumerate(rigid["f"]):
            rows.append(("rigid-expanded", f"Rigid state equation y{i + 1}, expanded",
                         rf"\dot y_{{{i + 1}}} = " + lx(fi)))
        rows.append(("rigid-expanded", "Rigid optimal control, expanded", r"u = " + lx(rigid["u_star"])))
    return rows


# ------------------------------------------------------------------ derived in the background
class DerivedRows:
    """The rows of one view of an arm of n joints, with how they were obtained."""

    def __init__(self, rows: list[tuple[str, str, str]], seconds: float, from_disk: bool) -> None:
        self.rows, self.seconds, self.from_disk = rows, seconds, from_disk


def rows_cache_dir() -> Path:
    """Where the rows are kept on disk: ``$FLEXJOINT_CACHE`` (the kernels' cache folder), else
    ``~/.cache/flexjoint``.  The files are JSON text, read only as text to show."""
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "flexjoint"
    return Path(os.environ.get("FLEXJOINT_CACHE", base))


def _rows_key(n: int, gravity: bool, bounds: str) -> str:
    """The cache key of a view: the derivation's source, this module's and sympy's version."""
    import sympy

    from flexjoint.model import derivation as model
    digest = hashlib.sha256()
    for path in (model.__file__, __file__):
        digest.update(Path(path).read_bytes())
    digest.update(f"{sympy.__version__}|{n}|{gravity}|{bounds}".encode())
    return digest.hexdigest()[:20]


def _read_rows(path: Path) -> list[tuple[str, str, str]] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, list) and all(isinstance(r, list) and len(r) == 3 and
                                           all(isinstance(c, str) for c in r) for r in data)):
        return None
    return [tuple(r) for r in data]


def _derive_rows(n: int, gravity: bool, bounds: str) -> DerivedRows:
    """The rows of ``n`` joints: from the disk cache, else derived by sympy (and then stored)."""
    t0 = time.perf_counter()
    path = rows_cache_dir() / f"derivation-rows-n{n}-{_rows_key(n, gravity, bounds)}.json"
    rows = _read_rows(path)
    if rows is not None:
        return DerivedRows(rows, time.perf_counter() - t0, True)
    from flexjoint.model.derivation import derive
    rows = joint_rows(derive(n), gravity, bounds)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(rows), encoding="utf-8")
        tmp.replace(path)
    except OSError:
        pass  # a read-only cache folder only costs the derivation time next start
    return DerivedRows(rows, time.perf_counter() - t0, False)


class _Deriver:
    """One background thread that derives the views asked for, one after another; each view is
    derived once per server process (a failed one again only when :func:`retry` asks)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.jobs: dict[tuple[int, bool, str], tuple[Future, float]] = {}
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=THREAD_NAME)

    def submit(self, key: tuple[int, bool, str]) -> tuple[Future, float]:
        with self.lock:
            if key not in self.jobs:
                self.jobs[key] = (self.pool.submit(_derive_rows, *key), time.time())
            return self.jobs[key]

    def forget(self, key: tuple[int, bool, str]) -> None:
        with self.lock:
            job = self.jobs.get(key)
            if job is not None and job[0].done():
                del self.jobs[key]


@st.cache_resource(show_spinner=False)
def _deriver() -> _Deriver:
    _quiet_thread_warnings()
    return _Deriver()


def rows_job(n: int, gravity: bool, bounds: str) -> tuple[Future, float]:
    """The background derivation of the view (``n`` joints, plane, bounds): a future of
    :class:`DerivedRows` and the time it was started (``time.time()``); started on first ask, shared
    by every session."""
    return _deriver().submit((int(n), bool(gravity), str(bounds)))


def retry(n: int, gravity: bool, bounds: str) -> None:
    """Forget a finished (failed) derivation of this view, so that the next ask starts it again."""
    _deriver().forget((int(n), bool(gravity), str(bounds)))
