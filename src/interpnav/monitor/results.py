"""What the monitor answers: predictions, the correction, what-if options and decisions.

Frozen value types; each renders as the paper prints it (``render``) and serializes to JSON
(``to_dict``, the line a run writes per decision to ``decisions.jsonl``). They hold the fitted
trees and local sets for figures, which are not serialized.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from interpnav.monitor.correction import CandidateLeaf
from interpnav.monitor.fast_cart import LocalTree
from interpnav.monitor.rules import Rule, box_rule, class_label, leaf_rules, render_disjunction
from interpnav.types import ATTRIBUTE_NAMES, N_ATTRIBUTES, BoolArray, FloatArray, IntArray

__all__ = [
    "COUNTERFACTUALS_NOT_COMPUTED",
    "Action",
    "Correction",
    "Decision",
    "Prediction",
    "WhatIfOption",
    "prediction_of",
]

Action = Literal["nominal", "correct", "explore", "failsafe"]

#: What a prediction asked without counterfactuals prints in their place.
COUNTERFACTUALS_NOT_COMPUTED = "counterfactuals not computed for this question"


@dataclass(frozen=True, eq=False)
class Prediction:
    """The local tree's verdict on one (human, robot) pair, and why.

    Parameters
    ----------
    human_id : int or None
        The track this is about (None for the rows of
        :meth:`~interpnav.monitor.monitor.InterferenceMonitor.predict`).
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
        without them (:meth:`~interpnav.monitor.monitor.InterferenceMonitor.judge` and the
        what-if options): then an empty ``counterfactuals`` says nothing about the tree. A
        one-class local set has no tree, so no opposite leaf either way: True.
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
        The best candidate with a grid command the planner may take (one whose lane is free
        of obstacles, in a map), if any.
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
    note : str
        How the option was judged when not as usual, in words ("" when as usual): e.g. a
        retreat a counterfactual library cannot judge, left to the clearance check alone.
    """

    command: tuple[float, float]
    admissible: bool
    cost: float
    predictions: tuple[Prediction, ...]
    clearance_m: float | None = None
    required_clearance_m: float | None = None
    nearest_human_id: int | None = None
    fallback: bool = False
    note: str = ""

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
        noted = [self.note] if self.note else []
        if self.fallback:
            said = "; ".join(text for text in (check, *noted) if text)
            return head + "taken as the safest, nothing being clear (" + said + ")"
        if self.admissible:
            reasons = [
                f"human {p.human_id} not interfering because {p.explanation.render()}"
                for p in self.predictions
            ]
            if check:
                reasons.append(check)
            return head + "admissible (" + "; ".join(noted + reasons) + ")"
        reasons = [
            f"human {p.human_id} interfering because {p.explanation.render()}"
            for p in self.predictions
            if p.interfering
        ]
        if check and (not self.clearance_ok or not reasons):
            reasons.append(check)
        return head + "rejected (" + "; ".join(noted + reasons) + ")"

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
            "note": self.note,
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
    passive_safety : dict or None
        The speed limit from what the robot cannot see, when it dropped candidates
        (:meth:`interpnav.planners.passive_safety.PassiveSafety.explain`: ``limit_mps``,
        ``distance_m``, ``point``, ``occluder``, ``dropped``, ``candidates``); None otherwise
        (and then absent from :meth:`to_dict`, so that records without it stay as they were).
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
    passive_safety: dict[str, Any] | None = None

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
        } | ({} if self.passive_safety is None else {"passive_safety": dict(self.passive_safety)})


def prediction_of(
    local: LocalTree,
    row: FloatArray,
    human_id: int | None,
    *,
    expanded: bool,
    indices: IntArray,
    counterfactuals: bool,
) -> Prediction:
    """The prediction a local tree makes for the observation ``row`` it was grown around.

    Parameters
    ----------
    local : LocalTree
        The local set (rows in ``indices`` order) and its tree, with the leaf of ``row``.
    row : array of shape (8,)
        The observation.
    human_id : int or None
        The track it is about.
    expanded : bool
        The local set is the nearest ``min_local_size`` samples, not a ball.
    indices : int array
        The local set's dataset indices.
    counterfactuals : bool
        List the opposite class's leaves too (otherwise only the explanation is extracted).

    Returns
    -------
    Prediction
    """
    x, y, n_interfering, arrays = local.x, local.y, local.n_true, local.arrays
    attributes = tuple(row.tolist())
    if n_interfering in (0, y.size):
        interfering = n_interfering > 0
        return Prediction(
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
    assert local.tree is not None and arrays is not None  # two classes: a tree was grown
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
    return Prediction(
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
        tree=local.tree,
        local_set=x,
        local_labels=y,
        local_indices=indices,
        counterfactuals_computed=counterfactuals,
    )
