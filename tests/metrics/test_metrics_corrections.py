"""Correction validity on hand-made episodes, answers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _episodes import NAN, episode

from interpnav.metrics import AppliedCorrection, correction_outcomes, correction_validity
from interpnav.types import EpisodeRecord, InterpnavError

# Rows 0.5 s apart (the builder's dt): a 2 s horizon judges the 4 rows after a correction.
HORIZON_S = 2.0


def _distances_episode(*columns: list[float]) -> EpisodeRecord:
    """The robot still at the origin, person ``i`` (id ``i + 1``) at ``columns[i][k]`` m along
    +x at row ``k`` (NaN: not in the scene)."""
    rows = len(columns[0])
    humans = np.full((rows, len(columns), 2), NAN)
    for i, column in enumerate(columns):
        humans[:, i, 0] = column
        humans[:, i, 1] = np.where(np.isnan(column), NAN, 0.0)
    return episode(np.zeros((rows, 2)), humans)


def _correction(step: int, *triggers: int) -> AppliedCorrection:
    return AppliedCorrection(step=step, time_s=0.5 * step, command=(0.4, 1.0), trigger_ids=triggers)


def test_one_trigger_stays_clear_and_one_comes_inside_gives_one_half() -> None:
    record = _distances_episode(
        [3.0, 2.5, 2.0, 1.6, 1.5, 1.6, 2.0, 2.5],  # never below 1.5 m (1.5 is not inside)
        [4.0, 3.0, 2.5, 2.0, 1.4, 2.0, 3.0, 3.0],  # 1.4 m at row 4, within 2 s of row 1
    )
    result = correction_validity(record, [_correction(0, 1), _correction(1, 2)], horizon_s=2.0)
    assert (result.corrections, result.valid, result.share) == (2, 1, 0.5)
    clear, broken = result.outcomes
    assert clear.valid and clear.closest_m == 1.5 and clear.closest_human_id == 1
    assert not broken.valid and broken.closest_m == pytest.approx(1.4)
    assert broken.closest_human_id == 2
    assert (clear.rows, broken.rows) == (4, 4) and not clear.truncated


def test_only_the_rows_after_the_correction_and_within_the_horizon_count() -> None:
    # Inside at row 2 (the decision's own row) and at row 7 (3 s after it): outside the window.
    record = _distances_episode([3.0, 3.0, 1.0, 2.0, 2.0, 2.0, 2.0, 1.0, 3.0])
    assert correction_validity(record, [_correction(2, 1)], horizon_s=2.0).share == 1.0
    # A longer horizon reaches row 7.
    assert correction_validity(record, [_correction(2, 1)], horizon_s=2.5).share == 0.0
    # With a threshold of 0.9 m nobody was ever inside, over any horizon.
    looser = correction_validity(record, [_correction(0, 1)], horizon_s=5.0, delta_th_m=0.9)
    assert looser.share == 1.0 and looser.delta_th_m == 0.9


def test_any_trigger_inside_breaks_a_correction_with_several() -> None:
    record = _distances_episode([3.0] * 6, [3.0, 3.0, 1.2, 3.0, 3.0, 3.0], [3.0] * 6)
    outcomes = correction_outcomes(
        record, [_correction(0, 1, 3), _correction(0, 1, 2)], horizon_s=2.0
    )
    assert [o.valid for o in outcomes] == [True, False]
    # A person who was no trigger does not count, however close.
    assert correction_validity(record, [_correction(0, 3)], horizon_s=2.0).share == 1.0


def test_a_window_past_the_end_is_judged_on_the_rows_recorded() -> None:
    record = _distances_episode([3.0, 3.0, 3.0, 3.0, 2.0])
    (outcome,) = correction_outcomes(record, [_correction(2, 1)], horizon_s=HORIZON_S)
    assert outcome.valid and outcome.rows == 2 and outcome.truncated
    # Applied at the last row: nothing recorded after it, so it is not judged at all.
    assert correction_outcomes(record, [_correction(4, 1)], horizon_s=HORIZON_S) == ()


def test_a_trigger_out_of_the_scene_is_not_inside() -> None:
    record = _distances_episode([2.0, NAN, NAN, NAN, NAN])
    (outcome,) = correction_outcomes(record, [_correction(0, 1)], horizon_s=HORIZON_S)
    assert outcome.valid and math.isinf(outcome.closest_m) and outcome.closest_human_id is None


def test_no_correction_has_no_validity() -> None:
    record = _distances_episode([1.0, 1.0, 1.0])
    result = correction_validity(record, [], horizon_s=HORIZON_S)
    assert (result.corrections, result.valid, result.share) == (0, 0, None)


def test_bad_input_is_named() -> None:
    record = _distances_episode([3.0, 3.0, 3.0])
    with pytest.raises(InterpnavError, match="not a person of the episode"):
        correction_validity(record, [_correction(0, 9)], horizon_s=HORIZON_S)
    with pytest.raises(InterpnavError, match="beyond the episode's 3 rows"):
        correction_validity(record, [_correction(5, 1)], horizon_s=HORIZON_S)
    with pytest.raises(InterpnavError, match="horizon must be positive"):
        correction_validity(record, [_correction(0, 1)], horizon_s=0.0)
    with pytest.raises(InterpnavError, match="names no trigger"):
        _correction(0)
