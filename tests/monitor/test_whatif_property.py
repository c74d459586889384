"""The what-if choice is admissible under the very predictions the Decision reports (issue 10)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from monitor_synthetic import GRID, random_scene, synthetic_samples

from interpnav.monitor import InterferenceMonitor
from interpnav.types import ATTRIBUTE_INDEX, RobotState, TrackedHuman

SETTINGS = settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=[HealthCheck.too_slow],
)


def test_whatif_choice_is_admissible_under_its_reported_predictions() -> None:
    # Each example checks the branch it lands in; the searched one, which the test is about,
    # must be reached by several examples, so that no draw of the strategy skips it quietly.
    actions: list[str] = []

    @SETTINGS
    @given(seed=st.integers(0, 10_000), n_humans=st.integers(1, 4), noise=st.floats(0.0, 0.3))
    def check(seed: int, n_humans: int, noise: float) -> None:
        samples = synthetic_samples(2500, seed, noise=noise)
        monitor = InterferenceMonitor(correction="whatif", random_state=seed).fit(samples, GRID)
        robot, humans = random_scene(np.random.default_rng(seed), n_humans)
        decision = monitor.decide(robot, humans)
        if not decision.any_interfering:
            assert decision.action == "nominal" and not decision.whatif
            actions.append("not searched")
            return
        actions.append(decision.action)
        assert decision.whatif, "an interfering prediction must trigger the what-if search"
        for option in decision.whatif:
            reported = [p.interfering for p in option.predictions]
            # Each option's reported predictions are what the monitor predicts for its rows.
            rows = np.array([p.attributes for p in option.predictions])
            assert [p.interfering for p in monitor.predict(rows)] == reported
            v, lane = option.command
            np.testing.assert_allclose(rows[:, ATTRIBUTE_INDEX["v_r"]], v)
            np.testing.assert_array_equal(rows[:, ATTRIBUTE_INDEX["lane"]], lane)
            if option.admissible:
                assert len(option.predictions) == n_humans and not any(reported)
            else:
                assert any(reported)  # rejected by an interfering person, with that person's rule
                blocker = next(p for p in option.predictions if p.interfering)
                assert blocker.explanation.interfering
        if decision.action == "correct":
            chosen = next(o for o in decision.whatif if o.command == decision.command)
            assert chosen.admissible
            assert all(o.cost >= chosen.cost for o in decision.whatif if o.admissible)
        else:
            assert decision.action == "failsafe"
            assert not any(o.admissible for o in decision.whatif)

    check()
    assert actions.count("correct") >= 5, f"too few searched examples: {actions}"


def test_whatif_choice_does_not_depend_on_the_order_people_are_given_in() -> None:
    # People who rejected a cheaper command are asked first; that may change which person a
    # rejection names, never which commands are admissible, so never the choice.
    searched = 0
    for seed in range(12):
        samples = synthetic_samples(2500, seed, noise=0.1)
        monitor = InterferenceMonitor(correction="whatif", random_state=seed).fit(samples, GRID)
        rng = np.random.default_rng(seed)
        robot = RobotState(position=[0.0, 0.0], heading=0.0, velocity=[0.8, 0.0])
        humans = [
            TrackedHuman(
                human_id=i,
                position=robot.position + rng.uniform([0.5, -2.0], [4.0, 2.0]),
                velocity=rng.uniform(-1.0, 1.0, 2),
            )
            for i in range(2 + seed % 4)
        ]
        forward = monitor.decide(robot, humans)
        backward = monitor.decide(robot, humans[::-1])
        assert (forward.action, forward.command) == (backward.action, backward.command)
        assert [o.command for o in forward.whatif] == [o.command for o in backward.whatif]
        assert [o.admissible for o in forward.whatif] == [o.admissible for o in backward.whatif]
        searched += len(forward.whatif) > 1
    assert searched >= 3  # the search ran past its first option in several cases
