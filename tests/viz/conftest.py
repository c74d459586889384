"""Fixtures for the figure tests: a small dataset and a run directory in the run contract.

The run is written here, by hand, in the format the closed-loop runner promises
(``trajectory.csv``, ``humans.csv``, ``decisions.jsonl``, ``scenario.toml``, ``metrics.json``):
a straight robot crossing two people, the real monitor deciding every other step, and a ghost
placed beside the robot whenever the monitor asks for a correction.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import DatasetConfig, LibraryConfig
from interpnav.experiments.library import build_dataset
from interpnav.io import DatasetMetadata, create
from interpnav.monitor import InterferenceMonitor
from interpnav.sim import HumanSpec, World
from interpnav.types import ATTRIBUTE_NAMES, ROBOT_ATTRIBUTES, Command, EpisodeRecord, SampleBatch
from interpnav.viz.trees import TreeView

ROBOT_SPEED_MPS = 0.6
DECISION_EVERY_STEPS = 2
GHOST_OFFSET_M = 0.8


@pytest.fixture(scope="session")
def library() -> tuple[SampleBatch, DatasetMetadata]:
    """A small generated library (one encounter per command) and its metadata."""
    return build_dataset(LibraryConfig(dataset=DatasetConfig(runs_per_command=1)), seed=0)


@pytest.fixture(scope="session")
def samples(library: tuple[SampleBatch, DatasetMetadata]) -> SampleBatch:
    return library[0]


@pytest.fixture(scope="session")
def dataset_dir(
    tmp_path_factory: pytest.TempPathFactory, library: tuple[SampleBatch, DatasetMetadata]
) -> Path:
    path = tmp_path_factory.mktemp("data") / "library"
    create(path, library[0], library[1])
    return path


@pytest.fixture(scope="session")
def monitor(samples: SampleBatch) -> InterferenceMonitor:
    return InterferenceMonitor(random_state=0).fit(samples)


def write_fixture_run(run_dir: Path, monitor: InterferenceMonitor) -> EpisodeRecord:
    """Simulate the fixture run and write it to ``run_dir`` in the run contract."""
    humans = [
        HumanSpec(
            human_id=3,
            start=np.array([3.0, 4.0]),
            goal=np.array([3.0, -4.0]),
            preferred_speed_mps=1.0,
        ),
        HumanSpec(
            human_id=7,
            start=np.array([6.5, -3.5]),
            goal=np.array([1.0, 3.5]),
            preferred_speed_mps=0.9,
            start_time_s=1.0,
        ),
    ]
    goal = np.array([6.0, 0.0])
    world = World(
        humans, robot_start=np.zeros(2), robot_goal=goal, robot_initial_speed_mps=ROBOT_SPEED_MPS
    )
    observation = world.reset(seed=0)
    run_dir.mkdir(parents=True, exist_ok=True)
    trajectory: list[dict[str, object]] = []
    decisions: list[str] = []
    step = 0
    ghost_left = 0
    while True:
        mode, decision_ms, ghost = "nominal", "", None
        if step % DECISION_EVERY_STEPS == 0:
            robot = observation.robot
            decision = monitor.decide(robot, observation.humans, frame=observation.lane_frame)
            decision_ms = f"{decision.timings_ms['total']:.3f}"
            if decision.action != "nominal":
                ghost_left = 6
            mode = decision.action
            local_trees = {
                str(p.human_id): TreeView.from_estimator(p.tree, ATTRIBUTE_NAMES).to_dict()
                for p in decision.predictions
                if p.tree is not None
            }
            correction = decision.correction
            decisions.append(
                json.dumps(
                    {
                        "step": step,
                        "time_s": observation.time,
                        "query": "robot",
                        "query_state": {
                            "x": float(robot.position[0]),
                            "y": float(robot.position[1]),
                            "heading": robot.heading,
                            "speed": robot.speed,
                            "lane": decision.current_command[1],
                        },
                        "mode": mode,
                        "decision": decision.to_dict(),
                        "local_trees": local_trees,
                        "correction_tree": (
                            TreeView.from_estimator(correction.tree, ROBOT_ATTRIBUTES).to_dict()
                            if correction is not None and correction.tree is not None
                            else None
                        ),
                    }
                )
            )
        if ghost_left > 0:
            ghost = observation.robot.position + np.array([0.0, -GHOST_OFFSET_M])
            mode = "correct" if mode in ("nominal", "correct") else mode
            ghost_left -= 1
        r = observation.robot
        trajectory.append(
            {
                "step": step,
                "time_s": observation.time,
                "x": r.position[0],
                "y": r.position[1],
                "heading": r.heading,
                "vx": r.velocity[0],
                "vy": r.velocity[1],
                "ghost_x": "" if ghost is None else ghost[0],
                "ghost_y": "" if ghost is None else ghost[1],
                "mode": mode,
                "query_is_ghost": int(ghost is not None),
                "decision_ms": decision_ms,
            }
        )
        if world.terminated or world.truncated or step >= 140:
            break
        observation = world.step(Command(speed=ROBOT_SPEED_MPS)).observation
        step += 1
    episode = world.episode()
    with (run_dir / "trajectory.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(trajectory[0]))
        writer.writeheader()
        writer.writerows(trajectory)
    with (run_dir / "humans.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["step", "time_s", "human_id", "x", "y", "vx", "vy", "intended_x", "intended_y"]
        )
        for row in range(episode.times.shape[0]):
            for j, human_id in enumerate(episode.human_ids):
                position = episode.human_position[row, j]
                if not np.all(np.isfinite(position)):
                    continue
                velocity = episode.human_velocity[row, j]
                intended = episode.intended_position[row, j]
                writer.writerow(
                    [row, episode.times[row], int(human_id), *position, *velocity, *intended]
                )
    (run_dir / "decisions.jsonl").write_text("\n".join(decisions) + "\n")
    (run_dir / "scenario.toml").write_text('name = "fixture"\n')
    (run_dir / "metrics.json").write_text(
        json.dumps({"steps": step, "delta_th_m": episode.delta_th_m, "robot_goal": goal.tolist()})
    )
    return episode


@pytest.fixture(scope="session")
def recorded_run(
    tmp_path_factory: pytest.TempPathFactory, monitor: InterferenceMonitor
) -> tuple[Path, EpisodeRecord]:
    """The fixture run's directory and the simulator's own record of it."""
    run_dir = tmp_path_factory.mktemp("run") / "fixture-run"
    return run_dir, write_fixture_run(run_dir, monitor)


@pytest.fixture(scope="session")
def run_dir(recorded_run: tuple[Path, EpisodeRecord]) -> Path:
    return recorded_run[0]
