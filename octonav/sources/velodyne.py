"""Velodyne data packets to points through velodyne_decoder: every model it knows, packets checked.

The model comes from the packets' factory bytes (the last two bytes: return mode, product id)
unless given; the calibration is a ROS velodyne calibration YAML or the decoder's bundled one.
Every packet is checked before the decoder sees it (`packet_problems`): a packet of another
model, azimuths out of range or not increasing, implausible distances, or forged payloads are
counted as malformed, never fatal; a scan with too many of them is dropped.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import velodyne_decoder as vd
import yaml
from numpy.typing import NDArray

from octonav.sources.base import FrameError, SourceError
from octonav.sources.msgtypes import stamp_seconds

# velodyne_decoder's columns: x y z intensity time column ring return_type (REP-103 axes).
COLUMNS = ["x", "y", "z", "intensity", "time", "column", "ring", "return_type"]
PACKET_BYTES = 1206
MODELS: dict[str, vd.Model] = {m.name: m for m in vd.Model}
# Product id (last byte of a data packet) of each model; HDL-64E packets carry status bytes there.
PRODUCT_OF: dict[str, int | None] = {
    "HDL32E": 0x21, "VLP16": 0x22, "PuckLite": 0x22, "VLP32A": 0x23, "VLP32B": 0x23,
    "PuckHiRes": 0x24, "VLP32C": 0x28, "VLS128": 0xA1, "AlphaPrime": 0xA1,
    "HDL64E_S1": None, "HDL64E_S2": None, "HDL64E_S3": None,
}  # fmt: skip
# The model a product id names when the packets alone decide (0x23 is VLP-32A or -B: give it).
MODEL_OF_PRODUCT = {
    0x21: "HDL32E",
    0x22: "VLP16",
    0x24: "PuckHiRes",
    0x28: "VLP32C",
    0xA1: "VLS128",
}
LASERS = {"VLP16": 16, "PuckLite": 16, "PuckHiRes": 16, "HDL32E": 32, "VLP32A": 32, "VLP32B": 32,
          "VLP32C": 32, "HDL64E_S1": 64, "HDL64E_S2": 64, "HDL64E_S3": 64, "VLS128": 128,
          "AlphaPrime": 128}  # fmt: skip
# Rated maximum ranges (m, data sheets); a packet with many returns beyond it is not a sensor's.
RATED_RANGE_M = {
    "VLP16": 100.0, "PuckLite": 100.0, "PuckHiRes": 100.0, "HDL32E": 100.0, "VLP32A": 200.0,
    "VLP32B": 200.0, "VLP32C": 200.0, "HDL64E_S1": 120.0, "HDL64E_S2": 120.0,
    "HDL64E_S3": 120.0, "VLS128": 300.0, "AlphaPrime": 300.0,
}  # fmt: skip
DISTANCE_UNIT_M = {
    "VLP32A": 0.004,
    "VLP32B": 0.004,
    "VLP32C": 0.004,
    "VLS128": 0.004,
    "AlphaPrime": 0.004,
}  # fmt: skip  (others: 2 mm)
RETURN_MODES = (0x37, 0x38, 0x39)  # strongest, last, dual
MAX_PACKET_SWEEP = 2000  # hundredths of a degree: a packet spans < 10° even at 1200 rpm
MAX_FAR_SHARE = 0.1  # of a packet's returns beyond the rated range
MAX_REJECTED_SHARE = 0.2  # of a scan's packets: more and the scan is dropped

_FLAG_UPPER, _FLAG_LOWER = 0xEEFF, 0xDDFF  # bytes FF EE / FF DD read little-endian
_BLOCK = np.dtype(
    [("flag", "<u2"), ("azimuth", "<u2"), ("records", [("d", "<u2"), ("r", "u1")], 32)]
)
_PACKET = np.dtype([("blocks", _BLOCK, 12), ("stamp_us", "<u4"), ("ret", "u1"), ("product", "u1")])
assert _PACKET.itemsize == PACKET_BYTES


def _key(name: str) -> str:
    return "".join(ch for ch in name.lower() if ch.isalnum())


_BY_KEY = {_key(name): name for name in MODELS}
_BY_KEY.update({"vlp32": "VLP32C", "hdl64e": "HDL64E_S3", "vls128alphaprime": "AlphaPrime",
                "puckhires": "PuckHiRes", "vlp16hires": "PuckHiRes"})  # fmt: skip


def model_choices() -> str:
    """The model names `--sensor-model` accepts, for help and errors."""
    return ", ".join(MODELS)


def resolve_model(name: str | None) -> str | None:
    """The decoder's name for a model given as `VLP-32C`, `vlp32c`, `HDL-64E S3`, ..."""
    if name is None:
        return None
    found = _BY_KEY.get(_key(name))
    if found is None:
        raise ValueError(f"--sensor-model {name!r}: unknown Velodyne model (choices: "
                         f"{model_choices()})")  # fmt: skip
    return found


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


def as_array(packets: list[bytes] | NDArray[np.uint8]) -> NDArray[Any]:
    """Packets of exactly 1206 bytes as a structured `(P,)` array (a view, no copy)."""
    if isinstance(packets, np.ndarray):
        return packets.reshape(-1, PACKET_BYTES).view(_PACKET).reshape(-1)
    return np.frombuffer(b"".join(packets), dtype=_PACKET)


def packet_products(packets: NDArray[Any]) -> NDArray[np.uint8]:
    """The product byte of each structured packet."""
    return np.asarray(packets["product"], dtype=np.uint8)


def packet_problems(packets: NDArray[Any], model: str | None) -> list[str | None]:
    """Per packet, why it is not a data packet of `model` (None when it is one), vectorised.

    `model` None: any known product id with a valid return mode passes (the stream's model is
    then fixed by the caller). Checks: block flags, factory bytes, azimuths < 360° and
    increasing within the packet (a wrap through 0° allowed), plausible distances.
    """
    n = len(packets)
    if n == 0:
        return []
    blocks = packets["blocks"]
    hdl64 = model is not None and model.startswith("HDL64E")
    flags = blocks["flag"]
    bad_flag: NDArray[np.bool_] = ~((flags == _FLAG_UPPER) | (hdl64 & (flags == _FLAG_LOWER))).all(
        axis=1
    )
    ret, product = packets["ret"], packets["product"]
    bad_factory: NDArray[np.bool_]
    if hdl64:
        bad_factory = np.zeros(n, dtype=bool)  # status bytes, not factory bytes
    elif model is None:
        bad_factory = ~np.isin(ret, RETURN_MODES) | ~np.isin(product, list(MODEL_OF_PRODUCT))
    else:
        bad_factory = (product != PRODUCT_OF[model]) | ~np.isin(ret, RETURN_MODES)
    azimuth = blocks["azimuth"].astype(np.int64)
    bad_range: NDArray[np.bool_] = np.asarray((azimuth >= 36000).any(axis=1))
    sweep = (np.diff(azimuth, axis=1) % 36000).sum(axis=1)
    bad_order = ~bad_range & (sweep >= MAX_PACKET_SWEEP)
    name = model or MODEL_OF_PRODUCT.get(int(np.bincount(product, minlength=256).argmax()), "VLP16")
    unit = DISTANCE_UNIT_M.get(name, 0.002)
    d = blocks["records"]["d"].reshape(n, -1)
    returns = np.maximum((d > 0).sum(axis=1), 1)
    far = (d.astype(np.float64) * unit > RATED_RANGE_M[name]).sum(axis=1) / returns
    bad_far = far > MAX_FAR_SHARE
    reasons: list[str | None] = [None] * n
    for k in np.flatnonzero(bad_flag | bad_factory | bad_range | bad_order | bad_far):
        if bad_flag[k]:
            reasons[k] = "data blocks lack the 0xFFEE flag"
        elif bad_factory[k]:
            whose = "a known Velodyne" if model is None else "the " + model
            factory = f"0x{int(ret[k]):02x} 0x{int(product[k]):02x}"
            reasons[k] = f"factory bytes {factory} are not those of {whose}"
        elif bad_range[k]:
            reasons[k] = f"azimuth {int(azimuth[k].max())} ≥ 36000 (hundredths of a degree)"
        elif bad_order[k]:
            reasons[k] = f"azimuths not increasing within the packet (sweep {sweep[k] / 100:.1f}°)"
        else:
            reasons[k] = (f"{far[k]:.0%} of the returns beyond the {name}'s rated "
                          f"{RATED_RANGE_M[name]:.0f} m")  # fmt: skip
    return reasons


_AZIMUTHS = struct.Struct("<" + "2xH96x" * 12 + "6x")  # the 12 block azimuths of a packet
_LOW = (np.arange(12)[:, None] * 100 + 4 + 3 * np.arange(32)[None, :]).ravel()  # distance bytes
_FLAGS = (b"\xff\xee", b"\xff\xdd")
_ALL_FF, _ALL_EE = b"\xff" * 12, b"\xee" * 12


def packet_problem(data: bytes, model: str | None) -> str | None:
    """Why one datagram is not a data packet of `model`, or None (`packet_problems`' checks).

    The scalar path of the live receiver: a few µs a packet (plain bytes, one numpy reduction).
    """
    if len(data) != PACKET_BYTES:
        kind = "truncated" if len(data) < PACKET_BYTES else "oversized"
        return f"{kind} datagram of {len(data)} bytes (a data packet has {PACKET_BYTES})"
    hdl64 = model is not None and model.startswith("HDL64E")
    flags = _FLAGS if hdl64 else _FLAGS[:1]
    if data[0:1200:100] != _ALL_FF or (data[1:1200:100] != _ALL_EE and not hdl64) or hdl64:
        for offset in range(0, 1200, 100):  # find the block that fails (or check HDL-64E's)
            if data[offset : offset + 2] not in flags:
                return f"data block at byte {offset} lacks the 0xFFEE flag"
    ret, product = data[1204], data[1205]
    if not hdl64:
        known = product in MODEL_OF_PRODUCT if model is None else product == PRODUCT_OF[model]
        if ret not in RETURN_MODES or not known:
            whose = "a known Velodyne" if model is None else "the " + model
            return f"factory bytes 0x{ret:02x} 0x{product:02x} are not those of {whose}"
    azimuth = _AZIMUTHS.unpack(data)
    if max(azimuth) >= 36000:
        return f"azimuth {max(azimuth)} ≥ 36000 (hundredths of a degree)"
    # Relative to the first block (through 0° if need be) the azimuths must not decrease.
    relative = [(a - azimuth[0]) % 36000 for a in azimuth]
    if relative != sorted(relative) or relative[-1] >= MAX_PACKET_SWEEP:
        sweep = sum((b - a) % 36000 for a, b in zip(azimuth, azimuth[1:], strict=False))
        return f"azimuths not increasing within the packet (sweep {sweep / 100:.1f}°)"
    name = model or MODEL_OF_PRODUCT[product]
    limit = RATED_RANGE_M[name] / DISTANCE_UNIT_M.get(name, 0.002)
    buf = np.frombuffer(data, dtype=np.uint8)
    high = buf[:1200].reshape(12, 100)[:, 5::3]  # high bytes of the 32 distances of each block
    if int(high.max()) << 8 | 0xFF > limit:  # rare in real data: only then count
        d = buf[_LOW].astype(np.int64) | buf[_LOW + 1].astype(np.int64) << 8
        far = int(np.count_nonzero(d > limit)) / max(int(np.count_nonzero(d)), 1)
        if far > MAX_FAR_SHARE:
            return f"{far:.0%} of the returns beyond the {name}'s rated {RATED_RANGE_M[name]:.0f} m"
    return None


def stream_model(packets: NDArray[Any]) -> str | None:
    """The model most packets' factory bytes name (None if none names one)."""
    ok = np.array([r is None for r in packet_problems(packets, None)], dtype=bool)
    if not ok.any():
        return None
    product = int(np.bincount(packets["product"][ok], minlength=256).argmax())
    return MODEL_OF_PRODUCT[product]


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
