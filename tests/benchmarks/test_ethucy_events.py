"""The event classification and lane-change count of ``benchmarks/ethucy_events.py``.

Hand-made histories whose answers are worked out by hand: a person watched every 0.1 s from
t = 0 to 1.9 s, the event at t = 2.0 s.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _scripts import load_script

events = load_script("ethucy_events")

STEP_S = 0.1
TIMES_S = np.arange(20) * STEP_S  # 0.0 .. 1.9 s
EVENT_S = 20 * STEP_S  # 2.0 s


def _flags(*spans: tuple[float, float]) -> np.ndarray:
    """True at the steps in any [start, end) span, s."""
    out = np.zeros(TIMES_S.size, dtype=np.bool_)
    for start, end in spans:
        out |= (TIMES_S >= start - 1e-9) & (TIMES_S < end - 1e-9)
    return out


def _classify(in_range: np.ndarray, interfering: np.ndarray) -> Any:
    return events.classify_event(EVENT_S, TIMES_S, in_range, interfering)


def test_warned_early_enough_is_foreseen_with_its_lead() -> None:
    # In range throughout (2.0 s); first interfering at 0.5 s: lead 1.5 s.
    result = _classify(_flags((0.0, 2.0)), _flags((0.5, 2.0)))
    assert result.kind == "foreseen"
    assert result.seen_s == pytest.approx(2.0)
    assert result.lead_s == pytest.approx(1.5)


def test_warned_too_late_is_late() -> None:
    # Interfering only from 1.5 s: 0.5 s of warning.
    result = _classify(_flags((0.0, 2.0)), _flags((1.5, 2.0)))
    assert result.kind == "late"
    assert result.lead_s == pytest.approx(0.5)


def test_seen_long_but_never_flagged_is_unforeseen() -> None:
    result = _classify(_flags((0.0, 2.0)), _flags())
    assert (result.kind, result.lead_s) == ("unforeseen", None)
    assert result.seen_s == pytest.approx(2.0)


def test_only_the_last_stretch_in_range_counts() -> None:
    # Seen 0.0-0.8 s and flagged then, out of range 0.9-1.2 s, back at 1.3 s: 0.7 s before the
    # event, and the old warning belongs to the earlier stretch.
    result = _classify(_flags((0.0, 0.9), (1.3, 2.0)), _flags((0.2, 0.9)))
    assert (result.kind, result.lead_s) == ("sudden", None)
    assert result.seen_s == pytest.approx(0.7)


def test_exactly_one_second_in_range_is_not_sudden() -> None:
    # In range from 1.0 s, flagged from 1.0 s: seen 1.0 s, lead 1.0 s, both on the boundary.
    result = _classify(_flags((1.0, 2.0)), _flags((1.0, 2.0)))
    assert result.kind == "foreseen"
    assert result.seen_s == pytest.approx(1.0)
    # One step less (from 1.1 s) is sudden.
    assert _classify(_flags((1.1, 2.0)), _flags((1.1, 2.0))).kind == "sudden"


def test_out_of_range_just_before_or_never_seen_is_sudden() -> None:
    left = _classify(_flags((0.0, 1.9)), _flags((0.0, 1.9)))
    assert (left.kind, left.seen_s, left.lead_s) == ("sudden", 0.0, None)
    never = events.classify_event(0.0, np.zeros(0), np.zeros(0, bool), np.zeros(0, bool))
    assert never.kind == "sudden"


def test_steps_at_and_after_the_event_are_ignored() -> None:
    times = np.arange(30) * STEP_S  # up to 2.9 s
    in_range = times >= 1.5 - 1e-9
    interfering = times >= 2.0 - 1e-9  # flagged only from the event's own step on
    result = events.classify_event(EVENT_S, times, in_range, interfering)
    assert (result.kind, result.lead_s) == ("sudden", None)
    assert result.seen_s == pytest.approx(0.5)


def test_inconsistent_histories_are_refused() -> None:
    with pytest.raises(events.EventsError, match="one length"):
        events.classify_event(EVENT_S, TIMES_S, _flags()[:-1], _flags())
    with pytest.raises(events.EventsError, match="not in range"):
        _classify(_flags((0.0, 1.0)), _flags((0.5, 1.5)))
    with pytest.raises(events.EventsError, match="increasing"):
        events.classify_event(EVENT_S, TIMES_S[::-1].copy(), _flags(), _flags())


def _decision(action: str, command: list[float] | None, current: list[float]) -> dict[str, Any]:
    return {"decision": {"action": action, "command": command, "current_command": current}}


def test_lane_changes_between_consecutive_decisions() -> None:
    decisions = [
        _decision("nominal", None, [1.0, 0.0]),  # lane 0
        _decision("correct", [1.0, -2.0], [1.0, 0.0]),  # 0 -> -2: change, jump
        _decision("correct", [1.0, 2.0], [1.0, -2.0]),  # -2 -> 2 after a correction: jump
        _decision("correct", [1.0, 1.0], [1.0, 2.0]),  # 2 -> 1 after a correction: change
        _decision("nominal", None, [1.0, 1.0]),  # keeps lane 1
        _decision("correct", [1.0, 1.0], [1.0, 1.0]),  # 1 -> 1: no change
        _decision("explore", [0.5, -1.0], [1.0, 1.0]),  # lane -1, not a correction
        _decision("correct", [1.0, 1.0], [0.5, -1.0]),  # -1 -> 1: change, jump
    ]
    assert events.lane_changes(decisions) == {
        "correcting": 5,
        "changed": 4,
        "jumps": 3,
        "repeat": 2,
        "repeat_changed": 2,
        "repeat_jumps": 1,
    }
    # A first decision has nothing to change from.
    first = events.lane_changes([_decision("correct", [1.0, 2.0], [1.0, 0.0])])
    assert set(first.values()) == {0}


def test_disagreements_with_the_committed_bench_are_named() -> None:
    trial = {
        "planner": "dt",
        "trial": 4,
        "interference_free": False,
        "interference_events": 2,
        "min_distance_m": 0.1 + 0.2,
    }
    row = {"interference_free": "false", "interference_events": "2", "min_distance_m": "0.3"}
    # 0.1 + 0.2 is not the float 0.3: bit for bit means bit for bit.
    found = events.disagreements([trial], {("dt", 4): row})
    assert len(found) == 1 and "dt trial 4" in found[0]
    row["min_distance_m"] = repr(0.1 + 0.2)
    assert events.disagreements([trial], {("dt", 4): row}) == []
    assert "not in the committed" in events.disagreements([trial], {})[0]
