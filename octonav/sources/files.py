"""Shared base for sources that are a file or a folder of files, one frame per file."""

from __future__ import annotations

import abc
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from octonav.sources.base import Frame, FrameError, Loader, Source, SourceError


def natural_key(path: Path) -> list[Any]:
    """Sort key putting `2.bin` before `10.bin`."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


class FileSeriesSource(Source):
    """One frame per file; stamps are `index × period` seconds (files carry no time)."""

    frame_id: ClassVar[str] = "sensor"

    def __init__(self, path: Path | str, *, period: float = 0.1, **window: Any) -> None:
        super().__init__(path, **window)
        self.period = period
        self.files: list[Path] = []

    def accepts(self, path: Path) -> bool:
        """True for a file this source reads."""
        return path.suffix.lower() in self.suffixes and not path.name.startswith(".")

    def open(self) -> None:
        """List the files (a single file, or a folder's matching files in natural order)."""
        if self.path.is_dir():
            self.files = sorted(
                (p for p in self.path.iterdir() if self.accepts(p)), key=natural_key
            )
            if not self.files:
                raise SourceError(f"{self.path}: no {'/'.join(self.suffixes)} files in this folder")
        else:
            self.files = [self.path]

    def duration(self) -> float | None:
        """Frames × period."""
        return len(self.files) * self.period

    @abc.abstractmethod
    def read(self, path: Path) -> dict[str, Any]:
        """Frame fields (`points` or `depth`, `intrinsics`) read from one file."""

    def items(self) -> Iterator[tuple[float, Loader]]:
        """One loader per file."""
        for index, path in enumerate(self.files):
            yield index * self.period, self._loader(index, path)

    def _loader(self, index: int, path: Path) -> Loader:
        def load() -> Frame:
            try:
                fields = self.read(path)
            except SourceError:
                raise
            except Exception as exc:  # perception.io raises SensorFileError naming the file
                text = str(exc)  # named once: the readers' messages start with the path
                text = text if text.startswith(str(path)) else f"{path}: {text}"
                raise FrameError(text) from None
            return Frame(
                stamp=index * self.period, source=str(path), topic="", frame_id=self.frame_id,
                index=index, **fields,
            )  # fmt: skip

        return load


def as_points(points: np.ndarray) -> np.ndarray:
    """Contiguous float32 `(N, 3+)`."""
    return np.ascontiguousarray(points, dtype=np.float32)
