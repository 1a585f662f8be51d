"""`velodyne_msgs/VelodyneScan` packets to points through velodyne_decoder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import velodyne_decoder as vd

from octonav.sources.base import FrameError
from octonav.sources.msgtypes import stamp_seconds

# velodyne_decoder's columns: x y z intensity time column ring return_type (REP-103 axes).
COLUMNS = ["x", "y", "z", "intensity", "time", "column", "ring", "return_type"]
MODELS = {"VLP16": vd.Model.VLP16, "VLP32C": vd.Model.VLP32C, "HDL32E": vd.Model.HDL32E}


def decoder_config(
    *, model: str = "VLP16", calibration: Path | str | None = None, min_range: float = 0.3
) -> vd.Config:
    """A velodyne_decoder config; `calibration` is a ROS velodyne_pointcloud calibration YAML."""
    if model not in MODELS:
        raise ValueError(f"unknown Velodyne model {model!r} (known: {', '.join(MODELS)})")
    kwargs: dict[str, Any] = {"model": MODELS[model], "min_range": min_range}
    if calibration is not None:
        kwargs["calibration"] = vd.Calibration.read(str(calibration))
    return vd.Config(**kwargs)


def decode_velodyne_scan(msg: Any, config: vd.Config | vd.ScanDecoder, *, where: str) -> np.ndarray:
    """`(N, 8)` float32 points of one VelodyneScan (columns as `COLUMNS`).

    Pass a `vd.ScanDecoder` to reuse it across scans (it keeps no state between them).
    """
    packets = []
    for packet in msg.packets:
        data = bytes(packet.data)
        if len(data) != vd.PACKET_SIZE:
            raise FrameError(f"{where}: Velodyne packet of {len(data)} bytes, not {vd.PACKET_SIZE}")
        packets.append(vd.VelodynePacket(stamp_seconds(packet.stamp), data))
    if not packets:
        raise FrameError(f"{where}: VelodyneScan holds no packets")
    try:
        decoder = config if isinstance(config, vd.ScanDecoder) else vd.ScanDecoder(config)
        _, points = decoder.decode(vd.PacketVector(packets))
    except Exception as exc:  # the decoder raises plain RuntimeErrors on bad packets
        raise FrameError(f"{where}: Velodyne packets do not decode: {exc}") from exc
    return np.ascontiguousarray(points, dtype=np.float32)
