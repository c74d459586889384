"""`benchmarks/planner_latency.py --sensor`: the latency of dt-rh deciding on a sensor's tracks."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from interpnav.config import SensorConfig, sensor_profile
from interpnav.library.builtin import builtin_library
from interpnav.planners.registry import build_planner
from interpnav.runner import DatasetTraining, planner_context, run_episode
from interpnav.scenarios import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _scripts import load_script

latency = load_script("planner_latency")


def test_the_scenario_measured_is_under_the_sensor_given_and_its_own_without() -> None:
    assert latency.scenario_for("crowd").sensor == load_scenario("crowd").sensor
    assert latency.scenario_for("crowd").sensor == SensorConfig()  # crowd's own: ideal
    assert latency.scenario_for("crowd", "lidar").sensor == sensor_profile("lidar")
    assert latency.scenario_for("crowd", "rgbd").sensor == sensor_profile("rgbd")


@pytest.mark.slow
def test_under_a_sensor_the_closed_loop_is_the_run_under_that_sensor(tmp_path: Path) -> None:
    out = tmp_path / "lidar.json"
    argv = ["--seeds", "900", "--scenarios", "crowd", "--sensor", "lidar", "--out", str(out)]
    assert latency.main(argv) == 0
    result = json.loads(out.read_text())
    assert result["sensor"] == "lidar"
    assert result["command"].endswith(f"--sensor lidar --out {out}")
    part = result["scenarios"]["crowd"]
    assert part["sensor"] == "lidar"
    (episode,) = part["closed_loop"]["episodes"]
    # The episode timed is the one `interpnav run crowd --sensor lidar --seed 900` drives.
    scenario = load_scenario("crowd").with_sensor("lidar")
    training = DatasetTraining(builtin_library(scenario.delta_th_m), scenario)
    planner = build_planner("dt-rh", planner_context(scenario, training, seed=900))
    run = run_episode(scenario, planner, seed=900, record_decisions=False)
    assert episode["min_distance_m"] == run.metrics.min_distance_m
    assert episode["interference_free"] == run.metrics.interference_free
    assert episode["steps"] == run.episode.times.shape[0] - 1
    assert part["closed_loop"]["decision_ms"]["n"] > 0
    # The tracks of a lidar are fewer than the ideal sensor's people within range.
    ideal = load_scenario("crowd")
    ideal_run = run_episode(
        ideal,
        build_planner("dt-rh", planner_context(ideal, training, seed=900)),
        seed=900,
        record_decisions=False,
    )
    assert ideal_run.metrics.min_distance_m != run.metrics.min_distance_m
    assert part["replay_dt_rh_identical_to_closed_loop"] is True


def test_an_unknown_sensor_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.json"
    assert latency.main(["--sensor", "sonar", "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [
        "planner_latency: error: --sensor must be one of ['ideal', 'lidar', 'rgbd'], got 'sonar'"
    ]
    assert not out.exists()
