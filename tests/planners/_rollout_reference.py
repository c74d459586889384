"""The rollout loop as numpy array expressions: the reference the compiled kernel must equal.

:func:`interpnav.planners.rollout.rollout` ran this loop, all candidates at once, until its
loop moved into :mod:`interpnav.planners._rollout_kernel` (one candidate at a time, 7x
faster); ``test_rollout.py`` checks the two equal bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from interpnav.config import PlannerConfig, RobotConfig
from interpnav.planners.pursuit import GOAL_CREEP_MPS, GOAL_DECEL_MPS2
from interpnav.planners.rollout import Rollouts
from interpnav.types import FloatArray


def array_rollout(
    start: FloatArray,
    speed_mps: float,
    commands: FloatArray,
    *,
    steps: int,
    dt_s: float,
    planner: PlannerConfig,
    robot: RobotConfig,
    goal_x_m: float,
    heading_rad: float = 0.0,
    omega_radps: float = 0.0,
    velocity: FloatArray | None = None,
    goal_tolerance_m: float = 0.2,
    spot_turn_retreat: bool = False,
) -> Rollouts:
    """:func:`interpnav.planners.rollout.rollout`, as array expressions over the candidates."""
    n = commands.shape[0]
    target_speed = np.abs(commands[:, 0])
    # A negative speed follows the lane line away from the goal (its look-ahead point behind).
    forward = commands[:, 0] >= 0.0
    lane = commands[:, 1]
    x = np.full(n, float(start[0]))
    y = np.full(n, float(start[1]))
    heading = np.full(n, float(heading_rad))
    omega = np.full(n, float(omega_radps))
    speed = np.full(n, float(speed_mps))
    if velocity is None:
        velocity = speed_mps * np.array([math.cos(heading_rad), math.sin(heading_rad)])
    vx = np.full(n, float(velocity[0]))
    vy = np.full(n, float(velocity[1]))
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    vxs: list[FloatArray] = []
    vys: list[FloatArray] = []
    dv = robot.max_accel_mps2 * dt_s
    dw = robot.max_angular_accel_radps2 * dt_s
    top, max_omega = robot.max_speed_mps, robot.max_omega_radps
    omni = robot.model == "omni"
    # np.minimum(np.maximum(a, low), high) is np.clip(a, low, high), value for value, at a
    # fraction of its call overhead: this loop is most of a dt-rh decision's time.
    to_goal = np.hypot(goal_x_m - x, y)
    arrived = to_goal <= goal_tolerance_m
    arrived_x, arrived_y = x, y
    cos_heading, sin_heading = np.cos(heading), np.sin(heading)
    for _ in range(steps):
        lookahead = np.minimum(
            np.maximum(planner.lookahead_gain_s * np.abs(speed), planner.lookahead_min_m),
            planner.lookahead_max_m,
        )
        ahead = np.maximum(np.minimum(lookahead, np.maximum(goal_x_m - x, 0.0)), 1e-3)
        ox = np.where(forward, ahead, -lookahead)
        oy = lane - y
        # The planner's stop at the goal (pursuit.stopping_speed), within the model's limit.
        stopping = np.where(
            forward,
            np.maximum(np.sqrt(2.0 * GOAL_DECEL_MPS2 * to_goal), GOAL_CREEP_MPS),
            np.inf,
        )
        wanted = np.minimum(np.maximum(np.minimum(target_speed, stopping), 0.0), top)
        if omni:
            norm = np.hypot(ox, oy)
            wx = wanted * ox / norm
            wy = wanted * oy / norm
            cx, cy = wx - vx, wy - vy
            change = np.hypot(cx, cy)
            scale = np.where(change > dv, dv / np.maximum(change, 1e-12), 1.0)
            vx, vy = vx + cx * scale, vy + cy * scale
            total = np.hypot(vx, vy)
            cap = np.where(total > top, top / np.maximum(total, 1e-12), 1.0)
            vx, vy = vx * cap, vy * cap
            speed = np.hypot(vx, vy)
            x, y = x + vx * dt_s, y + vy * dt_s
        else:
            c, s_ = cos_heading, sin_heading
            lateral = -s_ * ox + c * oy
            distance_sq = ox**2 + oy**2
            curvature = 2.0 * lateral / distance_sq
            behind = (c * ox + s_ * oy) < 0.0
            curvature = np.where(
                behind,
                np.copysign(np.maximum(np.abs(curvature), 2.0 / np.sqrt(distance_sq)), lateral),
                curvature,
            )
            turn = np.minimum(np.maximum(curvature * wanted, -max_omega), max_omega)
            if spot_turn_retreat:
                spot = behind & ~forward
                turn = np.where(spot, np.copysign(max_omega, lateral), turn)
                wanted = np.where(spot, 0.0, wanted)
            omega = np.minimum(
                np.maximum(omega + np.minimum(np.maximum(turn - omega, -dw), dw), -max_omega),
                max_omega,
            )
            speed = np.minimum(
                np.maximum(speed + np.minimum(np.maximum(wanted - speed, -dv), dv), 0.0), top
            )
            middle = heading + 0.5 * omega * dt_s
            heading = heading + omega * dt_s
            x = x + speed * dt_s * np.cos(middle)
            y = y + speed * dt_s * np.sin(middle)
            cos_heading, sin_heading = np.cos(heading), np.sin(heading)
            vx, vy = speed * cos_heading, speed * sin_heading
        if arrived.any():  # who had arrived before this step stays where they arrived
            x = np.where(arrived, arrived_x, x)
            y = np.where(arrived, arrived_y, y)
            vx = np.where(arrived, 0.0, vx)
            vy = np.where(arrived, 0.0, vy)
        to_goal = np.hypot(goal_x_m - x, y)
        arrived = arrived | (to_goal <= goal_tolerance_m)
        arrived_x, arrived_y = x, y
        xs.append(x)
        ys.append(y)
        vxs.append(vx)
        vys.append(vy)
    positions = np.stack((np.stack(xs, axis=1), np.stack(ys, axis=1)), axis=2)
    velocities = np.stack((np.stack(vxs, axis=1), np.stack(vys, axis=1)), axis=2)
    return Rollouts(positions=positions, velocities=velocities, dt_s=dt_s, final_speed=speed)
