"""Command-line numbers checked before use: finite, and inside the range they make sense in."""

from __future__ import annotations

import math
from collections.abc import Sequence

MAX_TARGET_M = 1.0e4  # 10 km: farther is a typo, not a walk


def quiet_source_logs() -> None:
    """The commands report skipped frames themselves: the sources' log lines would repeat them."""
    import logging

    logging.getLogger("octonav.sources").setLevel(logging.ERROR)


def finite(
    value: float | None, option: str, *, positive: bool = False, limit: float | None = None
) -> float | None:
    """`value` when finite (and > 0 / within ±limit when asked), else a ValueError naming it."""
    if value is None:
        return None
    if not math.isfinite(value):
        raise ValueError(f"{option} {value}: not a finite number")
    if positive and value <= 0.0:
        raise ValueError(f"{option} {value}: must be > 0")
    if limit is not None and abs(value) > limit:
        raise ValueError(f"{option} {value}: beyond ±{limit:g}")
    return value


def target_xy(
    target: Sequence[float] | None, option: str = "--target"
) -> tuple[float, float] | None:
    """A target `X Y` in metres: both finite and within `MAX_TARGET_M`."""
    if target is None:
        return None
    x, y = (float(v) for v in target)
    finite(x, option, limit=MAX_TARGET_M)
    finite(y, option, limit=MAX_TARGET_M)
    return x, y
