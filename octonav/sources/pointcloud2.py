"""Vectorised `sensor_msgs/PointCloud2` decoding for any field layout."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from octonav.sources.base import FrameError, SourceError

# sensor_msgs/PointField datatypes → little-endian numpy types.
DATATYPES: dict[int, str] = {
    1: "i1",
    2: "u1",
    3: "<i2",
    4: "<u2",
    5: "<i4",
    6: "<u4",
    7: "<f4",
    8: "<f8",
}
EXTRA_FIELDS: tuple[str, ...] = ("intensity", "ring", "time", "t")


def cloud_dtype(msg: Any, names: Sequence[str], *, where: str) -> np.dtype:
    """A structured dtype reading `names` at their offsets within one `point_step` record."""
    fields = {f.name: f for f in msg.fields}
    formats, offsets = [], []
    for name in names:
        field = fields[name]
        if field.datatype not in DATATYPES:
            raise SourceError(f"{where}: field {name!r} has unknown datatype {field.datatype}")
        base = np.dtype(DATATYPES[field.datatype])
        if field.offset + base.itemsize > msg.point_step:
            raise SourceError(
                f"{where}: field {name!r} at offset {field.offset} overruns point_step "
                f"{msg.point_step}"
            )
        formats.append(base)
        offsets.append(field.offset)
    return np.dtype(
        {"names": list(names), "formats": formats, "offsets": offsets, "itemsize": msg.point_step}
    )


def check_layout(msg: Any, *, where: str) -> None:
    """Refuse clouds octonav cannot read: big-endian data or no x, y, z fields."""
    names = [f.name for f in msg.fields]
    if msg.is_bigendian:
        raise SourceError(f"{where}: big-endian PointCloud2 is not supported (is_bigendian=true)")
    missing = [axis for axis in ("x", "y", "z") if axis not in names]
    if missing:
        raise SourceError(
            f"{where}: PointCloud2 has no {', '.join(missing)} field "
            f"(fields: {', '.join(names) or 'none'})"
        )


def decode_pointcloud2(
    msg: Any, *, where: str, extra: Sequence[str] = EXTRA_FIELDS, keep_invalid: bool = False
) -> tuple[np.ndarray, list[str]]:
    """`(N, 3+)` float32 points (x, y, z, then the `extra` fields present) and the column names.

    Points with a non-finite x, y or z are dropped unless `keep_invalid`.
    """
    check_layout(msg, where=where)
    present = {f.name for f in msg.fields}
    names = ["x", "y", "z", *[name for name in extra if name in present]]
    count = int(msg.width) * int(msg.height)
    step, row = int(msg.point_step), int(msg.row_step) or int(msg.point_step) * int(msg.width)
    data = np.frombuffer(memoryview(msg.data), dtype=np.uint8)
    if count == 0:
        return np.empty((0, len(names)), np.float32), names
    if data.size < row * (int(msg.height) - 1) + step * int(msg.width):
        raise FrameError(
            f"{where}: PointCloud2 data is {data.size} bytes, expected {row * int(msg.height)} "
            f"({msg.height}×{msg.width} points of {step} bytes)"
        )
    if row != step * int(msg.width):  # rows padded: cut each row to its points
        data = np.lib.stride_tricks.as_strided(
            data, shape=(int(msg.height), step * int(msg.width)), strides=(row, 1)
        ).reshape(-1)
    records = data[: count * step].view(cloud_dtype(msg, names, where=where))
    points = np.empty((count, len(names)), np.float32)
    for column, name in enumerate(names):
        points[:, column] = records[name]
    if not keep_invalid:
        points = points[np.isfinite(points[:, :3]).all(axis=1)]
    return points, names
