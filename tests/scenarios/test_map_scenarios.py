"""The indoor scenarios (corridor, doorway, corner, hall) and the ``[[map_crowd]]`` generator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from interpnav.cli import main
from interpnav.config import ConfigError
from interpnav.geometry import plan_route
from interpnav.metrics import episode_metrics, max_obstacle_overlap
from interpnav.scenarios import Scenario, ScenarioError, load_scenario
from interpnav.types import Command, EpisodeRecord

MAP_SCENARIOS = ("corridor", "doorway", "corner", "hall")
#: issue 31: no person's disc overlaps an obstacle by more than this, m.
MAX_OVERLAP_M = 0.05


def _drive_to_goal(scenario: Scenario, seed: int) -> EpisodeRecord:
    """A seeded episode under a plain goal-seeking unicycle (it may bump into walls)."""
    scene = scenario.build(seed)
    world = scene.world
    world.reset(seed=scene.world_seed)
    goal = world.robot_goal
    while not (world.terminated or world.truncated):
        robot = world.robot
        to_goal = goal - robot.position
        error = math.atan2(to_goal[1], to_goal[0]) - robot.heading
        error = (error + math.pi) % (2 * math.pi) - math.pi
        world.step(Command(speed=0.6, turn_rate=2.0 * error))
    return world.episode()


@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_each_indoor_scenario_is_a_reachable_seeded_family_at_the_lab_threshold(
    name: str,
) -> None:
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.delta_th_m == 1.0
    obstacles = scenario.map
    assert not obstacles.is_empty
    s = scenario.config.scenario
    route = plan_route(
        obstacles, s.robot_start, s.robot_goal, radius_m=scenario.config.robot.radius_m
    )
    assert route.length_m >= math.dist(s.robot_start, s.robot_goal)
    first, second = scenario.build(0), scenario.build(1)
    # The scene's world is built on the scenario's map.
    world_map = first.world.obstacles
    assert len(world_map) == len(obstacles)
    assert all(
        np.array_equal(a, b) for a, b in zip(world_map.polygons, obstacles.polygons, strict=True)
    )
    starts = [tuple(h.start) for h in first.humans]
    assert starts != [tuple(h.start) for h in second.humans]
    radius_m = scenario.config.humans.radius_m
    for human in first.humans:
        # Everyone is drawn in free space and routed clear of the walls.
        path = np.vstack(
            [human.start, *([] if human.waypoints is None else human.waypoints), human.goal]
        )
        assert obstacles.segment_distance_m(path[:-1], path[1:]).min() >= radius_m


def test_the_scenarios_have_the_shapes_issue_31_asks_for() -> None:
    corridor = load_scenario("corridor")
    faces = [p[:, 1] for p in corridor.map.polygons]
    width_m = min(f.min() for f in faces if f.min() > 0) - max(
        f.max() for f in faces if f.max() < 0
    )
    assert 3.5 <= width_m <= 4.0
    # Both corridors are closed at their ends: from inside, no straight way leads out along
    # them (a robot backing away once left the corridor round an open end).
    for closed in (corridor, load_scenario("doorway")):
        bounds = closed.map.bounds
        assert bounds is not None
        for end_x in (bounds[0] - 1.0, bounds[2] + 1.0):
            lines = np.array([[end_x, y] for y in np.linspace(-1.8, 1.8, 7)])
            starts = np.tile([5.0, 0.0], (len(lines), 1))
            assert np.all(closed.map.segment_distance_m(starts, lines) == 0.0)
    # People both ways: slower than the robot's 0.6 m/s going its way, faster ones, and others
    # coming toward it.
    people = corridor.build(0).humans
    along = [math.copysign(1.0, h.goal[0] - h.start[0]) for h in people]
    speeds = [h.preferred_speed_mps for h in people]
    nominal = corridor.config.planner.nominal_speed_mps
    assert any(a > 0 and v < nominal for a, v in zip(along, speeds, strict=True))
    assert any(a > 0 and v > nominal for a, v in zip(along, speeds, strict=True))
    assert any(a < 0 for a in along)

    # Doorway: people appear behind the side walls and cross the robot's line through doors.
    doorway = load_scenario("doorway")
    crossers = [h for h in doorway.build(0).humans if h.start[1] * h.goal[1] < 0]
    assert crossers and all(abs(h.start[1]) > 2.1 for h in crossers)
    assert len(doorway.map) == 8  # two walls of three pieces (two doors each side), two ends

    # Corner: the straight line runs through the inner wall, the route goes round the corner.
    corner = load_scenario("corner")
    s = corner.config.scenario
    assert corner.map.segment_distance_m(s.robot_start, s.robot_goal)[0] == 0.0
    route = plan_route(corner.map, s.robot_start, s.robot_goal, radius_m=0.3)
    assert len(route.waypoints) > 2

    # Hall: 15 m x 10 m of free floor inside its walls, pillars, ten people.
    hall = load_scenario("hall")
    walls = hall.map.polygons[:4]
    inner_x = (min(w[:, 0].max() for w in walls[2:]), max(w[:, 0].min() for w in walls[2:]))
    inner_y = (min(w[:, 1].max() for w in walls[:2]), max(w[:, 1].min() for w in walls[:2]))
    assert (inner_x[1] - inner_x[0], inner_y[1] - inner_y[0]) == (15.0, 10.0)
    assert len(hall.map) > 4
    assert len(hall.build(3).humans) == 10
    assert hall.map.segment_distance_m((1.0, 5.0), (14.0, 5.0))[0] > 0.3  # pillars off the line


@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_same_seed_same_world_bit_for_bit(name: str) -> None:
    scenario = load_scenario(name)
    a, b = _drive_to_goal(scenario, 4), _drive_to_goal(scenario, 4)
    for field in ("robot_position", "robot_velocity", "human_position", "intended_position"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.events == b.events


def _overlaps(name: str, seeds: range) -> tuple[float, int]:
    scenario = load_scenario(name)
    radius_m = scenario.config.humans.radius_m
    worst, walls = 0.0, 0
    for seed in seeds:
        record = _drive_to_goal(scenario, seed)
        metrics = episode_metrics(
            record,
            robot_radius_m=scenario.config.robot.radius_m,
            human_radius_m=radius_m,
            obstacles=scenario.map,
        )
        shadow = max_obstacle_overlap(record, scenario.map, human_radius_m=radius_m, intended=True)
        worst = max(worst, metrics.max_obstacle_overlap_m, shadow)
        walls += metrics.wall_collisions
        # The robot never passes into a wall either.
        clearance = scenario.map.signed_distance_m(record.robot_position)
        assert clearance.min() >= scenario.config.robot.radius_m - 1e-9
    return worst, walls


@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_no_person_overlaps_an_obstacle_in_seeded_runs(name: str) -> None:
    worst, _ = _overlaps(name, range(3))
    assert worst <= MAX_OVERLAP_M


@pytest.mark.slow
@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_no_person_overlaps_an_obstacle_in_many_seeded_runs(name: str) -> None:
    worst, walls = _overlaps(name, range(3, 33))
    assert worst <= MAX_OVERLAP_M
    if name == "corner":  # the goal-seeking robot drives into the inner wall: counted
        assert walls >= 30


def test_open_space_scenarios_build_worlds_without_obstacles() -> None:
    scene = load_scenario("crowd").build(0)
    assert scene.world.obstacles.is_empty
    assert scene.world.wall_contacts == ()


GROUP = """
[[map_crowd]]
count = 2
start_region = [0.5, 1.0, 5.5, 1.5]
goal_region = [0.5, -1.5, 5.5, -1.0]
speed_mps = [1.0, 1.0]
start_time_s = [2.0, 2.0]
"""

ROOM = """
[scenario]
robot_start = [-3.0, 0.0]
robot_goal = [9.0, 0.0]

[[obstacles]]
polygon = [[2.5, -0.3], [3.5, -0.3], [3.5, 0.3], [2.5, 0.3]]
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_map_crowd_draws_in_its_regions_and_routes_round_the_obstacles(tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, ROOM + GROUP))
    people = scenario.build(0).humans
    assert [h.human_id for h in people] == [0, 1]
    for human in people:
        assert 0.5 <= human.start[0] <= 5.5 and 1.0 <= human.start[1] <= 1.5
        assert 0.5 <= human.goal[0] <= 5.5 and -1.5 <= human.goal[1] <= -1.0
        assert (human.preferred_speed_mps, human.start_time_s) == (1.0, 2.0)
        assert human.entry_clearance_m == scenario.delta_th_m
    # A person whose straight path crosses the box walks round it: waypoints 0.85 m clear.
    crossing = [h for h in people if scenario.map.segment_distance_m(h.start, h.goal)[0] < 0.85]
    for human in crossing:
        assert human.waypoints is not None
        assert scenario.map.distance_m(human.waypoints).min() >= 0.85 - 1e-9
    again = load_scenario(_write(tmp_path, ROOM + GROUP)).build(0).humans
    assert [h.start.tolist() for h in again] == [h.start.tolist() for h in people]
    assert [h.start.tolist() for h in scenario.build(1).humans] != [
        h.start.tolist() for h in people
    ]


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("count = -1", "map_crowd[1].count must be >= 0"),
        ("count = 1\ngoal_region = [0, 0, 1, 1]", "map_crowd[1].start_region is required"),
        (
            "count = 1\nstart_region = [1, 0, 0, 1]\ngoal_region = [0, 0, 1, 1]",
            "map_crowd[1].start_region must be finite (min_x, min_y, max_x, max_y) with min < max",
        ),
        ("speed_mps = [1.0, 0.5]", "map_crowd[1].speed_mps must be a range"),
        ("start_time_s = [-1.0, 0.5]", "map_crowd[1].start_time_s must be a range"),
        ("route_margin_m = -0.1", "map_crowd[1].route_margin_m must be a non-negative number"),
        ("shape = 3", "unknown key 'map_crowd[1].shape'"),
    ],
)
def test_bad_map_crowd_keys_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], table: str, message: str
) -> None:
    path = _write(tmp_path, f"{ROOM}{GROUP}\n[[map_crowd]]\n{table}\n")
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    assert str(error.value).startswith(f"{path}: ") and message in str(error.value)
    out = tmp_path / "run"
    assert main(["run", str(path), "--planner", "straight", "--out", str(out), "--no-figures"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not out.exists()


def test_a_region_without_free_space_is_an_error_naming_the_group(tmp_path: Path) -> None:
    full = GROUP.replace("[0.5, 1.0, 5.5, 1.5]", "[2.8, -0.1, 3.2, 0.1]")
    scenario = load_scenario(_write(tmp_path, ROOM + full))
    with pytest.raises(ScenarioError, match=r"map_crowd\[0\] person 0: start: no free point"):
        scenario.build(0)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            "\n".join(
                f"[[obstacles]]\npolygon = {polygon}"
                for polygon in (
                    [[7, -2], [11, -2], [11, -1.8], [7, -1.8]],
                    [[7, 1.8], [11, 1.8], [11, 2], [7, 2]],
                    [[7, -1.8], [7.2, -1.8], [7.2, 1.8], [7, 1.8]],
                    [[10.8, -1.8], [11, -1.8], [11, 1.8], [10.8, 1.8]],
                )
            ),
            "scenario.robot_goal [9.0, 0.0] cannot be reached from robot_start [-3.0, 0.0]",
        ),
        (
            "[[people]]\nstart = [0.0, 2.0]\ngoal = [3.0, 0.0]",
            "people[0].goal [3.0, 0.0] is inside obstacles[0]",
        ),
        (
            "[[people]]\nstart = [0.0, 2.0]\ngoal = [6.0, 2.0]\n"
            "waypoints = [[1.0, 2.0], [3.0, 0.5]]",
            "people[0].waypoints[1] [3.0, 0.5] is within humans.radius_m = 0.35 m of obstacles[0]",
        ),
    ],
)
def test_unreachable_goals_and_blocked_waypoints_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: str, message: str
) -> None:
    path = _write(tmp_path, f"{ROOM}\n{extra}\n")
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(path)
    out = tmp_path / "run"
    assert main(["run", str(path), "--planner", "straight", "--out", str(out), "--no-figures"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not out.exists()


def test_the_robot_route_is_the_start_goal_line_in_open_space_and_goes_round_the_corner() -> None:
    crowd = load_scenario("crowd")
    s = crowd.config.scenario
    np.testing.assert_array_equal(crowd.robot_route().waypoints, [s.robot_start, s.robot_goal])
    corner = load_scenario("corner")
    route = corner.robot_route(margin_m=0.2)
    assert len(route.waypoints) > 2
    legs = np.stack([route.waypoints[:-1], route.waypoints[1:]])
    clearance = corner.map.segment_distance_m(legs[0], legs[1])
    assert clearance.min() >= corner.config.robot.radius_m + 0.2 - 1e-9
    # Shorter than the two legs' centre lines, longer than the blocked straight line.
    c = corner.config.scenario
    assert math.dist(c.robot_start, c.robot_goal) < route.length_m < 10.0 + 12.0


def _everyone_arrives(name: str, seeds: range) -> None:
    scenario = load_scenario(name)
    for seed in seeds:
        scene = scenario.build(seed)
        world = scene.world
        world.reset(seed=scene.world_seed)
        while not (world.terminated or world.truncated):
            world.advance(Command(speed=0.0))  # the robot parked at its start
        position = world.episode().human_position[..., 0]
        # Nobody is held short of a waypoint by a wall's push, or behind a corner.
        assert np.isfinite(position).any(axis=0).all(), (name, seed)
        assert not np.isfinite(position[-1]).any(), (name, seed)


@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_every_routed_walker_arrives_within_the_time_limit(name: str) -> None:
    _everyone_arrives(name, range(1))


@pytest.mark.slow
@pytest.mark.parametrize("name", MAP_SCENARIOS)
def test_every_routed_walker_arrives_within_the_time_limit_on_many_seeds(name: str) -> None:
    _everyone_arrives(name, range(1, 21))
