"""Velodyne `.pcap` captures: UDP payloads checked, then velodyne_decoder's StreamDecoder."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import chain, islice
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import velodyne_decoder as vd

from octonav.sources.base import Frame, Loader, Source
from octonav.sources.errors import SourceError, UnsupportedSourceError
from octonav.sources.velodyne import (
    PACKET_BYTES,
    PacketStats,
    VelodyneSettings,
    as_array,
    packet_problem,
    stream_model,
)

PEEK = 200  # packets that decide the stream's model when it is not given


class VelodynePcapSource(Source):
    """One frame per revolution of 1206-byte Velodyne UDP payloads (other payloads ignored).

    The model is the one most of the first packets name (or `velodyne_model`); packets of
    another model, or failing the checks of `packet_problems`, are counted and skipped.
    """

    name: ClassVar[str] = "velodyne-pcap"
    suffixes: ClassVar[tuple[str, ...]] = (".pcap",)

    def __init__(
        self, path: Path | str, *, velodyne_model: str | None = None,
        velodyne_calibration: Path | str | None = None, **window: Any,
    ) -> None:  # fmt: skip
        super().__init__(path, **window)
        self.settings = VelodyneSettings(model=velodyne_model, calibration=velodyne_calibration)
        self.model = self.settings.model
        self.stats = PacketStats()
        self._start: float | None = None

    def describe(self) -> dict[str, Any]:
        """Path, model and the packets rejected."""
        return {**super().describe(), "sensor_model": self.model, **self.stats.as_dict()}

    def _payloads(self) -> Iterator[tuple[float, bytes]]:
        from velodyne_decoder.util import iter_pcap

        for stamp, payload in iter_pcap(str(self.path)):
            if len(payload) == PACKET_BYTES:
                yield float(stamp), bytes(payload)

    def items(self) -> Iterator[tuple[float, Loader]]:
        """Decoded revolutions (decoding is sequential, so each loader just wraps the result)."""
        self._start = None
        try:
            packets = self._payloads()
            head = list(islice(packets, PEEK))
            if self.model is None and head:
                self.model = stream_model(as_array([data for _, data in head]))
            hdl64 = any(data[100:102] == b"\xff\xdd" for _, data in head)  # lower-block flag
            if hdl64 and (self.model or "HDL64E").startswith("HDL64E"):
                self._hdl64e()  # model and calibration from the capture's status bytes
            if self.model is None:
                raise UnsupportedSourceError(
                    f"{self.path}: no {vd.PACKET_SIZE}-byte Velodyne data packets in this capture"
                    " (an Ouster pcap is read with its metadata JSON beside it, or --meta FILE)"
                )
            config = self.settings.config(self.model)
            decoder = vd.StreamDecoder(config)
            index = 0
            for stamp, data in chain(head, packets):
                reason = packet_problem(data, self.model)
                if reason is not None:
                    self.stats.malformed_packets += 1
                    self.stats.last_reason = reason
                    continue
                result = decoder.decode(stamp, data)
                if result is not None:
                    yield self._emit(index, result)
                    index += 1
            result = decoder.finish()
            if result is not None:
                yield self._emit(index, result)
        except (OSError, ValueError, RuntimeError) as exc:
            raise SourceError(f"{self.path}: cannot read pcap ({exc})") from None

    def _hdl64e(self) -> None:
        """An HDL-64E S2/S3 capture: velodyne_decoder reads model and calibration from it."""
        if self.settings._calibration is not None and self.model is not None:
            return  # both given
        try:
            model, calibration = vd.hdl64e.detect_hdl64e(str(self.path))
        except ValueError as exc:
            raise SourceError(
                f"{self.path}: HDL-64E packets, but no model/calibration in the capture ({exc}): "
                "give --sensor-model HDL64E_S2|HDL64E_S3 and --calibration FILE"
            ) from None
        self.model = self.model or model.name
        if self.settings._calibration is None:
            self.settings._calibration = calibration

    def _emit(self, index: int, result: Any) -> tuple[float, Loader]:
        """`(seconds since the first revolution, loader)` of one decoded revolution."""
        pair, points = result
        stamp = float(pair.host)
        self._start = stamp if self._start is None else self._start
        return stamp - self._start, _ready(self.path, index, stamp, points)


def _ready(path: Path, index: int, stamp: float, points: np.ndarray) -> Loader:
    def load() -> Frame:
        return Frame(
            stamp=stamp, source=str(path), topic="", frame_id="velodyne",
            points=np.ascontiguousarray(points, np.float32), index=index,
        )  # fmt: skip

    return load
