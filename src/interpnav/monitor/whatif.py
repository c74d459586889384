"""The what-if correction: grid commands judged by the local trees, cheapest first.

The monitor's alternative to the paper's correction tree (``correction="whatif"``): instead of
reading a command from the best non-interfering leaf of a tree over the pooled correction
sets, it asks every human's local tree about the situation each grid command would put the
robot in, and takes the cheapest command that every tree predicts non-interfering
(``docs/architecture.md``, "One decision").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from interpnav.monitor.attributes import attributes_batch
from interpnav.monitor.neighbourhood import AttributeScaler
from interpnav.monitor.queries import QueryMode, command_rows
from interpnav.monitor.results import Action, Prediction, WhatIfOption
from interpnav.types import FloatArray, LaneFrame, RobotState, TrackedHuman, TrainingGrid

__all__ = ["whatif_choice", "whatif_options"]

#: Judges one attribute row for one human, around the row's embedded point.
Judge = Callable[[FloatArray, int, FloatArray], Prediction]


def whatif_options(
    robot: RobotState,
    humans: Sequence[TrackedHuman],
    frame: LaneFrame,
    current: tuple[float, float],
    interfering_now: Sequence[bool],
    *,
    grid: TrainingGrid,
    scaler: AttributeScaler,
    judge: Judge,
    query: QueryMode = "teleport",
) -> list[WhatIfOption]:
    """Grid commands in order of cost, judged until the first admissible one.

    The cost of ``(v, lane)`` is ``(v_max - v) / v_span + |lane| / lane_span
    + |v - v_now| / v_span + |lane - lane_now| / lane_span`` (velocity deficit, offset from
    the start-goal line, change from the current command; spans of the training grid);
    equal costs go to the higher speed. For each command in that order, each human's
    attributes are recomputed as if the robot stood at its current ``x`` (in the start-goal
    frame) in that lane, moving along the line at that speed, and predicted by their local
    tree; a command is rejected at its first interfering human (that prediction is its
    explanation) and the first command with every human non-interfering is chosen, so
    every cheaper command is listed with its reason. The lowest grid speed in the current
    lane is the yield option.

    Which command is chosen does not depend on the order the humans are asked in, only
    on how many predictions it takes: the people who rejected a cheaper command are asked
    first, those who rejected one in the nearest lane before the others (then the nearest
    speed, then the latest), then those predicted interfering at the current command
    (``interfering_now``, one per human), then the rest in the order given. In the crowds
    of ``benchmarks/decision_latency.py`` this asks ~20% fewer questions than asking the
    latest rejecter first (p95 34 against 47 per decision with 25 commands). A rejection's
    predictions are listed in the order asked; an admissible option's in the order given.
    What-if predictions carry their explanation, not counterfactuals.

    Parameters
    ----------
    robot : RobotState
        The robot (or its ghost).
    humans : sequence of TrackedHuman
        The people in sensing range.
    frame : LaneFrame
        The start-goal frame.
    current : tuple of (float, float)
        The command now followed, (m/s, m).
    interfering_now : sequence of bool
        Each human's prediction at the current command.
    grid : TrainingGrid
        The commands to judge.
    scaler : AttributeScaler
        The monitor's normalization (rows are embedded once, all together).
    judge : callable
        ``judge(row, human_id, point)``: the local tree's prediction for one row.
    query : {"teleport", "command"}
        "teleport" (the paper's library): the robot moved into each command's lane, as above;
        "command" (a counterfactual library): the robot's real geometry with the command's
        ``v_r`` and lane displacement (:func:`~interpnav.monitor.queries.command_rows`).

    Returns
    -------
    list of WhatIfOption
        Cheapest first; the last is admissible when any command was.
    """
    robot_frame = frame.to_frame(robot.position)
    heading = frame.angle  # the training runs drive along the start-goal line
    direction = np.array([math.cos(heading), math.sin(heading)])
    v_span = (grid.velocities[-1] - grid.velocities[0]) or 1.0
    lane_span = (grid.lanes[-1] - grid.lanes[0]) or 1.0
    v_max = grid.velocities[-1]

    def cost(command: tuple[float, float]) -> float:
        v, lane = command
        return (
            (v_max - v) / v_span
            + abs(lane) / lane_span
            + abs(v - current[0]) / v_span
            + abs(lane - current[1]) / lane_span
        )

    commands = sorted(grid.commands(), key=lambda c: (round(cost(c), 12), -c[0]))
    n = len(humans)
    n_commands = len(commands)
    # Every (command, human) row at once: row k * n + j is command k, human j.
    command_array = np.asarray(commands, dtype=np.float64).reshape(n_commands, 2)
    lateral = np.column_stack([np.full(n_commands, robot_frame[0]), command_array[:, 1]])
    positions = frame.to_world(lateral)
    velocities = command_array[:, 0:1] * direction[None, :]
    rows = (
        attributes_batch(
            np.repeat(positions, n, axis=0),
            np.repeat(velocities, n, axis=0),
            np.full(n_commands * n, heading),
            np.tile(np.array([h.position for h in humans]), (n_commands, 1)),
            np.tile(np.array([h.velocity for h in humans]), (n_commands, 1)),
            grid.lanes,
            frame,
        )
        if query == "teleport"
        else command_rows(  # issue 18: no teleport, the real robot under each command
            robot,
            humans,
            command_array,
            lanes_m=grid.lanes,
            library_kind="counterfactual",
            frame=frame,
        )
    )
    points = scaler.embed(rows)
    ids = [int(h.human_id) for h in humans]
    # Who is asked after the people who rejected a cheaper command.
    asking = [j for j in range(n) if interfering_now[j]]
    asking += [j for j in range(n) if not interfering_now[j]]
    options: list[WhatIfOption] = []
    # (lane, speed, command number, human) of every rejection so far.
    rejections: list[tuple[float, float, int, int]] = []
    for k, (v, lane) in enumerate(commands):
        judged: dict[int, Prediction] = {}
        blocker: int | None = None
        # Interference hinges on where the robot would be, so whoever rejected the most
        # similar command is the likeliest to reject this one.
        # Each blocker by its most similar rejection (keys are distinct: one per command).
        nearest: dict[int, tuple[float, float, int]] = {}
        for r_lane, r_v, r_k, r_blocker in rejections:
            key = (abs(r_lane - lane), abs(r_v - v), -r_k)
            held = nearest.get(r_blocker)
            if held is None or key < held:
                nearest[r_blocker] = key
        first = sorted(nearest, key=nearest.__getitem__)
        for j in first + [j for j in asking if j not in first]:
            r = k * n + j
            judged[j] = judge(rows[r], ids[j], points[r])
            if judged[j].interfering:
                blocker = j
                break
        if blocker is None:
            options.append(
                WhatIfOption(
                    command=(v, lane),
                    admissible=True,
                    cost=cost((v, lane)),
                    predictions=tuple(judged[j] for j in range(n)),
                )
            )
            break
        options.append(
            WhatIfOption(
                command=(v, lane),
                admissible=False,
                cost=cost((v, lane)),
                predictions=tuple(judged.values()),
            )
        )
        rejections.append((lane, v, k, blocker))
    return options


def whatif_choice(
    options: Sequence[WhatIfOption], failsafe: tuple[float, float]
) -> tuple[Action, tuple[float, float], str]:
    """The action, command and reason of a what-if search's outcome: the admissible option
    it ended on, or the fail-safe ``(speed m/s, lane m)`` when none was."""
    if options and options[-1].admissible:
        return (
            "correct",
            options[-1].command,
            "the cheapest command every human's local tree predicts non-interfering",
        )
    return "failsafe", failsafe, "no grid command is predicted non-interfering for every human"
