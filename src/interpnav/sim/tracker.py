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
        self.count: IntArray = np.zeros(n_humans, dtype=np.int64)

    def reset(self) -> None:
        """Forget every track."""
        self._history[:] = 0.0
        self._times[:] = 0.0
        self._head = 0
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

    def _slot(self, steps_back: int) -> int:
        """Ring slot of the measurement ``steps_back`` steps before the latest."""
        return (self._head - 1 - steps_back) % self.length

    def track(self, human: int) -> tuple[FloatArray, FloatArray]:
        """History (k, 2), m, and times (k,), s, of one person's track, oldest first."""
        k = int(self.count[human])
        slots = [self._slot(back) for back in range(k - 1, -1, -1)]
        return self._history[slots, human], self._times[slots]

    def latest(self) -> FloatArray:
        """Latest measured position of everyone, shape (n, 2), m."""
        return np.asarray(self._history[self._slot(0)], dtype=np.float64)

    def velocity(self) -> FloatArray:
        """Velocity estimate of every track, shape (n, 2), m/s (zero without a track)."""
        latest = self.latest()
        velocity: FloatArray = np.zeros_like(latest)
        two = self.count == 2
        if np.any(two):
            previous = self._history[self._slot(1)]
            span_s = self._times[self._slot(0)] - self._times[self._slot(1)]
            velocity[two] = (latest[two] - previous[two]) / span_s
        many = self.count >= VELOCITY_WINDOW
        if np.any(many):
            back = VELOCITY_WINDOW - 1
            oldest = self._history[self._slot(back)]
            span_s = self._times[self._slot(0)] - self._times[self._slot(back)]
            velocity[many] = (latest[many] - oldest[many]) / span_s
        return velocity
