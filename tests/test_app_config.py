"""The app's deployment settings (``.streamlit/config.toml``), read as Streamlit reads them.

* no internal error details for visitors (issue 5);
* no source-file watcher: when a session starts, the watcher rescans every loaded module
  (numpy, scipy, sympy, altair, ...); measured with ``benchmarks/app_paint.py``, that held back
  a new visitor's first page by 0.2–0.4 s (issue 4, first paint);
* the upload limit is the preset parser's own limit, so a file the uploader accepts is one the
  parser reads, and a larger one is refused by both.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from flexjoint.files.presets import MAX_PRESET_BYTES

CONFIG = Path(__file__).resolve().parent.parent / ".streamlit" / "config.toml"


def _config() -> dict:
    return tomllib.loads(CONFIG.read_text(encoding="utf-8"))


def test_visitors_never_see_internal_error_details():
    assert _config()["client"]["showErrorDetails"] == "none"


def test_no_file_watcher_in_the_deployed_app():
    assert _config()["server"]["fileWatcherType"] == "none"


def test_upload_limit_matches_the_preset_parser():
    assert _config()["server"]["maxUploadSize"] * 1024 * 1024 == MAX_PRESET_BYTES


def test_streamlit_accepts_every_option():
    """Every option is one Streamlit knows, with a value of its type (a typo would be ignored)."""
    from streamlit import config as st_config
    options = st_config.get_config_options()
    for section, values in _config().items():
        for name, value in values.items():
            key = f"{section}.{name}"
            assert key in options, key
            default = options[key].default_val
            if default is not None:
                assert isinstance(value, type(default)) or (isinstance(default, float) and isinstance(value, int)), key
