"""The app's deployment settings (``.streamlit/config.toml``), read as Streamlit reads them.

* no internal error details for visitors (issue 5);
* no source-file watcher: when a session starts, the watcher rescans every loaded module
  (numpy, scipy, sympy, altair, ...); measured with ``benchmarks/app_paint.py``, that held back
  a new visitor's first page by 0.2–0.4 s (issue 4, first paint);
* one upload limit, the preset parser's 1 MiB (1,048,576 bytes): Streamlit's ``maxUploadSize``
  counts in 10^6 bytes, so it is set above the limit (but not far above) and the app's own check
  decides, with a message naming the size and the limit (issue 17.4);
* two themes, light and dark, sharing the fonts: the app follows the browser's preference and the
  menu offers the choice (issue 13.8).
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from colour_contrast import contrast as _contrast
from colour_contrast import luminance as _luminance

from flexjoint.files.presets import MAX_PRESET_BYTES

CONFIG = Path(__file__).resolve().parent.parent / ".streamlit" / "config.toml"


def _config() -> dict:
    return tomllib.loads(CONFIG.read_text(encoding="utf-8"))


def test_visitors_never_see_internal_error_details():
    assert _config()["client"]["showErrorDetails"] == "none"


def test_no_file_watcher_in_the_deployed_app():
    assert _config()["server"]["fileWatcherType"] == "none"


def test_streamlit_lets_the_app_decide_the_upload_limit():
    streamlit_limit = _config()["server"]["maxUploadSize"] * 10**6   # Streamlit's unit: 10^6 bytes
    assert MAX_PRESET_BYTES == 1024 * 1024
    assert MAX_PRESET_BYTES < streamlit_limit <= 4 * MAX_PRESET_BYTES


def test_the_app_refuses_one_byte_over_a_mebibyte_naming_size_and_limit():
    from flexjoint.app.editors import upload_too_large
    assert upload_too_large(MAX_PRESET_BYTES) is None
    message = upload_too_large(MAX_PRESET_BYTES + 1)
    assert "1,048,577 bytes" in message and "1,048,576 bytes (1 MiB)" in message


def _options(table: dict, prefix: str = ""):
    """(dotted key, value) of every option of the file; sub-tables ([theme.dark]) are sections."""
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        if isinstance(value, dict):
            yield from _options(value, key)
        else:
            yield key, value


def test_streamlit_accepts_every_option():
    """Every option is one Streamlit knows, with a value of its type (a typo would be ignored)."""
    from streamlit import config as st_config
    options = st_config.get_config_options()
    keys = [key for key, _ in _options(_config())]
    assert "theme.dark.backgroundColor" in keys and "theme.fontFaces" in keys
    for key, value in _options(_config()):
        assert key.count(".") >= 1 and key in options, key
        default = options[key].default_val
        if default is not None:
            assert isinstance(value, type(default)) or (isinstance(default, float) and isinstance(value, int)), key


def test_a_light_and_a_dark_theme_the_browser_chooses_between():
    """Both themes are defined and none is forced: with [theme.light] and [theme.dark] and no
    ``theme.base``, Streamlit follows the browser's prefers-color-scheme, and its menu offers
    System / Light / Dark."""
    theme = _config()["theme"]
    assert "base" not in theme                      # a base would force one theme
    light, dark = theme["light"], theme["dark"]
    for colours in (light, dark):
        assert {"primaryColor", "backgroundColor", "secondaryBackgroundColor", "textColor"} <= set(colours)
        assert _contrast(colours["textColor"], colours["backgroundColor"]) >= 7        # WCAG AAA text
        assert _contrast(colours["textColor"], colours["secondaryBackgroundColor"]) >= 7  # the sidebar
        assert _contrast(colours["primaryColor"], colours["backgroundColor"]) >= 3      # links, sliders
    assert _luminance(light["backgroundColor"]) > 0.9 and _luminance(dark["backgroundColor"]) < 0.02
    # the colours the rest of the app draws for either page match these backgrounds
    from flexjoint.files import charts
    assert charts.DARK_TEXT.lower() == dark["textColor"].lower()


def test_both_themes_share_the_fonts():
    """The font and the Vazirmatn faces (the Persian pages) are set once, under [theme], which both
    themes extend; neither theme sets a font of its own, and the faces' files are served."""
    theme = _config()["theme"]
    assert "Vazirmatn" in theme["font"]
    faces = theme["fontFaces"]
    assert {f["family"] for f in faces} == {"Vazirmatn"} and {f["weight"] for f in faces} == {400, 700}
    for face in faces:
        assert face["url"].startswith("app/static/")            # served by this server (enableStaticServing)
        assert (CONFIG.parent.parent / "static" / face["url"].removeprefix("app/static/")).is_file()
    assert _config()["server"]["enableStaticServing"] is True
    for name in ("light", "dark"):
        assert not {"font", "fontFaces", "headingFont", "codeFont"} & set(theme[name]), name


def test_the_menu_with_the_theme_choice_is_shown():
    """``minimal`` hides the whole menu when the app defines no menu items (and with it the theme
    choice); ``viewer`` shows it and still hides the developer options."""
    assert _config()["client"]["toolbarMode"] == "viewer"
