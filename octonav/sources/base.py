"""Frames, source errors and the `Source` base class with frame windowing."""

from __future__ import annotations

import abc
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, ClassVar, Self

import numpy as np

from octonav.sources.errors import FrameError, SourceError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Frame:
    """One timestamped sensor frame: points or a depth image, with extrinsic and pose."""

    stamp: float
    source: str
    topic: str
    frame_id: str
    points: np.ndarray | None = None
    depth: np.ndarray | None = None
    intrinsics: Any = None
    extrinsic: np.ndarray | None = None
    pose: np.ndarray | None = None
    index: int = 0
    meta: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def data(self) -> np.ndarray:
        """Points `(N, 3+)` or depth `(H, W)`, whichever the frame holds."""
        return self.points if self.points is not None else self.depth  # type: ignore[return-value]


Loader = Callable[[], Frame]


class Source(abc.ABC):
    """A context-managed recording that iterates `Frame`s within a window.

    The window: frames whose time since the recording's start lies in `[start, end]` seconds,
    of those the first `skip` dropped, then at most `n_frames`.
    """

    name: ClassVar[str] = "source"
    suffixes: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        path: Path | str,
        *,
        topic: str | None = None,
        n_frames: int | None = None,
        skip: int = 0,
        start: float | None = None,
        end: float | None = None,
    ) -> None:
        self.path = Path(path)
        self.topic = topic
        self.n_frames = n_frames
        self.skip = skip
        self.start = start
        self.end = end
        self.errors: list[str] = []
        self.is_open = False

    def __enter__(self) -> Self:
        if not self.path.exists():
            raise SourceError(f"{self.path}: no such file or folder")
        self.open()
        self.is_open = True
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
        self.is_open = False

    def open(self) -> None:
        """Open the recording (read headers, check topics)."""
        return None

    def close(self) -> None:
        """Release what `open` acquired."""
        return None

    @abc.abstractmethod
    def items(self) -> Iterator[tuple[float, Loader]]:
        """Yield `(seconds since the recording's start, loader)` in time order, loading lazily."""

    def duration(self) -> float | None:
        """Recording length in seconds, where known before reading."""
        return None

    def describe(self) -> dict[str, Any]:
        """What the source reads (for reports)."""
        return {"source": self.name, "path": str(self.path), "topic": self.topic}

    def __iter__(self) -> Iterator[Frame]:
        if not self.is_open:
            raise SourceError(f"{self.path}: source used outside its `with` block")
        skipped = taken = 0
        for offset, load in self.items():
            if self.start is not None and offset < self.start - 1e-9:
                continue
            if self.end is not None and offset > self.end + 1e-9:
                break
            if skipped < self.skip:
                skipped += 1
                continue
            if self.n_frames is not None and taken >= self.n_frames:
                break
            try:
                frame = load()
            except FrameError as exc:
                self.errors.append(str(exc))
                log.warning("skipped frame: %s", exc)
                continue
            taken += 1
            yield frame
