"""Scenarios: seeded scenes read from TOML files, built-in by name or the user's own.

A scenario file has these tables (every one optional but ``[scenario]``'s start and goal have
defaults too; unknown keys are errors naming the key and the file):

``[scenario]``
    :class:`ScenarioConfig`: name, description, default seed, the robot's start and goal,
    learning mode, time limit as a multiple of the nominal travel time.
``[world]``, ``[robot]``, ``[humans]``, ``[planner]``, ``[monitor]``
    :class:`~interpnav.config.WorldConfig`, :class:`~interpnav.config.RobotConfig`,
    :class:`~interpnav.config.HumanConfig` (the social forces), :class:`PlannerConfig`,
    :class:`MonitorConfig`.
``[[people]]``
    :class:`PersonConfig`: one table per scripted person (ids 0, 1, ... in file order).
``[crowd]``
    :class:`CrowdConfig`: a generated crowd crossing the robot's way; the seed chooses it.
``[training]``
    :class:`TrainingConfig`: the training grid the scenario expects and parts of the training
    data to leave out.
``[[obstacles]]``
    :class:`ObstacleConfig`: one table per static obstacle (indices 0, 1, ... in file order),
    ``polygon = [[x, y], ...]``, a closed simple polygon (m, world frame; a wall is a thin
    one). The scenario's :attr:`Scenario.map` holds them and the scene's world is built on it
    (people and robot never pass through them).
``[sensor]``
    :class:`~interpnav.config.SensorConfig`: the robot's people sensor, ``profile = "ideal" |
    "lidar" | "rgbd"`` (default ``ideal``) with any of its fields changed, and a
    ``[sensor.tracker]`` table for its tracker's (:func:`~interpnav.config.sensor_from_tables`;
    ``[scenario] tracking_noise_m`` is the ``ideal`` profile's noise).
``[[map_crowd]]``
    :class:`MapCrowdGroup`: one table per group of generated people in a map (``[crowd]``'s
    keys are defined against the start-goal line, which a map's walls may cross): starts and
    goals drawn in free space within rectangles, each person routed round the obstacles
    (:func:`~interpnav.geometry.plan_route`) and walking its waypoints.

The seed of a run is split (``numpy.random.SeedSequence.spawn``) into independent streams:
the crowd's draws, the world's (the sensor's) and the planner's.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from interpnav.config import (
    ConfigError,
    HumanConfig,
    MonitorConfig,
    PlannerConfig,
    PlannerTables,
    RobotConfig,
    SensorConfig,
    WorldConfig,
    from_mapping,
    read_toml,
    replace,
    sensor_from_tables,
    sensor_profile,
    sensor_table,
)
from interpnav.geometry import Map, MapError, Route, RouteError, plan_route
from interpnav.sim import HumanSpec, World
from interpnav.types import (
    ATTRIBUTE_NAMES,
    FloatArray,
    IntendedPaths,
    InterpnavError,
    SampleBatch,
    TrainingGrid,
)

__all__ = [
    "CrowdConfig",
    "ExcludeBand",
    "MapCrowdGroup",
    "ObstacleConfig",
    "PersonConfig",
    "Scenario",
    "ScenarioConfig",
    "ScenarioError",
    "ScenarioFile",
    "Scene",
    "TrainingConfig",
    "known_scenarios",
    "load_scenario",
]

LearningMode = Literal["off", "memory", "disk"]
_PACKAGE = "interpnav.scenarios"


class ScenarioError(InterpnavError):
    """An unknown scenario, or a scenario file that cannot be used; the message says which."""


@dataclass(frozen=True)
class ScenarioConfig:
    """The ``[scenario]`` table.

    Attributes
    ----------
    name : str
        Scenario name (defaults to the file's stem).
    description : str
        One sentence shown by ``interpnav run``.
    seed : int
        Seed used when the run does not give one.
    robot_start, robot_goal : tuple of 2 floats
        The robot's start and goal, world frame, m.
    robot_initial_speed_mps : float
        Speed at time 0 along the start-goal line, m/s.
    learning : {"off", "memory", "disk"}
        Online learning: none, in memory for the run, or appended to the dataset on disk.
    time_limit_factor : float
        When positive, the time limit is this multiple of the nominal travel time
        (start-goal distance / nominal speed) and ``world.time_limit_s`` is ignored.
    tracking_noise_m : float
        Standard deviation of the ``ideal`` sensor's position noise, m (another profile's is
        ``[sensor] noise_sigma_m``).
    """

    name: str = ""
    description: str = ""
    seed: int = 0
    robot_start: tuple[float, float] = (0.0, 0.0)
    robot_goal: tuple[float, float] = (6.0, 0.0)
    robot_initial_speed_mps: float = 0.0
    learning: LearningMode = "off"
    time_limit_factor: float = 0.0
    tracking_noise_m: float = 0.0

    def __post_init__(self) -> None:
        if self.learning not in ("off", "memory", "disk"):
            raise ConfigError(
                f"scenario.learning must be 'off', 'memory' or 'disk', got {self.learning!r}"
            )
        for key in ("robot_start", "robot_goal"):
            if not all(math.isfinite(v) for v in getattr(self, key)):
                raise ConfigError(f"scenario.{key} must be finite, got {getattr(self, key)}")
        if math.dist(self.robot_start, self.robot_goal) == 0.0:
            raise ConfigError(f"scenario.robot_start equals robot_goal {self.robot_start}")
        for key in ("robot_initial_speed_mps", "time_limit_factor", "tracking_noise_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"scenario.{key} must be a non-negative number, got {value}")


@dataclass(frozen=True)
class PersonConfig:
    """One ``[[people]]`` table: a scripted person.

    Attributes
    ----------
    start, goal : tuple of 2 floats
        Where the person appears and where they leave, world frame, m (required).
    speed_mps : float
        Preferred walking speed, m/s.
    start_time_s : float
        When the person appears, s.
    waypoints : list of [x, y]
        Intermediate targets, m.
    waypoint_times_s : list of float
        When to be at each waypoint, s (empty: as soon as possible).
    """

    start: tuple[float, float] | None = None
    goal: tuple[float, float] | None = None
    speed_mps: float = 1.2
    start_time_s: float = 0.0
    waypoints: tuple[tuple[float, float], ...] = ()
    waypoint_times_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.start is None or self.goal is None:
            raise ConfigError("every [[people]] table needs 'start' and 'goal'")


@dataclass(frozen=True)
class CrowdConfig:
    """The ``[crowd]`` table: people with random starts, goals and speeds crossing the robot.

    Each person crosses the robot's start-goal line at a random point of it, walking in a
    random direction at a random speed, timed to reach that point about when the robot,
    driving at its nominal speed, does.

    Attributes
    ----------
    count : int
        Number of people (0: no crowd).
    speed_mps : tuple of 2 floats
        Range of preferred walking speeds, m/s.
    crossing_fraction : tuple of 2 floats
        Range of the crossing point along the start-goal line, as a fraction of its length.
    lateral_spread_m : float
        The crossing point lies within this lateral distance of the line, m.
    approach_distance_m : tuple of 2 floats
        Range of the distance walked before and after the crossing point, m.
    timing_jitter_s : float
        The meeting is off by up to this much either way, s.
    crossing_angle_deg : tuple of 2 floats
        Range of the angle between a person's direction and the robot's line, deg, within
        [0, 180]; either side is equally likely. (0, 180) allows any direction, including
        walking along the line; the default keeps people crossing it.
    entry_clearance_m : float or None
        A person does not appear while the robot's centre is closer than this to where they
        appear, m; they wait, unseen, and appear at the first step it is not. ``None``:
        ``world.delta_th_m`` -- an entrance inside the interference threshold is an
        interference no robot can avoid, and one inside the robot's disc is impossible. 0: the
        walkers appear at their start time wherever the robot is (the behaviour before this
        key existed).
    """

    count: int = 0
    speed_mps: tuple[float, float] = (0.8, 1.5)
    crossing_fraction: tuple[float, float] = (0.15, 0.85)
    lateral_spread_m: float = 1.0
    approach_distance_m: tuple[float, float] = (4.0, 8.0)
    timing_jitter_s: float = 3.0
    crossing_angle_deg: tuple[float, float] = (30.0, 150.0)
    entry_clearance_m: float | None = None

    def __post_init__(self) -> None:
        low, high = self.crossing_angle_deg
        if not 0 <= low <= high <= 180:
            raise ConfigError(
                f"crowd.crossing_angle_deg must be a range 0 <= low <= high <= 180, got {low, high}"
            )
        if self.count < 0:
            raise ConfigError(f"crowd.count must be >= 0, got {self.count}")
        low, high = self.speed_mps
        if not 0 < low <= high:
            raise ConfigError(f"crowd.speed_mps must be a range 0 < low <= high, got {low, high}")
        low, high = self.crossing_fraction
        if not 0 <= low <= high <= 1:
            raise ConfigError(
                f"crowd.crossing_fraction must be a range 0 <= low <= high <= 1, got {low, high}"
            )
        low, high = self.approach_distance_m
        if not 0 < low <= high:
            raise ConfigError(
                f"crowd.approach_distance_m must be a range 0 < low <= high, got {low, high}"
            )
        for key in ("lateral_spread_m", "timing_jitter_s", "entry_clearance_m"):
            value = getattr(self, key)
            if value is None:
                continue
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"crowd.{key} must be a non-negative number, got {value}")


@dataclass(frozen=True)
class ExcludeBand:
    """Training samples whose ``attribute`` lies in ``[low, high]`` are left out.

    Attributes
    ----------
    attribute : str
        One of :data:`~interpnav.types.ATTRIBUTE_NAMES`.
    low, high : float
        The band, in the attribute's unit.
    label : {"any", "interfering", "not_interfering"}
        Leave out the band's samples of this class only (``any``: all of them).
    """

    attribute: str = ""
    low: float = -math.inf
    high: float = math.inf
    label: Literal["any", "interfering", "not_interfering"] = "any"

    def __post_init__(self) -> None:
        if self.attribute not in ATTRIBUTE_NAMES:
            raise ConfigError(
                f"training.exclude: attribute must be one of {list(ATTRIBUTE_NAMES)}, "
                f"got {self.attribute!r}"
            )
        if self.label not in ("any", "interfering", "not_interfering"):
            raise ConfigError(
                "training.exclude: label must be 'any', 'interfering' or 'not_interfering', "
                f"got {self.label!r}"
            )
        if not self.low <= self.high:
            raise ConfigError(
                f"training.exclude: low must not exceed high, got {self.low} > {self.high}"
            )


@dataclass(frozen=True)
class TrainingConfig:
    """The ``[training]`` table: what the scenario expects of its training data.

    Attributes
    ----------
    velocities_mps, lanes_m : tuple of float
        The training grid; a dataset with another grid is an error.
    exclude : list of ExcludeBand
        Parts of the training data removed before the monitor sees them (to show learning).
    """

    velocities_mps: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0)
    lanes_m: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
    exclude: tuple[ExcludeBand, ...] = ()

    def __post_init__(self) -> None:
        try:
            TrainingGrid(velocities=self.velocities_mps, lanes=self.lanes_m)
        except InterpnavError as error:
            raise ConfigError(f"training: {error}") from None

    @property
    def grid(self) -> TrainingGrid:
        """The expected training grid."""
        return TrainingGrid(velocities=self.velocities_mps, lanes=self.lanes_m)

    def select(self, samples: SampleBatch) -> SampleBatch:
        """The samples outside every exclusion band (all of them without bands).

        The bands remove part of the generated library only: what a run learned and appended
        to the dataset (any other source) is kept, so a run on a grown dataset starts from
        what the earlier ones learned in the band.
        """
        if not self.exclude:
            return samples
        excluded = np.zeros(len(samples), dtype=bool)
        for band in self.exclude:
            column = samples.attributes[:, ATTRIBUTE_NAMES.index(band.attribute)]
            inside = (column >= band.low) & (column <= band.high)
            if band.label != "any":
                inside &= samples.interfering == (band.label == "interfering")
            excluded |= inside
        return samples.subset(~(excluded & (samples.source == "generated")))


@dataclass(frozen=True)
class ObstacleConfig:
    """One ``[[obstacles]]`` table: a static obstacle.

    Attributes
    ----------
    polygon : list of [x, y]
        The vertices of a closed simple polygon in order (either orientation; repeating the
        first vertex at the end is allowed), world frame, m. Checked with the other obstacles
        and the bodies' starts when the whole file is read (:class:`ScenarioFile`).
    """

    polygon: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class MapCrowdGroup:
    """One ``[[map_crowd]]`` table: a group of people walking between two areas of a map.

    Each person's start is drawn uniformly in ``start_region`` and their goal in
    ``goal_region``, both in free space: at least ``humans.radius_m + route_margin_m`` from
    every obstacle, and a start at least ``min_spacing_m`` from every start drawn before it
    (people of one scene do not appear inside each other). The person walks the shortest
    route between them around the obstacles inflated by ``humans.radius_m + route_margin_m``
    (its inner vertices are the person's ``waypoints``), at a speed drawn in ``speed_mps``,
    appearing at a time drawn in ``start_time_s``. The draws come from the scene's crowd
    stream, after ``[crowd]``'s.

    Attributes
    ----------
    count : int
        Number of people of the group (0: none).
    start_region, goal_region : tuple of 4 floats
        ``(min_x, min_y, max_x, max_y)`` of the rectangles the starts and goals are drawn in,
        world frame, m (required for a non-empty group).
    speed_mps : tuple of 2 floats
        Range of preferred walking speeds, m/s.
    start_time_s : tuple of 2 floats
        Range of the times at which they appear, s.
    route_margin_m : float
        Clearance kept from the obstacles beyond the body radius, m. The default keeps a
        route's corners where the wall force (Helbing and Molnar's, 0.6 m/s^2 at 0.85 m from
        a wall) is weaker than a slow walker's pull to the corner, so nobody is held short
        of a waypoint; a door narrower than twice the inflation needs a smaller one.
    min_spacing_m : float
        Least distance between two people's starts, m.
    entry_clearance_m : float or None
        As ``[crowd]``'s: a person does not appear while the robot is closer than this to
        their start, m; ``None``: ``world.delta_th_m``.
    """

    count: int = 0
    start_region: tuple[float, float, float, float] | None = None
    goal_region: tuple[float, float, float, float] | None = None
    speed_mps: tuple[float, float] = (0.8, 1.5)
    start_time_s: tuple[float, float] = (0.0, 0.0)
    route_margin_m: float = 0.5
    min_spacing_m: float = 1.0
    entry_clearance_m: float | None = None

    def check(self, index: int) -> None:
        """Raise a :class:`ConfigError` naming ``map_crowd[index]`` and the key at fault."""
        name = f"map_crowd[{index}]"
        if self.count < 0:
            raise ConfigError(f"{name}.count must be >= 0, got {self.count}")
        for key in ("start_region", "goal_region"):
            region = getattr(self, key)
            if region is None:
                if self.count > 0:
                    raise ConfigError(f"{name}.{key} is required (min_x, min_y, max_x, max_y)")
                continue
            if not all(math.isfinite(v) for v in region) or not (
                region[0] < region[2] and region[1] < region[3]
            ):
                raise ConfigError(
                    f"{name}.{key} must be finite (min_x, min_y, max_x, max_y) with min < max, "
                    f"got {list(region)}"
                )
        low, high = self.speed_mps
        if not 0 < low <= high < math.inf:
            raise ConfigError(f"{name}.speed_mps must be a range 0 < low <= high, got {low, high}")
        low, high = self.start_time_s
        if not 0 <= low <= high < math.inf:
            raise ConfigError(
                f"{name}.start_time_s must be a range 0 <= low <= high, got {low, high}"
            )
        for key in ("route_margin_m", "min_spacing_m", "entry_clearance_m"):
            value = getattr(self, key)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name}.{key} must be a non-negative number, got {value}")


def _obstacle_map(obstacles: Sequence[ObstacleConfig]) -> Map:
    """The map of the ``[[obstacles]]`` tables; a bad polygon names its table's index."""
    for i, obstacle in enumerate(obstacles):
        if not obstacle.polygon:
            raise ConfigError(f"obstacles[{i}]: every [[obstacles]] table needs a 'polygon'")
    try:
        return Map([obstacle.polygon for obstacle in obstacles])
    except MapError as error:
        raise ConfigError(f"obstacles[{error.index}]: {error.reason}") from None


def _check_clear(
    obstacles: Map, key: str, point: Sequence[float], radius_key: str, r: float
) -> None:
    """A body's disc at ``point`` must not touch an obstacle (a one-line error naming both)."""
    near = obstacles.nearest(np.asarray(point, dtype=np.float64))
    distance_m = float(near.signed_distance_m[0])
    if distance_m >= r:
        return
    index = int(near.obstacle[0])
    where = (
        f"inside obstacles[{index}]"
        if distance_m < 0
        else f"within {radius_key} = {r:g} m of obstacles[{index}] ({distance_m:.3g} m from it)"
    )
    raise ConfigError(f"{key} {list(point)} is {where}")


@dataclass(frozen=True)
class ScenarioFile:
    """Every table of a scenario file.

    ``planners`` holds the ``[planners.NAME]`` tables: each planner's own parameters
    (:class:`~interpnav.config.PlannerTables`), where the file gives them.

    The obstacles are checked together with what stands among them: the robot's start and goal
    must be at least ``robot.radius_m`` from every obstacle, each scripted person's start at
    least ``humans.radius_m``. ``sensor`` is the ``[sensor]`` table; under its ``ideal``
    profile the noise is ``scenario.tracking_noise_m`` (:attr:`Scenario.sensor`).
    """

    scenario: ScenarioConfig = ScenarioConfig()
    world: WorldConfig = WorldConfig()
    robot: RobotConfig = RobotConfig()
    humans: HumanConfig = HumanConfig()
    planner: PlannerConfig = PlannerConfig()
    monitor: MonitorConfig = MonitorConfig()
    training: TrainingConfig = TrainingConfig()
    crowd: CrowdConfig = CrowdConfig()
    planners: PlannerTables = PlannerTables()
    people: tuple[PersonConfig, ...] = field(default_factory=tuple)
    obstacles: tuple[ObstacleConfig, ...] = field(default_factory=tuple)
    map_crowd: tuple[MapCrowdGroup, ...] = field(default_factory=tuple)
    sensor: SensorConfig = SensorConfig()

    def __post_init__(self) -> None:
        for i, group in enumerate(self.map_crowd):
            group.check(i)
        if not self.obstacles:
            return
        obstacles = _obstacle_map(self.obstacles)
        r = self.robot.radius_m
        start, goal = self.scenario.robot_start, self.scenario.robot_goal
        _check_clear(obstacles, "scenario.robot_start", start, "robot.radius_m", r)
        _check_clear(obstacles, "scenario.robot_goal", goal, "robot.radius_m", r)
        try:
            plan_route(obstacles, start, goal, radius_m=r)
        except RouteError:
            raise ConfigError(
                f"scenario.robot_goal {list(goal)} cannot be reached from robot_start "
                f"{list(start)}: the obstacles close the way for robot.radius_m = {r:g} m"
            ) from None
        r_human = self.humans.radius_m
        for i, person in enumerate(self.people):
            points = [("start", person.start), ("goal", person.goal)]
            points += [(f"waypoints[{k}]", w) for k, w in enumerate(person.waypoints)]
            for key, point in points:
                if point is not None:
                    _check_clear(obstacles, f"people[{i}].{key}", point, "humans.radius_m", r_human)


@dataclass(frozen=True, eq=False)
class Scene:
    """One seeded instance of a scenario, ready to run.

    Parameters
    ----------
    world : World
        The world, not yet reset.
    world_seed : int
        Seed to pass to ``world.reset``.
    planner_seed : int
        Seed of the planner's generator.
    humans : tuple of HumanSpec
        The people of the scene (scripted first, then the crowd).
    """

    world: World
    world_seed: int
    planner_seed: int
    humans: tuple[HumanSpec, ...]


#: A crowd member due at the line before the robot's start still walks this far to it, m.
_MIN_APPROACH_M = 0.5


def _crowd(
    crowd: CrowdConfig,
    start: np.ndarray,
    goal: np.ndarray,
    nominal_speed_mps: float,
    first_id: int,
    entry_clearance_m: float,
    rng: np.random.Generator,
) -> list[HumanSpec]:
    """Draw the crowd: each person crosses the start-goal line about when the robot passes."""
    line = goal - start
    length = float(np.hypot(line[0], line[1]))
    along = line / length
    normal = np.array([-along[1], along[0]])
    people: list[HumanSpec] = []
    for i in range(crowd.count):
        fraction = rng.uniform(*crowd.crossing_fraction)
        lateral = rng.uniform(-crowd.lateral_spread_m, crowd.lateral_spread_m)
        meet = start + fraction * length * along + lateral * normal
        crossing = math.radians(rng.uniform(*crowd.crossing_angle_deg))
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        line_angle = math.atan2(along[1], along[0])
        heading = line_angle + side * crossing
        direction = np.array([math.cos(heading), math.sin(heading)])
        speed = rng.uniform(*crowd.speed_mps)
        before_m = rng.uniform(*crowd.approach_distance_m)
        after_m = rng.uniform(*crowd.approach_distance_m)
        meet_time_s = fraction * length / nominal_speed_mps + rng.uniform(
            -crowd.timing_jitter_s, crowd.timing_jitter_s
        )
        people.append(
            HumanSpec.crossing(
                first_id + i,
                meet,
                direction,
                speed,
                before_m,
                after_m,
                meet_time_s,
                min_before_m=_MIN_APPROACH_M,
                entry_clearance_m=entry_clearance_m,
            )
        )
    return people


#: Draws tried for one point in free space before the region is called too crowded.
_MAX_DRAWS = 1000


def _free_point(
    obstacles: Map,
    region: tuple[float, float, float, float],
    clearance_m: float,
    others: Sequence[FloatArray],
    spacing_m: float,
    rng: np.random.Generator,
    what: str,
) -> FloatArray:
    """A point drawn uniformly in ``region``, ``clearance_m`` from the obstacles and
    ``spacing_m`` from ``others`` (rejection sampling from ``rng``)."""
    others_array = np.array(others, dtype=np.float64).reshape(-1, 2)
    for _ in range(_MAX_DRAWS):
        point = np.array([rng.uniform(region[0], region[2]), rng.uniform(region[1], region[3])])
        if not obstacles.is_empty and float(obstacles.signed_distance_m(point)[0]) < clearance_m:
            continue
        if len(others_array):
            offset = others_array - point
            if float(np.hypot(offset[:, 0], offset[:, 1]).min()) < spacing_m:
                continue
        return point
    raise ScenarioError(
        f"{what}: no free point in {list(region)} after {_MAX_DRAWS} draws (clear of the "
        f"obstacles by {clearance_m:g} m and {spacing_m:g} m from the others)"
    )


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _toml_table(name: str, data: Mapping[str, Any], array: bool = False) -> list[str]:
    lines = [f"[[{name}]]" if array else f"[{name}]"]
    nested: list[tuple[str, Any]] = []
    for key, value in data.items():
        if value is None:
            continue  # TOML has no null: a missing key means the default (None)
        if isinstance(value, list | tuple) and value and isinstance(value[0], Mapping):
            nested.append((key, value))
            continue
        lines.append(f"{key} = {_toml_value(value)}")
    for key, tables in nested:
        for table in tables:
            lines.append("")
            lines.extend(_toml_table(f"{name}.{key}", table, array=True))
    return lines


def _to_plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, list | tuple):
        return [_to_plain(v) for v in value]
    return value


class Scenario:
    """A named, seeded scene description.

    Parameters
    ----------
    config : ScenarioFile
        Every table of the scenario.
    source : str
        Where it came from (a file path, or ``<builtin>/NAME.toml``), for messages.
    """

    def __init__(self, config: ScenarioFile, source: str) -> None:
        self.config = config
        self.source = source

    @property
    def map(self) -> Map:
        """The static obstacles of ``[[obstacles]]`` (an empty map in open space)."""
        # Built on demand: the tables were validated when the file was read, and a copy made
        # by with_changes or a subclass that swaps ``config`` must not see a stale map.
        return _obstacle_map(self.config.obstacles)

    def robot_route(self, margin_m: float = 0.0) -> Route:
        """The robot's shortest route from its start to its goal round the obstacles.

        Parameters
        ----------
        margin_m : float
            Clearance kept beyond ``robot.radius_m``, m (shrunk near a start or goal closer
            than that, see :func:`~interpnav.geometry.plan_route`).

        Returns
        -------
        Route
            ``[robot_start, robot_goal]`` exactly in open space (today's start-goal line) or
            wherever the straight line is clear; otherwise the polyline round the inflated
            obstacles (in ``corner``, round the inner corner).
        """
        s = self.config.scenario
        try:
            return plan_route(
                self.map,
                s.robot_start,
                s.robot_goal,
                radius_m=self.config.robot.radius_m,
                margin_m=margin_m,
            )
        except RouteError as error:
            raise ScenarioError(f"{self.source}: the robot's route: {error}") from None

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.config.scenario.name

    @property
    def delta_th_m(self) -> float:
        """The interference threshold, m."""
        return self.config.world.delta_th_m

    @property
    def grid(self) -> TrainingGrid:
        """The training grid the scenario expects."""
        return self.config.training.grid

    @property
    def world_config(self) -> WorldConfig:
        """The world configuration with the time limit resolved."""
        s = self.config.scenario
        return self._world_config(s.robot_start, s.robot_goal)

    def _world_config(self, start: Sequence[float], goal: Sequence[float]) -> WorldConfig:
        world = self.config.world
        factor = self.config.scenario.time_limit_factor
        if factor > 0:
            travel_s = math.dist(start, goal) / self.config.planner.nominal_speed_mps
            world = replace(world, time_limit_s=factor * travel_s)
        return world

    def for_seed(self, seed: int) -> Scenario:
        """This scenario with everything its seed decides made explicit (here: nothing).

        Scenario families whose robot line or window is drawn from the seed return a copy
        with those fixed, so that :meth:`to_toml` describes the very run of that seed.
        """
        return self

    def with_changes(self, **tables: Any) -> Scenario:
        """A copy with whole tables replaced, e.g. ``with_changes(robot=RobotConfig(...))``."""
        return Scenario(replace(self.config, **tables), self.source)

    @property
    def sensor(self) -> SensorConfig:
        """The robot's people sensor: the ``[sensor]`` table, the ideal noise resolved.

        Under the ``ideal`` profile a sensor without noise of its own takes
        ``[scenario] tracking_noise_m`` (a file gives it there; code may give either).
        """
        sensor = self.config.sensor
        noise = self.config.scenario.tracking_noise_m
        if sensor.profile == "ideal" and sensor.noise_sigma_m == 0.0 and noise != 0.0:
            return replace(sensor, noise_sigma_m=noise)
        return sensor

    def with_sensor(self, sensor: str | SensorConfig) -> Scenario:
        """This scenario under another sensor (``interpnav run --sensor NAME``).

        Parameters
        ----------
        sensor : str or SensorConfig
            A profile name (its fields as :func:`~interpnav.config.sensor_profile` gives
            them) or a whole configuration; it replaces the ``[sensor]`` table whole. Under
            the ``ideal`` profile the noise is ``[scenario] tracking_noise_m`` (a profile
            name keeps the scenario's, a configuration sets it); under another that key is
            set to 0, the sensor's own noise applying.

        Raises
        ------
        ConfigError
            An unknown profile (one line naming the known ones).
        """
        scenario = self.config.scenario
        if isinstance(sensor, str):
            try:
                config = sensor_profile(sensor)
            except ConfigError as error:
                raise ConfigError(f"--sensor: {error}") from None
            noise = scenario.tracking_noise_m
        else:
            config, noise = sensor, sensor.noise_sigma_m
        if config.profile == "ideal":
            scenario = replace(scenario, tracking_noise_m=noise)
            config = replace(config, noise_sigma_m=0.0)
        else:
            scenario = replace(scenario, tracking_noise_m=0.0)
        return self.with_changes(scenario=scenario, sensor=config)

    def people(self, seed: int) -> tuple[HumanSpec, ...]:
        """The scene's people for ``seed``: the scripted ones, then the drawn crowd."""
        return self.build(seed).humans

    def intended_paths(self, seed: int) -> IntendedPaths:
        """Where the people of ``seed`` walk without the robot (the robot-free shadow world).

        A scenario is the :class:`~interpnav.planners.registry.ShadowWorld` the oracles read
        (benchmark only: no robot's planner knows this).
        """
        from interpnav.sim.shadow import intended_paths

        return intended_paths(
            self.people(seed),
            world_config=self.world_config,
            human_config=self.config.humans,
            obstacles=self.map,
        )

    def build(self, seed: int) -> Scene:
        """The scene of one seed: the world (not reset) and the seeds to run it with.

        Parameters
        ----------
        seed : int
            The run's seed (non-negative).

        Returns
        -------
        Scene
        """
        if seed < 0:
            raise ScenarioError(f"the seed must be non-negative, got {seed}")
        crowd_seq = np.random.SeedSequence(seed).spawn(3)[0]
        s = self.config.scenario
        start = np.array(s.robot_start, dtype=np.float64)
        goal = np.array(s.robot_goal, dtype=np.float64)
        humans: list[HumanSpec] = []
        for i, person in enumerate(self.config.people):
            assert person.start is not None and person.goal is not None  # checked at load
            waypoints = np.array(person.waypoints, dtype=np.float64) if person.waypoints else None
            times = (
                np.array(person.waypoint_times_s, dtype=np.float64)
                if person.waypoint_times_s
                else None
            )
            try:
                humans.append(
                    HumanSpec(
                        human_id=i,
                        start=np.array(person.start, dtype=np.float64),
                        goal=np.array(person.goal, dtype=np.float64),
                        preferred_speed_mps=person.speed_mps,
                        start_time_s=person.start_time_s,
                        waypoints=waypoints,
                        waypoint_times_s=times,
                    )
                )
            except InterpnavError as error:
                raise ScenarioError(f"{self.source}: people[{i}]: {error}") from None
        crowd_rng = np.random.default_rng(crowd_seq)
        humans.extend(
            _crowd(
                self.config.crowd,
                start,
                goal,
                self.config.planner.nominal_speed_mps,
                len(humans),
                (
                    self.config.world.delta_th_m
                    if self.config.crowd.entry_clearance_m is None
                    else self.config.crowd.entry_clearance_m
                ),
                crowd_rng,
            )
        )
        if self.config.map_crowd:
            humans.extend(self._map_crowd(humans, crowd_rng))
        return self.make_scene(humans, start=start, goal=goal, seed=seed)

    def _map_crowd(self, before: Sequence[HumanSpec], rng: np.random.Generator) -> list[HumanSpec]:
        """Draw the ``[[map_crowd]]`` groups' people in free space and route them."""
        obstacles = self.map
        radius_m = self.config.humans.radius_m
        starts = [h.start for h in before]
        people: list[HumanSpec] = []
        for g, group in enumerate(self.config.map_crowd):
            clearance_m = radius_m + group.route_margin_m
            entry_m = (
                self.config.world.delta_th_m
                if group.entry_clearance_m is None
                else group.entry_clearance_m
            )
            for k in range(group.count):
                where = f"{self.source}: map_crowd[{g}] person {k}"
                assert group.start_region is not None and group.goal_region is not None
                start = _free_point(
                    obstacles,
                    group.start_region,
                    clearance_m,
                    starts,
                    group.min_spacing_m,
                    rng,
                    f"{where}: start",
                )
                goal = _free_point(
                    obstacles,
                    group.goal_region,
                    clearance_m,
                    [start],
                    radius_m,
                    rng,
                    f"{where}: goal",
                )
                speed = float(rng.uniform(*group.speed_mps))
                start_time = float(rng.uniform(*group.start_time_s))
                try:
                    route = plan_route(
                        obstacles, start, goal, radius_m=radius_m, margin_m=group.route_margin_m
                    )
                except RouteError as error:
                    raise ScenarioError(f"{where}: {error}") from None
                inner = route.waypoints[1:-1]
                starts.append(start)
                people.append(
                    HumanSpec(
                        human_id=len(before) + len(people),
                        start=start,
                        goal=goal,
                        preferred_speed_mps=speed,
                        start_time_s=start_time,
                        waypoints=inner if len(inner) else None,
                        entry_clearance_m=entry_m,
                    )
                )
        return people

    def make_scene(
        self,
        humans: Sequence[HumanSpec],
        *,
        start: FloatArray,
        goal: FloatArray,
        seed: int,
    ) -> Scene:
        """A scene of these people with this scenario's settings (world, robot, forces).

        Parameters
        ----------
        humans : sequence of HumanSpec
            The people.
        start, goal : array of shape (2,)
            The robot's start and goal, m (the time limit follows from their distance when
            ``time_limit_factor`` is set).
        seed : int
            The run's seed: the world's and the planner's seeds are split from it.
        """
        _, world_seq, planner_seq = np.random.SeedSequence(seed).spawn(3)
        s = self.config.scenario
        sensor = self.sensor
        try:
            world = World(
                humans,
                robot_start=start,
                robot_goal=goal,
                robot_initial_speed_mps=s.robot_initial_speed_mps,
                world=self._world_config(tuple(start), tuple(goal)),
                human_config=self.config.humans,
                robot_config=self.config.robot,
                shadow=True,
                record=True,
                # The ideal sensor is the world's default (the noise alone), today's path.
                tracking_noise_m=sensor.noise_sigma_m if sensor.is_ideal else 0.0,
                obstacles=self.map,
                sensor=None if sensor.is_ideal else sensor,
            )
        except InterpnavError as error:
            raise ScenarioError(f"{self.source}: {error}") from None
        return Scene(
            world=world,
            world_seed=int(world_seq.generate_state(1)[0]),
            planner_seed=int(planner_seq.generate_state(1)[0]),
            humans=tuple(humans),
        )

    def to_toml(self) -> str:
        """The resolved scenario (every key, defaults filled in) as TOML text."""
        plain = _to_plain(self.config)
        sensor = self.sensor
        if sensor.profile == "ideal":
            # The ideal profile's noise is written where a file gives it.
            plain["scenario"]["tracking_noise_m"] = sensor.noise_sigma_m
        lines = [f"# resolved scenario {self.name!r} from {self.source}"]
        for table in (
            "scenario",
            "world",
            "robot",
            "humans",
            "planner",
            "monitor",
            "training",
            "crowd",
        ):
            lines.append("")
            lines.extend(_toml_table(table, plain[table]))
        for person in plain["people"]:
            lines.append("")
            lines.extend(_toml_table("people", person, array=True))
        for obstacle in plain["obstacles"]:
            lines.append("")
            lines.extend(_toml_table("obstacles", obstacle, array=True))
        for group in plain["map_crowd"]:
            lines.append("")
            lines.extend(_toml_table("map_crowd", group, array=True))
        sensor_tables = sensor_table(sensor)
        tracker = sensor_tables.pop("tracker", None)
        lines.append("")
        lines.extend(_toml_table("sensor", sensor_tables))
        if tracker:
            lines.append("")
            lines.extend(_toml_table("sensor.tracker", tracker))
        for planner, params in self.config.planners.params:  # only the tables given
            lines.append("")
            lines.extend(_toml_table(f"planners.{planner}", _to_plain(params)))
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data."""
        return asdict(self.config)


def known_scenarios() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    root = resources.files(_PACKAGE)
    return sorted(
        entry.name.removesuffix(".toml") for entry in root.iterdir() if entry.name.endswith(".toml")
    )


def _from_mapping(data: Mapping[str, Any], source: str, default_name: str) -> Scenario:
    # [sensor] is read over its profile (sensor_from_tables), not field by field.
    data = dict(data)
    table, scenario = data.pop("sensor", None), data.get("scenario")
    if table is not None and not isinstance(table, Mapping):
        raise ConfigError(f"{source}: key 'sensor': expected a table, got {table!r}")
    if scenario is not None and not isinstance(scenario, Mapping):
        scenario = None  # from_mapping names the bad [scenario] below
    sensor = sensor_from_tables(table, scenario, source=source)
    config = replace(from_mapping(ScenarioFile, data, source=source), sensor=sensor)
    if not config.scenario.name:
        config = replace(config, scenario=replace(config.scenario, name=default_name))
    return Scenario(config, source)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name of :func:`known_scenarios`, ``repeat-K`` or ``repeat-K-full`` (1 <= K <= 99,
        see :mod:`interpnav.scenarios.repeat`), or the path of a ``.toml`` file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        An unknown name (the message lists the known ones).
    ConfigError
        A bad file: unknown key, wrong type, value out of range (naming key and file).
    """
    text = str(name_or_path)
    path = Path(text)
    # A bare name is a file only if a file of that name exists: a folder called `corner` (a
    # bench's output, say) must not hide the built-in scenario.
    if isinstance(name_or_path, Path) or text.endswith(".toml") or path.is_file():
        data = read_toml(path)
        return _from_mapping(data, str(path), path.stem)
    known = known_scenarios()
    if text not in known:
        from interpnav.scenarios.repeat import REPEAT_NAME, repeat_mapping

        match = REPEAT_NAME.fullmatch(text)
        if match is not None:  # the repeat-K family beyond its built-in files
            data = repeat_mapping(int(match.group(1)), full=match.group(2) is not None)
            return _from_mapping(data, f"<builtin>/{text}", text)
        raise ScenarioError(
            f"unknown scenario {text!r} (known: {', '.join(known)}, repeat-K[-full]; "
            "or give a .toml file)"
        )
    resource = resources.files(_PACKAGE) / f"{text}.toml"
    source = f"<builtin>/{text}.toml"
    try:
        data = tomllib.loads(resource.read_text())
    except tomllib.TOMLDecodeError as error:  # a packaging bug, but say where
        raise ConfigError(f"{source}: not valid TOML: {error}") from None
    return _from_mapping(data, source, text)
