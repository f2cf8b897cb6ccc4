"""Straight-line programs of named quantities: forward-mode derivatives and printed source.

The kernels of arms with more than two joints keep the inverse of the inertia matrix as named
quantities (:func:`flexjoint.model.derivation._named_model`): a program is an ordered list of
definitions ``symbol = expression``, each expression in the inputs (states, costates, torques,
parameters) and the symbols defined before it, followed by the outputs.  Nothing is expanded, so
the expressions stay small for any number of joints.

* :func:`forward_derivatives` differentiates such a program by the chain rule along its
  definitions (forward mode on the expression graph): ``ds/dv = ∂e/∂v + Σ_t ∂e/∂t · dt/dv`` for
  each definition ``s = e`` and variable ``v``; structurally zero derivatives are never formed.
* :func:`program_source` prints a program as vectorised NumPy (or one-point ``math``) source: one
  common sub-expression elimination over every definition and output, then the assignments in an
  order that respects their dependencies.  Each NumPy operation on node arrays costs about a
  microsecond whatever its size, so the printed code keeps their number small: sums of products
  share their common factors (:func:`factor_sums`, ``a·b + a·c → a·(b + c)``), and in a product or
  a sum the scalar part (parameters, and definitions in parameters alone) is computed first, on
  Python floats, then applied to the arrays once (``L1*L3*x*mp`` is printed ``(L1*L3*mp)*x``).

The printed text is our own, from sympy — never user input (see :mod:`flexjoint.model.kernels`).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp
from sympy.printing.precedence import precedence

__all__ = ["forward_derivatives", "total_derivative", "prune", "program_source", "output_lines", "as_expr",
           "factor_sums"]


def as_expr(e):
    """A sympy expression of ``e`` (our own expressions, or the plain zero of a structurally zero entry)."""
    return e if isinstance(e, sp.Basic) else sp.Integer(e)


def prune(defs: Sequence[tuple], outputs: Sequence) -> list[tuple]:
    """The definitions that the outputs need, directly or through other definitions, in order."""
    index = {s: k for k, (s, _) in enumerate(defs)}
    need: set = set()
    stack = [s for e in outputs for s in as_expr(e).free_symbols if s in index]
    while stack:
        s = stack.pop()
        if s in need:
            continue
        need.add(s)
        stack.extend(t for t in defs[index[s]][1].free_symbols if t in index and t not in need)
    return [d for d in defs if d[0] in need]


def forward_derivatives(defs: Sequence[tuple], variables: Sequence) -> tuple[list[tuple], dict]:
    """Extend ``defs`` by the derivatives of every defined symbol by every variable.

    Returns ``(program, dmap)``: ``program`` the definitions with each derivative defined right after
    what it needs, ``dmap[(symbol, variable)]`` the symbol of ``d symbol / d variable`` (absent when
    it is zero).
    """
    defined = {s for s, _ in defs}
    dmap: dict = {}
    program: list[tuple] = []
    counter = 0
    for s, e in defs:
        program.append((s, e))
        deps = [t for t in e.free_symbols if t in defined]
        partial = {t: sp.diff(e, t) for t in deps}
        for v in variables:
            de = sp.diff(e, v) + sum((partial[t] * dmap[(t, v)] for t in deps if (t, v) in dmap), sp.S.Zero)
            if de != 0:
                ds = sp.Symbol(f"_d{counter}", real=True)
                counter += 1
                program.append((ds, de))
                dmap[(s, v)] = ds
    return program, dmap


def total_derivative(expr, variable, defined: set, dmap: dict):
    """``d expr / d variable`` through the defined symbols (see :func:`forward_derivatives`)."""
    deps = [t for t in expr.free_symbols if t in defined and (t, variable) in dmap]
    return sp.diff(expr, variable) + sum((sp.diff(expr, t) * dmap[(t, variable)] for t in deps), sp.S.Zero)


def _candidates(term) -> dict:
    """The factors of a product that :func:`factor_sums` may take out, in the product's order (numbers
    excluded: sympy spreads a number over a sum again)."""
    out = {}
    for f in sp.Mul.make_args(term):
        if f.is_Number:
            continue
        out[f.base if f.is_Pow and f.exp.is_Integer and f.exp > 1 else f] = None
    return out


def factor_sums(expr, memo: dict | None = None):
    """``expr`` with the common factors of its sums taken out, greedily (the factor shared by most
    terms first, then again inside and outside): the same value, fewer operations.

    ``memo`` (sub-expression -> result) lets a caller share the work between expressions: the
    expressions of one program share most of their sub-expressions."""
    if expr.is_Atom:
        return expr
    memo = {} if memo is None else memo
    done = memo.get(expr)
    if done is not None:
        return done
    args = [factor_sums(a, memo) for a in expr.args]
    out = expr.func(*args) if any(a is not b for a, b in zip(args, expr.args)) else expr
    out = _factor_terms(list(out.args)) if out.is_Add else out
    memo[expr] = out
    return out


def _factor_terms(terms: list):
    cands = [_candidates(t) for t in terms]
    counts: dict = {}
    for c in cands:
        for f in c:
            counts[f] = counts.get(f, 0) + 1
    top = max(counts.values(), default=0)
    if top < 2:
        return sp.Add(*terms)
    f = next(k for k, v in counts.items() if v == top)  # ties: the first found, so the output is reproducible
    inside = [t / f for t, c in zip(terms, cands) if f in c]
    rest = [t for t, c in zip(terms, cands) if f not in c]
    factored = f * _factor_terms(inside)
    return factored + _factor_terms(rest) if rest else factored


class _Grouping:
    """Printer mixin: in products and sums, the scalar part first (computed once on floats)."""

    scalars: frozenset = frozenset()

    def _scalar(self, e) -> bool:
        return e.free_symbols <= self.scalars

    def _print_Mul(self, expr):
        sc = [a for a in expr.args if self._scalar(a)]
        if not sc or len(sc) == len(expr.args) or (len(sc) == 1 and sc[0].is_Number):
            return super()._print_Mul(expr)
        arr = sp.Mul(*[a for a in expr.args if not self._scalar(a)])
        return f"({self._print(sp.Mul(*sc))})*{self.parenthesize(arr, precedence(expr))}"

    def _print_Add(self, expr, order=None):
        sc = [a for a in expr.args if self._scalar(a)]
        if not sc or len(sc) == len(expr.args):
            return super()._print_Add(expr, order=order)
        arr = sp.Add(*[a for a in expr.args if not self._scalar(a)])
        return f"({self._print(sp.Add(*sc))}) + {self._print(arr)}"


def grouping_printer(printer, scalars):
    """A printer like ``printer`` (an instance) whose products and sums print their scalar part
    (``scalars``: the symbols that are floats, not node arrays) first."""
    cls = type(f"Grouping{type(printer).__name__}", (_Grouping, type(printer)), {})
    out = cls(dict(printer._settings))
    out.scalars = frozenset(scalars)
    return out


def _ordered(nodes: dict) -> list:
    """The symbols of ``nodes`` (symbol -> expression) so that each comes after those it uses."""
    order, state = [], {}

    def visit(s):
        stack = [(s, iter(sorted((t for t in nodes[s].free_symbols if t in nodes), key=str)))]
        state[s] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                state[node] = 2
                order.append(node)
            elif state.get(child) is None:
                state[child] = 1
                stack.append((child, iter(sorted((t for t in nodes[child].free_symbols if t in nodes), key=str))))

    for s in nodes:
        if state.get(s) is None:
            visit(s)
    return order


def program_source(name: str, args: list[tuple[str, list]], params: list, defs: Sequence[tuple],
                   outputs: list[tuple[tuple, list]], printer=None, scalar: bool = False) -> str:
    """Print a program (definitions, then outputs) as one function.

    ``args`` and ``params`` as in :func:`flexjoint.model.kernels.generate_source`; ``outputs``
    ``[(shape, flat list of expressions)]``.  Vectorised over nodes (outputs get a trailing node
    axis, zero entries skipped) unless ``scalar``: then the function works on Python floats and
    returns the flat tuple of every output entry.
    """
    flat = [as_expr(e) for _, exprs in outputs for e in exprs]
    nz = [i for i, e in enumerate(flat) if e != 0] if not scalar else list(range(len(flat)))
    used = prune(defs, [flat[i] for i in nz])
    memo: dict = {}
    reps, reduced = sp.cse([factor_sums(e, memo) for _, e in used] + [factor_sums(flat[i], memo) for i in nz],
                           symbols=sp.numbered_symbols("_c"))
    nodes = {s: factor_sums(e, memo) for s, e in reps}
    nodes.update({s: factor_sums(r, memo) for (s, _), r in zip(used, reduced[: len(used)])})
    out_exprs = [factor_sums(e, memo) for e in reduced[len(used):]]
    floats = set(params)
    for s in _ordered(nodes):
        if nodes[s].free_symbols <= floats:
            floats.add(s)
    printer = grouping_printer(printer, floats)
    lines = [f"def {name}({', '.join(a for a, _ in args)}, p):"]
    lines.append(f"    ({', '.join(str(s) for s in params)},) = p")
    for a, syms in args:
        lines.append(f"    {', '.join(str(s) for s in syms)}, = {a}")
    if not scalar:
        lines.append(f"    _m = {args[0][0]}.shape[-1]")
    lines.extend(f"    {s} = {printer.doprint(nodes[s])}" for s in _ordered(nodes))
    if scalar:
        lines.append(f"    return ({', '.join(printer.doprint(e) for e in out_exprs)},)")
        return "\n".join(lines) + "\n"
    return "\n".join(lines + output_lines(outputs, dict(zip(nz, out_exprs)), printer)) + "\n"


def output_lines(outputs: list[tuple[tuple, list]], where: dict, printer) -> list[str]:
    """The source lines that fill and return the vectorised outputs: each output an array of its shape
    plus a node axis, its nonzero entries (``where``: flat index -> printed-ready expression) assigned."""
    lines, offset, outs = [], 0, []
    for k, (shape, exprs) in enumerate(outputs):
        lines.append(f"    _o{k} = numpy.zeros({tuple(shape) + ('_m',)})".replace("'_m'", "_m"))
        for j in range(len(exprs)):
            if offset + j in where:
                idx = np.unravel_index(j, shape)
                lines.append(f"    _o{k}[{', '.join(str(int(i)) for i in idx)}] = {printer.doprint(where[offset + j])}")
        offset += len(exprs)
        outs.append(f"_o{k}")
    lines.append(f"    return {', '.join(outs)}" + ("," if len(outs) == 1 else ""))
    return lines
