"""The layers of the package, read from the syntax tree of every source file.

* only the app imports Streamlit: ``flexjoint/app/``, ``app_pages/`` and ``app.py``;
* dependencies point one way (STYLE.md, "Nothing below imports from above")::

      model → solvers → studies → files → app, cli

  ``flexjoint/model`` imports nothing from the layers above it, ``flexjoint/solvers`` nothing
  from studies, files, app or cli, and so on;
* ``flexjoint/status.py`` (the status vocabulary every layer shares) imports only the standard
  library;
* nothing outside ``flexjoint/app`` and ``app_pages/`` (and ``app.py``) imports ``flexjoint.app``.

Every import counts, also one inside a function (a lazy import is still a dependency).  The
checks are tested on made-up sources first, so that a check that cannot fail is caught.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "flexjoint").rglob("*.py"), ROOT / "app.py",
                  *(ROOT / "app_pages").glob("*.py")])

#: Package layers from the bottom up; a layer may import only from the layers before it.
LAYERS = ("model", "solvers", "studies", "files", "app", "cli")
#: Where Streamlit may be imported (paths relative to the repository, as posix prefixes).
STREAMLIT_ALLOWED = ("flexjoint/app/", "app_pages/", "app.py")


def rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def imported_modules(source: str, module: str = "") -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``source``, at any depth.

    ``module`` is the dotted name of the file itself, to resolve relative imports
    (``from . import x`` in ``flexjoint.solvers.solve`` is ``flexjoint.solvers.x``).
    ``from a import b`` yields both ``a`` and ``a.b`` (``b`` may be a submodule).
    """
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")[:-node.level]
                base = ".".join([*parts, base] if base else parts)
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names if a.name != "*"]
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id == "__import__" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.append((node.lineno, node.args[0].value))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.append((node.lineno, node.args[0].value))
    return out


def layer_of_module(name: str) -> str | None:
    """The layer of a ``flexjoint`` module name (``flexjoint.solvers.solve`` -> ``"solvers"``)."""
    parts = name.split(".")
    if parts[0] != "flexjoint" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in LAYERS else None


def layer_of_file(path: str) -> str | None:
    """The layer of a source file (``flexjoint/cli.py`` -> ``"cli"``); None outside the layers."""
    parts = path.split("/")
    if parts[0] != "flexjoint" or len(parts) < 2:
        return None
    name = parts[1].removesuffix(".py")
    return name if name in LAYERS else None


def module_name(path: str) -> str:
    name = path.removesuffix(".py").replace("/", ".")
    return name.removesuffix(".__init__")


def streamlit_imports(path: str, source: str) -> list[str]:
    """Imports of Streamlit in a file that may not import it."""
    if path.startswith(STREAMLIT_ALLOWED):
        return []
    return [f"{path} line {line}: imports {name}" for line, name in imported_modules(source)
            if name == "streamlit" or name.startswith("streamlit.")]


def upward_imports(path: str, source: str) -> list[tuple[str, str]]:
    """(message, imported layer) of every import of a layer above the file's own layer, and of
    ``flexjoint.app`` outside the app."""
    own = layer_of_file(path)
    in_app = path.startswith(("flexjoint/app/", "app_pages/")) or path == "app.py"
    bad = []
    for line, name in imported_modules(source, module_name(path)):
        layer = layer_of_module(name)
        if layer is None:
            continue
        if layer == "app" and not in_app:
            bad.append((f"{path} line {line}: imports {name} (only the app imports the app)", layer))
        elif own is not None and own != "cli" and LAYERS.index(layer) > LAYERS.index(own):
            bad.append((f"{path} line {line}: imports {name}, a layer above {own}", layer))
    return bad


def non_stdlib_imports(path: str, source: str) -> list[str]:
    """Imports of anything but the standard library (and ``__future__``)."""
    return [f"{path} line {line}: imports {name}" for line, name in imported_modules(source, module_name(path))
            if name.split(".")[0] not in sys.stdlib_module_names and name.split(".")[0] != "__future__"]


# ------------------------------------------------------------------ the checks can fail
@pytest.mark.parametrize("path, source", [
    ("flexjoint/model/scenario.py", "import streamlit as st"),
    ("flexjoint/solvers/solve.py", "def f():\n    from streamlit.runtime import x\n"),
    ("flexjoint/files/charts.py", "import streamlit.components.v1"),
    ("flexjoint/cli.py", "x = __import__('streamlit')"),
    ("flexjoint/status.py", "import importlib\nimportlib.import_module('streamlit')"),
    ("tests/anything.py", "from streamlit import session_state"),
])
def test_streamlit_check_catches_an_import(path, source):
    assert streamlit_imports(path, source)


@pytest.mark.parametrize("path, source", [
    ("flexjoint/app/state.py", "import streamlit as st"),
    ("app_pages/home.py", "import streamlit as st"),
    ("app.py", "from streamlit import navigation"),
    ("flexjoint/model/scenario.py", "import streamlit_like_name\nx = 'import streamlit'"),
])
def test_streamlit_check_allows_the_app(path, source):
    assert not streamlit_imports(path, source)


@pytest.mark.parametrize("path, source, layer", [
    ("flexjoint/model/scenario.py", "from flexjoint.solvers.solve import solve", "solvers"),
    ("flexjoint/model/kernels.py", "def f():\n    from flexjoint.files import presets\n", "files"),
    ("flexjoint/model/layout.py", "import flexjoint.cli", "cli"),
    ("flexjoint/model/layout.py", "from flexjoint import studies", "studies"),
    ("flexjoint/solvers/solve.py", "from ..studies.payload import max_payload", "studies"),
    ("flexjoint/solvers/direct.py", "from flexjoint.app import jobs", "app"),
    ("flexjoint/studies/payload.py", "from flexjoint.files.export import solution_csv", "files"),
    ("flexjoint/studies/stiffness.py", "from flexjoint.cli import main", "cli"),
    ("flexjoint/files/presets.py", "from flexjoint.app.state import scenario", "app"),
    ("flexjoint/files/export.py", "from flexjoint import cli", "cli"),
    ("flexjoint/cli.py", "from flexjoint.app import job_widgets", "app"),
    ("flexjoint/status.py", "from flexjoint.app import text", "app"),
    ("benchmarks/load_test.py", "from flexjoint.app.jobs import JobRunner", "app"),
])
def test_layer_check_catches_an_upward_import(path, source, layer):
    assert layer in {found for _, found in upward_imports(path, source)}


@pytest.mark.parametrize("path, source", [
    ("flexjoint/solvers/solve.py", "from flexjoint.model.kernels import kernels\nfrom . import collocation"),
    ("flexjoint/studies/payload.py", "from flexjoint.solvers.solve import solve"),
    ("flexjoint/files/charts.py", "from flexjoint.studies.stiffness import StiffnessStudy"),
    ("flexjoint/cli.py", "from flexjoint.files.presets import load_preset\nfrom flexjoint.studies import payload"),
    ("flexjoint/app/editors.py", "from flexjoint.app import state\nfrom flexjoint.files import export"),
    ("app_pages/home.py", "from flexjoint.app import router"),
    ("app.py", "from flexjoint.app import router"),
])
def test_layer_check_allows_downward_imports(path, source):
    assert not upward_imports(path, source)


def test_stdlib_check_catches_a_third_party_import():
    assert non_stdlib_imports("flexjoint/status.py", "import numpy as np")
    assert non_stdlib_imports("flexjoint/status.py", "def f():\n    from flexjoint.model import layout\n")
    assert not non_stdlib_imports("flexjoint/status.py", "from __future__ import annotations\n"
                                  "import enum\nfrom dataclasses import dataclass")


# ------------------------------------------------------------------ the package
def test_sources_are_found():
    names = {rel(p) for p in SOURCES}
    assert {"app.py", "flexjoint/status.py", "flexjoint/cli.py", "flexjoint/model/scenario.py",
            "flexjoint/solvers/solve.py", "flexjoint/studies/payload.py",
            "flexjoint/files/presets.py", "flexjoint/app/router.py", "app_pages/home.py"} <= names


def test_only_the_app_imports_streamlit():
    bad = [msg for p in SOURCES for msg in streamlit_imports(rel(p), p.read_text(encoding="utf-8"))]
    assert not bad, "\n".join(bad)


def test_dependencies_point_one_way():
    bad = [msg for p in SOURCES for msg, _ in upward_imports(rel(p), p.read_text(encoding="utf-8"))]
    assert not bad, "\n".join(bad)


def test_status_imports_only_the_standard_library():
    path = ROOT / "flexjoint" / "status.py"
    bad = non_stdlib_imports(rel(path), path.read_text(encoding="utf-8"))
    assert not bad, "\n".join(bad)


def test_nothing_outside_the_app_imports_the_app():
    others = sorted({*(ROOT / "tests").glob("*.py"), *(ROOT / "benchmarks").glob("*.py"),
                     *(ROOT / "scripts").glob("*.py")})
    # the tests of the app (and of the job runner the app holds, and the benchmark of its Stop) import
    # it; nothing else may
    app_tests = ("tests/test_app_", "tests/test_ui.py", "tests/test_jobs.py", "tests/test_layers.py",
                 "tests/test_browser.py", "tests/test_load.py", "tests/test_hostile_api.py",
                 "tests/app_helpers.py", "tests/conftest.py", "benchmarks/stop_latency.py")
    bad = [msg for p in [*SOURCES, *others] if not rel(p).startswith(app_tests)
           for msg, layer in upward_imports(rel(p), p.read_text(encoding="utf-8")) if layer == "app"]
    assert not bad, "\n".join(bad)
