"""The harness under a whole sensor configuration (a profile with fields changed)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from interpnav.bench import BenchError, BenchSpec, run_benchmark
from interpnav.bench.stats import TrialOutcome
from interpnav.config import sensor_profile
from interpnav.scenarios import load_scenario


def _untimed(outcome: TrialOutcome) -> TrialOutcome:
    return replace(outcome, scenario="", decision_ms=(), wall_s=0.0)


def test_a_sensor_configuration_runs_as_the_scenario_file_with_that_table(
    tiny_scenario: str, tmp_path: Path
) -> None:
    noisy = sensor_profile("lidar", noise_sigma_m=0.3)
    spec = BenchSpec(tiny_scenario, trials=2, planners=("orca",), sensor=noisy)
    given = run_benchmark(spec, progress=False)
    assert given.sensor == "lidar"
    path = tmp_path / "noisy.toml"
    path.write_text(load_scenario(tiny_scenario).with_sensor(noisy).to_toml())
    assert "noise_sigma_m = 0.3" in path.read_text()
    from_file = run_benchmark(BenchSpec(str(path), trials=2, planners=("orca",)), progress=False)
    assert [_untimed(o) for o in given.outcomes] == [_untimed(o) for o in from_file.outcomes]
    lidar = run_benchmark(replace(spec, sensor="lidar"), progress=False)
    assert [_untimed(o) for o in lidar.outcomes] != [_untimed(o) for o in given.outcomes]


def test_a_sensor_that_is_neither_a_profile_nor_a_configuration_is_a_bench_error() -> None:
    with pytest.raises(BenchError, match="--sensor must be one of"):
        BenchSpec("crowd", trials=1, sensor="sonar").check()
    with pytest.raises(BenchError, match="profile name or a SensorConfig, got int"):
        BenchSpec("crowd", trials=1, sensor=3).check()  # type: ignore[arg-type]
