"""Every planner interpnav knows, in one table, and the one way to build one.

``interpnav run --planner NAME``, ``interpnav bench --planners ...``, ``interpnav demo``,
``interpnav planners``, the Gymnasium environment (:mod:`interpnav.envs`), the ablation and the
benchmark scripts all make their planners with :func:`build_planner`, so a name means the same
planner everywhere and trial ``i`` of a benchmark replays as
``interpnav run SCENARIO --seed S+i --planner NAME``. :data:`PLANNERS` is a plain tuple: adding
a planner is adding one :class:`PlannerEntry` to it (nothing registers itself on import). The
ablation's rows (:data:`interpnav.planners.variants.VARIANTS`) are entries too
(:data:`ABLATIONS`), built by the same factories, so their parameters pass the same
constructor's checks.

A factory takes a :class:`PlannerContext` -- what a planner may know: the robot, planner,
monitor and world settings, the map and the robot's route, the training grid, the training
data and their library kind, the episode's seed and the learning switch -- and returns a fresh
planner, not yet reset. The goal and the reference line reach the planner with the first
observation (:meth:`Planner.reset`): the start-goal line in open space, the context's route
once the world has a map.
A scenario is not part of it: only the oracles read one, through the :class:`ShadowWorld`
protocol (a :class:`~interpnav.scenarios.Scenario` is one), and say so in one line when they
have none. The training data are read through a :class:`TrainingSource`, so that the benchmark
can load and fit them once per worker process (:class:`interpnav.bench.TrainingData`) while a
single run reads the dataset it was given (:class:`interpnav.runner.DatasetTraining`). Heavy
modules are imported by the factories, so listing the planners stays fast.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from dataclasses import replace as replace_dataclass
from typing import TYPE_CHECKING, Any, Final, Protocol, TypeVar

from interpnav.config import (
    CLEARANCE_MARGIN_M,
    HumanConfig,
    MonitorConfig,
    MonitoredParams,
    OracleParams,
    PlannerConfig,
    PlannerParams,
    PlannerTables,
    RecedingParams,
    RobotConfig,
    SensorConfig,
    TreeRecedingParams,
    WorldConfig,
    replace,
)
from interpnav.geometry import Map, Route
from interpnav.planners.variants import VARIANTS, Variant
from interpnav.types import (
    IntendedPaths,
    InterpnavError,
    LibraryKind,
    SampleBatch,
    TrainingGrid,
)

if TYPE_CHECKING:
    from interpnav.monitor.global_tree import GlobalTreeMonitor
    from interpnav.planners.base import Planner

__all__ = [
    "ABLATIONS",
    "DEFAULT_PLANNER",
    "NO_TRAINING",
    "PLANNERS",
    "REACTIVE_MARGIN_M",
    "ROUTE_MARGIN_M",
    "PlannerContext",
    "PlannerEntry",
    "PlannerError",
    "PlannerFactory",
    "ShadowWorld",
    "TrainingSource",
    "bench_default_planners",
    "build_planner",
    "describe_planners",
    "fit_global_tree",
    "planner_entry",
    "planner_names",
]

#: The reactive baselines keep people this far beyond ``delta_th``, m (the margin of every
#: planner, :data:`interpnav.config.CLEARANCE_MARGIN_M`): ORCA's discs touch at
#: ``delta_th + margin``, the social force halts a person ahead there.
REACTIVE_MARGIN_M: Final[float] = CLEARANCE_MARGIN_M
#: The robot's route keeps this far beyond its radius from the obstacles, m: more than the
#: rollout planners' obstacle margin (0.1 m), so that a lane-0 rollout that cuts a corner as
#: pure pursuit does still keeps it.
ROUTE_MARGIN_M: Final[float] = 0.4


class PlannerError(InterpnavError):
    """An unknown planner name, or a planner not given what it needs (a training dataset)."""


# ----------------------------------------------------------------------- what a planner reads


class TrainingSource(Protocol):
    """Where a planner that learns from data reads them."""

    @property
    def library_kind(self) -> str:
        """The kind of the training library ("paper" or "counterfactual"): the question its
        trees answer (:func:`interpnav.monitor.queries.query_mode_of`)."""
        ...

    def samples(self) -> SampleBatch:
        """The training samples, the scenario's ``[training]`` exclusions applied."""
        ...

    def global_tree(self) -> GlobalTreeMonitor:
        """One tree fitted on :meth:`samples` (the ``global-tree`` ablation)."""
        ...


class ShadowWorld(Protocol):
    """The robot-free shadow world of a scene: everyone's intended path (the oracles only)."""

    def intended_paths(self, seed: int) -> IntendedPaths:
        """Where the people of ``seed`` walk without the robot, every ``dt``."""
        ...


def fit_global_tree(
    samples: SampleBatch,
    *,
    monitor: MonitorConfig,
    sensing_range_m: float,
    grid: TrainingGrid,
) -> GlobalTreeMonitor:
    """The global tree of the ``global-tree`` planner, fitted on ``samples``.

    Parameters
    ----------
    samples : SampleBatch
        The training samples, shape (n, 8) attributes.
    monitor : MonitorConfig
        The monitor settings.
    sensing_range_m : float
        People this close are judged, m.
    grid : TrainingGrid
        The training grid.

    Returns
    -------
    GlobalTreeMonitor
        Fitted with ``random_state=0``: it neither learns nor draws, so it may be shared by
        every episode of a process.
    """
    from interpnav.monitor.global_tree import GlobalTreeMonitor

    return GlobalTreeMonitor.from_config(
        monitor, sensing_range_m=sensing_range_m, random_state=0
    ).fit(samples, grid)


class _NoTraining:
    """The training source of a run without a dataset: asking it for data is an error."""

    @property
    def library_kind(self) -> str:
        return "paper"

    def samples(self) -> SampleBatch:
        raise PlannerError("this planner needs a training dataset")

    def global_tree(self) -> GlobalTreeMonitor:
        raise PlannerError("this planner needs a training dataset")


#: For planners that read no data (``straight``, ``orca``, ...).
NO_TRAINING: Final[TrainingSource] = _NoTraining()


@dataclass(frozen=True)
class PlannerContext:
    """Everything a factory may read to make the planner of one episode.

    Parameters
    ----------
    robot : RobotConfig
        The robot's model, radius and limits.
    planner : PlannerConfig
        Nominal speed, decision cadence and look-ahead rule.
    monitor : MonitorConfig
        The local trees' settings (the entry's own settings are applied over them by
        :meth:`PlannerEntry.build`).
    world : WorldConfig
        Step ``dt_s``, sensing range and the interference threshold ``delta_th_m``.
    humans : HumanConfig
        The people's radius (the reactive baselines keep clear of it).
    grid : TrainingGrid
        The training grid (candidate velocities and lanes of the data).
    training : TrainingSource
        The training data and their kind (read only by the planners that need a dataset).
    seed : int
        The episode's seed, >= 0.
    learning : bool
        Online validation on for the planners that learn.
    shadow : ShadowWorld or None
        Everyone's intended path, for the oracles only (a benchmark's scenario); ``None``
        anywhere a robot runs (the streaming API has none).
    map : Map
        The static obstacles (empty in open space).
    route : Route or None
        The robot's route from its start to its goal round the obstacles (world, m); None:
        the start-goal line of the first observation (open space).
    planner_params : PlannerTables
        The scenario's ``[planners.NAME]`` tables: the parameters of the planners named there
        replace their defaults (:meth:`PlannerEntry.build`); empty: every planner's defaults.
    sensor : SensorConfig
        The robot's people sensor (``dt-rh`` limits its speed by what it cannot see when the
        sensor is not ideal).
    """

    robot: RobotConfig = field(default_factory=RobotConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    humans: HumanConfig = field(default_factory=HumanConfig)
    grid: TrainingGrid = field(default_factory=TrainingGrid)
    training: TrainingSource = NO_TRAINING
    seed: int = 0
    learning: bool = False
    shadow: ShadowWorld | None = None
    map: Map = field(default_factory=Map)
    route: Route | None = None
    planner_params: PlannerTables = field(default_factory=PlannerTables)
    sensor: SensorConfig = field(default_factory=SensorConfig)

    @property
    def delta_th_m(self) -> float:
        """The interference threshold, m."""
        return self.world.delta_th_m

    @property
    def library_kind(self) -> str:
        """The kind of the training library (see :class:`TrainingSource`)."""
        return self.training.library_kind

    def intended_paths(self, planner: str) -> IntendedPaths:
        """The intended paths of this episode's people, for the oracle ``planner``.

        Raises
        ------
        PlannerError
            When the context has no shadow world (anywhere but a simulated benchmark).
        """
        if self.shadow is None:
            raise PlannerError(
                f"planner {planner!r} reads everyone's intended path and needs a scenario's "
                "shadow world (benchmark only); this context has none"
            )
        return self.shadow.intended_paths(self.seed)


#: ``factory(context) -> Planner``: a fresh planner, not yet reset.
PlannerFactory = Callable[[PlannerContext], "Planner"]


@dataclass(frozen=True)
class PlannerEntry:
    """One planner of the registry.

    A planner with parameters of its own has a factory with a ``params`` attribute and a
    ``with_params`` method (:class:`RolloutFactory`, :class:`MonitoredFactory`,
    :class:`OracleFactory`): :meth:`build` gives it the context's ``[planners.NAME]`` table.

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
        context's (``criterion``, ``correction``).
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

    def configure(self, monitor: MonitorConfig) -> MonitorConfig:
        """``monitor`` with this planner's monitor settings (itself when it has none)."""
        if not self.monitor:
            return monitor
        return replace(monitor, **self.monitor)

    def check_available(self) -> None:
        """Raise a one-line error when the planner's optional dependency is missing."""
        if self.requirement is not None:
            self.requirement()

    def build(self, context: PlannerContext, *, configured: bool = False) -> Planner:
        """The planner for one episode, named :attr:`name`, not yet reset.

        Parameters
        ----------
        context : PlannerContext
            What the planner may know.
        configured : bool
            ``context.monitor`` already carries this entry's monitor settings (and maybe the
            user's changes on top, as ``interpnav run --correction`` makes): do not apply them
            again.
        """
        if not configured:
            context = replace_dataclass(context, monitor=self.configure(context.monitor))
        planner = self.factory_for(context)(context)
        if planner.name != self.name:  # the monitored variants share one class
            planner.name = self.name
        return planner

    def factory_for(self, context: PlannerContext) -> PlannerFactory:
        """The factory with the context's ``[planners.NAME]`` parameters, if it has a table.

        Raises
        ------
        PlannerError
            When the context gives parameters to a planner that takes none.
        """
        params = context.planner_params.get(self.name)
        if params is None:
            return self.factory
        with_params = getattr(self.factory, "with_params", None)
        if with_params is None:
            raise PlannerError(f"planner {self.name!r} takes no [planners.{self.name}] table")
        factory: PlannerFactory = with_params(params)
        return factory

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

    return StraightPlanner(context.planner, robot_model=context.robot.model, route=context.route)


def _clearance_m(context: PlannerContext) -> float:
    # The reactive baselines are told the interference threshold, as the dt planner's data
    # are: they aim to keep people beyond it.
    return context.delta_th_m + REACTIVE_MARGIN_M


def _social_force(context: PlannerContext) -> Planner:
    from interpnav.planners.social_force import SocialForceParameters, SocialForcePlanner

    parameters = SocialForceParameters.stopping_at(
        _clearance_m(context),
        nominal_speed_mps=context.planner.nominal_speed_mps,
        robot_radius_m=context.robot.radius_m,
        human_radius_m=context.humans.radius_m,
        influence_range_m=context.world.sensing_range_m,
    )
    return SocialForcePlanner(parameters, context.robot, world_map=context.map, route=context.route)


def _orca(context: PlannerContext) -> Planner:
    from interpnav.planners.orca import OrcaParameters, OrcaPlanner

    robot, humans = context.robot, context.humans
    orca = OrcaParameters(
        nominal_speed_mps=context.planner.nominal_speed_mps,
        time_step_s=context.world.dt_s,
        neighbor_distance_m=context.world.sensing_range_m,
        robot_radius_m=robot.radius_m,
        human_radius_m=humans.radius_m,
        safety_margin_m=max(0.0, _clearance_m(context) - robot.radius_m - humans.radius_m),
    )
    return OrcaPlanner(orca, robot, world_map=context.map, route=context.route)


def _pyrvo() -> object:
    from interpnav.planners.orca import import_pyrvo

    return import_pyrvo()


@dataclass(frozen=True)
class OracleFactory:
    """The oracle's beam search against everyone's intended path.

    Parameters
    ----------
    params : OracleParams
        The search's parameters.
    """

    params: OracleParams = OracleParams()

    def with_params(self, params: PlannerParams) -> OracleFactory:
        """This factory with ``params`` (a scenario's ``[planners.oracle]`` table)."""
        if not isinstance(params, OracleParams):
            raise PlannerError(f"oracle takes OracleParams, got {params!r}")
        return OracleFactory(params=params)

    def __call__(self, context: PlannerContext) -> Planner:
        from interpnav.planners.oracle import OraclePlanner

        return OraclePlanner(
            context.intended_paths("oracle"),
            grid=context.grid,
            delta_th_m=context.delta_th_m,
            robot=context.robot,
            nominal_speed_mps=context.planner.nominal_speed_mps,
            params=self.params,
        )


def _global_tree(context: PlannerContext) -> Planner:
    from interpnav.planners.global_tree import GlobalTreePlanner

    _teleport_only("global-tree", context.library_kind)
    return GlobalTreePlanner(
        context.training.global_tree(),
        planner_config=context.planner,
        delta_th_m=context.delta_th_m,
        sensing_range_m=context.world.sensing_range_m,
        robot_model=context.robot.model,
    )


def _teleport_only(name: str, library_kind: str) -> None:
    """Raise unless a planner that asks teleport questions has a library that answers them."""
    if library_kind != "paper":
        raise PlannerError(
            f"planner {name!r} asks its trees about a robot placed in the candidate lane "
            f"('teleport' queries, which need a 'paper' library), but the dataset is a "
            f"{library_kind!r} library; use dt, dt-whatif or dt-rh, or a paper library"
        )


@dataclass(frozen=True)
class MonitoredFactory:
    """The paper's monitored planner (``dt``, ``dt-laplace``, ``dt-whatif``) and its rows.

    It fits its monitor at every reset from its generator, and asks its trees the question
    its library answers (``context.library_kind``).

    Parameters
    ----------
    params : MonitoredParams
        The planner's parameters (an ablation row's: ``ghost_query``, ``pursuit``,
        ``return_after_clear_s``).
    """

    params: MonitoredParams = MonitoredParams()

    def with_options(self, options: Mapping[str, Any]) -> MonitoredFactory:
        """This factory with ``options`` replaced in its parameters (an ablation row).

        Raises
        ------
        PlannerError
            For an option the planner's parameters do not have.
        """
        return MonitoredFactory(params=_replaced(self.params, options, "dt"))

    def with_params(self, params: PlannerParams) -> MonitoredFactory:
        """This factory with ``params`` (a scenario's ``[planners.dt]`` table, or another
        monitored planner's)."""
        if not isinstance(params, MonitoredParams):
            raise PlannerError(f"the monitored planners take MonitoredParams, got {params!r}")
        return MonitoredFactory(params=params)

    def __call__(self, context: PlannerContext) -> Planner:
        from interpnav.planners.monitored import MonitoredPlanner

        return MonitoredPlanner(
            context.training.samples(),
            context.grid,
            planner_config=context.planner,
            monitor_config=context.monitor,
            delta_th_m=context.delta_th_m,
            sensing_range_m=context.world.sensing_range_m,
            robot_model=context.robot.model,
            learning=context.learning,
            library_kind=_checked_kind(context.library_kind),
            params=self.params,
            **_map_arguments(context),  # type: ignore[arg-type]
        )


def _map_arguments(context: PlannerContext) -> dict[str, object]:
    """The map, route and robot radius for a planner that sees the map ({} in open space, so
    that the open-space planners are built exactly as before)."""
    if context.map.is_empty:
        return {}
    return {
        "world_map": context.map,
        "route": context.route,
        "robot_radius_m": context.robot.radius_m,
    }


ParamsT = TypeVar("ParamsT", RecedingParams, MonitoredParams)


def _replaced(params: ParamsT, options: Mapping[str, Any], planner: str) -> ParamsT:
    """``params`` with ``options`` replaced (:func:`dataclasses.replace`, so checked).

    Raises
    ------
    PlannerError
        For an option ``params`` does not have.
    """
    known = {f.name for f in fields(params)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise PlannerError(
            f"{planner} has no option {', '.join(unknown)} (its parameters: "
            f"{', '.join(f.name for f in fields(params))})"
        )
    return replace_dataclass(params, **options)


def _checked_kind(library_kind: str) -> LibraryKind:
    """``library_kind`` checked: "paper" or "counterfactual"."""
    from interpnav.monitor.queries import query_mode_of

    query_mode_of(library_kind)  # raises for an unknown kind
    return "counterfactual" if library_kind == "counterfactual" else "paper"


#: Candidate sets of the receding-horizon planners by name (see :class:`RolloutFactory`).
CANDIDATE_GRIDS: Final[tuple[str, ...]] = (
    "fine",
    "narrow",
    "one-retreat",
    "forward",
    "ladder",
    "capped",
    "training",
)


@dataclass(frozen=True)
class RolloutFactory:
    """A receding-horizon planner (``cv-mpc``, ``oracle-visible`` or ``dt-rh``) and its rows.

    Parameters
    ----------
    base : {"cv-mpc", "oracle-visible", "dt-rh"}
        Which one.
    grid : {"fine", "narrow", "one-retreat", "forward", "ladder", "capped", "training"}
        Candidates: ``fine``, speeds 0, 0.2, ..., the robot's top speed (m/s) and two
        retreats, at the nominal and at the top speed, on lanes -5..5 m every 0.5 m (189);
        ``narrow``, lanes -3..3 m (117); ``one-retreat``, lanes -3..3 m and the retreat at the
        nominal speed only (104); ``forward``, lanes -3..3 m, no retreat (91); ``ladder``,
        lanes -3..3 m and a retreat at every forward speed but the stop;
        ``capped``, speeds up to the nominal one, no retreat; ``training``, the training grid
        plus a stop.
    params : RecedingParams or None
        The planner's parameters (:class:`~interpnav.config.TreeRecedingParams` for
        ``dt-rh``); None: the defaults.
    decision_every_steps : int or None
        Re-planning period in control steps; None: the context's.
    """

    base: str
    grid: str = "fine"
    params: RecedingParams | None = None
    decision_every_steps: int | None = None

    def __post_init__(self) -> None:
        if self.base not in ("cv-mpc", "oracle-visible", "dt-rh"):
            raise PlannerError(f"no receding-horizon planner {self.base!r}")
        if self.grid not in CANDIDATE_GRIDS:
            raise PlannerError(
                f"unknown candidate grid {self.grid!r} (known: {', '.join(CANDIDATE_GRIDS)})"
            )
        wanted = TreeRecedingParams if self.base == "dt-rh" else RecedingParams
        if self.params is not None and type(self.params) is not wanted:
            raise PlannerError(f"{self.base} takes {wanted.__name__}, got {self.params!r}")

    @property
    def parameters(self) -> RecedingParams:
        """The planner's parameters (the defaults when none were given)."""
        if self.params is not None:
            return self.params
        return TreeRecedingParams() if self.base == "dt-rh" else RecedingParams()

    def with_options(self, options: Mapping[str, Any]) -> RolloutFactory:
        """This factory with ``options`` replaced in its parameters (an ablation row).

        Raises
        ------
        PlannerError
            For an option the planner's parameters do not have.
        """
        params = _replaced(self.parameters, options, self.base)
        return replace_dataclass(self, params=params)

    def with_params(self, params: PlannerParams) -> RolloutFactory:
        """This factory with ``params`` (a scenario's ``[planners.NAME]`` table), checked as
        at construction."""
        if not isinstance(params, RecedingParams):
            raise PlannerError(f"{self.base} takes receding-horizon parameters, got {params!r}")
        return replace_dataclass(self, params=params)

    def __call__(self, context: PlannerContext) -> Planner:
        from interpnav.planners.receding import CvMpcPlanner, TreeRecedingPlanner

        planner_config = context.planner
        if self.decision_every_steps is not None:
            planner_config = replace(planner_config, decision_every_steps=self.decision_every_steps)
        common: dict[str, object] = {
            "candidates": self._candidates(context, planner_config),
            "planner_config": planner_config,
            "robot": context.robot,
            "delta_th_m": context.delta_th_m,
            "dt_s": context.world.dt_s,
            "goal_tolerance_m": context.world.goal_tolerance_m,
        }
        if not context.map.is_empty:
            # Only with a map: the open-space planners stay what they were, bit for bit.
            common["world_map"] = context.map
            common["route"] = context.route
        params = self.parameters
        if self.base == "cv-mpc":
            # It predicts from the tracks, which are the sensor's latency old; the visible
            # oracle reads the true futures from now and has no delay.
            return CvMpcPlanner(
                params=params,
                perception_delay_s=context.sensor.latency_s,
                **common,  # type: ignore[arg-type]
            )
        if self.base == "oracle-visible":
            from interpnav.planners.oracle import VisibleOraclePlanner

            return VisibleOraclePlanner(
                context.intended_paths("oracle-visible"), params=params, **common
            )
        assert isinstance(params, TreeRecedingParams)  # checked at construction
        return TreeRecedingPlanner(
            context.training.samples(),
            context.grid,
            params=params,
            monitor_config=context.monitor,
            sensing_range_m=context.world.sensing_range_m,
            learning=context.learning,
            library_kind=_checked_kind(context.library_kind),
            sensor=context.sensor,
            human_radius_m=context.humans.radius_m,
            **common,  # type: ignore[arg-type]
        )

    def _candidates(self, context: PlannerContext, planner_config: PlannerConfig) -> object:
        from interpnav.planners.rollout import CandidateSet

        top = context.robot.max_speed_mps
        retreat = planner_config.nominal_speed_mps
        if self.grid == "fine":
            return CandidateSet.fine(max_speed_mps=top, max_lane_m=5.0, retreat_mps=(retreat, top))
        if self.grid == "narrow":
            return CandidateSet.fine(max_speed_mps=top, retreat_mps=(retreat, top))
        if self.grid == "one-retreat":
            return CandidateSet.fine(max_speed_mps=top, retreat_mps=retreat)
        if self.grid == "forward":
            return CandidateSet.fine(max_speed_mps=top)
        if self.grid == "ladder":
            every_speed = tuple(round(0.2 * k, 10) for k in range(1, round(top / 0.2) + 1))
            return CandidateSet.fine(max_speed_mps=top, retreat_mps=every_speed)
        if self.grid == "capped":
            return CandidateSet.fine(max_speed_mps=planner_config.nominal_speed_mps)
        return CandidateSet.of_grid(context.grid)


#: Every planner, in the order of ``interpnav planners`` and of the benchmark's tables.
PLANNERS: Final[tuple[PlannerEntry, ...]] = (
    PlannerEntry(
        name="dt-rh",
        description="local trees judge every (v, lane) candidate of a 10 Hz receding-horizon "
        "choice, with a constant-velocity clearance check (the default)",
        factory=RolloutFactory("dt-rh"),
        needs_dataset=True,
        bench_default=True,
    ),
    PlannerEntry(
        name="dt",
        description="the paper-faithful planner: local trees, correction tree ranked by node "
        "error x node risk, ghost + pure pursuit",
        factory=MonitoredFactory(),
        needs_dataset=True,
        monitor={"criterion": "node-risk", "correction": "tree"},
        bench_default=True,
    ),
    PlannerEntry(
        name="dt-laplace",
        description="the same, leaves ranked by the Laplace error (n_int + 1)/(n + 2)",
        factory=MonitoredFactory(),
        needs_dataset=True,
        monitor={"criterion": "laplace", "correction": "tree"},
        bench_default=True,
    ),
    PlannerEntry(
        name="dt-whatif",
        description="the what-if correction: every grid command judged with each person's "
        "attributes recomputed for it",
        factory=MonitoredFactory(),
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
        factory=RolloutFactory("cv-mpc"),
        bench_default=True,
    ),
    PlannerEntry(
        name="oracle-visible",
        description="cv-mpc with the true futures of the people in range (the ceiling of "
        "what the robot sees)",
        factory=RolloutFactory("oracle-visible"),
        needs_intended_paths=True,
    ),
    PlannerEntry(
        name="oracle",
        description="knows everyone's intended path for 8 s, beam-searches (v, lane) schedules",
        factory=OracleFactory(),
        needs_intended_paths=True,
    ),
)

#: The planner of ``interpnav run`` and ``interpnav demo`` when none is named.
DEFAULT_PLANNER: Final[str] = "dt-rh"


def _base_entry(name: str) -> PlannerEntry:
    for entry in PLANNERS:
        if entry.name == name:
            return entry
    raise PlannerError(f"an ablation row ablates an unknown planner {name!r}")


def _ablation_entry(name: str, variant: Variant) -> PlannerEntry:
    """The registry entry of one ablation row: its base's entry with the row's factory."""
    base = _base_entry(variant.base)
    factory: PlannerFactory
    if isinstance(base.factory, RolloutFactory):
        factory = RolloutFactory(
            variant.base, grid=variant.grid, decision_every_steps=variant.decision_every_steps
        ).with_options(variant.options)
    elif isinstance(base.factory, MonitoredFactory):
        if variant.grid != "fine" or variant.decision_every_steps is not None:
            raise PlannerError(f"ablation row {name!r}: {variant.base} has no candidate grid")
        factory = base.factory.with_options(variant.options)
    else:
        raise PlannerError(f"ablation row {name!r}: {variant.base} has no options")
    return replace_dataclass(
        base, name=name, description=variant.what, factory=factory, bench_default=False
    )


#: The ablation's rows (``benchmarks/planner_ablation.py``) that are not planners of their own,
#: in :data:`~interpnav.planners.variants.VARIANTS` order.
ABLATIONS: Final[tuple[PlannerEntry, ...]] = tuple(
    _ablation_entry(name, variant)
    for name, variant in VARIANTS.items()
    if name not in {entry.name for entry in PLANNERS}
)


def planner_names(*, ablations: bool = False) -> tuple[str, ...]:
    """Every planner's name, in :data:`PLANNERS` order (then the ablation's rows, if asked)."""
    entries = PLANNERS + ABLATIONS if ablations else PLANNERS
    return tuple(entry.name for entry in entries)


def bench_default_planners() -> tuple[str, ...]:
    """The planners ``interpnav bench`` runs when none are named, in :data:`PLANNERS` order."""
    return tuple(entry.name for entry in PLANNERS if entry.bench_default)


def planner_entry(name: str) -> PlannerEntry:
    """The entry of planner (or ablation row) ``name``.

    Raises
    ------
    PlannerError
        For an unknown name; the message lists the known planners.
    """
    for entry in PLANNERS + ABLATIONS:
        if entry.name == name:
            return entry
    raise PlannerError(
        f"unknown planner {name!r} (known planners: {', '.join(planner_names())}; "
        "`interpnav planners --rows` lists the ablation rows too)"
    )


def build_planner(name: str, context: PlannerContext, *, configured: bool = False) -> Planner:
    """The planner ``name`` for one episode (:meth:`PlannerEntry.build`), not yet reset.

    The one place a planner is made: every command, the environment, the ablation and the
    benchmark scripts call it.

    Parameters
    ----------
    name : str
        A name of :func:`planner_names` (or an ablation row).
    context : PlannerContext
        What the planner may know.
    configured : bool
        ``context.monitor`` already carries the entry's monitor settings.

    Raises
    ------
    PlannerError
        An unknown name, or a planner not given what it needs (a dataset, a shadow world,
        a library of the kind it asks).
    """
    return planner_entry(name).build(context, configured=configured)


def describe_planners(entries: tuple[PlannerEntry, ...] = PLANNERS) -> str:
    """One line per planner: name, what it is, and what it needs (``interpnav planners``)."""
    width = max(len(entry.name) for entry in entries)
    lines = []
    for entry in entries:
        needs = f"; needs {entry.needs}" if entry.needs else ""
        lines.append(f"{entry.name:<{width}}  {entry.description}{needs}")
    return "\n".join(lines)
