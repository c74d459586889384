"""The global-tree ablation: ONE tree fitted once on the whole dataset (paper Sec. IV-B's foil).

The paper builds local trees at run time because "a global DT for the entire training set can
often return inaccurate and imprecise predictions and explanations due to the presence of
irrelevant data". :class:`GlobalTreeMonitor` measures that claim: it answers the same
questions as :class:`~interpnav.monitor.InterferenceMonitor` -- a :class:`Decision` with one
:class:`Prediction` per human, its explanation (the leaf box) and counterfactuals (every leaf
of the other class) -- from one CART tree fitted at :meth:`GlobalTreeMonitor.fit` with the
same depth and leaf limits as the local trees, so that locality is the only difference.

Correction is the counterfactual over the controllable attributes: every grid command
``(v_r, lane)`` is put in place of the robot's two attributes of every human's observation
(the six human-side attributes kept as observed), the global tree judges each, a command is
admissible when every human is then predicted non-interfering, and the admissible command
closest to the current one is chosen (:func:`~interpnav.monitor.command_change`; ties to the
higher velocity, then the lower lane). With none admissible the monitor fails safe. The
options are reported as :class:`WhatIfOption` values, best first. The tree never learns: there
is no online validation and no exploration.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from typing import Literal, Self

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from interpnav.config import MonitorConfig
from interpnav.monitor.attributes import nearest_lane, observation_rows, within_range
from interpnav.monitor.correction import command_change
from interpnav.monitor.inputs import check_decision_inputs
from interpnav.monitor.monitor import Decision, MonitorError, Prediction, WhatIfOption
from interpnav.monitor.rules import Rule, TreeArrays, class_label, leaf_rule, leaves_of
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    FloatArray,
    LaneFrame,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

__all__ = ["GlobalTreeMonitor"]

Action = Literal["nominal", "correct", "explore", "failsafe"]
_V_R = ATTRIBUTE_INDEX["v_r"]
_LANE = ATTRIBUTE_INDEX["lane"]
#: More distinct values than this in the samples means there is no grid to infer.
_MAX_GRID_VALUES = 50


def _grid_of(samples: SampleBatch) -> TrainingGrid:
    """The distinct ``v_r`` and ``lane`` values of the generated samples (or of all)."""
    generated = samples.source == "generated"
    base = samples.attributes[generated] if np.any(generated) else samples.attributes
    velocities = np.unique(base[:, _V_R])
    lanes = np.unique(base[:, _LANE])
    if max(velocities.size, lanes.size) > _MAX_GRID_VALUES:
        raise MonitorError(
            "cannot infer the training grid from the samples (too many distinct v_r or lane "
            "values); pass grid=TrainingGrid(...) to fit"
        )
    return TrainingGrid(
        velocities=tuple(float(v) for v in velocities), lanes=tuple(float(x) for x in lanes)
    )


class GlobalTreeMonitor:
    """Predicts, explains and corrects interference with one tree on the whole dataset.

    Parameters
    ----------
    max_depth : int or None
        Depth limit of the tree (the local trees' limit by default).
    min_samples_leaf : int
        Minimum samples per leaf.
    failsafe_speed_mps : float
        Speed of the fail-safe order, m/s.
    sensing_range_m : float
        People farther than this are ignored, m.
    random_state : int or None
        Seed of the tree's tie-breaking among equally good splits.
    """

    def __init__(
        self,
        *,
        max_depth: int | None = 6,
        min_samples_leaf: int = 1,
        failsafe_speed_mps: float = 0.1,
        sensing_range_m: float = 5.0,
        random_state: int | None = None,
    ) -> None:
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.failsafe_speed_mps = failsafe_speed_mps
        self.sensing_range_m = sensing_range_m
        self.random_state = random_state

    @classmethod
    def from_config(
        cls,
        config: MonitorConfig,
        *,
        sensing_range_m: float = 5.0,
        random_state: int | None = None,
    ) -> GlobalTreeMonitor:
        """A global-tree monitor with the tree limits of a :class:`MonitorConfig`."""
        return cls(
            max_depth=config.max_depth,
            min_samples_leaf=config.min_samples_leaf,
            failsafe_speed_mps=config.failsafe_speed_mps,
            sensing_range_m=sensing_range_m,
            random_state=random_state,
        )

    # ------------------------------------------------------------------ fitting

    def fit(self, samples: SampleBatch, grid: TrainingGrid | None = None) -> Self:
        """Fit the one tree on every sample.

        Parameters
        ----------
        samples : SampleBatch
            The global dataset; both classes must be present.
        grid : TrainingGrid, optional
            The training commands; by default the distinct ``v_r`` and ``lane`` values of the
            generated samples.

        Returns
        -------
        self
        """
        if self.max_depth is not None and self.max_depth < 1:
            raise MonitorError(f"max_depth must be >= 1 or None, got {self.max_depth}")
        if self.min_samples_leaf < 1:
            raise MonitorError(f"min_samples_leaf must be >= 1, got {self.min_samples_leaf}")
        if not (math.isfinite(self.failsafe_speed_mps) and self.failsafe_speed_mps >= 0):
            raise MonitorError(f"failsafe_speed_mps must be >= 0, got {self.failsafe_speed_mps}")
        if not (math.isfinite(self.sensing_range_m) and self.sensing_range_m > 0):
            raise MonitorError(f"sensing_range_m must be > 0, got {self.sensing_range_m}")
        if not isinstance(samples, SampleBatch):
            raise MonitorError(f"fit expects a SampleBatch, got {type(samples).__name__}")
        labels = samples.interfering
        n_interfering = int(np.count_nonzero(labels))
        if n_interfering in (0, len(samples)):
            raise MonitorError(
                f"the global tree needs both classes; the {len(samples)} samples are all "
                f"{class_label(n_interfering > 0).lower()}"
            )
        self.grid_ = grid if grid is not None else _grid_of(samples)
        self.tree_ = DecisionTreeClassifier(
            criterion="gini",
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.random_state,
        ).fit(samples.attributes, labels)
        self.n_samples_ = len(samples)
        arrays = TreeArrays.from_estimator(self.tree_)
        self.arrays_ = arrays
        paths = leaves_of(arrays)
        self.leaf_paths_: dict[int, tuple[int, ...]] = {
            leaf: tuple(path) for leaf, path in paths.items()
        }
        self.leaf_rules_: dict[int, Rule] = {
            leaf: leaf_rule(arrays, path, ATTRIBUTE_NAMES) for leaf, path in paths.items()
        }
        true_column = int(np.flatnonzero(self.tree_.classes_)[0])
        value = self.tree_.tree_.value[:, 0, :]
        self.leaf_probability_: FloatArray = np.asarray(
            value[:, true_column] / value.sum(axis=1), dtype=np.float64
        )
        # Counterfactuals of a leaf are every leaf of the other class: two fixed tuples.
        self._counterfactuals = {
            cls: tuple(rule for rule in self.leaf_rules_.values() if rule.interfering != cls)
            for cls in (False, True)
        }
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "tree_"):
            raise MonitorError("the GlobalTreeMonitor is not fitted; call fit(samples) first")

    # ------------------------------------------------------------------ prediction

    def _leaves(self, rows: FloatArray) -> np.ndarray:
        # apply() rounds to float32 as the tree does, the same leaf as rules.leaf_path.
        return np.asarray(self.tree_.apply(np.asarray(rows, dtype=np.float32)))

    def _prediction(self, row: FloatArray, leaf: int, human_id: int | None) -> Prediction:
        rule = self.leaf_rules_[leaf]
        return Prediction(
            human_id=human_id,
            attributes=tuple(float(v) for v in row),
            interfering=rule.interfering,
            probability=float(self.leaf_probability_[leaf]),
            explanation=rule,
            counterfactuals=self._counterfactuals[rule.interfering],
            local_set_size=self.n_samples_,
            local_set_expanded=False,
            one_class=False,
            leaf_id=int(leaf),
            decision_path=self.leaf_paths_[leaf],
            tree=self.tree_,
        )

    def predict(self, attributes: FloatArray) -> list[Prediction]:
        """Global-tree predictions for attribute rows of shape (n, 8) or (8,)."""
        self._check_fitted()
        rows = np.asarray(attributes, dtype=np.float64)
        rows = rows[None, :] if rows.ndim == 1 else rows
        if rows.ndim != 2 or rows.shape[1] != len(ATTRIBUTE_NAMES) or not np.all(np.isfinite(rows)):
            raise MonitorError(
                f"predict expects finite attributes of shape (n, {len(ATTRIBUTE_NAMES)}), "
                f"got shape {rows.shape}"
            )
        return [
            self._prediction(row, int(leaf), None)
            for row, leaf in zip(rows, self._leaves(rows), strict=True)
        ]

    # ------------------------------------------------------------------ decision

    def current_command_of(
        self, robot: RobotState, frame: LaneFrame | None = None
    ) -> tuple[float, float]:
        """The robot's (speed m/s, lane m): its speed and its offset rounded to a grid lane."""
        self._check_fitted()
        frame = frame if frame is not None else LaneFrame()
        lateral = float(frame.to_frame(robot.position)[1])
        return robot.speed, float(nearest_lane(lateral, self.grid_.lanes))

    def counterfactual_commands(
        self,
        rows: FloatArray,
        human_ids: Sequence[int | None],
        current: tuple[float, float],
    ) -> list[WhatIfOption]:
        """Every grid command judged by the global tree for every human, best first.

        Parameters
        ----------
        rows : array of shape (h, 8)
            The humans' observed attributes.
        human_ids : sequence of int
            Their track ids, aligned with ``rows``.
        current : tuple of (float, float)
            The current (speed m/s, lane m).

        Returns
        -------
        list of WhatIfOption
            Admissible first, then by the change from ``current``, then by higher velocity
            and lower lane; ``cost`` is that change (dimensionless).
        """
        self._check_fitted()
        commands = self.grid_.commands()
        h = rows.shape[0]
        queries = np.repeat(rows[None, :, :], len(commands), axis=0)  # (c, h, 8)
        queries[:, :, _V_R] = np.array([c[0] for c in commands])[:, None]
        queries[:, :, _LANE] = np.array([c[1] for c in commands])[:, None]
        flat = queries.reshape(-1, rows.shape[1])
        leaves = self._leaves(flat).reshape(len(commands), h)
        options = []
        for k, command in enumerate(commands):
            predictions = tuple(
                self._prediction(queries[k, i], int(leaves[k, i]), human_ids[i]) for i in range(h)
            )
            options.append(
                WhatIfOption(
                    command=command,
                    admissible=not any(p.interfering for p in predictions),
                    cost=command_change(command, current, self.grid_),
                    predictions=predictions,
                )
            )
        return sorted(
            options,
            key=lambda o: (not o.admissible, round(o.cost, 12), -o.command[0], o.command[1]),
        )

    def decide(
        self,
        robot: RobotState,
        humans: Sequence[TrackedHuman],
        *,
        frame: LaneFrame | None = None,
        current_command: tuple[float, float] | None = None,
    ) -> Decision:
        """Predict, explain and, if needed, correct at one instant (see the module docstring).

        The parameters are those of :meth:`InterferenceMonitor.decide
        <interpnav.monitor.monitor.InterferenceMonitor.decide>`; the returned
        :class:`~interpnav.monitor.results.Decision` has ``correction`` None and the options
        in ``whatif``.
        """
        start = _time.perf_counter()
        self._check_fitted()
        given = check_decision_inputs(robot, humans, current_command)
        frame = frame if frame is not None else LaneFrame()
        current = given if given is not None else self.current_command_of(robot, frame)
        in_range = within_range(robot, humans, self.sensing_range_m)
        rows = observation_rows(robot, in_range, self.grid_.lanes, frame)
        ids = [h.human_id for h in in_range]
        predictions = (
            tuple(
                self._prediction(row, int(leaf), human_id)
                for row, leaf, human_id in zip(rows, self._leaves(rows), ids, strict=True)
            )
            if in_range
            else ()
        )
        predicted_ms = (_time.perf_counter() - start) * 1e3

        def finish(
            action: Action,
            command: tuple[float, float] | None,
            reason: str,
            whatif: tuple[WhatIfOption, ...] = (),
        ) -> Decision:
            total = (_time.perf_counter() - start) * 1e3
            return Decision(
                action=action,
                command=command,
                current_command=current,
                predictions=predictions,
                correction=None,
                whatif=whatif,
                reactive_avoidance=action == "failsafe",
                reason=reason,
                timings_ms={
                    "neighbourhood": 0.0,
                    "local_trees": predicted_ms,
                    "correction": total - predicted_ms,
                    "total": total,
                },
            )

        if not predictions:
            return finish("nominal", None, "no human within sensing range")
        if not any(p.interfering for p in predictions):
            return finish("nominal", None, "the global tree predicts no human interfering")
        options = tuple(self.counterfactual_commands(rows, ids, current))
        if options[0].admissible:
            return finish(
                "correct",
                options[0].command,
                "the grid command closest to the current one that the global tree predicts "
                "non-interfering for every human",
                options,
            )
        return finish(
            "failsafe",
            (self.failsafe_speed_mps, current[1]),
            "the global tree predicts every grid command interfering for some human",
            options,
        )
