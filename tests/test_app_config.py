"""The app's deployment settings (``.streamlit/config.toml``), read as Streamlit reads them.

* no internal error details for visitors (issue 5);
* no source-file watcher: when a session starts, the watcher rescans every loaded module
  (numpy, scipy, sympy, altair, ...); measured with ``benchmarks/app_paint.py``, that held back
  a new visitor's first page by 0.2–0.4 s (issue 4, first paint);
* one upload limit, the preset parser's 1 MiB (1,048,576 bytes): Streamlit's ``maxUploadSize``
  counts in 10^6 bytes, so it is set above the limit (but not far above) and the app's own check
  decides, with a message naming the size and the limit (issue 17.4).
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


def test_streamlit_lets_the_app_decide_the_upload_limit():
    streamlit_limit = _config()["server"]["maxUploadSize"] * 10**6   # Streamlit's unit: 10^6 bytes
    assert MAX_PRESET_BYTES == 1024 * 1024
    assert MAX_PRESET_BYTES < streamlit_limit <= 4 * MAX_PRESET_BYTES


def test_the_app_refuses_one_byte_over_a_mebibyte_naming_size_and_limit():
    from flexjoint.app.editors import upload_too_large
    assert upload_too_large(MAX_PRESET_BYTES) is None
    message = upload_too_large(MAX_PRESET_BYTES + 1)
    assert "1,048,577 bytes" in message and "1,048,576 bytes (1 MiB)" in message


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
