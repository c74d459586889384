"""A synthetic labelled dataset with a known structure, for the monitor's tests."""

from __future__ import annotations

import numpy as np

from interpnav.types import ATTRIBUTE_INDEX, RobotState, SampleBatch, TrackedHuman, TrainingGrid

GRID = TrainingGrid()


def synthetic_samples(n: int, seed: int, *, noise: float = 0.05) -> SampleBatch:
    """``n`` samples on the default training grid, interfering when the human is ahead, closing
    in, and laterally close to the robot's lane at speed above 0.5 m/s; ``noise`` flips labels."""
    rng = np.random.default_rng(seed)
    attributes = np.empty((n, 8))
    dx = rng.uniform(-5.0, 5.0, n)
    dy = rng.uniform(-5.0, 5.0, n)
    attributes[:, ATTRIBUTE_INDEX["dx"]] = dx
    attributes[:, ATTRIBUTE_INDEX["dy"]] = dy
    attributes[:, ATTRIBUTE_INDEX["theta"]] = rng.uniform(-180.0, 180.0, n)
    attributes[:, ATTRIBUTE_INDEX["d"]] = np.hypot(dx, dy)
    attributes[:, ATTRIBUTE_INDEX["d_dot"]] = rng.uniform(-1.5, 1.5, n)
    attributes[:, ATTRIBUTE_INDEX["v_h"]] = rng.uniform(0.5, 1.5, n)
    v_r = rng.choice(np.asarray(GRID.velocities), n)
    lane = rng.choice(np.asarray(GRID.lanes), n)
    attributes[:, ATTRIBUTE_INDEX["v_r"]] = v_r
    attributes[:, ATTRIBUTE_INDEX["lane"]] = lane
    interfering = (
        (dx > 0.0)
        & (attributes[:, ATTRIBUTE_INDEX["d_dot"]] < 0.0)
        & (np.abs(dy + lane) < 2.0)
        & (v_r > 0.5)
    )
    flip = rng.random(n) < noise
    return SampleBatch.from_attributes(attributes, interfering ^ flip)


def random_scene(rng: np.random.Generator, n_humans: int) -> tuple[RobotState, list[TrackedHuman]]:
    """A robot at 0.8 m/s in a grid lane and ``n_humans`` people 0.5-4 m ahead of it, within
    2 m to either side, walking at up to 1 m/s per axis."""
    robot = RobotState(
        position=[0.0, float(rng.choice(GRID.lanes))], heading=0.0, velocity=[0.8, 0.0]
    )
    humans = [
        TrackedHuman(
            human_id=i,
            position=robot.position + rng.uniform([0.5, -2.0], [4.0, 2.0]),
            velocity=rng.uniform(-1.0, 1.0, 2),
        )
        for i in range(n_humans)
    ]
    return robot, humans
