"""The server's long-lived objects are frozen out of the garbage collector's scans
(:mod:`flexjoint.app.heap`): once per page, and then a full collection visits only what is new."""
from __future__ import annotations

import gc

from app_helpers import open_page
from flexjoint.app import heap
from flexjoint.files.presets import load_preset


def test_settle_freezes_once_per_name():
    name = "test: settle once"
    before = gc.get_freeze_count()
    assert heap.settle(name) is True
    assert gc.get_freeze_count() >= before
    assert name in heap.settled()
    kept = [[] for _ in range(1000)]        # made after the freeze: the collector still sees them
    tracked = {id(o) for o in gc.get_objects()}
    assert all(id(o) in tracked for o in kept)
    assert heap.settle(name) is False        # the second time: nothing done
    cycle = []
    cycle.append(cycle)
    del cycle
    assert gc.collect() >= 1                 # garbage made since is still collected


def test_a_page_run_freezes_its_imports():
    open_page("single_solve", load_preset("table1_base"))
    assert "page single_solve" in heap.settled()
    # numpy, scipy, pandas, Altair and the app: well over 100 000 objects out of the scans (measured
    # in the server: some 250 000, and 18 000 left to visit after a live-mode session)
    assert gc.get_freeze_count() > 100_000, gc.get_freeze_count()
