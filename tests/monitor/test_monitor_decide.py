"""The monitor end to end: a worked example, corrections, bad input, determinism, updates."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from monitor_synthetic import GRID, random_scene, synthetic_samples

from interpnav.config import MonitorConfig
from interpnav.monitor import InterferenceMonitor, MonitorError, compute_attributes
from interpnav.types import (
    ATTRIBUTE_INDEX,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

SETTINGS = settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow],
)

# The worked example: one encounter, a human 2 m ahead walking at the robot at 1 m/s, seen at
# two speeds in three lanes, five samples each; only (0.6 m/s, lane 0) interferes.
HUMAN_SIDE = {"dx": 2.0, "dy": 0.0, "theta": -180.0, "d": 2.0, "d_dot": -1.6, "v_h": 1.0}
ROBOT = RobotState(position=[0.0, 0.0], heading=0.0, velocity=[0.6, 0.0])
HUMAN = TrackedHuman(human_id=7, position=[2.0, 0.0], velocity=[-1.0, 0.0])


def worked_samples() -> SampleBatch:
    rows = []
    labels = []
    for v in (0.2, 0.6):
        for lane in (0.0, 1.0, 2.0):
            for _ in range(5):
                row = np.zeros(8)
                for name, value in HUMAN_SIDE.items():
                    row[ATTRIBUTE_INDEX[name]] = value
                row[ATTRIBUTE_INDEX["v_r"]] = v
                row[ATTRIBUTE_INDEX["lane"]] = lane
                rows.append(row)
                labels.append(v == 0.6 and lane == 0.0)
    return SampleBatch.from_attributes(np.array(rows), np.array(labels))


def test_worked_example_prediction_explanation_and_correction() -> None:
    # Root split lane <= 0.5 (weighted Gini 1/6) beats v_r <= 0.4 (2/9); then v_r <= 0.4.
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10, random_state=0)
    monitor.fit(worked_samples())
    assert monitor.grid_ == TrainingGrid(velocities=(0.2, 0.6), lanes=(0.0, 1.0, 2.0))
    np.testing.assert_allclose(
        compute_attributes(ROBOT, HUMAN, monitor.grid_.lanes), [2, 0, -180, 2, -1.6, 1, 0.6, 0]
    )
    decision = monitor.decide(ROBOT, [HUMAN])
    (p,) = decision.predictions
    assert p.human_id == 7 and p.interfering and p.probability == 1.0
    assert p.local_set_size == 30 and not p.local_set_expanded
    assert p.render() == (
        "Interfering because: {lane <= 0.5, v_r > 0.4}\n"
        "Not interfering when: {lane <= 0.5, v_r <= 0.4} or {lane > 0.5}"
    )
    # Both non-interfering leaves are pure (score 0); {lane > 0.5} has 20 of 30 samples, so it
    # wins on support; its grid command closest to (0.6, 0) is (0.6, 1).
    assert decision.action == "correct"
    assert decision.command == (0.6, 1.0)
    assert decision.correction is not None
    chosen = decision.correction.chosen
    assert chosen is not None
    assert chosen.rule.render() == "{lane > 0.5}"
    assert chosen.score == 0.0
    assert chosen.stats.weight == pytest.approx(2 / 3)
    assert [c.rule.render() for c in decision.correction.candidates] == [
        "{lane > 0.5}",
        "{lane <= 0.5, v_r <= 0.4}",
    ]
    assert decision.correction.human_weights == pytest.approx((1.0,))
    assert decision.correction.render() == (
        "Not interfering when: {lane > 0.5} or {lane <= 0.5, v_r <= 0.4}"
    )
    assert not decision.reactive_avoidance
    assert set(decision.timings_ms) == {"neighbourhood", "local_trees", "correction", "total"}
    text = json.dumps(decision.to_dict())
    assert "Interfering because: {lane <= 0.5, v_r > 0.4}" in text


def test_worked_example_laplace_and_whatif_agree() -> None:
    laplace = InterferenceMonitor(
        delta=50.0, min_local_size=10, criterion="laplace", random_state=0
    ).fit(worked_samples())
    decision = laplace.decide(ROBOT, [HUMAN])
    assert decision.command == (0.6, 1.0)
    assert decision.correction is not None and decision.correction.chosen is not None
    # 20 effective samples, none interfering: 1 / 22.
    assert decision.correction.chosen.score == pytest.approx(1 / 22)
    whatif = InterferenceMonitor(
        delta=50.0, min_local_size=10, correction="whatif", random_state=0
    ).fit(worked_samples())
    decision = whatif.decide(ROBOT, [HUMAN])
    assert decision.action == "correct" and decision.command == (0.6, 1.0)
    rejected = [o for o in decision.whatif if not o.admissible]
    assert [o.command for o in rejected] == [(0.6, 0.0)]
    assert "human 7 interfering because {lane <= 0.5, v_r > 0.4}" in rejected[0].render()
    json.dumps(decision.to_dict())


def test_no_non_interfering_leaf_explores_then_fails_safe() -> None:
    samples = worked_samples()
    all_interfering = SampleBatch.from_attributes(
        samples.attributes, np.ones(len(samples), dtype=bool)
    )
    grid = TrainingGrid(velocities=(0.2, 0.6, 1.0), lanes=(0.0, 1.0, 2.0))
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10, random_state=3)
    monitor.fit(all_interfering, grid)
    decision = monitor.decide(ROBOT, [HUMAN])
    assert decision.predictions[0].one_class and decision.predictions[0].interfering
    assert (
        decision.predictions[0]
        .render()
        .startswith("Interfering because: {all 30 local samples are interfering}")
    )
    assert decision.action == "explore"
    # Velocity 1.0 m/s never occurs in the data: only those three commands are unexplored.
    assert decision.command in {(1.0, 0.0), (1.0, 1.0), (1.0, 2.0)}
    picks = {monitor.decide(ROBOT, [HUMAN]).command for _ in range(30)}
    assert picks == {(1.0, 0.0), (1.0, 1.0), (1.0, 2.0)}
    no_explore = InterferenceMonitor(
        delta=50.0, min_local_size=10, exploration=False, failsafe_speed_mps=0.05
    ).fit(all_interfering, grid)
    decision = no_explore.decide(ROBOT, [HUMAN])
    assert decision.action == "failsafe" and decision.reactive_avoidance
    assert decision.command == (0.05, 0.0)
    covered = InterferenceMonitor(delta=50.0, min_local_size=10).fit(all_interfering)
    decision = covered.decide(ROBOT, [HUMAN])
    assert decision.action == "failsafe" and "every grid command" in decision.reason


def test_a_blocked_lane_passes_the_correction_to_the_next_leaf() -> None:
    # The worked example's best leaf {lane > 0.5} leads to lane 1; with the lanes above
    # 0.5 m blocked (a wall on the left), the next leaf {lane <= 0.5, v_r <= 0.4} is taken.
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10, random_state=0)
    monitor.fit(worked_samples())
    asked: list[float] = []

    def wall_on_the_left(lane_m: float) -> str:
        asked.append(lane_m)
        return "blocked: obstacle 3 1.0 m ahead" if lane_m > 0.5 else ""

    decision = monitor.decide(ROBOT, [HUMAN], lane_blocked=wall_on_the_left)
    assert decision.action == "correct" and decision.command == (0.2, 0.0)
    assert decision.correction is not None and decision.correction.chosen is not None
    assert decision.correction.chosen.rule.render() == "{lane <= 0.5, v_r <= 0.4}"
    assert asked == [1.0, 0.0]
    assert decision.reason.endswith("(passed over: lane 1 m blocked: obstacle 3 1.0 m ahead)")
    # Every lane free: the same decision as without the check.
    free = monitor.decide(ROBOT, [HUMAN], lane_blocked=lambda lane_m: "")
    assert free.command == monitor.decide(ROBOT, [HUMAN]).command == (0.6, 1.0)


def test_exploration_tries_only_free_lanes() -> None:
    samples = worked_samples()
    all_interfering = SampleBatch.from_attributes(
        samples.attributes, np.ones(len(samples), dtype=bool)
    )
    grid = TrainingGrid(velocities=(0.2, 0.6, 1.0), lanes=(0.0, 1.0, 2.0))
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10, random_state=3)
    monitor.fit(all_interfering, grid)
    picks = {
        monitor.decide(ROBOT, [HUMAN], lane_blocked=lambda lane_m: "x" * (lane_m > 1.5)).command
        for _ in range(30)
    }
    assert picks == {(1.0, 0.0), (1.0, 1.0)}
    everything_blocked = monitor.decide(ROBOT, [HUMAN], lane_blocked=lambda lane_m: "wall")
    assert everything_blocked.action == "failsafe"


def test_zero_humans_and_humans_out_of_range_are_nominal() -> None:
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(worked_samples())
    assert monitor.decide(ROBOT, []).action == "nominal"
    far = TrackedHuman(human_id=1, position=[5.5, 0.0], velocity=[-1.0, 0.0])
    decision = monitor.decide(ROBOT, [far])
    assert decision.action == "nominal" and decision.predictions == ()
    assert decision.command is None
    slow = RobotState(position=[0.0, 0.0], heading=0.0, velocity=[0.2, 0.0])
    decision = monitor.decide(slow, [HUMAN])
    assert decision.action == "nominal" and not decision.predictions[0].interfering


def test_human_at_the_robot_position_is_well_defined() -> None:
    monitor = InterferenceMonitor(random_state=0).fit(synthetic_samples(3000, 1), GRID)
    on_top = TrackedHuman(human_id=2, position=[0.0, 0.0], velocity=[0.0, 0.0])
    decision = monitor.decide(ROBOT, [on_top])
    (p,) = decision.predictions
    assert p.attributes[ATTRIBUTE_INDEX["d"]] == 0.0
    assert p.attributes[ATTRIBUTE_INDEX["d_dot"]] == 0.0
    json.dumps(decision.to_dict())


def test_one_class_dataset_works() -> None:
    samples = synthetic_samples(500, 2)
    calm = SampleBatch.from_attributes(samples.attributes, np.zeros(len(samples), dtype=bool))
    monitor = InterferenceMonitor(random_state=0).fit(calm)
    decision = monitor.decide(ROBOT, [HUMAN])
    assert decision.action == "nominal"
    assert decision.predictions[0].one_class
    assert decision.predictions[0].probability == 0.0


def test_bad_input_is_named() -> None:
    with pytest.raises(MonitorError, match="empty"):
        InterferenceMonitor().fit(SampleBatch.empty())
    with pytest.raises(MonitorError, match="not fitted"):
        InterferenceMonitor().predict(np.zeros(8))
    with pytest.raises(MonitorError, match="min_local_size"):
        InterferenceMonitor(min_local_size=0).fit(worked_samples())
    with pytest.raises(MonitorError, match="criterion"):
        InterferenceMonitor(criterion="gain").fit(worked_samples())  # type: ignore[arg-type]
    with pytest.raises(MonitorError, match="distinct v_r"):
        InterferenceMonitor().fit(
            SampleBatch.from_attributes(np.random.default_rng(0).random((200, 8)), np.zeros(200))
        )
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(worked_samples())
    row = np.zeros(8)
    row[ATTRIBUTE_INDEX["d_dot"]] = np.nan
    with pytest.raises(MonitorError, match="'d_dot' of row 0 is nan"):
        monitor.predict(row)
    with pytest.raises(MonitorError, match="8 values"):
        monitor.predict(np.zeros(7))
    bad = np.ones((2, 8))
    bad[1, ATTRIBUTE_INDEX["v_h"]] = np.inf
    with pytest.raises(MonitorError, match="'v_h' of row 1 is inf"):
        monitor.record_violation(bad, human_id=1, time=0.0)
    assert monitor.n_samples_ == 30
    with pytest.raises(MonitorError, match="finite"):
        monitor.decide(ROBOT, [HUMAN], current_command=(np.nan, 0.0))


def test_same_data_and_seed_give_identical_decisions() -> None:
    samples = synthetic_samples(4000, 5, noise=0.2)
    humans = [
        TrackedHuman(human_id=i, position=[1.5 + 0.7 * i, -1.0 + 0.5 * i], velocity=[-0.3, 0.9])
        for i in range(4)
    ]

    def run(seed: int) -> list[dict[str, object]]:
        monitor = InterferenceMonitor(random_state=seed).fit(samples)
        out = []
        for step in range(3):
            robot = RobotState(position=[0.3 * step, 0.0], heading=0.0, velocity=[0.8, 0.0])
            d = monitor.decide(robot, humans).to_dict()
            d.pop("timings_ms")
            out.append(d)
        return out

    first = run(11)
    assert json.dumps(first) == json.dumps(run(11))
    assert any(d["action"] != "nominal" for d in first)


def test_a_pickled_monitor_decides_as_the_original() -> None:
    import pickle

    samples = synthetic_samples(4000, 5, noise=0.2)
    humans = [
        TrackedHuman(human_id=i, position=[1.5 + 0.7 * i, -1.0 + 0.5 * i], velocity=[-0.3, 0.9])
        for i in range(4)
    ]
    monitor = InterferenceMonitor(random_state=3).fit(samples)
    copy = pickle.loads(pickle.dumps(monitor))
    for step in range(3):
        robot = RobotState(position=[0.3 * step, 0.0], heading=0.0, velocity=[0.8, 0.0])
        a = monitor.decide(robot, humans).to_dict()
        b = copy.decide(robot, humans).to_dict()
        a.pop("timings_ms")
        b.pop("timings_ms")
        assert json.dumps(a) == json.dumps(b)


def test_from_config_copies_every_parameter() -> None:
    config = MonitorConfig(delta=0.7, min_local_size=20, max_depth=3, criterion="laplace")
    monitor = InterferenceMonitor.from_config(config, sensing_range_m=4.0, random_state=2)
    assert (monitor.delta, monitor.min_local_size, monitor.max_depth) == (0.7, 20, 3)
    assert monitor.criterion == "laplace" and monitor.sensing_range_m == 4.0
    assert monitor.random_state == 2


def test_record_violation_and_additions_reach_the_local_sets() -> None:
    samples = synthetic_samples(3000, 4)
    monitor = InterferenceMonitor(random_state=0).fit(samples, GRID)
    observation = compute_attributes(ROBOT, HUMAN, GRID.lanes)
    before = monitor.predict(observation)[0].local_set_size
    added = monitor.record_violation(np.repeat(observation[None], 40, axis=0), human_id=7, time=3.5)
    assert len(added) == 40 and np.all(added.interfering)
    assert set(added.source.tolist()) == {"threshold_violation"}
    assert np.all(added.human_id == 7) and np.all(added.time == 3.5)
    assert monitor.n_samples_ == 3040
    after = monitor.predict(observation)[0]
    assert after.local_set_size == before + 40
    # Decisions walk the compiled index: the KD trees are built only when asked for, from
    # every sample so far.
    assert not monitor.store_.has_kd_trees
    assert len(monitor.index_) == len(monitor.human_index_) == 3040
    # Enough additions to merge the buffers into the trees: the ball is the brute-force one.
    extra = synthetic_samples(2000, 9)
    monitor.add_samples(extra)
    monitor.store_.index.wait()  # its rebuild runs in a thread
    assert monitor.index_.rebuilds == 1 and monitor.store_.index.rebuilds == 1
    # A fresh point: the 40 identical additions would make the nearest ones a tie.
    point = monitor.scaler_.embed(synthetic_samples(1, 77).attributes)[0]
    all_points = monitor.scaler_.embed(monitor.attributes_)
    brute = np.flatnonzero(np.linalg.norm(all_points - point, axis=1) <= monitor.delta_)
    np.testing.assert_array_equal(monitor.index_.ball(point, monitor.delta_), brute)
    nearest = monitor.index_.nearest(point, 25)
    order = np.argsort(np.linalg.norm(all_points - point, axis=1), kind="stable")[:25]
    np.testing.assert_array_equal(nearest, np.sort(order))


def test_out_of_bounds_uses_the_local_set_min_max() -> None:
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(worked_samples())
    (p,) = monitor.predict(compute_attributes(ROBOT, HUMAN, monitor.grid_.lanes))
    assert not monitor.out_of_bounds(np.asarray(p.attributes), p.local_set)
    moved = np.asarray(p.attributes).copy()
    moved[ATTRIBUTE_INDEX["v_h"]] = 1.01
    assert monitor.out_of_bounds(moved, p.local_set)
    with pytest.raises(MonitorError, match="one observation"):
        monitor.out_of_bounds(np.zeros((2, 8)), p.local_set)


def test_theta_is_an_angle_in_the_neighbourhood() -> None:
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(synthetic_samples(500, 3))
    a = np.zeros((3, 8))
    a[:, ATTRIBUTE_INDEX["theta"]] = [179.0, -179.0, 170.0]
    e = monitor.scaler_.embed(a)
    scale = monitor.scaler_.scale[ATTRIBUTE_INDEX["theta"]]
    assert np.linalg.norm(e[0] - e[1]) == pytest.approx(2.0 / scale, rel=1e-3)
    # The chord 2 R sin(9 deg / 2) is 0.1 % shorter than the arc.
    assert np.linalg.norm(e[0] - e[2]) == pytest.approx(9.0 / scale, rel=2e-3)


def test_correction_lies_in_a_non_interfering_leaf_with_equal_human_weights() -> None:
    # Each example checks the branch it lands in; the corrected one, which the test is about,
    # must be reached by several examples, so that no draw of the strategy skips it quietly.
    actions: list[str] = []

    @SETTINGS
    @given(
        seed=st.integers(0, 10_000),
        n_humans=st.integers(1, 4),
        criterion=st.sampled_from(["node-risk", "laplace"]),
        noise=st.floats(0.0, 0.3),
    )
    def check(seed: int, n_humans: int, criterion: str, noise: float) -> None:
        samples = synthetic_samples(2500, seed, noise=noise)
        monitor = InterferenceMonitor(
            criterion=criterion,  # type: ignore[arg-type]
            random_state=seed,
        )
        monitor.fit(samples, GRID)
        robot, humans = random_scene(np.random.default_rng(seed), n_humans)
        decision = monitor.decide(robot, humans)
        actions.append(decision.action)
        observations = np.array([p.attributes for p in decision.predictions])
        _, _, weight, owner = monitor.correction_training_set(observations)
        np.testing.assert_allclose(np.bincount(owner, weights=weight), np.ones(n_humans))
        if decision.correction is None:
            assert decision.action == "nominal"
        elif decision.action != "correct":
            np.testing.assert_allclose(decision.correction.human_weights, np.ones(n_humans))
            assert decision.correction.chosen is None
        else:
            np.testing.assert_allclose(decision.correction.human_weights, np.ones(n_humans))
            assert decision.command is not None
            chosen = decision.correction.chosen
            assert chosen is not None and chosen.target == decision.command
            assert chosen.rule.contains({"v_r": decision.command[0], "lane": decision.command[1]})
            assert all(chosen.sort_key() <= c.sort_key() for c in decision.correction.candidates)
            tree = decision.correction.tree
            if tree is not None:
                target = np.array([decision.command])
                assert not bool(tree.predict(target)[0])
                assert int(tree.apply(target)[0]) == chosen.rule.leaf_id
                assert decision.correction.decision_path[-1] == chosen.rule.leaf_id

    check()
    assert actions.count("correct") >= 5, f"too few corrected examples: {actions}"


def test_inseparable_local_set_says_so() -> None:
    samples = worked_samples()
    labels = np.arange(len(samples)) % 3 == 0  # mixed labels on identical attributes
    same = SampleBatch.from_attributes(np.repeat(samples.attributes[:1], 30, axis=0), labels)
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(same)
    (p,) = monitor.predict(samples.attributes[0])
    assert not p.one_class and not p.interfering
    assert p.probability == pytest.approx(1 / 3)
    assert p.render().splitlines()[0] == (
        "Not interfering because: {no split separates the 30 local samples (10 interfering)}"
    )


def test_decide_checks_its_arguments_and_serializes_numpy_ids() -> None:
    monitor = InterferenceMonitor(delta=50.0, min_local_size=10).fit(worked_samples())
    with pytest.raises(MonitorError, match="TrackedHuman"):
        monitor.decide(ROBOT, [(2.0, 0.0)])  # type: ignore[list-item]
    human = TrackedHuman(human_id=np.int64(3), position=[2.0, 0.0], velocity=[-1.0, 0.0])
    decision = monitor.decide(ROBOT, [human])
    assert json.loads(json.dumps(decision.to_dict()))["predictions"][0]["human_id"] == 3


def test_local_set_lies_inside_the_correction_set() -> None:
    samples = synthetic_samples(5000, 8)
    monitor = InterferenceMonitor(min_local_size=5, random_state=0).fit(samples, GRID)
    rng = np.random.default_rng(0)
    checked = 0
    for p in monitor.predict(samples.attributes[rng.choice(len(samples), 20)]):
        np.testing.assert_array_equal(monitor.attributes_[p.local_indices], p.local_set)
        correction, expanded = monitor.correction_set(np.asarray(p.attributes))
        if p.local_set_expanded or expanded:
            continue
        # Projection onto the human-side coordinates never lengthens a distance.
        assert np.all(np.isin(p.local_indices, correction))
        assert correction.size > p.local_set_size
        checked += 1
    assert checked > 10


def test_exploration_picks_repeat_with_the_seed() -> None:
    samples = worked_samples()
    all_interfering = SampleBatch.from_attributes(
        samples.attributes, np.ones(len(samples), dtype=bool)
    )
    grid = TrainingGrid(velocities=(0.2, 0.6, 0.8, 1.0), lanes=(0.0, 1.0, 2.0, 3.0))

    def picks(seed: int) -> list[tuple[float, float] | None]:
        monitor = InterferenceMonitor(delta=50.0, min_local_size=10, random_state=seed)
        monitor.fit(all_interfering, grid)
        return [monitor.decide(ROBOT, [HUMAN]).command for _ in range(12)]

    assert picks(5) == picks(5)
    assert picks(5) != picks(6)


def test_whatif_chooses_the_cheapest_command_every_human_clears() -> None:
    samples = synthetic_samples(4000, 12, noise=0.02)
    monitor = InterferenceMonitor(correction="whatif", random_state=0).fit(samples, GRID)
    robot = RobotState(position=[0.0, 0.0], heading=0.0, velocity=[0.8, 0.0])
    humans = [
        TrackedHuman(human_id=1, position=[2.0, 0.5], velocity=[-0.5, 0.0]),
        TrackedHuman(human_id=2, position=[3.0, -1.0], velocity=[-0.6, 0.2]),
    ]
    decision = monitor.decide(robot, humans)
    assert decision.any_interfering
    options = decision.whatif
    assert options, "an interfering prediction must trigger the what-if search"
    costs = [o.cost for o in options]
    assert costs == sorted(costs)
    for rejected in options[:-1]:
        assert not rejected.admissible and rejected.predictions[-1].interfering
        assert "rejected (human" in rejected.render()
    if decision.action == "correct":
        chosen = options[-1]
        assert chosen.admissible and decision.command == chosen.command
        assert len(chosen.predictions) == len(humans)
        v, lane = chosen.command
        rows = np.array([p.attributes for p in chosen.predictions])
        assert np.all(rows[:, ATTRIBUTE_INDEX["v_r"]] == pytest.approx(v))
        assert np.all(rows[:, ATTRIBUTE_INDEX["lane"]] == lane)
        assert not any(p.interfering for p in monitor.predict(rows))
    else:
        assert decision.action == "failsafe" and len(options) == len(GRID.commands())
