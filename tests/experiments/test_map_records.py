"""Decision records in a map name the obstacle nearest to the robot (issue 31, deliverable 7)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _closed_loop import SHORT_CORRIDOR, small_library_path

from interpnav.geometry import Map
from interpnav.io.run_dir import DECISIONS_FILE, read_run, write_run
from interpnav.runner import (
    episode_route,
    make_planner,
    nearest_obstacle_record,
    run_episode,
    scenario_dataset,
)
from interpnav.scenarios import load_scenario
from interpnav.terminal import render_decision

#: The two walls of :data:`SHORT_CORRIDOR` as (x_min, y_min, x_max, y_max), m.
WALL_BOXES = ((-2.0, 1.9, 8.0, 2.1), (-2.0, -1.6, 8.0, -1.4))


def _box_distance_m(point: np.ndarray, box: tuple[float, float, float, float]) -> float:
    x_min, y_min, x_max, y_max = box
    dx = max(x_min - point[0], 0.0, point[0] - x_max)
    dy = max(y_min - point[1], 0.0, point[1] - y_max)
    return float(np.hypot(dx, dy))


@pytest.fixture(scope="module")
def map_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "short-corridor.toml"
    path.write_text(SHORT_CORRIDOR)
    scenario = load_scenario(path)
    dataset = scenario_dataset(scenario, small_library_path())
    record = run_episode(scenario, make_planner("dt-rh", scenario, dataset), seed=0)
    return write_run(record, tmp_path_factory.mktemp("run") / "short-corridor-0")


def test_every_decision_in_a_map_names_the_nearest_obstacle_and_its_distance(
    map_run: Path,
) -> None:
    record = read_run(map_run)
    assert len(record.decisions) > 5
    obstacles = Map(record.obstacles)
    assert len(obstacles) == 2
    seen = set()
    for decision in record.decisions:
        near = decision["nearest_obstacle"]
        position = record.episode.robot_position[decision["step"]]
        # The walls are axis-aligned boxes: the distance to each is the closed form
        # hypot(dx, dy) of how far the point lies outside the box on each axis (the robot may
        # leave the corridor round an open end, so it is not always between the faces).
        distances = [_box_distance_m(position, box) for box in WALL_BOXES]
        expected = int(np.argmin(distances))
        assert near["obstacle"] == expected
        assert near["distance_m"] == pytest.approx(distances[expected], abs=1e-9)
        seen.add(near["obstacle"])
    assert 1 in seen


def test_the_terminal_prints_the_nearest_obstacle(map_run: Path) -> None:
    first = json.loads((map_run / DECISIONS_FILE).read_text().splitlines()[0])
    text = render_decision(first)
    assert "  nearest obstacle: obstacle 1, 1.40 m from the robot's centre" in text.splitlines()


def test_open_space_records_have_no_obstacle_key() -> None:
    assert nearest_obstacle_record(Map(), np.zeros(2)) == {}
    near = nearest_obstacle_record(
        Map([[[1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [1.0, 1.0]]]), [0.0, 0.0]
    )
    assert near == {"nearest_obstacle": {"obstacle": 0, "distance_m": 1.0}}


def test_a_decisions_lane_in_a_map_is_its_offset_from_the_route() -> None:
    # In `corner` the start-goal line cuts through the inner wall: a lane measured from it
    # would not be the lane the planner chose. The record's lane is the route's offset.
    scenario = load_scenario("corner")
    dataset = scenario_dataset(scenario, small_library_path(scenario.delta_th_m))
    record = run_episode(scenario, make_planner("dt-rh", scenario, dataset), seed=0)
    route = episode_route(scenario)
    assert route is not None and not route.is_straight
    robot_queries = [d for d in record.decisions if d["query"] == "robot"]
    assert len(robot_queries) > 10
    line = record.episode.robot_goal - np.asarray(scenario.config.scenario.robot_start)
    normal = np.array([-line[1], line[0]]) / np.hypot(*line)
    off_the_line = 0
    for decision in robot_queries:
        position = record.episode.robot_position[decision["step"]]
        lane = decision["query_state"]["lane"]
        assert lane == pytest.approx(float(route.lateral_offset_m(position)[0]), abs=1e-12)
        from_line = float((position - scenario.config.scenario.robot_start) @ normal)
        off_the_line += abs(from_line - lane) > 0.5
    assert off_the_line > 0  # past the bend the two measures part
