"""A prediction asked without counterfactuals says so instead of "no leaf of that class"."""

from __future__ import annotations

import json
from typing import Literal

import numpy as np

from interpnav.monitor import InterferenceMonitor, compute_attributes
from interpnav.monitor.monitor import COUNTERFACTUALS_NOT_COMPUTED
from interpnav.types import ATTRIBUTE_INDEX, RobotState, SampleBatch, TrackedHuman

# One encounter seen at two speeds in three lanes; only (0.6 m/s, lane 0) interferes, so the
# local tree splits and has leaves of both classes.
HUMAN_SIDE = {"dx": 2.0, "dy": 0.0, "theta": -180.0, "d": 2.0, "d_dot": -1.6, "v_h": 1.0}
ROBOT = RobotState(position=[0.0, 0.0], heading=0.0, velocity=[0.6, 0.0])
HUMAN = TrackedHuman(human_id=7, position=[2.0, 0.0], velocity=[-1.0, 0.0])


def _samples(all_interfering: bool = False) -> SampleBatch:
    rows, labels = [], []
    for v in (0.2, 0.6):
        for lane in (0.0, 1.0, 2.0):
            for _ in range(5):
                row = np.zeros(8)
                for name, value in HUMAN_SIDE.items():
                    row[ATTRIBUTE_INDEX[name]] = value
                row[ATTRIBUTE_INDEX["v_r"]] = v
                row[ATTRIBUTE_INDEX["lane"]] = lane
                rows.append(row)
                labels.append(all_interfering or (v == 0.6 and lane == 0.0))
    return SampleBatch.from_attributes(np.array(rows), np.array(labels))


def _monitor(
    samples: SampleBatch, correction: Literal["tree", "whatif"] = "tree"
) -> InterferenceMonitor:
    monitor = InterferenceMonitor(
        delta=50.0,
        min_local_size=10,
        correction=correction,
        random_state=0,
    )
    return monitor.fit(samples)


def test_judge_without_counterfactuals_says_so() -> None:
    monitor = _monitor(_samples())
    row = compute_attributes(ROBOT, HUMAN, monitor.grid_.lanes)[None, :]
    (asked,) = monitor.judge(row, [7])
    assert asked.interfering and not asked.one_class
    assert not asked.counterfactuals_computed and asked.counterfactuals == ()
    assert asked.render() == (
        f"Interfering because: {{lane <= 0.5, v_r > 0.4}}\n{COUNTERFACTUALS_NOT_COMPUTED}"
    )
    record = asked.to_dict()
    assert record["counterfactuals_computed"] is False and record["counterfactuals"] == []
    assert "no leaf of that class" not in record["text"]
    json.dumps(record)
    (full,) = monitor.judge(row, [7], counterfactuals=True)
    assert full.counterfactuals_computed and full.counterfactuals
    assert full.render().splitlines()[1].startswith("Not interfering when: {")
    # decide() computes them; its record says so.
    (observed,) = monitor.decide(ROBOT, [HUMAN]).predictions
    assert observed.counterfactuals_computed and observed.to_dict()["counterfactuals_computed"]
    assert observed.render() == full.render()


def test_whatif_options_are_asked_without_counterfactuals() -> None:
    decision = _monitor(_samples(), correction="whatif").decide(ROBOT, [HUMAN])
    asked = [p for option in decision.whatif for p in option.predictions]
    assert asked and all(not p.counterfactuals_computed for p in asked if not p.one_class)
    assert all(p.render().endswith(COUNTERFACTUALS_NOT_COMPUTED) for p in asked if not p.one_class)
    assert "no leaf of that class" not in decision.render().split("what-if:", 1)[1]


def test_a_one_class_set_has_no_opposite_leaf_either_way() -> None:
    monitor = _monitor(_samples(all_interfering=True))
    row = compute_attributes(ROBOT, HUMAN, monitor.grid_.lanes)[None, :]
    (asked,) = monitor.judge(row, [7])
    assert asked.one_class and asked.counterfactuals_computed
    assert asked.render().endswith("Not interfering when: {no leaf of that class}")
