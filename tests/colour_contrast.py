"""WCAG 2 relative luminance and contrast ratio of colours, for the theme tests (issue 13.8)."""
from __future__ import annotations

import re
from collections.abc import Sequence


def rgb(colour: str | Sequence[float]) -> tuple[float, float, float] | None:
    """(r, g, b) in 0..255 of ``#rrggbb``, ``rgb()`` / ``rgba()`` (as browsers report colours) or a
    triple; None for a colour that draws nothing (transparent, none, alpha 0)."""
    if not isinstance(colour, str):
        return tuple(float(c) for c in colour[:3])
    colour = colour.strip().lower()
    if re.fullmatch(r"#[0-9a-f]{6}", colour):
        return tuple(int(colour[i:i + 2], 16) for i in (1, 3, 5))
    m = re.match(r"rgba?\(([^)]*)\)", colour)
    if not m:
        return None
    parts = [float(v) for v in re.split(r"[,\s/]+", m.group(1).strip()) if v]
    if len(parts) == 4 and parts[3] == 0:
        return None
    return tuple(parts[:3])


def luminance(colour: str | Sequence[float]) -> float:
    """Relative luminance (0 black … 1 white)."""
    r, g, b = (c / 255 for c in rgb(colour))
    r, g, b = (c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in (r, g, b))
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a: str | Sequence[float], b: str | Sequence[float]) -> float:
    """Contrast ratio, 1 … 21 (4.5 for text and 3 for lines and shapes are WCAG's floors)."""
    hi, lo = sorted((luminance(a), luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)
