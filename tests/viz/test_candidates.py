"""The candidate grid of a decision draws what ``decisions.jsonl`` says was chosen and rejected.

One real ``dt-rh`` run (``interpnav run baseline`` on a small library, figures on) and one run
directory whose decisions are written by hand, for the statuses the real run rarely shows (a
clearance rejection, a fallback on a rejected command, a regular grid with gaps).
"""

from __future__ import annotations

import io
import json
import shutil
import sys
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from interpnav.cli import main
from interpnav.monitor.monitor import COUNTERFACTUALS_NOT_COMPUTED
from interpnav.viz import VizError, read_run_view
from interpnav.viz.run_figures import CandidatesFigure, plot_candidates, plot_prediction_tree
from interpnav.viz.trees import plot_tree

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
from _closed_loop import small_library_path

Record = dict[str, Any]


@pytest.fixture(scope="module")
def rh_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A dt-rh run of the baseline scenario on a small library, written with its figures."""
    out = tmp_path_factory.mktemp("rh") / "baseline-0"
    argv = ["run", "baseline", "--dataset", str(small_library_path()), "--seed", "0"]
    with redirect_stdout(io.StringIO()):
        assert main([*argv, "--planner", "dt-rh", "--out", str(out)]) == 0
    return out


def _records(run_dir: Path) -> list[Record]:
    return [json.loads(line) for line in (run_dir / "decisions.jsonl").read_text().splitlines()]


def _is_fallback(record: Record, k: int) -> bool:
    """Option ``k`` is the safety fallback: last, not admissible, asked of no tree, taken."""
    options = record["decision"]["whatif"]
    option = options[k]
    return (
        k == len(options) - 1
        and not option["admissible"]
        and not option["predictions"]
        and option["command"] == record["decision"]["command"]
    )


def _rejects(record: Record) -> bool:
    options = record["decision"]["whatif"]
    return any(not o["admissible"] and not _is_fallback(record, k) for k, o in enumerate(options))


def _cell_status(figure: CandidatesFigure, command: list[float]) -> str:
    v, lane = (round(float(x), 6) for x in command)
    return str(figure.status[figure.speeds_mps.index(v), figure.lanes_m.index(lane)])


def _check_against_record(figure: CandidatesFigure, record: Record) -> None:
    """Every judged cell has the status, order and rejecters its options say; the rest are
    'not asked'."""
    decision = record["decision"]
    assert figure.step == record["step"]
    assert figure.action == decision["action"]
    assert figure.taken == tuple(decision["command"])
    assert figure.current == tuple(decision["current_command"])
    expected: dict[tuple[float, float], str] = {}
    first_order: dict[tuple[float, float], int] = {}
    for k, option in enumerate(decision["whatif"]):
        command = (round(option["command"][0], 6), round(option["command"][1], 6))
        interfering = [p["human_id"] for p in option["predictions"] if p["interfering"]]
        cell = figure.cells[command]
        if _is_fallback(record, k):
            expected[command] = "fallback"
            assert cell.clearance_m == option["clearance_m"]
            assert cell.nearest_human_id == option["nearest_human_id"]
        elif option["admissible"]:
            expected[command] = "chosen"
        elif interfering:
            expected[command] = "tree"
            assert set(interfering) <= set(cell.interfering_ids)
            assert f"human {interfering[0]}" in cell.label
        else:
            expected[command] = "clearance"
            assert option["clearance_m"] < option["required_clearance_m"]
            assert cell.label == f"{option['clearance_m']:.2f} m"
        if not _is_fallback(record, k):
            first_order.setdefault(command, k + 1)
    for command, status in expected.items():
        assert figure.cells[command].status == status
        assert _cell_status(figure, list(command)) == status
        assert figure.cells[command].order == first_order.get(command)
    drawn = {
        (v, lane): str(figure.status[i, j])
        for i, v in enumerate(figure.speeds_mps)
        for j, lane in enumerate(figure.lanes_m)
    }
    assert {c: s for c, s in drawn.items() if s != "not asked"} == expected


def _check_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 10_000
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size[0] >= 600 and image.size[1] >= 300


# ------------------------------------------------------------------ a real dt-rh run


def test_run_draws_candidates_of_the_first_rejecting_decision(rh_run: Path) -> None:
    records = _records(rh_run)
    assert any(_rejects(r) for r in records), "the baseline run should reject a candidate"
    _check_png(rh_run / "figures" / "candidates.png")
    figure = plot_candidates(read_run_view(rh_run), rh_run / "again.png")
    first = next(r for r in records if _rejects(r))
    _check_against_record(figure, first)
    # Below the grid: the chosen option's rule for every person, the rejecting people's rules.
    text = "\n".join(figure.texts)
    options = first["decision"]["whatif"]
    if options[-1]["admissible"]:
        for p in options[-1]["predictions"]:
            assert f"human {p['human_id']} not interfering because " in text
            assert p["explanation"]["text"] in text
    blocker = next(p for o in options for p in o["predictions"] if p["interfering"])
    assert f"human {blocker['human_id']} interfering because {blocker['explanation']['text']}" in (
        text
    )


def test_every_decision_of_the_run_matches_its_record(rh_run: Path, tmp_path: Path) -> None:
    run = read_run_view(rh_run)
    records = _records(rh_run)
    drawn = 0
    # The rejecting decisions (chosen and fallback ones) and a fallback-only one.
    for record in [r for r in records if _rejects(r)][:4] + [
        r for r in records if r["decision"]["action"] == "failsafe"
    ][:2]:
        figure = plot_candidates(run, tmp_path / f"c{record['step']}.png", step=record["step"])
        _check_against_record(figure, record)
        drawn += 1
    assert drawn >= 2


def test_prediction_tree_of_a_dt_rh_question_says_counterfactuals_were_not_computed(
    rh_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = read_run_view(rh_run)
    decision, human_id = next(
        (d, h)
        for d in run.decisions
        for h, tree in d.local_trees.items()
        if not tree.is_leaf(0) and d.prediction_of(h) is not None
    )
    prediction = decision.prediction_of(human_id)
    assert prediction is not None and prediction["counterfactuals_computed"] is False
    assert prediction["counterfactuals"] == []
    assert prediction["text"].splitlines()[1] == COUNTERFACTUALS_NOT_COMPUTED
    captions: list[str] = []

    def spy(*args: Any, **kwargs: Any) -> Any:
        captions.append(kwargs["caption"])
        return plot_tree(*args, **kwargs)

    monkeypatch.setattr("interpnav.viz.run_figures.plot_tree", spy)
    plot_prediction_tree(run, tmp_path / "tree.png", step=decision.step, human_id=human_id)
    (caption,) = captions
    assert caption.splitlines()[0].endswith(prediction["explanation"]["text"])
    assert caption.splitlines()[1] == COUNTERFACTUALS_NOT_COMPUTED
    assert "no leaf of that class" not in caption


# ------------------------------------------------------------------ decisions written by hand


def _prediction(human_id: int, interfering: bool, rule: str) -> Record:
    return {
        "human_id": human_id,
        "interfering": interfering,
        "explanation": {"text": rule, "conditions": [], "interfering": interfering},
        "counterfactuals": [],
        "counterfactuals_computed": False,
        "text": f"{'Interfering' if interfering else 'Not interfering'} because: {rule}",
    }


def _option(
    command: tuple[float, float],
    admissible: bool,
    predictions: list[Record],
    clearance_m: float | None = 2.0,
    nearest: int | None = 3,
) -> Record:
    return {
        "command": list(command),
        "admissible": admissible,
        "cost": 0.0,
        "predictions": predictions,
        "clearance_m": clearance_m,
        "required_clearance_m": 1.7,
        "nearest_human_id": nearest,
        "text": f"v_r = {command[0]:g} m/s, lane = {command[1]:g} m",
    }


def _record(step: int, action: str, command: tuple[float, float], options: list[Record]) -> Record:
    return {
        "step": step,
        "time_s": step * 0.1,
        "query": "robot",
        "query_state": {"x": 0.0, "y": 0.0, "heading": 0.0, "speed": 0.6, "lane": 0.0},
        "mode": action,
        "decision": {
            "action": action,
            "command": list(command),
            "current_command": [1.2, 0.0],
            "predictions": [],
            "correction": None,
            "whatif": options,
            "reactive_avoidance": False,
            "reason": f"reason of step {step}",
            "timings_ms": {"total": 1.0},
        },
        "local_trees": {},
        "correction_tree": None,
    }


@pytest.fixture(scope="module")
def hand_run(tmp_path_factory: pytest.TempPathFactory, run_dir: Path) -> Path:
    """The fixture run's trajectory with hand-written what-if decisions."""
    out = tmp_path_factory.mktemp("hand") / "run"
    out.mkdir()
    for name in ("trajectory.csv", "humans.csv", "scenario.toml", "metrics.json"):
        shutil.copy(run_dir / name, out / name)
    long_rule = "{" + ", ".join(f"theta <= {k}.5" for k in range(30)) + "}"
    records = [
        # Nothing rejected: not the default decision.
        _record(
            0, "nominal", (1.2, 0.0), [_option((1.2, 0.0), True, [_prediction(3, False, "{}")])]
        ),
        # A tree rejection, a clearance rejection, then the chosen command.
        _record(
            2,
            "correct",
            (0.4, 1.0),
            [
                _option(
                    (1.2, 0.0),
                    False,
                    [_prediction(7, False, "{dx > 3}"), _prediction(3, True, long_rule)],
                ),
                _option((1.0, -1.0), False, [], clearance_m=0.93, nearest=7),
                _option(
                    (0.4, 1.0),
                    True,
                    [_prediction(3, False, "{dy > 2}"), _prediction(7, False, "{dx > 3}")],
                ),
            ],
        ),
        # Nothing clear: the fallback is a command a tree rejected.
        _record(
            4,
            "failsafe",
            (1.2, 0.0),
            [
                _option((1.2, 0.0), False, [_prediction(7, True, "{v_h > 1}")]),
                _option((1.2, 0.0), False, [], clearance_m=1.25, nearest=7),
            ],
        ),
    ]
    (out / "decisions.jsonl").write_text("\n".join(json.dumps(r) for r in records) + "\n")
    return out


def test_hand_written_statuses_and_the_grid(hand_run: Path, tmp_path: Path) -> None:
    run = read_run_view(hand_run)
    records = _records(hand_run)
    figure = plot_candidates(run, tmp_path / "candidates.png")
    _check_png(figure.path)
    # The first decision that rejected a candidate, not the nominal one.
    _check_against_record(figure, records[1])
    # The grid: every speed and lane any decision judged, the gaps of a regular grid filled in.
    assert figure.speeds_mps == (0.4, 0.6, 0.8, 1.0, 1.2)
    assert figure.lanes_m == (-1.0, 0.0, 1.0)
    assert _cell_status(figure, [0.6, 0.0]) == "not asked"
    assert figure.cells[(1.2, 0.0)].interfering_ids == (3,)
    assert figure.cells[(1.0, -1.0)].status == "clearance"
    assert figure.cells[(1.0, -1.0)].nearest_human_id == 7
    assert [c.order for c in figure.cells.values()] == [1, 2, 3]
    assert int(np.sum(figure.status == "not asked")) == figure.status.size - 3
    # The text: the chosen command's rules, each rejection with its reason; long rules whole.
    assert figure.texts[0] == "action: correct — reason of step 2"
    text = "\n".join(figure.texts)
    assert "human 3 not interfering because {dy > 2}" in text
    assert "human 7 not interfering because {dx > 3}" in text
    assert "#1 (1.2, 0): human 3 interfering because {theta <= 0.5" in text
    assert "theta <= 29.5}" in text
    assert "#2 (1, -1): constant-velocity clearance 0.93 m < 1.70 m (closest: human 7)" in text


def test_a_fallback_on_a_rejected_command(hand_run: Path, tmp_path: Path) -> None:
    run = read_run_view(hand_run)
    figure = plot_candidates(run, tmp_path / "fallback.png", step=4)
    _check_against_record(figure, _records(hand_run)[2])
    cell = figure.cells[(1.2, 0.0)]
    # It keeps its place in the order and who rejected it; its clearance is the fallback's.
    assert (cell.status, cell.order, cell.interfering_ids) == ("fallback", 1, (7,))
    assert cell.clearance_m == 1.25
    assert cell.label == "fallback\n1.25 m\n(human 7)"
    text = "\n".join(figure.texts)
    assert "safety fallback v_r = 1.2 m/s, lane = 0 m: no candidate is clear" in text
    assert "#1 (1.2, 0): human 7 interfering because {v_h > 1}" in text


def test_explicit_grid_and_errors(hand_run: Path, tmp_path: Path) -> None:
    run = read_run_view(hand_run)
    figure = plot_candidates(
        run,
        tmp_path / "grid.png",
        step=2,
        speeds_mps=[0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2],
        lanes_m=[-1.0, -0.5, 0.0, 0.5, 1.0],
    )
    assert figure.status.shape == (7, 5)
    assert _cell_status(figure, [0.0, -0.5]) == "not asked"
    assert _cell_status(figure, [0.4, 1.0]) == "chosen"
    with pytest.raises(VizError, match="outside the grid"):
        plot_candidates(run, tmp_path / "x.png", step=2, speeds_mps=[0.4], lanes_m=[1.0])
    with pytest.raises(VizError, match="no decision at step 1"):
        plot_candidates(run, tmp_path / "x.png", step=1)


def test_a_run_without_rejections_has_no_default(run_dir: Path, tmp_path: Path) -> None:
    # The conftest's run uses the correction tree: no what-if options at all.
    run = read_run_view(run_dir)
    assert not any(d.whatif for d in run.decisions)
    with pytest.raises(VizError, match="no decision rejected a candidate"):
        plot_candidates(run, tmp_path / "x.png")
    with pytest.raises(VizError, match="judged no candidates"):
        plot_candidates(run, tmp_path / "x.png", step=run.decisions[0].step)
