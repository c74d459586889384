"""Online validation in the loop: Case 1 (violations) and Case 2 (unbounded observations)."""

from __future__ import annotations

import numpy as np

from interpnav.monitor import InterferenceMonitor, compute_attributes
from interpnav.planners.validation import OnlineValidator
from interpnav.types import LaneFrame, RobotState, SampleBatch, TrackedHuman, TrainingGrid

FRAME = LaneFrame()


def _monitor() -> InterferenceMonitor:
    rng = np.random.default_rng(0)
    attributes = rng.uniform(-1.0, 1.0, size=(400, 8))
    attributes[:, 3] = np.abs(attributes[:, 3]) + 2.0  # d
    attributes[:, 5] = np.abs(attributes[:, 5])  # v_h
    attributes[:, 6] = rng.choice([0.2, 0.6, 1.0], 400)
    attributes[:, 7] = rng.choice([-1.0, 0.0, 1.0], 400)
    labels = attributes[:, 0] > 0.0
    samples = SampleBatch.from_attributes(attributes, labels)
    grid = TrainingGrid(velocities=(0.2, 0.6, 1.0), lanes=(-1.0, 0.0, 1.0))
    return InterferenceMonitor(random_state=0, min_local_size=20).fit(samples, grid)


def _robot(x: float) -> RobotState:
    return RobotState(position=np.array([x, 0.0]), heading=0.0, velocity=np.array([0.6, 0.0]))


def _human(y: float, human_id: int = 4) -> TrackedHuman:
    return TrackedHuman(
        human_id=human_id, position=np.array([3.0, y]), velocity=np.array([0.0, -1.0])
    )


def test_case_1_adds_the_approach_as_interfering_once_per_entry() -> None:
    monitor = _monitor()
    validator = OnlineValidator(monitor, delta_th_m=1.5)
    n0 = monitor.n_samples_
    approach = []
    for k, y in enumerate([4.0, 3.0, 2.0]):
        approach.append(compute_attributes(_robot(0.3 * k), _human(y), monitor.grid_.lanes, FRAME))
        assert len(validator.observe(0.1 * k, _robot(0.3 * k), [_human(y)], FRAME)) == 0
    added = validator.observe(0.3, _robot(2.5), [_human(0.5)], FRAME)  # d = 0.71 < 1.5
    assert len(added) == 3
    assert added.interfering.all()
    assert set(added.source) == {"threshold_violation"}
    assert np.array_equal(added.attributes, np.array(approach))
    assert monitor.n_samples_ == n0 + 3
    # Still inside: no second event; leaving and coming back is a new approach.
    assert len(validator.observe(0.4, _robot(2.6), [_human(0.4)], FRAME)) == 0
    assert len(validator.observe(0.5, _robot(2.6), [_human(-2.0)], FRAME)) == 0
    again = validator.observe(0.6, _robot(2.7), [_human(0.0)], FRAME)
    assert len(again) == 1


def test_case_2_keeps_unbounded_observations_and_labels_them_when_the_outcome_is_known() -> None:
    monitor = _monitor()
    validator = OnlineValidator(monitor, delta_th_m=1.5)
    far = np.array([5.0, 5.0, 0.0, 7.0, 0.0, 1.0, 0.6, 0.0])  # dx, dy, d beyond the data
    inside = monitor.attributes_[0]
    local = monitor.attributes_[:50]
    assert monitor.out_of_bounds(far, local)

    class P:  # the two fields consider() reads, as a Prediction has them
        def __init__(self, human_id: int, attributes: np.ndarray) -> None:
            self.human_id = human_id
            self.attributes = tuple(attributes)
            self.local_set = local

    validator.consider(1.0, [P(7, far), P(8, inside)])  # type: ignore[list-item]
    n0 = monitor.n_samples_
    # Person 7 is still in range: nothing known yet.
    assert len(validator.observe(1.1, _robot(0.0), [_human(4.0, 7)], FRAME)) == 0
    # They leave sensing range without a violation: labelled not interfering, added.
    added = validator.observe(1.2, _robot(0.0), [], FRAME)
    assert len(added) == 1
    assert not added.interfering.any()
    assert set(added.source) == {"out_of_bounds"}
    assert np.array_equal(added.attributes[0], far)
    assert monitor.n_samples_ == n0 + 1


def test_case_2_pending_observations_are_dropped_when_case_1_covers_them() -> None:
    monitor = _monitor()
    validator = OnlineValidator(monitor, delta_th_m=1.5)
    far = np.array([5.0, 5.0, 0.0, 7.0, 0.0, 1.0, 0.6, 0.0])

    class P:
        human_id = 4
        attributes = tuple(far)
        local_set = monitor.attributes_[:50]

    validator.observe(0.0, _robot(0.0), [_human(3.0)], FRAME)
    validator.consider(0.0, [P()])  # type: ignore[list-item]
    added = validator.observe(0.1, _robot(2.5), [_human(0.5)], FRAME)
    assert len(added) == 1 and added.interfering.all()  # the approach, via Case 1 only
    assert len(validator.finish(0.2)) == 0


def test_case_2_with_a_label_horizon() -> None:
    monitor = _monitor()
    validator = OnlineValidator(monitor, delta_th_m=1.5, label_horizon_s=0.5)
    far = np.array([5.0, 5.0, 0.0, 7.0, 0.0, 1.0, 0.6, 0.0])

    class P:
        human_id = 4
        attributes = tuple(far)
        local_set = monitor.attributes_[:50]

    validator.consider(0.0, [P()])  # type: ignore[list-item]
    assert len(validator.observe(0.4, _robot(0.0), [_human(4.0)], FRAME)) == 0
    added = validator.observe(0.6, _robot(0.0), [_human(4.0)], FRAME)
    assert len(added) == 1 and not added.interfering.any()
