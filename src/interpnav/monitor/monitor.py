"""The interference monitor: local trees, explanation, correction (paper Sec. IV-B to IV-F).

One decision (``docs/architecture.md``, "One decision"): attributes of every human within
sensing range -> the local set of each (samples within ``delta`` in normalized space, or the
nearest ``min_local_size``) -> a local CART tree on the raw attributes -> prediction,
explanation, counterfactuals; when any prediction is interfering, the correction tree on
``(v_r, lane)`` over the weighted union of the humans' correction sets
(:mod:`interpnav.monitor.correction_tree`) picks the best non-interfering leaf and its grid
command; with no such leaf, a command absent from the correction data (exploration), and with
none left, a fail-safe. With ``correction="whatif"`` the grid commands are judged by the local
trees instead (:mod:`interpnav.monitor.whatif`).

The samples and their indices live in a :class:`~interpnav.monitor.store.SampleStore`
(``store_``), the per-observation pipeline in a :class:`~interpnav.monitor.local_trees.
LocalTrees` (``trees_``); the answers are the value types of :mod:`interpnav.monitor.results`.

Fast path: the same decisions as :class:`interpnav.monitor.reference.ReferenceMonitor`, the
plain cKDTree + scikit-learn pipeline (a test checks the identity on recorded crowd
observations), from a compiled index walk per human and compiled trees equal, node for node,
to scikit-learn's; where it begins and ends: ``docs/architecture.md``, "The compiled path".
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from typing import ClassVar, Literal, Self

import numpy as np

from interpnav.config import MonitorConfig
from interpnav.monitor.attributes import nearest_lane, observation_rows, within_range
from interpnav.monitor.compiled import enabled as compiled_path_enabled
from interpnav.monitor.correction_tree import tree_choice
from interpnav.monitor.fast_cart import repeated_sum
from interpnav.monitor.inputs import (
    MonitorError,
    check_decision_inputs,
    check_parameters,
    infer_grid,
)
from interpnav.monitor.inputs import check_attributes as _check_attributes
from interpnav.monitor.local_trees import LocalTrees
from interpnav.monitor.neighbourhood import AttributeScaler, BufferedIndex, data_driven_delta
from interpnav.monitor.queries import (
    QueryMode,
    command_columns,
    displacement_of,
    lane_line_of,
)
from interpnav.monitor.results import (
    COUNTERFACTUALS_NOT_COMPUTED,
    Action,
    Correction,
    Decision,
    Prediction,
    WhatIfOption,
)
from interpnav.monitor.store import CorrectionSet, SampleStore
from interpnav.monitor.validation import outside_bounds
from interpnav.monitor.whatif import whatif_choice, whatif_options
from interpnav.types import (
    N_ATTRIBUTES,
    BoolArray,
    FloatArray,
    IntArray,
    LaneFrame,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

# The result types are re-exported: ``interpnav.monitor.monitor`` was their first home.
__all__ = [
    "COUNTERFACTUALS_NOT_COMPUTED",
    "TARGET_LOCAL_SIZE",
    "Correction",
    "CorrectionSet",
    "Decision",
    "InterferenceMonitor",
    "MonitorError",
    "Prediction",
    "WhatIfOption",
]

#: The data-driven ``delta`` makes a typical sample's ball hold about this many samples.
TARGET_LOCAL_SIZE = 300
#: Samples probed to measure the data-driven ``delta``.
_DELTA_PROBES = 200


class InterferenceMonitor:
    """Predicts, explains and corrects interference with local decision trees.

    Parameters
    ----------
    delta : float or None
        Neighbourhood radius in normalized attribute space (dimensionless). None: at fit, the
        median over 200 probe samples of the distance to their 300th nearest sample, so a
        typical observation's ball holds about 300 samples.
    min_local_size : int
        When fewer samples lie within ``delta``, the nearest ``min_local_size`` are taken.
    max_depth : int or None
        Depth limit of the local and correction trees.
    min_samples_leaf : int
        Minimum samples per leaf of the local and correction trees.
    criterion : {"node-risk", "laplace"}
        How the correction tree ranks its non-interfering leaves (see
        :mod:`interpnav.monitor.correction`).
    correction : {"tree", "whatif"}
        The paper's correction tree, or the what-if search over the grid.
    exploration : bool
        With no non-interfering leaf, try a grid command absent from the correction data.
    failsafe_speed_mps : float
        Speed of the fail-safe order, m/s.
    sensing_range_m : float
        Humans farther than this from the robot are ignored, m.
    random_state : int, Generator or None
        Seeds the tree seeds, the ``delta`` probes and the exploration draws.
    query : {"teleport", "command"}
        How a command is asked about (:mod:`interpnav.monitor.queries`): "teleport", the
        paper's library (the robot's ``v_r`` and lane offset; the what-if moves it into the
        lane); "command", a counterfactual library (the robot's real geometry, ``v_r`` and
        ``lane`` those of the command followed, ``lane`` a displacement; corrections are
        returned as lane lines).
    """

    def __init__(
        self,
        *,
        delta: float | None = None,
        min_local_size: int = 50,
        max_depth: int | None = 6,
        min_samples_leaf: int = 1,
        criterion: Literal["node-risk", "laplace"] = "node-risk",
        correction: Literal["tree", "whatif"] = "tree",
        exploration: bool = True,
        failsafe_speed_mps: float = 0.1,
        sensing_range_m: float = 5.0,
        random_state: int | np.random.Generator | None = None,
        query: QueryMode = "teleport",
    ) -> None:
        self.query = query
        self.delta = delta
        self.min_local_size = min_local_size
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.criterion = criterion
        self.correction = correction
        self.exploration = exploration
        self.failsafe_speed_mps = failsafe_speed_mps
        self.sensing_range_m = sensing_range_m
        self.random_state = random_state

    @classmethod
    def from_config(
        cls,
        config: MonitorConfig,
        *,
        sensing_range_m: float = 5.0,
        random_state: int | np.random.Generator | None = None,
        query: QueryMode = "teleport",
    ) -> InterferenceMonitor:
        """A monitor with the parameters of a :class:`~interpnav.config.MonitorConfig`."""
        return cls(
            query=query,
            delta=config.delta,
            min_local_size=config.min_local_size,
            max_depth=config.max_depth,
            min_samples_leaf=config.min_samples_leaf,
            criterion=config.criterion,
            correction=config.correction,
            exploration=config.exploration,
            failsafe_speed_mps=config.failsafe_speed_mps,
            sensing_range_m=sensing_range_m,
            random_state=random_state,
        )

    # ------------------------------------------------------------------ fitting and data

    #: Whether the monitor takes the compiled path when :mod:`interpnav.monitor.compiled` has
    #: it on (the reference pipeline never does).
    _compiled_path: ClassVar[bool] = True
    #: The per-observation pipeline ``fit`` makes (the reference's computes it the plain way).
    _local_trees: ClassVar[type[LocalTrees]] = LocalTrees

    def fit(self, samples: SampleBatch, grid: TrainingGrid | None = None) -> Self:
        """Learn the scales, index the samples and fix ``delta``.

        Parameters
        ----------
        samples : SampleBatch
            The global dataset, n >= 1 samples.
        grid : TrainingGrid, optional
            The training commands; by default the distinct ``v_r`` and ``lane`` values of the
            'generated' samples (of all samples when none is 'generated').

        Returns
        -------
        self
        """
        check_parameters(vars(self))
        if not isinstance(samples, SampleBatch):
            raise MonitorError(f"fit expects a SampleBatch, got {type(samples).__name__}")
        if len(samples) == 0:
            raise MonitorError("cannot fit the monitor on an empty dataset")
        self.grid_ = grid if grid is not None else infer_grid(samples)
        self._rng_ = np.random.default_rng(self.random_state)
        self.tree_seed_ = int(self._rng_.integers(0, 2**31 - 1))
        self.scaler_ = AttributeScaler.fit(samples.attributes)
        self.store_ = SampleStore(
            samples,
            self.scaler_,
            # The what-if search asks ~30 full-space balls a decision, the tree correction none.
            full_space_forest=self.correction == "whatif",
            compiled=self._compiled_path,
        )
        self.delta_ = float(self.delta) if self.delta is not None else self._measured_delta(samples)
        self.trees_ = self._local_trees(
            self.store_,
            self.scaler_,
            delta=self.delta_,
            min_local_size=self.min_local_size,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            tree_seed=self.tree_seed_,
            compiled=self._compiled_path,
        )
        if self._compiled_path and compiled_path_enabled():
            self._warm_up()
        return self

    def _measured_delta(self, samples: SampleBatch) -> float:
        """The data-driven ``delta``: a typical sample's ball holds ~``TARGET_LOCAL_SIZE``."""
        full = self.scaler_.embed(samples.attributes)
        # A KD tree for this alone: the decisions walk the compiled index.
        index = BufferedIndex(full)
        return data_driven_delta(
            index, full, target_size=TARGET_LOCAL_SIZE, n_probes=_DELTA_PROBES, rng=self._rng_
        )

    def _warm_up(self) -> None:
        """Run every compiled kernel of a decision once, on the fitted data.

        The first call of a numba kernel in a process loads its machine code from numba's disk
        cache; a robot's first decision with someone in range, the one that matters, paid
        ~50 ms for it (the demo's, measured). Pure: nothing fitted or drawn changes.
        """
        self.store_.warm_up(self.delta_)
        two_rows = np.zeros((2, N_ATTRIBUTES))
        two_rows[1] = 1.0
        both = np.array([False, True])
        # The local tree's kernel, as a decision calls it (loading it does not need two
        # classes: the whole kernel's machine code is loaded at its first call).
        self.trees_.local_tree(self.attributes_[0], np.zeros(1, dtype=np.int64), None)
        self.trees_.fit_correction_tree(two_rows[:, :2], both, np.ones(2))
        repeated_sum(1.0, 1)

    @property
    def n_samples_(self) -> int:
        """Number of samples the monitor holds."""
        return len(self.store_)

    @property
    def attributes_(self) -> FloatArray:
        """Every sample's attributes, shape ``(n_samples_, 8)``."""
        return self.store_.attributes

    @property
    def interfering_(self) -> BoolArray:
        """Every sample's label, shape ``(n_samples_,)``."""
        return self.store_.labels

    @property
    def index_(self) -> BufferedIndex:
        """A KD tree over every sample's normalized coordinates, full space; built on first use.

        The decisions do not use it (they walk the compiled index): the reference pipeline,
        :meth:`correction_set` and ``min_samples_leaf > 1`` do, so a monitor that needs
        neither does not hold it in memory nor rebuild it as samples are added.
        """
        self._check_fitted()
        return self.store_.kd_trees()[0]

    @property
    def human_index_(self) -> BufferedIndex:
        """The KD tree of :attr:`index_` in the human-side coordinates; built on first use."""
        self._check_fitted()
        return self.store_.kd_trees()[1]

    def _check_fitted(self) -> None:
        if not hasattr(self, "store_"):
            raise MonitorError("the InterferenceMonitor is not fitted; call fit(samples) first")

    def add_samples(self, samples: SampleBatch) -> None:
        """Grow the in-memory dataset and its indices (no full rebuild per addition).

        Parameters
        ----------
        samples : SampleBatch
            Labelled samples; the scales learned at fit are kept.
        """
        self._check_fitted()
        if not isinstance(samples, SampleBatch):
            raise MonitorError(f"add_samples expects a SampleBatch, got {type(samples).__name__}")
        self.store_.add(samples)

    def record_violation(
        self, attributes: FloatArray, *, human_id: int, time: float
    ) -> SampleBatch:
        """Case 1: the threshold was violated; add the recorded attributes as interfering.

        Parameters
        ----------
        attributes : array of shape (n, 8) or (8,)
            The attributes recorded before the violation.
        human_id : int
            The person it happened with.
        time : float
            Time of the violation, s.

        Returns
        -------
        SampleBatch
            The samples added (source 'threshold_violation'); the caller persists them.
        """
        rows = _check_attributes(attributes, "record_violation")
        batch = SampleBatch.from_attributes(
            rows,
            np.ones(rows.shape[0], dtype=bool),
            source="threshold_violation",
            human_id=human_id,
            time=time,
        )
        self.add_samples(batch)
        return batch

    def out_of_bounds(self, attributes: FloatArray, local_set: FloatArray) -> bool:
        """Case 2: whether an observation lies outside the per-attribute min/max of a local set.

        This equals the min/max over the local set's convex-hull vertices (paper Eq. 9).

        Parameters
        ----------
        attributes : array of shape (8,)
        local_set : array of shape (m, 8), m >= 1

        Returns
        -------
        bool
        """
        point = _check_attributes(attributes, "out_of_bounds observation")
        if point.shape[0] != 1:
            raise MonitorError(f"out_of_bounds takes one observation, got {point.shape[0]}")
        local = _check_attributes(local_set, "out_of_bounds local set")
        return outside_bounds(point[0], local)

    # ------------------------------------------------------------------ prediction

    def _predict_row(
        self,
        row: FloatArray,
        human_id: int | None,
        *,
        point: FloatArray | None = None,
        counterfactuals: bool = True,
    ) -> Prediction:
        """The prediction for one row, only its local set looked up."""
        return self.trees_.predict(
            row, human_id, correction_set=False, point=point, counterfactuals=counterfactuals
        )[0]

    def predict(self, attributes: FloatArray) -> list[Prediction]:
        """Local-tree predictions for attribute rows.

        Parameters
        ----------
        attributes : array of shape (n, 8) or (8,)
            Observations, units of :data:`~interpnav.types.ATTRIBUTE_UNITS`.

        Returns
        -------
        list of Prediction
            One per row, ``human_id`` None.
        """
        self._check_fitted()
        rows = _check_attributes(attributes, "predict")
        return [self._predict_row(row, None) for row in rows]

    def judge(
        self,
        rows: FloatArray,
        human_ids: Sequence[int],
        *,
        counterfactuals: bool = False,
    ) -> list[Prediction]:
        """Local-tree predictions for given (human, robot) attribute rows, one tree per row.

        What a planner asks about situations it predicts (the robot under a candidate command,
        a person extrapolated): each row is judged exactly as :meth:`decide` judges an observed
        one, around its own local set.

        Parameters
        ----------
        rows : array of shape (n, 8)
            Attributes, units of :data:`~interpnav.types.ATTRIBUTE_UNITS`.
        human_ids : sequence of int, length n
            The person each row is about.
        counterfactuals : bool
            Also list the opposite class's leaves (slower).

        Returns
        -------
        list of Prediction
            One per row, in order.
        """
        self._check_fitted()
        checked = _check_attributes(rows, "judge")
        if len(human_ids) != checked.shape[0]:
            raise MonitorError(f"judge got {checked.shape[0]} rows but {len(human_ids)} human ids")
        points = self.scaler_.embed(checked)
        return [
            self._predict_row(row, int(h), point=point, counterfactuals=counterfactuals)
            for row, point, h in zip(checked, points, human_ids, strict=True)
        ]

    # ------------------------------------------------------------------ correction

    def correction_set(self, attributes: FloatArray) -> tuple[IntArray, bool]:
        """:meth:`SampleStore.correction_set` of one observation, shape (8,): the indices of
        its correction set and whether the nearest were taken."""
        self._check_fitted()
        row = _check_attributes(attributes, "correction_set")[0]
        point = self.scaler_.embed(row[None, :], human_only=True)[0]
        return self.store_.correction_set(point, self.delta_, self.min_local_size)

    def correction_training_set(
        self, observations: FloatArray
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """:meth:`SampleStore.pooled_samples` of the correction sets of observations, shape
        (h, 8): ``(x, y, weight, owner)``, the weighted union the correction tree learns from."""
        rows = _check_attributes(observations, "correction_training_set")
        return self.store_.pooled_samples([self.correction_set(row)[0] for row in rows])

    def current_command_of(
        self, robot: RobotState, frame: LaneFrame | None = None
    ) -> tuple[float, float]:
        """The robot's (speed m/s, lane m): its speed and its offset rounded to a grid lane."""
        self._check_fitted()
        frame = frame if frame is not None else LaneFrame()
        lateral = float(frame.to_frame(robot.position)[1])
        return robot.speed, float(nearest_lane(lateral, self.grid_.lanes))

    def decide(
        self,
        robot: RobotState,
        humans: Sequence[TrackedHuman],
        *,
        frame: LaneFrame | None = None,
        current_command: tuple[float, float] | None = None,
        lane_blocked: Callable[[float], str] | None = None,
    ) -> Decision:
        """Predict, explain and, if needed, correct at one instant.

        Parameters
        ----------
        robot : RobotState
            The robot (or its ghost).
        humans : sequence of TrackedHuman
            Tracked people; those beyond ``sensing_range_m`` are ignored.
        frame : LaneFrame, optional
            The start-goal frame; the world frame by default.
        current_command : tuple of (float, float), optional
            The command now followed, (m/s, m); by default the robot's speed and lane.
        lane_blocked : callable, optional
            Why a lane line (m, in ``frame``) may not be taken, "" when it may: the tree
            correction then takes its best leaf whose lane is free, explores only free lanes,
            and its reason names the lanes it passed over. The monitor knows no map; the
            planner that does gives this (None: every lane is free).

        Returns
        -------
        Decision
        """
        start = _time.perf_counter()
        self._check_fitted()
        given = check_decision_inputs(robot, humans, current_command)
        frame = frame if frame is not None else LaneFrame()
        current = given if given is not None else self.current_command_of(robot, frame)
        in_range = within_range(robot, humans, self.sensing_range_m)
        timings = {"neighbourhood": 0.0, "local_trees": 0.0, "correction": 0.0}
        predictions: list[Prediction] = []
        correction_sets: list[CorrectionSet] = []
        rows = observation_rows(robot, in_range, self.grid_.lanes, frame)
        # What the correction compares its leaves with: the command followed, in the terms of
        # the library (with "command" queries: its speed and the displacement it asks for).
        asked, lateral = current, float(frame.to_frame(robot.position)[1])
        if self.query == "command":
            rows = command_columns(
                rows, np.full(len(rows), lateral), np.array([current]), self.grid_.lanes
            )
            asked = (current[0], float(displacement_of(current[1], lateral, self.grid_.lanes)))
        points = self.scaler_.embed(rows)
        for row, point, human in zip(rows, points, in_range, strict=True):
            human_id = int(human.human_id)
            # The what-if search needs no correction sets: only the local set is looked up.
            prediction, correction_set = self.trees_.predict(
                row,
                human_id,
                timings,
                correction_set=self.correction == "tree",
                point=point,
            )
            predictions.append(prediction)
            if correction_set is not None:
                correction_sets.append(correction_set)
        # The local-tree stage is everything per human but the neighbourhood queries.
        local_stage_ms = (_time.perf_counter() - start) * 1e3
        timings["local_trees"] = local_stage_ms - timings["neighbourhood"]

        action: Action
        command: tuple[float, float] | None = None
        correction: Correction | None = None
        options: tuple[WhatIfOption, ...] = ()
        failsafe = (self.failsafe_speed_mps, current[1])
        if not predictions:
            action, reason = "nominal", "no human within sensing range"
        elif not any(p.interfering for p in predictions):
            action, reason = "nominal", "no human is predicted interfering"
        elif self.correction == "whatif":
            options = tuple(
                whatif_options(
                    robot,
                    in_range,
                    frame,
                    current,
                    [p.interfering for p in predictions],
                    grid=self.grid_,
                    scaler=self.scaler_,
                    query=self.query,
                    judge=lambda row, human_id, point: self._predict_row(
                        row, human_id, point=point, counterfactuals=False
                    ),
                )
            )
            action, command, reason = whatif_choice(options, failsafe)
        else:
            passed_over: dict[float, str] = {}
            allowed: Callable[[tuple[float, float]], bool] | None = None
            if lane_blocked is not None:
                is_blocked = lane_blocked

                def free(target: tuple[float, float]) -> bool:
                    line = target[1]
                    if self.query == "command":  # a leaf's lane is a displacement
                        line = lane_line_of(target[1], lateral, self.grid_.lanes)
                    why = is_blocked(line)
                    if why:
                        passed_over.setdefault(line, why)
                    return not why

                allowed = free

            correction, pooled = self.trees_.correction(
                predictions,
                correction_sets,
                asked,
                criterion=self.criterion,
                grid=self.grid_,
                allowed=allowed,
            )
            action, command, reason = tree_choice(
                correction,
                pooled,
                grid=self.grid_,
                exploration=self.exploration,
                rng=self._rng_,
                failsafe=failsafe,
                allowed=allowed,
            )
            if passed_over:
                lanes = "; ".join(f"lane {line:g} m {why}" for line, why in passed_over.items())
                reason = f"{reason} (passed over: {lanes})"
            if self.query == "command" and action != "failsafe":
                # The leaf's lane is a displacement: the line it leads to is the command.
                command = (command[0], lane_line_of(command[1], lateral, self.grid_.lanes))
        total = (_time.perf_counter() - start) * 1e3
        timings["correction"] = total - local_stage_ms
        timings["total"] = total
        return Decision(
            action=action,
            command=command,
            current_command=current,
            predictions=tuple(predictions),
            correction=correction,
            whatif=options,
            reactive_avoidance=action == "failsafe",
            reason=reason,
            timings_ms=timings,
        )
