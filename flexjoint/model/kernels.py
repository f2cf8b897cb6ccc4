"""Numeric kernels generated from the symbolic derivation.

Each kernel is Python/NumPy source printed from sympy after common sub-expression elimination
(CSE), compiled once per process and cached. Kernels are vectorised over mesh nodes: a state
array has shape ``(n, m)`` (row = variable in :mod:`flexjoint.model.layout` order, column = node) and
the parameters arrive as one flat tuple in :data:`flexjoint.model.derivation.PARAM_NAMES` order,
flattened once per solve (:func:`param_vector`), never looked up in a dict in the hot loop.

Kernels of the flexible arm (``Y = [x1..x8, x9..x16]``, shape (16, m); ``u`` shape (2, m)):

``control(Y, p) -> (u_star (2,m), du_star_dY (2,16,m), lower (2,m), upper (2,m), dlower_dY, dupper_dY)``
    eq. 34 and the bounds of eq. 22 (constant) or eq. 36 (speed–torque line on the motor speeds);
    one kernel per bound kind.
``rhs(Y, u, p) -> (F,)`` with ``F`` shape (16,m) (every kernel returns a tuple of its outputs)
    state equations (eq. 29) stacked on the exact costate equations ``ψ' = −∂H/∂x``.
``rhs_scalar(Y, u, p) -> tuple of 16 floats``
    the same right-hand side at one point, on Python floats with :mod:`math` (no arrays): the
    ramp integrations of eq. 24 call it thousands of times, where NumPy's per-call overhead on
    length-1 arrays would cost ~5× more than the arithmetic.
``jac(Y, u, p) -> (dF_dY (16,16,m), dF_du (16,2,m))``
    analytic partial derivatives at fixed ``u``. The total Jacobian with the saturated control law is
    assembled in :func:`total_jacobian`: a clipped control contributes no costate derivative, only
    the bound's own state derivative.

The same is generated for the rigid arm (``Y`` shape (8, m), 4 states + 4 costates).

The generated source is our own text printed from sympy — never user input — and is compiled
with :func:`compile`/:func:`exec` in a private namespace that holds only ``numpy`` (or ``math``).
"""
from __future__ import annotations

import hashlib
import math
import json
import os
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from flexjoint.model import codegen

from flexjoint.model.derivation import EXPANDED_MAX_JOINTS, PARAM_NAMES, derive, param_names

__all__ = ["Kernels", "kernels", "param_vector", "total_jacobian", "generate_source", "generate_scalar_source",
           "saturate"]


class _Printer(NumPyPrinter):
    """NumPy printer that writes ``x**2`` as ``x*x`` (cheaper than ``power`` on arrays)."""

    def _print_Pow(self, expr, rational=False):
        base, e = expr.as_base_exp()
        if e.is_Integer and 1 < int(e) <= 4:
            b = self.parenthesize(base, 1000)
            # parenthesised: the Mul printer may put this under a "/" (x/y**2 → x/(y*y))
            return "(" + "*".join([b] * int(e)) + ")"
        if e == -1:
            return f"1.0/{self.parenthesize(base, 1000)}"
        if e.is_Integer and -4 <= int(e) < -1:
            b = self.parenthesize(base, 1000)
            return "1.0/(" + "*".join([b] * (-int(e))) + ")"
        return super()._print_Pow(expr, rational=rational)


def _preamble(pr, name: str, args: list[tuple[str, list]], params: list, reps) -> list[str]:
    """Source lines shared by both printers: signature, unpacking of ``p`` and the arguments, CSE."""
    lines = [f"def {name}({', '.join(a for a, _ in args)}, p):"]
    lines.append(f"    ({', '.join(str(s) for s in params)},) = p")
    for a, syms in args:
        lines.append(f"    {', '.join(str(s) for s in syms)}, = {a}")
    lines.extend(f"    {s} = {pr.doprint(e)}" for s, e in reps)
    return lines


def generate_source(name: str, args: list[tuple[str, list]], outputs: list[tuple[tuple, list]],
                    params: list) -> str:
    """Print a vectorised NumPy function computing several sympy arrays with shared CSE.

    Parameters
    ----------
    name : function name.
    args : ``[(argname, [sym, ...]), ...]`` — each argument is an array whose row ``i`` is ``sym[i]``.
    outputs : ``[(shape, flat list of expressions), ...]``; each output gets a trailing node axis,
        so an output of shape ``(16, 16)`` is returned as an array ``(16, 16, m)``.
    params : parameter symbols, unpacked from the flat tuple ``p`` (scalars).

    Zero entries are skipped (outputs start as zeros); constant entries broadcast over nodes.
    """
    pr = _Printer({"fully_qualified_modules": True, "allow_unknown_functions": False})
    flat = [e for _, exprs in outputs for e in exprs]
    nz = [i for i, e in enumerate(flat) if e != 0]
    reps, reduced = sp.cse([flat[i] for i in nz], symbols=sp.numbered_symbols("_c"))
    lines = _preamble(pr, name, args, params, reps)
    lines.insert(len(args) + 2, f"    _m = {args[0][0]}.shape[-1]")
    return "\n".join(lines + codegen.output_lines(outputs, dict(zip(nz, reduced)), pr)) + "\n"


def generate_scalar_source(name: str, args: list[tuple[str, list]], exprs: list, params: list) -> str:
    """Print a one-point function on Python floats (``math``) returning ``tuple(exprs)``, with CSE.

    Each argument is a sequence whose item ``i`` is ``sym[i]`` (pass ``array.tolist()``).
    """
    pr = PythonCodePrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})
    reps, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_c"))
    lines = _preamble(pr, name, args, params, reps)
    lines.append(f"    return ({', '.join(pr.doprint(e) for e in reduced)},)")
    return "\n".join(lines) + "\n"


def _compile(src: str, name: str) -> Callable:
    namespace = {"numpy": np, "math": math}
    exec(compile(src, f"<flexjoint generated {name}>", "exec"), namespace)  # our sympy-printed source only
    fn = namespace[name]
    fn.source = src
    return fn


def _flat(M: sp.Matrix) -> list:
    return list(M) if isinstance(M, sp.MatrixBase) else [M]


def _model_sources(n: int = 2, form: str | None = None) -> dict[str, str]:
    """Generate every kernel's source text from the derivation of an ``n``-joint arm.

    ``form``: "expanded" (the inverse of the inertia matrix written out; the default up to two joints)
    or "named" (kept as named quantities and differentiated along the program, :mod:`codegen`; the
    default beyond).  Both give the same functions, to rounding.
    """
    form = form or ("expanded" if n <= EXPANDED_MAX_JOINTS else "named")
    if form == "named":
        return _named_sources(n)
    der = derive(n)
    params = [der.params[name] for name in param_names(n)]
    nj = n
    src = {}
    for label, m in (("flex", None), ("rigid", der.rigid)):
        if m is None:
            x, psi, u, f, cost = der.x, der.psi, der.u, der.f, der.costate_rhs
            u_star, u_up, u_lo = der.u_star, der.u_upper, der.u_lower
        else:
            x, psi, u, f, cost = m["x"], m["psi"], m["u"], m["f"], m["costate_rhs"]
            u_star, u_up, u_lo = m["u_star"], m["u_upper"], m["u_lower"]
        Y = sp.Matrix(list(x) + list(psi))
        n = Y.shape[0]
        F = sp.Matrix(list(f) + list(cost))
        src[f"{label}_rhs"] = generate_source(f"{label}_rhs", [("Y", list(Y)), ("u", list(u))],
                                              [((n,), _flat(F))], params)
        src[f"{label}_rhs_scalar"] = generate_scalar_source(f"{label}_rhs_scalar", [("Y", list(Y)), ("u", list(u))],
                                                            _flat(F), params)
        src[f"{label}_jac"] = generate_source(
            f"{label}_jac", [("Y", list(Y)), ("u", list(u))],
            [((n, n), _flat(F.jacobian(Y))), ((n, nj), _flat(F.jacobian(u)))], params)
        for kind in ("constant", "speed"):
            outs = [((nj,), _flat(u_star)), ((nj, n), _flat(u_star.jacobian(Y))),
                    ((nj,), _flat(u_lo[kind])), ((nj,), _flat(u_up[kind])),
                    ((nj, n), _flat(u_lo[kind].jacobian(Y))), ((nj, n), _flat(u_up[kind].jacobian(Y)))]
            src[f"{label}_control_{kind}"] = generate_source(f"{label}_control_{kind}", [("Y", list(Y))], outs, params)
        G = der.G if m is None else m["G"]
        src[f"{label}_gravity"] = generate_source(f"{label}_gravity", [("Y", list(Y))], [((nj,), _flat(G))], params)
        src[f"{label}_dfdp"] = generate_source(f"{label}_dfdp", [("Y", list(Y)), ("u", list(u))],
                                               [((n // 2,), _flat(f.diff(der.params["mp"])))], params)
        # ∂H/∂u and its partial derivatives: the costate correction on a state-dependent bound
        Hm = der.H if m is None else m["H"]
        dHdu = sp.Matrix([sp.diff(Hm, ui) for ui in u])
        src[f"{label}_dHdu"] = generate_source(
            f"{label}_dHdu", [("Y", list(Y)), ("u", list(u))],
            [((nj,), _flat(dHdu)), ((nj, n), _flat(dHdu.jacobian(Y))), ((nj, nj), _flat(dHdu.jacobian(u)))], params)
        ml = der.maxload["flexible" if m is None else "rigid"]
        for kind in ("constant", "speed"):
            prob = ml[kind]
            Yml = sp.Matrix(prob["Y"])
            nml = Yml.shape[0]
            name = f"{label}_maxload_{kind}"
            src[name + "_rhs"] = generate_source(name + "_rhs", [("Y", list(Yml))], [((nml,), _flat(prob["F"]))],
                                                 params + [ml["eps"]])
            src[name + "_jac"] = generate_source(
                name + "_jac", [("Y", list(Yml))],
                [((nml, nml), _flat(prob["F"].jacobian(Yml))), ((nml, 1), _flat(prob["dF_dp"]))], params + [ml["eps"]])
            src[name + "_torque"] = generate_source(name + "_torque", [("Y", list(Yml))], [((nj,), _flat(prob["u"]))],
                                                    params + [ml["eps"]])
    return src


def _named_sources(n: int) -> dict[str, str]:
    """Every kernel's source for the named form (see :func:`_model_sources`): the same functions and
    signatures, printed from programs of named quantities with forward-mode derivatives."""
    der = derive(n)
    params = [der.params[name] for name in param_names(n)]
    vec, sca = _Printer({"fully_qualified_modules": True, "allow_unknown_functions": False}), \
        PythonCodePrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})
    mp = der.params["mp"]
    src = {}
    for label, m in (("flex", None), ("rigid", der.rigid)):
        if m is None:
            model, x, psi, u, G = der.named, der.x, der.psi, der.u, der.G
            u_up, u_lo = der.u_upper, der.u_lower
        else:
            model, x, psi, u, G = m["named"], m["x"], m["psi"], m["u"], m["G"]
            u_up, u_lo = m["u_upper"], m["u_lower"]
        defs = model["defs"]
        Y = list(x) + list(psi)
        N = len(Y)
        F = list(model["f"]) + list(model["costate_rhs"])
        args = [("Y", Y), ("u", list(u))]

        def prog(name, args_, outputs, variables=(), extra=(), scalar=False, defs_=defs, params_=params):
            src[name] = codegen.program_source(name, args_, params_, list(defs_) + list(extra), outputs,
                                               printer=sca if scalar else vec, scalar=scalar)

        prog(f"{label}_rhs", args, [((N,), F)])
        prog(f"{label}_rhs_scalar", args, [((N,), F)], scalar=True)
        program, dmap = codegen.forward_derivatives(codegen.prune(defs, F), Y + list(u))
        defined = {s_ for s_, _ in program}
        d = lambda e, v, dm=dmap, df=defined: codegen.total_derivative(codegen.as_expr(e), v, df, dm)  # noqa: E731
        prog(f"{label}_jac", args, [((N, N), [d(Fi, v) for Fi in F for v in Y]),
                                     ((N, n), [d(Fi, v) for Fi in F for v in u])], defs_=program)
        u_star = list(model["u_star"])
        cprog, cmap = codegen.forward_derivatives(codegen.prune(defs, u_star), Y)
        cdef = {s_ for s_, _ in cprog}
        for kind in ("constant", "speed"):
            lo, hi = list(u_lo[kind]), list(u_up[kind])
            outs = [((n,), u_star),
                    ((n, N), [codegen.total_derivative(e, v, cdef, cmap) for e in u_star for v in Y]),
                    ((n,), lo), ((n,), hi),
                    ((n, N), [sp.diff(e, v) for e in lo for v in Y]), ((n, N), [sp.diff(e, v) for e in hi for v in Y])]
            prog(f"{label}_control_{kind}", [("Y", Y)], outs, defs_=cprog)
        prog(f"{label}_gravity", [("Y", Y)], [((n,), list(G))], defs_=())
        f = list(model["f"])
        pprog, pmap = codegen.forward_derivatives(codegen.prune(defs, f), [mp])
        pdef = {s_ for s_, _ in pprog}
        prog(f"{label}_dfdp", args, [((N // 2,), [codegen.total_derivative(codegen.as_expr(e), mp, pdef, pmap) for e in f])],
             defs_=pprog)
        dHdu = list(model["dHdu"])
        hprog, hmap = codegen.forward_derivatives(codegen.prune(defs, dHdu), Y + list(u))
        hdef = {s_ for s_, _ in hprog}
        prog(f"{label}_dHdu", args, [((n,), dHdu),
                                      ((n, N), [codegen.total_derivative(e, v, hdef, hmap) for e in dHdu for v in Y]),
                                      ((n, n), [codegen.total_derivative(e, v, hdef, hmap) for e in dHdu for v in u])],
             defs_=hprog)
        ml = der.named_maxload["flexible" if m is None else "rigid"]
        for kind in ("constant", "speed"):
            prob = ml[kind]
            Yml, Fml = list(prob["Y"]), list(prob["F"])
            mprog, mmap = codegen.forward_derivatives(codegen.prune(prob["defs"], Fml), Yml + [mp])
            mdef = {s_ for s_, _ in mprog}
            name = f"{label}_maxload_{kind}"
            pe = params + [ml["eps"]]
            prog(name + "_rhs", [("Y", Yml)], [((len(Yml),), Fml)], defs_=prob["defs"], params_=pe)
            prog(name + "_jac", [("Y", Yml)],
                 [((len(Yml), len(Yml)), [codegen.total_derivative(e, v, mdef, mmap) for e in Fml for v in Yml]),
                  ((len(Yml), 1), [codegen.total_derivative(e, mp, mdef, mmap) for e in Fml])],
                 defs_=mprog, params_=pe)
            prog(name + "_torque", [("Y", Yml)], [((n,), list(prob["u"]))], defs_=prob["defs"], params_=pe)
    return src


def _cache_dir() -> Path:
    # The cached text is compiled, so it lives in the user's own cache folder, not a shared /tmp.
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "flexjoint"
    return Path(os.environ.get("FLEXJOINT_CACHE", base))


def _source_key(n: int = 2, form: str | None = None) -> str:
    """Hash of what determines the generated source (n, the form, derivation, codegen, this module, sympy)."""
    form = form or ("expanded" if n <= EXPANDED_MAX_JOINTS else "named")
    h = hashlib.sha256(f"{sp.__version__}|{n}|{form}".encode())
    for mod in ("derivation.py", "codegen.py", "kernels.py", "layout.py", "bounds.py"):
        h.update((Path(__file__).parent / mod).read_bytes())
    return h.hexdigest()[:16]


def _trusted(path: Path) -> bool:
    """The file and its folder belong to this user and are writable by nobody else."""
    for p in (path, path.parent):
        st = os.stat(p)
        if st.st_uid != os.getuid() or st.st_mode & 0o022:
            return False
    return True


def _load_sources(n: int = 2, form: str | None = None) -> dict[str, str]:
    """Generated sources, from the on-disk cache when its key matches (derivation takes seconds)."""
    # The cached text is compiled and run (``_compile``), so it is read only from a file that this
    # user wrote and nobody else can change; anything else is derived afresh (and not trusted).
    # JSON, not pickle: reading the file itself never runs code.
    form = form or ("expanded" if n <= EXPANDED_MAX_JOINTS else "named")
    path = _cache_dir() / f"kernels-n{n}-{_source_key(n, form)}.json"
    try:
        if _trusted(path):
            with open(path, encoding="utf-8") as fh:
                data = json.load(fh)
            if isinstance(data, dict) and all(isinstance(v, str) for v in data.values()):
                return data
    except (OSError, ValueError):
        pass
    src = _model_sources(n, form)
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent, delete=False) as fh:
            json.dump(src, fh)
        os.replace(fh.name, path)
    except OSError:
        pass  # a read-only cache folder only costs the derivation time next start
    return src


@dataclass(frozen=True)
class Kernels:
    """Compiled kernels of one model (flexible or rigid); see the module docstring for signatures."""

    n: int
    rhs: Callable
    rhs_scalar: Callable  # one point, Python floats in and out
    jac: Callable
    control: dict  # bound kind -> kernel
    gravity: Callable  # G(q) of eq. 27, (2, m)
    dfdp: Callable  # ∂f/∂mp at fixed torques, (n/2, m)
    dHdu: Callable  # (∂H/∂u (2,m), ∂²H/∂u∂Y (2,n,m), ∂²H/∂u² (2,2,m))
    maxload: dict  # bound kind -> {"rhs", "jac", "torque"} of the regularised maximum-payload problem


def kernels(n: int = 2, form: str | None = None) -> dict[str, Kernels]:
    """``{"flex": Kernels, "rigid": Kernels}`` of an ``n``-joint arm, compiled once per process
    (the source from the on-disk cache, per n; see :func:`_model_sources` for ``form``)."""
    return _kernels(int(n), form or ("expanded" if n <= EXPANDED_MAX_JOINTS else "named"))


@lru_cache(maxsize=None)
def _kernels(n: int, form: str) -> dict[str, Kernels]:
    src = _load_sources(n, form)
    out = {}
    for label, size in (("flex", 8 * n), ("rigid", 4 * n)):
        out[label] = Kernels(
            n=size,
            rhs=_compile(src[f"{label}_rhs"], f"{label}_rhs"),
            rhs_scalar=_compile(src[f"{label}_rhs_scalar"], f"{label}_rhs_scalar"),
            jac=_compile(src[f"{label}_jac"], f"{label}_jac"),
            control={k: _compile(src[f"{label}_control_{k}"], f"{label}_control_{k}") for k in ("constant", "speed")},
            gravity=_compile(src[f"{label}_gravity"], f"{label}_gravity"),
            dfdp=_compile(src[f"{label}_dfdp"], f"{label}_dfdp"),
            dHdu=_compile(src[f"{label}_dHdu"], f"{label}_dHdu"),
            maxload={k: {part: _compile(src[f"{label}_maxload_{k}_{part}"], f"{label}_maxload_{k}_{part}")
                         for part in ("rhs", "jac", "torque")} for k in ("constant", "speed")},
        )
    return out


@lru_cache(maxsize=256)
def param_vector(scenario) -> tuple[float, ...]:
    """Flatten a scenario into the kernels' parameter tuple (:func:`param_names` of its ``n``).

    The scenario alone decides it (vary it with ``scenario.replace``); a scenario is frozen and
    hashable, so the tuple is built once per scenario and then read from this cache.
    """
    s = scenario
    vals = {"mp": s.payload, "g": s.g}
    for base, values in (("L", s.L), ("m", s.m), ("I", s.I), ("Lc", s.Lc), ("J", s.J), ("k", s.k), ("r", s.R),
                         ("tau", s.tau_s), ("om", s.omega_s), ("w", s.state_weights)):
        vals.update({f"{base}{i + 1}": v for i, v in enumerate(values)})
    return tuple(float(vals[name]) for name in param_names(s.n))


def saturate(u_star, lower, upper):
    """Clip the unconstrained control to its bounds (eq. 22/35); returns ``(u, low_active, high_active)``."""
    lo_act = u_star <= lower
    hi_act = u_star >= upper
    u = np.where(lo_act, lower, np.where(hi_act, upper, u_star))
    return u, lo_act, hi_act


def total_jacobian(dF_dY, dF_du, du_dY):
    """Total Jacobian ``dF/dY = ∂F/∂Y + ∂F/∂u · du/dY`` for arrays ``(n,n,m)``, ``(n,j,m)``, ``(j,n,m)``
    (``j`` torques).

    A torque depends on few unknowns (the optimal law on one or two costates, a bound on one motor
    speed), so each torque's term is added only on the columns where ``du_dY`` is nonzero at some
    node — the same sums as on every column, without adding the zeros.
    """
    out = dF_dY.copy()
    for a in range(dF_du.shape[1]):  # a few torques: plain broadcasting beats a generic einsum here
        cols = np.flatnonzero(np.any(du_dY[a] != 0, axis=1))
        if cols.size == du_dY.shape[1]:
            out += dF_du[:, a, None, :] * du_dY[a, None, :, :]
        elif cols.size:
            out[:, cols, :] += dF_du[:, a, None, :] * du_dY[a][None, cols, :]
    return out
