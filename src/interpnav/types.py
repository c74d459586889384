"""Value types shared by every part of interpnav.

Everything here is plain data: states of the robot and of the people it tracks, the command a
planner sends, the frame in which lanes are measured and the labelled samples the monitor
learns from. Positions are metres in the world frame, velocities metres per second, angles
radians unless a name says otherwise (the ``theta`` attribute is in degrees, as in the paper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final, Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: The 8 attributes of one (human, robot) pair, in the order of every attribute array.
ATTRIBUTE_NAMES: Final[tuple[str, ...]] = ("dx", "dy", "theta", "d", "d_dot", "v_h", "v_r", "lane")
#: Unit of each attribute, aligned with :data:`ATTRIBUTE_NAMES`.
ATTRIBUTE_UNITS: Final[tuple[str, ...]] = ("m", "m", "deg", "m", "m/s", "m/s", "m/s", "m")
N_ATTRIBUTES: Final[int] = len(ATTRIBUTE_NAMES)
#: Column index of each attribute.
ATTRIBUTE_INDEX: Final[dict[str, int]] = {name: i for i, name in enumerate(ATTRIBUTE_NAMES)}
#: The attributes the robot controls; the other six depend on the human.
ROBOT_ATTRIBUTES: Final[tuple[str, ...]] = ("v_r", "lane")
HUMAN_ATTRIBUTES: Final[tuple[str, ...]] = tuple(
    a for a in ATTRIBUTE_NAMES if a not in ROBOT_ATTRIBUTES
)

#: Why a sample is in the dataset: generated offline, or added at run time (paper Sec. IV-F).
SampleSource = Literal[
    "generated",
    "threshold_violation",
    "out_of_bounds",
    "hindsight_violation",
    "hindsight_unbounded",
]
#: ``threshold_violation``: Case 1, ``out_of_bounds``: Case 2 (paper Sec. IV-F);
#: ``hindsight_*``: an encounter in which Case 1 (``_violation``) or only Case 2
#: (``_unbounded``) fired, replayed at every training command
#: (:mod:`interpnav.planners.validation`).
SAMPLE_SOURCES: Final[tuple[str, ...]] = (
    "generated",
    "threshold_violation",
    "out_of_bounds",
    "hindsight_violation",
    "hindsight_unbounded",
)


#: Which kind of training library a dataset is (its manifest's ``library_kind``):
#: ``"paper"`` -- a non-reactive robot holding one command per encounter (paper Sec. IV-A),
#: ``lane`` the robot's lateral offset; ``"counterfactual"`` -- encounters forked under every
#: command, ``lane`` the lateral displacement the tracked command still asks for
#: (:mod:`interpnav.library.generator`, :mod:`interpnav.monitor.queries`).
LibraryKind = Literal["paper", "counterfactual"]
LIBRARY_KINDS: Final[tuple[str, ...]] = ("paper", "counterfactual")

#: Issue 31's line between a robot that moves and one that stands, m/s: a robot slower than
#: this cannot keep a walker who reacts only inside ``delta_th`` from touching it (the
#: metrics count contacts that begin above it; ``dt-rh`` plans to be below it at any contact).
MOVING_SPEED_MPS: Final[float] = 0.05


class InterpnavError(Exception):
    """Base class of every error interpnav raises on purpose (bad input, bad files)."""


def _as_point(value: object, name: str) -> FloatArray:
    point = np.asarray(value, dtype=np.float64).reshape(-1)
    if point.shape != (2,):
        raise InterpnavError(f"{name} must be a 2-D point (x, y), got shape {point.shape}")
    if not np.all(np.isfinite(point)):
        raise InterpnavError(f"{name} must be finite, got {point.tolist()}")
    return point


def _check_finite(name: str, *values: float) -> None:
    for value in values:
        if not math.isfinite(value):
            raise InterpnavError(f"{name} must be finite, got {value}")


@dataclass(frozen=True, eq=False)
class RobotState:
    """Kinematic state of the robot (or of a ghost standing in for it).

    Parameters
    ----------
    position : array of shape (2,)
        Position in the world frame, m.
    heading : float
        Body orientation, rad, counter-clockwise from the world x axis.
    velocity : array of shape (2,)
        Velocity in the world frame, m/s. For a unicycle it points along ``heading``.
    omega : float
        Turn rate, rad/s.
    """

    position: FloatArray
    heading: float
    velocity: FloatArray
    omega: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _as_point(self.position, "robot position"))
        object.__setattr__(self, "velocity", _as_point(self.velocity, "robot velocity"))
        _check_finite("robot heading", self.heading)
        _check_finite("robot omega", self.omega)

    @property
    def speed(self) -> float:
        """Speed, m/s."""
        return float(np.hypot(self.velocity[0], self.velocity[1]))

    @property
    def motion_heading(self) -> float:
        """Direction of motion, rad: of the velocity when moving, else the body heading."""
        if self.speed > 1e-9:
            return float(math.atan2(self.velocity[1], self.velocity[0]))
        return self.heading


@dataclass(frozen=True, eq=False)
class TrackedHuman:
    """A person as the robot's tracker reports them.

    Parameters
    ----------
    human_id : int
        Stable identifier of the track.
    position : array of shape (2,)
        Latest position, world frame, m.
    velocity : array of shape (2,)
        Velocity estimated from the track history (finite difference), m/s.
    history : array of shape (k, 2)
        Past positions, oldest first, the last row equal to ``position``, m.
    history_times : array of shape (k,)
        Times of the history rows, s.
    """

    human_id: int
    position: FloatArray
    velocity: FloatArray
    history: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    history_times: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _as_point(self.position, "human position"))
        object.__setattr__(self, "velocity", _as_point(self.velocity, "human velocity"))
        history = np.asarray(self.history, dtype=np.float64).reshape(-1, 2)
        times = np.asarray(self.history_times, dtype=np.float64).reshape(-1)
        if history.shape[0] != times.shape[0]:
            raise InterpnavError(
                f"human {self.human_id}: history has {history.shape[0]} rows "
                f"but history_times has {times.shape[0]}"
            )
        if not (np.all(np.isfinite(history)) and np.all(np.isfinite(times))):
            raise InterpnavError(f"human {self.human_id}: history must be finite")
        object.__setattr__(self, "history", history)
        object.__setattr__(self, "history_times", times)

    @property
    def speed(self) -> float:
        """Estimated speed, m/s."""
        return float(np.hypot(self.velocity[0], self.velocity[1]))


@dataclass(frozen=True, eq=False)
class LaneFrame:
    """The frame in which lanes are measured: the robot's start-goal line.

    ``dx``, ``dy`` and ``theta`` are expressed in this frame and ``lane`` is the lateral offset
    from its x axis, so a scene whose goal is not along the world x axis is seen by the
    monitor as the training data saw theirs. The default is the world frame.

    Parameters
    ----------
    origin : array of shape (2,)
        A point on the start-goal line (the start), world frame, m.
    angle : float
        Direction of the line, rad from the world x axis.
    """

    origin: FloatArray = field(default_factory=lambda: np.zeros(2))
    angle: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _as_point(self.origin, "lane frame origin"))
        _check_finite("lane frame angle", self.angle)

    @classmethod
    def from_start_goal(cls, start: object, goal: object) -> LaneFrame:
        """The frame whose x axis runs from ``start`` to ``goal``."""
        start_point = _as_point(start, "start")
        goal_point = _as_point(goal, "goal")
        delta = goal_point - start_point
        if float(np.hypot(delta[0], delta[1])) < 1e-9:
            raise InterpnavError(f"start and goal coincide at {start_point.tolist()}")
        return cls(origin=start_point, angle=float(math.atan2(delta[1], delta[0])))

    def to_frame(self, points: FloatArray) -> FloatArray:
        """World points of shape (..., 2) to frame coordinates, m."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        shifted = np.asarray(points, dtype=np.float64) - self.origin
        return np.stack(
            [c * shifted[..., 0] + s * shifted[..., 1], -s * shifted[..., 0] + c * shifted[..., 1]],
            axis=-1,
        )

    def to_world(self, points: FloatArray) -> FloatArray:
        """Frame points of shape (..., 2) to world coordinates, m."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        p = np.asarray(points, dtype=np.float64)
        return (
            np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)
            + self.origin
        )

    def rotate_to_frame(self, vectors: FloatArray) -> FloatArray:
        """World vectors (velocities) of shape (..., 2) to frame axes."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        v = np.asarray(vectors, dtype=np.float64)
        return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)

    def rotate_to_world(self, vectors: FloatArray) -> FloatArray:
        """Frame vectors of shape (..., 2) to world axes."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        v = np.asarray(vectors, dtype=np.float64)
        return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


@dataclass(frozen=True)
class Command:
    """What a planner asks of the robot for one control step.

    The robot model enforces its own limits; a command is a wish, never trusted.

    Parameters
    ----------
    speed : float
        Desired speed, m/s (unicycle: forward speed along the body heading, may be negative
        only if the model allows reversing; omnidirectional: speed along ``direction``).
    turn_rate : float
        Desired turn rate, rad/s (unicycle only).
    direction : float or None
        Desired direction of motion in the world frame, rad (omnidirectional only; ``None``
        keeps the current direction of motion).
    """

    speed: float
    turn_rate: float = 0.0
    direction: float | None = None

    def __post_init__(self) -> None:
        _check_finite("command speed", self.speed)
        _check_finite("command turn_rate", self.turn_rate)
        if self.direction is not None:
            _check_finite("command direction", self.direction)


@dataclass(frozen=True, eq=False)
class Scan:
    """What a range sensor saw at one instant: the free distance along evenly spread rays.

    The simulated sensor's (:class:`interpnav.sim.sensor.Sensor`) ``sensor_msgs/LaserScan``:
    each ray runs from the sensor's position until it meets a wall or a person's body
    (tracked or not: a scan does not know who is a person), or reaches ``max_range_m``. What
    lies beyond a ray's end, nearer than ``min_range_m`` or outside the field of view is
    unseen.

    Parameters
    ----------
    time_s : float
        When it was taken (its stamp; it is delivered with the sensor's latency), s.
    origin : array of shape (2,)
        The sensor's position then, world frame, m.
    heading_rad : float
        The centre of the field of view then, rad, world frame.
    fov_deg : float
        Field of view, deg, in (0, 360].
    min_range_m, max_range_m : float
        Nothing nearer than ``min_range_m`` is seen; rays end at ``max_range_m`` at most, m
        (``inf`` for a sensor without range).
    ranges_m : array of shape (n,)
        Free distance along ray ``k``, m; ray ``k`` points at ``angles_rad[k]``.
    """

    time_s: float
    origin: FloatArray
    heading_rad: float
    fov_deg: float
    min_range_m: float
    max_range_m: float
    ranges_m: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _as_point(self.origin, "scan origin"))
        ranges = np.asarray(self.ranges_m, dtype=np.float64).reshape(-1)
        if ranges.size == 0 or bool(np.any(np.isnan(ranges))) or bool(np.any(ranges < 0.0)):
            raise InterpnavError("scan ranges_m must be a non-empty array of distances >= 0")
        if not 0.0 < self.fov_deg <= 360.0:
            raise InterpnavError(f"scan fov_deg must be in (0, 360], got {self.fov_deg}")
        object.__setattr__(self, "ranges_m", ranges)

    @property
    def step_rad(self) -> float:
        """Angle between two neighbouring rays, rad."""
        return math.radians(self.fov_deg) / self.ranges_m.size

    @property
    def angles_rad(self) -> FloatArray:
        """Direction of every ray, world frame, rad, shape (n,): the field of view cut into
        equal sectors, one ray through the middle of each."""
        k = np.arange(self.ranges_m.size, dtype=np.float64)
        start = self.heading_rad - math.radians(self.fov_deg) / 2.0
        return np.asarray(start + (k + 0.5) * self.step_rad, dtype=np.float64)

    def ray_of(self, points: FloatArray) -> tuple[IntArray, FloatArray, BoolArray]:
        """The ray whose sector holds each point's bearing, the point's distance, and whether
        it is in the field of view.

        Parameters
        ----------
        points : array of shape (..., 2)
            World positions, m.

        Returns
        -------
        ray : int array of shape (...)
            Index of the ray (clipped into range outside the field of view).
        distance_m : array of shape (...)
            Distance of each point from :attr:`origin`, m.
        in_fov : bool array of shape (...)
            The bearing lies within the field of view.
        """
        offset = np.asarray(points, dtype=np.float64) - self.origin
        distance = np.hypot(offset[..., 0], offset[..., 1])
        bearing = np.arctan2(offset[..., 1], offset[..., 0])
        half = math.radians(self.fov_deg) / 2.0
        along = (bearing - self.heading_rad + half) % (2.0 * math.pi)  # in [0, 2 pi)
        in_fov = along <= 2.0 * half if self.fov_deg < 360.0 else np.ones(along.shape, np.bool_)
        ray = np.clip((along / self.step_rad).astype(np.int64), 0, self.ranges_m.size - 1)
        return ray, np.asarray(distance, dtype=np.float64), np.asarray(in_fov, dtype=np.bool_)

    def seen_free(self, points: FloatArray) -> BoolArray:
        """Which points the scan saw free, shape (...): in view and short of their ray's end,
        beyond the minimum range -- or nearer, where the ray itself reaches beyond it (a
        camera that sees 2 m along a ray sees through what lies before it, even within its
        minimum range; a body nearer than that range ends the ray there and nothing on it is
        seen)."""
        ray, distance, in_fov = self.ray_of(points)
        end = self.ranges_m[ray]
        seen = (
            in_fov & (distance < end) & ((distance >= self.min_range_m) | (end >= self.min_range_m))
        )
        return np.asarray(seen, dtype=np.bool_)


@dataclass(frozen=True, eq=False)
class Observation:
    """What the robot knows at one control step.

    Parameters
    ----------
    time : float
        Simulation time, s.
    robot : RobotState
        The robot's own state.
    humans : tuple of TrackedHuman
        The people within sensing range only.
    start, goal : array of shape (2,)
        The robot's start and goal, world frame, m.
    detected_ids : tuple of int or None
        Benchmark-only truth behind ``humans``: the ids of the true people the sensor
        detected at this step within sensing range, when ``humans`` are a tracker's tracks
        (a non-ideal sensor, :meth:`interpnav.sim.World.detected_ids`). Only the oracles read
        it; ``None`` when ``humans`` are the people themselves (the ideal sensor) or nobody
        knows (a real robot).
    scan : Scan or None
        The newest range scan delivered at this step (:class:`Scan`), which the robot's own
        sensor gives beside its detections: what it sees free, for a planner that limits its
        speed by what it cannot see (:mod:`interpnav.planners.passive_safety`). ``None``
        under the ideal sensor (it sees everything) and at steps when none is delivered.
    """

    time: float
    robot: RobotState
    humans: tuple[TrackedHuman, ...]
    start: FloatArray
    goal: FloatArray
    detected_ids: tuple[int, ...] | None = None
    scan: Scan | None = None

    @property
    def lane_frame(self) -> LaneFrame:
        """The start-goal frame of this episode."""
        return LaneFrame.from_start_goal(self.start, self.goal)


@dataclass(frozen=True, eq=False)
class SampleBatch:
    """Labelled samples: the attributes, the class and where each came from.

    Parameters
    ----------
    attributes : array of shape (n, 8)
        Attributes in the order of :data:`ATTRIBUTE_NAMES`, units of :data:`ATTRIBUTE_UNITS`.
    interfering : array of shape (n,), bool
        The label: True when the sample is interfering (``lambda``).
    run_id, human_id : arrays of shape (n,), int64
        Provenance: the encounter and the person the sample was taken from.
    time : array of shape (n,)
        Time in the encounter, s.
    seed : array of shape (n,), int64
        Seed of the generator (or of the run) that produced the sample.
    source : array of shape (n,), str
        One of :data:`SAMPLE_SOURCES`.
    """

    attributes: FloatArray
    interfering: BoolArray
    run_id: IntArray
    human_id: IntArray
    time: FloatArray
    seed: IntArray
    source: NDArray[np.str_]

    def __post_init__(self) -> None:
        attributes = np.ascontiguousarray(self.attributes, dtype=np.float64)
        if attributes.ndim != 2 or attributes.shape[1] != N_ATTRIBUTES:
            raise InterpnavError(
                f"attributes must have shape (n, {N_ATTRIBUTES}), got {attributes.shape}"
            )
        n = attributes.shape[0]
        columns: dict[str, np.ndarray] = {
            "interfering": np.asarray(self.interfering, dtype=np.bool_).reshape(-1),
            "run_id": np.asarray(self.run_id, dtype=np.int64).reshape(-1),
            "human_id": np.asarray(self.human_id, dtype=np.int64).reshape(-1),
            "time": np.asarray(self.time, dtype=np.float64).reshape(-1),
            "seed": np.asarray(self.seed, dtype=np.int64).reshape(-1),
            "source": np.asarray(self.source, dtype=np.str_).reshape(-1),
        }
        for name, column in columns.items():
            if column.shape[0] != n:
                raise InterpnavError(f"column {name!r} has {column.shape[0]} rows, expected {n}")
        if not np.all(np.isfinite(attributes)):
            bad = int(np.argwhere(~np.all(np.isfinite(attributes), axis=1))[0, 0])
            raise InterpnavError(f"attributes of sample {bad} are not finite")
        unknown = set(np.unique(columns["source"]).tolist()) - set(SAMPLE_SOURCES)
        if unknown:
            raise InterpnavError(f"unknown sample source(s) {sorted(unknown)}")
        object.__setattr__(self, "attributes", attributes)
        for name, column in columns.items():
            object.__setattr__(self, name, column)

    def __len__(self) -> int:
        return int(self.attributes.shape[0])

    @classmethod
    def empty(cls) -> SampleBatch:
        """A batch with no samples."""
        return cls.from_attributes(np.zeros((0, N_ATTRIBUTES)), np.zeros(0, dtype=bool))

    @classmethod
    def from_attributes(
        cls,
        attributes: FloatArray,
        interfering: BoolArray,
        *,
        source: str = "generated",
        seed: int = 0,
        run_id: int = -1,
        human_id: int = -1,
        time: float = 0.0,
    ) -> SampleBatch:
        """Samples with the same provenance for every row (tests, run-time additions)."""
        attributes = np.asarray(attributes, dtype=np.float64).reshape(-1, N_ATTRIBUTES)
        n = attributes.shape[0]
        return cls(
            attributes=attributes,
            interfering=np.asarray(interfering, dtype=np.bool_).reshape(n),
            run_id=np.full(n, run_id, dtype=np.int64),
            human_id=np.full(n, human_id, dtype=np.int64),
            time=np.full(n, time, dtype=np.float64),
            seed=np.full(n, seed, dtype=np.int64),
            source=np.full(n, source, dtype="<U19"),
        )

    def subset(self, index: NDArray[np.int64] | BoolArray) -> SampleBatch:
        """The samples at ``index`` (integer positions or a boolean mask)."""
        return SampleBatch(
            attributes=self.attributes[index],
            interfering=self.interfering[index],
            run_id=self.run_id[index],
            human_id=self.human_id[index],
            time=self.time[index],
            seed=self.seed[index],
            source=self.source[index],
        )

    @staticmethod
    def concatenate(batches: list[SampleBatch]) -> SampleBatch:
        """One batch holding every sample of ``batches`` in order."""
        if not batches:
            return SampleBatch.empty()
        return SampleBatch(
            attributes=np.concatenate([b.attributes for b in batches]),
            interfering=np.concatenate([b.interfering for b in batches]),
            run_id=np.concatenate([b.run_id for b in batches]),
            human_id=np.concatenate([b.human_id for b in batches]),
            time=np.concatenate([b.time for b in batches]),
            seed=np.concatenate([b.seed for b in batches]),
            source=np.concatenate([b.source for b in batches]),
        )


@dataclass(frozen=True)
class TrainingGrid:
    """The robot commands seen in training: every velocity in every lane.

    Parameters
    ----------
    velocities : tuple of float
        Robot speeds of the training runs, m/s, ascending.
    lanes : tuple of float
        Lateral offsets of the training lanes from the start-goal line, m, ascending.
    """

    velocities: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0)
    lanes: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)

    def __post_init__(self) -> None:
        if not self.velocities:
            raise InterpnavError("the velocity set is empty")
        if not self.lanes:
            raise InterpnavError("the lane set is empty")
        for v in self.velocities:
            if not (math.isfinite(v) and v > 0):
                raise InterpnavError(f"velocity set values must be positive, got {v}")
        for lane in self.lanes:
            _check_finite("lane set value", lane)
        object.__setattr__(self, "velocities", tuple(sorted(float(v) for v in self.velocities)))
        object.__setattr__(self, "lanes", tuple(sorted(float(x) for x in self.lanes)))
        if len(set(self.velocities)) != len(self.velocities):
            raise InterpnavError(f"the velocity set has duplicates: {self.velocities}")
        if len(set(self.lanes)) != len(self.lanes):
            raise InterpnavError(f"the lane set has duplicates: {self.lanes}")

    def nearest_lane(self, offset: float) -> float:
        """The lane of the set closest to a lateral offset, m (ties go to the lower lane)."""
        lanes = np.asarray(self.lanes)
        return float(lanes[int(np.argmin(np.abs(lanes - offset)))])

    def commands(self) -> list[tuple[float, float]]:
        """Every (velocity, lane) pair, velocity-major."""
        return [(v, lane) for v in self.velocities for lane in self.lanes]


@dataclass(frozen=True)
class InterferenceEvent:
    """The robot came closer than ``delta_th`` to a person (one entry into the threshold).

    Parameters
    ----------
    human_id : int
        The person.
    step : int
        Index of the recorded row (step) at which the robot is first inside the threshold.
    time_s : float
        Time of that step, s.
    distance_m : float
        Centre-to-centre robot-human distance at that step, m.
    """

    human_id: int
    step: int
    time_s: float
    distance_m: float


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Everything that happened in one simulated episode, one row per step.

    Row 0 is the state at reset; row ``k`` the state after ``k`` steps.

    Parameters
    ----------
    dt_s : float
        Step of the simulation, s.
    delta_th_m : float
        Interference threshold of the episode, m.
    times : array of shape (T,)
        Time of every row, s.
    robot_position : array of shape (T, 2)
        Robot positions, world frame, m.
    robot_heading : array of shape (T,)
        Robot body headings, rad.
    robot_velocity : array of shape (T, 2)
        Robot velocities, world frame, m/s.
    human_ids : array of shape (H,), int64
        Identifier of every person of the scene, in the column order of the human arrays.
    human_position : array of shape (T, H, 2)
        True positions of the people, m; NaN while a person is not in the scene.
    human_velocity : array of shape (T, H, 2)
        True velocities of the people, m/s; NaN while a person is not in the scene.
    intended_position : array of shape (T, H, 2)
        Positions of the people in the robot-free shadow world, the intended paths ``q*_h``, m;
        NaN while the shadow person is not in the scene or no shadow was simulated.
    events : tuple of InterferenceEvent
        Every interference event, in time order.
    robot_goal : array of shape (2,)
        The robot's goal, m.
    reached_goal : bool
        The robot ended within its goal tolerance.
    terminated, truncated : bool
        The episode ended at the goal, or at the time limit.
    """

    dt_s: float
    delta_th_m: float
    times: FloatArray
    robot_position: FloatArray
    robot_heading: FloatArray
    robot_velocity: FloatArray
    human_ids: IntArray
    human_position: FloatArray
    human_velocity: FloatArray
    intended_position: FloatArray
    events: tuple[InterferenceEvent, ...]
    robot_goal: FloatArray
    reached_goal: bool
    terminated: bool
    truncated: bool

    def __post_init__(self) -> None:
        _check_finite("episode dt_s", self.dt_s)
        _check_finite("episode delta_th_m", self.delta_th_m)
        times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        n_rows = times.shape[0]
        human_ids = np.asarray(self.human_ids, dtype=np.int64).reshape(-1)
        n_humans = human_ids.shape[0]
        expected = {
            "robot_position": (n_rows, 2),
            "robot_heading": (n_rows,),
            "robot_velocity": (n_rows, 2),
            "human_position": (n_rows, n_humans, 2),
            "human_velocity": (n_rows, n_humans, 2),
            "intended_position": (n_rows, n_humans, 2),
        }
        for name, shape in expected.items():
            array = np.asarray(getattr(self, name), dtype=np.float64)
            if array.shape != shape:
                raise InterpnavError(
                    f"episode {name} must have shape {shape} (T={n_rows}, H={n_humans}), "
                    f"got {array.shape}"
                )
            object.__setattr__(self, name, array)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "human_ids", human_ids)
        object.__setattr__(self, "robot_goal", _as_point(self.robot_goal, "episode robot_goal"))
        object.__setattr__(self, "events", tuple(self.events))

    @property
    def n_steps(self) -> int:
        """Number of steps taken (rows minus the reset row)."""
        return int(self.times.shape[0]) - 1


@dataclass(frozen=True, eq=False)
class IntendedPaths:
    """Every person's intended path: where they walk without the robot.

    Computed by the robot-free shadow world (:func:`interpnav.sim.shadow.intended_paths`) and
    read by the oracles (:mod:`interpnav.planners.oracle`), which is why it lives here, below
    both.

    Parameters
    ----------
    dt_s : float
        Time between rows, s.
    positions : array of shape (T, H, 2)
        Positions at ``t = k dt``, world frame, m; NaN where the person is not in the scene.
    human_ids : tuple of int
        The person of each column (empty: column ``i`` is person ``i``).
    """

    dt_s: float
    positions: FloatArray
    human_ids: tuple[int, ...] = ()

    def column_of(self, human_id: int) -> int:
        """The column of ``human_id``'s path."""
        if not self.human_ids:
            return int(human_id)
        try:
            return self.human_ids.index(int(human_id))
        except ValueError:
            raise InterpnavError(f"no intended path of human {human_id}") from None

    def window(self, time_s: float, steps: int) -> FloatArray:
        """Positions from ``time_s`` on for ``steps + 1`` rows, shape (steps + 1, H, 2), m.

        Rows past the end of the record are NaN (nobody there).
        """
        first = round(time_s / self.dt_s)
        out = np.full((steps + 1, self.positions.shape[1], 2), np.nan)
        available = self.positions[first : first + steps + 1]
        out[: available.shape[0]] = available
        return out
