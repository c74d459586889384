"""What the robot knows of the people: a sensor and a tracker, as the world will own them.

:class:`Perception` is the piece :class:`~interpnav.sim.world.World` calls instead of its
:class:`~interpnav.sim.tracker.Tracker`: :meth:`Perception.update` once per step (reset
included) with the true people, :meth:`Perception.observe` for the planner's tracked people.

* An ideal configuration (:attr:`~interpnav.config.SensorConfig.is_ideal`) keeps today's path
  exactly: the sensor's noisy measurement of everyone feeds a noise-free ``Tracker``, and
  :meth:`~Perception.observe` reports the people present within ``world.sensing_range_m`` of
  the robot (by their true positions) under their own ids, with the tracker's history and
  velocity, exactly as ``World.observe`` does (tested bit for bit).
* Any other configuration: each delivered frame's detections (people and false positives,
  unlabelled) feed a :class:`~interpnav.sim.tracking.MultiTargetTracker`, and
  :meth:`~Perception.observe` reports its confirmed tracks whose estimated position is within
  ``world.sensing_range_m``, under track ids, as of the last delivered frame's stamp (a
  planner that wants them at the current time extrapolates with their velocity).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from interpnav.config import SensorConfig, WorldConfig
from interpnav.geometry import Map
from interpnav.sim.sensor import Sensor, SensorFrame
from interpnav.sim.tracker import Tracker
from interpnav.sim.tracking import MultiTargetTracker, Track
from interpnav.types import (
    BoolArray,
    FloatArray,
    IntArray,
    InterpnavError,
    RobotState,
    Scan,
    TrackedHuman,
)

__all__ = ["Perception"]


class Perception:
    """A sensor and a tracker for one scene.

    Parameters
    ----------
    config : SensorConfig
        The sensor (and its tracker).
    human_ids : sequence of int
        Ids of the scene's people, in the world's order (reported by the ideal path).
    world : WorldConfig
        ``dt_s``, ``sensing_range_m`` and ``history_length``.
    human_radius_m : float
        A person's radius, m (occlusion).
    obstacles : Map or None
        Walls that hide people under occlusion.
    """

    def __init__(
        self,
        config: SensorConfig,
        *,
        human_ids: Sequence[int],
        world: WorldConfig,
        human_radius_m: float,
        obstacles: Map | None = None,
    ) -> None:
        self.config = config
        self.human_ids = tuple(int(i) for i in human_ids)
        self.world = world
        n = len(self.human_ids)
        self.sensor = Sensor(
            config, n_humans=n, dt_s=world.dt_s, human_radius_m=human_radius_m, obstacles=obstacles
        )
        self.ideal = config.is_ideal
        # The ideal path: the sensor draws the noise, so the tracker must not draw it again.
        #: The ideal path's tracker, by person (what ``World.tracked`` reads today).
        self.person_tracker = Tracker(n, world.history_length, 0.0)
        self.tracker = MultiTargetTracker(
            config.tracker,
            measurement_sigma_m=config.noise_sigma_m,
            history_length=world.history_length,
        )
        self._position: FloatArray = np.zeros((n, 2))
        self._present: BoolArray = np.zeros(n, dtype=np.bool_)
        self.frames: tuple[SensorFrame, ...] = ()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.sensor.reset()
        self.person_tracker.reset()
        self.tracker.reset()
        self._position[:] = 0.0
        self._present[:] = False
        self.frames = ()

    def update(
        self,
        time_s: float,
        robot: RobotState,
        position: FloatArray,
        present: BoolArray,
        rng: np.random.Generator,
    ) -> tuple[SensorFrame, ...]:
        """Sense the people at ``time_s`` and track what is delivered.

        Parameters
        ----------
        time_s : float
            The step's time, s.
        robot : RobotState
            The robot now.
        position : array of shape (H, 2)
            True positions of the people, m.
        present : bool array of shape (H,)
            Who is in the scene.
        rng : numpy.random.Generator
            The world's generator (the ideal path draws from it exactly what the old tracker
            drew).

        Returns
        -------
        tuple of SensorFrame
            The frames delivered at this step (also kept as :attr:`frames`).
        """
        position = np.asarray(position, dtype=np.float64)
        present = np.asarray(present, dtype=np.bool_)
        if present.shape != (len(self.human_ids),):
            raise InterpnavError(
                f"present must have shape ({len(self.human_ids)},), got {present.shape}"
            )
        frames = self.sensor.measure(time_s, robot, position, present, rng)
        self._position = position.copy()
        self._present = present.copy()
        if self.ideal:
            (frame,) = frames  # no latency: exactly one frame, taken now
            self.person_tracker.update(frame.time_s, frame.measured, present, rng)
        else:
            for frame in frames:
                self.tracker.update(frame.time_s, frame.detections()[0])
        self.frames = frames
        return frames

    def delivered_scan(self) -> Scan | None:
        """The newest scan delivered at the last :meth:`update` (None: none, or ideal)."""
        for frame in reversed(self.frames):
            if frame.scan is not None:
                return frame.scan
        return None

    def detected_now(self) -> BoolArray:
        """Who the measurement taken at the last step detects, shape (H,) (delivered or not)."""
        taken = self.sensor.last_taken
        if taken is None:
            return np.zeros(len(self.human_ids), dtype=np.bool_)
        return taken.detected.copy()

    def confirmed_tracks(self, robot: RobotState) -> tuple[Track, ...]:
        """The tracker's confirmed tracks within the sensing range (non-ideal path)."""
        tracks = []
        for track in self.tracker.confirmed():
            offset = track.position - robot.position
            if float(np.hypot(offset[0], offset[1])) <= self.world.sensing_range_m:
                tracks.append(track)
        return tuple(tracks)

    def scoring_frame(
        self, time_s: float, robot: RobotState
    ) -> tuple[IntArray, FloatArray, IntArray, FloatArray]:
        """The truth and the tracks now, for :class:`interpnav.metrics.tracking.MotFrame`.

        The truth: the people present within the sensing range of the robot at the last
        :meth:`update`, by their ids and true positions; the tracks: the confirmed tracks within
        it, extrapolated to ``time_s`` (the latency compensated), by track id. On the ideal path
        the tracks are the people's own (:meth:`observe`).

        Returns
        -------
        truth_ids : int array of shape (g,)
        truth_position : array of shape (g, 2), m
        track_ids : int array of shape (h,)
        track_position : array of shape (h, 2), m
        """
        offset = self._position - robot.position
        near = self._present & (np.hypot(offset[:, 0], offset[:, 1]) <= self.world.sensing_range_m)
        truth_ids = np.array(self.human_ids, dtype=np.int64)[near]
        truth_position = self._position[near].copy()
        if self.ideal:
            humans = self.observe(robot)
            track_ids = np.array([h.human_id for h in humans], dtype=np.int64)
            track_position = np.array([h.position for h in humans]).reshape(-1, 2)
        else:
            tracks = self.confirmed_tracks(robot)
            track_ids = np.array([t.track_id for t in tracks], dtype=np.int64)
            track_position = np.array([t.position_at(time_s) for t in tracks]).reshape(-1, 2)
        return truth_ids, truth_position, track_ids, track_position

    def observe(self, robot: RobotState) -> tuple[TrackedHuman, ...]:
        """The people as the planner is given them now.

        Parameters
        ----------
        robot : RobotState
            The robot now.

        Returns
        -------
        tuple of TrackedHuman
            Ideal path: the present people within the sensing range under their ids, as
            ``World.observe`` gives them today; otherwise the confirmed tracks within it,
            under track ids.
        """
        if not self.ideal:
            return tuple(track.to_tracked_human() for track in self.confirmed_tracks(robot))
        offset = self._position - robot.position
        visible = self._present & (
            np.hypot(offset[:, 0], offset[:, 1]) <= self.world.sensing_range_m
        )
        if not visible.any():
            return ()
        tracker = self.person_tracker
        velocity = tracker.velocity()
        latest = tracker.latest()
        humans = []
        for i in visible.nonzero()[0]:
            history, times = tracker.track(int(i))
            humans.append(
                TrackedHuman(
                    human_id=self.human_ids[i],
                    position=latest[i].copy(),
                    velocity=velocity[i],
                    history=history,
                    history_times=times,
                )
            )
        return tuple(humans)
