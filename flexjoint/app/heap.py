"""The server's long-lived objects, frozen out of the garbage collector's scans.

Streamlit ends every script run with a full collection (``gc.collect(2)``, its option
``runner.postScriptGC``), and Python's own collector runs one now and then.  A full collection
visits every object the collector tracks: with numpy, scipy, pandas, Altair and sympy imported
and the derivation cached, a few hundred thousand, almost all of them alive until the server
stops.  Measured in one process after a live-mode session: 263 000 objects, 0.135 s a
collection on this 2-core machine, and 0.3-0.4 s in the server while Chromium drew the page
beside it — at the end of every run, with the interpreter lock held, so the run's last
messages (and the next run) waited for it.

:func:`settle` collects once and then freezes what is still alive (``gc.freeze``: moved to a
permanent generation the collector no longer visits): once per process for each page (its
imports and its cached resources), and when the background derivation has finished.  After
that the same collection visits the objects made since, some tens of thousands (8.6 ms in the
measurement above).  Streamlit's collection after each run stays on, and so the memory of the
sessions' short-lived objects is still given back as before; what is frozen is what the process
keeps anyway (modules, caches).  A frozen object that becomes garbage later is freed by its
reference count, as every object is, only not by the cycle collector: that matters for a few
objects of the first run of each page, at most.
"""
from __future__ import annotations

import gc
import threading

__all__ = ["settle", "settled"]

_settled: set[str] = set()
_lock = threading.Lock()


def settle(what: str) -> bool:
    """The first time for ``what`` in this process: collect the garbage, then freeze every object
    still alive out of later collections.  Returns whether it did (False: done before)."""
    with _lock:
        if what in _settled:
            return False
        _settled.add(what)
    gc.collect()
    gc.freeze()
    return True


def settled() -> frozenset[str]:
    """What has been settled in this process."""
    with _lock:
        return frozenset(_settled)
