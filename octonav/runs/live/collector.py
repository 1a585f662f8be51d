"""Python's cyclic garbage collector during a live run: start-up's objects frozen, pauses timed.

A collection of the oldest generation traverses every container object the process holds, and
after the imports of a live run (KISS-ICP, Open3D, pydantic, rich, the pipeline) that is tens of
thousands: one such pass took 35 ms in the live process on the 2-core machine, a p99 spike on
whichever scan it fell. `gc.freeze()` (CPython ≥ 3.7) moves what exists when the run starts into
a permanent generation that collections skip, so a pass traverses only what the run made since.
The pauses are timed (gc.callbacks) and reported in live.json's `collector`.
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any


@dataclass
class CollectorPauses:
    """Collections per generation during the run and the longest pause of each (ms)."""

    frozen_objects: int = 0
    collections: list[int] = field(default_factory=lambda: [0, 0, 0])
    max_pause_ms: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    _began: float = 0.0

    def callback(self, phase: str, info: dict[str, Any]) -> None:
        """gc's callback: the start and the end of each collection."""
        if phase == "start":
            self._began = time.perf_counter()
            return
        generation = int(info.get("generation", 2))
        pause = (time.perf_counter() - self._began) * 1e3
        self.collections[generation] += 1
        self.max_pause_ms[generation] = max(self.max_pause_ms[generation], pause)

    def report(self) -> dict[str, Any]:
        """live.json's `collector` block."""
        return {"frozen_objects": self.frozen_objects, "collections": list(self.collections),
                "max_pause_ms": [round(p, 2) for p in self.max_pause_ms]}  # fmt: skip


@contextlib.contextmanager
def frozen_collector() -> Iterator[CollectorPauses]:
    """Freeze what exists now (after one full collection), time the collections of the block;
    unfreeze afterwards (a benchmark runs several live runs in one process)."""
    gc.collect()
    gc.freeze()
    pauses = CollectorPauses(frozen_objects=gc.get_freeze_count())
    gc.callbacks.append(pauses.callback)
    try:
        yield pauses
    finally:
        gc.callbacks.remove(pauses.callback)
        gc.unfreeze()


__all__ = ["CollectorPauses", "frozen_collector"]
