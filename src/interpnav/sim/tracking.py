"""A multi-target people tracker that knows only what it detected.

Tracks are born from detections nobody claimed, *tentative* until they have
``confirm_hits`` detections within their first ``confirm_window`` frames (a tentative track
that cannot get there is dropped), then *confirmed*; a track unseen for longer than
``drop_after_s`` is dropped. While unseen a track coasts at constant velocity and its
covariance grows; a person who reappears farther than the gate from their coasting track is
born again under a new id, and two people passing close can swap tracks: identity switches and
lost tracks happen here as on a robot. :mod:`interpnav.metrics.tracking` scores them.

Association: the Hungarian algorithm (:func:`scipy.optimize.linear_sum_assignment`, exact and
in scipy already) on the Euclidean distances between the tracks' predicted positions and the
detections, pairs farther than ``gate_m`` forbidden. Filtering: a constant-velocity Kalman
filter per track, state ``(x, y, vx, vy)``, white-noise acceleration of
``acceleration_sigma_mps2``, measurement noise the sensor's ``noise_sigma_m`` (at least
``MEASUREMENT_SIGMA_FLOOR_M``). It is a dozen lines of numpy rather than filterpy's
``KalmanFilter``: filterpy's last release is of 2018, it would be one more dependency for the
lock, and its generic filter is slower per small matrix than the closed forms written here.

The defaults (:class:`~interpnav.config.TrackerConfig`) follow the SPENCER tracker.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from interpnav.config import TrackerConfig
from interpnav.types import FloatArray, IntArray, InterpnavError, TrackedHuman

__all__ = ["MEASUREMENT_SIGMA_FLOOR_M", "MultiTargetTracker", "Track"]

#: Least measurement noise the filter assumes, m: an exact sensor would make it singular.
MEASUREMENT_SIGMA_FLOOR_M = 0.01
#: Slack of the time comparisons, s (times are multiples of dt, computed, not accumulated).
_TIME_SLACK_S = 1e-9
#: Cost of a forbidden pair: finite, as linear_sum_assignment requires, and beyond any gate.
_FORBIDDEN = 1e9


@dataclass(frozen=True, eq=False)
class Track:
    """One track as the tracker reports it, at the time of its last frame.

    Parameters
    ----------
    track_id : int
        The track's identity, unique within an episode (never reused).
    time_s : float
        The stamp of the frame the estimate is for, s.
    position : array of shape (2,)
        Estimated position, m.
    velocity : array of shape (2,)
        Estimated velocity, m/s.
    covariance : array of shape (4, 4)
        Covariance of ``(x, y, vx, vy)``, m^2, m^2/s and m^2/s^2.
    age_s : float
        Time since the track was born, s.
    unseen_s : float
        Time since its last detection, s (0 when detected in the last frame).
    hits : int
        Detections it was given.
    confirmed : bool
        Whether it has been confirmed.
    history : array of shape (k, 2)
        Its estimated positions at its last k frames, oldest first, m.
    history_times : array of shape (k,)
        The stamps of those frames, s.
    """

    track_id: int
    time_s: float
    position: FloatArray
    velocity: FloatArray
    covariance: FloatArray
    age_s: float
    unseen_s: float
    hits: int
    confirmed: bool
    history: FloatArray
    history_times: FloatArray

    @property
    def position_variance_m2(self) -> float:
        """Trace of the position block of the covariance, m^2."""
        return float(self.covariance[0, 0] + self.covariance[1, 1])

    def position_at(self, time_s: float) -> FloatArray:
        """The position extrapolated at constant velocity to ``time_s`` (s), shape (2,), m.

        What compensates the sensor's latency: tracks are estimated at their frame's stamp.
        """
        return np.asarray(self.position + (time_s - self.time_s) * self.velocity, dtype=np.float64)

    def to_tracked_human(self) -> TrackedHuman:
        """The track as a :class:`~interpnav.types.TrackedHuman` (its id the track's)."""
        return TrackedHuman(
            human_id=self.track_id,
            position=self.position.copy(),
            velocity=self.velocity.copy(),
            history=self.history.copy(),
            history_times=self.history_times.copy(),
        )


class _State:
    """A track's mutable filter state."""

    __slots__ = ("born_s", "confirmed", "frames", "history", "hits", "p", "seen_s", "track_id", "x")

    def __init__(
        self, track_id: int, x: FloatArray, p: FloatArray, time_s: float, history_length: int
    ) -> None:
        self.track_id = track_id
        self.x = x
        self.p = p
        self.born_s = time_s
        self.seen_s = time_s
        self.hits = 1
        self.frames = 1
        self.confirmed = False
        self.history: deque[tuple[float, float, float]] = deque(maxlen=history_length)


class MultiTargetTracker:
    """Tracks from detections alone.

    Parameters
    ----------
    config : TrackerConfig
        Confirmation, dropping, gate and motion model.
    measurement_sigma_m : float
        The sensor's position noise per axis, m.
    history_length : int
        Positions kept per track (``world.history_length``), >= 1.

    Examples
    --------
    >>> tracker = MultiTargetTracker(TrackerConfig(confirm_hits=2), measurement_sigma_m=0.05)
    >>> for k in range(3):
    ...     tracker.update(0.1 * k, np.array([[1.0 + 0.1 * k, 0.0]]))
    >>> [(t.track_id, t.confirmed, round(float(t.velocity[0]), 1)) for t in tracker.confirmed()]
    [(0, True, 0.9)]
    """

    def __init__(
        self, config: TrackerConfig, *, measurement_sigma_m: float, history_length: int = 5
    ) -> None:
        if not (math.isfinite(measurement_sigma_m) and measurement_sigma_m >= 0.0):
            raise InterpnavError(f"measurement_sigma_m must be >= 0, got {measurement_sigma_m}")
        if history_length < 1:
            raise InterpnavError(f"history_length must be >= 1, got {history_length}")
        self.config = config
        self.measurement_sigma_m = float(measurement_sigma_m)
        self.history_length = history_length
        sigma = max(self.measurement_sigma_m, MEASUREMENT_SIGMA_FLOOR_M)
        self._r: FloatArray = np.eye(2) * sigma * sigma
        self._tracks: list[_State] = []
        self._next_id = 0
        self._time_s = -math.inf
        self.last_assignment: IntArray = np.zeros(0, dtype=np.int64)

    def reset(self) -> None:
        """Forget every track; ids start again at 0."""
        self._tracks = []
        self._next_id = 0
        self._time_s = -math.inf
        self.last_assignment = np.zeros(0, dtype=np.int64)

    @property
    def time_s(self) -> float:
        """Stamp of the last frame, s (``-inf`` before the first)."""
        return self._time_s

    def _predict(self, state: _State, dt: float) -> None:
        if dt <= 0.0:
            return
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q = self.config.acceleration_sigma_mps2**2
        # Piecewise-constant white acceleration (Bar-Shalom): per axis [[dt^4/4, dt^3/2],
        # [dt^3/2, dt^2]] q.
        qa, qb, qc = dt**4 / 4.0 * q, dt**3 / 2.0 * q, dt * dt * q
        noise = np.array(
            [[qa, 0.0, qb, 0.0], [0.0, qa, 0.0, qb], [qb, 0.0, qc, 0.0], [0.0, qb, 0.0, qc]]
        )
        state.x = f @ state.x
        state.p = f @ state.p @ f.T + noise

    def _correct(self, state: _State, z: FloatArray) -> None:
        innovation = z - state.x[:2]
        s = state.p[:2, :2] + self._r
        gain = state.p[:, :2] @ np.linalg.inv(s)  # (4, 2)
        state.x = state.x + gain @ innovation
        # Joseph form: stays symmetric and positive definite in floating point.
        h = np.zeros((2, 4))
        h[0, 0] = h[1, 1] = 1.0
        i_kh = np.eye(4) - gain @ h
        state.p = i_kh @ state.p @ i_kh.T + gain @ self._r @ gain.T

    def update(self, time_s: float, detections: FloatArray) -> None:
        """Take one frame of detections stamped ``time_s``.

        Parameters
        ----------
        time_s : float
            The frame's stamp, s, later than the previous frame's.
        detections : array of shape (n, 2)
            Detected positions, m (people and false positives alike: the tracker cannot
            tell them apart).

        Raises
        ------
        InterpnavError
            For a frame not later than the previous one, or detections not of shape (n, 2).
        """
        z = np.asarray(detections, dtype=np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(z)):
            raise InterpnavError("detections must be finite")
        if not time_s > self._time_s:
            raise InterpnavError(
                f"frame stamped {time_s} s is not later than the last one, {self._time_s} s"
            )
        config = self.config
        for state in self._tracks:
            self._predict(state, time_s - self._time_s)
        self._time_s = float(time_s)

        assignment = np.full(len(z), -1, dtype=np.int64)
        if self._tracks and len(z):
            predicted = np.array([state.x[:2] for state in self._tracks])
            gap = predicted[:, None, :] - z[None, :, :]
            cost = np.hypot(gap[..., 0], gap[..., 1])
            rows, cols = linear_sum_assignment(np.where(cost <= config.gate_m, cost, _FORBIDDEN))
            for row, col in zip(rows, cols, strict=True):
                if cost[row, col] <= config.gate_m:
                    state = self._tracks[row]
                    self._correct(state, z[col])
                    state.hits += 1
                    state.seen_s = self._time_s
                    assignment[col] = state.track_id
        for state in self._tracks:
            state.frames += 1
        sigma_v = config.initial_speed_sigma_mps
        for col in (assignment == -1).nonzero()[0]:
            p = np.diag([self._r[0, 0], self._r[1, 1], sigma_v * sigma_v, sigma_v * sigma_v])
            x = np.array([z[col, 0], z[col, 1], 0.0, 0.0])
            self._tracks.append(_State(self._next_id, x, p, self._time_s, self.history_length))
            assignment[col] = self._next_id
            self._next_id += 1
        self.last_assignment = assignment

        kept = []
        for state in self._tracks:
            if not state.confirmed and state.hits >= config.confirm_hits:
                state.confirmed = True
            if not state.confirmed and state.frames >= config.confirm_window:
                continue  # it had its window and did not make it
            if self._time_s - state.seen_s > config.drop_after_s + _TIME_SLACK_S:
                continue
            state.history.append((self._time_s, float(state.x[0]), float(state.x[1])))
            kept.append(state)
        self._tracks = kept

    def _report(self, state: _State) -> Track:
        rows = np.array(state.history, dtype=np.float64).reshape(-1, 3)
        return Track(
            track_id=state.track_id,
            time_s=self._time_s,
            position=state.x[:2].copy(),
            velocity=state.x[2:].copy(),
            covariance=state.p.copy(),
            age_s=self._time_s - state.born_s,
            unseen_s=self._time_s - state.seen_s,
            hits=state.hits,
            confirmed=state.confirmed,
            history=rows[:, 1:],
            history_times=rows[:, 0],
        )

    def tracks(self) -> tuple[Track, ...]:
        """Every live track, tentative ones included, in order of birth."""
        return tuple(self._report(state) for state in self._tracks)

    def confirmed(self) -> tuple[Track, ...]:
        """The confirmed tracks (what a planner is given), in order of birth."""
        return tuple(self._report(state) for state in self._tracks if state.confirmed)
