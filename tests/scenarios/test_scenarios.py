"""Scenario files: built-in names, the user's own files, bad keys, seeded scenes."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import ConfigError
from interpnav.scenarios import ScenarioError, known_scenarios, load_scenario
from interpnav.scenarios.repeat import repeat_mapping
from interpnav.scenarios.scenario import _from_mapping
from interpnav.types import SampleBatch

BUILT_IN = {
    "baseline",
    "online-learning",
    "crowd",
    "crowd-sparse",
    "crowd-dense",
    "lab-1",
    "lab-2",
}


def test_every_paper_scenario_is_built_in_and_loads() -> None:
    assert BUILT_IN <= set(known_scenarios())
    for name in known_scenarios():
        scenario = load_scenario(name)
        assert scenario.name == name
        scene = scenario.build(0)
        assert scene.world.humans == scene.humans
        assert scene.world.config.delta_th_m == scenario.delta_th_m


def test_the_paper_setups() -> None:
    baseline = load_scenario("baseline")
    assert baseline.config.scenario.robot_start == (0.0, 0.0)
    assert baseline.config.scenario.robot_goal == (6.0, 0.0)
    assert baseline.delta_th_m == 1.5
    assert len(baseline.build(0).humans) == 1
    # The baseline person's path bends: no training encounter does.
    assert baseline.build(0).humans[0].waypoints is not None
    learning = load_scenario("online-learning")
    assert learning.config.scenario.robot_goal == (14.0, 0.0)
    assert learning.config.scenario.learning == "memory"
    assert learning.config.training.exclude
    first, second = learning.build(0).humans
    assert np.array_equal(first.start, second.start - np.array([7.0, 0.0]))
    assert second.start_time_s > first.start_time_s
    for lab, people in (("lab-1", 1), ("lab-2", 2)):
        scenario = load_scenario(lab)
        assert scenario.config.scenario.robot_start == (-2.5, 0.0)
        assert scenario.config.scenario.robot_goal == (2.5, 0.0)
        assert scenario.delta_th_m == 1.0
        assert len(scenario.build(0).humans) == people


@pytest.mark.parametrize(
    ("name", "count"), [("crowd", 10), ("crowd-sparse", 4), ("crowd-dense", 20)]
)
def test_crowds_are_drawn_by_the_seed_and_cross_the_robots_way(name: str, count: int) -> None:
    scenario = load_scenario(name)
    s = scenario.config.scenario
    assert math.dist(s.robot_start, s.robot_goal) >= 14.0
    nominal_travel_s = (
        math.dist(s.robot_start, s.robot_goal) / scenario.config.planner.nominal_speed_mps
    )
    assert scenario.world_config.time_limit_s == pytest.approx(2.0 * nominal_travel_s)
    crowd = scenario.build(3).humans
    assert len(crowd) == count
    low, high = scenario.config.crowd.speed_mps
    for person in crowd:
        assert low <= person.preferred_speed_mps <= high
        # The straight segment from start to goal passes the robot's line (y = 0) between
        # the robot's start and goal, within the lateral spread.
        y0, y1 = person.start[1], person.goal[1]
        spread = scenario.config.crowd.lateral_spread_m
        assert min(y0, y1) <= spread and max(y0, y1) >= -spread
    again = scenario.build(3).humans
    other = scenario.build(4).humans
    assert all(np.array_equal(a.start, b.start) for a, b in zip(crowd, again, strict=True))
    assert any(not np.array_equal(a.start, b.start) for a, b in zip(crowd, other, strict=True))


def test_crowd_walkers_wait_outside_delta_th_of_the_robot_unless_told_otherwise() -> None:
    scenario = load_scenario("crowd")
    delta_th = scenario.delta_th_m
    assert all(p.entry_clearance_m == delta_th for p in scenario.build(3).humans)
    mapping = tomllib.loads(scenario.to_toml())
    mapping["crowd"]["entry_clearance_m"] = 0.0
    free = _from_mapping(mapping, "<test>", "crowd")
    assert all(p.entry_clearance_m == 0.0 for p in free.build(3).humans)
    mapping["crowd"]["entry_clearance_m"] = -1.0
    with pytest.raises(ConfigError, match=r"crowd\.entry_clearance_m"):
        _from_mapping(mapping, "<test>", "crowd")


def test_seed_streams_are_independent_and_repeatable() -> None:
    scene_a, scene_b = load_scenario("crowd").build(7), load_scenario("crowd").build(7)
    assert (scene_a.world_seed, scene_a.planner_seed) == (scene_b.world_seed, scene_b.planner_seed)
    assert scene_a.world_seed != scene_a.planner_seed
    with pytest.raises(ScenarioError, match="non-negative"):
        load_scenario("crowd").build(-1)


def test_unknown_name_lists_the_known_ones() -> None:
    with pytest.raises(ScenarioError) as error:
        load_scenario("no-such-scene")
    message = str(error.value)
    assert "no-such-scene" in message
    for name in BUILT_IN:
        assert name in message


def test_users_own_file_works_the_same_way(tmp_path: Path) -> None:
    path = tmp_path / "corridor.toml"
    path.write_text(
        """
[scenario]
robot_start = [1.0, 1.0]
robot_goal = [1.0, 9.0]
seed = 5

[world]
delta_th_m = 1.2

[[people]]
start = [4.0, 5.0]
goal = [-3.0, 5.0]
speed_mps = 1.1
"""
    )
    scenario = load_scenario(str(path))
    assert scenario.name == "corridor"
    assert scenario.delta_th_m == 1.2
    assert scenario.config.scenario.seed == 5
    scene = scenario.build(5)
    assert scene.humans[0].preferred_speed_mps == 1.1
    assert np.array_equal(scene.world.robot_goal, [1.0, 9.0])


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[scenario]\nrobot_goall = [6.0, 0.0]\n", "robot_goall"),
        ("[world]\ndelta_th = 1.0\n", "world.delta_th"),
        ("[[people]]\nstart = [0.0, 1.0]\ngoal = [0.0, -1.0]\nspeed = 1.0\n", "people[0].speed"),
        ("[crowd]\ncount = 3\nsize = 2\n", "crowd.size"),
        ("[tables]\nx = 1\n", "tables"),
    ],
)
def test_a_bad_key_names_key_and_file(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    message = str(error.value)
    assert key in message
    assert str(path) in message
    assert "\n" not in message


def test_bad_values_are_errors_naming_the_file(tmp_path: Path) -> None:
    cases = {
        "[scenario]\nlearning = 'always'\n": "learning",
        "[[people]]\nstart = [0.0, 1.0]\n": "start' and 'goal",
        "[crowd]\nspeed_mps = [1.5, 0.5]\n": "crowd.speed_mps",
        "[[training.exclude]]\nattribute = 'phi'\n": "attribute must be one of",
        "[scenario]\nrobot_start = [1.0, 1.0]\nrobot_goal = [1.0, 1.0]\n": "equals robot_goal",
    }
    for text, fragment in cases.items():
        path = tmp_path / "bad.toml"
        path.write_text(text)
        with pytest.raises(ConfigError, match=fragment) as error:
            load_scenario(path)
        assert str(path) in str(error.value)


def test_resolved_toml_reads_back_to_the_same_scenario(tmp_path: Path) -> None:
    for name in known_scenarios():
        scenario = load_scenario(name)
        text = scenario.to_toml()
        tomllib.loads(text)
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        again = load_scenario(path)
        assert again.config == scenario.config


def test_training_exclusion_bands() -> None:
    attributes = np.zeros((6, 8))
    attributes[:, 2] = [-170.0, -100.0, -90.0, -45.0, 0.0, 90.0]
    labels = np.array([True, True, False, True, False, True])
    samples = SampleBatch.from_attributes(attributes, labels)
    scenario = load_scenario("online-learning")
    band = scenario.config.training.exclude[0]
    kept = scenario.config.training.select(samples)
    column = kept.attributes[:, 2]
    removed = (column >= band.low) & (column <= band.high)
    if band.label == "any":
        assert not removed.any()
    else:
        wanted = band.label == "interfering"
        assert not np.any(removed & (kept.interfering == wanted))
    assert len(kept) < len(samples)


def test_exclusion_bands_cut_the_library_not_what_runs_learned() -> None:
    from interpnav.scenarios import ExcludeBand, TrainingConfig

    attributes = np.zeros((4, 8))
    attributes[:, 2] = [-90.0, -90.0, 0.0, 10.0]  # theta
    attributes[:, 0] = [0.0, 0.0, 0.0, 5.0]  # dx
    generated = SampleBatch.from_attributes(attributes[[0, 2, 3]], np.zeros(3, dtype=bool))
    learned = SampleBatch.from_attributes(
        attributes[[1]], np.ones(1, dtype=bool), source="hindsight_violation"
    )
    training = TrainingConfig(
        exclude=(
            ExcludeBand(attribute="theta", low=-135.0, high=-45.0),
            ExcludeBand(attribute="dx", low=4.0, high=6.0),
        )
    )
    kept = training.select(SampleBatch.concatenate([generated, learned]))
    # Both bands cut the generated samples; the learned one in the first band stays.
    assert kept.source.tolist() == ["generated", "hindsight_violation"]
    assert kept.attributes[:, 2].tolist() == [0.0, -90.0]


def test_repeat_k_files_follow_the_family_definition() -> None:
    for full in (False, True):
        name = "repeat-5-full" if full else "repeat-5"
        assert name in known_scenarios()
        built_in = load_scenario(name)
        generated = _from_mapping(repeat_mapping(5, full=full), "<test>", name)
        assert generated.config == built_in.config


def test_repeat_k_people_walk_one_path_one_after_the_other() -> None:
    scenario = load_scenario("repeat-7")  # not a file: made by the family's definition
    people = scenario.config.people
    assert len(people) == 7
    assert scenario.config.scenario.robot_goal == (49.0, 0.0)
    for i, person in enumerate(people):
        assert person.start == (4.0 + 7.0 * i, 4.0) and person.goal == (4.0 + 7.0 * i, -5.0)
        assert person.start_time_s == pytest.approx(11.7 * i)
    (band,) = scenario.config.training.exclude
    assert (band.attribute, band.low, band.high) == ("theta", -135.0, -45.0)
    assert load_scenario("repeat-7-full").config.training.exclude == ()
    # repeat-2 is online-learning's geometry.
    two, paper = load_scenario("repeat-2").config, load_scenario("online-learning").config
    assert two.people == paper.people and two.training == paper.training
    assert two.scenario.robot_goal == paper.scenario.robot_goal
    with pytest.raises(ScenarioError, match="repeat-K"):
        load_scenario("repeat-0")
