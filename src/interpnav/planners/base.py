"""The one interface every planner implements, and what it reports each step.

A planner is reset at the start of an episode with the first observation and a seeded
generator (its only source of randomness), then asked for a command at every control step.
Besides the command it reports what it is doing -- the ghost it pursues, the monitor's
decision, the samples it learned -- so that runs can be recorded, explained and drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from interpnav.monitor import Decision
from interpnav.types import Command, FloatArray, Observation, SampleBatch

__all__ = ["Mode", "Planner", "PlannerOutput"]

#: What a planner is doing at a step: driving its nominal command, pursuing a ghost that
#: carries a correction (or the return to nominal), exploring an untried command, failing
#: safe, or reacting to people directly (the reactive baselines).
Mode = Literal["nominal", "correct", "explore", "failsafe", "reactive"]


@dataclass(frozen=True, eq=False)
class PlannerOutput:
    """A planner's answer for one control step.

    Parameters
    ----------
    command : Command
        What the robot should do; the robot model enforces its limits.
    mode : Mode
        What the planner is doing.
    ghost_position : array of shape (2,) or None
        The ghost the robot pursues, world frame, m; None when there is none.
    decision : Decision or None
        The monitor's decision, when the planner asked it this step.
    decision_ms : float or None
        Wall time of this step's decision work (monitor and correction), ms; None when no
        decision was made this step.
    query_is_ghost : bool
        The monitor was asked with the ghost's state instead of the robot's.
    learned : SampleBatch
        Samples the planner's online validation produced this step (to persist).
    return_check : Decision or None
        The monitor's decision on the nominal command, when the planner asked it whether it
        may return to nominal this step.
    """

    command: Command
    mode: Mode = "nominal"
    ghost_position: FloatArray | None = None
    decision: Decision | None = None
    decision_ms: float | None = None
    query_is_ghost: bool = False
    learned: SampleBatch = field(default_factory=SampleBatch.empty)
    return_check: Decision | None = None

    def __post_init__(self) -> None:
        if self.ghost_position is not None:
            ghost = np.asarray(self.ghost_position, dtype=np.float64).reshape(-1)
            if ghost.shape != (2,):
                raise ValueError(f"ghost_position must have shape (2,), got {ghost.shape}")
            object.__setattr__(self, "ghost_position", ghost)


@runtime_checkable
class Planner(Protocol):
    """A robot planner: ``reset`` once per episode, then ``act`` every control step."""

    #: Short name used on the command line and in tables (``dt``, ``straight``, ...).
    name: str

    def reset(self, observation: Observation, rng: np.random.Generator) -> None:
        """Start an episode at ``observation``; ``rng`` is the planner's only randomness."""
        ...

    def act(self, observation: Observation) -> PlannerOutput:
        """The command for this control step, and what the planner is doing."""
        ...
