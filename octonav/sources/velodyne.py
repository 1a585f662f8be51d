"""Velodyne data packets to points through velodyne_decoder: every model it knows, packets checked.

The model comes from the packets' factory bytes (the last two bytes: return mode, product id)
unless given; the calibration is a ROS velodyne calibration YAML or the decoder's bundled one.
Every packet is checked before the decoder sees it (`packet_problems`): a packet of another
model, azimuths out of range or not increasing, implausible distances, or forged payloads are
counted as malformed, never fatal; a scan with too many of them is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import velodyne_decoder as vd
import yaml
from numpy.typing import NDArray

from octonav.sources.base import FrameError, SourceError
from octonav.sources.msgtypes import stamp_seconds
from octonav.sources.velodyne_checks import (  # re-exported: velodyne is the one import place
    as_array,
    packet_problem,
    packet_problems,
    packet_products,
    stream_model,
)
from octonav.sources.velodyne_models import (
    _FLAG_LOWER,
    LASERS,
    MAX_REJECTED_SHARE,
    MODEL_OF_PRODUCT,
    MODELS,
    PACKET_BYTES,
    PRODUCT_OF,
    model_choices,
    resolve_model,
)

# velodyne_decoder's columns: x y z intensity time column ring return_type (REP-103 axes).
COLUMNS = ["x", "y", "z", "intensity", "time", "column", "ring", "return_type"]

__all__ = [
    "COLUMNS", "LASERS", "MAX_REJECTED_SHARE", "MODELS", "MODEL_OF_PRODUCT", "PACKET_BYTES",
    "PRODUCT_OF", "PacketStats", "ScanDecoding", "VelodyneSettings", "as_array",
    "decode_velodyne_scan", "decoder_config", "load_calibration", "model_choices",
    "packet_problem", "packet_problems", "packet_products", "resolve_model", "scan_packets",
    "stream_model",
]  # fmt: skip


def load_calibration(path: Path | str, *, model: str | None = None) -> vd.Calibration:
    """A ROS velodyne_pointcloud calibration YAML; a missing or malformed file is a SourceError."""
    path = Path(path)
    if not path.is_file():
        raise SourceError(f"--calibration {path}: no such file")
    try:
        calibration = vd.Calibration.read(str(path))
        lasers = int(yaml.safe_load(calibration.to_string())["num_lasers"])
    except Exception as exc:  # the decoder raises RuntimeErrors from yaml-cpp, multi-line
        reason = " ".join(str(exc).split())
        raise SourceError(
            f"--calibration {path}: not a Velodyne calibration YAML ({reason})"
        ) from None
    if model is not None and lasers != LASERS[model]:
        raise SourceError(
            f"--calibration {path}: {lasers} lasers, but a {model} has {LASERS[model]}"
        )
    return calibration


@dataclass
class VelodyneSettings:
    """Model (None: from the packets), calibration (None: the decoder's bundled one), ranges."""

    model: str | None = None
    calibration: Path | str | None = None
    min_range: float = 0.3
    _calibration: vd.Calibration | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.model = resolve_model(self.model)
        if self.calibration is not None:
            self._calibration = load_calibration(self.calibration, model=self.model)

    def config(self, model: str) -> vd.Config:
        """A decoder config for `model` (the one the packets name, or the one given)."""
        if model.startswith("HDL64E") and self._calibration is None:
            raise SourceError(
                f"a {model} needs its own calibration: give --calibration FILE (each unit has one)"
            )
        config = vd.Config(model=MODELS[model], min_range=self.min_range)
        if self._calibration is not None:
            lasers = _lasers(self._calibration)
            if self.model is None and LASERS[model] != lasers:
                raise SourceError(
                    f"--calibration {self.calibration}: {lasers} lasers, but the packets are a "
                    f"{model}'s ({LASERS[model]})"
                )
            config.calibration = self._calibration
        elif model == "AlphaPrime":
            config.calibration = vd.get_bundled_calibration("Alpha Prime.yml")
        return config


def _lasers(calibration: vd.Calibration) -> int:
    return int(yaml.safe_load(calibration.to_string())["num_lasers"])


def decoder_config(
    *, model: str = "VLP16", calibration: Path | str | None = None, min_range: float = 0.3
) -> vd.Config:
    """A velodyne_decoder config; `calibration` is a ROS velodyne_pointcloud calibration YAML."""
    settings = VelodyneSettings(model=model, calibration=calibration, min_range=min_range)
    return settings.config(settings.model or "VLP16")


@dataclass
class PacketStats:
    """What a source rejected: packets (with the last reason) and whole scans."""

    malformed_packets: int = 0
    dropped_scans: int = 0
    last_reason: str = ""

    def as_dict(self) -> dict[str, Any]:
        """For reports."""
        return {"malformed_packets": self.malformed_packets, "dropped_scans": self.dropped_scans}


class ScanDecoding:
    """Decodes whole scans (bags): checks every packet, fixes the stream's model, one decoder."""

    def __init__(self, settings: VelodyneSettings) -> None:
        self.settings = settings
        self.model = settings.model
        self.stats = PacketStats()
        self._decoder: vd.ScanDecoder | None = None

    def decode(
        self, packets: NDArray[np.uint8], stamps: NDArray[np.float64], *, where: str
    ) -> NDArray[np.float32]:
        """`(N, 8)` points of one scan's `(P, 1206)` packets; rejects counted, bad scans dropped."""
        if len(packets) == 0:
            raise FrameError(f"{where}: VelodyneScan holds no packets")
        packets = np.ascontiguousarray(packets)  # the one copy of the scan's bytes
        structured = as_array(packets)
        if self.model is None:
            self.model = stream_model(structured)
            if self.model is None:
                self.stats.dropped_scans += 1
                self.stats.malformed_packets += len(packets)
                reason = packet_problems(structured, None)[0]
                if (structured["blocks"]["flag"] == _FLAG_LOWER).any():
                    reason = "HDL-64E packets: give --sensor-model HDL64E_S2|HDL64E_S3 and "
                    reason += "--calibration FILE"
                raise FrameError(f"{where}: no packet names a known Velodyne model ({reason})")
        reasons = packet_problems(structured, self.model)
        rejected = [r for r in reasons if r is not None]
        if rejected:
            self.stats.malformed_packets += len(rejected)
            self.stats.last_reason = rejected[-1]
        if len(rejected) > MAX_REJECTED_SHARE * len(packets):
            self.stats.dropped_scans += 1
            raise FrameError(f"{where}: scan dropped, {len(rejected)} of {len(packets)} packets "
                             f"rejected (e.g. {rejected[0]})")  # fmt: skip
        if rejected:
            keep = np.array([r is None for r in reasons])
            packets, stamps = packets[keep], stamps[keep]
        if self._decoder is None:
            self._decoder = vd.ScanDecoder(self.settings.config(self.model))
        # The binding copies each packet byte by byte from a Python sequence (~10 ns a byte,
        # ~3× the decoder's own C++ time); bytes, int lists and decode_message cost the same.
        blob = packets.tobytes()  # each packet a slice of it: no per-packet numpy
        vector = vd.PacketVector([
            vd.VelodynePacket(t, blob[k : k + PACKET_BYTES])
            for t, k in zip(stamps.tolist(), range(0, len(blob), PACKET_BYTES), strict=True)
        ])  # fmt: skip
        try:
            _, points = self._decoder.decode(vector)
        except Exception as exc:  # the decoder raises plain RuntimeErrors on bad packets
            self.stats.dropped_scans += 1
            raise FrameError(f"{where}: Velodyne packets do not decode: {exc}") from exc
        return np.ascontiguousarray(points, dtype=np.float32)


def scan_packets(msg: Any, *, where: str) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """A VelodyneScan's packets as `(P, 1206)` bytes and `(P,)` stamps (s)."""
    rows, stamps = [], []
    for packet in msg.packets:
        data = np.asarray(packet.data, dtype=np.uint8)
        if data.size != PACKET_BYTES:
            raise FrameError(f"{where}: Velodyne packet of {data.size} bytes, not {PACKET_BYTES}")
        rows.append(data)
        stamps.append(stamp_seconds(packet.stamp))
    if not rows:
        return np.zeros((0, PACKET_BYTES), np.uint8), np.zeros(0)
    return np.stack(rows), np.asarray(stamps, dtype=np.float64)


def decode_velodyne_scan(msg: Any, decoding: ScanDecoding, *, where: str) -> np.ndarray:
    """`(N, 8)` float32 points of one VelodyneScan message (columns as `COLUMNS`)."""
    packets, stamps = scan_packets(msg, where=where)
    return decoding.decode(packets, stamps, where=where)
