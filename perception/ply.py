"""PLY vertices read and checked against their header (ascii, binary little/big endian)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError

MAX_HEADER_BYTES = 1 << 16
MAX_VERTICES = 1 << 28
_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
          "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
          "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
          "float64": "f8"}  # fmt: skip
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}


@dataclass(frozen=True)
class PlyHeader:
    """The vertex layout a PLY header promises."""

    format: str
    vertices: int
    properties: tuple[tuple[str, str], ...]  # (name, type) of the vertex element
    first: bool  # the vertex element comes first (its data starts right after the header)
    lists: bool  # the vertex element has list properties
    offset: int


def read_ply_header(path: Path, raw: bytes) -> PlyHeader:
    """Parse and check a PLY header at the start of `raw`."""
    end = raw.find(b"end_header", 0, MAX_HEADER_BYTES)
    if not raw.startswith(b"ply") or end < 0:
        raise SensorFileError(f"{path}: not a PLY file (no 'ply' … 'end_header')")
    newline = raw.find(b"\n", end)
    offset = len(raw) if newline < 0 else newline + 1
    lines = raw[:end].decode("latin-1").splitlines()[1:]
    fmt, element, index = "", "", -1
    vertices, vertex_index, lists = -1, -1, False
    properties: list[tuple[str, str]] = []
    for line in lines:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            element, index = words[1], index + 1
            if element == "vertex":
                try:
                    vertices, vertex_index = int(words[2]), index
                except ValueError:
                    raise SensorFileError(f"{path}: PLY vertex count {words[2]!r}") from None
        elif words[0] == "property" and element == "vertex":
            if len(words) >= 2 and words[1] == "list":
                lists = True
            elif len(words) == 3 and words[1] in _TYPES:
                properties.append((words[2], words[1]))
            else:
                raise SensorFileError(f"{path}: PLY vertex property {line.strip()!r}")
        elif words[0] not in ("property", "element"):
            raise SensorFileError(f"{path}: PLY header line {line.strip()!r}")
    if fmt not in _FORMATS:
        raise SensorFileError(f"{path}: PLY format {fmt!r} (ascii, binary_little/big_endian)")
    if not 0 <= vertices <= MAX_VERTICES:
        raise SensorFileError(f"{path}: PLY has no usable vertex element (count {vertices})")
    names = [name for name, _ in properties]
    if len(set(names)) != len(names):
        raise SensorFileError(f"{path}: PLY vertex properties repeat a name ({' '.join(names)})")
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise SensorFileError(f"{path}: PLY vertices have no {axis} property")
    return PlyHeader(fmt, vertices, tuple(properties), vertex_index == 0, lists, offset)


def read_ply(path: str | Path) -> np.ndarray | None:
    """x, y, z `(N, 3)` float32 of the vertices, or None for a layout left to Open3D.

    The vertices must all be there: fewer than the header promises is a `SensorFileError`.
    """
    path = Path(path)
    raw = path.read_bytes()
    header = read_ply_header(path, raw)
    if not header.first or header.lists:
        return None  # faces before the vertices, or list properties: Open3D's reader
    body = raw[header.offset :]
    n = header.vertices
    names = [name for name, _ in header.properties]
    if header.format == "ascii":
        rows = body.decode("latin-1").split("\n")
        if len([r for r in rows[:n] if r.strip()]) < n:
            raise SensorFileError(f"{path}: PLY header promises {n} vertices, fewer in the data")
        try:
            values = np.array([r.split()[: len(names)] for r in rows[:n]], dtype=np.float64)
        except ValueError:
            raise SensorFileError(f"{path}: PLY ascii vertices are not all numbers") from None
        if values.shape != (n, len(names)):
            raise SensorFileError(f"{path}: PLY ascii vertices do not have {len(names)} values")
        columns = [values[:, names.index(a)] for a in "xyz"]
    else:
        order = _FORMATS[header.format]
        dtype = np.dtype([(name, order + _TYPES[kind]) for name, kind in header.properties])
        if len(body) < n * dtype.itemsize:
            raise SensorFileError(
                f"{path}: PLY header promises {n} vertices ({n * dtype.itemsize} bytes), the "
                f"data holds {len(body)} bytes (truncated?)"
            )
        records = np.frombuffer(body, dtype=dtype, count=n)
        columns = [records[a] for a in "xyz"]
    with np.errstate(over="ignore", invalid="ignore"):
        return np.column_stack(columns).astype(np.float32) if n else np.zeros((0, 3), np.float32)
