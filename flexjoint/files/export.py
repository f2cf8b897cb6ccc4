"""Files to download: charts as PNG / SVG, tables as CSV, scenarios as TOML, the derivation
as a LaTeX document.

Charts are rendered on the server with ``vl_convert`` (no browser involved), from the
Vega-Lite JSON of an Altair chart.  A chart whose width follows its container
(``width="container"``) gets a fixed pixel width first, since a file has no container.
Rendered bytes are kept in a small bounded cache keyed by the chart's JSON, so clicking a
download button twice renders once.

Nothing here imports Streamlit.
"""
from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, is_dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from flexjoint.files.presets import scenario_to_toml

__all__ = [
    "EXPORT_WIDTH",
    "chart_spec",
    "chart_png",
    "chart_svg",
    "table_csv",
    "solution_csv",
    "records_csv",
    "scenario_toml",
    "derivation_tex",
    "aligned_lines",
    "latex_lines",
    "display_lines",
    "DISPLAY_WIDTH",
    "aligned",
    "tex_text",
]

#: Pixel width given to charts that follow their container on screen.
EXPORT_WIDTH = 760
_CACHE_SIZE = 64


def _fix_widths(node: Any, width: int) -> Any:
    """Replace every ``"width": "container"`` in a Vega-Lite spec by ``width`` pixels."""
    if isinstance(node, dict):
        return {k: (width if k == "width" and v == "container" else _fix_widths(v, width))
                for k, v in node.items()}
    if isinstance(node, list):
        return [_fix_widths(v, width) for v in node]
    return node


def chart_spec(chart: Any, width: int = EXPORT_WIDTH) -> str:
    """Vega-Lite JSON of an Altair chart (or of a spec dict / JSON text) with pixel widths only."""
    if isinstance(chart, str):
        spec = json.loads(chart)
    else:
        spec = chart if isinstance(chart, dict) else chart.to_dict()
    return json.dumps(_fix_widths(spec, int(width)), sort_keys=True)


def _vl_version(spec: str) -> str | None:
    """The Vega-Lite version named by the spec's ``$schema`` (e.g. ``"6.4"``), if any."""
    schema = json.loads(spec).get("$schema", "")
    parts = schema.rsplit("/", 1)[-1].removeprefix("v").split(".")
    if len(parts) >= 2 and parts[0].isdigit() and parts[1].isdigit():
        return f"{parts[0]}.{parts[1]}"
    return None


def _convert_kwargs(spec: str) -> dict[str, Any]:
    import vl_convert as vlc
    version = _vl_version(spec)
    known = vlc.get_vegalite_versions()
    if version in known:
        return {"vl_version": version}
    return {}


@lru_cache(maxsize=_CACHE_SIZE)
def _png(spec: str, scale: float) -> bytes:
    import vl_convert as vlc
    return vlc.vegalite_to_png(vl_spec=spec, scale=scale, **_convert_kwargs(spec))


@lru_cache(maxsize=_CACHE_SIZE)
def _svg(spec: str) -> str:
    import vl_convert as vlc
    return vlc.vegalite_to_svg(vl_spec=spec, **_convert_kwargs(spec))


def chart_png(chart: Any, scale: float = 2.0, width: int = EXPORT_WIDTH) -> bytes:
    """PNG bytes of a chart, rendered server-side (``scale`` 2 = sharp on a projector)."""
    return _png(chart_spec(chart, width), float(scale))


def chart_svg(chart: Any, width: int = EXPORT_WIDTH) -> bytes:
    """SVG of a chart as UTF-8 bytes, rendered server-side."""
    return _svg(chart_spec(chart, width)).encode("utf-8")


def _cell(value: Any) -> Any:
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(value) else ("nan" if value != value else
                                                                ("inf" if value > 0 else "-inf"))
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (tuple, list, np.ndarray)):
        return " ".join(str(_cell(v)) for v in np.ravel(value))
    return value


def _csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> bytes:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(header))
    for row in rows:
        writer.writerow([_cell(v) for v in row])
    return buf.getvalue().encode("utf-8")


def table_csv(columns: Mapping[str, Any]) -> bytes:
    """CSV of a table given as named columns of equal length (e.g. ``Solution.table()``).

    Raises
    ------
    ValueError
        If the columns differ in length.
    """
    names = list(columns)
    data = [np.atleast_1d(np.asarray(columns[n])) for n in names]
    lengths = {len(c) for c in data}
    if len(lengths) > 1:
        raise ValueError(f"columns = {dict(zip(names, map(len, data)))} is not allowed: "
                         f"every column must have the same length")
    n = lengths.pop() if lengths else 0
    return _csv_text(names, ([c[i] for c in data] for i in range(n)))


def solution_csv(solution: Any) -> bytes:
    """Every time series of a solve as CSV (SI units, angles in rad): ``Solution.table()``."""
    return table_csv(solution.table())


def records_csv(records: Iterable[Any], columns: Sequence[str] | None = None) -> bytes:
    """CSV of a list of dataclasses or dicts (search steps, study points), one row each.

    Tuple fields (e.g. the two peak deflections) are split into ``name_1``, ``name_2``.
    """
    dicts = []
    for r in records:
        d = asdict(r) if is_dataclass(r) else dict(r)
        flat: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, (tuple, list, np.ndarray)) and 1 < np.size(v) <= 8:
                for i, item in enumerate(np.ravel(v)):
                    flat[f"{k}_{i + 1}"] = item
            elif isinstance(v, (str, int, float, bool, np.generic)) or v is None:
                flat[k] = v
        dicts.append(flat)
    if columns is None:
        columns = list(dict.fromkeys(k for d in dicts for k in d))
    return _csv_text(columns, ([d.get(c, "") for c in columns] for d in dicts))


def scenario_toml(scenario: Any) -> bytes:
    """The scenario as a preset file (the units header of :mod:`flexjoint.files.presets`), UTF-8."""
    return scenario_to_toml(scenario).encode("utf-8")


# --------------------------------------------------------------------------- LaTeX
_TEX_PREAMBLE = r"""\documentclass[10pt]{article}
\usepackage[a4paper,margin=1.5cm,landscape]{geometry}
\usepackage{amsmath,amssymb}
\allowdisplaybreaks
\setlength{\emergencystretch}{3em}
\title{%(title)s}
\author{Flexjoint}
\date{}
\begin{document}
\maketitle
\noindent %(intro)s

"""

_TEX_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}"}
# characters of the titles that plain pdflatex cannot typeset from UTF-8 input
_TEX_UNICODE = {"−": "-", "∂": r"$\partial$", "→": r"$\to$", "∞": r"$\infty$", "ψ": r"$\psi$",
                "θ": r"$\theta$", "≤": r"$\le$", "≥": r"$\ge$", "–": "--", "—": "---",
                "·": r"$\cdot$", "’": "'", "²": r"$^2$", "Δ": r"$\Delta$", "δ": r"$\delta$",
                "ν": r"$\nu$", "⁻": r"$^{-}$", "¹": r"$^{1}$"}


def tex_text(text: str) -> str:
    """Escape plain text for LaTeX (TeX specials and the Unicode symbols of the titles).

    Text between ``$`` signs is left alone only when it comes from this module; user text
    is always escaped.
    """
    out = []
    for ch in str(text):
        if ch in _TEX_ESCAPES:
            out.append(_TEX_ESCAPES[ch])
        elif ch in _TEX_UNICODE:
            out.append(_TEX_UNICODE[ch])
        elif ord(ch) < 32:
            out.append(" ")
        elif ord(ch) > 126:
            out.append("?")
        else:
            out.append(ch)
    return "".join(out)


def _title_tex(title: str) -> str:
    """A derivation row title: may contain inline TeX like ``D(q_1)\\ddot q_1``."""
    if "\\" in title or "_" in title:
        head, sep, formula = title.partition(": ")
        if sep:
            return f"{tex_text(head)}: ${formula}$"
        return f"${title}$"
    return tex_text(title)


_SECTION_NAMES = {
    "energies": "Energies",
    "2": "Equations of motion (eq. 2)",
    "26": "State variables (eq. 26)",
    "29": "State space (eq. 29)",
    "31": "Running cost (eq. 31)",
    "32": "Hamiltonian (eq. 32)",
    "33-exact": "Costate equations: exact and as printed (eq. 33)",
    "34": "Optimal control (eq. 34)",
    "36": "Torque bounds (eq. 36)",
    "22": "Torque bounds (eq. 22)",
    "35": "Saturation (eq. 35)",
    "rigid": "The rigid arm",
}


def derivation_tex(rows: Sequence[tuple[str, str, str]], *, gravity: bool, bounds: str,
                   differs: Mapping[int, bool] | None = None, n: int = 2) -> str:
    """A complete LaTeX document of the derivation rows ``(eq, title, latex)``.

    Parameters
    ----------
    rows : from :meth:`flexjoint.model.derivation.Derivation.equations`.
    gravity, bounds : the options the rows were made with (named in the introduction).
    differs : costate index 9..16 -> whether the exact line differs from the printed eq. 33.
    n : the number of joints of the arm the rows are of (the paper's two by default; eq. 33 is
        printed, and compared, for two joints only).

    Long expressions are broken over the lines of an ``align*`` (:func:`display_lines`), never
    scaled down, so that the document compiles with plain ``pdflatex`` (amsmath, amssymb,
    geometry), every line is typeset at the text's size and nothing runs off the page.
    """
    differs = dict(differs or {})
    arm = "two-link" if n == 2 else f"{n}-link"
    speeds = ", ".join(f"$x_{2 * i + 2}$" for i in range(n))  # x2 … x8: one digit
    intro = tex_text(
        f"Symbolic derivation (sympy) of the {arm} flexible-joint arm and of the "
        "necessary conditions of the optimal-control problem, numbered as in M. Salehi, "
        "A. Nikoobin, \"Optimal trajectory planning of flexible joint manipulator: maximum "
        "load carrying capacity - minimum vibration\". ") + (
        "Gravity included. " if gravity else "Horizontal plane: $g = 0$. ") + (
        f"Speed-dependent torque bounds (eq.~36, on the motor speeds {speeds})."
        if bounds == "speed" else r"Constant torque bounds $\pm\tau_s$ (eq.~22).")
    out = [_TEX_PREAMBLE % {"title": "Flexjoint: model derivation", "intro": intro}]
    section = None
    from flexjoint.model.derivation import tex_rows  # sympy: imported only when a document is written

    for eq, title, latex in tex_rows(rows):
        name = _SECTION_NAMES.get("33-exact" if eq.startswith("33") else eq, f"Equation {eq}")
        if eq.startswith("33") and n != 2:
            name = "Costate equations: exact"  # eq. 33 is printed for two joints only
        if name != section:
            out.append(f"\\section*{{{tex_text(name)}}}\n")
            section = name
        note = ""
        if eq.startswith("33"):
            idx = _costate_index(title)
            if idx is not None and idx in differs:
                if eq == "33-printed":
                    note = (" \\textbf{(differs from the exact line)}" if differs[idx]
                            else " (agrees with the exact line)")
        out.append(f"\\paragraph{{{_title_tex(title)}}}{note}\n")
        out.append(_display(latex))
    out.append("\\end{document}\n")
    return "".join(out)


def _costate_index(title: str) -> int | None:
    for word in title.replace("=", " ").split():
        if word.startswith("x") and word[1:].isdigit() and 9 <= int(word[1:]) <= 16:
            return int(word[1:])
    return None


_BREAK_EVERY = 220  # characters of LaTeX per displayed line, roughly


def latex_lines(latex: str, width: int = _BREAK_EVERY) -> list[str]:
    """Split a long expression into lines of about ``width`` characters of LaTeX.

    Breaks only before a ``+`` or ``-`` at the top level (outside braces and
    ``\\left … \\right``), so that every line is valid LaTeX on its own.
    """
    lines, current = [], ""
    for piece in _split_top_level(latex):
        if current and len(current) + len(piece) > width:
            lines.append(current)
            current = piece
        else:
            current += piece
    if current:
        lines.append(current)
    return lines


def aligned(latex: str, width: int = 160) -> str:
    """A long expression as a KaTeX / LaTeX ``aligned`` block of broken lines."""
    lines = latex_lines(latex, width)
    return latex if len(lines) <= 1 else _aligned_block([lines])


def aligned_lines(expressions, width: int = 160) -> str:
    """Several expressions as one left-aligned ``aligned`` block, one per line, each long one
    broken at top-level ``+`` / ``−`` into indented continuation lines."""
    return _aligned_block([latex_lines(latex, width) for latex in expressions])


def _aligned_block(broken) -> str:
    """``aligned`` block of expressions given as their broken lines (continuations indented)."""
    out = [("&" if i == 0 else r"&\quad ") + part for lines in broken for i, part in enumerate(lines)]
    return r"\begin{aligned}" + r"\\ ".join(out) + r"\end{aligned}"


#: Characters of LaTeX source on one line of the LaTeX document (landscape A4 at 10 pt: ~150 symbols).
DISPLAY_WIDTH = 200
_INDENT = r"\quad "
# \left / \right delimiters and the fixed-size ones that may stand on different lines of an align
_OPEN = {"(": r"\Bigl(", "[": r"\Bigl[", r"\{": r"\Bigl\{", "|": r"\Bigl|", ".": ""}
_CLOSE = {")": r"\Bigr)", "]": r"\Bigr]", r"\}": r"\Bigr\}", "|": r"\Bigr|", ".": ""}


def display_lines(latex: str, width: int = DISPLAY_WIDTH) -> list[str]:
    """One expression as the lines of a display, each at most ``width`` characters of LaTeX where
    the expression allows it (a line is longer only when it is one symbol, or one product of
    symbols, that long).

    A sum is broken before its top-level ``+`` / ``-`` (:func:`latex_lines`); a term still too long
    is opened at its longest top-level group — ``\\frac{N}{D}`` becomes ``\\frac{1}{D}\\Bigl( N \\Bigr)``
    (or ``\\Bigl( N \\Bigr) \\Big/ \\Bigl( D \\Bigr)`` when D is long too), ``\\left( X \\right)``
    becomes ``\\Bigl( X \\Bigr)`` — and what is inside is broken the same way, one ``\\quad``
    further in. A matrix keeps its cells, each long cell an ``aligned`` block of broken lines.
    Every line is valid LaTeX on its own within an ``align*`` row (the ``\\Bigl`` / ``\\Bigr``
    delimiters need no partner on the same line).
    """
    return [_INDENT * level + text for level, text in _break(latex.strip(), int(width), 0)]


def _break(latex: str, width: int, level: int) -> list[tuple[int, str]]:
    room = max(width - len(_INDENT) * level, width // 3)
    out = []
    for line in latex_lines(latex, room):
        opened = _open_group(line.strip(), width, level) if len(line) > room else None
        out = _joined(out, opened if opened is not None else [(level, line.strip())], width)
    return out


def _open_group(text: str, width: int, level: int) -> list[tuple[int, str]] | None:
    """``text`` opened at its longest top-level group (see :func:`display_lines`); None if it has none."""
    groups = _top_level_groups(text)
    if not groups:
        return None
    start, end, kind, parts = max(groups, key=lambda g: g[1] - g[0])
    head, tail = text[:start], text[end:]
    if kind == "matrix":  # one line, its long cells broken inside: \left[ … \right] stay together
        opening, body, closing = parts
        return [(level, head + r"\left" + opening + _matrix(body, width) + r"\right" + closing + tail)]
    if kind == "frac":
        num, den = parts
        if len(den) <= width // 2:
            inner = [(head + r"\frac{1}{" + den + r"}\Bigl(", num, r"\Bigr)")]
        else:
            inner = [(head + r"\Bigl(", num, r"\Bigr) \Big/"), (r"\Bigl(", den, r"\Bigr)")]
    else:
        opening, body, closing = parts
        inner = [(head + _OPEN[opening], body, _CLOSE[closing])]
    out = []
    for i, (before, body, after) in enumerate(inner):
        lines = _break(body, width, level + 1)
        if before.strip():
            lines = _joined(_break(before, width, level), lines, width)
        out += lines
        if i + 1 < len(inner):
            out = _joined(out, [(level + 1, after)], width)
    end = inner[-1][2] + tail
    return _joined(out, _break(end, width, level), width) if end.strip() else out


def _joined(first: list, second: list, width: int) -> list:
    """``first`` then ``second``, the last line of one and the first of the other as one line when
    it fits (an opening delimiter and its first term, a last term and its closing delimiter)."""
    if first and second:
        (level, a), (_, b) = first[-1], second[0]
        if len(_INDENT) * level + len(a) + 1 + len(b) <= width:
            return first[:-1] + [(level, f"{a} {b}")] + second[1:]
    return first + second


def _matrix(latex: str, width: int) -> str:
    """A ``matrix`` environment whose long cells are ``aligned`` blocks of broken lines."""
    body = latex[len(r"\begin{matrix}"):-len(r"\end{matrix}")]
    rows = [_split_at(row, "&") for row in _split_at(body, r"\\")]
    cols = max(len(r) for r in rows)
    cell_width = max(width // cols - 10, 40)

    def cell(text):
        lines = display_lines(text, cell_width)
        return text if len(lines) <= 1 else r"\begin{aligned}&" + r"\\&".join(lines) + r"\end{aligned}"

    return r"\begin{matrix}" + r"\\".join(" & ".join(cell(c) for c in r) for r in rows) + r"\end{matrix}"


def _top_level_groups(text: str) -> list[tuple[int, int, str, tuple]]:
    """The groups of ``text`` outside every brace: ``\\frac{N}{D}`` (kind "frac", parts (N, D)),
    ``\\left( X \\right)`` (kind "left", parts (opening, X, closing)), and a ``\\left[`` bracket
    around one ``matrix`` (kind "matrix", parts (opening, the environment, closing)); (start, end,
    kind, parts) each."""
    groups, i, depth = [], 0, 0
    while i < len(text):
        if text.startswith(r"\frac{", i) and depth == 0:
            num_end = _closing_brace(text, i + 5)
            den_end = _closing_brace(text, num_end + 1) if text.startswith("{", num_end + 1) else -1
            if num_end > 0 and den_end > 0:
                groups.append((i, den_end + 1, "frac", (text[i + 6:num_end], text[num_end + 2:den_end])))
                i = den_end + 1
                continue
        if text.startswith(r"\left", i) and depth == 0:
            found = _left_group(text, i)
            if found is not None:
                end, opening, body, closing = found
                inner = body.strip()
                if inner.startswith(r"\begin{matrix}") and inner.endswith(r"\end{matrix}") \
                        and inner.count(r"\begin{matrix}") == 1:
                    groups.append((i, end, "matrix", (opening, inner, closing)))
                elif r"\begin{" not in body:
                    groups.append((i, end, "left", (opening, body, closing)))
                i = end
                continue
        ch = text[i]
        depth += ch == "{"
        depth -= ch == "}"
        i += 1
    return groups


def _delimiter(text: str, i: int) -> str:
    """The delimiter after ``\\left`` / ``\\right`` at ``i`` (one character or ``\\{`` ``\\}``)."""
    return text[i:i + 2] if text.startswith(("\\{", "\\}"), i) else text[i:i + 1]


def _left_group(text: str, i: int):
    """The ``\\left … \\right`` pair opening at ``i``: (end, opening, body, closing), or None."""
    opening = _delimiter(text, i + 5)
    if opening not in _OPEN:
        return None
    j, lr = i + 5 + len(opening), 1
    while j < len(text):
        if text.startswith(r"\left", j):
            lr += 1
            j += 5
        elif text.startswith(r"\right", j):
            lr -= 1
            if lr == 0:
                closing = _delimiter(text, j + 6)
                if closing not in _CLOSE:
                    return None
                return j + 6 + len(closing), opening, text[i + 5 + len(opening):j], closing
            j += 6
        else:
            j += 1
    return None


def _closing_brace(text: str, i: int) -> int:
    """The index of the ``}`` closing the ``{`` at ``i`` (-1 if there is none)."""
    depth = 0
    for j in range(i, len(text)):
        depth += text[j] == "{"
        depth -= text[j] == "}"
        if depth == 0:
            return j
    return -1


def _split_at(text: str, sep: str) -> list[str]:
    """``text`` split at ``sep`` outside braces and nested environments."""
    parts, start, depth, env, i = [], 0, 0, 0, 0
    while i < len(text):
        if text.startswith(r"\begin{", i):
            env += 1
        elif text.startswith(r"\end{", i):
            env -= 1
        elif text.startswith(sep, i) and depth == 0 and env == 0:
            parts.append(text[start:i])
            i = start = i + len(sep)
            continue
        depth += text[i] == "{"
        depth -= text[i] == "}"
        i += 1
    return parts + [text[start:]]


def _display(latex: str) -> str:
    """A display of one expression: the lines of :func:`display_lines` in an ``align*``, each
    left-aligned, continuations indented."""
    body = "\\\\\n".join("& " + line for line in display_lines(latex))
    return f"\\begin{{align*}}\n{body}\n\\end{{align*}}\n"


def _split_top_level(latex: str) -> list[str]:
    """Split before every ``+`` / ``-`` at brace depth 0 and outside ``\\left…\\right``."""
    pieces, start, depth, lr = [], 0, 0, 0
    i = 0
    while i < len(latex):
        ch = latex[i]
        if latex.startswith("\\left", i):
            lr += 1
            i += 5
            continue
        if latex.startswith("\\right", i):
            lr -= 1
            i += 6
            continue
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif ch in "+-" and depth == 0 and lr == 0 and i > start:
            prev = latex[i - 1]
            if prev not in "=({[^_," and not latex[:i].rstrip().endswith("="):
                pieces.append(latex[start:i])
                start = i
        i += 1
    pieces.append(latex[start:])
    return pieces
