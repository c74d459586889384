"""The simulated world: a robot, a social-force crowd and its robot-free shadow, in lock step.

One step of ``dt`` (``WorldConfig.dt_s``), from step ``k`` to ``k + 1``:

1. the robot model applies the command (limits enforced in the model); in a map, its step is
   cut where its disc first touches an obstacle and it stops there
   (:func:`~interpnav.sim.walls.clip_steps`);
2. the crowd moves under the snapshot of step ``k``; the robot pushes exactly the people
   that were closer than ``delta_th`` at step ``k``;
3. the shadow crowd -- the same people, same forces, no robot -- moves from its own step-``k``
   state: its positions are the intended paths ``q*_h(t)``. With the robot never within
   ``delta_th`` the two crowds execute the same floating-point operations and are identical
   bit for bit;
4. people whose start time has come appear; people at their goal leave;
5. the sensor measures the people and the tracker takes what it delivers
   (:class:`~interpnav.sim.perception.Perception`; under the default ``ideal`` sensor
   everyone is measured, as :mod:`interpnav.sim.tracker` describes);
6. every person now closer than ``delta_th`` who was not at step ``k`` is an
   :class:`~interpnav.types.InterferenceEvent` at step ``k + 1`` (a rising edge; a person
   inside the threshold at reset gives an event at step 0); likewise the robot touching an
   obstacle when it did not at step ``k`` is a :class:`~interpnav.sim.walls.WallContact`.

In a map both crowds' steps are cut at the obstacles too (people slide along them), so the
intended paths ``q*`` respect the map as the real ones do.

Randomness comes from one ``numpy.random.Generator`` owned by :meth:`World.reset`. The social
forces are deterministic; the only draws are the sensor's (under the ``ideal`` sensor, the
tracker's noise ``tracking_noise_m``), which the shadow crowd does not need, so both crowds
see the same (no) draws.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from interpnav.config import HumanConfig, RobotConfig, SensorConfig, WorldConfig
from interpnav.geometry import Map, MapError
from interpnav.sim.crowd import Crowd, HumanSpec, SimulationError, finite_point
from interpnav.sim.forces import Force, GoalForce, HumanRepulsion, RobotRepulsion, WallRepulsion
from interpnav.sim.perception import Perception
from interpnav.sim.robot import OmniModel, UnicycleModel, make_robot_model
from interpnav.sim.walls import WallContact, clip_steps
from interpnav.types import (
    BoolArray,
    Command,
    EpisodeRecord,
    FloatArray,
    IntArray,
    InterferenceEvent,
    Observation,
    RobotState,
)

__all__ = ["HumanSpec", "SimulationError", "StepResult", "WallContact", "World"]

#: The robot is in contact with an obstacle while its body is closer than this to it, m: the
#: world stops it at the contact exactly, and this absorbs the rounding of that point.
WALL_CONTACT_TOLERANCE_M = 1e-6


@dataclass(frozen=True, eq=False)
class StepResult:
    """The outcome of one :meth:`World.step`.

    Parameters
    ----------
    observation : Observation
        What the robot senses after the step.
    terminated : bool
        The robot is within ``WorldConfig.goal_tolerance_m`` of its goal.
    truncated : bool
        The time limit ``WorldConfig.time_limit_s`` is reached.
    events : tuple of InterferenceEvent
        Interference events of this step.
    """

    observation: Observation
    terminated: bool
    truncated: bool
    events: tuple[InterferenceEvent, ...]


def _nan_where_absent(values: FloatArray, present: BoolArray) -> FloatArray:
    """A copy of ``values`` (T, H, 2) with NaN where ``present`` (T, H) is False."""
    return np.where(present[..., None], values, np.nan)


class World:
    """A robot among people, with a robot-free shadow world for the intended paths.

    Parameters
    ----------
    humans : sequence of HumanSpec
        The people of the scene (may be empty); ids must be unique.
    robot_start, robot_goal : array of shape (2,)
        The robot's start and goal, world frame, m.
    robot_heading : float or None
        Initial body heading, rad; ``None`` faces the goal.
    robot_initial_speed_mps : float
        Initial speed along the heading, m/s, within ``[0, robot_config.max_speed_mps]``.
    world, human_config, robot_config : configs
        Stepping and sensing, the social forces, the robot's kinematic limits.
    shadow : bool
        Simulate the robot-free shadow world (``intended_position``); off saves the second
        crowd simulation (a quarter to a third of a step's cost with three people).
    record : bool
        Keep every step for :meth:`episode`.
    tracking_noise_m : float
        Standard deviation of the ideal sensor's position noise per axis, m (0: exact tracks);
        with ``sensor`` given it must be 0 (the sensor's ``noise_sigma_m`` is the noise).
    obstacles : Map or None
        Static obstacles. Each person (in both worlds) is pushed off them by
        :class:`~interpnav.sim.forces.WallRepulsion` with Helbing and Molnar's parameters and
        never walks into them (:func:`~interpnav.sim.walls.clip_steps`, sliding); the robot's
        step is cut at the contact, where it stops (velocity 0, heading kept), and each entry
        into contact is a :class:`~interpnav.sim.walls.WallContact` (:attr:`wall_contacts`).
        ``None`` or an empty map: the open plane, exactly today's world. The ideal sensor does
        not see the map (people are seen through walls); one with occlusion does.
    sensor : SensorConfig or None
        What the robot's people sensor sees and its tracker (:mod:`interpnav.sim.sensor`,
        :mod:`interpnav.sim.perception`); ``None``: the ideal sensor with
        ``tracking_noise_m``, today's tracks bit for bit. Under any other the planner is
        given the tracker's confirmed tracks under track ids (:meth:`observe`), and the
        metrics stay on the truth.

    Raises
    ------
    SimulationError
        For a non-finite or coinciding start and goal, a bad speed, duplicate human ids, or
        (with obstacles) a robot start or goal within the robot's radius of an obstacle or a
        person starting within theirs.

    Examples
    --------
    >>> world = World(
    ...     [HumanSpec(1, start=(6.0, -4.0), goal=(6.0, 4.0), preferred_speed_mps=1.0)],
    ...     robot_start=(0.0, 0.0),
    ...     robot_goal=(12.0, 0.0),
    ... )
    >>> observation = world.reset(seed=0)
    >>> while not (world.terminated or world.truncated):
    ...     result = world.step(Command(speed=0.6))
    >>> record = world.episode()
    >>> bool(record.reached_goal), record.human_position.shape[1]
    (True, 1)
    """

    def __init__(
        self,
        humans: Sequence[HumanSpec],
        *,
        robot_start: object,
        robot_goal: object,
        robot_heading: float | None = None,
        robot_initial_speed_mps: float = 0.0,
        world: WorldConfig = WorldConfig(),
        human_config: HumanConfig = HumanConfig(),
        robot_config: RobotConfig = RobotConfig(),
        shadow: bool = True,
        record: bool = True,
        tracking_noise_m: float = 0.0,
        obstacles: Map | None = None,
        sensor: SensorConfig | None = None,
    ) -> None:
        self.humans: tuple[HumanSpec, ...] = tuple(humans)
        for spec in self.humans:
            if not isinstance(spec, HumanSpec):
                raise SimulationError(f"humans must be HumanSpec, got {type(spec).__name__}")
        ids = [spec.human_id for spec in self.humans]
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        if duplicates:
            raise SimulationError(f"duplicate human ids {duplicates}")
        self.robot_start = finite_point(robot_start, "robot_start")
        self.robot_goal = finite_point(robot_goal, "robot_goal")
        # Every observation shares these two arrays: nobody may change them.
        self.robot_start.setflags(write=False)
        self.robot_goal.setflags(write=False)
        to_goal = self.robot_goal - self.robot_start
        if float(np.hypot(to_goal[0], to_goal[1])) == 0.0:
            raise SimulationError(f"robot_start equals robot_goal {self.robot_start.tolist()}")
        if robot_heading is None:
            robot_heading = math.atan2(to_goal[1], to_goal[0])
        if not math.isfinite(robot_heading):
            raise SimulationError(f"robot_heading must be finite, got {robot_heading}")
        speed = float(robot_initial_speed_mps)
        if not (math.isfinite(speed) and 0.0 <= speed <= robot_config.max_speed_mps):
            raise SimulationError(
                "robot_initial_speed_mps must be in [0, robot max_speed_mps "
                f"{robot_config.max_speed_mps}], got {speed}"
            )
        noise = float(tracking_noise_m)
        if not (math.isfinite(noise) and noise >= 0.0):
            raise SimulationError(f"tracking_noise_m must be >= 0, got {noise}")
        if sensor is not None and noise != 0.0:
            raise SimulationError(
                "tracking_noise_m is the ideal sensor's noise; with a sensor given, set its "
                f"noise_sigma_m instead (got tracking_noise_m {noise})"
            )
        self.robot_heading0 = float(robot_heading)
        self.robot_speed0 = speed
        self.config = world
        self.human_config = human_config
        self.robot_config = robot_config
        self.shadow_enabled = shadow
        self.record_enabled = record
        self.tracking_noise_m = noise
        self.robot_model: UnicycleModel | OmniModel = make_robot_model(robot_config)
        self.human_ids: tuple[int, ...] = tuple(ids)

        self.obstacles = Map() if obstacles is None else obstacles
        self._check_clear_of_obstacles(robot_config.radius_m, human_config.radius_m)
        crowd_forces: tuple[Force, ...] = (
            GoalForce.from_config(human_config),
            HumanRepulsion.from_config(human_config),
        )
        if not self.obstacles.is_empty:
            # Only with a map: without one the forces, and so every sum, are today's exactly.
            crowd_forces += (WallRepulsion.helbing_molnar(self.obstacles, human_config),)
        robot_force = RobotRepulsion.from_config(human_config, world.delta_th_m)
        self._crowd = Crowd(
            self.humans,
            human_config,
            (*crowd_forces, robot_force),
            world.dt_s,
            obstacles=self.obstacles,
        )
        self._shadow = Crowd(
            self.humans, human_config, crowd_forces, world.dt_s, obstacles=self.obstacles
        )
        #: The sensor and its tracker.
        self.sensor: SensorConfig = (
            sensor if sensor is not None else SensorConfig(noise_sigma_m=noise)
        )
        self._perception = Perception(
            self.sensor,
            human_ids=self.human_ids,
            world=world,
            human_radius_m=human_config.radius_m,
            obstacles=self.obstacles,
        )
        # Truth and tracks at every row (scored by interpnav.metrics.tracking), non-ideal only.
        self._scoring: list[tuple[IntArray, FloatArray, IntArray, FloatArray]] = []
        self._max_steps = math.ceil(world.time_limit_s / world.dt_s - 1e-9)
        self._rng: np.random.Generator | None = None
        self._step = -1  # no episode yet
        self._done = False
        self._robot: RobotState | None = None
        self._inside: BoolArray = np.zeros(len(self.humans), dtype=np.bool_)
        self._events: list[InterferenceEvent] = []
        self._wall_contacts: list[WallContact] = []
        self._in_wall_contact = False
        self._terminated = False
        self._truncated = False

    def _check_clear_of_obstacles(self, robot_radius_m: float, human_radius_m: float) -> None:
        if self.obstacles.is_empty:
            return
        try:
            self.obstacles.check_disc(self.robot_start, robot_radius_m, "robot_start")
            self.obstacles.check_disc(self.robot_goal, robot_radius_m, "robot_goal")
            for spec in self.humans:
                self.obstacles.check_disc(
                    spec.start, human_radius_m, f"human {spec.human_id}: start"
                )
        except MapError as error:
            raise SimulationError(str(error)) from None

    # ------------------------------------------------------------------ episode control

    def reset(self, seed: int | None = None) -> Observation:
        """Start a new episode.

        Parameters
        ----------
        seed : int or None
            Seed of the world's generator; ``None`` keeps the current generator (fresh
            entropy on the very first reset), as Gymnasium does.

        Returns
        -------
        Observation
            What the robot senses at time 0.
        """
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        heading = self.robot_heading0
        self._robot = RobotState(
            position=self.robot_start.copy(),
            heading=heading,
            velocity=self.robot_speed0 * np.array([math.cos(heading), math.sin(heading)]),
            omega=0.0,
        )
        self._crowd.reset(self._robot.position)
        if self.shadow_enabled:
            self._shadow.reset(self._robot.position)
        self._perception.reset()
        self._scoring = []
        self._step = 0
        self._done = False
        self._inside[:] = False
        self._events = []
        self._wall_contacts = []
        self._in_wall_contact = False
        self._allocate_record()
        self._sense()
        new_events = self._detect_interference()
        self._detect_wall_contact()
        self._terminated = self._at_goal()
        self._truncated = False
        self._record_row()
        self._events.extend(new_events)
        return self.observe()

    def step(self, command: Command) -> StepResult:
        """Advance the world by one step ``dt`` under ``command`` and observe.

        Raises
        ------
        SimulationError
            Before :meth:`reset`, after the episode ended, or for a command that is not a
            :class:`~interpnav.types.Command`.
        """
        events = self.advance(command)
        return StepResult(
            observation=self.observe(),
            terminated=self._terminated,
            truncated=self._truncated,
            events=events,
        )

    def advance(self, command: Command) -> tuple[InterferenceEvent, ...]:
        """:meth:`step` without building the observation (for data generation loops).

        Returns
        -------
        tuple of InterferenceEvent
            The interference events of this step; see :attr:`terminated`, :attr:`truncated`
            and :meth:`observe` for the rest.
        """
        if self._robot is None or self._rng is None:
            raise SimulationError("call reset() before step()")
        if self._done:
            raise SimulationError(
                f"the episode ended at step {self._step} (terminated={self._terminated}, "
                f"truncated={self._truncated}); call reset()"
            )
        if not isinstance(command, Command):
            raise SimulationError(f"command must be a Command, got {type(command).__name__}")
        robot_before = self._robot.position
        self._robot = self.robot_model.step(self._robot, command, self.config.dt_s)
        if not self.obstacles.is_empty:
            self._robot = self._stop_at_obstacles(robot_before, self._robot)
        # The crowd reacts to where the robot was at the start of the step (explicit Euler of
        # the joint system), and only for the people inside delta_th at that moment.
        self._crowd.step(self._step, robot_before, self._robot.position)
        if self.shadow_enabled:
            self._shadow.step(self._step, None, self._robot.position)
        self._step += 1
        self._sense()
        events = self._detect_interference()
        self._events.extend(events)
        self._detect_wall_contact()
        self._terminated = self._at_goal()
        self._truncated = self._step >= self._max_steps
        self._done = self._terminated or self._truncated
        self._record_row()
        return tuple(events)

    # ------------------------------------------------------------------ state

    @property
    def rng(self) -> np.random.Generator:
        """The episode's generator (for scene code that needs draws from the same stream)."""
        if self._rng is None:
            raise SimulationError("call reset() first")
        return self._rng

    @property
    def terminated(self) -> bool:
        """The robot is within its goal tolerance (the episode is over)."""
        return self._terminated

    @property
    def truncated(self) -> bool:
        """The time limit is reached (the episode is over)."""
        return self._truncated

    @property
    def step_index(self) -> int:
        """Number of steps taken in this episode."""
        return self._step

    @property
    def time_s(self) -> float:
        """Simulation time, s (``step_index * dt``, never accumulated)."""
        return self._step * self.config.dt_s

    @property
    def wall_contacts(self) -> tuple[WallContact, ...]:
        """Every entry of the robot into contact with an obstacle this episode, in order."""
        return tuple(self._wall_contacts)

    @property
    def robot(self) -> RobotState:
        """The robot's current state."""
        if self._robot is None:
            raise SimulationError("call reset() first")
        return self._robot

    @property
    def human_positions(self) -> FloatArray:
        """True positions of the people, shape (H, 2), m; NaN for those not in the scene."""
        return np.where(self._crowd.present[:, None], self._crowd.position, np.nan)

    @property
    def intended_positions(self) -> FloatArray:
        """Positions in the shadow world, shape (H, 2), m; NaN where absent or no shadow."""
        if not self.shadow_enabled:
            return np.full((len(self.humans), 2), np.nan)
        return np.where(self._shadow.present[:, None], self._shadow.position, np.nan)

    def crowd_copy(self) -> Crowd:
        """A copy of the people's state now (robot world), to step on independently.

        Its :meth:`~interpnav.sim.crowd.Crowd.step` with ``robot_position=None`` walks the
        people on as if the robot vanished at this instant (a forked encounter's robot-free
        continuation).
        """
        if self._robot is None:
            raise SimulationError("call reset() first")
        return self._crowd.copy()

    @property
    def perception(self) -> Perception:
        """The sensor and its tracker (what :meth:`observe` reports comes from it)."""
        return self._perception

    def detected_ids(self) -> tuple[int, ...]:
        """Ids of the people the sensor's measurement of this step detects within sensing range.

        The truth behind the tracks (benchmark only: the ``oracle-visible`` planner reads it,
        through :attr:`~interpnav.types.Observation.detected_ids`): the measurement taken now,
        delivered or not, and the people's true positions within ``sensing_range_m``. Under
        the ideal sensor, everyone :meth:`observe` reports.
        """
        robot = self.robot
        crowd = self._crowd
        offset = crowd.position - robot.position
        near = crowd.present & (np.hypot(offset[:, 0], offset[:, 1]) <= self.config.sensing_range_m)
        detected = near & self._perception.detected_now()
        return tuple(self.human_ids[i] for i in detected.nonzero()[0])

    def scoring_frames(self) -> tuple[tuple[IntArray, FloatArray, IntArray, FloatArray], ...]:
        """Truth and tracks at every row so far, for :class:`interpnav.metrics.tracking.MotFrame`.

        Returns
        -------
        tuple of (truth_ids, truth_position, track_ids, track_position)
            One per recorded row (:meth:`Perception.scoring_frame`); empty under the ideal
            sensor (its tracks are the people themselves) or with ``record=False``.
        """
        return tuple(self._scoring)

    def tracked(self) -> tuple[BoolArray, FloatArray, FloatArray]:
        """What :meth:`observe` reports of the people, as arrays, without building objects.

        Returns
        -------
        visible : bool array of shape (H,)
            In the scene and within sensing range.
        position, velocity : arrays of shape (H, 2)
            The tracker's latest position (m) and velocity estimate (m/s) of everyone
            (meaningful where ``visible``), fresh copies.

        Raises
        ------
        SimulationError
            Under a sensor that is not ideal: its tracks are not people (use :meth:`observe`).
        """
        if not self.sensor.is_ideal:
            raise SimulationError(
                f"tracked() reports people, and the {self.sensor.profile!r} sensor's tracks are "
                "not people: use observe()"
            )
        robot = self.robot
        crowd = self._crowd
        offset = crowd.position - robot.position
        visible = crowd.present & (
            np.hypot(offset[:, 0], offset[:, 1]) <= self.config.sensing_range_m
        )
        tracker = self._perception.person_tracker
        return visible, tracker.latest().copy(), tracker.velocity().copy()

    def observe(self) -> Observation:
        """What the robot senses now: the tracked people within sensing range.

        Under the ideal sensor, the people present within ``sensing_range_m`` under their own
        ids; under any other, the tracker's confirmed tracks whose estimate is within it,
        under track ids, with :attr:`~interpnav.types.Observation.detected_ids` the truth of
        :meth:`detected_ids` (for the oracles only).
        and :attr:`~interpnav.types.Observation.scan` the scan delivered at this step.
        """
        robot = self.robot
        return Observation(
            time=self.time_s,
            robot=robot,
            humans=self._perception.observe(robot),
            start=self.robot_start,
            goal=self.robot_goal,
            detected_ids=None if self.sensor.is_ideal else self.detected_ids(),
            scan=self._perception.delivered_scan(),
        )

    def episode(self) -> EpisodeRecord:
        """The recorded episode so far (rows 0 .. step_index).

        Raises
        ------
        SimulationError
            When the world was made with ``record=False`` or never reset.
        """
        if not self.record_enabled:
            raise SimulationError("this world was made with record=False")
        if self._robot is None:
            raise SimulationError("call reset() first")
        rows = self._step + 1
        return EpisodeRecord(
            dt_s=self.config.dt_s,
            delta_th_m=self.config.delta_th_m,
            times=np.arange(rows, dtype=np.float64) * self.config.dt_s,
            robot_position=self._rec_robot_position[:rows].copy(),
            robot_heading=self._rec_robot_heading[:rows].copy(),
            robot_velocity=self._rec_robot_velocity[:rows].copy(),
            human_ids=np.array(self.human_ids, dtype=np.int64),
            human_position=_nan_where_absent(
                self._rec_human_position[:rows], self._rec_human_present[:rows]
            ),
            human_velocity=_nan_where_absent(
                self._rec_human_velocity[:rows], self._rec_human_present[:rows]
            ),
            intended_position=_nan_where_absent(
                self._rec_intended_position[:rows], self._rec_intended_present[:rows]
            ),
            events=tuple(self._events),
            robot_goal=self.robot_goal.copy(),
            reached_goal=self._terminated,
            terminated=self._terminated,
            truncated=self._truncated,
        )

    # ------------------------------------------------------------------ internals

    def _sense(self) -> None:
        """The sensor measures the people now and the tracker takes what it delivers."""
        assert self._rng is not None and self._robot is not None
        crowd = self._crowd
        self._perception.update(self.time_s, self._robot, crowd.position, crowd.present, self._rng)
        if self.record_enabled and not self.sensor.is_ideal:
            self._scoring.append(self._perception.scoring_frame(self.time_s, self._robot))

    def _at_goal(self) -> bool:
        offset = self.robot.position - self.robot_goal
        return math.hypot(float(offset[0]), float(offset[1])) <= self.config.goal_tolerance_m

    def _stop_at_obstacles(self, before: FloatArray, after: RobotState) -> RobotState:
        """The robot's new state with its step cut where its disc first touches an obstacle."""
        position, blocked = clip_steps(
            self.obstacles,
            before[None, :],
            after.position[None, :],
            self.robot_config.radius_m,
            slide=False,
        )
        if not blocked[0]:
            return after
        # It bumped into the obstacle and stands there: no velocity, the turn it made kept.
        return RobotState(
            position=position[0], heading=after.heading, velocity=np.zeros(2), omega=after.omega
        )

    def _detect_wall_contact(self) -> None:
        if self.obstacles.is_empty:
            return
        near = self.obstacles.nearest(self.robot.position)
        clearance = float(near.signed_distance_m[0]) - self.robot_config.radius_m
        touching = clearance < WALL_CONTACT_TOLERANCE_M
        if touching and not self._in_wall_contact:
            self._wall_contacts.append(
                WallContact(step=self._step, time_s=self.time_s, obstacle=int(near.obstacle[0]))
            )
        self._in_wall_contact = touching

    def _detect_interference(self) -> list[InterferenceEvent]:
        crowd = self._crowd
        # The same distance formula as RobotRepulsion, so force and event agree exactly.
        offset = crowd.position - self.robot.position
        distance = np.hypot(offset[:, 0], offset[:, 1])
        inside = crowd.present & (distance < self.config.delta_th_m)
        rising = (inside & ~self._inside).nonzero()[0]
        self._inside = inside
        return [
            InterferenceEvent(
                human_id=self.human_ids[i],
                step=self._step,
                time_s=self.time_s,
                distance_m=float(distance[i]),
            )
            for i in rising
        ]

    def _allocate_record(self) -> None:
        rows = self._max_steps + 1 if self.record_enabled else 0
        n = len(self.humans)
        self._rec_robot_position = np.zeros((rows, 2))
        self._rec_robot_heading = np.zeros(rows)
        self._rec_robot_velocity = np.zeros((rows, 2))
        # Raw states and presence masks; episode() writes the NaNs once instead of per step.
        self._rec_human_position = np.zeros((rows, n, 2))
        self._rec_human_velocity = np.zeros((rows, n, 2))
        self._rec_human_present = np.zeros((rows, n), dtype=np.bool_)
        self._rec_intended_position = np.zeros((rows, n, 2))
        self._rec_intended_present = np.zeros((rows, n), dtype=np.bool_)

    def _record_row(self) -> None:
        if not self.record_enabled:
            return
        k = self._step
        robot = self.robot
        self._rec_robot_position[k] = robot.position
        self._rec_robot_heading[k] = robot.heading
        self._rec_robot_velocity[k] = robot.velocity
        self._rec_human_position[k] = self._crowd.position
        self._rec_human_velocity[k] = self._crowd.velocity
        self._rec_human_present[k] = self._crowd.present
        if self.shadow_enabled:
            self._rec_intended_position[k] = self._shadow.position
            self._rec_intended_present[k] = self._shadow.present
