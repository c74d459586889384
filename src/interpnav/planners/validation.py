"""Online validation in the loop (paper Sec. IV-F): what the robot learns while it drives.

Case 1, decision validation
    Every step the attributes of each person in range are recorded (the robot's real state).
    When the robot comes within ``delta_th`` of a person, the attributes recorded for that
    person during the approach (since they came into range, or since the last violation) are
    added labelled interfering (``InterferenceMonitor.record_violation``).
Case 2, unbounded observations
    An observation made with the robot's own state that lies outside the bounds of its local
    set is kept; once its outcome is known it is labelled and added (source
    ``out_of_bounds``): interfering when the robot comes within ``delta_th`` of that person
    within the label horizon -- in which case Case 1 already adds it, so it is not added
    twice -- and not interfering when the horizon passes (or, with no horizon, the person
    leaves sensing range or the episode ends) without that happening.

Observations made with the ghost's state are hypothetical (the ghost's future is not
realised), so they are not kept for Case 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from interpnav.monitor import InterferenceMonitor, Prediction, compute_attributes
from interpnav.types import (
    FloatArray,
    LaneFrame,
    Observation,
    RobotState,
    SampleBatch,
    TrackedHuman,
)

__all__ = ["LearningPlanner", "OnlineValidator"]


@dataclass
class _Track:
    """What has been recorded about one person."""

    approach: list[FloatArray] = field(default_factory=list)
    inside: bool = False
    pending: list[tuple[float, FloatArray]] = field(default_factory=list)


class OnlineValidator:
    """Case 1 and Case 2 of the online validation, feeding a monitor in place.

    Parameters
    ----------
    monitor : InterferenceMonitor
        The fitted monitor; learned samples are added to it at once.
    delta_th_m : float
        Interference threshold, m.
    label_horizon_s : float or None
        Case 2 outcome horizon, s; ``None``: the rest of the encounter.
    """

    def __init__(
        self,
        monitor: InterferenceMonitor,
        *,
        delta_th_m: float,
        label_horizon_s: float | None = None,
    ) -> None:
        self.monitor = monitor
        self.delta_th_m = delta_th_m
        self.label_horizon_s = label_horizon_s
        self._tracks: dict[int, _Track] = {}

    def _add(
        self, human_id: int, rows: list[tuple[float, FloatArray]], time_s: float
    ) -> SampleBatch:
        """Add observations labelled not interfering (their outcome is known)."""
        if not rows:
            return SampleBatch.empty()
        attributes = np.array([row for _, row in rows])
        batch = SampleBatch.from_attributes(
            attributes,
            np.zeros(attributes.shape[0], dtype=bool),
            source="out_of_bounds",
            human_id=human_id,
            time=time_s,
        )
        self.monitor.add_samples(batch)
        return batch

    def observe(
        self,
        time_s: float,
        robot: RobotState,
        humans: Sequence[TrackedHuman],
        frame: LaneFrame,
    ) -> SampleBatch:
        """Record this step's attributes, detect violations and label what became known.

        Parameters
        ----------
        time_s : float
            Time of the observation, s.
        robot : RobotState
            The robot's real state.
        humans : sequence of TrackedHuman
            People in sensing range.
        frame : LaneFrame
            The start-goal frame.

        Returns
        -------
        SampleBatch
            The samples added to the monitor this step.
        """
        added: list[SampleBatch] = []
        lanes = self.monitor.grid_.lanes
        seen = set()
        for human in humans:
            seen.add(human.human_id)
            track = self._tracks.setdefault(human.human_id, _Track())
            distance = float(math.dist(robot.position, human.position))
            inside = distance < self.delta_th_m
            if inside and not track.inside:
                if track.approach:
                    added.append(
                        self.monitor.record_violation(
                            np.array(track.approach), human_id=human.human_id, time=time_s
                        )
                    )
                # Case 1 has added every recorded observation, the pending ones among them.
                track.approach.clear()
                track.pending.clear()
            track.inside = inside
            if not inside:
                track.approach.append(compute_attributes(robot, human, lanes, frame))
            horizon = self.label_horizon_s
            if horizon is not None and track.pending:
                expired = [(t, r) for t, r in track.pending if time_s - t > horizon]
                if expired:
                    track.pending = [(t, r) for t, r in track.pending if time_s - t <= horizon]
                    added.append(self._add(human.human_id, expired, time_s))
        for human_id, track in self._tracks.items():
            if human_id not in seen:
                # Out of range: this encounter is over without a violation.
                track.approach.clear()
                track.inside = False
                added.append(self._add(human_id, track.pending, time_s))
                track.pending = []
        return SampleBatch.concatenate([b for b in added if len(b)])

    def consider(self, time_s: float, predictions: Sequence[Prediction]) -> None:
        """Keep the observations of a decision made with the robot's state that are out of bounds.

        Parameters
        ----------
        time_s : float
            Time of the decision, s.
        predictions : sequence of Prediction
            The decision's predictions (their attributes and local sets).
        """
        for prediction in predictions:
            if prediction.human_id is None or prediction.local_set.shape[0] == 0:
                continue
            row = np.asarray(prediction.attributes, dtype=np.float64)
            if self.monitor.out_of_bounds(row, prediction.local_set):
                track = self._tracks.setdefault(prediction.human_id, _Track())
                track.pending.append((time_s, row))

    def finish(self, time_s: float) -> SampleBatch:
        """The episode is over: label every pending observation not interfering, add them."""
        added = [self._add(h, track.pending, time_s) for h, track in self._tracks.items()]
        for track in self._tracks.values():
            track.pending = []
        return SampleBatch.concatenate([b for b in added if len(b)])


class LearningPlanner:
    """What a planner that learns at run time keeps across its episodes.

    ``samples`` is its training data, ``learned`` every sample its online validation produced
    so far (the planner refits its monitor on both at each reset); ``_validator`` is the current
    episode's :class:`OnlineValidator`, or None with learning off.
    """

    samples: SampleBatch
    learned: SampleBatch
    _validator: OnlineValidator | None

    def finish(self, observation: Observation) -> SampleBatch:
        """End the episode: label what is still pending (Case 2); returns the samples added."""
        if self._validator is None:
            return SampleBatch.empty()
        batch = self._validator.finish(observation.time)
        self._keep(batch)
        return batch

    def _keep(self, batch: SampleBatch) -> None:
        if len(batch):
            self.learned = SampleBatch.concatenate([self.learned, batch])
