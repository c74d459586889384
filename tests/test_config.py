"""Configuration: TOML loading rejects unknown keys and wrong types, naming key and file."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from interpnav.config import (
    ConfigError,
    DatasetConfig,
    HumanConfig,
    MonitorConfig,
    PlannerConfig,
    RobotConfig,
    WorldConfig,
    from_mapping,
    load_toml,
)

ALL_CONFIGS = [HumanConfig, RobotConfig, WorldConfig, DatasetConfig, MonitorConfig, PlannerConfig]


@dataclasses.dataclass(frozen=True)
class _Nested:
    world: WorldConfig = WorldConfig()
    humans: HumanConfig = HumanConfig()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_defaults_are_literature_values() -> None:
    humans = HumanConfig()
    assert (humans.tau_s, humans.radius_m, humans.v0_m2s2, humans.sigma_m) == (0.5, 0.35, 2.1, 0.3)
    assert (humans.fov_deg, humans.out_of_view_weight) == (100.0, 0.5)
    assert WorldConfig().delta_th_m == 1.5
    assert WorldConfig().dt_s == 0.1
    assert WorldConfig().sensing_range_m == 5.0


@pytest.mark.parametrize("cls", ALL_CONFIGS)
def test_empty_mapping_gives_the_dataclass_defaults(cls: type) -> None:
    assert from_mapping(cls, {}) == cls()


def test_values_are_read_and_lists_become_tuples(tmp_path: Path) -> None:
    path = _write(tmp_path, "velocities_mps = [0.3, 0.6]\nlanes_m = [-1, 0, 1]\n")
    config = load_toml(DatasetConfig, path)
    assert config.velocities_mps == (0.3, 0.6)
    assert config.lanes_m == (-1.0, 0.0, 1.0)
    assert all(isinstance(lane, float) for lane in config.lanes_m)


def test_nested_tables(tmp_path: Path) -> None:
    path = _write(tmp_path, "[world]\ndt_s = 0.05\n[humans]\ntau_s = 0.4\n")
    config = load_toml(_Nested, path)
    assert config.world.dt_s == 0.05
    assert config.humans.tau_s == 0.4
    assert config.humans.radius_m == HumanConfig().radius_m


def test_typo_key_names_key_and_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "[world]\ndelta_thm = 1.0\n")
    with pytest.raises(ConfigError) as info:
        load_toml(_Nested, path)
    message = str(info.value)
    assert str(path) in message
    assert "world.delta_thm" in message
    assert "unknown key" in message


def test_wrong_type_names_key_and_file(tmp_path: Path) -> None:
    path = _write(tmp_path, '[world]\ndt_s = "fast"\n')
    with pytest.raises(ConfigError) as info:
        load_toml(_Nested, path)
    assert "world.dt_s" in str(info.value)
    assert str(path) in str(info.value)
    assert "expected a number" in str(info.value)


def test_bool_is_not_a_number() -> None:
    with pytest.raises(ConfigError, match="dt_s"):
        from_mapping(WorldConfig, {"dt_s": True})


def test_negative_dt_is_rejected(tmp_path: Path) -> None:
    path = _write(tmp_path, "[world]\ndt_s = -0.1\n")
    with pytest.raises(ConfigError) as info:
        load_toml(_Nested, path)
    assert "dt_s" in str(info.value)
    assert "positive" in str(info.value)
    assert str(path) in str(info.value)


def test_empty_velocity_set_is_rejected() -> None:
    with pytest.raises(ConfigError, match="velocity set is empty"):
        from_mapping(DatasetConfig, {"velocities_mps": []})


def test_literal_choices_are_checked() -> None:
    with pytest.raises(ConfigError, match="'unicycle', 'omni'"):
        from_mapping(RobotConfig, {"model": "tank"})


def test_optional_values_accept_none_or_number() -> None:
    assert from_mapping(MonitorConfig, {"delta": 0.5}).delta == 0.5
    with pytest.raises(ConfigError, match="delta"):
        from_mapping(MonitorConfig, {"delta": "wide"})


def test_malformed_toml_names_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "[world\n")
    with pytest.raises(ConfigError) as info:
        load_toml(_Nested, path)
    assert str(path) in str(info.value)
    assert "not valid TOML" in str(info.value)


def test_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        load_toml(WorldConfig, tmp_path / "absent.toml")


def test_a_folder_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="is a folder, not a TOML file"):
        load_toml(WorldConfig, tmp_path)


def test_configs_are_frozen() -> None:
    config = WorldConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.dt_s = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("cls", ALL_CONFIGS)
def test_every_field_documents_itself(cls: type) -> None:
    doc = cls.__doc__ or ""
    for f in dataclasses.fields(cls):
        assert f.name in doc, f"{cls.__name__}.{f.name} is not documented"
