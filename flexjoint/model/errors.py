"""The error of bad scenario input, apart from the scenario so that kinematics can raise it too.

:class:`ScenarioError` names the dotted TOML key of the offending input (``arm.k[1]``), the value
and the allowed range; it is a ``ValueError``, the only exception bad input raises.
"""
from __future__ import annotations

import re
from typing import Any

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """Invalid scenario input.

    Attributes
    ----------
    field : str
        Dotted TOML key of the offending input, e.g. ``"arm.k[1]"`` or ``"meta.name"``.
    value : object
        The rejected value.
    allowed : str
        What would have been accepted, in words with units.
    template : str or None
        The message as a template with named parameters (``{field}``, ``{value}``, ``{allowed}``),
        :data:`TEMPLATE`, so that the app can show it in another language with the key and the
        value as they are; None when the message was written out by the caller (``message=``).
    params : dict
        The template's parameters: ``field``, ``value`` (its short printable form), ``allowed``.
    """

    #: The message of every error raised without ``message=``.
    TEMPLATE = "{field} = {value} is not allowed: {allowed}"

    def __init__(self, field: str, value: Any, allowed: str, message: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.params = {"field": field, "value": _show(value), "allowed": allowed}
        self.template = self.TEMPLATE if message is None else None
        if message is None:
            message = self.TEMPLATE.format(**self.params)
        super().__init__(message)

    def __reduce__(self):
        # picklable whatever a subclass's __init__ takes: an error raised in a worker process reaches
        # the caller as itself (unpickling by __init__(message) failed and broke the process pool)
        return _restore, (type(self), self.args, self.__dict__)


def _restore(cls: type, args: tuple, state: dict) -> ScenarioError:
    exc = cls.__new__(cls)
    Exception.__init__(exc, *args)
    exc.__dict__.update(state)
    return exc


def _show(value: Any) -> str:
    """Short printable form of a user value for error messages (never raises)."""
    try:
        if isinstance(value, float):
            text = _num(value)
        elif isinstance(value, tuple):
            text = _show(list(value))
        else:
            text = repr(value)
    except Exception:  # e.g. ints above the str-conversion digit limit
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."


def _num(x: float) -> str:
    """Compact number: 1e9 rather than 1e+09."""
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + m.group(1).replace("+", "") + m.group(2),
                  f"{x:g}")
