"""The app's router: the page list, ``st.navigation`` and what every page view does first.

``app.py`` calls :func:`run_router`; every page starts with :func:`require_router`.

The page scripts live in ``app_pages/``, not ``pages/``: Streamlit treats a ``pages/`` folder
next to the main script as an old-style multipage app (``PagesManager`` decides this once per
process, from that folder's existence, until ``st.navigation`` first runs).  On a fresh server
the first sessions raced that switch, and those that lost got Streamlit's own page list, the
page alone, without the router's sidebar or the wide layout.  With no ``pages/`` folder every
run, from the first request on, goes through ``app.py`` and ``st.navigation`` below.
"""
from __future__ import annotations

import logging
import threading

import streamlit as st

from flexjoint.app import APP_ROOT, derivation_cache, guard, heap, i18n, job_widgets, link, live_view, state
from flexjoint.app.i18n import N_, _
from flexjoint.app.sidebar import sidebar

__all__ = ["PAGES", "run_router", "require_router", "warm_up"]

#: The pages: script (relative to :data:`~flexjoint.app.APP_ROOT`), title, URL path (None: home).
#: The scripts are in ``app_pages/``; a ``pages/`` folder must not exist (see the module's text).
PAGES = (
    ("app_pages/home.py", N_("Home"), None),
    ("app_pages/derivation.py", N_("Model derivation"), "derivation"),
    ("app_pages/single_solve.py", N_("Single solve"), "single_solve"),
    ("app_pages/max_payload.py", N_("Maximum payload"), "max_payload"),
    ("app_pages/stiffness.py", N_("Stiffness study"), "stiffness"),
    ("app_pages/sweeps.py", N_("Sweeps and maps"), "sweeps"),
)

#: Set while :func:`run_router` runs a page in this thread (Streamlit runs a script in one thread).
_routing = threading.local()


def warm_up() -> None:
    """Start the worker processes, and derive the model for the derivation page's default view,
    in the background (cheap after the first call).  Neither may stop the page: a failure (a worker
    that cannot start, BrokenPipeError) is logged, and the first job starts its pool itself."""
    for step in (lambda: job_widgets.runner().warm_up(), derivation_cache.derive_in_background):
        try:
            step()
        except Exception:  # noqa: BLE001 - a head start only; the page runs without it
            logging.getLogger("flexjoint.app").warning("flexjoint: the warm-up failed", exc_info=True)


@state.whole_run
def run_router() -> None:
    """The app: page config, ``st.navigation`` over :data:`PAGES`, shared sidebar, the page.

    The sidebar is guarded (:mod:`~flexjoint.app.guard`): an unexpected error there shows a
    message in its place and the page still runs.  The session's scenario is restored from the
    page's link when the session is new, and written to it on every run and on every change
    (:mod:`~flexjoint.app.link`, :func:`~flexjoint.app.state.set_scenario`).
    """
    i18n.init()
    st.set_page_config(page_title=_("Flexjoint — flexible-joint arm"), page_icon="🦾", layout="wide",
                       initial_sidebar_state="auto")  # closed on a phone, open on wider screens
    pages = [st.Page(str(APP_ROOT / path), title=_(title), default=url is None,
                     **({"url_path": url} if url else {})) for path, title, url in PAGES]
    page = st.navigation(pages, position="sidebar")
    state.init()
    i18n.apply_direction()
    guard.guarded_call(N_("link of this page"), link.restore)
    warm_up()
    with st.sidebar:    # in live mode its panel draws the scenario summary (it follows the sliders)
        guard.guarded_call(N_("sidebar"), sidebar, summary=not live_view.draws_summary(page.url_path))
    state.show_flash()
    guard.guarded_call(N_("link of this page"), link.sync)
    guard.guarded_call(N_("link of this page"), i18n.sync_link)
    _routing.active = True
    try:
        page.run()
    finally:
        _routing.active = False
        # the page's imports and cached resources out of the collector's scans (once per page)
        heap.settle(f"page {page.url_path or 'home'}")


def require_router() -> None:
    """First line of every page: the page runs under ``app.py``'s router, or says how to start it.

    Under ``streamlit run app.py`` every page runs inside :func:`run_router`.  A page script
    started on its own (``streamlit run app_pages/home.py``) would miss the shared sidebar and
    scenario: it shows how to start the app and stops.
    """
    if getattr(_routing, "active", False):
        return
    st.error(_("This page is part of the Flexjoint app: start it with `streamlit run app.py`."))
    st.stop()
