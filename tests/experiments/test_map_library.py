"""The training library generated in a map (issue 31, item 6)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import LibraryConfig, replace
from interpnav.library import builtin
from interpnav.library.builtin import map_library_config, map_site
from interpnav.library.in_map import (
    PEOPLE_SEED_LOW,
    MapEncounterPlan,
    MapSite,
    generate_map_library,
    lane_is_clear,
    plan_map_encounters,
    simulate_map_encounter,
)
from interpnav.monitor.attributes import attributes_batch
from interpnav.planners.receding import CvMpcPlanner
from interpnav.planners.rollout import CandidateSet
from interpnav.scenarios import load_scenario
from interpnav.scenarios.scenario import Scenario
from interpnav.sim import HumanSpec
from interpnav.types import Observation

MAPS = ("corridor", "doorway", "corner", "hall")


def _small(scenario: Scenario, runs: int = 1, duration_s: float = 12.0) -> LibraryConfig:
    config = map_library_config([scenario])
    return replace(
        config,
        dataset=replace(config.dataset, runs_per_command=runs, encounter_duration_s=duration_s),
    )


def _plans(
    scenario: Scenario, runs: int = 1, duration_s: float = 12.0
) -> tuple[LibraryConfig, list[MapEncounterPlan]]:
    config = _small(scenario, runs, duration_s)
    plans = plan_map_encounters(
        config.dataset,
        [map_site(scenario)],
        lambda _index, people_seed: scenario.people(people_seed),
        np.random.default_rng(0),
        robot_radius_m=config.robot.radius_m,
    )
    return config, plans


def test_the_site_route_is_the_one_the_planners_are_given() -> None:
    from interpnav.runner import planner_context

    for name in MAPS:
        scenario = load_scenario(name)
        route = planner_context(scenario).route
        assert route is not None
        np.testing.assert_array_equal(map_site(scenario).route.waypoints, route.waypoints)


def test_a_lane_into_the_corridor_wall_is_not_generated() -> None:
    # corridor: walls' faces at y = +-1.9; the robot (0.3 m) fits lanes -1, 0, 1, not +-2.
    site = map_site(load_scenario("corridor"))
    assert [lane_is_clear(site, 0.6, lane, 20.0, 0.3) for lane in (-2, -1, 0, 1, 2)] == [
        False,
        True,
        True,
        True,
        False,
    ]
    _config, plans = _plans(load_scenario("corridor"))
    assert {p.lane_m for p in plans} == {-1.0, 0.0, 1.0}
    assert {p.robot_speed_mps for p in plans} == {0.2, 0.4, 0.6, 0.8, 1.0}
    # People seeds are far from any benchmark's seeds.
    assert min(p.people_seed for p in plans) >= PEOPLE_SEED_LOW


@pytest.mark.parametrize("name", MAPS)
def test_no_person_is_put_inside_an_obstacle(name: str) -> None:
    scenario = load_scenario(name)
    config, plans = _plans(scenario)
    obstacles = scenario.map
    radius_m = config.humans.radius_m
    walked = 0
    for plan in plans[::3]:
        for human in plan.humans:
            assert float(obstacles.signed_distance_m(human.start)[0]) >= radius_m
            assert float(obstacles.signed_distance_m(human.goal)[0]) >= radius_m
        encounter = simulate_map_encounter(
            plan, config.dataset, config.world, config.humans, generator_seed=0
        )
        positions = encounter.episode.human_position.reshape(-1, 2)
        positions = positions[np.isfinite(positions[:, 0])]
        walked += len(positions)
        # The tolerance for a disc against a wall: 0.05 m.
        assert float(obstacles.disc_overlap_m(positions, radius_m).max()) <= 0.05
        # The robot drives its lane clear of the walls.
        robot = encounter.episode.robot_position
        assert float(obstacles.signed_distance_m(robot).min()) >= config.robot.radius_m
    assert walked > 300  # the people did walk in the map


@pytest.mark.parametrize("name", ["corner", "corridor"])
def test_attributes_are_those_the_planner_computes_on_the_route(name: str) -> None:
    # corner: a bent route (lane = offset from the segment beside the robot); corridor: a
    # straight one (the start-goal frame).
    scenario = load_scenario(name)
    # 20 s: the fast encounters of corner get round the bend.
    config, plans = _plans(scenario, duration_s=20.0)
    site = map_site(scenario)
    planner = CvMpcPlanner(candidates=CandidateSet.fine(), route=site.route)
    start, goal = site.route.waypoints[0], site.route.waypoints[-1]
    checked = 0
    bent_lanes: set[float] = set()
    for plan in [p for p in plans if p.robot_speed_mps >= 0.8][::2]:
        encounter = simulate_map_encounter(
            plan,
            config.dataset,
            config.world,
            config.humans,
            generator_seed=0,
            keep_observations=True,
        )
        rows = encounter.samples.attributes
        at = 0
        for seen in encounter.observations:
            # What the planner of the scenario's robot would be given at this moment.
            observation = Observation(
                time=seen.time, robot=seen.robot, humans=seen.humans, start=start, goal=goal
            )
            planner.reset(observation, np.random.default_rng(0))
            robot = seen.robot
            n = len(seen.humans)
            expected = attributes_batch(
                np.repeat(robot.position[None, :], n, axis=0),
                np.repeat(robot.velocity[None, :], n, axis=0),
                np.full(n, robot.motion_heading),
                np.array([h.position for h in seen.humans]),
                np.array([h.velocity for h in seen.humans]),
                config.dataset.lanes_m,
                planner.lane_frame_now(observation),
            )
            np.testing.assert_array_equal(rows[at : at + n], expected)
            at += n
            checked += n
            if not site.route.is_straight:
                arc = float(site.route.project(robot.position)[0][0])
                if arc > float(site.route.cumulative_m[-2]) + 1.0:
                    bent_lanes.update(rows[at - n : at, 7].tolist())
        assert at == len(rows)
    assert checked > 100
    if name == "corner":
        # Beyond the bend the lane is the offset from the second leg, so it still reads the
        # encounter's lane, where the start-goal line would read metres off.
        assert bent_lanes and bent_lanes <= {-1.0, 0.0, 1.0}


def test_same_seed_same_library_whatever_the_jobs() -> None:
    scenarios = [load_scenario("doorway"), load_scenario("corner")]
    config = map_library_config(scenarios)
    config = replace(
        config, dataset=replace(config.dataset, runs_per_command=1, encounter_duration_s=6.0)
    )
    sites = [map_site(s) for s in scenarios]

    def people(index: int, seed: int) -> tuple[HumanSpec, ...]:
        return scenarios[index].people(seed)

    one = generate_map_library(config, sites, people, seed=5, jobs=1, progress=False)
    again = generate_map_library(config, sites, people, seed=5, jobs=2, progress=False)
    other = generate_map_library(config, sites, people, seed=6, jobs=1, progress=False)
    assert len(one) > 0
    for column in ("attributes", "interfering", "run_id", "human_id", "time"):
        np.testing.assert_array_equal(getattr(one, column), getattr(again, column))
    assert len(other) != len(one) or not np.array_equal(other.attributes, one.attributes)


def test_an_open_space_site_is_refused_and_every_lane_is_clear_there() -> None:
    from interpnav.geometry import Map, Route
    from interpnav.types import InterpnavError

    with pytest.raises(InterpnavError, match="obstacles"):
        map_site(load_scenario("crowd"))
    site = MapSite("open", Map(), Route(np.array([[0.0, 0.0], [20.0, 0.0]])))
    assert all(lane_is_clear(site, 1.0, lane, 20.0, 0.3) for lane in (-2, -1, 0, 1, 2))


def test_the_map_library_is_cached_and_keyed_by_its_map(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("INTERPNAV_CACHE", str(tmp_path))
    small = builtin.map_library_config

    def tiny(scenarios: Sequence[Scenario]) -> LibraryConfig:
        config = small(scenarios)
        return replace(
            config, dataset=replace(config.dataset, runs_per_command=1, encounter_duration_s=4.0)
        )

    monkeypatch.setattr(builtin, "map_library_config", tiny)
    corridor = [load_scenario("corridor")]
    built: list[str] = []
    first = builtin.map_library(corridor, on_rebuild=built.append)
    second = builtin.map_library(corridor, on_rebuild=built.append)
    assert len(built) == 1  # built once, then read back from the cache
    assert first.path == second.path and str(first.path).startswith(str(tmp_path))
    np.testing.assert_array_equal(first.samples.attributes, second.samples.attributes)
    assert first.metadata.generator_config["sites"][0]["name"] == "corridor"
    assert builtin.map_library_path([load_scenario("doorway")]) != first.path
