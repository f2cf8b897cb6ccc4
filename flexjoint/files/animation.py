"""The arm, moving: an animated drawing of the optimal motion, in the browser and as a GIF.

:func:`arm_frames` samples a solution evenly in time and places the arm's points (base, the joint
after each link, the tip) with every joint deflection exaggerated by a factor: link ``i`` is drawn
at ``motor angle + factor · deflection`` (factor 1: the true link angle; the 0.4° deflections of
the paper's arm become visible near 20–50×).  Two drawings are made from the frames:

* :func:`arm_figure` — a Plotly figure with animation frames: play at 0.25×–2× of real time, loop,
  pause and a time slider to scrub, all in the browser with no rerun of the app; x and y share
  one scale (``scaleanchor``), so the reach circle stays a circle at every size and in full
  screen.  Motors are circles coloured by the absolute deflection of their joint (one colour
  scale for every case), links are thick lines, the payload a square at the tip whose size grows
  with its mass.  Further cases are drawn as translucent ghosts over the first.
* :func:`arm_gif` — the same drawing rendered frame by frame with Pillow into an animated GIF (for
  slides), no browser needed.

Plotly was chosen over hand-written JavaScript because its frames and play controls are a
maintained, documented animation engine that Streamlit renders natively (``st.plotly_chart``).
"""
from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["ArmFrames", "arm_frames", "arm_figure", "arm_gif", "arm_picture", "EXAGGERATION_RANGE", "SPEED_RANGE",
           "FRAMES_RANGE", "SPEEDS", "DEFLECTION_COLOURS", "ARM_INK", "PICTURE_INK", "check_options"]

#: Allowed exaggeration factors of the deflection, playback speeds (× real time) and frame counts.
EXAGGERATION_RANGE = (1.0, 100.0)
SPEED_RANGE = (0.25, 2.0)
FRAMES_RANGE = (2, 400)
#: The speeds offered as play buttons.
SPEEDS = (0.25, 0.5, 1.0, 2.0)
#: How many times the loop button repeats the motion (Plotly has no endless loop).
LOOPS = 50
#: Sequential colour scale of |deflection| (viridis stops): dark = none, yellow = the largest.
DEFLECTION_COLOURS = ("#440154", "#3b528b", "#21918c", "#5ec962", "#fde725")
#: Colours of the cases (the first is drawn solid, the others as ghosts): mid-tones, seen on a
#: white and on a dark page alike.
CASE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
#: The figure's ink on a white page and on a dark one (``arm_figure(dark=True)``, the app's dark
#: theme): the motors' outline (the low end of the colour scale is a dark purple, so a dark page
#: needs a light ring), the payload and its edge, the reach circle, the play buttons and the time
#: slider (Plotly draws those light by default).  Text and background follow the page's theme.
ARM_INK = {
    False: dict(outline="#222222", payload="#333333", edge="#ffffff", reach="#aaaaaa", text="#31333f"),
    True: dict(outline="#e6e6e6", payload="#d0d0d0", edge="#0e1117", reach="#8a8f98", text="#fafafa",
               button="#262730", border="#6b6f78", rail="#3a3d45", grip="#c8ccd4"),
}
_MIN_GIF_DELAY = 0.02  # s: browsers show shorter GIF frame delays as 0.1 s


def _identity(text: str) -> str:
    return text


@dataclass(frozen=True)
class ArmFrames:
    """One case's arm, sampled evenly in time.

    ``t`` (m,) s; ``points`` (m, n + 1, 2) the drawn base, joints and tip (m), deflections
    exaggerated; ``deflection`` (m, n) the true deflections (rad); ``tip_path`` (M, 2) the true tip
    path at the solution's own samples; ``payload`` kg; ``reach`` L1 + … + Ln (m).
    """

    label: str
    t: np.ndarray
    points: np.ndarray
    deflection: np.ndarray
    tip_path: np.ndarray
    payload: float
    reach: float
    exaggeration: float
    peak: float = 0.0   # largest |deflection| over the whole solution (not only the frames), rad

    @property
    def n(self) -> int:
        return self.deflection.shape[1]


def _check(name: str, value: float, lo: float, hi: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number from {lo:g} to {hi:g} (it is {value!r})") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} must be from {lo:g} to {hi:g} (it is {value!r})")
    return v


def check_options(exaggeration: float = 1.0, frames: int = 61, speed: float = 1.0) -> tuple[float, int, float]:
    """Validate the drawing options; a ValueError names the option and its allowed range."""
    e = _check("exaggeration", exaggeration, *EXAGGERATION_RANGE)
    f = _check("frames", frames, *FRAMES_RANGE)
    if f != int(f):
        raise ValueError(f"frames must be a whole number from {FRAMES_RANGE[0]} to {FRAMES_RANGE[1]} (it is {frames!r})")
    s = _check("speed", speed, *SPEED_RANGE)
    return e, int(f), s


def arm_frames(sol: Any, frames: int = 61, exaggeration: float = 1.0, label: str = "") -> ArmFrames:
    """Sample ``sol`` (a converged :class:`~flexjoint.solvers.solve.Solution`) at ``frames`` evenly
    spaced instants and place the arm with its deflections exaggerated ``exaggeration`` times."""
    from flexjoint.model.kinematics import joint_positions
    from flexjoint.model.layout import layout

    exaggeration, frames, _ = check_options(exaggeration, frames)
    if sol is None or not np.size(sol.t):
        raise ValueError("there is no motion to draw: the solve produced no trajectory")
    sc = sol.scenario
    n = int(sc.n)
    t = np.linspace(float(sol.t[0]), float(sol.t[-1]), frames)
    links = np.array([np.interp(t, sol.t, row) for row in np.asarray(sol.link_angles, float)])
    if sol.model == "rigid":
        defl = np.zeros((n, t.size))
        peak = 0.0
    else:
        rows = layout(n).deflection
        defl = np.array([np.interp(t, sol.t, sol.x[r]) for r in rows])
        peak = float(np.max(np.abs(sol.x[list(rows)])))
    drawn = links + (exaggeration - 1.0) * defl
    ends = joint_positions(drawn, sc.L)                      # (n, 2, m)
    points = np.concatenate([np.zeros((1, 2, t.size)), ends], axis=0).transpose(2, 0, 1)
    tip = joint_positions(np.asarray(sol.link_angles, float), sc.L)[-1].T
    return ArmFrames(label=label, t=t, points=points, deflection=defl.T, tip_path=tip,
                     payload=float(sc.payload), reach=float(sum(sc.L)), exaggeration=exaggeration,
                     peak=peak)


def _as_frames(cases: Mapping[str, Any] | Any, frames: int, exaggeration: float) -> list[ArmFrames]:
    if not isinstance(cases, Mapping):
        cases = {"": cases}
    out = [arm_frames(sol, frames, exaggeration, label) for label, sol in cases.items()]
    if not out:
        raise ValueError("there is no motion to draw: no solved case")
    if len(out) > len(CASE_COLOURS):
        raise ValueError(f"at most {len(CASE_COLOURS)} cases can be drawn together (got {len(out)})")
    return out


def _peak_deg(arms: list[ArmFrames]) -> float:
    peak = max(a.peak for a in arms)
    return math.degrees(peak) if peak > 0 else 1.0


def _payload_size(mass: float) -> float:
    """Marker size (px) of a payload: grows with the cube root of the mass, 10 px at 0 kg."""
    return 10.0 + 6.0 * max(mass, 0.0) ** (1.0 / 3.0)


def _frame_traces(arm: ArmFrames, k: int, colour: str, opacity: float, peak: float,
                  show_scale: bool, tr: Callable[[str], str], ink: Mapping[str, str] = ARM_INK[False]) -> list[dict]:
    """The moving traces of one case at frame ``k``: links with motors, the payload (``ink``: the
    page's, :data:`ARM_INK`) — :func:`_frame_update`'s places and colours with everything else."""
    links, motors, payload = _frame_update(arm, k)
    name = arm.label or tr("arm")
    links.update(mode="lines", line=dict(color=colour, width=9), opacity=opacity, name=name, legendgroup=name,
                 hoverinfo="skip")
    motors.update(mode="markers", opacity=opacity, name=tr("motors"), legendgroup=name, showlegend=False,
                  hovertemplate=tr("joint") + " %{customdata[0]}: |δ| = %{customdata[1]:.3f}°<extra></extra>")
    motors["marker"].update(size=22, cmin=0.0, cmax=peak,
                            colorscale=[[i / (len(DEFLECTION_COLOURS) - 1), c]
                                        for i, c in enumerate(DEFLECTION_COLOURS)],
                            showscale=show_scale, line=dict(color=ink["outline"], width=2),
                            colorbar=dict(title=dict(text=tr("|deflection| (deg)"), side="right"),
                                          thickness=14, len=0.75))
    payload.update(mode="markers", opacity=opacity, name=tr("payload"), legendgroup=name, showlegend=False,
                   marker=dict(symbol="square", size=_payload_size(arm.payload), color=ink["payload"],
                               line=dict(color=ink["edge"], width=1)),
                   hovertemplate=tr("payload") + f" {arm.payload:g} kg<extra></extra>")
    return [links, motors, payload]


def _frame_update(arm: ArmFrames, k: int) -> list[dict]:
    """What frame ``k`` changes in the moving traces of one case (links, motors, payload): their
    places and the motors' colours.  Plotly merges a frame into the traces it names, so the rest
    (widths, colour scale, names, opacity) is given once, in the figure's first drawing — a
    61-frame figure is then built and sent as a fraction of the full traces."""
    p = arm.points[k]
    defl = np.degrees(np.abs(arm.deflection[k]))
    return [dict(type="scatter", x=p[:, 0].tolist(), y=p[:, 1].tolist()),
            dict(type="scatter", x=p[:-1, 0].tolist(), y=p[:-1, 1].tolist(), marker=dict(color=defl.tolist()),
                 customdata=[[i + 1, d] for i, d in enumerate(defl)]),
            dict(type="scatter", x=[float(p[-1, 0])], y=[float(p[-1, 1])])]


def _play_args(names: list[str], dt: float, speed: float) -> list:
    ms = max(int(round(1000.0 * dt / speed)), 1)
    return [names, dict(frame=dict(duration=ms, redraw=False), transition=dict(duration=0),
                        fromcurrent=True, mode="immediate")]


def arm_figure(cases: Mapping[str, Any] | Any, *, exaggeration: float = 1.0, frames: int = 61,
               ghost_opacity: float = 0.35, height: int = 560, font_size: int = 14,
               tr: Callable[[str], str] = _identity, dark: bool = False) -> Any:
    """The animated arm (a ``plotly.graph_objects.Figure``); see the module docstring.

    ``cases``: a Solution or ``{label: Solution}`` (the first solid, the rest ghosts);
    ``font_size``: of every text (projectors want ≥ 16); ``tr`` translates the figure's words;
    ``dark``: drawn for a dark page (light ink, :data:`ARM_INK`; the text and the background are
    the page's: no colour is set for them).
    """
    import plotly.graph_objects as go

    exaggeration, frames, _ = check_options(exaggeration, frames)
    arms = _as_frames(cases, frames, exaggeration)
    peak = _peak_deg(arms)
    reach = max(a.reach for a in arms)
    lim = 1.08 * reach
    opac = [1.0] + [float(ghost_opacity)] * (len(arms) - 1)
    colours = CASE_COLOURS[:len(arms)]
    ink = ARM_INK[bool(dark)]

    static = []
    a = np.linspace(0.0, 2.0 * math.pi, 181)
    static.append(dict(type="scatter", x=(reach * np.cos(a)).tolist(), y=(reach * np.sin(a)).tolist(),
                       mode="lines", line=dict(color=ink["reach"], width=1, dash="dot"),
                       name=tr("reach"), hoverinfo="skip", showlegend=False))
    for arm, colour, op in zip(arms, colours, opac):
        static.append(dict(type="scatter", x=arm.tip_path[:, 0].tolist(), y=arm.tip_path[:, 1].tolist(),
                           mode="lines", line=dict(color=colour, width=2, dash="dash"), opacity=max(op, 0.5),
                           name=tr("tip path"), legendgroup=arm.label, showlegend=False, hoverinfo="skip"))
    order = list(reversed(list(enumerate(zip(arms, colours, opac)))))  # ghosts first, beneath
    moving_index = []
    first = []
    for i, (arm, colour, op) in order:
        traces = _frame_traces(arm, 0, colour, op, peak, i == 0, tr, ink)
        moving_index += list(range(len(static) + len(first), len(static) + len(first) + len(traces)))
        first += traces

    t = arms[0].t
    names = [f"{k}" for k in range(frames)]
    fig_frames = []
    for k in range(frames):
        data = []
        for i, (arm, colour, op) in order:
            data += _frame_update(arm, k)
        fig_frames.append(dict(data=data, traces=moving_index, name=names[k]))
    dt = float(t[1] - t[0]) if frames > 1 else 0.0
    buttons = [dict(label=f"▶ {s:g}×", method="animate", args=_play_args(names, dt, s)) for s in SPEEDS]
    buttons.append(dict(label="↻ " + tr("loop"), method="animate",
                        args=[names * LOOPS, _play_args(names, dt, 1.0)[1] | dict(fromcurrent=False)]))
    buttons.append(dict(label=tr("pause"), method="animate",
                        args=[[None], dict(frame=dict(duration=0, redraw=False), mode="immediate",
                                           transition=dict(duration=0))]))
    # the steps' own labels (Plotly shows every few of them, wherever they fall: 0.03, 0.07, 0.13 …)
    # are hidden; round times are written under the rail instead (time_ticks), and every step has
    # the same short tick
    slider = dict(active=0, x=0.0, len=1.0, y=0.0, yanchor="top", pad=dict(t=40, b=10, l=0, r=0),
                  # its own colour: it would inherit the hidden labels' transparent font
                  currentvalue=dict(prefix="t = ", suffix=" s", font=dict(size=font_size, color=ink["text"])),
                  font=dict(color="rgba(0,0,0,0)", size=font_size), ticklen=4, minorticklen=4,
                  steps=[dict(label=f"{t[k]:.2f}", method="animate",
                              args=[[names[k]], dict(frame=dict(duration=0, redraw=False), mode="immediate",
                                                     transition=dict(duration=0))]) for k in range(frames)])
    span = float(t[-1] - t[0])
    # a step's place on the rail: Plotly keeps _STEP_INSET px free at both ends of the slider
    ticks = [dict(text=f"{v:g}", xref="paper", yref="paper", x=v / span, y=0.0, showarrow=False,
                  xanchor="center", yanchor="top", font=dict(size=font_size),
                  xshift=_STEP_INSET * (1.0 - 2.0 * v / span), yshift=-(40 + round(1.3 * font_size) + 10 + 25 + 6))
             for v in time_ticks(span)] if span > 0 else []
    # two rows of buttons (the speeds; loop and pause under them), so that they fit a phone's width
    row = font_size + 20
    menus = [dict(type="buttons", direction="left", showactive=False, x=0.0, y=1.0,
                  xanchor="left", yanchor="bottom", pad=dict(t=4, r=4, b=4 + b), buttons=part,
                  font=dict(size=font_size))
             for part, b in ((buttons[:len(SPEEDS)], row), (buttons[len(SPEEDS):], 0))]
    if dark:  # Plotly's buttons and slider are drawn light unless told
        for menu in menus:
            menu.update(bgcolor=ink["button"], bordercolor=ink["border"])
        slider.update(bgcolor=ink["rail"], bordercolor=ink["border"], activebgcolor=ink["grip"],
                      tickcolor=ink["border"])
    # built without Plotly's validation of every property of every frame (0.17 s of a 61-frame
    # figure, paid for each new result): the traces are the plain dicts above, checked by the
    # tests (a validated copy of the figure is equal, tests/test_animation.py)
    fig = go.Figure(data=static + first, frames=fig_frames, _validate=False)
    fig.update_layout(
        # the title at the very top, the two rows of buttons between it and the plot
        # (below the row of Plotly's tool buttons, which covered it on a phone)
        title=dict(text=_title(arms, tr), font=dict(size=font_size + 2), x=0.0, xanchor="left", xref="container",
                   y=1.0, yanchor="top", yref="container", pad=dict(t=8 + _TOOLBAR, l=10)),
        font=dict(size=font_size), height=height, margin=dict(l=10, r=10, t=90 + row + _TOOLBAR, b=10),
        showlegend=len(arms) > 1, legend=dict(orientation="h", y=1.02, yanchor="bottom", x=1, xanchor="right",
                                              traceorder="reversed"),
        updatemenus=menus, annotations=ticks,
        sliders=[slider], hovermode="closest")
    # the tick and axis text at the figure's size (the page's Plotly theme has its own, smaller)
    axis_text = dict(tickfont=dict(size=font_size), title_font=dict(size=font_size))
    fig.update_xaxes(range=[-lim, lim], title=dict(text="x (m)"), zeroline=False, constrain="domain", **axis_text)
    fig.update_yaxes(range=[-lim, lim], title=dict(text="y (m)"), zeroline=False, **axis_text,
                     scaleanchor="x", scaleratio=1, constrain="domain")
    return fig


#: Height of the row of Plotly's tool buttons (its mode bar) at the top right of the figure (px).
_TOOLBAR = 26
#: Pixels Plotly's slider keeps free at each end of its rail before the first and after the last step.
_STEP_INSET = 10.0
#: Most intervals between the round times written under the time slider: with 6 labels of up to
#: 4 characters they never collide, down to a 300 px slider at 20 px text.
_MOST_TICKS = 5


def time_ticks(tf: float) -> list[float]:
    """Round times for the time slider of a motion of ``tf`` s: multiples of 1, 2 or 5 × 10^k s from
    0 up to ``tf``, at most :data:`_MOST_TICKS` intervals (``tf`` itself when it is one of them)."""
    tf = float(tf)
    if not (math.isfinite(tf) and tf > 0):
        return []
    step = next(m * 10.0 ** e for e in range(math.floor(math.log10(tf / _MOST_TICKS)), 400)
                for m in (1, 2, 5) if m * 10.0 ** e >= tf / _MOST_TICKS * (1 - 1e-9))
    return [round(i * step, 12) for i in range(int(math.floor(tf / step * (1 + 1e-9))) + 1)]


def _title(arms: list[ArmFrames], tr: Callable[[str], str]) -> str:
    e = arms[0].exaggeration
    return tr("deflections drawn ×{factor}").format(factor=f"{e:g}") if e != 1 else tr("true deflections")


# -- GIF ---------------------------------------------------------------------------------------
def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def deflection_colour(value: float) -> tuple[int, int, int]:
    """RGB of ``value`` in [0, 1] on :data:`DEFLECTION_COLOURS` (linear between the stops)."""
    v = min(max(float(value), 0.0), 1.0) * (len(DEFLECTION_COLOURS) - 1)
    i = min(int(v), len(DEFLECTION_COLOURS) - 2)
    a, b = _rgb(DEFLECTION_COLOURS[i]), _rgb(DEFLECTION_COLOURS[i + 1])
    f = v - i
    return tuple(int(round(x + (y - x) * f)) for x, y in zip(a, b))


def _blend(colour: tuple[int, int, int], opacity: float, bg=(255, 255, 255)) -> tuple[int, int, int]:
    return tuple(int(round(c * opacity + b * (1 - opacity))) for c, b in zip(colour, bg))


def _gif_legend(d, arms, opac, peak, size, margin, font) -> None:
    """The colour bar of |deflection| and the case labels, along the bottom edge."""
    x0, y0, w, h = margin / 2, size - margin * 0.9, size * 0.3, max(8, size // 60)
    for i in range(int(w)):
        d.line([(x0 + i, y0), (x0 + i, y0 + h)], fill=deflection_colour(i / max(w - 1, 1)))
    d.text((x0, y0 + h + 2), f"|deflection| 0 to {math.degrees(peak):.3g} deg", fill=(20, 20, 20), font=font)
    x = x0 + w + size * 0.06
    for arm, colour, op in zip(arms, CASE_COLOURS, opac):
        if not arm.label:
            continue
        d.rectangle([x, y0, x + h * 2, y0 + h], fill=_blend(_rgb(colour), op))
        d.text((x + h * 2.5, y0 - h * 0.3), arm.label, fill=(20, 20, 20), font=font)
        x += h * 3 + d.textlength(arm.label, font=font) + size * 0.03


def arm_gif(cases: Mapping[str, Any] | Any, *, exaggeration: float = 1.0, frames: int = 51,
            speed: float = 1.0, size: int = 480, ghost_opacity: float = 0.35) -> bytes:
    """The animated arm as GIF bytes (looping), ``size`` × ``size`` px, at ``speed`` × real time.

    Frames are spaced evenly in time; their count is lowered when needed so that no frame is
    shorter than 20 ms (browsers slow shorter GIF frames down to 100 ms).
    """
    from PIL import Image, ImageDraw, ImageFont

    exaggeration, frames, speed = check_options(exaggeration, frames, speed)
    size = int(_check("size", size, 120, 2000))
    first = next(iter(cases.values()), None) if isinstance(cases, Mapping) else cases
    if first is None or not np.size(first.t):
        raise ValueError("there is no motion to draw: the solve produced no trajectory")
    tf = float(first.t[-1] - first.t[0])
    frames = max(2, min(frames, int(tf / speed / _MIN_GIF_DELAY) + 1))
    arms = _as_frames(cases, frames, exaggeration)
    peak = math.radians(_peak_deg(arms))
    reach = max(a.reach for a in arms)
    margin = 0.08 * size
    scale = (size - 2 * margin) / (2.2 * reach)
    cx, cy = size / 2, size / 2 + 0.03 * size

    def px(x, y):
        return cx + x * scale, cy - y * scale

    font = ImageFont.load_default(size=max(12, size // 28))
    opac = [1.0] + [float(ghost_opacity)] * (len(arms) - 1)
    delay = (tf / (frames - 1)) / speed
    images = []
    for k in range(frames):
        im = Image.new("RGB", (size, size), "white")
        d = ImageDraw.Draw(im)
        r = reach * scale
        d.ellipse([cx - r, cy - r, cx + r, cy + r], outline=(190, 190, 190), width=1)
        for arm, colour, op in zip(arms, CASE_COLOURS, opac):
            d.line([px(*p) for p in arm.tip_path], fill=_blend(_rgb(colour), 0.5 * op), width=1)
        for arm, colour, op in reversed(list(zip(arms, CASE_COLOURS, opac))):
            pts = [px(*p) for p in arm.points[k]]
            d.line(pts, fill=_blend(_rgb(colour), op), width=max(4, size // 60), joint="curve")
            rm = max(6, size // 45)
            for j, (x, y) in enumerate(pts[:-1]):
                fill = _blend(deflection_colour(abs(arm.deflection[k, j]) / peak), op)
                d.ellipse([x - rm, y - rm, x + rm, y + rm], fill=fill, outline=_blend((34, 34, 34), op), width=2)
            half = _payload_size(arm.payload) * size / 960
            x, y = pts[-1]
            d.rectangle([x - half, y - half, x + half, y + half], fill=_blend((51, 51, 51), op))
        e = arms[0].exaggeration
        label = f"t = {arms[0].t[k]:.2f} s" + (f"   deflection x{e:g}" if e != 1 else "")
        d.text((margin / 2, margin / 3), label, fill=(20, 20, 20), font=font)
        _gif_legend(d, arms, opac, peak, size, margin, font)
        images.append(im.convert("P", palette=Image.ADAPTIVE, colors=64))
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=max(int(round(delay * 1000 / 10)) * 10, 20), disposal=2)
    return buf.getvalue()


#: The still picture's ink: mid-tones, seen on a white and on a dark page alike (RGB).
PICTURE_INK = dict(reach=(150, 150, 150), path=(140, 140, 140), motor=(128, 128, 128), payload=(110, 110, 110))


def arm_picture(sol: Any, *, instants: int = 5, exaggeration: float = 1.0, size: int = 420) -> bytes:
    """A still picture (PNG bytes) of the motion: the arm at ``instants`` evenly spaced times, from
    faint (start) to solid (end), over the tip's path and the reach circle, at one scale.

    The background is transparent and the ink mid-tone (:data:`CASE_COLOURS`, :data:`PICTURE_INK`),
    so that the picture suits the app's light and dark theme alike.
    """
    from PIL import Image, ImageDraw

    exaggeration, instants, _ = check_options(exaggeration, instants)
    size = int(_check("size", size, 120, 2000))
    arm = arm_frames(sol, instants, exaggeration)
    scale = size * 0.84 / (2.2 * arm.reach)
    cx, cy = size / 2, size / 2

    def px(x, y):
        return cx + x * scale, cy - y * scale

    def rgba(rgb, opacity=1.0):
        return (*rgb, int(round(255 * opacity)))

    im = Image.new("RGBA", (size, size), (0, 0, 0, 0))
    d = ImageDraw.Draw(im)
    r = arm.reach * scale
    d.ellipse([cx - r, cy - r, cx + r, cy + r], outline=rgba(PICTURE_INK["reach"]), width=1)
    d.line([px(*p) for p in arm.tip_path], fill=rgba(PICTURE_INK["path"]), width=2)
    blue = _rgb(CASE_COLOURS[0])
    for k in range(instants):
        # each instant on a layer of its own, laid over the earlier ones (a drawn pixel of a
        # translucent colour would replace, not cover, what is under it)
        shade = 0.3 + 0.7 * k / max(instants - 1, 1)
        layer = Image.new("RGBA", im.size, (0, 0, 0, 0))
        dl = ImageDraw.Draw(layer)
        pts = [px(*p) for p in arm.points[k]]
        dl.line(pts, fill=rgba(blue), width=max(4, size // 70), joint="curve")
        rm = max(5, size // 55)
        for x, y in pts[:-1]:
            dl.ellipse([x - rm, y - rm, x + rm, y + rm], fill=rgba(PICTURE_INK["motor"]))
        x, y = pts[-1]
        half = _payload_size(arm.payload) * size / 960
        dl.rectangle([x - half, y - half, x + half, y + half], fill=rgba(PICTURE_INK["payload"]))
        alpha = layer.getchannel("A").point(lambda v: int(round(v * shade)))
        layer.putalpha(alpha)
        im = Image.alpha_composite(im, layer)
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()
