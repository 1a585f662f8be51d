"""Velodyne `.pcap` captures through velodyne_decoder's `read_pcap`."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import velodyne_decoder as vd

from octonav.sources.base import Frame, Loader, Source, SourceError, UnsupportedSourceError
from octonav.sources.velodyne import decoder_config


class VelodynePcapSource(Source):
    """One frame per revolution of 1206-byte Velodyne UDP payloads (other packets ignored)."""

    name: ClassVar[str] = "velodyne-pcap"
    suffixes: ClassVar[tuple[str, ...]] = (".pcap",)

    def __init__(
        self, path: Path | str, *, velodyne_model: str = "VLP16",
        velodyne_calibration: Path | str | None = None, **window: Any,
    ) -> None:  # fmt: skip
        super().__init__(path, **window)
        self.config = decoder_config(model=velodyne_model, calibration=velodyne_calibration)

    def items(self) -> Iterator[tuple[float, Loader]]:
        """Decoded revolutions (decoding is sequential, so each loader just wraps the result)."""
        first: float | None = None
        try:
            for index, (pair, points) in enumerate(vd.read_pcap(str(self.path), self.config)):
                stamp = float(pair.host)
                first = stamp if first is None else first
                yield stamp - first, _ready(self.path, index, stamp, points)
        except (OSError, ValueError, RuntimeError) as exc:
            raise SourceError(f"{self.path}: cannot read pcap ({exc})") from None
        if first is None:
            raise UnsupportedSourceError(
                f"{self.path}: no {vd.PACKET_SIZE}-byte Velodyne packets in this capture "
                "(other sensors' pcaps, e.g. Ouster, are not supported)"
            )


def _ready(path: Path, index: int, stamp: float, points: np.ndarray) -> Loader:
    def load() -> Frame:
        return Frame(
            stamp=stamp, source=str(path), topic="", frame_id="velodyne",
            points=np.ascontiguousarray(points, np.float32), index=index,
        )  # fmt: skip

    return load
