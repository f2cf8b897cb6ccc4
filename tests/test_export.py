"""Exports: charts to PNG / SVG server-side, tables to CSV, scenarios to TOML, the
derivation to a complete LaTeX document."""
from __future__ import annotations

import csv
import io
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from flexjoint.files import charts

from flexjoint.files import export
from flexjoint.status import Status
from flexjoint.studies.payload import SearchStep
from flexjoint.files.presets import load_preset, scenario_from_toml_bytes


@pytest.fixture(scope="module")
def base(solved):
    return solved("table1_base")


def test_png_and_svg_are_rendered_server_side(base):
    chart = charts.time_series(base, "deflection", 1)
    png = export.chart_png(chart)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(png[16:20], "big")
    assert width == 2 * export.EXPORT_WIDTH or width > export.EXPORT_WIDTH  # scale 2
    svg = export.chart_svg(chart).decode("utf-8")
    assert svg.lstrip().startswith("<svg") and "</svg>" in svg
    assert "x5 = θ1 − θ2 (deg)" in svg  # the axis title made it into the file


def test_container_width_becomes_pixels_everywhere(base):
    spec = json.loads(export.chart_spec(charts.torque(base, 2), width=640))
    assert spec["width"] == 640
    assert "container" not in json.dumps(spec)


def test_chart_given_as_json_text_or_dict(base):
    chart = charts.workspace(base)
    assert export.chart_png(chart.to_json())[:4] == b"\x89PNG"
    assert export.chart_svg(chart.to_dict())[:4] in (b"<svg", b"<?xm")


def test_solution_csv_columns_and_values(base):
    rows = list(csv.reader(io.StringIO(export.solution_csv(base).decode("utf-8"))))
    header = rows[0]
    for col in ["t"] + [f"x{i}" for i in range(1, 9)] + ["u1", "u2", "u1_lower", "u2_upper",
                                                         "theta1", "tip_x", "tip_y"]:
        assert col in header
    assert len(rows) == 1 + base.t.size
    x5 = np.array([float(r[header.index("x5")]) for r in rows[1:]])
    np.testing.assert_array_equal(x5, base.x[4])  # repr() round-trips floats exactly


def test_table_csv_refuses_ragged_columns():
    with pytest.raises(ValueError, match="columns"):
        export.table_csv({"a": [1, 2], "b": [1]})
    assert export.table_csv({"a": [1.5, float("nan")]}).decode() == "a\n1.5\nnan\n"


def test_records_csv_of_search_steps():
    steps = [SearchStep(index=0, payload=1.0, step=1.0, status=Status.CONVERGED, code=0,
                        message="ok, converged", end_error=1e-9, nodes=10, wall_time=0.5)]
    rows = list(csv.DictReader(io.StringIO(export.records_csv(steps).decode())))
    # converged is the status now: written as its word, not as "Status.CONVERGED"
    assert rows[0]["payload"] == "1.0" and rows[0]["status"] == "converged" and rows[0]["code"] == "0"
    assert rows[0]["message"] == "ok, converged"


def test_scenario_toml_round_trips():
    sc = load_preset("case41b_least_vibration")
    text = export.scenario_toml(sc)
    assert text.startswith(b"# Flexjoint scenario")
    assert scenario_from_toml_bytes(text) == sc


def test_latex_lines_break_only_at_top_level():
    latex = r"x = a + \frac{b + c}{d - e} - \left(f + g\right) + h"
    lines = export.latex_lines(latex, width=10)
    assert "".join(lines) == latex
    assert all(line.count("{") == line.count("}") for line in lines)
    assert all(line.count(r"\left") == line.count(r"\right") for line in lines)


def test_tex_text_escapes_specials():
    assert export.tex_text("50% of $x_1 & {y}#") == r"50\% of \$x\_1 \& \{y\}\#"


ROWS = [
    ("energies", "Kinetic energy of the motor rotors", r"T_m = \frac{J_1 \dot\theta_2^2}{2}"),
    ("2", "Link equations (Lagrange): D(q_1)\\ddot q_1 + C = 0", r"D = " + " + ".join(
        [r"\frac{a_%d}{b}" % i for i in range(60)])),
    ("33-exact", "Costate x10 = −∂H/∂x2 (exact)", r"\dot x_{10} = - x_{9} + w_2 x_2"),
    ("33-printed", "Costate x10 as printed in eq. 33", r"\dot x_{10} = - x_{9}"),
]


def test_derivation_tex_is_a_complete_document():
    tex = export.derivation_tex(ROWS, gravity=False, bounds="speed", differs={10: True})
    assert tex.startswith(r"\documentclass") and tex.rstrip().endswith(r"\end{document}")
    assert tex.count(r"\begin{document}") == 1
    assert r"\section*{Energies}" in tex and "Costate equations" in tex
    assert len(_display_lines(tex)) >= 4 + 4  # the long row over several lines, never scaled down
    assert not any(word in tex for word in SHRINKING)
    assert "differs from the exact line" in tex
    assert "$g = 0$" in tex
    assert tex.count("{") == tex.count("}")


def test_derivation_tex_files_compact_and_expanded_rows_under_their_equation(derivation):
    rows = derivation.equations(gravity=False, bounds="speed")
    assert {"29-named", "29-expanded"} <= {eq for eq, _, _ in rows}
    tex = export.derivation_tex(rows, gravity=False, bounds="speed")
    assert "Equation 29" not in tex and tex.count(r"\section*{State space (eq. 29)}") == 1


# what would shrink an expression to the page (and make the expanded forms unreadable)
SHRINKING = (r"\resizebox", r"\scalebox", r"\fitline", "graphicx", r"\small", r"\tiny", r"\footnotesize")
# what only structures a display line: left out when its length is measured
_STRUCTURE = re.compile(r"\\(?:begin|end)\{(?:aligned|matrix)\}|&|\\quad")


def _display_lines(tex):
    """Every typeset line of every display of a document: its ``align*`` rows, and inside them the
    lines of a matrix cell's ``aligned`` block, each without the markup that only structures it."""
    blocks = re.findall(r"\\begin\{align\*\}\n(.*?)\n\\end\{align\*\}", tex, re.S)
    assert blocks and tex.count(r"\begin{align*}") == len(blocks)
    return [_STRUCTURE.sub("", line).strip() for block in blocks for line in block.split("\\\\")]


def test_display_lines_open_a_long_term_and_keep_it_valid():
    """A product too long for a line is opened at its longest group, a fraction's numerator broken
    inside \\Bigl( … \\Bigr); every line keeps its braces and \\left … \\right pairs."""
    terms = " + ".join(f"a_{{{i}}} \\left(b_{{{i}}} + c\\right)" for i in range(20))
    latex = r"y = x_{1} - \frac{" + terms + r"}{d_{1} + d_{2}} + x_{2}"
    lines = export.display_lines(latex, width=80)
    assert len(lines) > 4 and all(len(line) <= 80 for line in lines)
    assert lines[0] == r"y = x_{1} - \frac{1}{d_{1} + d_{2}}\Bigl("
    assert all(line.startswith(r"\quad ") for line in lines[1:-1])  # the numerator, one step in
    assert all(line.count("{") == line.count("}") and line.count(r"\left") == line.count(r"\right")
               for line in lines)
    expected = r"y = x_{1} - \frac{1}{d_{1} + d_{2}}\Bigl(" + terms + r"\Bigr) + x_{2}"
    assert "".join(lines).replace(r"\quad", "").replace(" ", "") == expected.replace(" ", "")


def test_derivation_tex_breaks_the_expanded_forms_over_lines(derivation):
    """The paper's two joints with every expanded form (up to 12 000 characters of LaTeX each): every
    line of every display is at most DISPLAY_WIDTH characters, and nothing is scaled down (the
    document scaled lines of up to 5 900 characters to the page width, unreadably small)."""
    rows = derivation.equations(gravity=True, bounds="speed")
    assert max(len(latex) for _, _, latex in rows) > 10 * export.DISPLAY_WIDTH
    tex = export.derivation_tex(rows, gravity=True, bounds="speed")
    assert not any(word in tex for word in SHRINKING)
    lines = _display_lines(tex)
    assert max(len(line) for line in lines) <= export.DISPLAY_WIDTH, max(lines, key=len)
    assert len(lines) > 400


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex is not installed")
def test_derivation_tex_compiles(tmp_path, derivation):
    rows = derivation.equations(gravity=False, bounds="speed")
    (tmp_path / "d.tex").write_text(export.derivation_tex(rows, gravity=False, bounds="speed"))
    run = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "d.tex"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:]
    assert "Overfull \\hbox" not in (tmp_path / "d.log").read_text(errors="replace")


def test_solution_csv_columns_of_the_papers_arm_are_unchanged(base):
    header = export.solution_csv(base).decode("utf-8").splitlines()[0].split(",")
    states = [f"x{i}" for i in range(1, 9)]
    assert header == (["t"] + states + [f"costate_{x}" for x in states]
                      + ["u1", "u1_lower", "u1_upper", "u2", "u2_lower", "u2_upper",
                         "theta1", "theta3", "tip_x", "tip_y", "elbow_x", "elbow_y"])


@pytest.mark.parametrize("name, n", [("one_link_flexible", 1), ("three_link_flexible", 3)])
def test_solution_csv_has_columns_per_joint(solved, name, n):
    sol = solved(name)
    rows = list(csv.reader(io.StringIO(export.solution_csv(sol).decode("utf-8"))))
    header = rows[0]
    states = [f"x{i}" for i in range(1, 4 * n + 1)]
    torques = [c for j in range(1, n + 1) for c in (f"u{j}", f"u{j}_lower", f"u{j}_upper")]
    links = [f"theta{2 * j + 1}" for j in range(n)]
    ends = [c for j in range(2, n + 1) for c in (f"joint{j}_x", f"joint{j}_y")]
    assert header == ["t"] + states + [f"costate_{x}" for x in states] + torques + links + ["tip_x", "tip_y"] + ends
    assert len(rows) == 1 + sol.t.size
    column = lambda name: np.array([float(r[header.index(name)]) for r in rows[1:]])  # noqa: E731
    np.testing.assert_array_equal(column(f"x{2 * n + 1}"), sol.x[2 * n])  # joint 1's deflection
    np.testing.assert_array_equal(column(f"u{n}"), sol.u[n - 1])
    np.testing.assert_allclose(column(f"theta{2 * n - 1}"), sol.x[2 * n - 2] + sol.x[4 * n - 2])  # last link
    if n > 1:  # the end of link 1 is 1 m from the base
        np.testing.assert_allclose(np.hypot(column("joint2_x"), column("joint2_y")), 1.0, rtol=1e-9)


def test_charts_of_three_joints_render_to_files(solved):
    sol = solved("three_link_flexible")
    svg = export.chart_svg(charts.time_series(sol, "deflection", 3)).decode("utf-8")
    assert "x11 = θ5 − θ6 (deg)" in svg
    assert export.chart_png(charts.arm_scrubber(sol))[:8] == b"\x89PNG\r\n\x1a\n"
    assert export.chart_png(charts.costates(sol))[:8] == b"\x89PNG\r\n\x1a\n"

