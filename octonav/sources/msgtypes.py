"""Typestores for ROS1 / ROS2 bags, with the message types the stock stores lack."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

# Definitions registered when a store (or a bag without embedded definitions) lacks them.
EXTRA_MSGS: dict[str, str] = {
    "velodyne_msgs/msg/VelodynePacket": "builtin_interfaces/Time stamp\nuint8[1206] data\n",
    "velodyne_msgs/msg/VelodyneScan": (
        "std_msgs/Header header\nvelodyne_msgs/VelodynePacket[] packets\n"
    ),
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
}

_NUMPY = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


@cache
def typestore_for(*, ros1: bool) -> Typestore:
    """The ROS1 Noetic or ROS2 Humble typestore with velodyne_msgs and tf2_msgs registered."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    missing: dict[str, Any] = {}
    for name, text in EXTRA_MSGS.items():
        if name not in store.types:
            missing.update(get_types_from_msg(text, name))
    store.register(missing)
    return store


def _default(store: Typestore, node: tuple[Any, Any]) -> Any:
    kind, spec = node
    kind = int(kind)
    if kind == 1:  # BASE
        base = spec[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        return 0.0 if base.startswith("float") else 0
    if kind == 2:  # NAME
        return build(store, spec)
    inner, length = spec
    if int(inner[0]) == 1 and inner[1][0] in _NUMPY:
        return np.zeros(length if kind == 3 else 0, dtype=_NUMPY[inner[1][0]])
    return [_default(store, inner) for _ in range(length if kind == 3 else 0)]


DEFAULTS_CACHE: dict[tuple[int, str], dict[str, Any]] = {}


def defaults_of(store: Typestore, msgtype: str) -> dict[str, Any]:
    """Default field values of `msgtype` (cached; nested default messages are shared)."""
    key = (id(store), msgtype)
    if key not in DEFAULTS_CACHE:
        _, fields = store.fielddefs[msgtype]
        DEFAULTS_CACHE[key] = {name: _default(store, node) for name, node in fields}
    return DEFAULTS_CACHE[key]


def build(store: Typestore, msgtype: str, **values: Any) -> Any:
    """A message of `msgtype` with the given fields (case-insensitive names), others defaulted."""
    defaults = defaults_of(store, msgtype)
    kwargs = dict(defaults)
    for key, value in values.items():
        name = key if key in defaults else _lower(store, msgtype).get(key.lower())
        if name is None:
            raise KeyError(f"{msgtype} has no field {key!r}")
        kwargs[name] = value
    for name, value in kwargs.items():
        if isinstance(value, np.ndarray | list) and value is defaults[name]:
            kwargs[name] = value.copy()
    return store.types[msgtype](**kwargs)


@cache
def _lower_cached(store_id: int, msgtype: str, names: tuple[str, ...]) -> dict[str, str]:
    return {name.lower(): name for name in names}


def _lower(store: Typestore, msgtype: str) -> dict[str, str]:
    return _lower_cached(id(store), msgtype, tuple(defaults_of(store, msgtype)))


def stamp_msg(store: Typestore, stamp: float) -> Any:
    """A builtin_interfaces/Time for `stamp` seconds (integer nanoseconds, no float drift)."""
    ns = int(round(stamp * 1e9))
    return store.types["builtin_interfaces/msg/Time"](
        sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
    )


def header(store: Typestore, stamp: float, frame_id: str) -> Any:
    """A std_msgs/Header (ROS1's seq left at 0)."""
    return build(store, "std_msgs/msg/Header", stamp=stamp_msg(store, stamp), frame_id=frame_id)


def stamp_seconds(stamp: Any) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9
