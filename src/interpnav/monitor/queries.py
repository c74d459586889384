"""Questions about candidate commands without teleporting the robot (issue 18).

Two libraries, two ways of asking "what if the robot followed ``(v, lane)``?":

``teleport`` (the paper's library, ``library_kind == "paper"``)
    The paper's robot never leaves its lane, so its samples say what happens to a robot that
    *is* in a lane at a speed: the question moves the robot there (its along-track position
    kept, laterally in the lane, driving along the line at ``v``) and asks with that made-up
    state. This is what the what-if and the ghost queries of the monitored planner do.
``command`` (the counterfactual library, ``library_kind == "counterfactual"``)
    The counterfactual library forks each encounter and drives the robot, from its real pose
    and speed, under every command; its samples carry the robot's *real* geometry, the command
    it tracks as ``v_r`` and its outcome. The question keeps the robot where it is and only
    states the command: :func:`command_rows`.

In the counterfactual library ``lane`` is the **lateral displacement the command still asks
for**: the commanded lane line minus the robot's current lateral offset from the start-goal
line, rounded to the nearest lane of the lane set -- not the commanded lane line itself. The
reason: ``dx``, ``dy`` and ``theta`` are relative to the robot, and the robot's own offset from
the start-goal line is no attribute. Under the lane line, "lane = 1 m" would mean "move 1 m
left" for a robot on the line, "stay" for one already at 1 m and "move 1 m right" for one at
2 m; with the same ``dy`` the three have different outcomes and no tree can tell them apart.
Under the displacement, "lane = 1 m" means "end up 1 m to the left of where I am" whatever the
offset, which, with ``dy`` the person's lateral position relative to the robot, is exactly what
decides whether the robot moves towards the person or away -- a split on ``lane`` then says
what a lane change does. A robot that holds its lane asks ``lane = 0``.

A library of one kind asked in the other kind's mode gives answers about another question
(the paper's ``lane`` is an offset, not a displacement; its ``v_r`` the speed driven, not the
speed wanted); :func:`require_library_kind` makes that an :class:`~interpnav.types.
InterpnavError` instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from interpnav.monitor.attributes import attributes_batch, nearest_lane
from interpnav.types import (
    ATTRIBUTE_INDEX,
    LIBRARY_KINDS,
    N_ATTRIBUTES,
    FloatArray,
    InterpnavError,
    LaneFrame,
    LibraryKind,
    RobotState,
    TrackedHuman,
)

__all__ = [
    "QUERY_MODE_OF_KIND",
    "QueryMode",
    "command_columns",
    "command_rows",
    "displacement_of",
    "lane_line_of",
    "query_mode_of",
    "require_library_kind",
]

#: ``teleport``: the robot is moved into the candidate lane (the paper's library);
#: ``command``: the robot's real geometry and the candidate command (the counterfactual one).
QueryMode = Literal["teleport", "command"]
#: The query mode each kind of library answers.
QUERY_MODE_OF_KIND: dict[str, QueryMode] = {"paper": "teleport", "counterfactual": "command"}

_V_R = ATTRIBUTE_INDEX["v_r"]
_LANE = ATTRIBUTE_INDEX["lane"]


def query_mode_of(library_kind: str) -> QueryMode:
    """The query mode a library of ``library_kind`` answers ("teleport" or "command").

    Raises
    ------
    InterpnavError
        For a kind that is neither "paper" nor "counterfactual".
    """
    if library_kind not in LIBRARY_KINDS:
        raise InterpnavError(
            f"unknown library kind {library_kind!r} (known: {', '.join(LIBRARY_KINDS)})"
        )
    return QUERY_MODE_OF_KIND[library_kind]


def require_library_kind(library_kind: str, mode: QueryMode, *, what: str = "this query") -> None:
    """Raise unless a library of ``library_kind`` answers queries of ``mode``.

    Parameters
    ----------
    library_kind : {"paper", "counterfactual"}
        The kind of the training library (``DatasetMetadata.library_kind``).
    mode : {"teleport", "command"}
        How the question is asked.
    what : str
        What asks, for the message.

    Raises
    ------
    InterpnavError
        One line naming the kind, the mode and the kind the mode needs.
    """
    answered = query_mode_of(library_kind)
    if answered != mode:
        needed = next(k for k, m in QUERY_MODE_OF_KIND.items() if m == mode)
        raise InterpnavError(
            f"{what} asks in {mode!r} mode, which needs a {needed!r} library, but the library "
            f"is {library_kind!r} (its samples answer {answered!r} queries: "
            + (
                "lane is the displacement the command asks for"
                if library_kind == "counterfactual"
                else "lane is the robot's offset, the robot teleported into it"
            )
            + ")"
        )


def displacement_of(
    lane_line_m: FloatArray | float, lateral_m: FloatArray | float, lanes_m: tuple[float, ...]
) -> FloatArray:
    """The counterfactual ``lane`` attribute: lane line minus lateral offset, to the lane set.

    Parameters
    ----------
    lane_line_m : float or array
        Commanded lane line(s), lateral offset in the start-goal frame, m.
    lateral_m : float or array (broadcast with ``lane_line_m``)
        The robot's current lateral offset, m.
    lanes_m : tuple of float
        The lane set, m.

    Returns
    -------
    array
        ``nearest_lane(lane_line - lateral)``, m (ties to the lower lane).
    """
    return nearest_lane(
        np.asarray(lane_line_m, dtype=np.float64) - np.asarray(lateral_m, dtype=np.float64),
        lanes_m,
    )


def lane_line_of(displacement_m: float, lateral_m: float, lanes_m: tuple[float, ...]) -> float:
    """The lane line to track for a counterfactual ``lane`` (a displacement), m.

    Parameters
    ----------
    displacement_m : float
        The displacement a correction asks for, m.
    lateral_m : float
        The robot's lateral offset now, m.
    lanes_m : tuple of float
        The lane set, m: the line is the lane of it nearest ``lateral + displacement``, so a
        correction asked again a step later, from a slightly moved robot, names the same line
        (and the robot stays within the lanes the paper's planner uses).
    """
    return float(nearest_lane(float(lateral_m) + float(displacement_m), lanes_m))


def command_columns(
    rows: FloatArray,
    lateral_m: FloatArray,
    commands: FloatArray,
    lanes_m: tuple[float, ...],
) -> FloatArray:
    """Real-geometry rows repeated for every command, ``v_r`` and ``lane`` set from it.

    The one definition of a counterfactual row, shared by the library generator and the
    queries.

    Parameters
    ----------
    rows : array of shape (n, 8)
        Attributes of the real situation (:func:`~interpnav.monitor.attributes.
        attributes_batch` of the real robot and people); their ``v_r`` and ``lane`` are
        replaced.
    lateral_m : array of shape (n,)
        The robot's lateral offset in the start-goal frame for each row, m.
    commands : array of shape (k, 2)
        ``(v, lane line)`` of each command, (m/s, m).
    lanes_m : tuple of float
        The lane set, m.

    Returns
    -------
    array of shape (k * n, 8)
        Row ``c * n + j`` is row ``j`` under command ``c``: ``v_r = v``, ``lane =``
        :func:`displacement_of` ``(lane line, lateral)``.
    """
    base = np.asarray(rows, dtype=np.float64).reshape(-1, N_ATTRIBUTES)
    cmd = np.asarray(commands, dtype=np.float64).reshape(-1, 2)
    lateral = np.asarray(lateral_m, dtype=np.float64).reshape(-1)
    n, k = base.shape[0], cmd.shape[0]
    if lateral.shape[0] != n:
        raise InterpnavError(f"command_columns got {n} rows but {lateral.shape[0]} offsets")
    out = np.tile(base, (k, 1))
    out[:, _V_R] = np.repeat(cmd[:, 0], n)
    out[:, _LANE] = displacement_of(np.repeat(cmd[:, 1], n), np.tile(lateral, k), lanes_m)
    return out


def command_rows(
    robot: RobotState,
    humans: Sequence[TrackedHuman],
    commands: FloatArray,
    *,
    lanes_m: tuple[float, ...],
    library_kind: LibraryKind | str,
    frame: LaneFrame | None = None,
) -> FloatArray:
    """Attribute rows of the robot's real situation under each candidate command.

    Parameters
    ----------
    robot : RobotState
        The robot's real state (never a ghost's): position, velocity and heading give ``dx``,
        ``dy``, ``theta``, ``d`` and ``d_dot`` as :func:`~interpnav.monitor.attributes.
        attributes_batch` computes them.
    humans : sequence of TrackedHuman, length n
        The people asked about (tracked position and velocity).
    commands : array of shape (k, 2)
        Candidate ``(v, lane)``: speed to track (m/s) and lane line of the start-goal frame
        to track (m), as the planners command them.
    lanes_m : tuple of float
        The library's lane set, m.
    library_kind : {"counterfactual"}
        The training library's kind; anything but "counterfactual" is an error (a paper
        library answers teleport queries only).
    frame : LaneFrame, optional
        The start-goal frame; the world frame by default.

    Returns
    -------
    array of shape (k * n, 8)
        Row ``c * n + j``: person ``j`` under command ``c``; the six human-side attributes of
        every command are those of the real situation, ``v_r = v`` and ``lane`` the
        displacement ``nearest_lane(lane line - lateral offset)`` (m).

    Raises
    ------
    InterpnavError
        For a library of another kind, or commands not of shape (k, 2).
    """
    require_library_kind(str(library_kind), "command", what="command_rows")
    cmd = np.asarray(commands, dtype=np.float64)
    if cmd.ndim != 2 or cmd.shape[1] != 2:
        raise InterpnavError(f"commands must have shape (k, 2), got {cmd.shape}")
    if not np.all(np.isfinite(cmd)):
        raise InterpnavError("commands must be finite")
    frame = frame if frame is not None else LaneFrame()
    n = len(humans)
    if n == 0:
        return np.zeros((0, N_ATTRIBUTES))
    rows = attributes_batch(
        np.repeat(robot.position[None, :], n, axis=0),
        np.repeat(robot.velocity[None, :], n, axis=0),
        np.full(n, robot.motion_heading),
        np.array([h.position for h in humans]),
        np.array([h.velocity for h in humans]),
        lanes_m,
        frame,
    )
    lateral = float(frame.to_frame(robot.position)[1])
    return command_columns(rows, np.full(n, lateral), cmd, lanes_m)
