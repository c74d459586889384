"""The compiled rollout loop of :func:`interpnav.planners.rollout.rollout`.

One candidate at a time, the same IEEE operations in the same order as the array expressions
it replaces (``np.minimum``/``np.maximum`` keep their first argument on a tie, as here), so the
rollouts are equal bit for bit (``tests/planners/test_rollout.py`` checks it against the array
version kept there). numba compiles without ``fastmath``: no reassociation, no fused
multiply-add.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from interpnav.types import FloatArray


@njit(cache=True, nogil=True, inline="always")
def _max(a: float, b: float) -> float:
    return a if a >= b else b


@njit(cache=True, nogil=True, inline="always")
def _min(a: float, b: float) -> float:
    return a if a <= b else b


@njit(cache=True, nogil=True)
def rollout_loop(
    commands: FloatArray,
    start_x: float,
    start_y: float,
    heading0: float,
    omega0: float,
    speed0: float,
    vx0: float,
    vy0: float,
    steps: int,
    dt_s: float,
    lookahead_gain_s: float,
    lookahead_min_m: float,
    lookahead_max_m: float,
    goal_decel_mps2: float,
    goal_creep_mps: float,
    goal_x_m: float,
    goal_tolerance_m: float,
    max_accel_mps2: float,
    max_angular_accel_radps2: float,
    top: float,
    max_omega: float,
    omni: bool,
    spot_turn_retreat: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions (n, steps, 2), velocities (n, steps, 2) and final speeds (n,) of the rollouts."""
    n = commands.shape[0]
    positions = np.empty((n, steps, 2))
    velocities = np.empty((n, steps, 2))
    final_speed = np.empty(n)
    dv = max_accel_mps2 * dt_s
    dw = max_angular_accel_radps2 * dt_s
    for i in range(n):
        target_speed = abs(commands[i, 0])
        forward = commands[i, 0] >= 0.0
        lane = commands[i, 1]
        x = start_x
        y = start_y
        heading = heading0
        omega = omega0
        speed = speed0
        vx = vx0
        vy = vy0
        to_goal = math.hypot(goal_x_m - x, y)
        arrived = to_goal <= goal_tolerance_m
        arrived_x = x
        arrived_y = y
        cos_heading = math.cos(heading)
        sin_heading = math.sin(heading)
        for k in range(steps):
            lookahead = _min(_max(lookahead_gain_s * abs(speed), lookahead_min_m), lookahead_max_m)
            ahead = _max(_min(lookahead, _max(goal_x_m - x, 0.0)), 1e-3)
            ox = ahead if forward else -lookahead
            oy = lane - y
            if forward:
                stopping = _max(math.sqrt(2.0 * goal_decel_mps2 * to_goal), goal_creep_mps)
            else:
                stopping = np.inf
            wanted = _min(_max(_min(target_speed, stopping), 0.0), top)
            if omni:
                norm = math.hypot(ox, oy)
                wx = wanted * ox / norm
                wy = wanted * oy / norm
                cx = wx - vx
                cy = wy - vy
                change = math.hypot(cx, cy)
                scale = dv / _max(change, 1e-12) if change > dv else 1.0
                vx = vx + cx * scale
                vy = vy + cy * scale
                total = math.hypot(vx, vy)
                cap = top / _max(total, 1e-12) if total > top else 1.0
                vx = vx * cap
                vy = vy * cap
                speed = math.hypot(vx, vy)
                x = x + vx * dt_s
                y = y + vy * dt_s
            else:
                c = cos_heading
                s_ = sin_heading
                lateral = -s_ * ox + c * oy
                distance_sq = ox * ox + oy * oy
                curvature = 2.0 * lateral / distance_sq
                behind = (c * ox + s_ * oy) < 0.0
                if behind:
                    curvature = math.copysign(
                        _max(abs(curvature), 2.0 / math.sqrt(distance_sq)), lateral
                    )
                turn = _min(_max(curvature * wanted, -max_omega), max_omega)
                if spot_turn_retreat and behind and not forward:
                    turn = math.copysign(max_omega, lateral)
                    wanted = 0.0
                omega = _min(_max(omega + _min(_max(turn - omega, -dw), dw), -max_omega), max_omega)
                speed = _min(_max(speed + _min(_max(wanted - speed, -dv), dv), 0.0), top)
                middle = heading + 0.5 * omega * dt_s
                heading = heading + omega * dt_s
                x = x + speed * dt_s * math.cos(middle)
                y = y + speed * dt_s * math.sin(middle)
                cos_heading = math.cos(heading)
                sin_heading = math.sin(heading)
                vx = speed * cos_heading
                vy = speed * sin_heading
            if arrived:  # who had arrived before this step stays where they arrived
                x = arrived_x
                y = arrived_y
                vx = 0.0
                vy = 0.0
            to_goal = math.hypot(goal_x_m - x, y)
            arrived = arrived or to_goal <= goal_tolerance_m
            arrived_x = x
            arrived_y = y
            positions[i, k, 0] = x
            positions[i, k, 1] = y
            velocities[i, k, 0] = vx
            velocities[i, k, 1] = vy
        final_speed[i] = speed
    return positions, velocities, final_speed
