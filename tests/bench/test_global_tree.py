"""The global-tree ablation monitor: one tree, its explanations and the grid counterfactual."""

from __future__ import annotations

import numpy as np
import pytest

from interpnav.config import MonitorConfig
from interpnav.monitor import MonitorError
from interpnav.monitor.global_tree import GlobalTreeMonitor
from interpnav.monitor.rules import leaf_path
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

GRID = TrainingGrid()
D, V_R, LANE = ATTRIBUTE_INDEX["d"], ATTRIBUTE_INDEX["v_r"], ATTRIBUTE_INDEX["lane"]


def samples(n: int = 4000, seed: int = 0, *, always_close: bool = False) -> SampleBatch:
    """Interfering exactly when the human is within 3 m, v_r >= 0.6 and lane >= 0."""
    rng = np.random.default_rng(seed)
    attributes = rng.uniform(-5.0, 5.0, (n, 8))
    attributes[:, D] = rng.uniform(0.5, 6.0, n)
    attributes[:, V_R] = rng.choice(np.asarray(GRID.velocities), n)
    attributes[:, LANE] = rng.choice(np.asarray(GRID.lanes), n)
    close = attributes[:, D] < 3.0
    interfering = close & (attributes[:, V_R] >= 0.6) & (attributes[:, LANE] >= 0.0)
    if always_close:
        interfering = close
    return SampleBatch.from_attributes(attributes, interfering)


def robot(speed: float = 0.6) -> RobotState:
    return RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([speed, 0.0]))


def human(human_id: int, x: float, y: float = 0.0) -> TrackedHuman:
    return TrackedHuman(human_id=human_id, position=np.array([x, y]), velocity=np.array([-1.0, 0]))


@pytest.fixture(scope="module")
def monitor() -> GlobalTreeMonitor:
    return GlobalTreeMonitor(max_depth=6, random_state=0).fit(samples(), GRID)


def test_predictions_explanations_and_counterfactuals_come_from_the_one_tree(
    monitor: GlobalTreeMonitor,
) -> None:
    rows = samples(200, seed=1).attributes
    predictions = monitor.predict(rows)
    expected = monitor.tree_.predict(rows.astype(np.float32))
    assert [p.interfering for p in predictions] == [bool(e) for e in expected]
    for row, p in zip(rows[:20], predictions[:20], strict=True):
        assert list(p.decision_path) == leaf_path(monitor.arrays_, row)
        values = dict(zip(ATTRIBUTE_NAMES, (float(v) for v in row), strict=True))
        assert p.explanation.contains(values)
        assert p.counterfactuals and all(c.interfering != p.interfering for c in p.counterfactuals)
        assert not any(c.contains(values) for c in p.counterfactuals)
        assert p.local_set_size == 4000


def test_a_close_fast_human_is_corrected_to_the_nearest_admissible_grid_command(
    monitor: GlobalTreeMonitor,
) -> None:
    decision = monitor.decide(robot(0.6), [human(7, 2.0)])
    assert decision.predictions[0].interfering
    assert decision.action == "correct"
    # (0.4, 0) and (0.6, -1) both change the command by 0.25; the higher velocity wins.
    assert decision.command == (0.6, -1.0)
    assert decision.correction is None
    assert len(decision.whatif) == len(GRID.commands())
    observed = np.array(decision.predictions[0].attributes)
    for option in decision.whatif:
        v, lane = option.command
        assert option.admissible == (v < 0.6 or lane < 0.0)
        query = np.array(option.predictions[0].attributes)
        # Only the two controllable attributes change in the counterfactual.
        np.testing.assert_array_equal(
            np.delete(query, [V_R, LANE]), np.delete(observed, [V_R, LANE])
        )
        assert (query[V_R], query[LANE]) == (v, lane)
    admissible = [o for o in decision.whatif if o.admissible]
    assert decision.whatif[: len(admissible)] == tuple(admissible)
    costs = [round(o.cost, 12) for o in admissible]
    assert costs == sorted(costs)


def test_every_human_must_be_non_interfering_for_a_command_to_be_admissible(
    monitor: GlobalTreeMonitor,
) -> None:
    decision = monitor.decide(robot(0.6), [human(1, 2.0), human(2, 1.5, 0.5)])
    assert len(decision.predictions) == 2
    for option in decision.whatif:
        assert option.admissible == all(not p.interfering for p in option.predictions)


def test_nominal_when_nobody_is_close_or_in_range(monitor: GlobalTreeMonitor) -> None:
    assert monitor.decide(robot(), [human(1, 4.5)]).action == "nominal"
    assert monitor.decide(robot(), []).action == "nominal"
    beyond = monitor.decide(robot(), [human(1, 2.0, 5.0)])  # 5.4 m away, out of sensing range
    assert beyond.action == "nominal" and beyond.predictions == ()


def test_failsafe_when_every_grid_command_interferes() -> None:
    always = GlobalTreeMonitor(random_state=0, failsafe_speed_mps=0.05)
    always.fit(samples(always_close=True), GRID)
    decision = always.decide(robot(0.6), [human(3, 2.0)])
    assert decision.action == "failsafe"
    assert decision.command == (0.05, 0.0)
    assert decision.reactive_avoidance
    assert not any(o.admissible for o in decision.whatif)


def test_from_config_takes_the_local_trees_limits() -> None:
    config = MonitorConfig(max_depth=3, min_samples_leaf=5, failsafe_speed_mps=0.2)
    m = GlobalTreeMonitor.from_config(config, sensing_range_m=4.0, random_state=1)
    assert (m.max_depth, m.min_samples_leaf, m.failsafe_speed_mps, m.sensing_range_m) == (
        3,
        5,
        0.2,
        4.0,
    )
    assert m.fit(samples(), GRID).tree_.get_depth() <= 3


def test_bad_input_is_a_monitor_error() -> None:
    with pytest.raises(MonitorError, match="not fitted"):
        GlobalTreeMonitor().decide(robot(), [])
    one_class = SampleBatch.from_attributes(np.ones((10, 8)), np.zeros(10, dtype=bool))
    with pytest.raises(MonitorError, match="both classes"):
        GlobalTreeMonitor().fit(one_class, GRID)
    with pytest.raises(MonitorError, match="max_depth"):
        GlobalTreeMonitor(max_depth=0).fit(samples(), GRID)
    fitted = GlobalTreeMonitor(random_state=0).fit(samples(), GRID)
    with pytest.raises(MonitorError, match="shape"):
        fitted.predict(np.ones((2, 7)))


def test_the_grid_is_inferred_from_the_samples() -> None:
    fitted = GlobalTreeMonitor(random_state=0).fit(samples())
    assert fitted.grid_ == GRID


# ------------------------------------------------------------------ the planner


def test_global_tree_planner_corrects_through_the_monitored_planners_ghost() -> None:
    from interpnav.planners.global_tree import GlobalTreePlanner
    from interpnav.sim import HumanSpec, World

    monitor = GlobalTreeMonitor(random_state=0).fit(samples(), GRID)
    planner = GlobalTreePlanner(monitor)
    assert planner.name == "global-tree"
    # A person all but standing 6 m ahead on the robot's line: within 3 m the tree says
    # "interfering at v_r >= 0.6 in lane >= 0", and the nearest admissible command is lane -1.
    person = HumanSpec(0, start=(6.0, 0.0), goal=(6.0, 30.0), preferred_speed_mps=0.02)
    world = World(
        [person], robot_start=(0.0, 0.0), robot_goal=(12.0, 0.0), robot_initial_speed_mps=0.6
    )
    obs = world.reset(seed=0)
    planner.reset(obs, np.random.default_rng(0))
    outputs = []
    while not (world.terminated or world.truncated):
        output = planner.act(obs)
        outputs.append(output)
        obs = world.step(output.command).observation
    decisions = [o.decision for o in outputs if o.decision is not None]
    corrections = [d for d in decisions if d.action == "correct"]
    assert corrections and corrections[0].command == (0.6, -1.0)
    assert corrections[0].whatif and corrections[0].correction is None
    ghosts = [o.ghost_position for o in outputs if o.ghost_position is not None]
    assert ghosts and ghosts[0][1] == pytest.approx(-1.0)
    assert any(o.query_is_ghost for o in outputs)
    record = world.episode()
    passing = np.abs(record.robot_position[:, 0] - 6.0) < 0.3
    assert np.all(record.robot_position[passing, 1] < -0.7)  # passes the person in lane -1


def test_global_tree_planner_needs_a_fitted_monitor_and_does_not_learn() -> None:
    from interpnav.planners.global_tree import GlobalTreePlanner
    from interpnav.planners.monitored import MonitoredPlanner
    from interpnav.types import InterpnavError

    with pytest.raises(InterpnavError, match="fitted"):
        GlobalTreePlanner(GlobalTreeMonitor())
    fitted = GlobalTreeMonitor(random_state=0).fit(samples(), GRID)
    with pytest.raises(InterpnavError, match="learning off"):
        MonitoredPlanner(SampleBatch.empty(), GRID, decision_source=fitted, learning=True)
