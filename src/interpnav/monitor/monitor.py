"""The interference monitor: local trees, explanation, correction (paper Sec. IV-B to IV-F).

One decision (DESIGN.md section 2): attributes of every human within sensing range -> the local
set of each (samples within ``delta`` in normalized space, or the nearest ``min_local_size``)
-> a local CART tree on the raw attributes -> prediction, explanation, counterfactuals; when any
prediction is interfering, the correction tree on ``(v_r, lane)`` over the weighted union of the
humans' correction sets picks the best non-interfering leaf and its grid command; with no such
leaf, a command absent from the correction data (exploration), and with none left, a fail-safe.

Fast path (same decisions as :class:`interpnav.monitor.reference.ReferenceMonitor`, the plain
cKDTree + scikit-learn pipeline; a test checks the identity on recorded crowd observations):

- one walk of a compiled KD tree per human (:class:`~interpnav.monitor.ball_index.
  CompiledBallIndex`) gives the correction set's per-``(cell, label)`` counts (a node wholly
  inside the human-space ball adds its histogram) and the local set (the samples of it within
  ``delta`` in the full space), with :func:`~interpnav.monitor.neighbourhood.split_ball`'s
  arithmetic; a local set alone (what-if, :meth:`InterferenceMonitor.predict`) walks only the
  full-space ball;
- local trees grown by a numba kernel equal, node for node, to scikit-learn's
  (:mod:`interpnav.monitor.fast_cart`), returned as real ``DecisionTreeClassifier`` objects;
- the correction tree fitted by the weighted form of that kernel on the pooled correction
  sets' per-cell ``(v_r, lane, label)`` counts, a few dozen rows, weights
  ``sum_i count_i / |S_c,i|``.
"""

from __future__ import annotations

import functools
import math
import threading
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Self

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from interpnav.config import MonitorConfig
from interpnav.monitor.attributes import attributes_batch, nearest_lane
from interpnav.monitor.ball_index import CompiledBallIndex
from interpnav.monitor.correction import (
    CandidateLeaf,
    LeafStats,
    make_candidate,
    rank_candidates,
)
from interpnav.monitor.fast_cart import (
    LocalTree,
    TreeScratch,
    fit_gini_tree,
    fit_local_tree,
    repeated_sum,
)
from interpnav.monitor.neighbourhood import (
    AttributeScaler,
    BufferedIndex,
    data_driven_delta,
)
from interpnav.monitor.queries import (
    QueryMode,
    command_columns,
    command_rows,
    displacement_of,
    lane_line_of,
)
from interpnav.monitor.rules import (
    Rule,
    TreeArrays,
    apply_rows,
    box_rule,
    class_label,
    leaf_rules,
    leaves_of,
    render_disjunction,
)
from interpnav.monitor.validation import outside_bounds
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    N_ATTRIBUTES,
    ROBOT_ATTRIBUTES,
    BoolArray,
    FloatArray,
    IntArray,
    InterpnavError,
    LaneFrame,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

__all__ = [
    "COUNTERFACTUALS_NOT_COMPUTED",
    "Correction",
    "Decision",
    "InterferenceMonitor",
    "MonitorError",
    "Prediction",
    "WhatIfOption",
]

Action = Literal["nominal", "correct", "explore", "failsafe"]

#: What a prediction asked without counterfactuals prints in their place.
COUNTERFACTUALS_NOT_COMPUTED = "counterfactuals not computed for this question"

#: The data-driven ``delta`` makes a typical sample's ball hold about this many samples.
TARGET_LOCAL_SIZE = 300
#: Samples probed to measure the data-driven ``delta``.
_DELTA_PROBES = 200
#: More distinct values than this in 'generated' samples means there is no grid to infer.
_MAX_GRID_VALUES = 50
#: Human-side coordinates of the full normalized embedding come first (dx, dy, theta as two, d,
#: d_dot, v_h), so the human embedding is the full one's first seven columns.
_N_HUMAN_COORDS = 7
_V_R = ATTRIBUTE_INDEX["v_r"]
_LANE = ATTRIBUTE_INDEX["lane"]
_ROBOT_COLUMNS = [ATTRIBUTE_INDEX[a] for a in ROBOT_ATTRIBUTES]


class MonitorError(InterpnavError):
    """Bad input to the monitor, or a monitor used before ``fit``."""


def _check_attributes(values: object, what: str) -> FloatArray:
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


@functools.lru_cache(maxsize=4096)
def _unit_total(n: int) -> float:
    """``1 / n`` added up ``n`` times in order: a human's total weight in the correction tree."""
    return repeated_sum(1.0 / n, n)


@dataclass(frozen=True, eq=False)
class CorrectionSet:
    """One human's correction set, as the correction tree uses it.

    Parameters
    ----------
    size : int
        Samples in the set, ``|S_c,i|``.
    counts : int array of shape (>= n_codes,)
        Samples per code ``2 * cell + label`` (cells numbered by the monitor, in order met).
    members : int array of shape (size,) or None
        The samples' dataset indices, when they were looked up one by one.
    """

    size: int
    counts: IntArray
    members: IntArray | None

    def cell_counts(self, n_codes: int) -> IntArray:
        """``counts`` cut or padded with zeros to ``n_codes``."""
        out = np.zeros(n_codes, dtype=np.int64)
        m = min(n_codes, self.counts.size)
        out[:m] = self.counts[:m]
        return out

    def sample_members(self) -> IntArray:
        """The members; an error when only the counts are known."""
        if self.members is None:
            raise MonitorError("this correction set holds counts only, not its members")
        return self.members


#: A walk order, the thread copying the dataset into it, and where the thread puts the copy.
_PendingCopy = tuple[IntArray, threading.Thread, dict[str, tuple[IntArray, FloatArray, BoolArray]]]


def _in_walk_order(
    order: IntArray, attributes: FloatArray, labels: BoolArray
) -> tuple[IntArray, FloatArray, BoolArray]:
    """The walk order with the dataset's attributes (contiguous) and labels in that order."""
    return order, np.ascontiguousarray(attributes[order]), labels[order]


@dataclass(frozen=True, eq=False)
class Prediction:
    """The local tree's verdict on one (human, robot) pair, and why.

    Parameters
    ----------
    human_id : int or None
        The track this is about (None for :meth:`InterferenceMonitor.predict` rows).
    attributes : tuple of 8 floats
        The observation, units of :data:`~interpnav.types.ATTRIBUTE_UNITS`.
    interfering : bool
        The prediction.
    probability : float
        Interfering fraction of the local samples in the observation's leaf.
    explanation : Rule
        The observation's leaf box (root-to-leaf conditions, one interval per attribute).
    counterfactuals : tuple of Rule
        The boxes of every leaf of the opposite class.
    local_set_size : int
        Samples the local tree was fitted on.
    local_set_expanded : bool
        Fewer than ``min_local_size`` samples lay within ``delta``; the nearest were taken.
    one_class : bool
        The local set held one class only, so no tree was fitted.
    leaf_id : int
        Node id of the observation's leaf (0 without a tree).
    decision_path : tuple of int
        Node ids from the root to the leaf (drawn bold in figures).
    tree : DecisionTreeClassifier or None
        The fitted local tree (not serialized).
    local_set : array of shape (local_set_size, 8)
        The local samples' attributes (not serialized; for Case 2 checks and figures).
    local_labels : bool array of shape (local_set_size,)
        Their labels (not serialized).
    local_indices : int array of shape (local_set_size,)
        Their positions in the monitor's dataset, ascending (not serialized).
    counterfactuals_computed : bool
        The opposite class's leaves were looked for. False for the questions a planner asks
        without them (:meth:`InterferenceMonitor.judge` and the what-if options): then an
        empty ``counterfactuals`` says nothing about the tree. A one-class local set has no
        tree, so no opposite leaf either way: True.
    """

    human_id: int | None
    attributes: tuple[float, ...]
    interfering: bool
    probability: float
    explanation: Rule
    counterfactuals: tuple[Rule, ...]
    local_set_size: int
    local_set_expanded: bool
    one_class: bool
    leaf_id: int
    decision_path: tuple[int, ...]
    tree: DecisionTreeClassifier | None = field(default=None, repr=False)
    local_set: FloatArray = field(default_factory=lambda: np.zeros((0, N_ATTRIBUTES)), repr=False)
    local_labels: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)
    local_indices: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    counterfactuals_computed: bool = True

    def render(self) -> str:
        """``Interfering because: {...}`` and ``Not interfering when: {...} or {...}``.

        The second line reads ``counterfactuals not computed for this question`` when they were
        not looked for (``counterfactuals_computed`` False).
        """
        because = f"{class_label(self.interfering)} because: {self.explanation.render()}"
        if not self.counterfactuals_computed:
            return f"{because}\n{COUNTERFACTUALS_NOT_COMPUTED}"
        return (
            f"{because}\n"
            f"{class_label(not self.interfering)} when: {render_disjunction(self.counterfactuals)}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the tree and the local set are left out)."""
        return {
            "human_id": self.human_id,
            "attributes": dict(zip(ATTRIBUTE_NAMES, self.attributes, strict=True)),
            "interfering": self.interfering,
            "probability": self.probability,
            "explanation": self.explanation.to_dict(),
            "counterfactuals": [r.to_dict() for r in self.counterfactuals],
            "counterfactuals_computed": self.counterfactuals_computed,
            "local_set_size": self.local_set_size,
            "local_set_expanded": self.local_set_expanded,
            "one_class": self.one_class,
            "leaf_id": self.leaf_id,
            "decision_path": list(self.decision_path),
            "text": self.render(),
        }


@dataclass(frozen=True, eq=False)
class Correction:
    """The correction tree and what it offers.

    Parameters
    ----------
    criterion : {"node-risk", "laplace"}
        How leaves were scored.
    human_ids : tuple of int
        The humans whose correction sets were pooled.
    correction_set_sizes : tuple of int
        ``|S_c,i|`` of each, aligned with ``human_ids``.
    human_weights : tuple of float
        Total sample weight of each human in the tree (all equal to 1 by construction).
    candidates : tuple of CandidateLeaf
        Every non-interfering leaf, best first; leaves without a grid command last.
    chosen : CandidateLeaf or None
        The best candidate with a grid command, if any.
    decision_path : tuple of int
        Root-to-leaf node ids of the chosen leaf (empty when none).
    tree : DecisionTreeClassifier or None
        The fitted correction tree (None when the pooled data held one class; not serialized).
    """

    criterion: str
    human_ids: tuple[int, ...]
    correction_set_sizes: tuple[int, ...]
    human_weights: tuple[float, ...]
    candidates: tuple[CandidateLeaf, ...]
    chosen: CandidateLeaf | None
    decision_path: tuple[int, ...]
    tree: DecisionTreeClassifier | None = field(default=None, repr=False)

    def render(self) -> str:
        """``Not interfering when: {v_r <= 0.25, lane <= 0.5} or {...}``."""
        return f"Not interfering when: {render_disjunction([c.rule for c in self.candidates])}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the tree is left out)."""
        return {
            "criterion": self.criterion,
            "human_ids": list(self.human_ids),
            "correction_set_sizes": list(self.correction_set_sizes),
            "human_weights": list(self.human_weights),
            "candidates": [c.to_dict() for c in self.candidates],
            "chosen": self.chosen.to_dict() if self.chosen is not None else None,
            "decision_path": list(self.decision_path),
            "text": self.render(),
        }


@dataclass(frozen=True, eq=False)
class WhatIfOption:
    """One candidate command of the what-if correction, judged against every human.

    Parameters
    ----------
    command : tuple of (float, float)
        (velocity m/s, lane m).
    admissible : bool
        Every human is predicted non-interfering.
    cost : float
        Velocity deficit + lane offset + change from the current command (see the monitor);
        for a receding-horizon planner's option, its place in the planner's order (0 first).
    predictions : tuple of Prediction
        The humans' predictions had the robot been in that lane at that speed; a rejected option
        stops at its first interfering human.
    clearance_m : float or None
        The closest approach to anyone predicted for the command by the planner that asked
        (a constant-velocity rollout), m; None when no such check was made.
    required_clearance_m : float or None
        The clearance that check demands, m; an option below it is rejected by the check.
    nearest_human_id : int or None
        Who comes closest in that check.
    fallback : bool
        Taken although not admissible: the planner's safest command when nothing was clear.
    """

    command: tuple[float, float]
    admissible: bool
    cost: float
    predictions: tuple[Prediction, ...]
    clearance_m: float | None = None
    required_clearance_m: float | None = None
    nearest_human_id: int | None = None
    fallback: bool = False

    @property
    def clearance_ok(self) -> bool:
        """The planner's clearance check passes (True when no check was made)."""
        if self.clearance_m is None or self.required_clearance_m is None:
            return True
        return self.clearance_m >= self.required_clearance_m - 1e-9

    def _clearance_text(self) -> str:
        if self.clearance_m is None or self.required_clearance_m is None:
            return ""
        relation = ">=" if self.clearance_ok else "<"
        return (
            f"constant-velocity clearance {self.clearance_m:.2f} m {relation} "
            f"{self.required_clearance_m:.2f} m (closest: human {self.nearest_human_id})"
        )

    def render(self) -> str:
        """Why the option is (not) admissible, one rule per human."""
        v, lane = self.command
        head = f"v_r = {v:g} m/s, lane = {lane:g} m: "
        check = self._clearance_text()
        if self.fallback:
            return head + "taken as the safest, nothing being clear (" + check + ")"
        if self.admissible:
            reasons = [
                f"human {p.human_id} not interfering because {p.explanation.render()}"
                for p in self.predictions
            ]
            if check:
                reasons.append(check)
            return head + "admissible (" + "; ".join(reasons) + ")"
        reasons = [
            f"human {p.human_id} interfering because {p.explanation.render()}"
            for p in self.predictions
            if p.interfering
        ]
        if check and (not self.clearance_ok or not reasons):
            reasons.append(check)
        return head + "rejected (" + "; ".join(reasons) + ")"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "command": list(self.command),
            "admissible": self.admissible,
            "cost": self.cost,
            "predictions": [p.to_dict() for p in self.predictions],
            "clearance_m": self.clearance_m,
            "required_clearance_m": self.required_clearance_m,
            "nearest_human_id": self.nearest_human_id,
            "fallback": self.fallback,
            "text": self.render(),
        }


@dataclass(frozen=True, eq=False)
class Decision:
    """What the monitor says about one instant.

    Parameters
    ----------
    action : {"nominal", "correct", "explore", "failsafe"}
        Keep the current command; apply a correction; try an unexplored command; fail safe.
    command : tuple of (float, float) or None
        Target (velocity m/s, lane m); None for ``nominal``.
    current_command : tuple of (float, float)
        The command the decision was made against, (m/s, m).
    predictions : tuple of Prediction
        One per human within sensing range, in the order given.
    correction : Correction or None
        The correction tree's result (``correction="tree"``, any prediction interfering).
    whatif : tuple of WhatIfOption
        The what-if options judged, cheapest first; the last is the chosen one when admissible
        (``correction="whatif"``, any prediction interfering).
    reactive_avoidance : bool
        The fail-safe asks for reactive obstacle avoidance.
    reason : str
        One sentence saying why this action.
    timings_ms : dict of str to float
        Wall time of each stage (neighbourhood, local_trees, correction, total), ms.
    """

    action: Action
    command: tuple[float, float] | None
    current_command: tuple[float, float]
    predictions: tuple[Prediction, ...]
    correction: Correction | None
    whatif: tuple[WhatIfOption, ...]
    reactive_avoidance: bool
    reason: str
    timings_ms: dict[str, float]

    @property
    def any_interfering(self) -> bool:
        """Whether any prediction is interfering."""
        return any(p.interfering for p in self.predictions)

    def render(self) -> str:
        """The decision as text: each human's explanation, then the action and its rule."""
        lines: list[str] = []
        for p in self.predictions:
            lines.append(f"human {p.human_id}:")
            lines.extend("  " + line for line in p.render().splitlines())
        if self.correction is not None:
            lines.append("correction: " + self.correction.render())
        for option in self.whatif:
            lines.append("what-if: " + option.render())
        lines.append(f"action: {self.action} — {self.reason}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "action": self.action,
            "command": list(self.command) if self.command is not None else None,
            "current_command": list(self.current_command),
            "predictions": [p.to_dict() for p in self.predictions],
            "correction": self.correction.to_dict() if self.correction is not None else None,
            "whatif": [o.to_dict() for o in self.whatif],
            "reactive_avoidance": self.reactive_avoidance,
            "reason": self.reason,
            "timings_ms": dict(self.timings_ms),
        }


def _infer_grid(samples: SampleBatch) -> TrainingGrid:
    generated = samples.source == "generated"
    base = samples.attributes[generated] if np.any(generated) else samples.attributes
    velocities = np.unique(base[:, _V_R])
    lanes = np.unique(base[:, _LANE])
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

    def _validate_parameters(self) -> None:
        if self.delta is not None and not (math.isfinite(self.delta) and self.delta > 0):
            raise MonitorError(f"delta must be a positive number or None, got {self.delta}")
        if self.min_local_size < 1:
            raise MonitorError(f"min_local_size must be >= 1, got {self.min_local_size}")
        if self.max_depth is not None and self.max_depth < 1:
            raise MonitorError(f"max_depth must be >= 1 or None, got {self.max_depth}")
        if self.min_samples_leaf < 1:
            raise MonitorError(f"min_samples_leaf must be >= 1, got {self.min_samples_leaf}")
        if self.criterion not in ("node-risk", "laplace"):
            raise MonitorError(f"criterion must be 'node-risk' or 'laplace', got {self.criterion}")
        if self.correction not in ("tree", "whatif"):
            raise MonitorError(f"correction must be 'tree' or 'whatif', got {self.correction}")
        if self.query not in ("teleport", "command"):
            raise MonitorError(f"query must be 'teleport' or 'command', got {self.query}")
        if not (math.isfinite(self.failsafe_speed_mps) and self.failsafe_speed_mps >= 0):
            raise MonitorError(f"failsafe_speed_mps must be >= 0, got {self.failsafe_speed_mps}")
        if not (math.isfinite(self.sensing_range_m) and self.sensing_range_m > 0):
            raise MonitorError(f"sensing_range_m must be > 0, got {self.sensing_range_m}")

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
        self._validate_parameters()
        if not isinstance(samples, SampleBatch):
            raise MonitorError(f"fit expects a SampleBatch, got {type(samples).__name__}")
        if len(samples) == 0:
            raise MonitorError("cannot fit the monitor on an empty dataset")
        self.grid_ = grid if grid is not None else _infer_grid(samples)
        self._rng_ = np.random.default_rng(self.random_state)
        self.tree_seed_ = int(self._rng_.integers(0, 2**31 - 1))
        self._attributes = np.array(samples.attributes, dtype=np.float64)
        self._labels = np.array(samples.interfering, dtype=np.bool_)
        self.n_samples_ = len(samples)
        self.scaler_ = AttributeScaler.fit(samples.attributes)
        full = self.scaler_.embed(samples.attributes)
        self._kd_indices: tuple[BufferedIndex, BufferedIndex] | None = None
        self._walk_copy: tuple[IntArray, FloatArray, BoolArray] | None = None
        self._walk_copy_pending: _PendingCopy | None = None
        self._tree_scratch = TreeScratch()
        self._cell_of_pair: dict[tuple[float, float], int] = {}
        self._cell_pairs: list[tuple[float, float]] = []
        self._cell_code = self._cell_codes(self._attributes)
        self._ball_index = CompiledBallIndex(
            full,
            2 * self._cell_code + self._labels,
            2 * len(self._cell_pairs),
            _N_HUMAN_COORDS,
            # The what-if search asks ~30 full-space balls a decision, the tree correction none.
            full_space_forest=self.correction == "whatif",
            # Learning at run time must not stall a decision for a rebuild (~0.3 s at the
            # default library's size, ~2 s at 1M samples).
            background_rebuild=True,
        )
        self.delta_ = (
            float(self.delta)
            if self.delta is not None
            else data_driven_delta(
                # A KD tree for this alone: the decisions walk the compiled index.
                BufferedIndex(full),
                full,
                target_size=TARGET_LOCAL_SIZE,
                n_probes=_DELTA_PROBES,
                rng=self._rng_,
            )
        )
        self._warm_up()
        return self

    def _warm_up(self) -> None:
        """Run every compiled kernel of a decision once, on the fitted data.

        The first call of a numba kernel in a process loads its machine code from numba's disk
        cache; a robot's first decision with someone in range, the one that matters, paid
        ~50 ms for it (the demo's, measured). Pure: nothing fitted or drawn changes.
        """
        point = self.scaler_.embed(self._attributes[:1])[0]
        self._ball_index.query(point, self.delta_)
        self._ball_index.query_full(point, self.delta_)
        self._ball_index.nearest(point, 1)
        self._ball_index.nearest(point, 1, human_space=True)
        two_rows = np.zeros((2, N_ATTRIBUTES))
        two_rows[1] = 1.0
        both = np.array([False, True])
        # The local tree's kernel, as a decision calls it (loading it does not need two
        # classes: the whole kernel's machine code is loaded at its first call).
        self._local_tree(self._attributes[0], np.zeros(1, dtype=np.int64), None)
        self._fit_correction_tree(two_rows[:, :2], both, np.ones(2))
        repeated_sum(1.0, 1)
        if self._ordered_reads:
            self._walk_copies(block=True)  # ~0.1 s at 1M samples: not at the first decision

    def _cell_codes(self, attributes: FloatArray) -> IntArray:
        """One integer per distinct (v_r, lane) pair, new pairs numbered as they are met."""
        pairs, inverse = np.unique(attributes[:, _ROBOT_COLUMNS], axis=0, return_inverse=True)
        codes = np.empty(pairs.shape[0], dtype=np.int64)
        for k, (v, lane) in enumerate(pairs.tolist()):
            key = (float(v), float(lane))
            if key not in self._cell_of_pair:
                self._cell_of_pair[key] = len(self._cell_pairs)
                self._cell_pairs.append(key)
            codes[k] = self._cell_of_pair[key]
        return np.asarray(codes[inverse.reshape(-1)], dtype=np.int64)

    @property
    def attributes_(self) -> FloatArray:
        """Every sample's attributes, shape (n_samples_, 8)."""
        return self._attributes[: self.n_samples_]

    @property
    def interfering_(self) -> BoolArray:
        """Every sample's label, shape (n_samples_,)."""
        return self._labels[: self.n_samples_]

    @property
    def index_(self) -> BufferedIndex:
        """A KD tree over every sample's normalized coordinates, full space; built on first use.

        The decisions do not use it (they walk the compiled index): the reference pipeline,
        :meth:`correction_set` and ``min_samples_leaf > 1`` do, so a monitor that needs
        neither does not hold it in memory nor rebuild it as samples are added.
        """
        return self._kd()[0]

    @property
    def human_index_(self) -> BufferedIndex:
        """The KD tree of :attr:`index_` in the human-side coordinates; built on first use."""
        return self._kd()[1]

    def _kd(self) -> tuple[BufferedIndex, BufferedIndex]:
        self._check_fitted()
        if self._kd_indices is None:
            # The compiled index keeps the coordinates exactly as embedded at fit and addition.
            full, _ = self._ball_index.points()
            self._kd_indices = (
                BufferedIndex(full),
                BufferedIndex(np.ascontiguousarray(full[:, :_N_HUMAN_COORDS])),
            )
        return self._kd_indices

    def _check_fitted(self) -> None:
        if not hasattr(self, "_ball_index"):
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
        m = len(samples)
        if m == 0:
            return
        needed = self.n_samples_ + m
        if needed > self._attributes.shape[0]:
            # Doubling keeps a run of single additions linear in total copying.
            capacity = max(needed, 2 * self._attributes.shape[0])
            grown = np.empty((capacity, N_ATTRIBUTES))
            grown[: self.n_samples_] = self.attributes_
            labels = np.zeros(capacity, dtype=np.bool_)
            labels[: self.n_samples_] = self.interfering_
            codes = np.zeros(capacity, dtype=np.int64)
            codes[: self.n_samples_] = self._cell_code[: self.n_samples_]
            self._attributes, self._labels, self._cell_code = grown, labels, codes
        embedded = self.scaler_.embed(samples.attributes)
        new_codes = self._cell_codes(samples.attributes)
        self._attributes[self.n_samples_ : needed] = samples.attributes
        self._labels[self.n_samples_ : needed] = samples.interfering
        self._cell_code[self.n_samples_ : needed] = new_codes
        self.n_samples_ = needed
        if self._kd_indices is not None:
            self._kd_indices[0].add(embedded)
            self._kd_indices[1].add(np.ascontiguousarray(embedded[:, :_N_HUMAN_COORDS]))
        self._ball_index.add(embedded, 2 * new_codes + samples.interfering)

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

    def _local_set(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, IntArray | None]:
        """The local set alone (ascending dataset indices), its 'expanded' flag and the
        members' positions in the index's walk order (None when not known); ``point`` is
        ``row`` already embedded, when the caller embedded many rows at once."""
        if point is None:
            point = self.scaler_.embed(row[None, :])[0]
        positions: IntArray | None = None
        if self._ordered_reads:
            # The point is the embedding of a checked row: no need to check it again.
            index = self._ball_index
            n_local = index.query_full_unchecked(point, self.delta_ * self.delta_)
            local = index.last_rows[:n_local].copy()
            positions = index.last_positions[:n_local].copy()
        else:
            local = self._ball_index.query_full(point, self.delta_)
        if local.size < self.min_local_size:
            return self._ball_index.nearest(point, self.min_local_size), True, None
        return local, False, positions

    @property
    def _ordered_reads(self) -> bool:
        """Whether local sets are read from copies in the index's walk order: with the
        what-if's forest (memory for speed, as the forest itself), compiled."""
        return self._ball_index.compiled and self._ball_index.full_space_forest

    def _walk_copies(self, *, block: bool = False) -> tuple[FloatArray, BoolArray] | None:
        """Attributes and labels of the index's tree in its walk order, or None while the
        copies for a new order (after a rebuild) are being made.

        The copies are made in a thread (numpy's gather releases the GIL): in line, at 1M
        samples, they took ~90 ms of the first decision after each rebuild. Meanwhile local
        sets are read by row, with the same result. ``block`` waits for them instead.
        """
        order = self._ball_index.walk_order
        copy = self._walk_copy
        if copy is not None and copy[0] is order:
            return copy[1], copy[2]
        pending = self._walk_copy_pending
        if pending is None or pending[0] is not order:
            # The rows of the tree are never written again (samples are only appended, and
            # a grown dataset is a new array), so the thread may read them while we go on.
            attributes, labels = self._attributes, self._labels
            outcome: dict[str, tuple[IntArray, FloatArray, BoolArray]] = {}

            def work() -> None:
                outcome["copy"] = _in_walk_order(order, attributes, labels)

            thread = threading.Thread(target=work, name="interpnav walk copies", daemon=True)
            thread.start()
            pending = (order, thread, outcome)
            self._walk_copy_pending = pending
        _, thread, outcome = pending
        if block:
            thread.join()
        if thread.is_alive():
            return None
        self._walk_copy_pending = None
        if "copy" not in outcome:  # the thread failed (memory): copy here, raising its error
            outcome["copy"] = _in_walk_order(order, self._attributes, self._labels)
        copy = outcome["copy"]
        self._walk_copy = copy
        return copy[1], copy[2]

    def __getstate__(self) -> dict[str, Any]:
        # A thread cannot be pickled: a pending copy is finished first.
        if self.__dict__.get("_walk_copy_pending") is not None:
            self._walk_copies(block=True)
        return self.__dict__.copy()

    def _local_tree(
        self, row: FloatArray, indices: IntArray, positions: IntArray | None
    ) -> LocalTree:
        """The local set's attributes and labels (rows in ``indices`` order), how many are
        interfering, and its local CART tree with its rule arrays and the leaf of ``row``.

        With the members' walk positions the rows are read from copies kept in the index's
        walk order, where a ball's members lie in a few blocks: at 1M samples the scattered
        rows cost ~40 us a what-if question, a tenth of it (measured). Gathering and growing
        is one compiled call (scikit-learn's tree, see :func:`fit_local_tree`).
        """
        if positions is not None and (copies := self._walk_copies()) is not None:
            walk_x, walk_y = copies
            n_walk = walk_x.shape[0]
        else:  # by row (no positions, or the copies are being remade)
            walk_x, walk_y, positions, n_walk = (
                self._attributes,
                self._labels,
                indices,
                self.n_samples_,
            )
        return fit_local_tree(
            walk_x,
            walk_y,
            self._attributes,
            self._labels,
            indices,
            positions,
            n_walk,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.tree_seed_,
            scratch=self._tree_scratch,
            query=row,
        )

    def _neighbourhoods(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, CorrectionSet, bool]:
        """Local set and correction set of one observation, each with its 'expanded' flag.

        One walk of the compiled index gives both; the correction set's members are looked up
        only when the correction tree needs samples, not counts (``min_samples_leaf > 1``).
        ``point`` is ``row`` already embedded.
        """
        if point is None:
            point = self.scaler_.embed(row[None, :])[0]
        human_point = point[:_N_HUMAN_COORDS]
        counts, size, local = self._ball_index.query(point, self.delta_)
        local_expanded = local.size < self.min_local_size
        if local_expanded:
            local = self._ball_index.nearest(point, self.min_local_size)
        correction_expanded = size < self.min_local_size
        if correction_expanded:
            members = self._ball_index.nearest(point, self.min_local_size, human_space=True)
            correction = self._correction_set_of(members)
        elif self.min_samples_leaf != 1:
            correction = self._correction_set_of(self.human_index_.ball(human_point, self.delta_))
        else:
            correction = CorrectionSet(size=size, counts=counts, members=None)
        return local, local_expanded, correction, correction_expanded

    def _correction_set_of(self, members: IntArray) -> CorrectionSet:
        """A correction set given by its members (dataset indices)."""
        codes = 2 * self._cell_code[members] + self._labels[members]
        counts = np.bincount(codes, minlength=2 * len(self._cell_pairs)).astype(np.int64)
        return CorrectionSet(size=int(members.size), counts=counts, members=members)

    def _fit_correction_tree(
        self, x: FloatArray, y: BoolArray, weight: FloatArray
    ) -> DecisionTreeClassifier:
        """The weighted correction tree on ``(v_r, lane)`` rows (compiled; scikit-learn's)."""
        return fit_gini_tree(
            x,
            y,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.tree_seed_,
            sample_weight=weight,
        )

    def _predict_row(
        self,
        row: FloatArray,
        human_id: int | None,
        timings: dict[str, float] | None = None,
        *,
        point: FloatArray | None = None,
        counterfactuals: bool = True,
    ) -> Prediction:
        return self._predict_with_sets(
            row,
            human_id,
            timings,
            correction_set=False,
            point=point,
            counterfactuals=counterfactuals,
        )[0]

    def _predict_with_sets(
        self,
        row: FloatArray,
        human_id: int | None,
        timings: dict[str, float] | None = None,
        *,
        correction_set: bool = True,
        point: FloatArray | None = None,
        counterfactuals: bool = True,
    ) -> tuple[Prediction, CorrectionSet | None]:
        """The prediction for one row and its correction set (None when ``correction_set`` is
        False: then only the local set is looked up), around ``point``, the embedded row,
        when given. Without ``counterfactuals`` only the explanation's rule is extracted."""
        started = _time.perf_counter()
        correction: CorrectionSet | None = None
        positions: IntArray | None = None
        if correction_set:
            indices, expanded, correction, _ = self._neighbourhoods(row, point)
        else:
            indices, expanded, positions = self._local_set(row, point)
        if timings is not None:
            timings["neighbourhood"] += (_time.perf_counter() - started) * 1e3
        local = self._local_tree(row, indices, positions)
        x, y, n_interfering, tree, arrays = (
            local.x,
            local.y,
            local.n_true,
            local.tree,
            local.arrays,
        )
        attributes = tuple(row.tolist())
        if n_interfering in (0, y.size):
            interfering = n_interfering > 0
            one_class = Prediction(
                human_id=human_id,
                attributes=attributes,
                interfering=interfering,
                probability=1.0 if interfering else 0.0,
                explanation=Rule(
                    conditions=(),
                    interfering=interfering,
                    leaf_id=0,
                    n_samples=int(y.size),
                    note=f"all {y.size} local samples are {class_label(interfering).lower()}",
                ),
                counterfactuals=(),
                local_set_size=int(y.size),
                local_set_expanded=expanded,
                one_class=True,
                leaf_id=0,
                decision_path=(0,),
                local_set=x,
                local_labels=y,
                local_indices=indices,
            )
            return one_class, correction
        assert tree is not None and arrays is not None  # two classes: a tree was grown
        path = local.path
        leaf = path[-1]
        interfering = bool(arrays.interfering[leaf])
        explanation = box_rule(
            local.box,
            ATTRIBUTE_NAMES,
            interfering=interfering,
            leaf_id=leaf,
            n_samples=int(arrays.n_samples[leaf]),
        )
        if not explanation.conditions:
            explanation = replace(
                explanation,
                note=f"no split separates the {y.size} local samples ({n_interfering} interfering)",
            )
        # The leaves of the other class: the only other rules reported.
        opposite: tuple[Rule, ...] = ()
        if counterfactuals:
            wanted = arrays.interfering != interfering
            opposite = tuple(leaf_rules(arrays, ATTRIBUTE_NAMES, wanted).values())
        prediction = Prediction(
            human_id=human_id,
            attributes=attributes,
            interfering=interfering,
            probability=arrays.interfering_fraction(leaf),
            explanation=explanation,
            counterfactuals=opposite,
            local_set_size=int(y.size),
            local_set_expanded=expanded,
            one_class=False,
            leaf_id=int(leaf),
            decision_path=path,
            tree=tree,
            local_set=x,
            local_labels=y,
            local_indices=indices,
            counterfactuals_computed=counterfactuals,
        )
        return prediction, correction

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
        """Dataset indices of the correction set of one observation (human-side locality).

        Parameters
        ----------
        attributes : array of shape (8,)

        Returns
        -------
        indices : int array of shape (k,)
            Samples within ``delta`` in the six human-side attributes (any ``v_r``, ``lane``),
            or the nearest ``min_local_size`` of them when fewer.
        expanded : bool
            Whether the nearest were taken.
        """
        self._check_fitted()
        row = _check_attributes(attributes, "correction_set")[0]
        point = self.scaler_.embed(row[None, :], human_only=True)[0]
        inside = self.human_index_.ball(point, self.delta_)
        if inside.size >= self.min_local_size:
            return inside, False
        return self.human_index_.nearest(point, self.min_local_size), True

    def correction_training_set(
        self, observations: FloatArray
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """The weighted union of the correction sets of several humans.

        Parameters
        ----------
        observations : array of shape (h, 8)
            One row per human in range.

        Returns
        -------
        x : array of shape (k, 2)
            ``(v_r, lane)`` of every pooled sample (a sample in two sets appears twice).
        y : bool array of shape (k,)
            Labels.
        weight : array of shape (k,)
            ``1 / |S_c,i|`` for the samples of human i, so each human's total is 1.
        owner : int array of shape (k,)
            Row of ``observations`` each sample was pooled for.
        """
        rows = _check_attributes(observations, "correction_training_set")
        sets = [self.correction_set(row)[0] for row in rows]
        indices = np.concatenate(sets)
        owner = np.concatenate([np.full(s.size, i, dtype=np.int64) for i, s in enumerate(sets)])
        weight = np.concatenate([np.full(s.size, 1.0 / s.size) for s in sets])
        x = self.attributes_[indices][:, _ROBOT_COLUMNS]
        return np.ascontiguousarray(x), self.interfering_[indices], weight, owner

    def _pooled_cells(
        self, sets: Sequence[CorrectionSet]
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """The pooled correction sets as merged ``(v_r, lane, label)`` rows.

        A row's weight is ``sum_i count_i / |S_c,i|`` over the humans in order (``count_i`` of
        human i's samples in that cell with that label), its count the pooled samples in it.
        Rows are in ascending ``(v_r, lane, label)`` order.

        Returns
        -------
        x : array of shape (r, 2)
            ``(v_r, lane)`` of each row.
        y : bool array of shape (r,)
            Label of each row.
        weight : array of shape (r,)
            Summed sample weight of each row.
        count : int array of shape (r,)
            Pooled samples in each row.
        """
        n_codes = 2 * len(self._cell_pairs)
        weights = np.zeros(n_codes)
        counts = np.zeros(n_codes, dtype=np.int64)
        for correction_set in sets:
            per_cell = correction_set.cell_counts(n_codes)
            weights += per_cell / correction_set.size
            counts += per_cell
        rows = np.flatnonzero(counts)
        pairs = np.asarray(self._cell_pairs, dtype=np.float64)[rows // 2]
        row_labels = (rows % 2).astype(np.bool_)
        order = np.lexsort((row_labels, pairs[:, 1], pairs[:, 0]))
        return (
            np.ascontiguousarray(pairs[order]),
            row_labels[order],
            weights[rows][order],
            counts[rows][order],
        )

    def _correction_tree(
        self,
        predictions: Sequence[Prediction],
        sets: Sequence[CorrectionSet],
        current: tuple[float, float],
    ) -> tuple[Correction, FloatArray]:
        """The correction tree over the pooled correction sets ``sets`` (one per prediction).

        With ``min_samples_leaf == 1`` the tree is fitted on the merged ``(v_r, lane, label)``
        rows (see :meth:`_pooled_cells`): a weighted Gini tree without a leaf-size limit depends
        on the data only through the weighted class counts at each distinct feature value, so it
        is the tree of the pooled samples, grown from a few dozen rows instead of thousands.
        A leaf-size limit counts samples, so then the pooled samples themselves are used.
        """
        fit_x, fit_y, fit_weight, fit_count = self._pooled_cells(sets)
        n_pooled = int(fit_count.sum())
        if self.min_samples_leaf != 1:
            indices = np.concatenate([np.sort(m.sample_members()) for m in sets])
            fit_x = np.ascontiguousarray(self.attributes_[indices][:, _ROBOT_COLUMNS])
            fit_y = self.interfering_[indices]
            fit_weight = np.concatenate([np.full(m.size, 1.0 / m.size) for m in sets])
            fit_count = np.ones(indices.size, dtype=np.int64)
        total = float(np.sum(fit_weight))
        robot_names = tuple(ROBOT_ATTRIBUTES)
        tree: DecisionTreeClassifier | None = None
        n_interfering = int(fit_count[fit_y].sum())
        if n_interfering in (0, n_pooled):
            interfering = n_interfering > 0
            rule = Rule(
                conditions=(),
                interfering=interfering,
                leaf_id=0,
                n_samples=n_pooled,
                note=f"all {n_pooled} correction samples are {class_label(interfering).lower()}",
            )
            stats = LeafStats(total, total if interfering else 0.0, total, n_pooled)
            leaves = [] if interfering else [(rule, stats, [0])]
        else:
            tree = self._fit_correction_tree(fit_x, fit_y, fit_weight)
            arrays = TreeArrays.from_estimator(tree)
            leaf_of_row = apply_rows(arrays, fit_x)
            n_nodes = arrays.children_left.size
            leaf_weight = np.bincount(leaf_of_row, weights=fit_weight, minlength=n_nodes)
            leaf_int = np.bincount(
                leaf_of_row, weights=np.where(fit_y, fit_weight, 0.0), minlength=n_nodes
            )
            leaf_count = np.bincount(leaf_of_row, weights=fit_count, minlength=n_nodes)
            leaves = []
            # Only the non-interfering leaves are candidates; a rule's sample count is the
            # pooled samples reaching it, not the merged rows the tree was grown on.
            pooled = replace(arrays, n_samples=leaf_count.astype(np.int64))
            correction_rules = leaf_rules(pooled, robot_names, ~arrays.interfering)
            for node, path in leaves_of(arrays).items():
                if arrays.interfering[node]:
                    continue
                stats = LeafStats(float(leaf_weight[node]), float(leaf_int[node]), total, n_pooled)
                leaves.append((correction_rules[node], stats, path))
        scored = [
            (make_candidate(rule, stats, self.criterion, self.grid_, current), path)
            for rule, stats, path in leaves
        ]
        ranked = rank_candidates([c for c, _ in scored])
        without_target = [c for c, _ in scored if c.target is None]
        chosen = ranked[0] if ranked else None
        chosen_path: tuple[int, ...] = ()
        if chosen is not None:
            chosen_path = tuple(next(p for c, p in scored if c is chosen))
        correction = Correction(
            criterion=self.criterion,
            human_ids=tuple(p.human_id if p.human_id is not None else -1 for p in predictions),
            correction_set_sizes=tuple(m.size for m in sets),
            human_weights=tuple(_unit_total(m.size) for m in sets),
            candidates=tuple(ranked + without_target),
            chosen=chosen,
            decision_path=chosen_path,
            tree=tree,
        )
        return correction, fit_x

    def _unexplored_commands(self, x: FloatArray) -> list[tuple[float, float]]:
        """Grid commands no pooled sample is nearest to, velocity-major order."""
        velocities = np.asarray(self.grid_.velocities)
        seen_v = velocities[np.argmin(np.abs(x[:, 0:1] - velocities), axis=1)]
        seen_lane = nearest_lane(x[:, 1], self.grid_.lanes)
        seen = set(zip(seen_v.tolist(), seen_lane.tolist(), strict=True))
        return [c for c in self.grid_.commands() if c not in seen]

    # ------------------------------------------------------------------ what-if

    def _whatif(
        self,
        robot: RobotState,
        humans: Sequence[TrackedHuman],
        frame: LaneFrame,
        current: tuple[float, float],
        interfering_now: Sequence[bool],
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
        """
        robot_frame = frame.to_frame(robot.position)
        heading = frame.angle  # the training runs drive along the start-goal line
        direction = np.array([math.cos(heading), math.sin(heading)])
        v_span = (self.grid_.velocities[-1] - self.grid_.velocities[0]) or 1.0
        lane_span = (self.grid_.lanes[-1] - self.grid_.lanes[0]) or 1.0
        v_max = self.grid_.velocities[-1]

        def cost(command: tuple[float, float]) -> float:
            v, lane = command
            return (
                (v_max - v) / v_span
                + abs(lane) / lane_span
                + abs(v - current[0]) / v_span
                + abs(lane - current[1]) / lane_span
            )

        commands = sorted(self.grid_.commands(), key=lambda c: (round(cost(c), 12), -c[0]))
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
                self.grid_.lanes,
                frame,
            )
            if self.query == "teleport"
            else command_rows(  # issue 18: no teleport, the real robot under each command
                robot,
                humans,
                command_array,
                lanes_m=self.grid_.lanes,
                library_kind="counterfactual",
                frame=frame,
            )
        )
        points = self.scaler_.embed(rows)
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
                judged[j] = self._predict_row(
                    rows[r], ids[j], point=points[r], counterfactuals=False
                )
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

    # ------------------------------------------------------------------ decision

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

        Returns
        -------
        Decision
        """
        start = _time.perf_counter()
        self._check_fitted()
        if not isinstance(robot, RobotState):
            raise MonitorError(f"decide expects a RobotState, got {type(robot).__name__}")
        frame = frame if frame is not None else LaneFrame()
        if current_command is None:
            current = self.current_command_of(robot, frame)
        else:
            current = (float(current_command[0]), float(current_command[1]))
            if not all(math.isfinite(c) for c in current):
                raise MonitorError(f"current_command must be finite, got {current_command}")
        for human in humans:
            if not isinstance(human, TrackedHuman):
                raise MonitorError(f"decide expects TrackedHuman, got {type(human).__name__}")
        in_range = [
            h
            for h in humans
            if float(np.hypot(*(h.position - robot.position))) <= self.sensing_range_m
        ]
        timings = {"neighbourhood": 0.0, "local_trees": 0.0, "correction": 0.0}
        predictions: list[Prediction] = []
        correction_sets: list[CorrectionSet] = []
        rows = (
            attributes_batch(
                np.repeat(robot.position[None, :], len(in_range), axis=0),
                np.repeat(robot.velocity[None, :], len(in_range), axis=0),
                np.full(len(in_range), robot.motion_heading),
                np.array([h.position for h in in_range]),
                np.array([h.velocity for h in in_range]),
                self.grid_.lanes,
                frame,
            )
            if in_range
            else np.zeros((0, N_ATTRIBUTES))
        )
        # What the correction compares its leaves with: the command followed, in the terms of
        # the library (with "command" queries: its speed and the displacement it asks for).
        asked, lateral = current, float(frame.to_frame(robot.position)[1])
        if self.query == "command":
            rows = command_columns(
                rows, np.full(len(rows), lateral), np.array([current]), self.grid_.lanes
            )
            asked = (current[0], float(displacement_of(current[1], lateral, self.grid_.lanes)))

        def as_command(target: tuple[float, float]) -> tuple[float, float]:
            if self.query == "teleport":
                return target
            return (target[0], lane_line_of(target[1], lateral, self.grid_.lanes))

        points = self.scaler_.embed(rows)
        for row, point, human in zip(rows, points, in_range, strict=True):
            human_id = int(human.human_id)
            # The what-if search needs no correction sets: only the local set is looked up.
            prediction, correction_set = self._predict_with_sets(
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

        def finish(
            action: Action,
            command: tuple[float, float] | None,
            reason: str,
            correction: Correction | None = None,
            whatif: tuple[WhatIfOption, ...] = (),
        ) -> Decision:
            total = (_time.perf_counter() - start) * 1e3
            timings["correction"] = total - local_stage_ms
            timings["total"] = total
            return Decision(
                action=action,
                command=command,
                current_command=current,
                predictions=tuple(predictions),
                correction=correction,
                whatif=whatif,
                reactive_avoidance=action == "failsafe",
                reason=reason,
                timings_ms=timings,
            )

        if not predictions:
            return finish("nominal", None, "no human within sensing range")
        if not any(p.interfering for p in predictions):
            return finish("nominal", None, "no human is predicted interfering")
        failsafe = (self.failsafe_speed_mps, current[1])
        if self.correction == "whatif":
            options = tuple(
                self._whatif(robot, in_range, frame, current, [p.interfering for p in predictions])
            )
            if options and options[-1].admissible:
                best = options[-1]
                return finish(
                    "correct",
                    best.command,
                    "the cheapest command every human's local tree predicts non-interfering",
                    whatif=options,
                )
            return finish(
                "failsafe",
                failsafe,
                "no grid command is predicted non-interfering for every human",
                whatif=options,
            )
        correction, pooled = self._correction_tree(predictions, correction_sets, asked)
        if correction.chosen is not None and correction.chosen.target is not None:
            return finish(
                "correct",
                as_command(correction.chosen.target),
                f"best non-interfering leaf of the correction tree ({self.criterion} score "
                f"{correction.chosen.score:.3g})",
                correction,
            )
        unexplored = self._unexplored_commands(pooled)
        if self.exploration and unexplored:
            pick = unexplored[int(self._rng_.integers(len(unexplored)))]
            return finish(
                "explore",
                as_command(pick),
                f"no non-interfering leaf; trying one of {len(unexplored)} grid commands absent "
                "from the correction data",
                correction,
            )
        why = "no non-interfering leaf and " + (
            "exploration is off"
            if not self.exploration
            else "every grid command occurs in the data"
        )
        return finish("failsafe", failsafe, why + "; slow down and avoid reactively", correction)
