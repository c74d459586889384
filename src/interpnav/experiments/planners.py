"""Every planner interpnav knows, in one table: its name, what it is, what it needs, its factory.

``interpnav run --planner NAME``, ``interpnav bench --planners ...``, ``interpnav planners`` and
the Gymnasium environment (:mod:`interpnav.envs`) all make their planners here, so a name means
the same planner everywhere and trial ``i`` of a benchmark replays as
``interpnav run SCENARIO --seed S+i --planner NAME``. :data:`PLANNERS` is a plain tuple: adding
a planner is adding one :class:`PlannerEntry` to it (nothing registers itself on import).

A factory takes a :class:`PlannerContext` -- the scenario (already carrying the entry's monitor
settings, see :meth:`PlannerEntry.configure`), the training data, the episode's seed and the
learning switch -- and returns a fresh planner, not yet reset. The training data are read
through a :class:`TrainingSource`, so that the benchmark can load and fit them once per worker
process (:class:`interpnav.experiments.bench.TrainingData`) while a single run reads the dataset
it was given (:class:`DatasetTraining`). Heavy modules are imported by the factories, so listing
the planners stays fast.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from dataclasses import replace as replace_dataclass
from typing import TYPE_CHECKING, Final, Protocol

from interpnav.config import replace
from interpnav.scenarios import Scenario, ScenarioError
from interpnav.types import InterpnavError, SampleBatch

if TYPE_CHECKING:
    from interpnav.io import Dataset
    from interpnav.monitor.global_tree import GlobalTreeMonitor
    from interpnav.planners.base import Planner

__all__ = [
    "DEFAULT_PLANNER",
    "NO_TRAINING",
    "PLANNERS",
    "REACTIVE_MARGIN_M",
    "DatasetTraining",
    "PlannerContext",
    "PlannerEntry",
    "PlannerError",
    "PlannerFactory",
    "TrainingSource",
    "bench_default_planners",
    "build_planner",
    "describe_planners",
    "fit_global_tree",
    "planner_entry",
    "planner_names",
]

#: The reactive baselines keep people this far beyond ``delta_th``, m (the oracle's margin):
#: ORCA's discs touch at ``delta_th + margin``, the social force halts a person ahead there.
REACTIVE_MARGIN_M: Final[float] = 0.2


class PlannerError(InterpnavError):
    """An unknown planner name, or a planner not given what it needs (a training dataset)."""


# ------------------------------------------------------------------------------ training data


class TrainingSource(Protocol):
    """Where a planner that learns from data reads them."""

    def samples(self) -> SampleBatch:
        """The training samples, the scenario's ``[training]`` exclusions applied."""
        ...

    def global_tree(self) -> GlobalTreeMonitor:
        """One tree fitted on :meth:`samples` (the ``global-tree`` ablation)."""
        ...


def fit_global_tree(samples: SampleBatch, scenario: Scenario) -> GlobalTreeMonitor:
    """The global tree of the ``global-tree`` planner, fitted on ``samples``.

    Parameters
    ----------
    samples : SampleBatch
        The training samples, shape (n, 8) attributes.
    scenario : Scenario
        Supplies the monitor settings, the sensing range (m) and the training grid.

    Returns
    -------
    GlobalTreeMonitor
        Fitted with ``random_state=0``: it neither learns nor draws, so it may be shared by
        every episode of a process.
    """
    from interpnav.monitor.global_tree import GlobalTreeMonitor

    config = scenario.config
    return GlobalTreeMonitor.from_config(
        config.monitor, sensing_range_m=config.world.sensing_range_m, random_state=0
    ).fit(samples, scenario.grid)


class _NoTraining:
    """The training source of a run without a dataset: asking it for data is an error."""

    def samples(self) -> SampleBatch:
        raise PlannerError("this planner needs a training dataset")

    def global_tree(self) -> GlobalTreeMonitor:
        raise PlannerError("this planner needs a training dataset")


#: For planners that read no data (``straight``, ``orca``, ...).
NO_TRAINING: Final[TrainingSource] = _NoTraining()


class DatasetTraining:
    """The training data of one loaded dataset, for one scenario (selected and fitted once).

    Parameters
    ----------
    dataset : Dataset
        The dataset, already checked against the scenario's ``delta_th`` and grid.
    scenario : Scenario
        Its ``[training]`` table selects the samples; its settings fit the global tree.
    """

    def __init__(self, dataset: Dataset, scenario: Scenario) -> None:
        self.dataset = dataset
        self.scenario = scenario
        self._samples: SampleBatch | None = None
        self._global_tree: GlobalTreeMonitor | None = None

    def samples(self) -> SampleBatch:
        """The dataset's samples the scenario's ``[training]`` table keeps (computed once).

        Raises
        ------
        ScenarioError
            When the exclusions remove every sample.
        """
        if self._samples is None:
            samples = self.scenario.config.training.select(self.dataset.samples)
            if len(samples) == 0:
                raise ScenarioError(
                    f"{self.scenario.source}: [training] exclude removes every sample"
                )
            self._samples = samples
        return self._samples

    def global_tree(self) -> GlobalTreeMonitor:
        """The global tree on :meth:`samples` (fitted once)."""
        if self._global_tree is None:
            self._global_tree = fit_global_tree(self.samples(), self.scenario)
        return self._global_tree


# ------------------------------------------------------------------------------ entries


@dataclass(frozen=True)
class PlannerContext:
    """Everything a factory may read to make the planner of one episode.

    Parameters
    ----------
    scenario : Scenario
        The scenario, with the entry's monitor settings applied
        (:meth:`PlannerEntry.configure`): robot, planner, monitor and world settings.
    training : TrainingSource
        The training data (read only by the planners that need a dataset).
    seed : int
        The episode's seed (the oracle reads that seed's crowd), >= 0.
    learning : bool or None
        Online validation on for the planners that learn; ``None``: on unless the
        scenario's learning mode is ``off``.
    """

    scenario: Scenario
    training: TrainingSource = NO_TRAINING
    seed: int = 0
    learning: bool | None = None

    @property
    def learning_on(self) -> bool:
        """Whether a planner that can learn should learn in this episode."""
        if self.learning is None:
            return self.scenario.config.scenario.learning != "off"
        return self.learning


#: ``factory(context) -> Planner``: a fresh planner, not yet reset.
PlannerFactory = Callable[[PlannerContext], "Planner"]


@dataclass(frozen=True)
class PlannerEntry:
    """One planner of the registry.

    Parameters
    ----------
    name : str
        Its name on the command line, in tables and in records.
    description : str
        What it is, in one line.
    factory : PlannerFactory
        Makes it for one episode.
    needs_dataset : bool
        It learns from a training dataset (``run`` and ``bench`` load one for it).
    needs_intended_paths : bool
        It reads everyone's intended path (the robot-free shadow world of the seed's crowd):
        an oracle for benchmarks, no robot's planner.
    monitor : mapping of str to str
        :class:`~interpnav.config.MonitorConfig` settings it runs with, applied over the
        scenario's (``criterion``, ``correction``).
    requirement : callable or None
        Checks an optional dependency up front (raises a one-line error saying how to
        install it); ``None``: nothing beyond interpnav's own dependencies.
    requirement_name : str
        The optional dependency, for the listing ("" for none).
    bench_default : bool
        Part of ``interpnav bench``'s default planner set (the issue-6 table).
    """

    name: str
    description: str
    factory: PlannerFactory
    needs_dataset: bool = False
    needs_intended_paths: bool = False
    monitor: Mapping[str, str] = field(default_factory=dict, hash=False)
    requirement: Callable[[], object] | None = None
    requirement_name: str = ""
    bench_default: bool = False

    def configure(self, scenario: Scenario) -> Scenario:
        """``scenario`` with this planner's monitor settings (itself when it has none)."""
        if not self.monitor:
            return scenario
        return scenario.with_changes(monitor=replace(scenario.config.monitor, **self.monitor))

    def check_available(self) -> None:
        """Raise a one-line error when the planner's optional dependency is missing."""
        if self.requirement is not None:
            self.requirement()

    def build(self, context: PlannerContext, *, configured: bool = False) -> Planner:
        """The planner for one episode, named :attr:`name`, not yet reset.

        Parameters
        ----------
        context : PlannerContext
            Scenario, training data, seed and learning switch.
        configured : bool
            ``context.scenario`` already carries this entry's monitor settings (and maybe the
            user's changes on top, as ``interpnav run --correction`` makes): do not apply them
            again.
        """
        if not configured:
            context = replace_dataclass(context, scenario=self.configure(context.scenario))
        planner = self.factory(context)
        if planner.name != self.name:  # the monitored variants share one class
            planner.name = self.name
        return planner

    @property
    def needs(self) -> str:
        """What the planner needs beyond a scenario, in words ("" for nothing)."""
        needs = []
        if self.needs_dataset:
            needs.append("a dataset")
        if self.needs_intended_paths:
            needs.append("the intended paths, benchmark only")
        if self.requirement_name:
            needs.append(self.requirement_name)
        return ", ".join(needs)


# ------------------------------------------------------------------------------ factories


def _straight(context: PlannerContext) -> Planner:
    from interpnav.planners.straight import StraightPlanner

    config = context.scenario.config
    return StraightPlanner(config.planner, robot_model=config.robot.model)


def _clearance_m(scenario: Scenario) -> float:
    # The reactive baselines are told the interference threshold, as the dt planner's data
    # are: they aim to keep people beyond it.
    return scenario.delta_th_m + REACTIVE_MARGIN_M


def _social_force(context: PlannerContext) -> Planner:
    from interpnav.planners.social_force import SocialForceParameters, SocialForcePlanner

    config = context.scenario.config
    parameters = SocialForceParameters.stopping_at(
        _clearance_m(context.scenario),
        nominal_speed_mps=config.planner.nominal_speed_mps,
        robot_radius_m=config.robot.radius_m,
        human_radius_m=config.humans.radius_m,
        influence_range_m=config.world.sensing_range_m,
    )
    return SocialForcePlanner(parameters, config.robot)


def _orca(context: PlannerContext) -> Planner:
    from interpnav.planners.orca import OrcaParameters, OrcaPlanner

    config = context.scenario.config
    clearance_m = _clearance_m(context.scenario)
    orca = OrcaParameters(
        nominal_speed_mps=config.planner.nominal_speed_mps,
        time_step_s=config.world.dt_s,
        neighbor_distance_m=config.world.sensing_range_m,
        robot_radius_m=config.robot.radius_m,
        human_radius_m=config.humans.radius_m,
        safety_margin_m=max(0.0, clearance_m - config.robot.radius_m - config.humans.radius_m),
    )
    return OrcaPlanner(orca, config.robot)


def _pyrvo() -> object:
    from interpnav.planners.orca import import_pyrvo

    return import_pyrvo()


def _oracle(context: PlannerContext) -> Planner:
    from interpnav.experiments.oracle import OraclePlanner, intended_paths

    scenario = context.scenario
    config = scenario.config
    intended = intended_paths(
        scenario.people(context.seed),
        world_config=scenario.world_config,
        human_config=config.humans,
    )
    return OraclePlanner(
        intended,
        grid=scenario.grid,
        delta_th_m=scenario.delta_th_m,
        robot=config.robot,
        nominal_speed_mps=config.planner.nominal_speed_mps,
    )


def _global_tree(context: PlannerContext) -> Planner:
    from interpnav.planners.global_tree import GlobalTreePlanner

    config = context.scenario.config
    return GlobalTreePlanner(
        context.training.global_tree(),
        planner_config=config.planner,
        delta_th_m=context.scenario.delta_th_m,
        sensing_range_m=config.world.sensing_range_m,
        robot_model=config.robot.model,
    )


def _monitored(context: PlannerContext) -> Planner:
    """The paper's monitored planner; it fits its monitor at every reset from its generator."""
    from interpnav.planners.monitored import MonitoredPlanner

    scenario = context.scenario
    config = scenario.config
    return MonitoredPlanner(
        context.training.samples(),
        scenario.grid,
        planner_config=config.planner,
        monitor_config=config.monitor,
        delta_th_m=scenario.delta_th_m,
        sensing_range_m=config.world.sensing_range_m,
        robot_model=config.robot.model,
        learning=context.learning_on,
    )


def rollout_planner(
    base: str,
    context: PlannerContext,
    *,
    grid: str = "fine",
    options: Mapping[str, object] | None = None,
    decision_every_steps: int | None = None,
) -> Planner:
    """A receding-horizon planner (``cv-mpc``, ``oracle-visible`` or ``dt-rh``) for one episode.

    Parameters
    ----------
    base : {"cv-mpc", "oracle-visible", "dt-rh"}
        Which one.
    context : PlannerContext
        Scenario, training data (``dt-rh``), seed (``oracle-visible``) and learning switch.
    grid : {"fine", "narrow", "one-retreat", "forward", "ladder", "capped", "training"}
        Candidates: ``fine``, speeds 0, 0.2, ..., the robot's top speed (m/s) and two
        retreats, at the nominal and at the top speed, on lanes -5..5 m every 0.5 m (189);
        ``narrow``, lanes -3..3 m (117); ``one-retreat``, lanes -3..3 m and the retreat at the
        nominal speed only (104); ``forward``, lanes -3..3 m, no retreat (91); ``ladder``,
        lanes -3..3 m and a retreat at every forward speed but the stop;
        ``capped``, speeds up to the nominal one, no retreat; ``training``, the training grid
        plus a stop.
    options : mapping, optional
        Further keyword arguments of the planner (the ablation's changes).
    decision_every_steps : int or None
        Re-planning period in control steps; None: the scenario's.
    """
    from interpnav.planners.receding import CvMpcPlanner, TreeRecedingPlanner
    from interpnav.planners.rollout import CandidateSet

    scenario = context.scenario
    config = scenario.config
    planner_config = config.planner
    if decision_every_steps is not None:
        planner_config = replace(planner_config, decision_every_steps=decision_every_steps)
    top = config.robot.max_speed_mps
    retreat = planner_config.nominal_speed_mps
    every_speed = tuple(round(0.2 * k, 10) for k in range(1, round(top / 0.2) + 1))
    candidate_sets: dict[str, Callable[[], CandidateSet]] = {
        "fine": lambda: CandidateSet.fine(
            max_speed_mps=top, max_lane_m=5.0, retreat_mps=(retreat, top)
        ),
        "narrow": lambda: CandidateSet.fine(max_speed_mps=top, retreat_mps=(retreat, top)),
        "one-retreat": lambda: CandidateSet.fine(max_speed_mps=top, retreat_mps=retreat),
        "forward": lambda: CandidateSet.fine(max_speed_mps=top),
        "ladder": lambda: CandidateSet.fine(max_speed_mps=top, retreat_mps=every_speed),
        "capped": lambda: CandidateSet.fine(max_speed_mps=planner_config.nominal_speed_mps),
        "training": lambda: CandidateSet.of_grid(scenario.grid),
    }
    if grid not in candidate_sets:
        raise PlannerError(f"unknown candidate grid {grid!r} (known: {', '.join(candidate_sets)})")
    candidates = candidate_sets[grid]()
    common: dict[str, object] = {
        "candidates": candidates,
        "planner_config": planner_config,
        "robot": config.robot,
        "delta_th_m": scenario.delta_th_m,
        "margin_m": REACTIVE_MARGIN_M,
        "dt_s": config.world.dt_s,
        **(options or {}),
    }
    if base == "cv-mpc":
        return CvMpcPlanner(**common)  # type: ignore[arg-type]
    if base == "oracle-visible":
        from interpnav.experiments.oracle import VisibleOraclePlanner, intended_paths

        intended = intended_paths(
            scenario.people(context.seed),
            world_config=scenario.world_config,
            human_config=config.humans,
        )
        return VisibleOraclePlanner(intended, **common)
    if base == "dt-rh":
        return TreeRecedingPlanner(
            context.training.samples(),
            scenario.grid,
            monitor_config=config.monitor,
            sensing_range_m=config.world.sensing_range_m,
            learning=context.learning_on,
            **common,  # type: ignore[arg-type]
        )
    raise PlannerError(f"no receding-horizon planner {base!r}")


def _cv_mpc(context: PlannerContext) -> Planner:
    return rollout_planner("cv-mpc", context)


def _oracle_visible(context: PlannerContext) -> Planner:
    return rollout_planner("oracle-visible", context)


def _dt_rh(context: PlannerContext) -> Planner:
    return rollout_planner("dt-rh", context)


#: Every planner, in the order of ``interpnav planners`` and of the benchmark's tables.
PLANNERS: Final[tuple[PlannerEntry, ...]] = (
    PlannerEntry(
        name="dt-rh",
        description="local trees judge every (v, lane) candidate of a 10 Hz receding-horizon "
        "choice, with a constant-velocity clearance check (the default)",
        factory=_dt_rh,
        needs_dataset=True,
        bench_default=True,
    ),
    PlannerEntry(
        name="dt",
        description="the paper-faithful planner: local trees, correction tree ranked by node "
        "error x node risk, ghost + pure pursuit",
        factory=_monitored,
        needs_dataset=True,
        monitor={"criterion": "node-risk", "correction": "tree"},
        bench_default=True,
    ),
    PlannerEntry(
        name="dt-laplace",
        description="the same, leaves ranked by the Laplace error (n_int + 1)/(n + 2)",
        factory=_monitored,
        needs_dataset=True,
        monitor={"criterion": "laplace", "correction": "tree"},
        bench_default=True,
    ),
    PlannerEntry(
        name="dt-whatif",
        description="the what-if correction: every grid command judged with each person's "
        "attributes recomputed for it",
        factory=_monitored,
        needs_dataset=True,
        monitor={"correction": "whatif"},
    ),
    PlannerEntry(
        name="straight",
        description="non-reactive go-to-goal at the nominal speed (the lower bound)",
        factory=_straight,
        bench_default=True,
    ),
    PlannerEntry(
        name="social-force",
        description="the robot as a social-force agent, repelled by people (reactive baseline)",
        factory=_social_force,
        bench_default=True,
    ),
    PlannerEntry(
        name="orca",
        description="ORCA through pyrvo (RVO2), told to keep people 0.2 m beyond delta_th",
        factory=_orca,
        requirement=_pyrvo,
        requirement_name="pyrvo, interpnav[orca]",
        bench_default=True,
    ),
    PlannerEntry(
        name="global-tree",
        description="one tree on the whole dataset instead of local trees (the paper's ablation)",
        factory=_global_tree,
        needs_dataset=True,
        bench_default=True,
    ),
    PlannerEntry(
        name="cv-mpc",
        description="people in range at constant velocity, dt-rh's candidates and ranking, "
        "10 Hz (the baseline a roboticist tries first)",
        factory=_cv_mpc,
        bench_default=True,
    ),
    PlannerEntry(
        name="oracle-visible",
        description="cv-mpc with the true futures of the people in range (the ceiling of "
        "what the robot sees)",
        factory=_oracle_visible,
        needs_intended_paths=True,
    ),
    PlannerEntry(
        name="oracle",
        description="knows everyone's intended path for 8 s, beam-searches (v, lane) schedules",
        factory=_oracle,
        needs_intended_paths=True,
    ),
)

#: The planner of ``interpnav run`` and ``interpnav demo`` when none is named.
DEFAULT_PLANNER: Final[str] = "dt-rh"


def planner_names() -> tuple[str, ...]:
    """Every planner's name, in :data:`PLANNERS` order."""
    return tuple(entry.name for entry in PLANNERS)


def bench_default_planners() -> tuple[str, ...]:
    """The planners ``interpnav bench`` runs when none are named, in :data:`PLANNERS` order."""
    return tuple(entry.name for entry in PLANNERS if entry.bench_default)


def planner_entry(name: str) -> PlannerEntry:
    """The entry of planner ``name``.

    Raises
    ------
    PlannerError
        For an unknown name; the message lists the known ones.
    """
    for entry in PLANNERS:
        if entry.name == name:
            return entry
    raise PlannerError(f"unknown planner {name!r} (known planners: {', '.join(planner_names())})")


def build_planner(name: str, context: PlannerContext) -> Planner:
    """The planner ``name`` for one episode (:meth:`PlannerEntry.build`), not yet reset.

    Parameters
    ----------
    name : str
        A name of :func:`planner_names`.
    context : PlannerContext
        Scenario (without the entry's monitor settings: they are applied here), training
        data, seed and learning switch.

    Raises
    ------
    PlannerError
        An unknown name, or a planner that needs a dataset given none.
    """
    return planner_entry(name).build(context)


def describe_planners(entries: tuple[PlannerEntry, ...] = PLANNERS) -> str:
    """One line per planner: name, what it is, and what it needs (``interpnav planners``)."""
    width = max(len(entry.name) for entry in entries)
    lines = []
    for entry in entries:
        needs = f"; needs {entry.needs}" if entry.needs else ""
        lines.append(f"{entry.name:<{width}}  {entry.description}{needs}")
    return "\n".join(lines)
