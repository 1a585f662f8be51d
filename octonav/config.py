"""Configuration in one place: YAML into validated models; presets shipped as package data."""

from __future__ import annotations

from importlib.resources import as_file, files
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import BaseModel, ValidationError

from octonav import DEFAULT_ROBOT
from perception.config import PerceptionConfig, format_validation_error, read_yaml_mapping
from perception.errors import PerceptionError

if TYPE_CHECKING:
    from octonav.robot_config import RobotConfig as RobotConfig

ModelT = TypeVar("ModelT", bound=BaseModel)

# The presets (robots, sensors, scenarios) are package data: found inside the installed
# distribution, never through a path into a checkout.
PRESET_KINDS = ("robots", "sensors", "scenarios")


class ConfigError(ValueError):
    """A configuration or scenario file that cannot be used; the message names file and key."""


def preset_folder(kind: str) -> Traversable:
    """The package-data folder of one kind of preset (`robots`, `sensors`, `scenarios`)."""
    if kind not in PRESET_KINDS:
        raise ValueError(f"unknown preset kind '{kind}' (known: {', '.join(PRESET_KINDS)})")
    return files("octonav") / "presets" / kind


def preset_names(kind: str) -> list[str]:
    """The names of the shipped presets of one kind, sorted."""
    return sorted(
        entry.name.removesuffix(".yaml")
        for entry in preset_folder(kind).iterdir()
        if entry.name.endswith(".yaml")
    )


def read_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping; a missing file or non-mapping content is a ConfigError."""
    try:
        return read_yaml_mapping(path)
    except PerceptionError as exc:
        raise ConfigError(str(exc)) from None


def validate(model: type[ModelT], data: Any, source: str) -> ModelT:
    """Validate `data` against `model`, turning pydantic's error into a ConfigError."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source)) from None


def load_model(model: type[ModelT], path: Path) -> ModelT:
    """Read and validate a YAML file."""
    return validate(model, read_yaml(path), str(path))


def is_path(name_or_path: str | Path) -> bool:
    """A YAML path (by suffix or because it exists) rather than a preset name."""
    path = Path(name_or_path)
    return path.suffix in {".yaml", ".yml"} or path.exists()


def preset_path(name: str, kind: str) -> Traversable:
    """The shipped preset `name` of `kind`; an unknown name lists the real choices."""
    entry = preset_folder(kind) / f"{name}.yaml"
    if not entry.is_file():
        known = ", ".join(preset_names(kind))
        raise ConfigError(f"unknown {kind[:-1]} '{name}' (known: {known})")
    return entry


def _load_named(model: type[ModelT], name_or_path: str | Path, kind: str) -> ModelT:
    if is_path(name_or_path):
        return load_model(model, Path(name_or_path))
    entry = preset_path(str(name_or_path), kind)
    with as_file(entry) as path:
        return load_model(model, path)


def __getattr__(name: str) -> Any:
    # RobotConfig needs the planner and locomotion packages (~0.1-0.2 s to import): loaded
    # when a robot is, not when `detect` reads a sensor config.
    if name == "RobotConfig":
        from octonav.robot_config import RobotConfig

        return RobotConfig
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT) -> RobotConfig:
    """A robot config by preset name (`octopus3`) or by path."""
    from octonav.robot_config import RobotConfig

    return _load_named(RobotConfig, name_or_path, "robots")


# A sensor YAML without `extends:` must give these sections itself: generic defaults for them
# (0-100 m range, 0.1 m cells, a 25° ground) would run silently and wrongly on any real sensor.
SENSOR_ESSENTIAL = ("mount", "range", "grid", "ground", "obstacles")

Layer = tuple[str, dict[str, Any]]  # (file, its own keys)


def _sensor_entry(
    name_or_path: str | Path, relative_to: Path | None
) -> tuple[str, Path | Traversable | None]:
    # (label, file) of a sensor preset name or YAML path; a relative path is taken from the
    # folder of the file that names it. An unknown preset gives file None.
    if is_path(name_or_path):
        path = Path(name_or_path)
        if relative_to is not None and not path.is_absolute():
            path = relative_to / path
        return str(path), path
    entry = preset_folder("sensors") / f"{name_or_path}.yaml"
    return str(name_or_path), entry if entry.is_file() else None


def _read_sensor_yaml(label: str, entry: Path | Traversable) -> dict[str, Any]:
    return read_yaml_mapping(entry, label=label)


def _identity(entry: Path | Traversable) -> str:
    return str(entry.resolve()) if isinstance(entry, Path) else f"preset:{entry}"


def sensor_layers(name_or_path: str | Path) -> list[Layer]:
    """The file and every file it `extends`, child first; cycles and bad parents are errors."""
    label, entry = _sensor_entry(name_or_path, None)
    if entry is None:
        known = ", ".join(preset_names("sensors"))
        raise PerceptionError(f"unknown sensor preset '{name_or_path}' (known: {known})")
    layers: list[Layer] = []
    seen: list[str] = []
    while True:
        data = _read_sensor_yaml(label, entry)
        seen.append(_identity(entry))
        parent = data.pop("extends", None)
        layers.append((label, data))
        if parent is None:
            return layers
        if not isinstance(parent, str) or not parent.strip():
            raise PerceptionError(
                f"{label}: extends: expected a sensor preset name or a YAML path, got {parent!r}"
            )
        folder = entry.parent if isinstance(entry, Path) else None
        parent_label, parent_entry = _sensor_entry(parent, folder)
        if parent_entry is None:
            known = ", ".join(preset_names("sensors"))
            raise PerceptionError(
                f"{label}: extends: unknown sensor preset '{parent}' (known: {known})"
            )
        if not parent_entry.is_file():
            raise PerceptionError(f"{label}: extends: {parent_label}: no such file")
        if _identity(parent_entry) in seen:
            chain = " → ".join([lab for lab, _ in layers] + [parent_label])
            raise PerceptionError(f"{label}: extends: {parent!r} makes a cycle ({chain})")
        label, entry = parent_label, parent_entry


def merge_sections(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """`override` on top of `base`: keys given replace, nested mappings merge key by key."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_sections(out[key], value)
        else:
            out[key] = value
    return out


def _origin(loc: tuple[Any, ...], layers: list[Layer]) -> str:
    # The file (child first) that sets the longest prefix of the key path `loc`.
    best, depth = layers[0][0], 0
    for label, data in layers:
        node: Any = data
        for level, part in enumerate(loc, start=1):
            if not isinstance(node, dict) or part not in node:
                break
            node = node[part]
            if level > depth:
                best, depth = label, level
    return best


def _merged(layers: list[Layer]) -> dict[str, Any]:
    merged: dict[str, Any] = {}
    for _, data in reversed(layers):
        merged = merge_sections(merged, data)
    if len(layers) > 1 and "name" not in layers[0][1]:
        # A derived file is not its parent: it is named after itself unless it says otherwise.
        merged["name"] = Path(layers[0][0]).stem
    missing = [key for key in SENSOR_ESSENTIAL if key not in merged]
    if missing:
        presets = ", ".join(preset_names("sensors"))
        raise PerceptionError(
            f"{layers[-1][0]}: no {', '.join(missing)} section and no 'extends:': start from a "
            f"preset with e.g. 'extends: vlp16' (presets: {presets}), or give every section "
            f"({', '.join(SENSOR_ESSENTIAL)}); generic defaults fit no real sensor"
        )
    return merged


def sensor_data(name_or_path: str | Path) -> dict[str, Any]:
    """The merged mapping of a sensor YAML and the presets or files it `extends`, unvalidated."""
    return _merged(sensor_layers(name_or_path))


def load_sensor(name_or_path: str | Path) -> PerceptionConfig:
    """A sensor config by preset name (`kinect-v1`, `vlp16`, `kitti-hdl64`) or by path.

    A YAML may start from a preset or another file with `extends: NAME-or-PATH` (a relative
    path is taken from its own folder): the keys it gives override, nested sections merge.
    Without `extends:` it must give every section of SENSOR_ESSENTIAL. Errors name the file
    that set the key.
    """
    layers = sensor_layers(name_or_path)
    try:
        return PerceptionConfig.model_validate(_merged(layers))
    except ValidationError as exc:
        lines = []
        for item in exc.errors():
            key = ".".join(str(part) for part in item["loc"]) or "<root>"
            lines.append(f"{_origin(tuple(item['loc']), layers)}: {key}: {item['msg']}")
        raise PerceptionError("\n".join(lines)) from None


def load_scenario_file(name_or_path: str | Path, model: type[ModelT]) -> ModelT:
    """A scenario by preset name (`experiment1` …) or by path, validated against `model`."""
    return _load_named(model, name_or_path, "scenarios")


def with_derived_capability(robot: RobotConfig) -> RobotConfig:
    """The robot with the planner's |w(θ)| derived from its locomotion model (issue 4, item 7)."""
    from locomotion import RobotModel, derive_capability

    if robot.locomotion is None:
        raise ConfigError(f"robot '{robot.name}': no locomotion section to derive |w(θ)| from")
    model = RobotModel.from_config(robot.locomotion)
    degrees, metres = derive_capability(model, plan_cycle_s=robot.planner.cycle_s)
    table = [(float(d), float(m)) for d, m in zip(degrees, metres, strict=True)]
    planner = robot.planner.model_validate(
        robot.planner.model_dump() | {"walking_capability": table}
    )
    return robot.model_copy(update={"planner": planner})
