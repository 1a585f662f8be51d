"""Each Velodyne model velodyne_decoder knows: product id, lasers, rated range, accepted names."""

from __future__ import annotations

import numpy as np
import velodyne_decoder as vd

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
BLOCK_DTYPE = np.dtype(
    [("flag", "<u2"), ("azimuth", "<u2"), ("records", [("d", "<u2"), ("r", "u1")], 32)]
)
BLOCKS_PER_PACKET = 12
PACKET_DTYPE = np.dtype(
    [
        ("blocks", BLOCK_DTYPE, BLOCKS_PER_PACKET),
        ("stamp_us", "<u4"),
        ("ret", "u1"),
        ("product", "u1"),
    ]
)  # one data packet: 12 blocks of 32 records, a stamp, the return mode and the product id
if PACKET_DTYPE.itemsize != PACKET_BYTES:  # a layout typo would misread every packet
    raise ImportError(
        f"Velodyne packet layout is {PACKET_DTYPE.itemsize} bytes, not {PACKET_BYTES}"
    )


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
