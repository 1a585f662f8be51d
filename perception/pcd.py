"""PCD files read and checked against their header (ascii, binary, PCL binary_compressed).

Every count the header promises is checked against what the file holds: a header saying
more points than the data has (or FIELDS/SIZE/TYPE/COUNT that disagree) is a
`SensorFileError`, never points made up from uninitialised memory.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError

MAX_HEADER_BYTES = 1 << 16
MAX_DATA_BYTES = 1 << 31  # 2 GiB of points: beyond any scan; a header saying more is corrupt
LZF_MAX_RATIO = 100  # an LZF back-reference of 3 bytes expands to at most 264
_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2",
          ("I", 4): "<i4", ("I", 8): "<i8", ("U", 1): "u1", ("U", 2): "<u2",
          ("U", 4): "<u4", ("U", 8): "<u8"}  # fmt: skip
_DATA = ("ascii", "binary", "binary_compressed")


@dataclass(frozen=True)
class PcdHeader:
    """What a PCD header promises."""

    fields: tuple[str, ...]
    sizes: tuple[int, ...]
    types: tuple[str, ...]
    counts: tuple[int, ...]
    width: int
    height: int
    points: int
    data: str
    offset: int  # bytes before the data

    def dtype(self) -> np.dtype:
        """One point as a numpy record (little-endian, as PCL writes)."""
        layout = zip(self.fields, self.sizes, self.types, self.counts, strict=True)
        return np.dtype([(f"{name}_{i}", _TYPES[(kind, size)], (count,))
                         for i, (name, size, kind, count) in enumerate(layout)])  # fmt: skip


def _ints(path: Path, key: str, values: list[str]) -> tuple[int, ...]:
    try:
        out = tuple(int(v) for v in values)
    except ValueError:
        raise SensorFileError(f"{path}: PCD {key} {' '.join(values)!r} is not integers") from None
    if any(v < 0 for v in out):
        raise SensorFileError(f"{path}: PCD {key} must not be negative")
    return out


def read_pcd_header(path: Path, raw: bytes) -> PcdHeader:
    """Parse and check a PCD header at the start of `raw`."""
    entries: dict[str, list[str]] = {}
    offset = 0
    while offset < min(len(raw), MAX_HEADER_BYTES):
        end = raw.find(b"\n", offset)
        end = len(raw) if end < 0 else end
        line = raw[offset:end].decode("latin-1").strip()
        offset = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        entries[key.upper()] = values
        if key.upper() == "DATA":
            break
    else:
        raise SensorFileError(f"{path}: not a PCD file (no DATA line in the header)")
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "DATA"):
        if key not in entries or not entries[key]:
            raise SensorFileError(f"{path}: not a PCD file (no {key} in the header)")
    fields = tuple(entries["FIELDS"])
    sizes = _ints(path, "SIZE", entries["SIZE"])
    types = tuple(t.upper() for t in entries["TYPE"])
    counts = _ints(path, "COUNT", entries.get("COUNT", ["1"] * len(fields)))
    if not len(fields) == len(sizes) == len(types) == len(counts):
        raise SensorFileError(
            f"{path}: PCD header lists {len(fields)} FIELDS but {len(sizes)} SIZE, "
            f"{len(types)} TYPE and {len(counts)} COUNT entries"
        )
    for name, kind, size in zip(fields, types, sizes, strict=True):
        if (kind, size) not in _TYPES:
            raise SensorFileError(f"{path}: PCD field {name!r} has TYPE {kind} SIZE {size}")
    if any(c < 1 for c in counts):
        raise SensorFileError(f"{path}: PCD COUNT must be ≥ 1")
    for axis in ("x", "y", "z"):
        if axis not in fields:
            raise SensorFileError(f"{path}: PCD has no {axis} field (FIELDS {' '.join(fields)})")
    (width,), (height,) = _ints(path, "WIDTH", entries["WIDTH"][:1]), _ints(
        path, "HEIGHT", entries["HEIGHT"][:1])  # fmt: skip
    points = width * height
    if "POINTS" in entries:
        (declared,) = _ints(path, "POINTS", entries["POINTS"][:1])
        if declared != points:
            raise SensorFileError(f"{path}: PCD POINTS {declared} ≠ WIDTH×HEIGHT {points}")
    data = entries["DATA"][0].lower()
    if data not in _DATA:
        raise SensorFileError(f"{path}: PCD DATA {data!r} (ascii, binary, binary_compressed)")
    return PcdHeader(fields, sizes, types, counts, width, height, points, data, offset)


def read_pcd(path: str | Path) -> tuple[np.ndarray, tuple[int, int]]:
    """x, y, z `(N, 3)` float32 of every point (NaN kept) and `(height, width)`."""
    path = Path(path)
    raw = path.read_bytes()
    header = read_pcd_header(path, raw)
    dtype = header.dtype()
    body = raw[header.offset :]
    n = header.points
    if n * dtype.itemsize > MAX_DATA_BYTES:
        raise SensorFileError(f"{path}: PCD header promises {n} points: more than any scan")
    if header.data == "ascii":
        records = _ascii(path, body, header, dtype)
    elif header.data == "binary":
        need = n * dtype.itemsize
        if len(body) < need:
            raise SensorFileError(
                f"{path}: PCD header promises {n} points ({need} bytes), the data holds "
                f"{len(body)} bytes (truncated?)"
            )
        records = np.frombuffer(body, dtype=dtype, count=n)
    else:
        records = _compressed(path, body, header, dtype)
    columns = [records[f"{axis}_{header.fields.index(axis)}"][:, 0] for axis in "xyz"]
    with np.errstate(over="ignore", invalid="ignore"):
        points = np.column_stack(columns).astype(np.float32) if n else np.zeros((0, 3), np.float32)
    return points, (header.height, header.width)


def _ascii(path: Path, body: bytes, header: PcdHeader, dtype: np.dtype) -> np.ndarray:
    per_point = sum(header.counts)
    rows = [line.split() for line in body.decode("latin-1").splitlines() if line.strip()]
    if len(rows) != header.points:
        raise SensorFileError(
            f"{path}: PCD header promises {header.points} points, the data holds {len(rows)} "
            "lines (truncated?)"
        )
    if any(len(row) != per_point for row in rows):
        bad = next(i for i, row in enumerate(rows) if len(row) != per_point)
        raise SensorFileError(
            f"{path}: PCD point {bad} has {len(rows[bad])} values, the header says {per_point}"
        )
    try:
        values = np.array(rows, dtype=np.float64).reshape(header.points, per_point)
    except ValueError as exc:
        raise SensorFileError(f"{path}: PCD ascii data is not numbers: {exc}") from None
    records = np.zeros(header.points, dtype=dtype)
    start = 0
    for name, count in zip(dtype.names or (), header.counts, strict=True):
        with np.errstate(over="ignore", invalid="ignore"):
            records[name] = values[:, start : start + count]
        start += count
    return records


def _compressed(path: Path, body: bytes, header: PcdHeader, dtype: np.dtype) -> np.ndarray:
    import lzf

    if len(body) < 8:
        raise SensorFileError(f"{path}: PCD binary_compressed data lacks its size header")
    compressed, uncompressed = struct.unpack("<II", body[:8])
    need = header.points * dtype.itemsize
    if uncompressed > min(MAX_DATA_BYTES, LZF_MAX_RATIO * compressed + 64):
        raise SensorFileError(
            f"{path}: PCD compressed data claims {uncompressed} bytes from {compressed} (corrupt?)"
        )
    if uncompressed != need:
        raise SensorFileError(
            f"{path}: PCD header promises {header.points} points ({need} bytes), the compressed "
            f"data says {uncompressed} bytes"
        )
    if compressed > len(body) - 8:
        raise SensorFileError(
            f"{path}: PCD compressed data is {len(body) - 8} bytes, its header says "
            f"{compressed} (truncated?)"
        )
    if need == 0:
        return np.zeros(0, dtype=dtype)
    try:
        buffer = lzf.decompress(body[8 : 8 + compressed], uncompressed) or b""
    except ValueError as exc:
        raise SensorFileError(f"{path}: PCD compressed data is corrupt ({exc})") from None
    if len(buffer) != uncompressed:
        raise SensorFileError(
            f"{path}: PCD compressed data gives {len(buffer)} bytes, not {uncompressed} (corrupt?)"
        )
    records = np.zeros(header.points, dtype=dtype)
    offset = 0  # binary_compressed stores each field as one column after another
    for name in dtype.names or ():
        column = dtype[name]
        size = column.itemsize * header.points
        records[name] = np.frombuffer(buffer[offset : offset + size], dtype=column.base).reshape(
            header.points, *column.shape)  # fmt: skip
        offset += size
    return records
