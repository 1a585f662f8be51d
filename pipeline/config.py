"""Load YAML files into validated pydantic models, with errors naming the key and the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

ModelT = TypeVar("ModelT", bound=BaseModel)

DATASETS = Path(__file__).resolve().parent.parent / "datasets"


class ConfigError(ValueError):
    """A configuration or scenario file that cannot be used; the message names file and key."""


def format_validation_error(error: ValidationError, source: str) -> str:
    """One line per problem: `file: key.path: message`."""
    lines = []
    for item in error.errors():
        key = ".".join(str(part) for part in item["loc"]) or "<root>"
        lines.append(f"{source}: {key}: {item['msg']}")
    return "\n".join(lines)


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


def resolve_named(name_or_path: str | Path, folder: str) -> Path:
    """A path as given, or `datasets/<folder>/<name>.yaml` for a bare name."""
    path = Path(name_or_path)
    if path.suffix in {".yaml", ".yml"} or path.exists():
        return path
    candidate = DATASETS / folder / f"{name_or_path}.yaml"
    if not candidate.is_file():
        known = sorted(p.stem for p in (DATASETS / folder).glob("*.yaml"))
        raise ConfigError(f"unknown {folder[:-1]} '{name_or_path}' (known: {', '.join(known)})")
    return candidate
