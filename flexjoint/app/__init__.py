"""The Streamlit app: the only part of the package that imports Streamlit.

One module per room, so that a reader finds each by its name:

===================  ==========================================================================
``router``           the page list, ``st.navigation``, the first line of every page
``guard``            the shared parts of a page drawn so that an error there never takes it down
``link``             the scenario in the page's query parameters (kept across a server restart)
``state``            the session's scenario (``fj.*`` keys of ``st.session_state``), flash messages
``text``             Markdown-safe text and error messages
``sidebar``          the preset picker and the current scenario's key values
``editors``          the scenario editors: quick form, every field, weightings, save / upload
``figures``          charts serialised once per result, with PNG / SVG and file downloads
``derivation_cache`` the sympy derivation cached per server, derived in the background
``job_widgets``      solves and background jobs as the pages use them: Run / Stop, progress
``jobs``             the job runner (worker processes); standard library only at import time
===================  ==========================================================================

:data:`APP_ROOT` is the folder of ``app.py``; :data:`PAGES_DIR` holds the page scripts
(``app_pages/``: a ``pages/`` folder would make Streamlit treat the app as an old-style
multipage app, see :mod:`flexjoint.app.router`).
"""
from pathlib import Path

#: The folder of ``app.py`` (the router script Streamlit runs).
APP_ROOT = Path(__file__).resolve().parents[2]
#: The folder of the page scripts.
PAGES_DIR = APP_ROOT / "app_pages"
