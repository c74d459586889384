"""The ``interpnav`` command.

Every error that is the user's to fix (a bad file, a bad argument) is one line on standard
error and exit status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from interpnav import __version__
from interpnav.config import LibraryConfig, load_toml, replace
from interpnav.types import InterpnavError, SampleBatch

EXIT_USAGE = 2


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _point(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    return x, y


def _default_jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ dataset


def _cmd_dataset_generate(args: argparse.Namespace) -> int:
    from interpnav.io import create, summarize
    from interpnav.library.generator import build_dataset

    config = LibraryConfig() if args.config is None else load_toml(LibraryConfig, args.config)
    if args.counterfactual:
        config = replace(config, dataset=replace(config.dataset, counterfactual=True))
    out = Path(args.out)
    if out.exists() and not args.force:
        raise InterpnavError(f"{out} exists; pass --force to replace it")
    samples, metadata = build_dataset(
        config, seed=args.seed, jobs=args.jobs, humans_from=args.humans_from or ()
    )
    dataset = create(out, samples, metadata, overwrite=args.force)
    print(summarize(dataset).render())
    print(f"\nwrote {len(dataset)} samples to {out}")
    return 0


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from interpnav.io import load, summarize

    print(summarize(load(args.path)).render())
    return 0


# ------------------------------------------------------------------------------ run and demo


def _make_figures(
    out_dir: Path, samples_before: SampleBatch | None, learned: SampleBatch | None
) -> list[Path]:
    """The one place where ``interpnav run`` draws its figures (into ``out_dir/figures``).

    With samples learned during the run, the bounds figure shows the data before and after.
    When a decision rejected a candidate command (``dt-rh``, ``--correction whatif``),
    ``candidates.png`` shows the first such decision's candidates: chosen, rejected by whom
    and why.
    """
    from interpnav.viz import make_run_figures

    added = learned if learned is not None and len(learned) else None
    before = samples_before if added is not None else None
    return make_run_figures(out_dir, samples_before=before, learned=added)


def _run_scenario(
    scenario_name: str,
    *,
    dataset_path: str | None,
    seed: int | None,
    planner_name: str,
    correction: str | None,
    out: str | None,
    learn: str | None,
    robot: str | None,
    figures: bool,
    scene: str | None = None,
    start_time_s: float | None = None,
    robot_start: tuple[float, float] | None = None,
    robot_goal: tuple[float, float] | None = None,
    sensor: str | None = None,
) -> Path:
    """``interpnav run``: one episode, its run directory and its summary on stdout."""
    from interpnav.config import replace
    from interpnav.io.decisions import first_interfering, first_learned, read_decisions
    from interpnav.io.run_dir import write_run
    from interpnav.library.builtin import library_path
    from interpnav.planners.registry import NO_TRAINING, TrainingSource, planner_entry
    from interpnav.planners.validation import LearningPlanner
    from interpnav.runner import (
        DatasetTraining,
        LearningMode,
        planner_context,
        planner_correction,
        run_episode,
        scenario_dataset,
    )
    from interpnav.scenarios.ethucy import resolve_scenario, scenario_spec
    from interpnav.terminal import render_decision, render_metrics

    entry = planner_entry(planner_name)  # an unknown name fails first, listing the known ones
    entry.check_available()
    scenario = resolve_scenario(
        scenario_spec(scenario_name, scene),
        start_time_s=start_time_s,
        robot_start=robot_start,
        robot_goal=robot_goal,
    )
    if sensor is not None:
        scenario = scenario.with_sensor(sensor)
    # The planner's own monitor settings first, the user's --correction over them, so the
    # scenario written with the run is the one the planner ran with.
    scenario = scenario.with_changes(monitor=entry.configure(scenario.config.monitor))
    config = scenario.config
    if robot is not None:
        scenario = scenario.with_changes(robot=replace(config.robot, model=robot))
    if correction is not None:
        scenario = scenario.with_changes(monitor=replace(config.monitor, correction=correction))
    learning: LearningMode = config.scenario.learning
    if learn in ("off", "memory", "disk"):
        learning = learn  # type: ignore[assignment]  # argparse choices checked the value
    run_seed = config.scenario.seed if seed is None else seed
    if run_seed < 0:
        raise InterpnavError(f"--seed must be non-negative, got {run_seed}")
    print(f"scenario {scenario.name}: {config.scenario.description}")
    training: TrainingSource = NO_TRAINING
    if entry.needs_dataset:
        dataset = scenario_dataset(scenario, dataset_path, on_rebuild=_say)
        print(f"dataset {dataset.path}: {len(dataset)} samples, delta_th {scenario.delta_th_m:g} m")
        training = DatasetTraining(dataset, scenario)
    planner = entry.build(
        planner_context(scenario, training, seed=run_seed, learning=learning != "off"),
        configured=True,
    )
    monitored = isinstance(planner, LearningPlanner)
    correction_made = planner_correction(planner)
    learn_path = None
    if learning == "disk":
        learn_path = Path(dataset_path) if dataset_path else library_path(scenario.delta_th_m)
    print(
        f"planner {planner.name}, seed {run_seed}, robot {scenario.config.robot.model}, "
        f"learning {learning}"
        + (f", correction {correction_made}" if correction_made else "")
        + (f", sensor {scenario.sensor.profile}" if not scenario.sensor.is_ideal else "")
    )
    record = run_episode(scenario, planner, seed=run_seed, learning=learning, learn_path=learn_path)
    decisions = read_decisions(record.decisions)
    first = first_interfering(decisions)
    if first is not None:
        print("\nfirst interfering prediction")
        print(render_decision(first))
    elif monitored:
        print("\nno interfering prediction in this run")
    learned_first = first_learned(decisions)
    if learned_first is not None:
        print("\nfirst decision resting on samples learned at run time")
        print(render_decision(learned_first))
    print("\nmetrics")
    print(render_metrics(record.metrics))
    out_dir = Path(out) if out else Path("runs") / f"{scenario.name}-{run_seed}"
    write_run(record, out_dir)
    if figures:
        learned = planner.learned if isinstance(planner, LearningPlanner) else None
        before = planner.samples if isinstance(planner, LearningPlanner) else None
        _make_figures(out_dir, before, learned)
    return out_dir


def _cmd_run(args: argparse.Namespace) -> int:
    out_dir = _run_scenario(
        args.scenario,
        dataset_path=args.dataset,
        seed=args.seed,
        planner_name=args.planner or _default_planner(),
        correction=args.correction,
        out=args.out,
        learn=args.learn,
        robot=args.robot,
        figures=not args.no_figures,
        scene=args.scene,
        start_time_s=args.start_time,
        robot_start=args.robot_start,
        robot_goal=args.robot_goal,
        sensor=args.sensor,
    )
    print(f"\nwrote {out_dir}/")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    out_dir = _run_scenario(
        "baseline",
        dataset_path=None,
        seed=args.seed,
        planner_name=_default_planner(),
        correction=None,
        out=args.out,
        learn=None,
        robot=None,
        figures=not args.no_figures,
    )
    print(f"\nthe run is in {out_dir}/:")
    print("  metrics.json     the numbers above")
    print("  decisions.jsonl  every decision: predictions, explanations, trees, corrections")
    print("  trajectory.csv   robot and ghost per step;  humans.csv  people and intended paths")
    print("  scenario.toml    the scenario as run;        figures/    paths, distances, trees")
    print(f"again with: interpnav run baseline --seed {args.seed}")
    return 0


# ------------------------------------------------------------------------------ figures


def _cmd_figures(args: argparse.Namespace) -> int:
    from interpnav.viz import make_run_figures, split_learned

    samples_before = learned = None
    if args.dataset is not None:
        from interpnav.io import load

        samples_before, learned = split_learned(load(args.dataset).samples)
    for path in make_run_figures(
        args.run_dir, animate=args.animate, samples_before=samples_before, learned=learned
    ):
        print(path)
    return 0


# ------------------------------------------------------------------------------ replay


def _cmd_replay(args: argparse.Namespace) -> int:
    from interpnav.io.decisions import first_interfering, read_decisions
    from interpnav.io.run_dir import write_run
    from interpnav.planners.registry import planner_entry
    from interpnav.runner.replay import replay_bag
    from interpnav.terminal import render_decision, render_metrics

    planner_name = args.planner or _default_planner()
    planner_entry(planner_name).check_available()  # an unknown name fails before the bag
    replay = replay_bag(
        args.bag,
        planner=planner_name,
        dataset=args.dataset,
        scenario=args.scenario,
        robot_goal=args.robot_goal,
        people_topic=args.people_topic,
        odom_topic=args.odom_topic,
        goal_topic=args.goal_topic,
        msg_dirs=args.msg_dir or (),
        rate_hz=args.rate,
        on_rebuild=_say,
    )
    record, streams = replay.record, replay.streams
    print(
        f"bag {streams.path} ({streams.storage}): {len(streams.robot)} odometry, "
        f"{len(streams.people)} {streams.people_type} messages; "
        f"{record.metrics.steps} ticks at {args.rate:g} Hz, planner {record.metrics.planner}"
    )
    first = first_interfering(read_decisions(record.decisions))
    if first is not None:
        print("\nfirst interfering prediction")
        print(render_decision(first))
    print("\nmetrics (of the recorded robot; the planner's counts are what it would have done;")
    print("max_path_deviation_m and the correction validity are undefined in a replay)")
    print(render_metrics(record.metrics))
    out_dir = Path(args.out) if args.out else Path("runs") / f"replay-{Path(args.bag).name}"
    write_run(record, out_dir)
    if not args.no_figures:
        _make_figures(out_dir, None, None)
    print(f"\nwrote {out_dir}/")
    return 0


# ------------------------------------------------------------------------------ export


def _cmd_export(args: argparse.Namespace) -> int:
    from interpnav.io.ros import export_run_dir

    print(export_run_dir(args.run_dir, args.mcap, start_stamp_s=args.start_stamp))
    return 0


def _cmd_dataset_importance(args: argparse.Namespace) -> int:
    from interpnav.io import load
    from interpnav.viz import attribute_importance, plot_attribute_importance

    importance = attribute_importance(load(args.path).samples, n_trees=args.trees, seed=args.seed)
    print(importance.render())
    print(f"\nwrote {plot_attribute_importance(importance, args.out)}")
    return 0


# ------------------------------------------------------------------------------ bench


def _cmd_bench(args: argparse.Namespace) -> int:
    from interpnav.bench.harness import (
        DEFAULT_PLANNERS,
        BenchSpec,
        markdown_table,
        parse_planners,
        run_benchmark,
        write_benchmark,
    )
    from interpnav.scenarios.ethucy import scenario_spec

    spec = BenchSpec(
        scenario=scenario_spec(args.scenario, args.scene),
        trials=args.trials,
        seed=args.seed,
        planners=DEFAULT_PLANNERS if args.planners is None else parse_planners(args.planners),
        dataset=args.dataset,
        sensor=args.sensor,
    )
    result = run_benchmark(spec, jobs=args.jobs, scheduler=args.scheduler, on_rebuild=_say)
    out = write_benchmark(result, args.out or f"bench-{result.scenario_name}")
    print(markdown_table(result), end="")
    failed = sum(1 for o in result.outcomes if o.status == "failed")
    if failed:
        _say(f"{failed} trial(s) failed; their errors are in {out / 'trials.csv'}")
    print(
        f"\n{len(result.outcomes)} trials in {result.wall_s:.0f} s ({result.runner}); wrote {out}"
    )
    return 0


# ------------------------------------------------------------------------------ planners


def _default_planner() -> str:
    from interpnav.planners.registry import DEFAULT_PLANNER

    return DEFAULT_PLANNER


def _cmd_planners(args: argparse.Namespace) -> int:
    from interpnav.planners.registry import ABLATIONS, DEFAULT_PLANNER, PLANNERS, describe_planners

    print(describe_planners(PLANNERS + ABLATIONS if args.rows else PLANNERS))
    print(
        f"\nrun uses {DEFAULT_PLANNER} unless given --planner NAME; "
        "bench takes --planners NAME,NAME,..."
    )
    return 0


# ------------------------------------------------------------------------------ parser


#: ``--sensor`` of ``run`` and ``bench`` (checked by the scenario, so that a bad name is one
#: line naming the known profiles, exit 2, before anything runs).
_SENSOR_HELP = (
    "the robot's people sensor: ideal, lidar or rgbd (replaces the scenario's [sensor]; "
    "default: the scenario's, usually ideal)"
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``interpnav`` command."""
    parser = argparse.ArgumentParser(
        prog="interpnav",
        description="A robot among people that predicts, explains and corrects interference.",
    )
    parser.add_argument("--version", action="version", version=f"interpnav {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run a scenario: one episode, its files and summary")
    run.add_argument("scenario", help="built-in scenario name or scenario TOML file")
    run.add_argument("--dataset", help="dataset directory (default: the built-in library)")
    run.add_argument("--seed", type=int, help="run seed (default: the scenario's)")
    run.add_argument("--scene", help="eth-ucy: the ETH/UCY recording the robot crosses")
    run.add_argument(
        "--start-time",
        type=float,
        help="eth-ucy: recording time that becomes time 0, s (default: drawn from the seed)",
    )
    run.add_argument(
        "--robot-start",
        type=_point,
        metavar="X,Y",
        help="eth-ucy: the robot's start, m (default: across the main flow, from the seed)",
    )
    run.add_argument(
        "--robot-goal", type=_point, metavar="X,Y", help="eth-ucy: the robot's goal, m"
    )
    run.add_argument(
        "--planner",
        metavar="NAME",
        help="planner name (default: the registry's default; `interpnav planners` lists them "
        "and says which)",
    )
    run.add_argument("--correction", choices=("tree", "whatif"), help="the dt's correction")
    run.add_argument("--out", help="run directory (default runs/SCENARIO-SEED)")
    run.add_argument(
        "--learn",
        nargs="?",
        const="disk",
        choices=("disk", "memory", "off"),
        help="online learning: --learn grows the dataset on disk, --learn=memory only in "
        "memory (default: the scenario's, usually off)",
    )
    run.add_argument("--robot", choices=("unicycle", "omni"), help="robot kinematic model")
    run.add_argument("--sensor", help=_SENSOR_HELP)
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.set_defaults(handler=_cmd_run)

    demo = commands.add_parser("demo", help="run the baseline scenario on the default data")
    demo.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    demo.add_argument("--out", help="run directory (default runs/baseline-SEED)")
    demo.add_argument("--no-figures", action="store_true", help="skip the figures")
    demo.set_defaults(handler=_cmd_demo)

    dataset = commands.add_parser("dataset", help="generate and inspect training datasets")
    dataset_commands = dataset.add_subparsers(dest="dataset_command", required=True)
    generate = dataset_commands.add_parser("generate", help="generate the trajectory library")
    generate.add_argument("--out", required=True, help="dataset directory to write")
    generate.add_argument("--config", help="TOML file with [dataset], [world], [humans] tables")
    generate.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    generate.add_argument(
        "--jobs", type=_positive_int, default=_default_jobs(), help="worker processes"
    )
    generate.add_argument("--force", action="store_true", help="replace an existing dataset")
    generate.add_argument(
        "--humans-from",
        nargs="+",
        metavar="FILE",
        help="ETH/UCY recordings whose people replace the simulated walkers",
    )
    generate.add_argument(
        "--counterfactual",
        action="store_true",
        help="fork every encounter and follow every grid command from each fork (the "
        "counterfactual library; [dataset] counterfactual = true in the TOML)",
    )
    generate.set_defaults(handler=_cmd_dataset_generate)
    info = dataset_commands.add_parser("info", help="summarise a dataset")
    info.add_argument("path", help="dataset directory")
    info.set_defaults(handler=_cmd_dataset_info)
    importance = dataset_commands.add_parser(
        "importance", help="attribute importance over random local trees (paper Fig. 3)"
    )
    importance.add_argument("path", help="dataset directory")
    importance.add_argument(
        "--trees", type=_positive_int, default=100, help="local trees (default 100)"
    )
    importance.add_argument("--seed", type=int, default=0, help="draw seed (default 0)")
    importance.add_argument(
        "--out",
        default="attribute_importance.png",
        help="PNG to write (default ./attribute_importance.png)",
    )
    importance.set_defaults(handler=_cmd_dataset_importance)

    figures = commands.add_parser("figures", help="draw every figure of a run directory")
    figures.add_argument("run_dir", help="run directory (written by interpnav run)")
    figures.add_argument("--animate", action="store_true", help="also write run.gif")
    figures.add_argument(
        "--dataset",
        help="dataset the run learned into: its generated samples are the data before, "
        "its other samples the run-time additions (draws bounds.png)",
    )
    figures.set_defaults(handler=_cmd_figures)

    export = commands.add_parser(
        "export", help="a run directory as a ROS 2 MCAP bag (rviz2, Foxglove, Rerun)"
    )
    export.add_argument("run_dir", help="run directory (written by interpnav run)")
    export.add_argument("--mcap", required=True, help="the bag directory to create")
    export.add_argument(
        "--start-stamp", type=float, default=0.0, help="stamp of the run's time 0, s (default 0)"
    )
    export.set_defaults(handler=_cmd_export)

    replay = commands.add_parser(
        "replay",
        help="run a planner open loop over a ROS 2 bag of odometry and tracked people",
    )
    replay.add_argument("bag", help="rosbag2 directory (sqlite3 or MCAP), or a .mcap/.db3 file")
    replay.add_argument("--planner", help="planner name (default: that of interpnav run)")
    replay.add_argument("--dataset", help="dataset directory (default: the built-in library)")
    replay.add_argument(
        "--scenario", help="built-in scenario or TOML whose settings the planner takes"
    )
    replay.add_argument(
        "--robot-goal", type=_point, metavar="X,Y", help="goal in m (default: --goal-topic)"
    )
    replay.add_argument("--people-topic", default="/people", help="default /people")
    replay.add_argument("--odom-topic", default="/odom", help="default /odom")
    replay.add_argument("--goal-topic", default="/goal_pose", help="default /goal_pose")
    replay.add_argument(
        "--msg-dir",
        action="append",
        help="folder of <package>/msg/<Name>.msg files for types the bag does not embed",
    )
    replay.add_argument(
        "--rate", type=float, default=10.0, help="decisions per second, Hz (default 10)"
    )
    replay.add_argument("--out", help="run directory (default runs/replay-BAG)")
    replay.add_argument("--no-figures", action="store_true", help="skip the figures")
    replay.set_defaults(handler=_cmd_replay)

    bench = commands.add_parser(
        "bench", help="benchmark planners on a scenario: same seeds, one table, figures"
    )
    bench.add_argument("scenario", help="built-in scenario name or scenario TOML file")
    bench.add_argument(
        "--scene", help="eth-ucy: the ETH/UCY recording (trial i takes the i-th seeded window)"
    )
    bench.add_argument("--trials", type=int, required=True, help="trials per planner")
    bench.add_argument("--seed", type=int, default=0, help="trial i uses seed SEED + i (default 0)")
    bench.add_argument(
        "--planners",
        help="comma-separated planner names (default: the issue-6 table's; "
        "`interpnav planners` lists them all)",
    )
    bench.add_argument("--jobs", type=int, default=_default_jobs(), help="worker processes")
    bench.add_argument("--dataset", help="dataset directory (default: the built-in library)")
    bench.add_argument("--out", help="output directory (default: bench-SCENARIO)")
    bench.add_argument("--sensor", help=_SENSOR_HELP)
    bench.add_argument(
        "--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786"
    )
    bench.set_defaults(handler=_cmd_bench)

    planners = commands.add_parser(
        "planners", help="list the planners of run and bench, one line each"
    )
    planners.add_argument(
        "--rows",
        action="store_true",
        help="also the ablation rows (BASE/ROW: a planner with one option changed)",
    )
    planners.set_defaults(handler=_cmd_planners)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``interpnav`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.handler(args)
    except InterpnavError as error:
        print(f"interpnav: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interpnav: interrupted", file=sys.stderr)
        return 130
    return status


if __name__ == "__main__":
    sys.exit(main())
