"""The monitor benchmarks' shared workload: crowd observations and resampled libraries.

``decision_latency.py``, ``ball_index.py`` and ``learning_stall.py`` time the monitor on the
same observations (simulated crossing crowds past a straight robot) and on libraries drawn
from the default one, so they share these rather than import each other.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from interpnav.monitor import Decision
from interpnav.sim import HumanSpec, World
from interpnav.types import (
    ATTRIBUTE_INDEX,
    Command,
    LaneFrame,
    RobotState,
    SampleBatch,
    TrackedHuman,
)

#: Robot speed of the crowd runs, m/s (a grid speed, as a straight robot would hold).
ROBOT_SPEED_MPS = 0.6
#: Length of the robot's straight run, m.
RUN_LENGTH_M = 16.0
#: Jitter added to resampled samples: position (m), heading (deg), speeds (m/s).
JITTER_POSITION_M = 0.02
JITTER_HEADING_DEG = 1.0
JITTER_SPEED_MPS = 0.02

Snapshot = tuple[RobotState, tuple[TrackedHuman, ...], LaneFrame]


def crowd_run(n_people: int, rng: np.random.Generator) -> list[Snapshot]:
    """One run of a crossing crowd past a straight robot: every step's (robot, humans, frame).

    People start 4-7 m to one side of the robot's line and walk to the other side, at
    0.8-1.5 m/s, appearing during the first 8 s, their crossing points spread along the run.
    """
    humans = []
    for i in range(n_people):
        x = rng.uniform(2.0, RUN_LENGTH_M - 2.0)
        side = float(rng.choice([-1.0, 1.0]))
        humans.append(
            HumanSpec(
                i,
                start=(x + rng.normal(0.0, 1.5), side * rng.uniform(4.0, 7.0)),
                goal=(x + rng.normal(0.0, 1.5), -side * rng.uniform(4.0, 7.0)),
                preferred_speed_mps=rng.uniform(0.8, 1.5),
                start_time_s=rng.uniform(0.0, 8.0),
            )
        )
    world = World(
        humans, robot_start=(0.0, 0.0), robot_goal=(RUN_LENGTH_M, 0.0), shadow=False, record=False
    )
    observation = world.reset(seed=int(rng.integers(2**31)))
    frame = observation.lane_frame
    steps: list[Snapshot] = []
    while not (world.terminated or world.truncated):
        steps.append((observation.robot, observation.humans, frame))
        observation = world.step(Command(speed=ROBOT_SPEED_MPS)).observation
    return steps


def observations(n_humans: int, n_wanted: int, seed: int) -> list[Snapshot]:
    """``n_wanted`` consecutive-step snapshots with the ``n_humans`` nearest people in range."""
    rng = np.random.default_rng(seed)
    n_people = max(6, 4 * n_humans)
    out: list[Snapshot] = []
    while len(out) < n_wanted:
        for step in crowd_run(n_people, rng):
            robot, humans, frame = step
            if len(humans) < n_humans:
                continue
            distance = [float(np.hypot(*(h.position - robot.position))) for h in humans]
            nearest = tuple(humans[i] for i in np.argsort(distance, kind="stable")[:n_humans])
            out.append((robot, nearest, frame))
            if len(out) == n_wanted:
                break
    return out


def resampled(base: SampleBatch, n: int, rng: np.random.Generator) -> SampleBatch:
    """``n`` samples from ``base``: a subsample when ``n <= len(base)``, else resampled with a
    small jitter on the continuous human-side attributes (``d`` kept equal to ``|(dx, dy)|``)."""
    if n <= len(base):
        pick = np.sort(rng.choice(len(base), size=n, replace=False))
        return SampleBatch.from_attributes(base.attributes[pick], base.interfering[pick])
    pick = rng.integers(0, len(base), size=n)
    a = base.attributes[pick].copy()
    dx, dy, theta = ATTRIBUTE_INDEX["dx"], ATTRIBUTE_INDEX["dy"], ATTRIBUTE_INDEX["theta"]
    a[:, dx] += rng.normal(0.0, JITTER_POSITION_M, n)
    a[:, dy] += rng.normal(0.0, JITTER_POSITION_M, n)
    a[:, ATTRIBUTE_INDEX["d"]] = np.hypot(a[:, dx], a[:, dy])
    a[:, theta] = (a[:, theta] + rng.normal(0.0, JITTER_HEADING_DEG, n) + 180.0) % 360.0 - 180.0
    a[:, ATTRIBUTE_INDEX["d_dot"]] += rng.normal(0.0, JITTER_SPEED_MPS, n)
    v_h = ATTRIBUTE_INDEX["v_h"]
    a[:, v_h] = np.abs(a[:, v_h] + rng.normal(0.0, JITTER_SPEED_MPS, n))
    return SampleBatch.from_attributes(a, base.interfering[pick])


def comparable(decision: Decision) -> dict[str, Any]:
    """A decision's JSON form without its timings."""
    data = decision.to_dict()
    data.pop("timings_ms")
    return data
