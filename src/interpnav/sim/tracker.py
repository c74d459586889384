"""The robot's people tracker: a short position history per person and a velocity estimate.

Every person in the scene is measured at every step, in sensing range or not, so that a
person entering the sensing range already has a history and a velocity (a tracker that keeps
tracks alive beyond the range it reports). A track starts when the person appears and ends
when they leave. Measurements are the true positions plus isotropic Gaussian noise of
standard deviation ``noise_m``; the noise of all people is drawn at every step, present or
not, so that the random stream never depends on who happens to be in the scene.

Velocity: the least-squares slope of the last three measured positions against their times
(for equally spaced times, ``(p_k - p_{k-2}) / (t_k - t_{k-2})``), the plain difference for a
track of two positions, zero for a track of one.
"""

from __future__ import annotations

import numpy as np

from interpnav.types import BoolArray, FloatArray, IntArray

__all__ = ["Tracker"]

#: Positions used by the velocity estimate, steps.
VELOCITY_WINDOW = 3


class Tracker:
    """Ring buffers of measured positions for ``n_humans`` people.

    Parameters
    ----------
    n_humans : int
        Number of people of the scene.
    history_length : int
        Positions kept per track, >= 2.
    noise_m : float
        Standard deviation of the measurement noise per axis, m.
    """

    def __init__(self, n_humans: int, history_length: int, noise_m: float) -> None:
        self.noise_m = noise_m
        self.length = history_length
        # A ring buffer: slot ``head - 1`` (mod length) holds the latest measurement.
        self._history: FloatArray = np.zeros((history_length, n_humans, 2))
        self._times: FloatArray = np.zeros(history_length)
        self._head = 0
        self._order = list(range(history_length))
        self.count: IntArray = np.zeros(n_humans, dtype=np.int64)

    def reset(self) -> None:
        """Forget every track."""
        self._history[:] = 0.0
        self._times[:] = 0.0
        self._head = 0
        self._order = list(range(self.length))
        self.count[:] = 0

    def update(
        self,
        time_s: float,
        position: FloatArray,
        present: BoolArray,
        rng: np.random.Generator,
    ) -> None:
        """Measure everyone present at ``time_s`` (s) from true positions (n, 2), m."""
        measured = position
        if self.noise_m > 0.0:
            measured = position + rng.normal(0.0, self.noise_m, size=position.shape)
        self._history[self._head] = measured
        self._times[self._head] = time_s
        self._head = (self._head + 1) % self.length
        self.count = np.where(present, np.minimum(self.count + 1, self.length), 0)
        # Ring slots oldest first, so that a track of k positions is the last k of them.
        self._order = [(self._head + i) % self.length for i in range(self.length)]

    def track(self, human: int) -> tuple[FloatArray, FloatArray]:
        """History (k, 2), m, and times (k,), s, of one person's track, oldest first."""
        slots = self._order[self.length - int(self.count[human]) :]
        return self._history[slots, human], self._times[slots]

    def latest(self) -> FloatArray:
        """Latest measured position of everyone, shape (n, 2), m."""
        return np.asarray(self._history[self._order[-1]], dtype=np.float64)

    def velocity(self) -> FloatArray:
        """Velocity estimate of every track, shape (n, 2), m/s (zero without a track)."""
        latest = self.latest()
        newest = self._order[-1]
        window = VELOCITY_WINDOW
        shortest = int(self.count.min()) if self.count.size else 0
        if shortest >= window:  # the usual case: every track is long enough
            oldest = self._order[-window]
            span_s = self._times[newest] - self._times[oldest]
            return np.asarray((latest - self._history[oldest]) / span_s, dtype=np.float64)
        velocity: FloatArray = np.zeros_like(latest)
        for k in range(2, window + 1):
            with_k = self.count == k if k < window else self.count >= window
            if with_k.any():
                oldest = self._order[-k]
                span_s = self._times[newest] - self._times[oldest]
                velocity[with_k] = (latest[with_k] - self._history[oldest, with_k]) / span_s
        return velocity
