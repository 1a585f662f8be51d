"""Configuration in one place: YAML into validated models; presets shipped as package data."""

from __future__ import annotations

from importlib.resources import as_file, files
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from locomotion.config import LocomotionConfig
from perception.config import PerceptionConfig, format_validation_error, load_config
from perception.errors import PerceptionError
from planning.config import PlannerConfig

ModelT = TypeVar("ModelT", bound=BaseModel)

# The presets (robots, sensors, scenarios) are package data: found inside the installed
# distribution, never through a path into a checkout.
PRESET_KINDS = ("robots", "sensors", "scenarios")
DEFAULT_ROBOT = "octopus3"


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
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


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


class RobotConfig(BaseModel):
    """One robot: its name, the §3 planner's parameters and the §4 mechanism."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    planner: PlannerConfig
    locomotion: LocomotionConfig | None = None


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT) -> RobotConfig:
    """A robot config by preset name (`octopus3`) or by path."""
    return _load_named(RobotConfig, name_or_path, "robots")


def load_sensor(name_or_path: str | Path) -> PerceptionConfig:
    """A sensor config by preset name (`kinect-v1`, `vlp16`, `kitti-hdl64`) or by path."""
    if is_path(name_or_path):
        return load_config(Path(name_or_path))
    try:
        entry = preset_path(str(name_or_path), "sensors")
    except ConfigError:
        known = ", ".join(preset_names("sensors"))
        raise PerceptionError(f"unknown sensor preset '{name_or_path}' (known: {known})") from None
    with as_file(entry) as path:
        return load_config(path)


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
