"""Newest-wins hand-off between the receiver and the processing thread: one slot, no queue."""

from __future__ import annotations

import threading
from typing import Generic, TypeVar

T = TypeVar("T")


class LatestSlot(Generic[T]):
    """Holds at most one item; a new item replaces an untaken one, which counts as skipped."""

    def __init__(self) -> None:
        self._item: T | None = None
        self._ready = threading.Condition()
        self.put_count = 0
        self.skipped = 0

    def put(self, item: T) -> bool:
        """Offer `item`; True if it replaced one the consumer had not taken (a skipped item)."""
        with self._ready:
            replaced = self._item is not None
            self._item = item
            self.put_count += 1
            self.skipped += replaced
            self._ready.notify()
            return replaced

    def take(self, timeout: float | None = None) -> T | None:
        """The newest item, waiting up to `timeout` seconds; None if nothing came."""
        with self._ready:
            if self._item is None:
                self._ready.wait(timeout)
            item, self._item = self._item, None
            return item

    def count_skipped(self) -> None:
        """Count one item the consumer took but chose not to act on."""
        with self._ready:
            self.skipped += 1

    def drop(self) -> bool:
        """Discard the item waiting, if any (counted as skipped); True if there was one."""
        with self._ready:
            had = self._item is not None
            self._item = None
            self.skipped += had
            return had
