"""No code from users: a static check of the package and the app sources (issue 5, item 3).

* nothing evaluates text as code: no ``eval``, ``sympify``, ``parse_expr`` (nor sympy's
  ``S("...")``, ``pandas.eval``, ``runpy``, ``sympy.parsing``) anywhere;
* ``exec`` / ``compile`` only in :mod:`flexjoint.model.kernels`, on the source it printed from sympy
  itself (inside ``_compile``);
* nothing renders text as HTML unless the text is a literal written here: every
  ``unsafe_allow_html=True`` call and every ``st.html`` has a string constant as its first
  argument;
* uploaded presets are parsed with :mod:`tomllib` only: ``presets.py`` imports no other parser,
  its upload parser calls ``tomllib.loads``, nothing outside the kernel cache unpickles, and
  the app hands uploaded bytes only to ``presets.scenario_from_toml_bytes``.

The checks read the syntax tree (not text), so comments and docstrings do not count.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "flexjoint").rglob("*.py"), ROOT / "app.py", *(ROOT / "app_pages").glob("*.py")])
#: What the app shows: the router and the pages, the app package, and the charts and files.
APP_SOURCES = [p for p in SOURCES if p.name == "app.py" or p.parent.name in ("app_pages", "app")
               or p.relative_to(ROOT).as_posix() in ("flexjoint/files/charts.py",
                                                    "flexjoint/files/export.py")]
KERNELS = ROOT / "flexjoint" / "model" / "kernels.py"

#: Calls that turn text into code, wherever they appear (function or method name).
EVALUATORS = {"eval", "sympify", "parse_expr", "parse_latex", "parse_mathematica", "evaluate"}
#: Builtins that run code: allowed in kernels.py only (generated source).
RUNNERS = {"exec", "compile"}
#: Modules that evaluate or deserialise code/objects from text.
CODE_MODULES = {"runpy", "code", "codeop", "sympy.parsing", "marshal", "shelve", "yaml", "dill"}
#: Parsers presets.py must not use for preset files (tomllib only).
OTHER_PARSERS = {"json", "pickle", "marshal", "yaml", "toml", "tomli", "configparser", "ast", "xml",
                 "shelve", "csv", "pandas"}


def rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def call_name(node: ast.Call) -> str:
    f = node.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return ""


def dotted(node: ast.AST) -> str:
    """``a.b.c`` of a Name/Attribute chain, else ''."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return ""


def imported_modules(mod: ast.Module) -> set[str]:
    out = set()
    for node in ast.walk(mod):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def enclosing_functions(mod: ast.Module) -> dict[ast.AST, str]:
    """Node -> name of the innermost function around it."""
    owner: dict[ast.AST, str] = {}

    def visit(node: ast.AST, name: str) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else name
            owner[child] = inner
            visit(child, inner)

    visit(mod, "<module>")
    return owner


def is_text_constant(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and isinstance(node.value, str)


def evaluations(mod: ast.Module) -> list[str]:
    """Places where ``mod`` evaluates text as code."""
    bad = []
    for node in ast.walk(mod):
        if isinstance(node, ast.Call):
            name = call_name(node)
            if name in EVALUATORS:
                bad.append(f"line {node.lineno}: {name}(…)")
            # sympy's S("x + y") is sympify; S(1), S.Half and S(2)/3 are numbers
            if name == "S" and node.args and not (isinstance(node.args[0], ast.Constant)
                                                  and isinstance(node.args[0].value, (int, float))):
                bad.append(f"line {node.lineno}: S(…) of a non-number")
            if name == "getattr" and len(node.args) > 1 and isinstance(node.args[1], ast.Constant) \
                    and node.args[1].value in EVALUATORS | RUNNERS:
                bad.append(f"line {node.lineno}: getattr(…, {node.args[1].value!r})")
        elif isinstance(node, ast.Name) and node.id in {"eval", "__import__"}:
            bad.append(f"line {node.lineno}: {node.id}")
    for module in imported_modules(mod):
        if module in CODE_MODULES or any(module.startswith(m + ".") for m in CODE_MODULES):
            bad.append(f"imports {module}")
    return bad


def code_runs(mod: ast.Module) -> list[tuple[int, str, str]]:
    """(line, what, enclosing function) of every use of exec / compile."""
    owner = enclosing_functions(mod)
    uses = []
    for node in ast.walk(mod):
        if isinstance(node, ast.Name) and node.id in RUNNERS:
            uses.append((node.lineno, node.id, owner.get(node, "<module>")))
        elif isinstance(node, ast.Attribute) and node.attr in RUNNERS and dotted(node.value) == "builtins":
            uses.append((node.lineno, "builtins." + node.attr, owner.get(node, "<module>")))
    return uses


def html_renders(mod: ast.Module) -> list[str]:
    """Calls that may render non-literal text as HTML."""
    bad = []
    for node in ast.walk(mod):
        if not isinstance(node, ast.Call):
            continue
        unsafe = [k for k in node.keywords if k.arg == "unsafe_allow_html"]
        if unsafe and not (isinstance(unsafe[0].value, ast.Constant) and unsafe[0].value.value is False):
            if not (node.args and is_text_constant(node.args[0])):
                bad.append(f"line {node.lineno}: {call_name(node)}(<not a literal>, unsafe_allow_html=…)")
        target = dotted(node.func)
        if target in {"st.html", "streamlit.html", "components.html", "st.components.v1.html",
                      "components.v1.html"} and not (node.args and is_text_constant(node.args[0])):
            bad.append(f"line {node.lineno}: {target}(<not a literal>)")
    return bad


def test_sources_are_found():
    names = {rel(p) for p in SOURCES}
    assert {"app.py", "flexjoint/app/editors.py", "flexjoint/app/router.py",
            "flexjoint/files/presets.py", "flexjoint/model/kernels.py",
            "app_pages/single_solve.py"} <= names
    assert {"flexjoint/app/editors.py", "flexjoint/app/figures.py", "flexjoint/app/text.py",
            "flexjoint/files/charts.py", "app_pages/single_solve.py"} <= {rel(p) for p in APP_SOURCES}


@pytest.mark.parametrize("snippet", [
    "eval(text)", "sympy.sympify(text)", "sp.S(text)", "parse_expr(t)", "import runpy",
    "from sympy.parsing.sympy_parser import parse_expr", "f = eval", "getattr(builtins, 'eval')(t)",
    "df.eval(q)", "__import__(name)",
])
def test_checker_catches_evaluation(snippet):
    assert evaluations(ast.parse(snippet))


@pytest.mark.parametrize("snippet", ["sp.S(1) / 2", "sp.S.Half", "re.compile(p)", "x.evalf()",
                                     "sp.Symbol('x')"])
def test_checker_lets_harmless_calls_pass(snippet):
    assert not evaluations(ast.parse(snippet)) and not code_runs(ast.parse(snippet))


def test_checker_catches_code_runs_and_html():
    assert code_runs(ast.parse("exec(compile(s, 'f', 'exec'))")) == [(1, "exec", "<module>"),
                                                                     (1, "compile", "<module>")]
    assert code_runs(ast.parse("import builtins\nbuiltins.exec(s)"))
    assert html_renders(ast.parse("st.markdown(f'<b>{name}</b>', unsafe_allow_html=True)"))
    assert html_renders(ast.parse("st.markdown(text, unsafe_allow_html=flag)"))
    assert html_renders(ast.parse("st.html(user)"))
    assert not html_renders(ast.parse("st.markdown('<br>', unsafe_allow_html=True)"))
    assert not html_renders(ast.parse("st.markdown(text, unsafe_allow_html=False)"))


@pytest.mark.parametrize("path", SOURCES, ids=rel)
def test_no_text_is_evaluated_as_code(path):
    bad = evaluations(tree(path))
    assert not bad, f"{rel(path)} evaluates text as code: {bad}"


@pytest.mark.parametrize("path", SOURCES, ids=rel)
def test_exec_and_compile_only_in_the_kernel_compiler(path):
    uses = code_runs(tree(path))
    if path == KERNELS:
        assert uses and {u[2] for u in uses} == {"_compile"}, uses
    else:
        assert not uses, f"{rel(path)} runs code with exec/compile: {uses}"


def test_kernel_compiler_runs_only_generated_source():
    """``_compile`` is called with sources from ``_load_sources`` (sympy-printed), never with input."""
    mod = tree(KERNELS)
    owner = enclosing_functions(mod)
    callers = {owner.get(n) for n in ast.walk(mod) if isinstance(n, ast.Call) and call_name(n) == "_compile"}
    assert callers == {"_kernels"}
    body = next(n for n in mod.body if isinstance(n, ast.FunctionDef) and n.name == "_kernels")
    assert "_load_sources" in {call_name(n) for n in ast.walk(body) if isinstance(n, ast.Call)}


@pytest.mark.parametrize("path", SOURCES, ids=rel)
def test_html_only_from_literal_strings(path):
    bad = html_renders(tree(path))
    assert not bad, f"{rel(path)} may render non-literal text as HTML: {bad}"


def test_presets_are_parsed_with_tomllib_only():
    mod = tree(ROOT / "flexjoint" / "files" / "presets.py")
    modules = imported_modules(mod)
    assert "tomllib" in modules
    others = {m for m in modules if m.split(".")[0] in OTHER_PARSERS}
    assert not others, f"presets.py imports other parsers: {others}"
    functions = {n.name: n for n in ast.walk(mod) if isinstance(n, ast.FunctionDef)}
    assert "scenario_from_toml_bytes" in functions
    calls = {dotted(n.func) for n in ast.walk(functions["_scenario_from_bytes"]) if isinstance(n, ast.Call)}
    assert "tomllib.loads" in calls


@pytest.mark.parametrize("path", [p for p in SOURCES if p != KERNELS], ids=rel)
def test_nothing_is_unpickled_outside_the_kernel_cache(path):
    bad = [f"line {n.lineno}: {dotted(n.func)}" for n in ast.walk(tree(path))
           if isinstance(n, ast.Call) and dotted(n.func) in {"pickle.load", "pickle.loads", "marshal.loads",
                                                          "pickle.Unpickler", "numpy.load", "np.load"}]
    assert not bad, f"{rel(path)} deserialises objects: {bad}"


def test_uploads_go_only_to_the_toml_parser():
    """Every module with a file uploader passes what it reads to ``apply_upload``, which parses
    with ``scenario_from_toml_bytes`` (tomllib) — and nothing else reads uploaded bytes."""
    found = False
    for path in APP_SOURCES:
        mod = tree(path)
        calls = [n for n in ast.walk(mod) if isinstance(n, ast.Call)]
        if not any(call_name(c) == "file_uploader" for c in calls):
            continue
        found = True
        names = {call_name(c) for c in calls}
        assert names & {"apply_upload", "scenario_from_toml_bytes"}, rel(path)
        for c in calls:
            if call_name(c) in {"read", "getvalue", "getbuffer"}:
                parent_ok = any(isinstance(p, ast.Call) and call_name(p) in {"apply_upload", "scenario_from_toml_bytes"}
                                and c in p.args for p in calls)
                assert parent_ok, f"{rel(path)} line {c.lineno}: uploaded bytes used outside the TOML parser"
    assert found, "no file uploader found in the app"
    editors = tree(ROOT / "flexjoint" / "app" / "editors.py")
    apply = next(n for n in ast.walk(editors) if isinstance(n, ast.FunctionDef) and n.name == "apply_upload")
    assert "scenario_from_toml_bytes" in {call_name(n) for n in ast.walk(apply) if isinstance(n, ast.Call)}
