"""A tiny scenario and a small real training library, shared by the benchmark tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from interpnav.config import DatasetConfig, LibraryConfig
from interpnav.experiments.library import build_dataset
from interpnav.io import create

TINY_SCENARIO = """
[scenario]
name = "tiny"
robot_start = [0.0, 0.0]
robot_goal = [6.0, 0.0]
robot_initial_speed_mps = 0.6
time_limit_factor = 2.0

[planner]
decision_every_steps = 5

[crowd]
count = 3
approach_distance_m = [3.0, 5.0]
timing_jitter_s = 1.0
"""


@pytest.fixture(scope="session")
def tiny_scenario(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of a 6 m scenario with a crowd of three, deciding every 5 steps (fast dt trials)."""
    path = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    path.write_text(TINY_SCENARIO)
    return str(path)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of a small library (two encounters per grid command, about 9,000 samples)."""
    config = LibraryConfig(dataset=DatasetConfig(runs_per_command=2, encounter_duration_s=10.0))
    samples, metadata = build_dataset(config, seed=0, jobs=1, progress=False)
    path = Path(tmp_path_factory.mktemp("dataset")) / "tiny-library"
    create(path, samples, metadata)
    return str(path)
