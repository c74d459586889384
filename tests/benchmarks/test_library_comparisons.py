"""``benchmarks/map_library.py`` and ``tracked_library.py``: the paired counts and McNemar."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _scripts import load_script

script = load_script("map_library")


def _trial(seed: int, clear: bool, contacts: int = 0, time_s: str = "20.0") -> dict[str, str]:
    return {
        "seed": str(seed),
        "status": "ok",
        "interference_free": "true" if clear else "false",
        "collisions": str(contacts),
        "wall_collisions": "0",
        "success": "true" if time_s else "false",
        "time_to_goal_s": time_s,
    }


def test_mcnemar_exact_two_sided() -> None:
    # 0 of 5 discordant pairs one way: 2 * (1/2)^5.
    assert script.mcnemar_p(0, 5) == pytest.approx(2 / 32)
    assert script.mcnemar_p(5, 0) == script.mcnemar_p(0, 5)
    # 2 vs 8: 2 * P(X <= 2), X ~ Bin(10, 1/2) = 2 * 56 / 1024.
    assert script.mcnemar_p(2, 8) == pytest.approx(2 * 56 / 1024)
    assert script.mcnemar_p(3, 3) == 1.0 and script.mcnemar_p(0, 0) == 1.0


def test_paired_counts_match_trials_by_seed() -> None:
    base = [_trial(300, True), _trial(301, False), _trial(302, True), _trial(303, False)]
    other = [_trial(303, True), _trial(302, False), _trial(301, True), _trial(300, True)]
    pair = script.paired(base, other)
    assert pair["only_builtin_clear"] == 1 and pair["only_this_clear"] == 2
    with pytest.raises(SystemExit, match="different seeds"):
        script.paired(base, other[:3])


def test_figures_count_contacts_and_skip_missing_times() -> None:
    rows = [_trial(1, True), _trial(2, False, contacts=2, time_s=""), _trial(3, True, 1, "30.0")]
    f = script.figures(rows)
    assert f["interference_free"] == 2 and f["contacts"] == 3 and f["trials_with_contact"] == 2
    assert f["success_rate"] == pytest.approx(2 / 3)
    assert math.isclose(f["mean_time_to_goal_s"], 25.0)


@pytest.mark.parametrize("name", ["map_library", "tracked_library"])
def test_the_seeds_of_the_committed_tables_are_refused(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    module = load_script(name)
    monkeypatch.setattr(sys, "argv", [name, "--seed", "1040", "--trials", "20"])
    with pytest.raises(SystemExit, match="development seeds only"):
        module.main()
    with pytest.raises(SystemExit, match="unknown library"):
        module.library_for("nope", "crowd", *(() if name == "map_library" else ("lidar",)))
