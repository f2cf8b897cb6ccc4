"""The charts on the app's page in its light or dark theme (issue 13.8): ``charts.on_screen``.

Every colour a chart fixes for its marks (lines, points, rules, text, scales' ranges) must stand
out from the dark theme's background once made for a dark page, the text colours are left to the
page's theme, and the spec the files are made from is not changed.
"""
from __future__ import annotations

import copy
import json
import re

import pytest
from colour_contrast import contrast as _contrast
from colour_contrast import luminance as _luminance
from test_charts import base, study  # noqa: F401 - the shared solve and the stiffness study

from flexjoint.files import charts

DARK_PAGE = "#0e1117"
WHITE = "#ffffff"
HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


def _colours(node, out=None, key=""):
    """Every #rrggbb string of a spec outside its data and its config, with the key it sits under."""
    out = [] if out is None else out
    if isinstance(node, dict):
        for k, v in node.items():
            if k not in ("datasets", "config", "data"):
                _colours(v, out, k)
    elif isinstance(node, list):
        for v in node:
            _colours(v, out, key)
    elif isinstance(node, str) and HEX.match(node):
        out.append((key, node))
    return out


@pytest.fixture(scope="module")
def every_chart(base):  # noqa: F811 - the fixture of test_charts
    from flexjoint.studies.payload import PayloadResult, SearchStep
    from flexjoint.status import Status

    steps = [SearchStep(index=i, payload=p, step=1.0, status=Status.CONVERGED if ok else Status.STALLED,
                        code=0 if ok else 1, message="m", end_error=0.0, nodes=10, wall_time=0.1)
             for i, (p, ok) in enumerate([(0, True), (2, False), (1.5, True)])]
    search = PayloadResult(method="paper", status=Status.CONVERGED, payload=1.5, message="converged: r",
                           history=steps)
    two = {"least effort": base, "least vibration": base}
    out = {f"{q}_1": charts.time_series(two, q, 1) for q in charts.QUANTITIES}
    out.update(torque=charts.torque(two, 1), workspace=charts.workspace(two),
               arm=charts.arm_scrubber(two), costates=charts.costates(base),
               search=charts.search_history(search, {"least effort (paper)": 11.3}),
               payload=charts.payload_vs_stiffness(study()), deflection=charts.deflection_vs_stiffness(study()),
               vibration=charts.vibration_vs_stiffness(study()), empty=charts.time_series(None, "deflection", 1))
    return {name: chart.to_dict(validate=False) for name, chart in out.items()}


def test_every_fixed_colour_stands_out_on_the_dark_page(every_chart):
    """Lines, points, rules and the arm's ink at 3:1 at least on the dark background (the reach
    circle, a thin dashed guide, is light grey already)."""
    bad = []
    for name, spec in every_chart.items():
        dark = charts.on_screen(spec, dark=True)
        for key, colour in _colours(dark):
            if _contrast(colour, DARK_PAGE) < 3:
                bad.append(f"{name}: {key} {colour} {_contrast(colour, DARK_PAGE):.2f}:1")
    assert not bad, "\n".join(bad)
    # and without the adaptation some would not (the test can fail)
    before = [c for spec in every_chart.values() for _, c in _colours(spec) if _contrast(c, DARK_PAGE) < 3]
    assert {"#222222", "#1f5fa8"} <= {c.lower() for c in before}


def test_the_text_colours_are_left_to_the_page_and_the_grid_suits_both(every_chart):
    for spec in every_chart.values():
        for dark in (False, True):
            config = charts.on_screen(spec, dark=dark)["config"]
            assert "subtitleColor" not in config.get("title", {})       # the theme's text colour
            assert config["axis"]["gridColor"] == charts.SCREEN_GRID
    assert charts.on_screen(every_chart["arm"], dark=True)["config"]["text"]["color"] == charts.DARK_TEXT
    assert "text" not in charts.on_screen(every_chart["arm"])["config"]          # Vega's black on white


def test_a_light_page_keeps_the_files_colours_and_the_files_spec_is_not_changed(every_chart):
    for spec in every_chart.values():
        kept = copy.deepcopy(spec)
        light = charts.on_screen(spec, dark=False)
        charts.on_screen(spec, dark=True)
        assert spec == kept                                            # the files' spec, untouched
        assert _colours(light) == _colours(spec)
    files = json.dumps(every_chart["workspace"])
    assert "#444444" in files and "#e4e4e4" in files                   # the files' subtitle and grid


def test_the_dark_colours_keep_their_meaning():
    """Each replacement is lighter than the colour it replaces and of a similar hue (red stays red)."""
    for old, new in charts.DARK_COLOURS.items():
        assert _luminance(new) > _luminance(old)
        assert _contrast(new, DARK_PAGE) >= 4.5 and _contrast(old, WHITE) >= 4.5
        ro, go, bo = (int(old[i:i + 2], 16) for i in (1, 3, 5))
        rn, gn, bn = (int(new[i:i + 2], 16) for i in (1, 3, 5))
        assert max((ro, "r"), (go, "g"), (bo, "b"))[1] == max((rn, "r"), (gn, "g"), (bn, "b"))[1] or \
            max(ro, go, bo) - min(ro, go, bo) < 16                      # greys stay grey
