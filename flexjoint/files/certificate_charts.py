"""Charts of a Pontryagin certificate (:mod:`flexjoint.solvers.certificate`): H(t), and ∂H/∂u per
joint with the intervals on which the torque rides a bound shaded.

Every function takes ``tr=`` (the app's translator, as :mod:`flexjoint.files.charts`).
"""
from __future__ import annotations

from typing import Any

import altair as alt
import numpy as np
import pandas as pd

from flexjoint.files.charts import CASE_COLORS, style, time_x

__all__ = ["hamiltonian", "dH_du", "ARC_COLORS"]

#: Shading of the bound-riding intervals: the upper and the lower bound.
ARC_COLORS = {"upper": "#d62728", "lower": "#1f77b4"}


def _identity(text: str) -> str:
    return text


def _rows(cert: Any, stride_max: int = 800) -> np.ndarray:
    """At most ``stride_max`` evenly spaced indices of the certificate's points (and the last)."""
    m = cert.t.size
    idx = np.arange(0, m, max(1, m // stride_max))
    return np.unique(np.append(idx, m - 1))


def _arcs_frame(cert: Any, joint: int, tr) -> pd.DataFrame:
    names = {"upper": tr("rides its upper bound"), "lower": tr("rides its lower bound")}
    rows = [{"start": a.start, "end": a.end, "bound": names[a.side]} for a in cert.arcs if a.joint == joint]
    return pd.DataFrame(rows, columns=["start", "end", "bound"])


def hamiltonian(cert: Any, tr=_identity) -> alt.Chart:
    """H(t) on the optimal arc, drawn inside its tolerance band (H̄ ± tolerance × scale), so a
    constant H looks flat and a drifting one leaves the band."""
    idx = _rows(cert)
    H = np.asarray(cert.H, float)
    Hbar = float(np.median(H))
    band = cert["hamiltonian"].tolerance * cert.H_scale
    half = 1.25 * max(band, float(np.max(np.abs(H - Hbar))), 1e-12 * max(abs(Hbar), 1.0))
    data = pd.DataFrame({"t": cert.t[idx], "H": H[idx]})
    x = time_x(tr)
    y_scale = alt.Scale(domain=[Hbar - half, Hbar + half], zero=False, nice=False)
    y = alt.Y("H:Q", title=tr("H"), scale=y_scale)
    tolerance = (alt.Chart(pd.DataFrame({"lo": [Hbar - band], "hi": [Hbar + band]}))
                 .mark_rect(opacity=0.15, color="#2ca02c")
                 .encode(y=alt.Y("lo:Q", scale=y_scale), y2="hi:Q",
                         tooltip=[alt.Tooltip("lo:Q", format=".6g", title=tr("tolerance band from")),
                                  alt.Tooltip("hi:Q", format=".6g", title=tr("to"))]))
    line = (alt.Chart(data).mark_line(strokeWidth=2.5, color=CASE_COLORS[0], clip=True)
            .encode(x=x, y=y, tooltip=[alt.Tooltip("t:Q", format=".3f"), alt.Tooltip("H:Q", format=".8g")]))
    title = alt.Title(tr("Hamiltonian H(t): constant on the optimal arc"),
                      subtitle=tr("H̄ = {value}; shaded: the tolerance band").format(value=f"{Hbar:.6g}"))
    return style((tolerance + line).properties(width="container", height=220, title=title))


def dH_du(cert: Any, joint: int, tr=_identity) -> alt.Chart:
    """∂H/∂u of joint ``joint`` (0-based) as a share of r·τs, with the intervals on which its torque
    rides a bound shaded (there ∂H/∂u ≠ 0 and its sign must push outward)."""
    n = cert.dHdu.shape[0]
    if not 0 <= int(joint) < n:
        raise ValueError(f"joint = {joint!r} is not allowed: must be 0 … {n - 1}")
    idx = _rows(cert)
    scale = float(cert.torque_scale[joint])
    data = pd.DataFrame({"t": cert.t[idx], "value": cert.dHdu[joint][idx] / scale})
    x = time_x(tr)
    line = (alt.Chart(data).mark_line(strokeWidth=2, color="#333333")
            .encode(x=x, y=alt.Y("value:Q", title=tr("∂H/∂u / (r·τs)")),
                    tooltip=[alt.Tooltip("t:Q", format=".3f"), alt.Tooltip("value:Q", format=".3g")]))
    arcs = _arcs_frame(cert, joint, tr)
    names = [tr("rides its upper bound"), tr("rides its lower bound")]
    shade = (alt.Chart(arcs).mark_rect(opacity=0.18)
             .encode(x="start:Q", x2="end:Q",
                     color=alt.Color("bound:N", title=None,
                                     scale=alt.Scale(domain=names, range=[ARC_COLORS["upper"], ARC_COLORS["lower"]]),
                                     legend=alt.Legend(orient="top", direction="vertical")),
                     tooltip=[alt.Tooltip("bound:N"), alt.Tooltip("start:Q", format=".3f"),
                              alt.Tooltip("end:Q", format=".3f")]))
    title = alt.Title(tr("joint {joint}: ∂H/∂u").format(joint=joint + 1), fontSize=14, fontWeight="normal")
    return style((shade + line).properties(width="container", height=200, title=title))

