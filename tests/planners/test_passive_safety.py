"""Speed that respects what the robot cannot see (issue 32, item 4): the closed form, the
visibility memory on real scans, the limit in dt-rh's choice and its explanation."""

from __future__ import annotations

import functools
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import SensorConfig, TreeRecedingParams, sensor_profile
from interpnav.geometry import Map, box_polygon
from interpnav.io import load
from interpnav.planners.passive_safety import (
    PassiveSafety,
    VisibilityMemory,
    speed_limit_mps,
    stopping_reach_m,
)
from interpnav.planners.receding import TreeRecedingPlanner
from interpnav.planners.rollout import CandidateSet
from interpnav.sim.sensor import Sensor
from interpnav.types import Observation, RobotState, SampleBatch, Scan, TrackedHuman

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
from _closed_loop import small_library_path

HUMAN_RADIUS_M = 0.35
ROBOT_RADIUS_M = 0.3
DECEL_MPS2 = 1.0
PERIOD_S = 0.1

#: The ``corner`` scenario's walls: an L-shaped corridor 3.8 m wide, closed at both ends, whose
#: inner corner (8.1, 1.9) hides the second leg from the first.
CORNER = Map(
    [
        [[-3.0, -2.1], [12.1, -2.1], [12.1, -1.9], [-3.0, -1.9]],
        [[11.9, -1.9], [12.1, -1.9], [12.1, 15.0], [11.9, 15.0]],
        [[-3.0, 1.9], [8.1, 1.9], [8.1, 15.0], [7.9, 15.0], [7.9, 2.1], [-3.0, 2.1]],
        [[-3.2, -2.1], [-3.0, -2.1], [-3.0, 2.1], [-3.2, 2.1]],
        [[7.9, 15.0], [12.1, 15.0], [12.1, 15.2], [7.9, 15.2]],
    ]
)
INNER_WALL = 2


def _safety(
    world_map: Map | None = None, memory_s: float = 2.5, cone_deg: float = 90.0
) -> PassiveSafety:
    return PassiveSafety(
        cone_deg=cone_deg,
        robot_radius_m=ROBOT_RADIUS_M,
        human_radius_m=HUMAN_RADIUS_M,
        decel_mps2=DECEL_MPS2,
        period_s=PERIOD_S,
        memory_s=memory_s,
        world_map=world_map,
    )


def _scan(
    sensor: SensorConfig,
    origin: tuple[float, float],
    *,
    heading: float = 0.0,
    people: tuple[tuple[float, float], ...] = (),
    world_map: Map | None = None,
    time_s: float = 0.0,
) -> Scan:
    """The scan the simulated sensor takes (the sensor's own code)."""
    positions = np.array(people, dtype=np.float64).reshape(-1, 2)
    device = Sensor(
        sensor,
        n_humans=len(positions),
        dt_s=0.1,
        human_radius_m=HUMAN_RADIUS_M,
        obstacles=world_map,
    )
    return device.scan(
        time_s, np.array(origin), heading, positions, np.ones(len(positions), dtype=np.bool_)
    )


def _observation(
    position: tuple[float, float],
    scan: Scan | None,
    *,
    people: tuple[tuple[float, float], ...] = (),
    speed: float = 0.6,
    heading: float = 0.0,
    time_s: float = 0.0,
    goal: tuple[float, float] = (14.0, 0.0),
) -> Observation:
    humans = tuple(
        TrackedHuman(human_id=10 + i, position=np.array(p), velocity=np.zeros(2))
        for i, p in enumerate(people)
    )
    velocity = speed * np.array([math.cos(heading), math.sin(heading)])
    return Observation(
        time=time_s,
        robot=RobotState(position=np.array(position), heading=heading, velocity=velocity),
        humans=humans,
        start=np.array(position),
        goal=np.array(goal),
        scan=scan,
    )


# ---------------------------------------------------------------------- the closed form


def test_the_limit_is_the_closed_form_inverse_of_the_stopping_reach() -> None:
    speeds = np.linspace(0.0, 2.0, 21)
    reach = stopping_reach_m(speeds, decel_mps2=DECEL_MPS2, period_s=PERIOD_S)
    # tau v + v^2 / 2a + v_h (tau + v / a), by hand at 0.6 m/s: 0.06 + 0.18 + 1.5 * 0.7.
    assert reach[6] == pytest.approx(0.06 + 0.18 + 1.05)
    limit = speed_limit_mps(reach, decel_mps2=DECEL_MPS2, period_s=PERIOD_S)
    np.testing.assert_allclose(limit, speeds, atol=1e-12)
    # Stricter with a slower brake or a longer period, and no safe speed below v_h tau.
    slow = speed_limit_mps(1.29, decel_mps2=0.5, period_s=PERIOD_S)
    late = speed_limit_mps(1.29, decel_mps2=DECEL_MPS2, period_s=0.3)
    assert float(slow) < 0.6 and float(late) < 0.6
    assert float(speed_limit_mps(0.1, decel_mps2=DECEL_MPS2, period_s=PERIOD_S)) < 0.0
    assert float(speed_limit_mps(math.inf, decel_mps2=DECEL_MPS2, period_s=PERIOD_S)) == math.inf
    # Towards a place beside the motion the robot's own travel counts by the cosine: beside
    # it, only the person's walk while the robot stops, v_h (tau + v / a) <= d.
    for cos_angle in (0.0, 0.5, 1.0):
        reach = stopping_reach_m(
            speeds, decel_mps2=DECEL_MPS2, period_s=PERIOD_S, cos_angle=cos_angle
        )
        back = speed_limit_mps(reach, decel_mps2=DECEL_MPS2, period_s=PERIOD_S, cos_angle=cos_angle)
        np.testing.assert_allclose(back, speeds, atol=1e-12)
    beside = speed_limit_mps(1.29, decel_mps2=DECEL_MPS2, period_s=PERIOD_S, cos_angle=0.0)
    assert float(beside) == pytest.approx(DECEL_MPS2 * (1.29 / 1.5 - PERIOD_S))


# ---------------------------------------------------------------------- what is unseen


def test_a_wall_corner_lowers_the_limit_as_the_robot_nears_it() -> None:
    # Along the first leg, 0.9 m from the inner wall: the second leg, round the corner, is
    # hidden behind it, ever nearer (farther on, the robot would begin to see round it).
    lidar = sensor_profile("lidar")
    limits, occluders = [], []
    for x in (4.0, 5.5, 6.5, 7.3):
        safety = _safety(CORNER)
        scan = _scan(lidar, (x, 1.0), world_map=CORNER)
        observation = _observation((x, 1.0), scan)
        safety.observe(observation)
        found = safety.limits(0.0, np.array([x, 1.0]), np.array([0.0]))
        limits.append(float(found.limit_mps[0]))
        if limits[-1] < 1.2:  # the robot's top speed: the limit binds
            # The hidden place is round the corner, beyond the inner wall's end at x = 8.1.
            assert found.point[0][0] > 8.1 and found.point[0][1] > 1.9
            occluders.append(safety.occluder(found.point[0], observation))
    assert all(a > b for a, b in itertools.pairwise(limits)), limits
    assert limits[-1] < 0.7 < 1.2 < limits[0]
    assert len(occluders) == 3
    assert all(o.kind == "obstacle" and o.ident == INNER_WALL for o in occluders)


def test_space_beyond_a_wall_the_robot_cannot_reach_does_not_count() -> None:
    # Beside the first leg, 0.5 m from the bottom wall: behind it lies the outside of the
    # corridor, hidden but cut off from the robot by the wall.
    lidar = sensor_profile("lidar")
    safety = _safety(CORNER)
    safety.observe(_observation((2.0, -1.3), _scan(lidar, (2.0, -1.3), world_map=CORNER)))
    down = safety.limits(0.0, np.array([2.0, -1.3]), np.array([-math.pi / 2]))
    assert float(down.limit_mps[0]) > 1.2  # the robot's top speed: no limit
    # Straight through the wall, the outside is 0.9 m from the robot's centre.
    assert float(down.distance_m[0]) > 3.0


def test_space_behind_a_wall_counts_by_the_way_round_it() -> None:
    # A thin wall 0.7 m to the robot's left, 4 m longer than the robot is from its end: what
    # lies behind it is 1.25 m away in a straight line and over 4 m on foot.
    wall = Map([box_polygon(-2.0, 1.5, 5.0, 1.7)])
    lidar = sensor_profile("lidar")
    safety = _safety(wall)
    position = (1.0, 0.8)
    safety.observe(_observation(position, _scan(lidar, position, world_map=wall)))
    left = safety.limits(0.0, np.array(position), np.array([math.pi / 2]))
    assert float(left.distance_m[0]) > 2.5  # straight through the wall: 0.6 m
    # Near the wall's end the way round is short, and the limit binds.
    end = (4.2, 0.8)
    near = _safety(wall)
    near.observe(_observation(end, _scan(lidar, end, world_map=wall)))
    assert float(near.limits(0.0, np.array(end), np.array([math.pi / 2])).distance_m[0]) < 2.0


def test_a_person_hides_the_space_behind_them_and_whoever_stands_there() -> None:
    lidar = sensor_profile("lidar")
    front, behind = (2.0, 0.0), (3.2, 0.0)
    # The sensor does not detect the person behind ...
    device = Sensor(lidar, n_humans=2, dt_s=0.1, human_radius_m=HUMAN_RADIUS_M)
    robot = RobotState(position=np.zeros(2), heading=0.0, velocity=np.zeros(2))
    fraction = device.visible_fraction(
        robot.position, 0.0, np.array([front, behind]), np.array([True, True])
    )
    assert fraction[0] == 1.0 and fraction[1] < lidar.min_visible_fraction
    # ... the scan stops at both bodies, and the memory holds the place behind as hidden.
    scan = _scan(lidar, (0.0, 0.0), people=(front, behind))
    observation = _observation((0.0, 0.0), scan, people=(front,))
    safety = _safety()
    safety.observe(observation)
    places, _ = safety.memory.hidden_places(0.0, np.zeros(2), safety.contact_m)
    assert np.min(np.hypot(*(places - np.array(behind)).T)) < 0.1
    ahead = safety.limits(0.0, np.zeros(2), np.array([0.0, math.pi]))
    assert float(ahead.limit_mps[0]) < 1.0  # the robot's top speed is 1.2 m/s
    assert float(ahead.limit_mps[1]) == math.inf  # the lidar sees everything behind
    assert safety.occluder(ahead.point[0], observation).ident == 10  # the person in front
    # Nobody in front: nothing hidden ahead within the grid.
    alone = _safety()
    alone.observe(_observation((0.0, 0.0), _scan(lidar, (0.0, 0.0))))
    assert float(alone.limits(0.0, np.zeros(2), np.array([0.0])).limit_mps[0]) == math.inf


def test_a_retreat_into_a_cameras_unseen_back_is_limited_like_any_motion() -> None:
    rgbd = sensor_profile("rgbd")
    # Within the camera's own half angle of the motion (the default under rgbd).
    safety = _safety(cone_deg=29.0)
    safety.observe(_observation((0.0, 0.0), _scan(rgbd, (0.0, 0.0))))
    found = safety.limits(0.0, np.zeros(2), np.array([0.0, math.pi]))
    assert float(found.limit_mps[0]) > 1.2  # the view ahead reaches 3.5 m
    assert float(found.limit_mps[1]) < 0.0  # nothing behind was ever seen: brake
    # Answering for the whole half plane, the never-seen flanks hold the robot at rest.
    strict = _safety(cone_deg=90.0)
    strict.observe(_observation((0.0, 0.0), _scan(rgbd, (0.0, 0.0))))
    assert float(strict.limits(0.0, np.zeros(2), np.array([0.0])).limit_mps[0]) < 0.1


def test_the_blind_zone_counts_as_seen_until_walkers_could_have_filled_it() -> None:
    rgbd = sensor_profile("rgbd")
    memory = VisibilityMemory(human_radius_m=HUMAN_RADIUS_M, memory_s=2.5)
    memory.update(_scan(rgbd, (0.0, 0.0)), np.zeros((0, 2)))
    # 1.2 m ahead, well inside the view at 0 s; later the robot stands 0.6 m from it, inside
    # the camera's 0.8 m minimum range, and takes no scan that could see it.
    point = np.array([1.2, 0.0])

    def hidden(time_s: float) -> bool:
        places, _ = memory.hidden_places(time_s, np.array([0.6, 0.0]), 0.65)
        return bool(np.any(np.hypot(*(places - point).T) < 0.075))

    assert not hidden(0.0) and not hidden(0.3)
    assert hidden(1.0)  # 1.5 m of growth from the view's edges has reached it


def test_seen_free_space_is_forgotten_after_the_memory() -> None:
    lidar = sensor_profile("lidar")
    memory = VisibilityMemory(human_radius_m=HUMAN_RADIUS_M, memory_s=1.0)
    memory.update(_scan(lidar, (0.0, 0.0)), np.zeros((0, 2)))
    near = np.array([1.0, 0.0])
    for time_s, expected in ((0.9, False), (1.1, True)):
        places, _ = memory.hidden_places(time_s, np.zeros(2), 0.65)
        assert bool(np.any(np.hypot(*(places - near).T) < 0.075)) is expected


# ---------------------------------------------------------------------- in dt-rh's choice


@functools.cache
def _samples() -> tuple[SampleBatch, object]:
    dataset = load(small_library_path())
    return dataset.samples, dataset.metadata.grid


def _dt_rh(
    sensor: SensorConfig, world_map: Map | None = None, **options: object
) -> TreeRecedingPlanner:
    samples, grid = _samples()
    return TreeRecedingPlanner(
        samples,
        grid,  # type: ignore[arg-type]
        candidates=CandidateSet.fine(),
        delta_th_m=1.5,
        params=TreeRecedingParams(**options),  # type: ignore[arg-type]
        sensor=sensor,
        world_map=world_map,
    )


def test_dt_rh_holds_its_speed_before_a_corner_and_says_what_hides_the_space() -> None:
    lidar = sensor_profile("lidar")
    planner = _dt_rh(lidar, CORNER)
    start = (7.3, 1.3)
    observation = _observation(start, _scan(lidar, start, world_map=CORNER), goal=(9.5, 1.3))
    planner.reset(observation, np.random.default_rng(0))
    output = planner.act(observation)
    decision = output.decision
    assert decision is not None and decision.passive_safety is not None
    record = decision.passive_safety
    assert record["occluder"] == {"kind": "obstacle", "id": INNER_WALL, "text": "obstacle 2"}
    assert record["dropped"] > 0
    assert decision.command is not None
    assert abs(decision.command[0]) <= record["limit_mps"] + 1e-9
    assert f"speed held at {record['limit_mps']:.2f} m/s: obstacle 2 hides space" in decision.reason
    assert decision.to_dict()["passive_safety"] == record
    # Off, the same observation drives faster than the limit allows.
    off = _dt_rh(lidar, CORNER, passive_safety=False)
    off.reset(observation, np.random.default_rng(0))
    unlimited = off.act(observation).decision
    assert unlimited is not None and unlimited.command is not None
    assert unlimited.command[0] > record["limit_mps"]
    assert unlimited.passive_safety is None and "passive_safety" not in unlimited.to_dict()


def test_passive_safety_is_on_by_sensor_and_never_under_the_ideal_one() -> None:
    ideal, lidar, rgbd = SensorConfig(), sensor_profile("lidar"), sensor_profile("rgbd")
    assert _dt_rh(ideal).passive is None
    assert _dt_rh(ideal, passive_safety=True).passive is None  # nothing hidden
    assert _dt_rh(lidar).passive is not None and _dt_rh(rgbd).passive is not None
    assert _dt_rh(lidar, passive_safety=False).passive is None
    # The cone by sensor: the half plane under the lidar, the camera's view less 5 deg.
    assert _dt_rh(lidar).passive.cone_deg == 90.0  # type: ignore[union-attr]
    assert _dt_rh(rgbd).passive.cone_deg == 24.0  # type: ignore[union-attr]
    assert _dt_rh(rgbd, passive_cone_deg=40.0).passive.cone_deg == 40.0  # type: ignore[union-attr]


def test_the_toml_key_and_the_ablation_rows() -> None:
    from interpnav.planners.registry import planner_entry

    on = planner_entry("dt-rh/passive-safety").factory
    off = planner_entry("dt-rh/no-passive-safety").factory
    assert on.parameters.passive_safety is True  # type: ignore[attr-defined]
    assert off.parameters.passive_safety is False  # type: ignore[attr-defined]
    from interpnav.config import ConfigError

    with pytest.raises(ConfigError, match="passive_cone_deg"):
        TreeRecedingParams(passive_cone_deg=0.0)


@pytest.mark.slow
def test_closed_loop_ideal_unchanged_and_lidar_repeatable(tiny_scenario: str) -> None:
    from interpnav.runner.episode import make_planner, run_episode, scenario_dataset
    from interpnav.scenarios.scenario import load_scenario

    scenario = load_scenario(tiny_scenario)
    data = scenario_dataset(scenario)

    def run(name: str, sensor: str) -> tuple[np.ndarray, list[dict[str, object]]]:
        chosen = scenario.with_sensor(sensor)
        planner = make_planner(name, chosen, data, seed=3, learning=False)
        record = run_episode(chosen, planner, seed=3)
        decisions = [
            {k: v for k, v in d["decision"].items() if k != "timings_ms"} for d in record.decisions
        ]
        return record.episode.robot_position, decisions

    by_default, with_default = run("dt-rh", "ideal")
    without, with_off = run("dt-rh/no-passive-safety", "ideal")
    np.testing.assert_array_equal(by_default, without)
    assert with_default == with_off
    first, first_decisions = run("dt-rh", "lidar")
    again, again_decisions = run("dt-rh", "lidar")
    np.testing.assert_array_equal(first, again)
    assert first_decisions == again_decisions
    assert any("passive_safety" in d for d in first_decisions)


def test_without_people_hiding_a_ray_on_a_tracked_body_runs_on_to_the_wall() -> None:
    """The probe of ``passive_people_hide = false``: a tracked person 2 m ahead in a corridor."""
    lidar = sensor_profile("lidar")
    corridor = Map([box_polygon(-3.0, -2.1, 20.0, -1.9), box_polygon(-3.0, 1.9, 20.0, 2.1)])
    scan = _scan(lidar, (0.0, 0.0), people=((2.0, 0.0),), world_map=corridor)
    safety = PassiveSafety(
        robot_radius_m=ROBOT_RADIUS_M,
        human_radius_m=HUMAN_RADIUS_M,
        decel_mps2=DECEL_MPS2,
        period_s=PERIOD_S,
        memory_s=2.5,
        world_map=corridor,
        people_hide=False,
    )
    carried = safety.through_people(scan, np.array([[2.0, 0.0]]))
    ahead = int(np.argmin(np.abs(scan.angles_rad)))
    # The sensor's ray straight ahead ends on the body's front (2 - 0.35 m); carried on, it
    # runs down the corridor to the range (10 m); a ray to the side ends at the wall as before.
    assert scan.ranges_m[ahead] == pytest.approx(2.0 - HUMAN_RADIUS_M, abs=1e-3)  # half a ray off
    assert carried.ranges_m[ahead] == pytest.approx(lidar.max_range_m)
    side = int(np.argmin(np.abs(scan.angles_rad - math.pi / 2)))
    assert carried.ranges_m[side] == scan.ranges_m[side]
    # Every ray that did not end on the body is untouched, and a scan with nobody on its
    # rays comes back as it was.
    changed = carried.ranges_m != scan.ranges_m
    assert changed.any() and np.all(carried.ranges_m[changed] > scan.ranges_m[changed])
    assert safety.through_people(scan, np.array([[2.0, 5.0]])) is scan
    # The limit straight ahead is higher without the person's shadow.
    hiding = _safety(corridor)
    position, direction = np.zeros(2), np.array([0.0])
    hiding.observe(_observation((0.0, 0.0), scan, people=((2.0, 0.0),)))
    safety.observe(_observation((0.0, 0.0), scan, people=((2.0, 0.0),)))
    shadowed = hiding.limits(0.0, position, direction).limit_mps[0]
    assert safety.limits(0.0, position, direction).limit_mps[0] > shadowed
