"""Velodyne data packets checked before the decoder sees them: size, block flags, factory bytes,
azimuths in range and increasing, plausible distances (vectorised per scan, scalar per datagram)."""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

from octonav.sources.velodyne_models import (
    _FLAG_LOWER,
    _FLAG_UPPER,
    DISTANCE_UNIT_M,
    MAX_FAR_SHARE,
    MAX_PACKET_SWEEP,
    MODEL_OF_PRODUCT,
    PACKET_BYTES,
    PACKET_DTYPE,
    PRODUCT_OF,
    RATED_RANGE_M,
    RETURN_MODES,
)


def as_array(packets: list[bytes] | NDArray[np.uint8]) -> NDArray[Any]:
    """Packets of exactly 1206 bytes as a structured `(P,)` array (a view, no copy)."""
    if isinstance(packets, np.ndarray):
        return packets.reshape(-1, PACKET_BYTES).view(PACKET_DTYPE).reshape(-1)
    return np.frombuffer(b"".join(packets), dtype=PACKET_DTYPE)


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
