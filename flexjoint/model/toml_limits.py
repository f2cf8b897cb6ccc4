"""The bounds of TOML text that the package reads: preset files
(:mod:`flexjoint.files.presets`) and the values of ``--set`` / ``--vary`` and of share links
(:func:`flexjoint.model.scenario.parse_set_option`), checked before the text is parsed.

:mod:`tomllib` fails on such text with a RecursionError (brackets nested thousands deep) or a
ValueError (an integer of more digits than ``sys.get_int_max_str_digits``); measured here first,
it is refused with a message that says which bound it breaks.
"""
from __future__ import annotations

import re
from collections.abc import Callable

__all__ = ["READ_LIMITS", "check_shape"]

#: What a preset file may hold, checked before and while it is parsed. A real preset has depth 2
#: ([motion.start]), about 60 values, integers of a few digits and texts of at most 5000 characters.
READ_LIMITS = {"bytes": 1024 * 1024, "depth": 8, "values": 10_000, "integer_digits": 30,
               "string_length": 20_000}

# strings and comments of TOML, removed before the structure is measured (brackets inside them
# are text); the multi-line forms first
_TOML_TEXT = re.compile(r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*',
                        re.DOTALL)
_BRACKETS = re.compile(r"[\[\]{}]")
_LONG_INTEGER = re.compile(r"(?<![\w.])[+-]?\d(?:_?\d)*")


def check_shape(text: str, refuse: Callable[[str, str], Exception], unit: str = "a preset") -> None:
    """Bounds checked before parsing: nesting depth, number of values, digits of an integer.

    ``refuse(what, limit)`` makes the exception raised (e.g. ``("a number of 5,000 digits", "numbers
    have at most 30 digits")``); ``unit`` names what holds the text in the limit.
    """
    lim = READ_LIMITS
    bare = _TOML_TEXT.sub('""', text)
    depth = deepest = 0
    for m in _BRACKETS.finditer(bare):
        depth += 1 if m.group() in "[{" else -1
        deepest = max(deepest, depth)
        if deepest > lim["depth"]:
            raise refuse(f"arrays or tables nested more than {lim['depth']} deep",
                         f"{unit} has at most {lim['depth']} levels")
    values = bare.count(",") + bare.count("=")
    if values > lim["values"]:
        raise refuse(f"about {values:,} values", f"{unit} has at most {lim['values']:,}")
    for m in _LONG_INTEGER.finditer(bare):
        if len(m.group()) > lim["integer_digits"]:
            raise refuse(f"a number of {len(m.group()):,} digits",
                         f"numbers have at most {lim['integer_digits']} digits")
