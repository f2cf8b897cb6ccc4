"""The method's citations point into the repository: every ``docs/method.md §N`` cited by the code
or the tests names a section that page has, and nothing cites the paper brief that lives outside
the project (``METHOD.md``)."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
METHOD = ROOT / "docs" / "method.md"
CITATION = re.compile(r"docs/method\.md((?:,? ?§\d+)+)")


def _sources():
    for folder in ("flexjoint", "app_pages", "tests", "benchmarks", "scripts"):
        yield from (ROOT / folder).rglob("*.py")
    yield ROOT / "app.py"
    yield ROOT / "README.md"


def test_every_cited_section_exists():
    sections = set(re.findall(r"^## §(\d+) ", METHOD.read_text(encoding="utf-8"), flags=re.M))
    assert sections == {str(i) for i in range(1, 10)}
    cited = {}
    for path in _sources():
        for match in CITATION.finditer(path.read_text(encoding="utf-8")):
            for number in re.findall(r"§(\d+)", match.group(1)):
                cited.setdefault(number, []).append(path.relative_to(ROOT).as_posix())
    assert cited, "nothing cites docs/method.md"
    missing = {n: where for n, where in cited.items() if n not in sections}
    assert not missing, f"cited sections that docs/method.md does not have: {missing}"


def test_nothing_cites_the_brief_outside_the_project():
    this = Path(__file__).resolve()
    offenders = [path.relative_to(ROOT).as_posix() for path in _sources()
                 if path.resolve() != this and "METHOD.md" in path.read_text(encoding="utf-8")]
    assert not offenders, f"cite docs/method.md instead of METHOD.md in: {offenders}"
