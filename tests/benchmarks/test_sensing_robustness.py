"""`benchmarks/sensing_robustness.py`: its points, its contacts while moving, its JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from interpnav.bench import TrialTask
from interpnav.bench.stats import wilson_interval
from interpnav.config import sensor_profile
from interpnav.scenarios import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _scripts import load_script

robustness = load_script("sensing_robustness")

#: Fast planners: the harness plumbing is what is tested, not a planner.
FAST = "cv-mpc,orca"


def test_a_point_changes_one_quantity_of_the_lidar_profile() -> None:
    noise, detection = robustness.sweep_points("lidar", (0.2,), (0.7,))
    assert noise.sensor == sensor_profile("lidar", noise_sigma_m=0.2)
    assert noise.overrides == {"noise_sigma_m": 0.2}
    # One probability at every range: the far one is dropped, the noise is lidar's.
    assert detection.sensor == sensor_profile(
        "lidar", detection_probability=0.7, detection_probability_far=None
    )
    assert detection.sensor.noise_sigma_m == sensor_profile("lidar").noise_sigma_m


def _run(out: Path, *extra: str) -> dict[str, Any]:
    assert robustness.main([*extra, "--out", str(out)]) == 0
    return dict(json.loads((out / robustness.JSON_NAME).read_text()))


def test_the_quick_sweep_writes_every_point_and_the_same_seeds_give_the_same_counts(
    tmp_path: Path,
) -> None:
    argv = ["--quick", "--planners", FAST, "--sigmas", "0,0.4", "--probabilities", "0.5"]
    first = _run(tmp_path / "a", *argv)
    again = _run(tmp_path / "b", *argv, "--no-figure", "--jobs", "2")
    assert first["points"] == again["points"]  # every count, every trial, whatever --jobs
    assert (first["trials"], first["seeds"]) == (2, [0, 1])
    assert first["sweeps"] == {"noise_sigma_m": [0.0, 0.4], "detection_probability": [0.5]}
    points = first["points"]
    assert [(p["sweep"], p["value"], p["planner"]) for p in points] == [
        ("noise_sigma_m", 0.0, "cv-mpc"),
        ("noise_sigma_m", 0.0, "orca"),
        ("noise_sigma_m", 0.4, "cv-mpc"),
        ("noise_sigma_m", 0.4, "orca"),
        ("detection_probability", 0.5, "cv-mpc"),
        ("detection_probability", 0.5, "orca"),
    ]
    for point in points:
        trials = point["per_trial"]
        assert [t["seed"] for t in trials] == [0, 1]
        assert all(t["status"] == "ok" for t in trials) and point["failed"] == 0
        free = sum(t["interference_free"] for t in trials)
        assert point["interference_free"] == free and point["trials"] == 2
        assert point["interference_free_rate"] == free / 2
        assert point["interference_free_ci95"] == list(wilson_interval(free, 2))
        assert point["contacts"] == sum(t["contacts"] for t in trials)
        assert 0 <= point["contacts_while_moving"] <= point["contacts"]
        assert point["success"] == sum(t["success"] for t in trials)
    assert points[0]["sensor_overrides"] == {"noise_sigma_m": 0.0}
    assert points[4]["sensor_overrides"] == {
        "detection_probability": 0.5,
        "detection_probability_far": None,
    }
    # The noise reached the tracks: the same crowds, other distances.
    assert [t["min_distance_m"] for t in points[0]["per_trial"]] != [
        t["min_distance_m"] for t in points[2]["per_trial"]
    ]
    assert (tmp_path / "a" / robustness.FIGURE_NAME).stat().st_size > 10_000
    assert not (tmp_path / "b" / robustness.FIGURE_NAME).exists()
    readme = (tmp_path / "a" / "README.md").read_text()
    assert "the other `lidar` figures" in readme and "--planners cv-mpc,orca" in readme


def _scenario_file(path: Path, fields: str) -> str:
    """``crowd`` as a scenario file under ``[sensor] profile = "lidar"`` plus ``fields``."""
    text = load_scenario("crowd").with_sensor("lidar").to_toml()
    assert text.count('[sensor]\nprofile = "lidar"\n') == 1
    path.write_text(
        text.replace('[sensor]\nprofile = "lidar"\n', f'[sensor]\nprofile = "lidar"\n{fields}')
    )
    return str(path)


@pytest.mark.parametrize("planner", ["orca", pytest.param("dt-rh", marks=pytest.mark.slow)])
def test_a_point_is_the_lidar_scenario_file_with_its_field_and_lidar_its_own_value(
    tmp_path: Path, planner: str
) -> None:
    seed = 3
    argv = ["--planners", planner, "--trials", "1", "--seed", str(seed), "--no-figure"]
    result = _run(tmp_path / "out", *argv, "--sigmas", "0,0.05", "--probabilities", "1")
    noise_free, own, certain = ([p["per_trial"][0]] for p in result["points"])
    cases = [
        (noise_free, _scenario_file(tmp_path / "noise.toml", "noise_sigma_m = 0.0\n"), None),
        (
            certain,
            _scenario_file(
                tmp_path / "certain.toml",
                "detection_probability = 1.0\ndetection_probability_far = 1.0\n",
            ),
            None,
        ),
        (own, "crowd", "lidar"),  # lidar's own sigma is `--sensor lidar`
    ]
    for (entry,), scenario, sensor in cases:
        task = TrialTask(scenario, planner, 0, seed, result["dataset"], sensor=sensor)
        assert robustness.trial_entry(robustness.run_point_trial(0, task)) == entry
    assert noise_free != own != certain


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--sigmas", "-0.1"], "--sigmas: -0.1: sensor.noise_sigma_m"),
        (["--probabilities", "1.5"], "--probabilities: 1.5: sensor.detection_probability"),
        (["--sigmas", "0,x"], "--sigmas: 'x' is not a number"),
        (["--sigmas", "0.1,0.1"], "--sigmas: 0.1 is listed twice"),
        (["--sigmas", "", "--probabilities", ""], "no point to run"),
        (["--planners", "sonar"], "unknown planner 'sonar'"),
        (["--trials", "0"], "--trials must be a positive integer"),
        (["--base-sensor", "sonar"], "--base-sensor must be one of"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert robustness.main([*argv, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sensing_robustness: error: ")
    assert message in lines[0]
    assert not out.exists()


@pytest.mark.slow
def test_the_quick_defaults_with_dt_rh_give_the_same_counts_twice(tmp_path: Path) -> None:
    first = _run(tmp_path / "a", "--quick", "--no-figure")
    assert first["planners"] == ["dt-rh", "cv-mpc", "orca"] and len(first["points"]) == 6
    assert _run(tmp_path / "b", "--quick", "--no-figure")["points"] == first["points"]
