"""The app's message catalogs (see :mod:`flexjoint.app.i18n`): extract, update, check.

    python scripts/i18n.py extract   # the sources -> flexjoint/locale/flexjoint.pot
    python scripts/i18n.py update    # the .pot -> flexjoint/locale/fa/LC_MESSAGES/flexjoint.po
                                     # (new texts added empty, gone ones dropped, translations kept)
    python scripts/i18n.py check     # every text of the sources has a Persian translation

Texts are found with Babel's Python extractor in the app's sources (:data:`SOURCES`) by the
keywords :data:`KEYWORDS`: ``_`` / ``gettext``, ``N_`` (marked, translated where shown),
``ngettext`` (singular, plural) and ``tr`` (the charts' translator).  Nothing is compiled here:
the app compiles a catalog in memory when it first needs it.
"""
from __future__ import annotations

import sys
from pathlib import Path

from babel.messages.catalog import Catalog
from babel.messages.extract import extract_from_file
from babel.messages.pofile import read_po, write_po

ROOT = Path(__file__).resolve().parent.parent
LOCALE = ROOT / "flexjoint" / "locale"
POT = LOCALE / "flexjoint.pot"
LANGUAGES = ("fa",)
#: The sources whose texts the app shows.
SOURCES = sorted([*(ROOT / "flexjoint" / "app").glob("*.py"), *(ROOT / "app_pages").glob("*.py"),
                  ROOT / "flexjoint" / "files" / "charts.py", ROOT / "flexjoint" / "files" / "animation.py",
                  ROOT / "flexjoint" / "files" / "certificate_charts.py"])
KEYWORDS = {"_": None, "gettext": None, "N_": None, "ngettext": (1, 2), "tr": None}


def po_path(lang: str) -> Path:
    return LOCALE / lang / "LC_MESSAGES" / "flexjoint.po"


def extract() -> Catalog:
    """Every text of :data:`SOURCES` (a Babel catalog, with source locations)."""
    catalog = Catalog(project="Flexjoint", version="0.1.0", charset="utf-8")
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        for lineno, message, comments, context in extract_from_file(
                "python", str(path), keywords=KEYWORDS, comment_tags=("TRANSLATORS:",)):
            catalog.add(message, None, [(rel, lineno)], auto_comments=comments, context=context)
    return catalog


def write_pot() -> Catalog:
    catalog = extract()
    with POT.open("wb") as f:
        write_po(f, catalog, width=100, omit_header=False, sort_output=False)
    return catalog


def update(lang: str) -> None:
    """Merge the template into ``lang``'s catalog; its header comment (the glossary) is kept."""
    template = write_pot()
    path = po_path(lang)
    header = _header_comment(path)
    with path.open("rb") as f:
        catalog = read_po(f, locale=lang)
    catalog.update(template, no_fuzzy_matching=True)
    catalog.obsolete.clear()
    with path.open("wb") as f:
        write_po(f, catalog, width=100, sort_output=False, ignore_obsolete=True)
    # Babel rewrites the header comment without its indentation: put the glossary back as it was
    text = path.read_text(encoding="utf-8")
    path.write_text(header + text[len(_header_comment(path)):], encoding="utf-8")


def _header_comment(path: Path) -> str:
    """The comment lines at the top of a catalog (its glossary), as written."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    head = []
    for line in lines:
        if not line.startswith("#"):
            break
        head.append(line)
    return "".join(head)


def missing(lang: str) -> list[str]:
    """The texts of the sources without a translation in ``lang``."""
    with po_path(lang).open("rb") as f:
        catalog = read_po(f, locale=lang)
    out = []
    for message in extract():
        if not message.id:
            continue
        ours = catalog.get(message.id)
        text = ours.string if ours is not None else None
        if isinstance(text, tuple):
            text = text[0] if all(text) else ""
        if not text or (ours is not None and ours.fuzzy):
            out.append(message.id if isinstance(message.id, str) else message.id[0])
    return out


def main(argv: list[str]) -> int:
    command = argv[1] if len(argv) > 1 else "check"
    if command == "extract":
        print(f"{len(write_pot())} texts -> {POT.relative_to(ROOT)}")
    elif command == "update":
        for lang in LANGUAGES:
            update(lang)
            print(f"updated {po_path(lang).relative_to(ROOT)}")
    elif command == "check":
        bad = {lang: missing(lang) for lang in LANGUAGES}
        for lang, texts in bad.items():
            for text in texts:
                print(f"{lang}: no translation: {text!r}")
        return 1 if any(bad.values()) else 0
    else:
        print(__doc__)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
