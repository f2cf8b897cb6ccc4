"""The app's router: the page list, ``st.navigation`` and what every page view does first.

``app.py`` calls :func:`run_router`; every page starts with :func:`require_router`.
"""
from __future__ import annotations

import streamlit as st

from flexjoint.app import APP_ROOT, derivation_cache, job_widgets, state
from flexjoint.app.sidebar import sidebar

__all__ = ["PAGES", "run_router", "require_router", "warm_up"]

#: The pages: script (relative to :data:`~flexjoint.app.APP_ROOT`), title, URL path (None: home).
PAGES = (
    ("pages/home.py", "Home", None),
    ("pages/derivation.py", "Model derivation", "derivation"),
    ("pages/single_solve.py", "Single solve", "single_solve"),
    ("pages/max_payload.py", "Maximum payload", "max_payload"),
    ("pages/stiffness.py", "Stiffness study", "stiffness"),
)


def warm_up() -> None:
    """Start the worker processes, and derive the model for the derivation page's default view,
    in the background (cheap after the first call)."""
    job_widgets.runner().warm_up()
    derivation_cache.derive_in_background()


def run_router() -> None:
    """The app: page config, ``st.navigation`` over :data:`PAGES`, shared sidebar, the page."""
    st.set_page_config(page_title="Flexjoint — flexible-joint arm", page_icon="🦾", layout="wide",
                       initial_sidebar_state="expanded")
    pages = [st.Page(str(APP_ROOT / path), title=title, default=url is None,
                     **({"url_path": url} if url else {})) for path, title, url in PAGES]
    page = st.navigation(pages, position="sidebar")
    state.init()
    warm_up()
    sidebar()
    state.show_flash()
    page.run()


def require_router() -> None:
    """Make sure a page runs under ``app.py``'s router (first line of every page).

    Streamlit treats an app with a ``pages/`` folder as an old-style multipage app until
    ``st.navigation`` has run once in the process: a fresh server's first visitor of a page
    URL would get that page alone, without the router's sidebar and shared scenario.  In
    that case this runs ``app.py`` in its place (which switches the process to
    ``st.navigation`` and runs the page under it) and stops the bare run.
    """
    from streamlit.runtime.pages_manager import PagesManager
    if not PagesManager.uses_pages_directory:
        return
    PagesManager.uses_pages_directory = False
    run_router()
    st.stop()
