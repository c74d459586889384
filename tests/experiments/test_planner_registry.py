"""The planner registry (issue 19): one table behind run, bench and ``interpnav planners``."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

from interpnav import bench
from interpnav.bench import BenchSpec, TrainingData, TrialTask, run_trial
from interpnav.cli import main
from interpnav.config import MonitorConfig, replace
from interpnav.io import load
from interpnav.planners.base import PlannerOutput
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.planners.registry import (
    ABLATIONS,
    DEFAULT_PLANNER,
    PLANNERS,
    MonitoredFactory,
    PlannerContext,
    PlannerEntry,
    PlannerError,
    RolloutFactory,
    bench_default_planners,
    build_planner,
    describe_planners,
    planner_entry,
    planner_names,
)
from interpnav.planners.straight import StraightPlanner
from interpnav.planners.variants import VARIANTS
from interpnav.runner import make_planner as run_make_planner
from interpnav.runner import planner_context, run_episode
from interpnav.scenarios import load_scenario
from interpnav.types import InterpnavError, Observation

# ------------------------------------------------------------------ the table


def test_the_registry_is_the_one_list_of_planners() -> None:
    names = planner_names()
    assert len(set(names)) == len(names) == len(PLANNERS)
    # The ablation's rows are entries of the same registry, named apart from the planners.
    assert bench.KNOWN_PLANNERS == names
    assert bench.ACCEPTED_PLANNERS == names + tuple(e.name for e in ABLATIONS)
    assert set(VARIANTS) == set(names) & set(VARIANTS) | {e.name for e in ABLATIONS}
    assert bench.DEFAULT_PLANNERS == bench_default_planners()
    assert set(bench.DEFAULT_PLANNERS) < set(names) and DEFAULT_PLANNER in names
    for name in ("dt", "dt-laplace", "dt-whatif", "straight", "social-force", "orca"):
        assert name in names
    for name in ("global-tree", "oracle", "dt-rh", "cv-mpc", "oracle-visible"):
        assert name in names
    for entry in PLANNERS:
        assert entry.description and "\n" not in entry.description
    assert {e.name for e in PLANNERS if e.needs_dataset} == {
        "dt-rh",
        "dt",
        "dt-laplace",
        "dt-whatif",
        "global-tree",
    }
    assert [e.name for e in PLANNERS if e.needs_intended_paths] == ["oracle-visible", "oracle"]


def test_an_unknown_name_lists_every_known_one() -> None:
    with pytest.raises(PlannerError) as raised:
        planner_entry("teleport")
    message = str(raised.value)
    assert message.startswith("unknown planner 'teleport' (known planners: ")
    assert all(name in message for name in planner_names())
    assert message.endswith("`interpnav planners --rows` lists the ablation rows too)")


def test_planners_rows_lists_the_ablation_rows_beside_the_planners(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from interpnav.cli import main

    assert main(["planners"]) == 0
    plain = capsys.readouterr().out
    assert main(["planners", "--rows"]) == 0
    rows = capsys.readouterr().out
    assert "dt-rh/no-rest-at-contact" not in plain and "dt-rh/no-rest-at-contact" in rows
    assert all(f"\n{name} " in "\n" + rows for name in planner_names(ablations=True))


def test_a_new_planner_is_one_entry() -> None:
    entry = PlannerEntry(
        name="straight-slow",
        description="straight at 0.3 m/s",
        factory=lambda c: StraightPlanner(replace(c.planner, nominal_speed_mps=0.3)),
    )
    planner = entry.build(planner_context(load_scenario("lab-1")))
    assert planner.name == "straight-slow"  # named as its entry
    assert planner.config.nominal_speed_mps == 0.3  # type: ignore[attr-defined]
    assert describe_planners((entry,)) == "straight-slow  straight at 0.3 m/s"


def test_the_dt_variants_are_made_with_their_monitor_settings(tiny_scenario: str) -> None:
    # A scenario whose own [monitor] asks for the what-if laplace correction: the variants'
    # settings win, as they did in the benchmark.
    scenario = load_scenario(tiny_scenario)
    scenario = scenario.with_changes(
        monitor=MonitorConfig(correction="whatif", criterion="laplace")
    )
    settings = {
        name: asdict(planner_entry(name).configure(scenario.config.monitor))
        for name in ("dt", "dt-laplace", "dt-whatif")
    }
    assert (settings["dt"]["criterion"], settings["dt"]["correction"]) == ("node-risk", "tree")
    assert (settings["dt-laplace"]["criterion"], settings["dt-laplace"]["correction"]) == (
        "laplace",
        "tree",
    )
    assert settings["dt-whatif"]["correction"] == "whatif"
    assert planner_entry("straight").configure(scenario.config.monitor) is scenario.config.monitor


def test_run_and_bench_build_the_same_planner(tiny_scenario: str, tiny_dataset: str) -> None:
    scenario = load_scenario(tiny_scenario)
    dataset = load(tiny_dataset)
    data = TrainingData(tiny_dataset, tiny_scenario)
    for name in planner_names():
        from_run = run_make_planner(name, scenario, dataset, seed=4)
        from_bench = build_planner(name, planner_context(scenario, data, seed=4))
        assert type(from_run) is type(from_bench) and from_run.name == from_bench.name == name
        if isinstance(from_run, MonitoredPlanner):
            assert isinstance(from_bench, MonitoredPlanner)
            assert from_run.monitor_config == from_bench.monitor_config
            if from_run.decision_source is None:
                assert len(from_run.samples) == len(from_bench.samples) > 0
            else:  # global-tree: one tree on the same samples
                run_tree = from_run.decision_source.tree_  # type: ignore[attr-defined]
                bench_tree = from_bench.decision_source.tree_  # type: ignore[union-attr]
                assert run_tree.tree_.node_count == bench_tree.tree_.node_count > 1


def test_a_planner_that_needs_data_says_so_without_them() -> None:
    with pytest.raises(PlannerError, match="needs a training dataset"):
        build_planner("dt", PlannerContext())
    with pytest.raises(PlannerError, match="needs a training dataset"):
        run_make_planner("global-tree", load_scenario("lab-1"))


@pytest.mark.parametrize("name", ["oracle", "oracle-visible"])
def test_an_oracle_without_a_shadow_world_says_so_in_one_line(name: str) -> None:
    # The streaming API has no scenario: an oracle cannot be made there.
    with pytest.raises(PlannerError, match="needs a scenario's shadow world") as raised:
        build_planner(name, PlannerContext())
    assert "\n" not in str(raised.value)


def test_an_ablation_row_is_built_by_its_bases_constructor() -> None:
    # A row's options become its base's parameters (dataclasses.replace), checked there.
    context = planner_context(load_scenario("lab-1"))
    planner = build_planner("cv-mpc/3s", context)
    assert planner.name == "cv-mpc/3s" and planner.horizon_s == 3.0  # type: ignore[attr-defined]
    factory = planner_entry("cv-mpc/3s").factory
    assert isinstance(factory, RolloutFactory)
    with pytest.raises(InterpnavError, match="horizon_s must be > 0"):
        factory.with_options({"horizon_s": -1.0})
    with pytest.raises(PlannerError, match="cv-mpc has no option no_such_option"):
        factory.with_options({"no_such_option": 1})
    with pytest.raises(PlannerError, match="dt has no option horizon_s"):
        MonitoredFactory().with_options({"horizon_s": 3.0})
    # Every row of the table is an entry that builds (dataset-free rows here).
    for entry in ABLATIONS:
        if not (entry.needs_dataset or entry.needs_intended_paths):
            assert entry.build(context).name == entry.name


# ------------------------------------------------------------------ interpnav run = bench


@pytest.mark.parametrize("name", planner_names())
def test_interpnav_run_replays_the_bench_trial_of_every_planner(
    name: str, tiny_scenario: str, tiny_dataset: str, tmp_path: Path
) -> None:
    seed = 6
    task = TrialTask(tiny_scenario, name, trial=1, seed=seed, dataset=tiny_dataset)
    outcome = run_trial(task)
    assert outcome.status == "ok", outcome.error
    out = tmp_path / name
    argv = ["run", tiny_scenario, "--planner", name, "--seed", str(seed), "--out", str(out)]
    assert main([*argv, "--dataset", tiny_dataset, "--no-figures"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["planner"] == name
    assert metrics["min_distance_m"] == outcome.min_distance_m
    assert metrics["interference_events"] == outcome.interference_events
    assert metrics["path_length_m"] == outcome.path_length_m
    assert metrics["corrections"] == outcome.corrections
    monitor = planner_entry(name).monitor
    assert metrics["correction"] == (monitor.get("correction", "") if monitor else "")


def test_run_correction_applies_over_the_variants_setting(
    tiny_scenario: str, tiny_dataset: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "w"
    argv = ["run", tiny_scenario, "--planner", "dt-laplace", "--correction", "whatif"]
    assert main([*argv, "--dataset", tiny_dataset, "--out", str(out), "--no-figures"]) == 0
    assert json.loads((out / "metrics.json").read_text())["correction"] == "whatif"
    assert 'criterion = "laplace"' in (out / "scenario.toml").read_text()
    assert "correction whatif" in capsys.readouterr().out


def test_run_orca_on_the_crowd_is_the_bench_trial(tmp_path: Path) -> None:
    outcome = run_trial(TrialTask("crowd", "orca", trial=0, seed=0, dataset=""))
    out = tmp_path / "orca"
    assert main(["run", "crowd", "--planner", "orca", "--out", str(out), "--no-figures"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["min_distance_m"] == outcome.min_distance_m
    assert metrics["interference_free"] is outcome.interference_free


def test_run_an_unknown_planner_is_one_line_and_status_2(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "crowd", "--planner", "teleport"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("interpnav: error: unknown planner 'teleport' (known planners: dt-rh, ")
    assert all(name in err for name in planner_names())


def test_interpnav_planners_lists_each_planner_on_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["planners"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for entry in PLANNERS:
        (line,) = [line for line in lines if line.split(" ", 1)[0] == entry.name]
        assert entry.description in line
        if entry.needs_dataset:
            assert line.endswith("; needs a dataset")
    assert "benchmark only" in next(line for line in lines if line.startswith("oracle "))


def test_a_benchmark_spec_of_registry_names_needs_no_cli(tiny_scenario: str) -> None:
    # The registry's names are the benchmark's: a spec of them checks without the CLI and
    # plans one trial of each, in the registry's order; a name outside it is refused there.
    spec = BenchSpec(tiny_scenario, trials=1, seed=4, planners=planner_names())
    spec.check()
    tasks = spec.tasks("unused-dataset")
    assert [(t.planner, t.seed) for t in tasks] == [(name, 4) for name in planner_names()]
    with pytest.raises(bench.BenchError, match=r"unknown planner 'teleport' \(known planners: "):
        BenchSpec(tiny_scenario, trials=1, planners=(*planner_names(), "teleport")).check()


class _Recorder:
    """A planner that records the observations it was reset with (a factory's seed check)."""

    name = "recorder"

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.inner = StraightPlanner()

    def reset(self, observation: Observation, rng: object) -> None:
        self.inner.reset(observation, rng)  # type: ignore[arg-type]

    def act(self, observation: Observation) -> PlannerOutput:
        return self.inner.act(observation)


def test_a_factory_is_given_the_episodes_seed() -> None:
    entry = PlannerEntry("recorder", "records its seed", factory=lambda c: _Recorder(c.seed))
    planner = entry.build(planner_context(load_scenario("lab-1"), seed=11))
    assert planner.seed == 11  # type: ignore[attr-defined]
    record = run_episode(load_scenario("lab-1"), planner, seed=11, record_decisions=False)
    assert record.metrics.planner == "recorder"
