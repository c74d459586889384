"""Input checks of the monitor and its error type."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    N_ATTRIBUTES,
    FloatArray,
    InterpnavError,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

__all__ = [
    "MonitorError",
    "check_attributes",
    "check_decision_inputs",
    "check_parameters",
    "infer_grid",
]

#: More distinct values than this in 'generated' samples means there is no grid to infer.
_MAX_GRID_VALUES = 50


class MonitorError(InterpnavError):
    """Bad input to the monitor, or a monitor used before ``fit``."""


def check_attributes(values: object, what: str) -> FloatArray:
    """Attributes as an (n, 8) float array; a clear error for a wrong shape or a non-finite."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MonitorError(f"{what}: attributes must be numbers ({exc})") from None
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != N_ATTRIBUTES:
        raise MonitorError(
            f"{what}: attributes must have {N_ATTRIBUTES} values "
            f"({', '.join(ATTRIBUTE_NAMES)}) per row, got shape {array.shape}"
        )
    finite = np.isfinite(array)
    if not np.all(finite):
        row, column = (int(i) for i in np.argwhere(~finite)[0])
        raise MonitorError(
            f"{what}: attribute {ATTRIBUTE_NAMES[column]!r} of row {row} is {array[row, column]}"
        )
    return array


def infer_grid(samples: SampleBatch) -> TrainingGrid:
    """The training grid: the distinct ``v_r`` and ``lane`` values of the 'generated' samples
    (of all samples when none is 'generated')."""
    generated = samples.source == "generated"
    base = samples.attributes[generated] if np.any(generated) else samples.attributes
    velocities = np.unique(base[:, ATTRIBUTE_INDEX["v_r"]])
    lanes = np.unique(base[:, ATTRIBUTE_INDEX["lane"]])
    for name, values in (("v_r", velocities), ("lane", lanes)):
        if values.size > _MAX_GRID_VALUES:
            raise MonitorError(
                f"cannot infer the training grid: the samples have {values.size} distinct "
                f"{name} values; pass grid=TrainingGrid(...) to fit"
            )
    try:
        return TrainingGrid(
            velocities=tuple(float(v) for v in velocities), lanes=tuple(float(x) for x in lanes)
        )
    except InterpnavError as exc:
        raise MonitorError(f"cannot infer the training grid from the samples: {exc}") from None


def check_parameters(params: Mapping[str, Any]) -> None:
    """A :class:`MonitorError` naming the first parameter of the monitor out of its range.

    Parameters
    ----------
    params : mapping
        The monitor's constructor parameters by name (its ``vars``).
    """
    delta = params["delta"]
    min_local_size, max_depth = params["min_local_size"], params["max_depth"]
    min_samples_leaf, criterion = params["min_samples_leaf"], params["criterion"]
    correction, failsafe_speed_mps = params["correction"], params["failsafe_speed_mps"]
    sensing_range_m = params["sensing_range_m"]
    if delta is not None and not (math.isfinite(delta) and delta > 0):
        raise MonitorError(f"delta must be a positive number or None, got {delta}")
    if min_local_size < 1:
        raise MonitorError(f"min_local_size must be >= 1, got {min_local_size}")
    if max_depth is not None and max_depth < 1:
        raise MonitorError(f"max_depth must be >= 1 or None, got {max_depth}")
    if min_samples_leaf < 1:
        raise MonitorError(f"min_samples_leaf must be >= 1, got {min_samples_leaf}")
    if criterion not in ("node-risk", "laplace"):
        raise MonitorError(f"criterion must be 'node-risk' or 'laplace', got {criterion}")
    if correction not in ("tree", "whatif"):
        raise MonitorError(f"correction must be 'tree' or 'whatif', got {correction}")
    query = params.get("query", "teleport")
    if query not in ("teleport", "command"):
        raise MonitorError(f"query must be 'teleport' or 'command', got {query}")
    if not (math.isfinite(failsafe_speed_mps) and failsafe_speed_mps >= 0):
        raise MonitorError(f"failsafe_speed_mps must be >= 0, got {failsafe_speed_mps}")
    if not (math.isfinite(sensing_range_m) and sensing_range_m > 0):
        raise MonitorError(f"sensing_range_m must be > 0, got {sensing_range_m}")


def check_decision_inputs(
    robot: object, humans: Sequence[object], current_command: tuple[float, float] | None
) -> tuple[float, float] | None:
    """A :class:`MonitorError` for a decision asked about anything but a :class:`RobotState`
    and :class:`TrackedHuman` objects, or with a non-finite command; the command as floats."""
    if not isinstance(robot, RobotState):
        raise MonitorError(f"decide expects a RobotState, got {type(robot).__name__}")
    current = None
    if current_command is not None:
        current = (float(current_command[0]), float(current_command[1]))
        if not all(math.isfinite(c) for c in current):
            raise MonitorError(f"current_command must be finite, got {current_command}")
    for human in humans:
        if not isinstance(human, TrackedHuman):
            raise MonitorError(f"decide expects TrackedHuman, got {type(human).__name__}")
    return current
