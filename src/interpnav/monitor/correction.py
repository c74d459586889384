"""The correction tree and the choice of its best non-interfering leaf (paper Sec. IV-C, IV-E).

Scores (``docs/architecture.md``, "Terms", corrects the paper's ``e_n = 1 - p(lambda)``):

``node-risk``
    ``error * risk`` where ``error = w_int / w`` is the interfering fraction of the leaf's
    weight and ``risk = gini * w / W`` its weighted Gini impurity ``1 - p^2 - (1-p)^2`` times the
    fraction of the tree's total weight ``W`` reaching it (MATLAB's ``NodeRisk``).
``laplace``
    The Laplace estimate of the leaf's error, ``(n_int + 1) / (n + 2)``, on *effective counts*:
    weights rescaled so they sum to the number of samples the tree was fitted on
    (``n = w * N / W``, ``n_int = w_int * N / W``), so a leaf of unweighted data gets its plain
    counts. It is used alone, not multiplied by the risk: a pure leaf has zero Gini impurity, so
    any product with the risk would again let a one-sample pure leaf (1/3) tie a large pure leaf
    and beat a large nearly pure one, which is the flaw this criterion exists to fix.

Ties (scores equal to 12 decimals) go to more support (leaf weight), then to the smallest change
from the current command, then to the higher velocity.

The change between two commands is ``|dv| / v_span + |dlane| / lane_span`` with the spans of the
training grid (1 when the grid has a single value), so one full sweep of either axis counts the
same.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from interpnav.monitor.rules import Condition, Rule
from interpnav.types import FloatArray, TrainingGrid

__all__ = [
    "CandidateLeaf",
    "LeafStats",
    "command_change",
    "grid_target",
    "rank_candidates",
    "score_leaf",
]

Criterion = Literal["node-risk", "laplace"]
_TIE_DECIMALS = 12


@dataclass(frozen=True)
class LeafStats:
    """Weighted class counts of one leaf.

    Parameters
    ----------
    weight : float
        Sample weight reaching the leaf.
    interfering_weight : float
        Part of it labelled interfering.
    total_weight : float
        Weight of the whole tree (the root).
    n_fitted : int
        Number of samples the tree was fitted on (for the Laplace effective counts).
    """

    weight: float
    interfering_weight: float
    total_weight: float
    n_fitted: int

    @property
    def node_error(self) -> float:
        """Interfering fraction of the leaf's weight."""
        return self.interfering_weight / self.weight if self.weight > 0 else 1.0

    @property
    def node_risk(self) -> float:
        """Gini impurity times the fraction of the tree's weight reaching the leaf."""
        p = self.node_error if self.weight > 0 else 0.0
        gini = 1.0 - p * p - (1.0 - p) * (1.0 - p)
        return gini * self.weight / self.total_weight if self.total_weight > 0 else 0.0

    @property
    def laplace_error(self) -> float:
        """``(n_int + 1) / (n + 2)`` on effective counts (see the module docstring)."""
        factor = self.n_fitted / self.total_weight if self.total_weight > 0 else 0.0
        return (self.interfering_weight * factor + 1.0) / (self.weight * factor + 2.0)


def score_leaf(stats: LeafStats, criterion: Criterion) -> float:
    """The score to minimise, dimensionless."""
    if criterion == "node-risk":
        return stats.node_error * stats.node_risk
    return stats.laplace_error


def command_change(a: tuple[float, float], b: tuple[float, float], grid: TrainingGrid) -> float:
    """Distance between two (velocity m/s, lane m) commands, dimensionless."""
    v_span = (grid.velocities[-1] - grid.velocities[0]) or 1.0
    lane_span = (grid.lanes[-1] - grid.lanes[0]) or 1.0
    return abs(a[0] - b[0]) / v_span + abs(a[1] - b[1]) / lane_span


def grid_target(
    rule: Rule, grid: TrainingGrid, current: tuple[float, float]
) -> tuple[float, float] | None:
    """The grid (velocity, lane) inside the rule's box closest to ``current``; None if none.

    Ties in distance go to the higher velocity, then to the lower lane.
    """
    velocity_conditions = tuple(c for c in rule.conditions if c.attribute == "v_r")
    lane_conditions = tuple(c for c in rule.conditions if c.attribute == "lane")
    return _grid_target(velocity_conditions, lane_conditions, grid, current)


@functools.lru_cache(maxsize=4096)
def _grid_target(
    velocity_conditions: tuple[Condition, ...],
    lane_conditions: tuple[Condition, ...],
    grid: TrainingGrid,
    current: tuple[float, float],
) -> tuple[float, float] | None:
    # Memoized: the thresholds of correction trees lie between grid values, so the same few
    # boxes come back decision after decision (every argument is immutable).
    # A leaf box is a product of intervals, so velocities and lanes are filtered apart.
    velocities = [v for v in grid.velocities if all(c.contains(v) for c in velocity_conditions)]
    lanes = [lane for lane in grid.lanes if all(c.contains(lane) for c in lane_conditions)]
    inside = [(v, lane) for v in velocities for lane in lanes]
    if not inside:
        return None
    return min(inside, key=lambda c: (command_change(c, current, grid), -c[0], c[1]))


@dataclass(frozen=True)
class CandidateLeaf:
    """A non-interfering leaf of the correction tree, scored.

    Parameters
    ----------
    rule : Rule
        The leaf's box in ``(v_r, lane)``.
    stats : LeafStats
        Its weighted counts.
    score : float
        The criterion's score (lower is better).
    target : tuple of (float, float) or None
        The grid command inside the box closest to the current command, (m/s, m).
    change : float
        Distance of ``target`` from the current command (``inf`` without a target).
    """

    rule: Rule
    stats: LeafStats
    score: float
    target: tuple[float, float] | None
    change: float

    def sort_key(self) -> tuple[float, float, float, float]:
        """Score, then more support, then smaller change, then higher velocity."""
        velocity = self.target[0] if self.target is not None else -math.inf
        return (
            round(self.score, _TIE_DECIMALS),
            -round(self.stats.weight, _TIE_DECIMALS),
            round(self.change, _TIE_DECIMALS),
            -velocity,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "rule": self.rule.to_dict(),
            "weight": self.stats.weight,
            "interfering_weight": self.stats.interfering_weight,
            "node_error": self.stats.node_error,
            "node_risk": self.stats.node_risk,
            "laplace_error": self.stats.laplace_error,
            "score": self.score,
            "target": list(self.target) if self.target is not None else None,
            "change": self.change if math.isfinite(self.change) else None,
        }


def make_candidate(
    rule: Rule,
    stats: LeafStats,
    criterion: Criterion,
    grid: TrainingGrid,
    current: tuple[float, float],
) -> CandidateLeaf:
    """Score one non-interfering leaf and find its grid target."""
    target = grid_target(rule, grid, current)
    change = command_change(target, current, grid) if target is not None else math.inf
    return CandidateLeaf(
        rule=rule,
        stats=stats,
        score=score_leaf(stats, criterion),
        target=target,
        change=change,
    )


def rank_candidates(candidates: list[CandidateLeaf]) -> list[CandidateLeaf]:
    """Candidates with a grid target, best first (see the module docstring for the order)."""
    return sorted((c for c in candidates if c.target is not None), key=CandidateLeaf.sort_key)


def weights_per_owner(owner: np.ndarray, weights: FloatArray, n_owners: int) -> FloatArray:
    """Total sample weight of each human in a correction set, shape (n_owners,)."""
    return np.asarray(np.bincount(owner, weights=weights, minlength=n_owners), dtype=np.float64)
