"""`benchmarks/seed_ranges.py` on hand-made `trials.csv` files, answers counted by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _scripts import load_script

HEADER = "scenario,planner,trial,seed,status,error,interference_free,collisions\n"


seed_ranges = load_script("seed_ranges")


def _bench(directory: Path, rows: list[tuple[str, int, bool, int]]) -> Path:
    directory.mkdir(parents=True)
    lines = [
        f"crowd,{planner},{i},{seed},ok,,{'true' if free else 'false'},{contacts}\n"
        for i, (planner, seed, free, contacts) in enumerate(rows)
    ]
    (directory / "trials.csv").write_text(HEADER + "".join(lines))
    return directory


def test_ranges_are_pooled_and_paired(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first = _bench(
        tmp_path / "a",
        [
            ("dt-rh", 0, True, 0),
            ("dt-rh", 1, False, 1),
            ("cv-mpc", 0, False, 0),
            ("cv-mpc", 1, True, 0),
        ],
    )
    second = _bench(
        tmp_path / "b",
        [("dt-rh", 10, True, 0), ("dt-rh", 11, True, 0), ("cv-mpc", 10, False, 2)],
    )
    out = tmp_path / "ranges.json"
    assert seed_ranges.main([str(first), str(second), "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    by_planner = {entry["planner"]: entry for entry in result["planners"]}
    dt_rh = by_planner["dt-rh"]
    assert dt_rh["trials"] == 4 and dt_rh["interference_free_rate"] == pytest.approx(0.75)
    assert dt_rh["contacts"] == 1
    assert [r["seeds"] for r in dt_rh["ranges"]] == ["0..1", "10..11"]
    assert by_planner["cv-mpc"]["contacts"] == 2
    low, high = dt_rh["interference_free_rate_ci95"]
    assert low < 0.75 < high
    # Seeds 0, 1 and 10 are common: dt-rh alone clear on 0 and 10, cv-mpc alone on 1.
    (pair,) = result["pairs"]
    assert pair["planners"] == ["cv-mpc", "dt-rh"] and pair["trials"] == 3
    assert pair["only_first_clear"] == 1 and pair["only_second_clear"] == 2
    assert pair["both_clear"] == 0 and pair["neither_clear"] == 0
    assert pair["difference"] == pytest.approx(-1 / 3)
    low, high = pair["difference_ci95"]
    assert low < -1 / 3 < high and pair["first_vs_second"] == "within"
    assert pair["mcnemar_p"] == pytest.approx(1.0)  # 1 against 2 discordant trials
    assert "success_rate" not in dt_rh  # these tables have no success column
    assert "| crowd | dt-rh | 0..1: 1/2 (1), 10..11: 2/2 (0) | 0.750" in capsys.readouterr().out


def test_a_seed_in_two_directories_is_an_error(tmp_path: Path) -> None:
    first = _bench(tmp_path / "a", [("dt-rh", 0, True, 0)])
    second = _bench(tmp_path / "b", [("dt-rh", 0, True, 0)])
    with pytest.raises(SystemExit, match="seed 0 is in an earlier directory"):
        seed_ranges.main([str(first), str(second), "--out", str(tmp_path / "x.json")])


def test_a_directory_without_trials_or_columns_is_named(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=r"no trials\.csv"):
        seed_ranges.main([str(tmp_path), "--out", str(tmp_path / "x.json")])
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "trials.csv").write_text("scenario,planner,seed\ncrowd,dt-rh,0\n")
    with pytest.raises(SystemExit, match="missing column"):
        seed_ranges.main([str(bad), "--out", str(tmp_path / "x.json")])


def test_a_seed_twice_in_one_directory_and_gaps_in_a_range_are_named(tmp_path: Path) -> None:
    twice = _bench(tmp_path / "a", [("dt-rh", 0, True, 0), ("dt-rh", 0, False, 0)])
    with pytest.raises(SystemExit, match="seed 0 is twice in this directory"):
        seed_ranges.main([str(twice), "--out", str(tmp_path / "x.json")])
    gappy = _bench(tmp_path / "b", [("dt-rh", s, True, 0) for s in (0, 1, 2, 7, 9, 10)])
    out = tmp_path / "y.json"
    seed_ranges.main([str(gappy), "--out", str(out)])
    (entry,) = json.loads(out.read_text())["planners"]
    assert entry["ranges"][0]["seeds"] == "0..2+7+9..10"


def test_new_columns_are_pooled_and_a_clear_winner_is_above(tmp_path: Path) -> None:
    header = HEADER.rstrip("\n") + ",success,collisions_while_moving,wall_collisions\n"
    rows = []
    for seed in range(40):
        # dt-rh clear on every seed; orca clear on the even seeds below 20 only.
        rows.append(f"corner,dt-rh,{seed},{seed},ok,,true,0,true,0,0\n")
        clear = seed < 20 and seed % 2 == 0
        rows.append(f"corner,orca,{seed},{seed},ok,,{str(clear).lower()},1,false,1,2\n")
    directory = tmp_path / "maps"
    directory.mkdir()
    (directory / "trials.csv").write_text(header + "".join(rows))
    out = tmp_path / "ranges.json"
    assert seed_ranges.main([str(directory), "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    orca = next(p for p in result["planners"] if p["planner"] == "orca")
    assert orca["success_rate"] == 0.0 and orca["collisions_while_moving"] == 40
    assert orca["wall_collisions"] == 80
    (pair,) = result["pairs"]
    assert pair["planners"] == ["dt-rh", "orca"] and pair["only_first_clear"] == 30
    assert pair["first_vs_second"] == "above" and pair["difference_ci95"][0] > 0.5


def test_a_sensor_makes_its_own_table(tmp_path: Path) -> None:
    ideal = _bench(tmp_path / "ideal", [("dt-rh", 0, True, 0)])
    lidar = _bench(tmp_path / "lidar", [("dt-rh", 0, False, 1)])
    (lidar / "summary.json").write_text(json.dumps({"sensor": "lidar"}))
    out = tmp_path / "ranges.json"
    assert seed_ranges.main([str(ideal), str(lidar), "--out", str(out)]) == 0
    tables = {
        (p["scenario"], p["interference_free_rate"])
        for p in json.loads(out.read_text())["planners"]
    }
    assert tables == {("crowd", 1.0), ("crowd (lidar)", 0.0)}
