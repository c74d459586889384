"""The benchmark harness: seeds, replay, parallel and Dask runs, failed trials, outputs, CLI."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from interpnav.bench import harness as bench
from interpnav.bench.harness import (
    KNOWN_PLANNERS,
    BenchError,
    BenchResult,
    BenchSpec,
    TrainingData,
    parse_planners,
    run_benchmark,
    write_benchmark,
)
from interpnav.bench.stats import TIMING_COLUMNS, TrialOutcome
from interpnav.cli import main
from interpnav.planners.base import Planner, PlannerOutput
from interpnav.planners.registry import (
    REACTIVE_MARGIN_M,
    PlannerContext,
    PlannerEntry,
    PlannerError,
    build_planner,
)
from interpnav.planners.straight import StraightPlanner
from interpnav.runner import make_planner as run_make_planner
from interpnav.runner import planner_context, run_episode, scenario_dataset
from interpnav.scenarios import load_scenario
from interpnav.types import InterpnavError, Observation, RobotState, TrackedHuman

FAST_PLANNERS = ("straight", "social-force", "orca")


def deterministic_rows(result: BenchResult) -> list[dict[str, object]]:
    """Every trial's row without the wall-clock columns."""
    return [{k: v for k, v in o.row().items() if k not in TIMING_COLUMNS} for o in result.outcomes]


@pytest.fixture(scope="module")
def every_planner(tiny_scenario: str, tiny_dataset: str) -> BenchResult:
    spec = BenchSpec(tiny_scenario, trials=2, seed=5, planners=KNOWN_PLANNERS, dataset=tiny_dataset)
    return run_benchmark(spec, jobs=1, progress=False)


# ------------------------------------------------------------------ seeds and replay


def test_every_planner_runs_every_trial_with_seed_s_plus_i(every_planner: BenchResult) -> None:
    outcomes = every_planner.outcomes
    assert len(outcomes) == 2 * len(KNOWN_PLANNERS)
    assert all(o.status == "ok" for o in outcomes), [o.error for o in outcomes]
    for planner in KNOWN_PLANNERS:
        mine = [o for o in outcomes if o.planner == planner]
        assert [(o.trial, o.seed) for o in mine] == [(0, 5), (1, 6)]
    assert [s.planner for s in every_planner.summaries] == list(KNOWN_PLANNERS)
    monitored = [o for o in outcomes if o.planner in ("dt", "dt-laplace", "global-tree")]
    assert all(o.decision_ms for o in monitored)
    straight = [o for o in outcomes if o.planner == "straight"]
    assert not any(o.decision_ms for o in straight)
    assert all((o.corrections, o.explorations, o.failsafe_steps) == (0, 0, 0) for o in straight)


def test_a_dt_trial_replays_as_interpnav_run(
    every_planner: BenchResult, tiny_scenario: str, tiny_dataset: str
) -> None:
    scenario = load_scenario(tiny_scenario)
    dataset = scenario_dataset(scenario, tiny_dataset)
    for outcome in (o for o in every_planner.outcomes if o.planner == "dt"):
        record = run_episode(scenario, run_make_planner("dt", scenario, dataset), seed=outcome.seed)
        assert outcome.min_distance_m == record.metrics.min_distance_m
        assert outcome.interference_events == record.metrics.interference_events
        assert outcome.time_to_goal_s == record.metrics.time_to_goal_s
        assert outcome.path_length_m == record.metrics.path_length_m
        assert outcome.corrections == record.metrics.corrections
        assert outcome.failsafe_steps == record.metrics.failsafe_steps


def test_straight_trials_are_the_same_crowds_as_a_direct_run(
    every_planner: BenchResult, tiny_scenario: str
) -> None:
    scenario = load_scenario(tiny_scenario)
    for outcome in (o for o in every_planner.outcomes if o.planner == "straight"):
        record = run_episode(scenario, StraightPlanner(), seed=outcome.seed)
        assert outcome.min_distance_m == record.metrics.min_distance_m
        assert outcome.max_path_deviation_m == record.metrics.max_path_deviation_m


def test_the_variants_differ_in_the_monitor_settings_they_were_made_with(
    tiny_scenario: str, tiny_dataset: str
) -> None:
    scenario = load_scenario(tiny_scenario)
    data = TrainingData(tiny_dataset, tiny_scenario)
    dt, laplace, whatif = (
        build_planner(n, planner_context(scenario, data)) for n in ("dt", "dt-laplace", "dt-whatif")
    )
    assert (dt.name, laplace.name, whatif.name) == ("dt", "dt-laplace", "dt-whatif")
    settings = [(p.monitor_config.criterion, p.monitor_config.correction) for p in (dt, laplace)]  # type: ignore[attr-defined]
    assert settings == [("node-risk", "tree"), ("laplace", "tree")]
    assert whatif.monitor_config.correction == "whatif"  # type: ignore[attr-defined]


def test_the_reactive_baselines_keep_delta_th_plus_the_margin(tiny_scenario: str) -> None:
    scenario = load_scenario(tiny_scenario)
    context = planner_context(scenario, TrainingData("", tiny_scenario))
    clearance = scenario.delta_th_m + REACTIVE_MARGIN_M
    orca = build_planner("orca", context).parameters  # type: ignore[attr-defined]
    assert orca.robot_radius_m + orca.safety_margin_m + orca.human_radius_m == pytest.approx(
        clearance
    )
    social = build_planner("social-force", context)
    ahead = social.desired_velocity(  # type: ignore[attr-defined]
        Observation(
            time=0.0,
            robot=RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([0.6, 0.0])),
            humans=(TrackedHuman(1, position=np.array([clearance, 0.0]), velocity=np.zeros(2)),),
            start=np.zeros(2),
            goal=np.array([6.0, 0.0]),
        )
    )
    np.testing.assert_allclose(ahead, [0.0, 0.0], atol=1e-12)


def test_the_global_tree_is_fitted_once_per_process(
    tiny_scenario: str, tiny_dataset: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A copy of the scenario under a new path: a training source no earlier test has fitted.
    scenario = tmp_path / "fresh.toml"
    scenario.write_text(Path(tiny_scenario).read_text())
    fitted: list[object] = []
    fit = bench.fit_global_tree

    def counted(*args: object, **kwargs: object) -> object:
        fitted.append(fit(*args, **kwargs))  # type: ignore[arg-type]
        return fitted[-1]

    monkeypatch.setattr(bench, "fit_global_tree", counted)
    spec = BenchSpec(str(scenario), trials=3, planners=("global-tree",), dataset=tiny_dataset)
    result = run_benchmark(spec, jobs=1, progress=False)
    assert all(o.status == "ok" for o in result.outcomes)
    assert len(fitted) == 1  # three trials, one fit
    training = bench.TrainingData(tiny_dataset, str(scenario))
    assert training.global_tree() is fitted[0]  # the process's one tree


# ------------------------------------------------------------------ parallel and distributed


def test_joblib_workers_give_the_same_numbers_as_one_process(
    every_planner: BenchResult, tiny_scenario: str, tiny_dataset: str
) -> None:
    planners = ("dt", "social-force")
    spec = BenchSpec(tiny_scenario, trials=2, seed=5, planners=planners, dataset=tiny_dataset)
    parallel = run_benchmark(spec, jobs=2, progress=False)
    assert parallel.runner == "joblib (2 jobs)"
    serial = [r for r in deterministic_rows(every_planner) if r["planner"] in planners]
    assert deterministic_rows(parallel) == sorted(
        serial, key=lambda r: (planners.index(str(r["planner"])), r["trial"])
    )


def test_a_dask_cluster_gives_the_same_numbers_as_a_local_run(
    tiny_scenario: str, tiny_dataset: str
) -> None:
    from dask.distributed import LocalCluster

    spec = BenchSpec(
        tiny_scenario, trials=2, seed=3, planners=("straight", "dt"), dataset=tiny_dataset
    )
    local = run_benchmark(spec, jobs=1, progress=False)
    with LocalCluster(
        n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        distributed = run_benchmark(spec, scheduler=cluster.scheduler_address, progress=False)
    assert distributed.runner.startswith("dask")
    assert deterministic_rows(distributed) == deterministic_rows(local)
    assert all(o.status == "ok" for o in distributed.outcomes)


def test_an_unreachable_scheduler_is_a_short_clear_error(
    monkeypatch: pytest.MonkeyPatch, tiny_scenario: str
) -> None:
    monkeypatch.setattr(bench, "SCHEDULER_TIMEOUT_S", 0.5)
    spec = BenchSpec(tiny_scenario, trials=1, planners=("straight",))
    with pytest.raises(BenchError, match=r"cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        run_benchmark(spec, scheduler="tcp://127.0.0.1:9", progress=False)


# ------------------------------------------------------------------ failed trials


class ExplodingPlanner:
    """Raises on its first step of odd seeds: a test-only planner."""

    name = "boom"

    def reset(self, observation: Observation, rng: np.random.Generator) -> None:
        self.odd = bool(rng.integers(0, 2))
        self.inner = StraightPlanner()
        self.inner.reset(observation, rng)

    def act(self, observation: Observation) -> PlannerOutput:
        if observation.time > 1.0:
            raise RuntimeError(f"boom at t = {observation.time:.1f} s\nsecond line")
        return self.inner.act(observation)


def exploding_factory(context: PlannerContext) -> Planner:
    return ExplodingPlanner()


#: A test-only planner beside the registry's.
BOOM = PlannerEntry("boom", "raises on odd seeds", factory=exploding_factory)


def test_a_trial_that_raises_is_recorded_as_failed_and_the_rest_goes_on(
    tiny_scenario: str, tmp_path: Path
) -> None:
    spec = BenchSpec(tiny_scenario, trials=2, planners=("boom", "straight"))
    result = run_benchmark(
        spec,
        jobs=1,
        progress=False,
        extra=(BOOM,),
    )
    boom = [o for o in result.outcomes if o.planner == "boom"]
    assert [o.status for o in boom] == ["failed", "failed"]
    assert boom[0].error == "RuntimeError: boom at t = 1.1 s second line"
    assert all(o.status == "ok" for o in result.outcomes if o.planner == "straight")
    summary = {s.planner: s for s in result.summaries}
    assert summary["boom"].failed_trials == 2 and summary["boom"].interference_free_rate is None
    assert summary["straight"].failed_trials == 0
    out = write_benchmark(result, tmp_path / "out", figures=False)
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert [(r["planner"], r["status"]) for r in rows[:2]] == [("boom", "failed")] * 2
    assert rows[0]["error"].startswith("RuntimeError: boom") and rows[0]["min_distance_m"] == ""
    assert "| boom | 2 (2 failed) | n/a |" in (out / "table.md").read_text()


def test_without_pyrvo_the_benchmark_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, tiny_scenario: str
) -> None:
    monkeypatch.setitem(sys.modules, "pyrvo", None)
    with pytest.raises(InterpnavError, match=r"pip install interpnav\[orca\]"):
        run_benchmark(BenchSpec(tiny_scenario, trials=1, planners=("orca",)), progress=False)


# ------------------------------------------------------------------ bad input


def test_bad_specs_are_bench_errors() -> None:
    with pytest.raises(BenchError, match="--trials must be a positive integer, got 0"):
        BenchSpec("crowd", trials=0).check()
    with pytest.raises(BenchError, match="--seed"):
        BenchSpec("crowd", trials=1, seed=-1).check()
    with pytest.raises(BenchError, match=r"unknown planner 'nope' \(known planners: dt-rh, dt, "):
        parse_planners("dt,nope")
    with pytest.raises(BenchError, match="listed twice"):
        parse_planners("dt,straight,dt")
    with pytest.raises(BenchError, match="no planner"):
        parse_planners(" , ")
    assert parse_planners(" dt , orca") == ("dt", "orca")
    with pytest.raises(PlannerError, match="known planners"):
        build_planner("nope", planner_context(load_scenario("crowd")))


# ------------------------------------------------------------------ outputs


def test_the_output_files_hold_the_issues_figures(
    every_planner: BenchResult, tmp_path: Path
) -> None:
    out = write_benchmark(every_planner, tmp_path / "bench")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["planners"] == list(KNOWN_PLANNERS) and summary["seeds"] == [5, 6]
    wanted = {
        "trials",
        "interference_free_rate",
        "interference_free_rate_ci95_low",
        "interference_free_rate_ci95_high",
        "mean_min_distance_m",
        "success_rate",
        "mean_time_to_goal_s",
        "mean_max_path_deviation_m",
        "mean_interference_events",
        "decision_ms_p50",
        "decision_ms_p95",
        "decision_ms_max",
    }
    for planner in KNOWN_PLANNERS:
        figures = summary["results"][planner]
        assert wanted <= set(figures) and figures["trials"] == 2
        mine = [o for o in every_planner.outcomes if o.planner == planner]
        free = sum(o.interference_free for o in mine) / 2
        assert figures["interference_free_rate"] == free
        assert (
            figures["interference_free_rate_ci95_low"]
            <= free
            <= figures["interference_free_rate_ci95_high"]
        )
        assert figures["mean_min_distance_m"] == pytest.approx(
            np.mean([o.min_distance_m for o in mine])
        )
    assert summary["results"]["straight"]["decision_ms_p50"] is None
    per_planner = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["planner"] for r in per_planner] == list(KNOWN_PLANNERS)
    trials = list(csv.DictReader((out / "trials.csv").open()))
    assert len(trials) == 2 * len(KNOWN_PLANNERS)
    assert {
        "scenario",
        "planner",
        "trial",
        "seed",
        "status",
        "error",
        "interference_free",
        "min_distance_m",
        "max_path_deviation_m",
        "success",
        "time_to_goal_s",
    } <= set(trials[0])
    for row, outcome in zip(trials, every_planner.outcomes, strict=True):
        assert float(row["min_distance_m"]) == outcome.min_distance_m  # written bit for bit
    contacts = list(csv.DictReader((out / "contacts.csv").open()))
    assert contacts, "the tiny scenario's straight robot should touch somebody"
    for row, outcome in zip(trials, every_planner.outcomes, strict=True):
        mine = [
            c for c in contacts if (c["planner"], int(c["seed"])) == (row["planner"], outcome.seed)
        ]
        assert len(mine) == outcome.collisions == int(row["collisions"])
        moving = sum(c["robot_moving"] == "true" for c in mine)
        assert moving == outcome.collisions_while_moving == int(row["collisions_while_moving"])
        assert {c["mover"] for c in mine} <= {"robot", "person", "both", "neither"}
    table = (out / "table.md").read_text().splitlines()
    assert sum(line.startswith("| ") for line in table) == 1 + len(KNOWN_PLANNERS)
    for name in ("interference_free.png", "min_distance.png", "decision_time.png"):
        with Image.open(out / name) as image:
            assert image.format == "PNG" and image.size[0] > 300


def test_infinite_distances_and_missing_times_stay_valid_json(tmp_path: Path) -> None:
    outcome = TrialOutcome(
        scenario="s",
        planner="straight",
        trial=0,
        seed=0,
        status="ok",
        interference_free=True,
        interference_events=0,
        min_distance_m=math.inf,
        max_path_deviation_m=0.0,
        reached_goal=False,
        success=False,
        time_to_goal_s=None,
        path_length_m=1.0,
    )
    result = BenchResult(
        spec=BenchSpec("s", trials=1, planners=("straight",)),
        scenario_name="s",
        delta_th_m=1.5,
        time_limit_s=20.0,
        dataset="",
        outcomes=(outcome,),
        summaries=(bench.summarize_planner("straight", [outcome]),),
    )
    out = write_benchmark(result, tmp_path, figures=False)
    figures = json.loads((out / "summary.json").read_text())["results"]["straight"]
    assert figures["mean_min_distance_m"] is None and figures["mean_time_to_goal_s"] is None


# ------------------------------------------------------------------ command line


def test_cli_bench_writes_the_table_and_files(
    tiny_scenario: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cli"
    status = main(
        [
            "bench",
            tiny_scenario,
            "--trials",
            "2",
            "--seed",
            "1",
            "--planners",
            ",".join(FAST_PLANNERS),
            "--jobs",
            "1",
            "--out",
            str(out),
        ]
    )
    assert status == 0
    captured = capsys.readouterr()
    printed = captured.out
    assert "trials:" not in captured.err  # no progress bar when stderr is not a terminal
    assert all(f"| {name} | 2 |" in printed for name in FAST_PLANNERS)
    assert {p.name for p in out.iterdir()} >= {
        "summary.json",
        "summary.csv",
        "table.md",
        "trials.csv",
        "interference_free.png",
        "min_distance.png",
        "decision_time.png",
    }
    assert json.loads((out / "summary.json").read_text())["seeds"] == [1, 2]


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--trials", "0"], "--trials must be a positive integer, got 0"),
        (["--trials", "1", "--planners", "dt,teleport"], "unknown planner 'teleport' (known"),
        (["--trials", "1", "--planners", "straight", "--jobs", "0"], "--jobs must be"),
        (
            ["--trials", "1", "--planners", "straight", "--scheduler", "tcp://127.0.0.1:9"],
            "cannot reach the Dask scheduler",
        ),
    ],
)
def test_cli_bad_input_is_one_line_and_status_2(
    arguments: list[str],
    message: str,
    tiny_scenario: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(bench, "SCHEDULER_TIMEOUT_S", 0.5)
    assert main(["bench", tiny_scenario, *arguments]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error


def test_the_progress_bar_counts_trials_when_asked_for(
    tiny_scenario: str, capsys: pytest.CaptureFixture[str]
) -> None:
    run_benchmark(BenchSpec(tiny_scenario, trials=2, planners=("straight",)), progress=True)
    err = capsys.readouterr().err
    assert "trials: 100%" in err and "2/2" in err
