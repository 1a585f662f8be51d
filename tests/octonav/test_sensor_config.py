"""Sensor YAMLs that `extends:` a preset or a file, and `dump-config --sensor`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_sensor, merge_sections
from perception import PerceptionError

runner = CliRunner()


def test_extends_a_preset_overrides_keys_and_merges_sections(tmp_path: Path) -> None:
    path = tmp_path / "rover.yaml"
    path.write_text(
        "extends: vlp16\nmount: {xyz: [0.2, 0.0, 0.6]}\nground: {distance_threshold_m: 0.1}\n"
    )
    mine, preset = load_sensor(path), load_sensor("vlp16")
    assert mine.name == "rover"  # named after its file, not its parent
    assert mine.mount.xyz == (0.2, 0.0, 0.6) and mine.mount.rpy_deg == preset.mount.rpy_deg
    assert mine.ground.distance_threshold_m == 0.1
    # Everything not given is the preset's, section by section.
    untouched = preset.ground.model_dump(exclude={"distance_threshold_m"})
    assert mine.ground.model_dump(exclude={"distance_threshold_m"}) == untouched
    assert mine.grid == preset.grid and mine.obstacles == preset.obstacles


def test_extends_a_file_relative_to_its_own_folder(tmp_path: Path) -> None:
    (tmp_path / "base").mkdir()
    (tmp_path / "base" / "site.yaml").write_text(
        "extends: kinect-v1\nname: site\nrange: {min_m: 0.5, max_m: 3.0}\n"
    )
    (tmp_path / "robot.yaml").write_text("extends: base/site.yaml\nmount: {xyz: [0, 0, 0.8]}\n")
    config = load_sensor(tmp_path / "robot.yaml")
    assert (config.range.min_m, config.range.max_m) == (0.5, 3.0)
    assert config.mount.xyz == (0.0, 0.0, 0.8)
    assert config.mount.rpy_deg == load_sensor("kinect-v1").mount.rpy_deg  # two levels up
    assert config.mount.optical_frame


def test_a_cycle_is_an_error_naming_the_files(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(PerceptionError, match=r"b\.yaml: extends: 'a\.yaml' makes a cycle"):
        load_sensor(tmp_path / "a.yaml")
    (tmp_path / "self.yaml").write_text("extends: self.yaml\n")
    with pytest.raises(PerceptionError, match="makes a cycle"):
        load_sensor(tmp_path / "self.yaml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("extends: hokuyo\n", r"mine\.yaml: extends: unknown sensor preset 'hokuyo' \(known:"),
        ("extends: nowhere.yaml\n", r"mine\.yaml: extends: .*nowhere\.yaml: no such file"),
        ("extends: [vlp16]\n", r"mine\.yaml: extends: expected a sensor preset name"),
        ("extends: vlp16\nground: {max_tilt_deg: -1}\n", r"mine\.yaml: ground\.max_tilt_deg: "),
        ("extends: vlp16\nground: {tilt: 3}\n", r"mine\.yaml: ground\.tilt: Extra inputs"),
    ],
)
def test_bad_extends_name_the_file_and_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    with pytest.raises(PerceptionError, match=message):
        load_sensor(path)


def test_errors_name_the_file_that_set_the_key(tmp_path: Path) -> None:
    (tmp_path / "parent.yaml").write_text("extends: vlp16\nrange: {min_m: 40.0}\n")
    (tmp_path / "child.yaml").write_text("extends: parent.yaml\nname: child\n")
    with pytest.raises(PerceptionError) as info:
        load_sensor(tmp_path / "child.yaml")
    assert str(info.value).startswith(f"{tmp_path / 'parent.yaml'}: range")


def test_a_file_with_only_a_mount_must_extend_a_preset(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nmount: {xyz: [0, 0, 0.5]}\n")
    with pytest.raises(PerceptionError) as info:
        load_sensor(path)
    message = str(info.value)
    assert message.startswith(f"{path}: no range, grid, ground, obstacles section")
    assert "extends: vlp16" in message and "\n" not in message


def test_dump_config_sensor_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "rover.yaml"
    path.write_text("extends: kitti-hdl64\nground: {max_tilt_deg: 4.0}\n")
    result = runner.invoke(app, ["dump-config", "--sensor", str(path)])
    assert result.exit_code == 0, result.output
    dumped = yaml.safe_load(result.output)
    assert "extends" not in dumped and dumped["ground"]["max_tilt_deg"] == 4.0
    assert dumped["grid"]["resolution_m"] == load_sensor("kitti-hdl64").grid.resolution_m
    again = tmp_path / "dumped.yaml"
    again.write_text(result.output)
    assert load_sensor(again) == load_sensor(path)  # complete: loads without `extends:`
    preset = runner.invoke(app, ["dump-config", "--sensor", "vlp16"])
    assert preset.exit_code == 0 and yaml.safe_load(preset.output)["name"] == "vlp16"


def test_dump_config_keeps_the_robot_default_and_rejects_bad_input() -> None:
    robot = runner.invoke(app, ["dump-config"])
    assert robot.exit_code == 0 and "planner" in yaml.safe_load(robot.output)
    unknown = runner.invoke(app, ["dump-config", "--sensor", "hokuyo"])
    assert unknown.exit_code == 2 and "unknown sensor preset 'hokuyo'" in unknown.output
    both = runner.invoke(app, ["dump-config", "--sensor", "vlp16", "--robot", "octopus3"])
    assert both.exit_code == 2 and "not both" in both.output


def _nodes(tree: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[tuple, Any]]:
    out: list[tuple[tuple, Any]] = []
    for key, value in tree.items():
        out.append(((*prefix, key), value))
        if isinstance(value, dict):
            out += _nodes(value, (*prefix, key))
    return out


_keys = st.sampled_from(["a", "b", "c", "d"])
_trees = st.recursive(
    st.integers(0, 9), lambda inner: st.dictionaries(_keys, inner, max_size=4), max_leaves=12
)


def _leaves(tree: Any, prefix: tuple[str, ...] = ()) -> dict[tuple[str, ...], Any]:
    # Key path → value of every non-mapping value (an empty section says nothing).
    if not isinstance(tree, dict):
        return {prefix: tree}
    out: dict[tuple[str, ...], Any] = {}
    for key, value in tree.items():
        out |= _leaves(value, (*prefix, key))
    return out


@given(base=st.dictionaries(_keys, _trees, max_size=4),
       override=st.dictionaries(_keys, _trees, max_size=4))  # fmt: skip
def test_merge_keeps_every_override_and_the_rest_of_the_base(
    base: dict[str, Any], override: dict[str, Any]
) -> None:
    merged = _leaves(merge_sections(base, override))
    given_leaves = _leaves(override)
    for path, value in given_leaves.items():
        if path:
            assert merged[path] == value  # what the child says, it gets
    for path, value in _leaves(base).items():
        # Replaced: a value given at the path or above it, or a section where it was a value.
        shadowed = any(
            path[: len(q)] == q and (not isinstance(v, dict) or q == path)
            for q, v in _nodes(override)
        )
        if path and not shadowed:
            assert merged[path] == value  # what it does not say, the parent says


def test_the_shipped_example_extends_the_preset() -> None:
    example = Path(__file__).resolve().parents[2] / "datasets" / "configs" / "my-vlp16.yaml"
    config, preset = load_sensor(example), load_sensor("vlp16")
    assert config.name == "my-vlp16" and config.mount.xyz == (0.1, 0.0, 0.95)
    assert config.range.min_m == 0.6 and config.ground == preset.ground
