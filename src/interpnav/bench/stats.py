"""Benchmark statistics: the per-trial outcome, the Wilson interval and the per-planner summary.

Rates are over the trials that ran (status ``ok``); failed trials are counted apart. Means of
a metric skip trials where it is undefined (the time to goal of a robot that never arrived)
or infinite (the minimum time to collision of a trial that never had anybody on a collision
course; the distance of a trial without people).
Decision times are pooled over every decision of every trial of a planner before taking
percentiles, so a long trial weighs by its number of decisions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Any, Literal

import numpy as np

from interpnav.types import InterpnavError

__all__ = [
    "TIMING_COLUMNS",
    "PairedDifference",
    "PlannerSummary",
    "TrialOutcome",
    "paired_difference",
    "summarize_planner",
    "wilson_interval",
]

Status = Literal["ok", "failed"]


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927; Newcombe 1998).

    Parameters
    ----------
    successes : int
        Number of successes, ``0 <= successes <= trials``.
    trials : int
        Number of trials, >= 1.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (low, high) : tuple of float
        Interval bounds in [0, 1].

    Raises
    ------
    InterpnavError
        For no trials, a success count out of range or a confidence outside (0, 1).
    """
    if isinstance(trials, bool) or int(trials) != trials or trials < 1:
        raise InterpnavError(f"the Wilson interval needs at least one trial, got {trials}")
    if isinstance(successes, bool) or int(successes) != successes or not 0 <= successes <= trials:
        raise InterpnavError(f"successes must be an integer in [0, {trials}], got {successes}")
    if not 0.0 < confidence < 1.0:
        raise InterpnavError(f"confidence must be in (0, 1), got {confidence}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    n = float(trials)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n)
    half = z / (1.0 + z2 / n) * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    # At p = 0 or 1 the bound is exactly 0 or 1; rounding must not leave it a hair off.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


@dataclass(frozen=True)
class PairedDifference:
    """Two planners' success rates on the same trials, and how far apart they are.

    Attributes
    ----------
    trials : int
        Trials both ran, n.
    both, only_first, only_second, neither : int
        The paired table: trials both kept clear, only the first, only the second, neither.
    difference : float
        ``(only_first - only_second) / n``, the first's rate minus the second's.
    ci95_low, ci95_high : float
        Newcombe's (1998, method 10) score interval of the difference, at 95%.
    mcnemar_p : float
        Two-sided exact McNemar p-value (a binomial test of ``only_first`` out of the
        discordant trials at 1/2); 1.0 when no trial is discordant.
    """

    trials: int
    both: int
    only_first: int
    only_second: int
    neither: int
    difference: float
    ci95_low: float
    ci95_high: float
    mcnemar_p: float

    @property
    def verdict(self) -> Literal["above", "below", "within"]:
        """``above`` when the whole interval is above 0 (the first beyond the second),
        ``below`` when it is below 0, else ``within`` (the issues' "not below" is "not
        below"; "above" is "above")."""
        if self.ci95_low > 0.0:
            return "above"
        return "below" if self.ci95_high < 0.0 else "within"


def paired_difference(
    both: int, only_first: int, only_second: int, neither: int, confidence: float = 0.95
) -> PairedDifference:
    """The difference of two success rates on paired trials, its interval and McNemar's test.

    The interval is Newcombe's hybrid score interval for paired proportions (Newcombe 1998,
    *Statistics in Medicine* 17:2635, method 10): each rate's Wilson interval, combined with the
    correlation ``phi`` of the paired table. Unlike the Wald interval it stays inside [-1, 1]
    and does not collapse to a point when one planner wins or loses every discordant trial.

    Parameters
    ----------
    both, only_first, only_second, neither : int
        The paired 2 x 2 table, counts >= 0 that add up to at least 1.
    confidence : float
        Two-sided level of the interval, in (0, 1).

    Returns
    -------
    PairedDifference
        The table, the difference, its interval and the exact McNemar p-value.

    Raises
    ------
    InterpnavError
        For a negative count or no trials.
    """
    counts = (both, only_first, only_second, neither)
    if any(isinstance(c, bool) or int(c) != c or c < 0 for c in counts):
        raise InterpnavError(f"a paired table needs counts >= 0, got {counts}")
    a, b, c, d = (int(v) for v in counts)
    n = a + b + c + d
    if n == 0:
        raise InterpnavError("a paired table needs at least one trial")
    p1, p2 = (a + b) / n, (a + c) / n
    low1, high1 = wilson_interval(a + b, n, confidence)
    low2, high2 = wilson_interval(a + c, n, confidence)
    margins = (a + b) * (c + d) * (a + c) * (b + d)
    phi = (a * d - b * c) / math.sqrt(margins) if margins > 0 else 0.0
    below = math.sqrt(
        max(0.0, (p1 - low1) ** 2 - 2 * phi * (p1 - low1) * (high2 - p2) + (high2 - p2) ** 2)
    )
    above = math.sqrt(
        max(0.0, (high1 - p1) ** 2 - 2 * phi * (high1 - p1) * (p2 - low2) + (p2 - low2) ** 2)
    )
    difference = (b - c) / n
    discordant = b + c
    if discordant == 0:
        p_value = 1.0
    else:
        tail = sum(math.comb(discordant, k) for k in range(min(b, c) + 1)) / 2.0**discordant
        p_value = min(1.0, 2.0 * tail)
    return PairedDifference(
        trials=n,
        both=a,
        only_first=b,
        only_second=c,
        neither=d,
        difference=difference,
        ci95_low=max(-1.0, difference - below),
        ci95_high=min(1.0, difference + above),
        mcnemar_p=p_value,
    )


@dataclass(frozen=True)
class TrialOutcome:
    """What one trial (one planner, one seed) gave.

    Metrics are ``None`` for a failed trial.

    Parameters
    ----------
    scenario, planner : str
        Names.
    trial : int
        Trial index ``i``, 0-based.
    seed : int
        The trial's seed ``S + i``.
    status : {"ok", "failed"}
        Whether the trial ran to its end.
    error : str
        One line: the exception type and message of a failed trial ("" when ok).
    interference_free : bool or None
        No interference event in the episode.
    interference_events : int or None
        Number of interference events (entries into ``delta_th``).
    min_distance_m : float or None
        Minimum robot-human distance, m (``inf`` when nobody was ever there).
    max_path_deviation_m : float or None
        Largest deviation of a person from their intended path, m.
    reached_goal : bool or None
        The robot reached its goal before the episode's time limit.
    success : bool or None
        The robot reached its goal within the benchmark's time limit.
    time_to_goal_s : float or None
        When the robot reached its goal, s (None when it did not).
    path_length_m : float or None
        Length of the robot's path, m.
    corrections, explorations : int or None
        Monitor decisions that corrected / explored (0 for planners without a monitor).
    failsafe_steps : int or None
        Control steps driven in fail-safe mode.
    collision_free : bool or None
        No contact event (centre distance below robot radius + person radius) in the episode.
    collisions : int or None
        Number of contact events, each entry into contact counted once per person.
    collisions_while_moving : int or None
        Of the contact events, those that began while the robot moved faster than
        :data:`interpnav.metrics.MOVING_SPEED_MPS`.
    wall_collisions : int or None
        Number of times the robot came into contact with an obstacle (0 in open space).
    max_obstacle_overlap_m : float or None
        The deepest any person's disc overlapped an obstacle in the episode, m (0 in open
        space).
    contacts : tuple of dict
        Every contact event of the trial (:meth:`interpnav.metrics.ContactEvent.to_dict`),
        written to ``contacts.csv``, not to ``trials.csv``.
    intimate_time_share, personal_time_share, social_time_share : float or None
        Share of the episode's rows with somebody within 0.45, 1.2, 3.6 m of the robot's body
        edge, in [0, 1].
    min_time_to_collision_s : float or None
        Smallest constant-velocity time to collision with any person, s (``inf``: never).
    path_irregularity_rad : float or None
        Mean absolute angle between the robot's heading and the direction to its goal, rad.
    mean_jerk_mps3 : float or None
        The robot's mean absolute jerk, m/s^3.
    applied_corrections : int or None
        Corrections applied, each counted once when it started (0 for planners without).
    valid_corrections : int or None
        Of them, those whose triggers stayed beyond ``delta_th`` over the horizon.
    correction_validity : float or None
        ``valid_corrections / applied_corrections``; None without corrections.
    decision_ms : tuple of float
        Wall time of every decision of the trial, ms (timing: not reproducible bit for bit).
    wall_s : float
        Wall time of the whole trial, s (timing).
    """

    scenario: str
    planner: str
    trial: int
    seed: int
    status: Status
    error: str = ""
    interference_free: bool | None = None
    interference_events: int | None = None
    min_distance_m: float | None = None
    max_path_deviation_m: float | None = None
    reached_goal: bool | None = None
    success: bool | None = None
    time_to_goal_s: float | None = None
    path_length_m: float | None = None
    corrections: int | None = None
    explorations: int | None = None
    failsafe_steps: int | None = None
    collision_free: bool | None = None
    collisions: int | None = None
    collisions_while_moving: int | None = None
    wall_collisions: int | None = None
    max_obstacle_overlap_m: float | None = None
    intimate_time_share: float | None = None
    personal_time_share: float | None = None
    social_time_share: float | None = None
    min_time_to_collision_s: float | None = None
    path_irregularity_rad: float | None = None
    mean_jerk_mps3: float | None = None
    applied_corrections: int | None = None
    valid_corrections: int | None = None
    correction_validity: float | None = None
    contacts: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    decision_ms: tuple[float, ...] = field(default=(), repr=False)
    wall_s: float = 0.0

    def row(self) -> dict[str, Any]:
        """The trial as one row of ``trials.csv`` (decision times reduced to p50/p95/max)."""
        times = np.asarray(self.decision_ms, dtype=np.float64)
        return {
            "scenario": self.scenario,
            "planner": self.planner,
            "trial": self.trial,
            "seed": self.seed,
            "status": self.status,
            "error": self.error,
            "interference_free": self.interference_free,
            "interference_events": self.interference_events,
            "collision_free": self.collision_free,
            "collisions": self.collisions,
            "collisions_while_moving": self.collisions_while_moving,
            "wall_collisions": self.wall_collisions,
            "max_obstacle_overlap_m": self.max_obstacle_overlap_m,
            "min_distance_m": self.min_distance_m,
            "max_path_deviation_m": self.max_path_deviation_m,
            "reached_goal": self.reached_goal,
            "success": self.success,
            "time_to_goal_s": self.time_to_goal_s,
            "path_length_m": self.path_length_m,
            "intimate_time_share": self.intimate_time_share,
            "personal_time_share": self.personal_time_share,
            "social_time_share": self.social_time_share,
            "min_time_to_collision_s": self.min_time_to_collision_s,
            "path_irregularity_rad": self.path_irregularity_rad,
            "mean_jerk_mps3": self.mean_jerk_mps3,
            "corrections": self.corrections,
            "explorations": self.explorations,
            "failsafe_steps": self.failsafe_steps,
            "applied_corrections": self.applied_corrections,
            "valid_corrections": self.valid_corrections,
            "correction_validity": self.correction_validity,
            "decisions": int(times.size),
            "decision_ms_p50": float(np.percentile(times, 50)) if times.size else None,
            "decision_ms_p95": float(np.percentile(times, 95)) if times.size else None,
            "decision_ms_max": float(times.max()) if times.size else None,
            "wall_s": self.wall_s,
        }


#: Columns of ``trials.csv`` that are wall-clock timings (differ between identical runs).
TIMING_COLUMNS: tuple[str, ...] = (
    "decision_ms_p50",
    "decision_ms_p95",
    "decision_ms_max",
    "wall_s",
)


@dataclass(frozen=True)
class PlannerSummary:
    """The benchmark figures of one planner (issue 6, item 3).

    Parameters
    ----------
    planner : str
        Planner name.
    trials : int
        Trials run (ok and failed).
    failed_trials : int
        Trials that raised.
    interference_free_rate : float or None
        Fraction of ok trials without any interference event.
    interference_free_rate_ci95_low, interference_free_rate_ci95_high : float or None
        Its 95% Wilson interval.
    mean_min_distance_m : float or None
        Mean over ok trials of the minimum robot-human distance, m.
    success_rate : float or None
        Fraction of ok trials reaching the goal within the time limit.
    mean_time_to_goal_s : float or None
        Mean time to goal over the successful trials, s.
    mean_max_path_deviation_m : float or None
        Mean over ok trials of the largest path deviation, m.
    mean_interference_events : float or None
        Mean number of interference events per ok trial.
    collision_free_rate : float or None
        Fraction of ok trials without any contact event (of those that recorded contacts).
    collision_free_rate_ci95_low, collision_free_rate_ci95_high : float or None
        Its 95% Wilson interval.
    collisions : int or None
        Total number of contact events over the ok trials.
    collisions_while_moving : int or None
        Of them, those that began while the robot moved faster than
        :data:`interpnav.metrics.MOVING_SPEED_MPS`.
    wall_collisions : int or None
        Total number of the robot's obstacle contacts over the ok trials.
    max_obstacle_overlap_m : float or None
        The deepest person-obstacle overlap of any ok trial, m.
    mean_intimate_time_share, mean_personal_time_share, mean_social_time_share : float or None
        Mean over ok trials of the share of time somebody is in the zone, in [0, 1].
    mean_min_time_to_collision_s : float or None
        Mean over the ok trials with a finite one of the minimum time to collision, s (trials
        never on a collision course are left out).
    mean_path_irregularity_rad : float or None
        Mean over ok trials of the path irregularity, rad.
    mean_jerk_mps3 : float or None
        Mean over ok trials of the robot's mean absolute jerk, m/s^3.
    applied_corrections : int or None
        Corrections applied over the ok trials (None when no trial counted them).
    valid_corrections : int or None
        Of them, those whose triggers stayed beyond ``delta_th`` over the horizon.
    correction_validity : float or None
        ``valid_corrections / applied_corrections``, pooled over the trials (a trial weighs by
        its number of corrections); None without corrections.
    correction_validity_ci95_low, correction_validity_ci95_high : float or None
        Its 95% Wilson interval (corrections taken as independent trials).
    decision_ms_p50, decision_ms_p95, decision_ms_max : float or None
        Percentiles of the decision time over all decisions, ms (None without decisions).
    """

    planner: str
    trials: int
    failed_trials: int
    interference_free_rate: float | None
    interference_free_rate_ci95_low: float | None
    interference_free_rate_ci95_high: float | None
    mean_min_distance_m: float | None
    success_rate: float | None
    mean_time_to_goal_s: float | None
    mean_max_path_deviation_m: float | None
    mean_interference_events: float | None
    decision_ms_p50: float | None
    decision_ms_p95: float | None
    decision_ms_max: float | None
    collision_free_rate: float | None = None
    collision_free_rate_ci95_low: float | None = None
    collision_free_rate_ci95_high: float | None = None
    collisions: int | None = None
    collisions_while_moving: int | None = None
    wall_collisions: int | None = None
    max_obstacle_overlap_m: float | None = None
    mean_intimate_time_share: float | None = None
    mean_personal_time_share: float | None = None
    mean_social_time_share: float | None = None
    mean_min_time_to_collision_s: float | None = None
    mean_path_irregularity_rad: float | None = None
    mean_jerk_mps3: float | None = None
    applied_corrections: int | None = None
    valid_corrections: int | None = None
    correction_validity: float | None = None
    correction_validity_ci95_low: float | None = None
    correction_validity_ci95_high: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (one key per field)."""
        return {
            "planner": self.planner,
            "trials": self.trials,
            "failed_trials": self.failed_trials,
            "interference_free_rate": self.interference_free_rate,
            "interference_free_rate_ci95_low": self.interference_free_rate_ci95_low,
            "interference_free_rate_ci95_high": self.interference_free_rate_ci95_high,
            "mean_min_distance_m": self.mean_min_distance_m,
            "success_rate": self.success_rate,
            "mean_time_to_goal_s": self.mean_time_to_goal_s,
            "mean_max_path_deviation_m": self.mean_max_path_deviation_m,
            "mean_interference_events": self.mean_interference_events,
            "collision_free_rate": self.collision_free_rate,
            "collision_free_rate_ci95_low": self.collision_free_rate_ci95_low,
            "collision_free_rate_ci95_high": self.collision_free_rate_ci95_high,
            "collisions": self.collisions,
            "collisions_while_moving": self.collisions_while_moving,
            "wall_collisions": self.wall_collisions,
            "max_obstacle_overlap_m": self.max_obstacle_overlap_m,
            "mean_intimate_time_share": self.mean_intimate_time_share,
            "mean_personal_time_share": self.mean_personal_time_share,
            "mean_social_time_share": self.mean_social_time_share,
            "mean_min_time_to_collision_s": self.mean_min_time_to_collision_s,
            "mean_path_irregularity_rad": self.mean_path_irregularity_rad,
            "mean_jerk_mps3": self.mean_jerk_mps3,
            "applied_corrections": self.applied_corrections,
            "valid_corrections": self.valid_corrections,
            "correction_validity": self.correction_validity,
            "correction_validity_ci95_low": self.correction_validity_ci95_low,
            "correction_validity_ci95_high": self.correction_validity_ci95_high,
            "decision_ms_p50": self.decision_ms_p50,
            "decision_ms_p95": self.decision_ms_p95,
            "decision_ms_max": self.decision_ms_max,
        }


def _mean(values: Sequence[float | int | None]) -> float | None:
    present = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.mean(present)) if present else None


def summarize_planner(planner: str, outcomes: Sequence[TrialOutcome]) -> PlannerSummary:
    """The figures of one planner from its trials.

    Parameters
    ----------
    planner : str
        The planner's name; only outcomes of this planner are used.
    outcomes : sequence of TrialOutcome
        Trials (of any planner).

    Returns
    -------
    PlannerSummary
        Rates and means are None when no trial of the planner ran.
    """
    mine = [o for o in outcomes if o.planner == planner]
    ok = [o for o in mine if o.status == "ok"]
    n_ok = len(ok)
    rate: float | None = None
    low: float | None = None
    high: float | None = None
    success: float | None = None
    if n_ok:
        free = sum(1 for o in ok if o.interference_free)
        rate = free / n_ok
        low, high = wilson_interval(free, n_ok)
        success = sum(1 for o in ok if o.success) / n_ok
    contact = [o for o in ok if o.collision_free is not None]
    collision_rate: float | None = None
    collision_low: float | None = None
    collision_high: float | None = None
    if contact:
        untouched = sum(1 for o in contact if o.collision_free)
        collision_rate = untouched / len(contact)
        collision_low, collision_high = wilson_interval(untouched, len(contact))
    counted = [o.collisions for o in ok if o.collisions is not None]
    moving = [o.collisions_while_moving for o in ok if o.collisions_while_moving is not None]
    walls = [o.wall_collisions for o in ok if o.wall_collisions is not None]
    overlaps = [o.max_obstacle_overlap_m for o in ok if o.max_obstacle_overlap_m is not None]
    judged = [o for o in ok if o.applied_corrections is not None]
    applied = sum(int(o.applied_corrections or 0) for o in judged)
    valid = sum(int(o.valid_corrections or 0) for o in judged)
    validity: float | None = None
    validity_low: float | None = None
    validity_high: float | None = None
    if applied:
        validity = valid / applied
        validity_low, validity_high = wilson_interval(valid, applied)
    times = np.asarray([t for o in ok for t in o.decision_ms], dtype=np.float64)
    return PlannerSummary(
        planner=planner,
        trials=len(mine),
        failed_trials=len(mine) - n_ok,
        interference_free_rate=rate,
        interference_free_rate_ci95_low=low,
        interference_free_rate_ci95_high=high,
        mean_min_distance_m=_mean([o.min_distance_m for o in ok]),
        success_rate=success,
        mean_time_to_goal_s=_mean([o.time_to_goal_s for o in ok if o.success]),
        mean_max_path_deviation_m=_mean([o.max_path_deviation_m for o in ok]),
        mean_interference_events=_mean([o.interference_events for o in ok]),
        decision_ms_p50=float(np.percentile(times, 50)) if times.size else None,
        decision_ms_p95=float(np.percentile(times, 95)) if times.size else None,
        decision_ms_max=float(times.max()) if times.size else None,
        collision_free_rate=collision_rate,
        collision_free_rate_ci95_low=collision_low,
        collision_free_rate_ci95_high=collision_high,
        collisions=sum(counted) if counted else None,
        collisions_while_moving=sum(moving) if moving else None,
        wall_collisions=sum(walls) if walls else None,
        max_obstacle_overlap_m=max(overlaps) if overlaps else None,
        mean_intimate_time_share=_mean([o.intimate_time_share for o in ok]),
        mean_personal_time_share=_mean([o.personal_time_share for o in ok]),
        mean_social_time_share=_mean([o.social_time_share for o in ok]),
        mean_min_time_to_collision_s=_mean([o.min_time_to_collision_s for o in ok]),
        mean_path_irregularity_rad=_mean([o.path_irregularity_rad for o in ok]),
        mean_jerk_mps3=_mean([o.mean_jerk_mps3 for o in ok]),
        applied_corrections=applied if judged else None,
        valid_corrections=valid if judged else None,
        correction_validity=validity,
        correction_validity_ci95_low=validity_low,
        correction_validity_ci95_high=validity_high,
    )
