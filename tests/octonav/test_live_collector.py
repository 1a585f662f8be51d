"""The live run's garbage collector: what exists at the start frozen (never traversed again by a
collection), the collections of the run counted per generation, everything undone afterwards."""

from __future__ import annotations

import gc

import pytest

from octonav.runs.live.collector import frozen_collector


def test_start_up_objects_are_frozen_and_collections_are_counted() -> None:
    assert gc.get_freeze_count() == 0
    with frozen_collector() as pauses:
        frozen = gc.get_freeze_count()
        assert pauses.frozen_objects > 1000 and frozen > 1000  # pytest, numpy, octonav: all
        # What a full collection traverses is only what the block made, not start-up's.
        assert len(gc.get_objects(generation=2)) < frozen / 10
        ring: list[object] = []
        ring.append(ring)  # a reference cycle only the cyclic collector frees
        del ring
        gc.collect(0)
        gc.collect()
        assert pauses.collections[0] >= 1 and pauses.collections[2] >= 1
        assert all(p >= 0.0 for p in pauses.max_pause_ms) and pauses.max_pause_ms[2] > 0.0
    assert gc.get_freeze_count() == 0 and pauses.callback not in gc.callbacks
    report = pauses.report()
    assert set(report) == {"frozen_objects", "collections", "max_pause_ms"}
    assert report["collections"] == pauses.collections


def test_the_collector_is_unfrozen_when_the_block_raises() -> None:
    with pytest.raises(RuntimeError, match="the run failed"), frozen_collector() as pauses:
        raise RuntimeError("the run failed")
    assert gc.get_freeze_count() == 0 and pauses.callback not in gc.callbacks
