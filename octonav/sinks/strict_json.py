"""Strict JSON out: NaN and ±Infinity never written (`null`, with a `<key>_reason` beside it)."""

from __future__ import annotations

import json
import math
from typing import Any


def _reason(value: float) -> str:
    return "not a number" if math.isnan(value) else f"{'-' if value < 0 else '+'}infinite"


def sanitise(value: Any) -> Any:
    """`value` with every non-finite float replaced by None; dict keys get a `_reason` beside."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        out: dict[Any, Any] = {}
        for key, item in value.items():
            if isinstance(item, float) and not math.isfinite(item):
                out[key] = None
                out[f"{key}_reason"] = _reason(item)
            else:
                out[key] = sanitise(item)
        return out
    if isinstance(value, list | tuple):
        return [sanitise(item) for item in value]
    if hasattr(value, "item") and getattr(value, "ndim", None) == 0:  # numpy scalars
        return sanitise(value.item())
    return value


def dumps(value: Any, **options: Any) -> str:
    """`json.dumps` that never writes NaN/Infinity (`allow_nan=False` after `sanitise`)."""
    try:
        return json.dumps(value, allow_nan=False, **options)
    except ValueError:  # a non-finite float somewhere: replace it, say why
        return json.dumps(sanitise(value), allow_nan=False, **options)
