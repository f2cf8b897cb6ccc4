"""The moving arm (flexjoint.files.animation): geometry of the frames, the Plotly animation, the GIF."""
import json
import io
import math
import re

import numpy as np
import pytest
from colour_contrast import contrast as _contrast
from colour_contrast import luminance as _luminance
from PIL import Image

from flexjoint.files import animation as A
from flexjoint.model.kinematics import joint_positions
from flexjoint.model.layout import layout


@pytest.fixture(scope="module")
def two(solved):
    return {"least effort": solved("case41a_least_effort", modified_law=False),
            "least vibration": solved("case41b_least_vibration", modified_law=False)}


@pytest.fixture(scope="module")
def rigid_table1(solved_rigid):
    return solved_rigid("table1_base")


@pytest.fixture(scope="module")
def solved_three_link(solved):
    sol = solved("three_link_flexible")
    assert sol.t.size
    return sol


def drawn(fig, k):
    """The traces as Plotly draws them at frame ``k``: each frame's update merged into the trace it
    names (nested properties merged, arrays replaced), as ``Plotly.animate`` does."""
    def merge(base, update):
        out = dict(base)
        for key, value in update.items():
            out[key] = merge(out.get(key, {}), value) if isinstance(value, dict) else value
        return out
    data = [t.to_plotly_json() for t in fig.data]
    frame = fig.frames[k]
    for index, update in zip(frame.traces, frame.data):
        data[index] = merge(data[index], update.to_plotly_json())
    return data


def test_a_frame_carries_only_what_moves(two):
    fig = A.arm_figure(dict(two), exaggeration=20, frames=9)
    for frame in fig.frames:
        for update in frame.data:
            assert set(update.to_plotly_json()) <= {"type", "x", "y", "marker", "customdata"}
            assert set(update.to_plotly_json().get("marker", {})) <= {"color"}
    # merged, the last frame is the arm at tf: the tip of the first case at its end pose
    tip = [t for t in drawn(fig, 8) if t.get("marker", {}).get("symbol") == "square"][-1]
    sol = two["least effort"]
    assert tip["x"][0] == pytest.approx(sol.tip[0, -1], abs=1e-9) and tip["y"][0] == pytest.approx(sol.tip[1, -1], abs=1e-9)


def _angles(points):
    """Absolute link directions of drawn points (m, n + 1, 2) → relative joint angles (n, m)."""
    d = np.diff(points, axis=1)
    phi = np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=0)
    return np.diff(np.concatenate([np.zeros((phi.shape[0], 1)), phi], axis=1), axis=1).T


def test_true_frames_follow_the_solution(two):
    sol = two["least effort"]
    f = A.arm_frames(sol, frames=41)
    assert f.points.shape == (41, 3, 2) and f.deflection.shape == (41, 2)
    assert np.allclose(f.points[:, 0], 0.0)
    tip_x = np.interp(f.t, sol.t, sol.tip[0])
    assert np.allclose(f.points[:, -1, 0], tip_x, atol=2e-3)   # interpolated between samples
    assert np.allclose(np.linalg.norm(np.diff(f.points, axis=1), axis=2), sol.scenario.L)  # true lengths
    assert f.t[0] == sol.t[0] and f.t[-1] == sol.t[-1] and np.allclose(np.diff(f.t), np.diff(f.t)[0])


def test_exaggeration_scales_the_deflection_only(two):
    sol = two["least vibration"]
    lay = layout(2)
    e = 40.0
    f1, fe = A.arm_frames(sol, 31, 1.0), A.arm_frames(sol, 31, e)
    motor = np.array([np.interp(f1.t, sol.t, sol.x[r]) for r in lay.motor_angle])
    defl = np.array([np.interp(f1.t, sol.t, sol.x[r]) for r in lay.deflection])
    assert np.allclose(_angles(fe.points), motor + e * defl, atol=1e-9)
    assert np.allclose(_angles(f1.points), motor + defl, atol=1e-9)
    assert np.allclose(fe.deflection, f1.deflection)           # the colours stay the true deflection
    assert np.max(np.abs(fe.points - f1.points)) > 10 * np.max(np.abs(defl))  # visibly moved


def test_rigid_arm_has_no_deflection(rigid_table1):
    f = A.arm_frames(rigid_table1, 11, 50.0)
    assert np.all(f.deflection == 0.0)
    expect = joint_positions(np.array([np.interp(f.t, rigid_table1.t, a) for a in rigid_table1.link_angles]),
                             rigid_table1.scenario.L)[-1].T
    assert np.allclose(f.points[:, -1], expect)


@pytest.mark.parametrize("bad, words", [
    (dict(exaggeration=0.5), ["exaggeration", "1", "100"]),
    (dict(exaggeration=float("nan")), ["exaggeration"]),
    (dict(frames=1), ["frames", "2", "400"]),
    (dict(frames=2.5), ["frames", "whole number"]),
    (dict(speed=3), ["speed", "0.25", "2"]),
    (dict(speed="fast"), ["speed", "number"]),
])
def test_bad_options_name_the_option_and_range(bad, words):
    with pytest.raises(ValueError) as err:
        A.check_options(**bad)
    assert all(w in str(err.value) for w in words)


def test_no_motion_to_draw_is_a_message(two):
    empty = two["least effort"].__class__.__new__(two["least effort"].__class__)
    object.__setattr__(empty, "t", np.array([]))
    with pytest.raises(ValueError, match="no motion"):
        A.arm_frames(empty)


def test_figure_has_frames_controls_and_equal_scale(two):
    fig = A.arm_figure(dict(two), exaggeration=20, frames=25, font_size=18)
    assert len(fig.frames) == 25
    assert fig.layout.yaxis.scaleanchor == "x" and fig.layout.yaxis.scaleratio == 1
    assert tuple(fig.layout.xaxis.range) == tuple(fig.layout.yaxis.range)
    # the speeds in one row, loop and pause in a row under it (a phone's width holds them)
    speeds, controls = fig.layout.updatemenus
    assert speeds.pad.b > controls.pad.b and speeds.y == controls.y and speeds.yanchor == "bottom"
    buttons = speeds.buttons + controls.buttons
    labels = [b.label for b in buttons]
    assert labels[:4] == ["▶ 0.25×", "▶ 0.5×", "▶ 1×", "▶ 2×"] and "pause" in labels[-1]
    dt = two["least effort"].scenario.tf / 24
    durations = [b.args[1]["frame"]["duration"] for b in buttons[:4]]
    assert durations == [round(1000 * dt / s) for s in A.SPEEDS]
    loop = buttons[4]
    assert len(loop.args[0]) == 25 * A.LOOPS
    assert len(fig.layout.sliders[0].steps) == 25
    assert fig.layout.font.size == 18
    # one colour scale for both cases: cmax is the largest true deflection in degrees
    peak = max(math.degrees(np.max(np.abs(s.x[4:8:2]))) for s in two.values())
    motors = [tr for tr in drawn(fig, 0) if tr.get("marker", {}).get("cmax") is not None]
    assert motors and all(m["marker"]["cmax"] == pytest.approx(peak, rel=1e-12) for m in motors)
    moving = fig.frames[3].traces
    opacities = sorted({tr["opacity"] for i, tr in enumerate(drawn(fig, 3)) if i in moving})
    assert opacities == [0.35, 1.0]                      # the second case is a ghost


def test_nlink_figure_draws_every_joint(solved_three_link):
    fig = A.arm_figure(solved_three_link, frames=5)
    links = [tr for tr in drawn(fig, 2) if tr.get("line", {}).get("width") == 9]
    assert len(links[0]["x"]) == 4                       # base, two joints, tip


def test_gif_loops_with_real_time_frames(two):
    data = A.arm_gif(dict(two), exaggeration=30, frames=51, speed=1.0, size=240)
    im = Image.open(io.BytesIO(data))
    assert im.format == "GIF" and im.size == (240, 240) and im.info["loop"] == 0
    assert im.n_frames == 51 and im.info["duration"] == 20
    slow = Image.open(io.BytesIO(A.arm_gif(two["least effort"], frames=21, speed=0.25, size=160)))
    assert slow.n_frames == 21 and slow.info["duration"] == 200          # 0.05 s / 0.25
    fast = Image.open(io.BytesIO(A.arm_gif(two["least effort"], frames=200, speed=2.0, size=160)))
    assert fast.n_frames == 26 and fast.info["duration"] >= 20          # capped to ≥ 20 ms frames
    first = np.asarray(im.convert("RGB"))
    im.seek(40)
    assert np.any(first != np.asarray(im.convert("RGB")))              # the arm moves


def test_cli_animate_writes_gif_and_html(tmp_path, capsys):
    from flexjoint import cli

    gif, html = tmp_path / "arm.gif", tmp_path / "arm.html"
    code = cli.main(["animate", "--preset", "case41b_least_vibration", "--both", "--exaggeration", "30",
                     "--frames", "21", "--gif", str(gif), "--html", str(html)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert Image.open(gif).n_frames == 21
    text = html.read_text()
    assert "Plotly.newPlot" in text and "least vibration" in text
    assert not re.search(r"<script[^>]*\bsrc=", text)        # self-contained: plotly.js is inside
    assert f"gif: {gif}" in out and f"html: {html}" in out


@pytest.mark.parametrize("argv, words", [
    (["animate"], ["--gif", "--html"]),
    (["animate", "--gif", "/tmp/x.gif", "--exaggeration", "500"], ["--exaggeration", "1", "100"]),
    (["animate", "--gif", "/tmp/x.gif", "--speed", "0.1"], ["--speed", "0.25", "2"]),
    (["animate", "--gif", "/nonexistent-flexjoint-folder/x.gif"], ["--gif", "does not exist"]),
])
def test_cli_animate_bad_input_is_one_line(argv, words, capsys):
    from flexjoint import cli

    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and all(w in err for w in words), err


#: The app's light and dark page backgrounds (.streamlit/config.toml).
PAGES = {"light": (255, 255, 255), "dark": (14, 17, 23)}


def test_still_picture_of_the_motion(two):
    data = A.arm_picture(two["least effort"], instants=5, size=300)
    im = Image.open(io.BytesIO(data))
    assert im.format == "PNG" and im.size == (300, 300) and im.mode == "RGBA"
    alpha = np.asarray(im.getchannel("A"))
    assert (alpha == 0).mean() > 0.5 and alpha[0, 0] == 0         # a transparent background
    with pytest.raises(ValueError, match="frames"):
        A.arm_picture(two["least effort"], instants=1)


@pytest.mark.parametrize("page", PAGES)
def test_still_picture_reads_on_a_light_and_a_dark_page(two, page):
    """The arm (its last, solid instant) stands out from either theme's background: the picture is
    laid on it as the browser does, and its drawn pixels reach a contrast of 3:1 (links and motors)."""
    im = Image.open(io.BytesIO(A.arm_picture(two["least effort"], instants=5, size=300)))
    on_page = Image.alpha_composite(Image.new("RGBA", im.size, PAGES[page] + (255,)), im).convert("RGB")
    drawn = np.asarray(im.getchannel("A")) > 200                   # the solid instant, the motors
    contrast = [_contrast(px, PAGES[page]) for px in np.asarray(on_page)[drawn]]
    assert drawn.sum() > 300 and np.median(contrast) >= 3.0, (page, np.median(contrast))
    # the faint early instants are there too (less opaque than the last)
    faint = (np.asarray(im.getchannel("A")) > 20) & ~drawn
    assert faint.sum() > 300


def _ink(fig):
    motors = next(t for t in fig.data if t.name == "motors")
    payload = next(t for t in fig.data if t.name == "payload")
    reach = next(t for t in fig.data if t.name == "reach")
    return motors.marker.line.color, payload.marker.color, reach.line.color


def test_the_moving_arm_is_drawn_for_the_pages_theme(two):
    """Light ink on a dark page (motor rings, payload, reach circle, buttons, time slider), the
    files' dark ink on a white one; text and background are never fixed (the page's theme fills
    them: Streamlit's Plotly theme)."""
    light = A.arm_figure(two, exaggeration=20, frames=5)
    dark = A.arm_figure(two, exaggeration=20, frames=5, dark=True)
    for colour in _ink(dark):
        assert _contrast(colour, PAGES["dark"]) >= 4.5, colour
    for colour in _ink(light)[:2]:
        assert _contrast(colour, PAGES["light"]) >= 4.5, colour
    # every frame carries the same ink as the first drawing
    frame_motors = [t for t in drawn(dark, -1) if t.get("name") == "motors"]
    assert frame_motors and all(t["marker"]["line"]["color"] == _ink(dark)[0] for t in frame_motors)
    slider = dark.layout.sliders[0]
    assert all(_luminance(m.bgcolor) < 0.05 for m in dark.layout.updatemenus) and _luminance(slider.bgcolor) < 0.05
    assert all(m.bgcolor is None for m in light.layout.updatemenus)   # Plotly's own, as before
    for fig in (light, dark):
        assert fig.layout.paper_bgcolor is None and fig.layout.plot_bgcolor is None
        assert fig.layout.font.color is None and fig.layout.title.font.color is None


def test_the_unvalidated_figure_is_what_plotly_validates(two):
    """arm_figure skips Plotly's per-property validation (for speed): a validated copy is equal."""
    import plotly.graph_objects as go
    import plotly.io as pio
    fig = A.arm_figure(dict(two), exaggeration=10, frames=7)
    checked = go.Figure(fig.to_dict())          # raises on any invalid property
    assert json.loads(pio.to_json(checked)) == json.loads(pio.to_json(fig))


@pytest.mark.parametrize("tf", [0.85, 1.0])
def test_the_time_slider_shows_round_times_over_exactly_0_to_tf(preset, tf):
    """Issue 26.5: the slider's ticks sat at 0.03, 0.07, 0.13 … (every few of its 61 steps, as
    Plotly picks them); they are round times now, few enough never to collide, and the slider runs
    from 0 to tf exactly."""
    from flexjoint.solvers.solve import solve
    sol = solve(preset("table1_base", tf=tf))
    fig = A.arm_figure(sol, exaggeration=20)
    slider = fig.layout.sliders[0]
    assert [slider.steps[0].label, slider.steps[-1].label] == ["0.00", f"{tf:.2f}"]
    assert slider.font.color == "rgba(0,0,0,0)"             # the steps' own labels are not shown
    ticks = [(float(a.text), a.x) for a in fig.layout.annotations]
    values = [v for v, _x in ticks]
    assert values[0] == 0 and values[-1] <= tf and 3 <= len(values) <= 6
    step = values[1] - values[0]
    assert any(abs(step - m * 10.0 ** e) < 1e-9 for m in (1, 2, 5) for e in range(-3, 3))   # 1, 2 or 5 × 10^k
    assert all(abs(v - i * step) < 1e-9 for i, v in enumerate(values))
    assert all(x == pytest.approx(v / tf) for v, x in ticks)          # at their time on the rail


def test_round_times_for_any_final_time():
    for tf in (0.05, 0.3, 0.85, 1.0, 1.234, 3.0, 10.0):
        ticks = A.time_ticks(tf)
        assert ticks[0] == 0 and ticks[-1] <= tf + 1e-12 and 2 <= len(ticks) <= 6, (tf, ticks)
        assert all(f"{v:g}" == f"{round(v, 3):g}" for v in ticks)
