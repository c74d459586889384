"""Rules read off a fitted decision tree: explanations and counterfactuals (paper Sec. IV-B).

A root-to-leaf path of a CART tree is a conjunction of split tests ``x[f] <= t`` (left child)
and ``x[f] > t`` (right child), scikit-learn's convention. Merging the tests on one attribute
gives one interval per attribute, so every leaf is an axis-aligned box: a :class:`Rule` made of
:class:`Condition` values, rendered the way the paper prints them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, NamedTuple, TypeVar

import numpy as np

from interpnav.types import FloatArray, InterpnavError

__all__ = [
    "Condition",
    "Link",
    "NodeTables",
    "Number",
    "Rule",
    "TreeArrays",
    "box_rule",
    "format_number",
    "leaf_box",
    "leaf_path",
    "leaf_rule",
    "leaves_of",
    "render_disjunction",
]


class Link(IntEnum):
    """Columns of :attr:`NodeTables.links`."""

    LEFT = 0  #: left child, -1 at leaves
    RIGHT = 1  #: right child, -1 at leaves
    FEATURE = 2  #: column tested, -2 at leaves
    N_SAMPLES = 3  #: training samples reaching the node
    MISSING_LEFT = 4  #: scikit-learn's missing-value side


class Number(IntEnum):
    """Columns of :attr:`NodeTables.numbers`."""

    THRESHOLD = 0  #: the left child takes ``x <= threshold``
    FRACTION_FALSE = 1  #: class False's weight as a fraction of the node's
    FRACTION_TRUE = 2  #: class True's
    IMPURITY = 3  #: Gini impurity
    WEIGHT = 4  #: weighted samples reaching the node


class NodeTables(NamedTuple):
    """A fitted tree as the compiled kernel returns it (``_kernels.node_tables``): two plain
    tables, one row per node in scikit-learn's node order.

    Parameters
    ----------
    links : int array of shape (n_nodes, 5)
        Columns named by :class:`Link`.
    numbers : array of shape (n_nodes, 5)
        Columns named by :class:`Number`.
    """

    links: np.ndarray
    numbers: FloatArray


def format_number(value: float) -> str:
    """A threshold as the paper prints it: two decimals, trailing zeros dropped."""
    text = f"{value:.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


@dataclass(frozen=True)
class Condition:
    """One attribute confined to an interval.

    Parameters
    ----------
    attribute : str
        Attribute name (one of :data:`~interpnav.types.ATTRIBUTE_NAMES`).
    lower, upper : float
        Interval bounds in the attribute's unit; ``-inf`` / ``inf`` when open.
    lower_inclusive, upper_inclusive : bool
        Whether the bound itself belongs to the interval. A tree's left branch ``x <= t`` gives
        an inclusive upper bound, its right branch ``x > t`` an exclusive lower bound.
    """

    attribute: str
    lower: float = -math.inf
    upper: float = math.inf
    lower_inclusive: bool = False
    upper_inclusive: bool = False

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the interval."""
        above = value >= self.lower if self.lower_inclusive else value > self.lower
        below = value <= self.upper if self.upper_inclusive else value < self.upper
        return bool(above and below)

    def render(self) -> str:
        """``d_dot <= 0.24``, ``dx > 1.15`` or ``-0.45 < d_dot <= 0.24``."""
        lower_op = "<=" if self.lower_inclusive else "<"
        upper_op = "<=" if self.upper_inclusive else "<"
        has_lower = math.isfinite(self.lower)
        has_upper = math.isfinite(self.upper)
        if has_lower and has_upper:
            return (
                f"{format_number(self.lower)} {lower_op} {self.attribute} "
                f"{upper_op} {format_number(self.upper)}"
            )
        if has_upper:
            return f"{self.attribute} {upper_op} {format_number(self.upper)}"
        if has_lower:
            return f"{self.attribute} {'>=' if self.lower_inclusive else '>'} " + format_number(
                self.lower
            )
        return f"{self.attribute} any"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form; an open bound is ``None``."""
        return {
            "attribute": self.attribute,
            "lower": self.lower if math.isfinite(self.lower) else None,
            "upper": self.upper if math.isfinite(self.upper) else None,
            "lower_inclusive": self.lower_inclusive,
            "upper_inclusive": self.upper_inclusive,
        }


@dataclass(frozen=True)
class Rule:
    """A conjunction of conditions: the box of one tree leaf, with the class it predicts.

    Parameters
    ----------
    conditions : tuple of Condition
        One per constrained attribute, in the order they are first tested on the path.
    interfering : bool
        The class of the leaf.
    leaf_id : int
        Node id of the leaf in its tree (-1 when no tree was fitted).
    n_samples : int
        Training samples reaching the leaf.
    note : str
        Said instead of conditions when there are none (for instance a one-class local set).
    """

    conditions: tuple[Condition, ...]
    interfering: bool
    leaf_id: int = -1
    n_samples: int = 0
    note: str = ""

    def contains(self, values: dict[str, float]) -> bool:
        """Whether an attribute assignment (name -> value) satisfies every condition."""
        return all(c.contains(values[c.attribute]) for c in self.conditions)

    def render(self) -> str:
        """``{d_dot <= 0.24, dx <= 1.76}``."""
        if not self.conditions:
            return "{" + (self.note or "always") + "}"
        return "{" + ", ".join(c.render() for c in self.conditions) + "}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "conditions": [c.to_dict() for c in self.conditions],
            "interfering": self.interfering,
            "leaf_id": self.leaf_id,
            "n_samples": self.n_samples,
            "note": self.note,
            "text": self.render(),
        }


def class_label(interfering: bool) -> str:
    """``Interfering`` or ``Not interfering``."""
    return "Interfering" if interfering else "Not interfering"


def render_disjunction(rules: tuple[Rule, ...] | list[Rule]) -> str:
    """``{...} or {...}``; ``{}`` style placeholder when the list is empty."""
    if not rules:
        return "{no leaf of that class}"
    return " or ".join(r.render() for r in rules)


@dataclass(frozen=True, eq=False)
class TreeArrays:
    """The arrays of a fitted scikit-learn tree that rules are read from.

    Parameters
    ----------
    children_left, children_right : int arrays of shape (n_nodes,)
        Child node ids, -1 at leaves.
    feature : int array of shape (n_nodes,)
        Column tested at each internal node.
    threshold : array of shape (n_nodes,)
        Split thresholds, in the unit of the tested column.
    interfering : bool array of shape (n_nodes,)
        Class each node predicts.
    n_samples : int array of shape (n_nodes,)
        Training samples reaching each node.
    class_weight : array of shape (n_nodes, 2), optional
        Weight (or fraction) of the non-interfering and the interfering samples at each node,
        as the tree stores it; None when not read.
    """

    children_left: np.ndarray
    children_right: np.ndarray
    feature: np.ndarray
    threshold: FloatArray
    interfering: np.ndarray
    n_samples: np.ndarray
    class_weight: FloatArray | None = None

    def interfering_fraction(self, node: int) -> float:
        """The interfering share of ``node``'s weight (the tree's probability of interference
        there)."""
        if self.class_weight is None:
            raise InterpnavError("these tree arrays were read without their class weights")
        # Plain floats: numpy's scalar arithmetic cost ~5 us a prediction; a sum of two is
        # the same rounding either way.
        false_weight, true_weight = self.class_weight[node].tolist()
        return float(true_weight / (false_weight + true_weight))

    @classmethod
    def from_estimator(cls, estimator: Any) -> TreeArrays:
        """Read a fitted ``DecisionTreeClassifier`` trained on boolean labels."""
        tree = estimator.tree_
        classes = np.asarray(estimator.classes_)
        # value[:, 0, :] holds per-class counts or fractions; argmax is the same for both.
        value = tree.value[:, 0, :]
        predicted = classes[np.argmax(value, axis=1)]
        class_weight = None
        if classes.dtype == np.bool_ and classes.tolist() == [False, True]:
            class_weight = np.asarray(value, dtype=np.float64)
        return cls(
            children_left=np.asarray(tree.children_left),
            children_right=np.asarray(tree.children_right),
            feature=np.asarray(tree.feature),
            threshold=np.asarray(tree.threshold, dtype=np.float64),
            interfering=np.asarray(predicted, dtype=np.bool_),
            n_samples=np.asarray(tree.n_node_samples),
            class_weight=class_weight,
        )

    @classmethod
    def from_tables(cls, tables: NodeTables) -> TreeArrays:
        """Read a tree fit on boolean labels from the compiled kernel's node tables."""
        links, numbers = tables
        class_weight = numbers[:, Number.FRACTION_FALSE : Number.FRACTION_TRUE + 1]
        return cls(
            children_left=links[:, Link.LEFT],
            children_right=links[:, Link.RIGHT],
            feature=links[:, Link.FEATURE],
            threshold=numbers[:, Number.THRESHOLD],
            # argmax's first-maximum rule: a tie predicts False, the first class.
            interfering=class_weight[:, 1] > class_weight[:, 0],
            n_samples=links[:, Link.N_SAMPLES],
            class_weight=class_weight,
        )

    def is_leaf(self, node: int) -> bool:
        """Whether ``node`` is a leaf."""
        return bool(self.children_left[node] == -1)


def leaf_path(tree: TreeArrays, point: FloatArray) -> list[int]:
    """Node ids from the root to the leaf that ``point`` (shape (n_features,)) falls in.

    The point is rounded to float32 first, as scikit-learn's trees do with their input, so the
    leaf is always the one ``estimator.apply`` gives.
    """
    point = np.asarray(point, dtype=np.float32).astype(np.float64)
    node = 0
    path = [0]
    while not tree.is_leaf(node):
        if point[tree.feature[node]] <= tree.threshold[node]:
            node = int(tree.children_left[node])
        else:
            node = int(tree.children_right[node])
        path.append(node)
    return path


def leaves_of(tree: TreeArrays) -> dict[int, list[int]]:
    """Every leaf id mapped to its root-to-leaf path, leaves in depth-first left-first order."""
    paths: dict[int, list[int]] = {}
    stack: list[list[int]] = [[0]]
    while stack:
        path = stack.pop()
        node = path[-1]
        if tree.is_leaf(node):
            paths[node] = path
            continue
        stack.append([*path, int(tree.children_right[node])])
        stack.append([*path, int(tree.children_left[node])])
    return paths


def leaf_box(tree: TreeArrays, path: Sequence[int]) -> list[tuple[int, float, float]]:
    """The box of the leaf at the end of ``path``: ``(column, lower, upper)`` per tested
    column, in the order first tested, each interval the merge of the path's tests (a left
    branch ``x <= t`` lowers ``upper``, a right branch ``x > t`` raises ``lower``)."""
    if not path or path[0] != 0:
        raise InterpnavError(f"a tree path must start at the root, got {list(path)}")
    bounds: dict[int, list[float]] = {}
    for parent, child in itertools.pairwise(path):
        column = int(tree.feature[parent])
        threshold = float(tree.threshold[parent])
        interval = bounds.setdefault(column, [-math.inf, math.inf])
        if child == tree.children_left[parent]:
            interval[1] = min(interval[1], threshold)
        else:
            interval[0] = max(interval[0], threshold)
    return [(column, lower, upper) for column, (lower, upper) in bounds.items()]


def box_rule(
    box: Sequence[tuple[int, float, float]],
    feature_names: tuple[str, ...],
    *,
    interfering: bool,
    leaf_id: int,
    n_samples: int,
) -> Rule:
    """The rule of a leaf box (see :func:`leaf_box`): one condition per row, the lower bound
    exclusive and a finite upper bound inclusive, as a tree's branches are."""
    conditions = tuple(
        _frozen(
            Condition,
            attribute=feature_names[column],
            lower=lower,
            upper=upper,
            lower_inclusive=False,
            upper_inclusive=math.isfinite(upper),
        )
        for column, lower, upper in box
    )
    return _frozen(
        Rule,
        conditions=conditions,
        interfering=interfering,
        leaf_id=leaf_id,
        n_samples=n_samples,
        note="",
    )


def leaf_rule(tree: TreeArrays, path: list[int], feature_names: tuple[str, ...]) -> Rule:
    """The box of the leaf at the end of ``path``, one merged interval per attribute."""
    leaf = path[-1] if path else -1
    box = leaf_box(tree, path)
    return box_rule(
        box,
        feature_names,
        interfering=bool(tree.interfering[leaf]),
        leaf_id=int(leaf),
        n_samples=int(tree.n_samples[leaf]),
    )


def leaf_rules(
    tree: TreeArrays, feature_names: tuple[str, ...], wanted: np.ndarray | None = None
) -> dict[int, Rule]:
    """Every leaf's :func:`leaf_rule`, in the order of :func:`leaves_of`, from one traversal.

    Equal, leaf for leaf, to ``leaf_rule(tree, path, feature_names)`` for each path of
    ``leaves_of(tree)``; one pass shares the work of common path prefixes. ``wanted`` (a bool
    array over nodes) limits the result to the leaves it marks; subtrees without a wanted
    leaf are not walked.
    """
    left = tree.children_left.tolist()
    right = tree.children_right.tolist()
    feature = tree.feature.tolist()
    threshold = tree.threshold.tolist()
    n_nodes = len(left)
    if wanted is None:
        walk = [True] * n_nodes
    else:
        # scikit-learn numbers children after their parent, so one backward pass marks every
        # node whose subtree holds a wanted leaf.
        walk = [bool(w) for w in wanted.tolist()]
        for node in range(n_nodes - 1, -1, -1):
            if left[node] != -1:
                walk[node] = walk[left[node]] or walk[right[node]]
    interfering = tree.interfering.tolist()
    n_samples = tree.n_samples.tolist()
    rules: dict[int, Rule] = {}
    # (node, the conditions of its box in order of first test, column -> position in them).
    # A child shares its parent's conditions but the one on the split column, so each edge
    # walked makes one Condition, not each leaf one per constrained column.
    stack: list[tuple[int, tuple[Condition, ...], dict[int, int]]] = []
    if walk and walk[0]:
        stack.append((0, (), {}))
    while stack:
        node, conditions, position = stack.pop()
        if left[node] == -1:
            rules[node] = _frozen(
                Rule,
                conditions=conditions,
                interfering=bool(interfering[node]),
                leaf_id=node,
                n_samples=int(n_samples[node]),
                note="",
            )
            continue
        column = feature[node]
        cut = threshold[node]
        at = position.get(column)
        if at is None:
            lower, upper = -math.inf, math.inf
            child_position = {**position, column: len(conditions)}
        else:
            lower, upper = conditions[at].lower, conditions[at].upper
            child_position = position
        name = feature_names[column]
        for child, child_lower, child_upper in (
            (right[node], max(lower, cut), upper),
            (left[node], lower, min(upper, cut)),
        ):
            if not walk[child]:
                continue
            condition = _frozen(
                Condition,
                attribute=name,
                lower=child_lower,
                upper=child_upper,
                lower_inclusive=False,
                upper_inclusive=child_upper != math.inf,
            )
            if at is None:
                child_conditions = (*conditions, condition)
            else:
                child_conditions = (*conditions[:at], condition, *conditions[at + 1 :])
            stack.append((child, child_conditions, child_position))
    return rules


_FrozenT = TypeVar("_FrozenT")


def _frozen(cls: type[_FrozenT], **fields: Any) -> _FrozenT:
    """``cls(**fields)`` for a frozen dataclass given every field.

    A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``; filling
    the instance's ``__dict__`` makes the same object in about half the time, and a decision
    makes a few hundred rules and conditions. Equal to the constructed object (tests compare).
    """
    instance = object.__new__(cls)
    instance.__dict__.update(fields)
    return instance


def apply_rows(tree: TreeArrays, rows: FloatArray) -> np.ndarray:
    """Leaf id of every row of ``rows`` (shape (m, n_features)), as ``estimator.apply`` gives.

    Rows are rounded to float32 first, as scikit-learn's trees do with their input.
    """
    points = np.asarray(rows, dtype=np.float32).astype(np.float64)
    node = np.zeros(points.shape[0], dtype=np.int64)
    active = np.flatnonzero(tree.children_left[node] != -1)
    while active.size:
        at = node[active]
        goes_left = points[active, tree.feature[at]] <= tree.threshold[at]
        node[active] = np.where(goes_left, tree.children_left[at], tree.children_right[at])
        active = active[tree.children_left[node[active]] != -1]
    return node
