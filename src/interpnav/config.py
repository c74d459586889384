"""Configuration: one frozen dataclass per component, loaded from TOML.

The dataclass defaults are the one source of defaults. :func:`from_mapping` and
:func:`load_toml` build any of these classes from a (nested) mapping, rejecting unknown keys
and wrong types with a :class:`ConfigError` that names the key and the file.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal, TypeVar

from interpnav.types import InterpnavError, TrainingGrid


class ConfigError(InterpnavError):
    """A configuration value or file is wrong; the message names the key and the file."""


def _positive(owner: str, **values: float) -> None:
    for key, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{owner}.{key} must be a positive number, got {value}")


def _non_negative(owner: str, **values: float) -> None:
    for key, value in values.items():
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{owner}.{key} must be a non-negative number, got {value}")


@dataclass(frozen=True)
class HumanConfig:
    """Social-force walkers (Helbing & Molnar 1995).

    Attributes
    ----------
    tau_s : float
        Relaxation time of the goal force ``(v_pref e_goal - v) / tau``, s.
    radius_m : float
        Body radius of a person, m.
    v0_m2s2 : float
        Strength of the human-human repulsive potential ``V0 exp(-b / sigma)``, m^2/s^2.
    sigma_m : float
        Range of the human-human repulsive potential, m.
    robot_v0_m2s2 : float
        Strength of the robot's repulsive potential on a person, m^2/s^2. It acts only while the
        robot is closer than ``WorldConfig.delta_th_m``.
    robot_sigma_m : float
        Range of the robot's repulsive potential, m.
    fov_deg : float
        Field of view, deg: others outside it push with ``out_of_view_weight``.
    out_of_view_weight : float
        Weight of forces from behind, dimensionless in [0, 1].
    max_speed_factor : float
        Speed cap as a multiple of the preferred speed, dimensionless.
    goal_tolerance_m : float
        A person within this distance of their goal has arrived and leaves the scene, m.
    """

    tau_s: float = 0.5
    radius_m: float = 0.35
    v0_m2s2: float = 2.1
    sigma_m: float = 0.3
    robot_v0_m2s2: float = 2.1
    robot_sigma_m: float = 0.6
    fov_deg: float = 100.0
    out_of_view_weight: float = 0.5
    max_speed_factor: float = 1.3
    goal_tolerance_m: float = 0.3

    def __post_init__(self) -> None:
        _positive(
            "humans",
            tau_s=self.tau_s,
            radius_m=self.radius_m,
            sigma_m=self.sigma_m,
            robot_sigma_m=self.robot_sigma_m,
            max_speed_factor=self.max_speed_factor,
            goal_tolerance_m=self.goal_tolerance_m,
        )
        _non_negative("humans", v0_m2s2=self.v0_m2s2, robot_v0_m2s2=self.robot_v0_m2s2)
        if not 0.0 < self.fov_deg <= 360.0:
            raise ConfigError(f"humans.fov_deg must be in (0, 360], got {self.fov_deg}")
        if not 0.0 <= self.out_of_view_weight <= 1.0:
            raise ConfigError(
                f"humans.out_of_view_weight must be in [0, 1], got {self.out_of_view_weight}"
            )


@dataclass(frozen=True)
class RobotConfig:
    """Robot kinematics and limits.

    Attributes
    ----------
    model : {"unicycle", "omni"}
        Non-holonomic unicycle, or omnidirectional (like a Clearpath Ridgeback).
    radius_m : float
        Body radius, m.
    max_speed_mps : float
        Speed limit, m/s.
    max_omega_radps : float
        Turn-rate limit (unicycle), rad/s.
    max_accel_mps2 : float
        Linear acceleration limit (magnitude of the velocity change per second), m/s^2.
    max_angular_accel_radps2 : float
        Angular acceleration limit (unicycle), rad/s^2.
    allow_reverse : bool
        Whether the unicycle may drive backwards.
    """

    model: Literal["unicycle", "omni"] = "unicycle"
    radius_m: float = 0.3
    max_speed_mps: float = 1.2
    max_omega_radps: float = 1.5
    max_accel_mps2: float = 1.0
    max_angular_accel_radps2: float = 3.0
    allow_reverse: bool = False

    def __post_init__(self) -> None:
        if self.model not in ("unicycle", "omni"):
            raise ConfigError(f"robot.model must be 'unicycle' or 'omni', got {self.model!r}")
        _positive(
            "robot",
            radius_m=self.radius_m,
            max_speed_mps=self.max_speed_mps,
            max_omega_radps=self.max_omega_radps,
            max_accel_mps2=self.max_accel_mps2,
            max_angular_accel_radps2=self.max_angular_accel_radps2,
        )


@dataclass(frozen=True)
class WorldConfig:
    """World stepping, sensing and the interference trigger.

    Attributes
    ----------
    dt_s : float
        Fixed simulation step, s.
    sensing_range_m : float
        The robot observes only people this close, m.
    delta_th_m : float
        Interference threshold: a person reacts to the robot only once it is closer, m.
    time_limit_s : float
        Episode truncation time, s.
    goal_tolerance_m : float
        The robot has reached its goal within this distance, m.
    history_length : int
        Number of past positions kept per track (the tracker's memory), steps.
    """

    dt_s: float = 0.1
    sensing_range_m: float = 5.0
    delta_th_m: float = 1.5
    time_limit_s: float = 60.0
    goal_tolerance_m: float = 0.2
    history_length: int = 5

    def __post_init__(self) -> None:
        _positive(
            "world",
            dt_s=self.dt_s,
            sensing_range_m=self.sensing_range_m,
            delta_th_m=self.delta_th_m,
            time_limit_s=self.time_limit_s,
            goal_tolerance_m=self.goal_tolerance_m,
        )
        if self.history_length < 2:
            raise ConfigError(f"world.history_length must be >= 2, got {self.history_length}")


@dataclass(frozen=True)
class DatasetConfig:
    """The trajectory-library generator (paper Sec. IV-A).

    Attributes
    ----------
    velocities_mps : tuple of float
        The velocity set: robot speeds of the training runs, m/s.
    lanes_m : tuple of float
        The lane set: lateral offsets of the training lanes, m.
    runs_per_command : int
        Encounters generated for every (velocity, lane) pair.
    humans_per_run : tuple of int
        Inclusive range of the number of people per encounter.
    human_speed_mps : tuple of float
        Range of preferred walking speeds, m/s.
    label_horizon_s : float or None
        A sample is interfering when interference happens within this time; ``None`` means
        the rest of the encounter, s.
    decision_dt_s : float
        Time between two samples of one person, s.
    encounter_duration_s : float
        Length of one encounter, s.
    corridor_half_width_m : float
        People cross the robot's line of travel within this lateral distance of it, m (in
        world coordinates, independently of the robot's lane, as fixed start and goal
        positions would).
    approach_distance_m : tuple of float
        Range of the distance a person walks before and after the crossing point, m.
    tracking_noise_m : float
        Standard deviation of the tracker's position noise, m.
    counterfactual : bool
        Generate the counterfactual library (issue 18) instead of the paper's: every
        encounter is forked at ``forks_per_run`` seeded moments and, from each, the robot
        follows each command of the grid from its real pose and speed (see
        :mod:`interpnav.library.generator`).
    forks_per_run : int
        Fork moments per encounter (counterfactual library), drawn among the decision steps
        with someone in sensing range.
    commands_per_fork : int
        Commands followed from each fork, a seeded subset of the grid's; 0: all of them
        (counterfactual library).
    """

    velocities_mps: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0)
    lanes_m: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
    runs_per_command: int = 44
    humans_per_run: tuple[int, int] = (1, 4)
    human_speed_mps: tuple[float, float] = (0.5, 1.5)
    label_horizon_s: float | None = None
    decision_dt_s: float = 0.1
    encounter_duration_s: float = 20.0
    corridor_half_width_m: float = 4.0
    approach_distance_m: tuple[float, float] = (4.0, 9.0)
    tracking_noise_m: float = 0.0
    counterfactual: bool = False
    forks_per_run: int = 13
    commands_per_fork: int = 0

    def __post_init__(self) -> None:
        try:
            TrainingGrid(velocities=self.velocities_mps, lanes=self.lanes_m)
        except InterpnavError as error:
            raise ConfigError(f"dataset: {error}") from None
        if self.runs_per_command < 1:
            raise ConfigError(f"dataset.runs_per_command must be >= 1, got {self.runs_per_command}")
        low, high = self.humans_per_run
        if not 1 <= low <= high:
            raise ConfigError(
                f"dataset.humans_per_run must be a range 1 <= low <= high, got {low, high}"
            )
        slow, fast = self.human_speed_mps
        if not 0 < slow <= fast:
            raise ConfigError(
                f"dataset.human_speed_mps must be a range 0 < low <= high, got {slow, fast}"
            )
        if self.label_horizon_s is not None:
            _positive("dataset", label_horizon_s=self.label_horizon_s)
        _positive(
            "dataset",
            decision_dt_s=self.decision_dt_s,
            encounter_duration_s=self.encounter_duration_s,
            corridor_half_width_m=self.corridor_half_width_m,
        )
        near, far = self.approach_distance_m
        if not 0 < near <= far:
            raise ConfigError(
                f"dataset.approach_distance_m must be a range 0 < low <= high, got {near, far}"
            )
        _non_negative("dataset", tracking_noise_m=self.tracking_noise_m)
        if self.forks_per_run < 1:
            raise ConfigError(f"dataset.forks_per_run must be >= 1, got {self.forks_per_run}")
        n_commands = len(self.velocities_mps) * len(self.lanes_m)
        if not 0 <= self.commands_per_fork <= n_commands:
            raise ConfigError(
                f"dataset.commands_per_fork must be in [0, {n_commands}] (0: every command of "
                f"the grid), got {self.commands_per_fork}"
            )

    @property
    def grid(self) -> TrainingGrid:
        """The training grid of velocities and lanes."""
        return TrainingGrid(velocities=self.velocities_mps, lanes=self.lanes_m)


@dataclass(frozen=True)
class MonitorConfig:
    """The interpretable monitor (paper Sec. IV-B to IV-F).

    Attributes
    ----------
    delta : float or None
        Neighbourhood radius in normalized attribute space, dimensionless; ``None`` picks a
        data-driven default at fit time.
    min_local_size : int
        Fewer samples than this inside ``delta``: the nearest ones are taken instead.
    max_depth : int or None
        Depth limit of the local trees.
    min_samples_leaf : int
        Minimum samples per leaf of the local trees.
    correction : {"tree", "whatif"}
        The paper's correction tree, or the what-if correction.
    criterion : {"node-risk", "laplace"}
        How the correction tree ranks its non-interfering leaves.
    exploration : bool
        Try a command absent from the local data when no leaf is non-interfering.
    failsafe_speed_mps : float
        Speed of the fail-safe order, m/s.
    """

    delta: float | None = None
    min_local_size: int = 50
    max_depth: int | None = 6
    min_samples_leaf: int = 1
    correction: Literal["tree", "whatif"] = "tree"
    criterion: Literal["node-risk", "laplace"] = "node-risk"
    exploration: bool = True
    failsafe_speed_mps: float = 0.1

    def __post_init__(self) -> None:
        if self.delta is not None:
            _positive("monitor", delta=self.delta)
        if self.min_local_size < 1:
            raise ConfigError(f"monitor.min_local_size must be >= 1, got {self.min_local_size}")
        if self.max_depth is not None and self.max_depth < 1:
            raise ConfigError(f"monitor.max_depth must be >= 1, got {self.max_depth}")
        if self.min_samples_leaf < 1:
            raise ConfigError(f"monitor.min_samples_leaf must be >= 1, got {self.min_samples_leaf}")
        if self.correction not in ("tree", "whatif"):
            raise ConfigError(
                f"monitor.correction must be 'tree' or 'whatif', got {self.correction!r}"
            )
        if self.criterion not in ("node-risk", "laplace"):
            raise ConfigError(
                f"monitor.criterion must be 'node-risk' or 'laplace', got {self.criterion!r}"
            )
        _non_negative("monitor", failsafe_speed_mps=self.failsafe_speed_mps)


@dataclass(frozen=True)
class PlannerConfig:
    """The monitored planner: nominal go-to-goal, ghost and pure pursuit (Sec. IV-D).

    Attributes
    ----------
    nominal_speed_mps : float
        Speed to the goal when nothing interferes, m/s.
    decision_every_steps : int
        Ask the monitor every this many control steps.
    lookahead_min_m, lookahead_max_m : float
        Clamp of the pure-pursuit look-ahead distance, m.
    lookahead_gain_s : float
        Look-ahead grows as ``gain * speed``, s.
    tracking_tolerance_m : float
        The robot has caught its ghost within this distance, m.
    """

    nominal_speed_mps: float = 0.6
    decision_every_steps: int = 1
    lookahead_min_m: float = 0.5
    lookahead_max_m: float = 2.0
    lookahead_gain_s: float = 1.5
    tracking_tolerance_m: float = 0.15

    def __post_init__(self) -> None:
        _positive(
            "planner",
            nominal_speed_mps=self.nominal_speed_mps,
            lookahead_min_m=self.lookahead_min_m,
            lookahead_max_m=self.lookahead_max_m,
            lookahead_gain_s=self.lookahead_gain_s,
            tracking_tolerance_m=self.tracking_tolerance_m,
        )
        if self.decision_every_steps < 1:
            raise ConfigError(
                f"planner.decision_every_steps must be >= 1, got {self.decision_every_steps}"
            )
        if self.lookahead_min_m > self.lookahead_max_m:
            raise ConfigError(
                "planner.lookahead_min_m must not exceed planner.lookahead_max_m, got "
                f"{self.lookahead_min_m} > {self.lookahead_max_m}"
            )


#: Clearance demanded beyond ``delta_th``, m: by the receding-horizon planners' choice, by the
#: oracle's search and by the reactive baselines (ORCA's discs touch at ``delta_th + margin``,
#: the social force halts a person ahead there). The one definition.
CLEARANCE_MARGIN_M: Final[float] = 0.2


@dataclass(frozen=True)
class RecedingParams:
    """The receding-horizon choice among constant ``(v, lane)`` commands (``cv-mpc``,
    ``oracle-visible``, and ``dt-rh`` through :class:`TreeRecedingParams`).

    The ablation's rows are variants of these by :func:`dataclasses.replace`
    (:data:`interpnav.planners.variants.VARIANTS`); the options that lost in it left the code
    (``benchmarks/results/planner-ablation/README.md`` names them and the commit that had
    them).

    Attributes
    ----------
    horizon_s : float
        Length of the rollouts, s (4 s was as good as 8 s in the ablation).
    margin_m : float
        Clearance demanded beyond ``delta_th``, m.
    pull_nominal : bool
        The effort also counts the speed's distance from the nominal speed (an ablation).
    evade_within_m : float or None
        The safety layer: with anyone's centre closer than this (m), move straight away from
        the nearest at the nominal speed instead of following the chosen command; None: off.
    contact_m : float or None
        Centre distance of contact (robot radius plus a person's), m: safety first ranks by
        the time of the first predicted contact (later first), then by clearance; None: off.
    progress_first : bool
        Rank progress before the least change (default); off: the command closest to the
        current and nominal ones first (ORCA's preference; an ablation).
    spot_turn_retreat : bool
        A unicycle turns round for a retreat on the spot (default), not on the pursuit arc,
        which sweeps half a circle at ``|v|`` towards whoever is beside it; rollouts and
        driving alike.
    obstacle_margin_m : float
        Clearance kept from the map's obstacles beyond the robot's radius, m: a candidate whose
        rollout comes closer within the horizon (or, when the robot is already closer, closer
        than it is now) is blocked (:class:`~interpnav.planners.rollout.ObstacleCritic`).
    rest_at_contact_m : float or None
        Centre distance of contact, m: safety first ranks the time of the first contact
        predicted while the rollout still moves faster than
        :data:`~interpnav.types.MOVING_SPEED_MPS` (later first; a contact predicted once the
        robot is at rest counts as none, and so does one later than the robot needs to stop
        after holding the candidate for one decision period, from its speed then, on people
        seen the sensor's latency ago: a later decision can still brake for it), then the
        clearance
        (:class:`~interpnav.planners.rollout.RestAtContactCritic`); None: off. It decides only
        where every candidate falls short of ``delta_th + margin`` (the safety fallback).
    bend_outside_passage_m : float or None
        Near a bend of the route (:data:`~interpnav.planners.receding.BEND_RAD` of turning
        within the horizon at top speed, either side of the robot) in a passage narrower than
        this from wall to wall (m, across the route at the robot), the forward candidates in
        the lane nearest the bend's outer wall that the robot fits in rank first among equally
        safe ones (:class:`~interpnav.planners.rollout.KeptLaneCritic`): the people coming
        round a blind corner cut its inside. None: off.
    """

    horizon_s: float = 4.0
    margin_m: float = CLEARANCE_MARGIN_M
    pull_nominal: bool = False
    evade_within_m: float | None = None
    contact_m: float | None = None
    progress_first: bool = True
    spot_turn_retreat: bool = True
    obstacle_margin_m: float = 0.1
    rest_at_contact_m: float | None = None
    bend_outside_passage_m: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ConfigError(f"rollout planner horizon_s must be > 0, got {self.horizon_s}")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ConfigError(f"rollout planner margin_m must be >= 0, got {self.margin_m}")
        if not (math.isfinite(self.obstacle_margin_m) and self.obstacle_margin_m >= 0):
            raise ConfigError(
                f"rollout planner obstacle_margin_m must be >= 0, got {self.obstacle_margin_m}"
            )
        for name in ("evade_within_m", "contact_m", "rest_at_contact_m", "bend_outside_passage_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ConfigError(f"rollout planner {name} must be > 0 or None, got {value}")


@dataclass(frozen=True)
class TreeRecedingParams(RecedingParams):
    """``dt-rh``: the receding-horizon choice whose candidates the local trees judge.

    Attributes
    ----------
    judge : {"trees+cv", "trees"}
        ``trees+cv``: a candidate must be cleared by every person's tree and by the
        constant-velocity clearance; ``trees``: by the trees alone (the ablation of the check).
    judge_after_s : float
        The trees judge the situation once the robot holds the candidate's lane, or after this
        long if that takes longer, s.
    max_questions : int
        Local trees grown per decision at most (the latency bound: ~0.3 ms each).
    label_horizon_s : float or None
        Horizon of the Case 2 labels, s; ``None``: the rest of the encounter.
    passive_safety : bool or None
        Speed that respects what the robot cannot see
        (:mod:`interpnav.planners.passive_safety`): a candidate faster than the robot could
        stop from before a person stepping out of unseen space reaches it is dropped. ``None``:
        on under a sensor that is not ideal (``lidar``, ``rgbd``), off under ``ideal`` (which
        sees everything); ``true``/``false`` force it (under ``ideal`` nothing is hidden).
    passive_memory_s : float
        Seen-free space is remembered at most this long, s (2.5 s: at 1.5 m/s unseen space
        grows 3.75 m by then, beyond the 3.5 m within which anything hidden can limit the top
        speed; SPENCER keeps an occluded track 1-2.5 s, 20-50 cycles at 20 Hz).
    passive_cone_deg : float or None
        Hidden places within this angle of the direction of motion limit the speed, deg (a
        retreat looks behind). ``None``: by the sensor, at most 90 (the lidar's half plane
        ahead of the motion) and 5 deg inside the field of view's edge (the RGB-D camera's
        24 deg: its flanks are never seen, and a robot that answered for them, or for the
        strip just inside the edge that the flanks reach within a person's radius and the
        latency's walk, would never start).
    hidden_speed_mps : float
        Speed of a person stepping out of unseen space, m/s.
    passive_people_hide : bool
        Tracked people hide the space behind them from the passive-safety limit (issue 32's
        "a person stepping out from behind another"); ``false`` is a probe of what that costs
        (``benchmarks/results/sensing/dev-people-shadows/``): walls and untracked bodies hide.
    rest_at_contact : bool or None
        The fallback prefers being at rest at every contact it predicts sooner than it could
        stop (``rest_at_contact_m`` set to the robot's radius plus a person's).
        ``None``: on in a map (on issue 31's development seeds 320..369 of the four map
        scenarios it turned 8 contacts while moving into 2 at the same interference-free
        trials; ``benchmarks/results/maps/dev-rest-at-contact/``), off in open space, where
        the committed crowd tables were made without it; ``true``/``false`` force it.
    bend_outside_passage_m : float or None
        As for :class:`RecedingParams`, but on by default, at 5 m: on issue 31's development
        seeds 530..579 of ``corner`` and of the same corner mirrored (a right turn) it kept
        people clear in 0.98 and 0.88 of the trials against 0.72 and 0.50, without a contact
        (``benchmarks/results/maps/dev-keep-right/``). It needs a bent route in a narrow
        passage, so open space and straight corridors are as they were.
    horizon_s, margin_m, pull_nominal, evade_within_m, contact_m, progress_first, \
spot_turn_retreat, obstacle_margin_m, rest_at_contact_m
        As for :class:`RecedingParams`.
    """

    judge: Literal["trees+cv", "trees"] = "trees+cv"
    judge_after_s: float = 2.0
    max_questions: int = 40
    label_horizon_s: float | None = None
    passive_safety: bool | None = None
    passive_memory_s: float = 2.5
    passive_cone_deg: float | None = None
    hidden_speed_mps: float = 1.5
    passive_people_hide: bool = True
    rest_at_contact: bool | None = None
    bend_outside_passage_m: float | None = 5.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.judge not in ("trees+cv", "trees"):
            raise ConfigError(f"dt-rh judge must be 'trees+cv' or 'trees', got {self.judge!r}")
        if self.max_questions < 1:
            raise ConfigError(f"dt-rh max_questions must be >= 1, got {self.max_questions}")
        _non_negative("dt-rh", passive_memory_s=self.passive_memory_s)
        if self.passive_cone_deg is not None and not 0.0 < self.passive_cone_deg <= 180.0:
            raise ConfigError(
                f"dt-rh passive_cone_deg must be in (0, 180], got {self.passive_cone_deg}"
            )
        if not (math.isfinite(self.hidden_speed_mps) and self.hidden_speed_mps > 0.0):
            raise ConfigError(f"dt-rh hidden_speed_mps must be > 0, got {self.hidden_speed_mps}")


@dataclass(frozen=True)
class MonitoredParams:
    """The paper's monitored planner (``dt``, ``dt-laplace``, ``dt-whatif``) beyond the configs.

    Attributes
    ----------
    ghost_query : bool or None
        Ask the monitor with the ghost's state until the robot has caught it (the paper); off:
        always with the robot's own state (an ablation); None: with the ghost exactly when the
        training library answers teleport questions (the paper's library).
    pursuit : bool
        Carry a correction by a ghost and pure pursuit (the paper); off: follow the target
        lane line at the target speed directly (an ablation).
    return_after_clear_s : float
        The nominal command must be predicted clear this long before the robot returns to it,
        s: predictions made from nearly the same state can differ (the local sets differ), and
        returning on one clear prediction flaps between the correction and nominal every step.
    label_horizon_s : float or None
        Horizon of the Case 2 labels of online validation, s; ``None``: the rest of the
        encounter.
    """

    ghost_query: bool | None = None
    pursuit: bool = True
    return_after_clear_s: float = 1.0
    label_horizon_s: float | None = None

    def __post_init__(self) -> None:
        _non_negative("monitored planner", return_after_clear_s=self.return_after_clear_s)


@dataclass(frozen=True)
class OracleParams:
    """The oracle's beam search over ``(v, lane)`` schedules against the intended paths.

    Attributes
    ----------
    margin_m : float
        Extra clearance demanded beyond ``delta_th``, m.
    segment_s, horizon_s, replan_s : float
        Schedule segment length, search horizon and re-planning period, s.
    beam_width : int
        Partial schedules kept per segment.
    lookahead_m : float
        Look-ahead of the lane-following motion, m.
    """

    margin_m: float = CLEARANCE_MARGIN_M
    segment_s: float = 1.0
    horizon_s: float = 8.0
    replan_s: float = 1.0
    beam_width: int = 128
    lookahead_m: float = 1.5

    def __post_init__(self) -> None:
        if self.horizon_s < self.segment_s or self.segment_s <= 0 or self.replan_s <= 0:
            raise ConfigError(
                f"oracle needs 0 < segment_s <= horizon_s and replan_s > 0, got "
                f"segment {self.segment_s}, horizon {self.horizon_s}, replan {self.replan_s}"
            )
        _non_negative("oracle", margin_m=self.margin_m)
        _positive("oracle", beam_width=self.beam_width, lookahead_m=self.lookahead_m)


#: The parameters of one planner: what a ``[planners.NAME]`` table of a scenario is read into.
PlannerParams = RecedingParams | MonitoredParams | OracleParams

#: Which parameters class each planner's ``[planners.NAME]`` scenario table is read into
#: (the planners of :data:`interpnav.planners.registry.PLANNERS` that have parameters; a test
#: checks the two agree). The others (``straight``, ``social-force``, ``orca``,
#: ``global-tree``) take theirs from the shared tables.
PLANNER_PARAMS: Final[Mapping[str, type[PlannerParams]]] = types.MappingProxyType(
    {
        "dt-rh": TreeRecedingParams,
        "cv-mpc": RecedingParams,
        "oracle-visible": RecedingParams,
        "dt": MonitoredParams,
        "dt-laplace": MonitoredParams,
        "dt-whatif": MonitoredParams,
        "oracle": OracleParams,
    }
)


@dataclass(frozen=True)
class PlannerTables:
    """The ``[planners.NAME]`` tables of a scenario: each planner's parameters, where given.

    A planner without a table runs with its defaults (the dataclass defaults of
    :data:`PLANNER_PARAMS`), exactly as without the ``[planners]`` table at all.

    Attributes
    ----------
    params : tuple of (str, PlannerParams)
        ``(planner name, its parameters)`` in the file's order, one per name.
    """

    params: tuple[tuple[str, PlannerParams], ...] = ()

    def __post_init__(self) -> None:
        names = [name for name, _ in self.params]
        for name, params in self.params:
            wanted = PLANNER_PARAMS.get(name)
            if wanted is None:
                raise ConfigError(
                    f"planners: unknown planner {name!r} (planners with parameters: "
                    f"{', '.join(PLANNER_PARAMS)})"
                )
            if type(params) is not wanted:
                raise ConfigError(f"planners.{name} takes {wanted.__name__}, got {params!r}")
            if names.count(name) > 1:
                raise ConfigError(f"planners: {name!r} given twice")

    def get(self, name: str) -> PlannerParams | None:
        """The parameters given for planner ``name``; None when its table is absent."""
        for given, params in self.params:
            if given == name:
                return params
        return None

    @property
    def names(self) -> tuple[str, ...]:
        """The planners given a table, in the file's order."""
        return tuple(name for name, _ in self.params)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], key: str, where: str) -> PlannerTables:
        """Read the ``[planners]`` table: one sub-table per planner name.

        Parameters
        ----------
        table : mapping
            ``{planner name: {parameter: value}}``.
        key : str
            The table's key in the file (``planners``), for error messages.
        where : str
            The file, for error messages.

        Raises
        ------
        ConfigError
            One line naming the file and key: an unknown planner, an unknown parameter, a
            value of the wrong type or out of range.
        """
        if not isinstance(table, Mapping):
            raise ConfigError(
                f"{where}: key {key!r}: expected a table, got {type(table).__name__} {table!r}"
            )
        params: list[tuple[str, PlannerParams]] = []
        for name, values in table.items():
            wanted = PLANNER_PARAMS.get(name)
            if wanted is None:
                raise ConfigError(
                    f"{where}: unknown planner '{key}.{name}' (planners with parameters: "
                    f"{', '.join(PLANNER_PARAMS)})"
                )
            if not isinstance(values, Mapping):
                raise ConfigError(
                    f"{where}: key '{key}.{name}': expected a table, got "
                    f"{type(values).__name__} {values!r}"
                )
            params.append((name, _build(wanted, values, where, prefix=f"{key}.{name}.")))
        return cls(tuple(params))


@dataclass(frozen=True)
class LibraryConfig:
    """Everything the trajectory-library generator needs (the tables of its TOML file).

    Attributes
    ----------
    dataset : DatasetConfig
        The generator proper.
    world : WorldConfig
        ``dt``, sensing range and ``delta_th`` of the encounters.
    humans : HumanConfig
        The social-force walkers.
    robot : RobotConfig
        The kinematics the counterfactual library's branches drive with (unused by the
        paper's library, whose robot holds its speed exactly).
    planner : PlannerConfig
        The look-ahead of the branches' lane following (counterfactual library only).
    """

    dataset: DatasetConfig = DatasetConfig()
    world: WorldConfig = WorldConfig()
    humans: HumanConfig = HumanConfig()
    robot: RobotConfig = RobotConfig()
    planner: PlannerConfig = PlannerConfig()


@dataclass(frozen=True)
class TrackerConfig:
    """The multi-target people tracker of a non-ideal sensor (:mod:`interpnav.sim.tracking`).

    Defaults follow the SPENCER tracker (Linder et al. 2016), which confirms a track after about
    0.3 s of detections with misses allowed and drops an occluded one after 20-50 cycles at
    20 Hz (1-2.5 s); at the world's 10 Hz, 3 hits within 5 frames and 1 s unseen.

    Attributes
    ----------
    confirm_hits : int
        A new track is confirmed once it has this many detections within its first
        ``confirm_window`` frames; one that cannot is dropped.
    confirm_window : int
        Frames (sensor deliveries) within which a new track must reach ``confirm_hits``.
    drop_after_s : float
        A track unseen for longer than this is dropped, s.
    gate_m : float
        A detection farther than this from a track's predicted position is never associated
        with it, m.
    acceleration_sigma_mps2 : float
        Standard deviation of the white-noise acceleration of the constant-velocity model (how
        fast coasting uncertainty grows), m/s^2.
    initial_speed_sigma_mps : float
        Standard deviation of a new track's velocity per axis (its velocity starts at 0), m/s.
    """

    confirm_hits: int = 3
    confirm_window: int = 5
    drop_after_s: float = 1.0
    gate_m: float = 1.0
    acceleration_sigma_mps2: float = 1.0
    initial_speed_sigma_mps: float = 1.5

    def __post_init__(self) -> None:
        if self.confirm_hits < 1:
            raise ConfigError(f"sensor.tracker.confirm_hits must be >= 1, got {self.confirm_hits}")
        if self.confirm_window < self.confirm_hits:
            raise ConfigError(
                "sensor.tracker.confirm_window must be >= confirm_hits, got "
                f"{self.confirm_window} < {self.confirm_hits}"
            )
        _positive(
            "sensor.tracker",
            drop_after_s=self.drop_after_s,
            gate_m=self.gate_m,
            acceleration_sigma_mps2=self.acceleration_sigma_mps2,
            initial_speed_sigma_mps=self.initial_speed_sigma_mps,
        )


#: The names of :func:`sensor_profile`.
SensorProfile = Literal["ideal", "lidar", "rgbd"]
SENSOR_PROFILES: tuple[str, ...] = ("ideal", "lidar", "rgbd")


@dataclass(frozen=True)
class SensorConfig:
    """What the robot's people sensor sees (:mod:`interpnav.sim.sensor`).

    The defaults are the ``ideal`` profile: everyone in the scene measured at every step,
    through walls and at any range, with the old tracker. :func:`sensor_profile` gives the
    ``lidar`` and ``rgbd`` profiles; a ``[sensor]`` table is read by :func:`sensor_from_tables`.
    Whatever its profile, a configuration that is :attr:`is_ideal` keeps the old tracker (and
    people's own ids); any other feeds its detections to the multi-target tracker.

    Attributes
    ----------
    profile : {"ideal", "lidar", "rgbd"}
        The profile this configuration started from: a label for tables and records; the other
        fields are what the sensor does.
    fov_deg : float
        Field of view, deg, centred on the robot's heading, in (0, 360].
    min_range_m, max_range_m : float
        A person is measured only when the distance to their centre is within
        ``[min_range_m, max_range_m]``, m (``max_range_m`` may be ``inf``).
    occlusion : bool
        Walls (the world's map) and people (discs of ``humans.radius_m``) hide people behind
        them, judged by the share of a person's angular width the sensor sees.
    min_visible_fraction : float
        A person is detectable when at least this fraction of their disc's angular width, seen
        from the sensor, is in the field of view and unoccluded, in (0, 1].
    detection_probability : float
        Probability of detecting a detectable person at or below ``detection_falloff_m[0]``.
    detection_probability_far : float or None
        Probability at and beyond ``detection_falloff_m[1]``, linear in between; ``None``:
        ``detection_probability`` at every range.
    detection_falloff_m : tuple of 2 floats
        Ranges between which the detection probability falls linearly, m.
    noise_sigma_m : float
        Standard deviation of the position noise per axis, m; in the ``ideal`` profile it is
        ``[scenario] tracking_noise_m``.
    false_positives_per_s : float
        Rate of false detections over the field of view (the sector between the two ranges),
        per second; those falling where a wall or a person hides are dropped.
    latency_s : float
        A measurement taken at t is delivered at the first step at or after t + latency, s.
    tracker : TrackerConfig
        The tracker that turns detections into tracks (not used by the ideal sensor).
    """

    profile: SensorProfile = "ideal"
    fov_deg: float = 360.0
    min_range_m: float = 0.0
    max_range_m: float = math.inf
    occlusion: bool = False
    min_visible_fraction: float = 0.5
    detection_probability: float = 1.0
    detection_probability_far: float | None = None
    detection_falloff_m: tuple[float, float] = (5.0, 10.0)
    noise_sigma_m: float = 0.0
    false_positives_per_s: float = 0.0
    latency_s: float = 0.0
    tracker: TrackerConfig = TrackerConfig()

    def __post_init__(self) -> None:
        if self.profile not in SENSOR_PROFILES:
            raise ConfigError(
                f"sensor.profile must be one of {list(SENSOR_PROFILES)}, got {self.profile!r}"
            )
        if not 0.0 < self.fov_deg <= 360.0:
            raise ConfigError(f"sensor.fov_deg must be in (0, 360], got {self.fov_deg}")
        _non_negative(
            "sensor",
            min_range_m=self.min_range_m,
            noise_sigma_m=self.noise_sigma_m,
            false_positives_per_s=self.false_positives_per_s,
            latency_s=self.latency_s,
        )
        if not (self.max_range_m > self.min_range_m):  # inf allowed, NaN refused
            raise ConfigError(
                f"sensor.max_range_m must exceed sensor.min_range_m {self.min_range_m}, got "
                f"{self.max_range_m}"
            )
        if self.false_positives_per_s > 0.0 and not math.isfinite(self.max_range_m):
            raise ConfigError("sensor.false_positives_per_s needs a finite sensor.max_range_m")
        if not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(
                f"sensor.min_visible_fraction must be in (0, 1], got {self.min_visible_fraction}"
            )
        for key in ("detection_probability", "detection_probability_far"):
            value = getattr(self, key)
            if value is not None and not 0.0 <= value <= 1.0:
                raise ConfigError(f"sensor.{key} must be in [0, 1], got {value}")
        near, far = self.detection_falloff_m
        if not (math.isfinite(near) and math.isfinite(far) and 0.0 <= near < far):
            raise ConfigError(
                f"sensor.detection_falloff_m must be a range 0 <= near < far, got {near, far}"
            )

    @property
    def is_ideal(self) -> bool:
        """Everyone is detected at every step, at once: the old tracker's path applies."""
        far = self.detection_probability_far
        return (
            self.fov_deg == 360.0
            and self.min_range_m == 0.0
            and self.max_range_m == math.inf
            and not self.occlusion
            and self.detection_probability == 1.0
            and (far is None or far == 1.0)
            and self.false_positives_per_s == 0.0
            and self.latency_s == 0.0
        )


def sensor_profile(name: str, **changes: Any) -> SensorConfig:
    """A named sensor profile, with some fields changed.

    ``ideal`` is the defaults of :class:`SensorConfig`. The others, and the sources of their
    figures:

    ``lidar``
        Two 2D laser scanners, front and rear, as on a Clearpath Ridgeback: 360 deg; 0.1-10 m
        (Hokuyo UST-10LX: 0.06-10 m, +-40 mm); a leg/person detector's detection probability
        0.95 to 5 m falling to 0.7 at 10 m (DR-SPAAM, Jia et al. 2020: AP 0.71-0.85 at 0.3-0.5 m
        association on DROW and JRDB); sigma 0.05 m (the scanner's +-40 mm plus the detector's
        centre estimate); 0.1 false positives per second; 0.1 s latency (a 40 Hz scan and the
        detector's inference).
    ``rgbd``
        An ASUS Xtion-class RGB-D camera: 58 deg horizontal field of view over 0.8-3.5 m (the
        Xtion's data sheet); detection probability 0.9, sigma 0.1 m, 0.3 false positives per
        second and 0.15 s latency, after the SPENCER pipeline (Linder et al. 2016), whose
        RGB-D upper-body detector ran on such a camera in the paper's second lab experiment.

    Parameters
    ----------
    name : {"ideal", "lidar", "rgbd"}
        The profile.
    **changes
        Fields of :class:`SensorConfig` to change (validated).

    Raises
    ------
    ConfigError
        For an unknown profile, an unknown field or a bad value.
    """
    profiles: dict[str, dict[str, Any]] = {
        "ideal": {},
        "lidar": {
            "fov_deg": 360.0,
            "min_range_m": 0.1,
            "max_range_m": 10.0,
            "occlusion": True,
            "detection_probability": 0.95,
            "detection_probability_far": 0.7,
            "detection_falloff_m": (5.0, 10.0),
            "noise_sigma_m": 0.05,
            "false_positives_per_s": 0.1,
            "latency_s": 0.1,
        },
        "rgbd": {
            "fov_deg": 58.0,
            "min_range_m": 0.8,
            "max_range_m": 3.5,
            "occlusion": True,
            "detection_probability": 0.9,
            "noise_sigma_m": 0.1,
            "false_positives_per_s": 0.3,
            "latency_s": 0.15,
        },
    }
    if name not in profiles:
        raise ConfigError(f"sensor.profile must be one of {list(SENSOR_PROFILES)}, got {name!r}")
    known = {f.name for f in dataclasses.fields(SensorConfig)} - {"profile"}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ConfigError(
            f"unknown sensor key {unknown[0]!r} (known keys: {', '.join(sorted(known))})"
        )
    return SensorConfig(profile=name, **{**profiles[name], **changes})  # type: ignore[arg-type]


ConfigT = TypeVar("ConfigT")


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value: Any, tp: Any, key: str, where: str) -> Any:
    """Check ``value`` against the annotation ``tp`` and convert lists to tuples."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in args:
            if option is type(None):
                continue
            try:
                return _convert(value, option, key, where)
            except ConfigError as error:
                errors.append(str(error))
        raise ConfigError(
            f"{where}: key {key!r}: expected {' or '.join(_type_name(a) for a in args)}, "
            f"got {type(value).__name__} {value!r}"
        )
    if origin is Literal:
        if value not in args:
            raise ConfigError(f"{where}: key {key!r}: expected one of {list(args)}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(
                f"{where}: key {key!r}: expected a list, got {type(value).__name__} {value!r}"
            )
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]", where) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(
                f"{where}: key {key!r}: expected a list of {len(args)} values, got {len(value)}"
            )
        pairs = enumerate(zip(value, args, strict=True))
        return tuple(_convert(v, a, f"{key}[{i}]", where) for i, (v, a) in pairs)
    if tp is PlannerTables:  # keyed by planner names, which are no field names
        return PlannerTables.from_table(value, key, where)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, Mapping):
            raise ConfigError(
                f"{where}: key {key!r}: expected a table, got {type(value).__name__} {value!r}"
            )
        return _build(tp, value, where, prefix=f"{key}.")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(
                f"{where}: key {key!r}: expected a number, got {type(value).__name__} {value!r}"
            )
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(
                f"{where}: key {key!r}: expected an integer, got {type(value).__name__} {value!r}"
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(
                f"{where}: key {key!r}: expected true or false, got {type(value).__name__} "
                f"{value!r}"
            )
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(
                f"{where}: key {key!r}: expected a string, got {type(value).__name__} {value!r}"
            )
        return value
    if tp is Any:
        return value
    raise TypeError(f"unsupported annotation {tp!r} for key {key!r}")  # a bug, not bad input


def _build(cls: type[ConfigT], mapping: Mapping[str, Any], where: str, prefix: str = "") -> ConfigT:
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [k for k in mapping if k not in fields]
    if unknown:
        known = ", ".join(sorted(fields))
        raise ConfigError(f"{where}: unknown key '{prefix}{unknown[0]}' (known keys: {known})")
    kwargs = {
        name: _convert(value, hints[name], f"{prefix}{name}", where)
        for name, value in mapping.items()
    }
    try:
        return cls(**kwargs)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None
    except InterpnavError as error:
        raise ConfigError(f"{where}: {error}") from None


def from_mapping(
    cls: type[ConfigT], mapping: Mapping[str, Any], *, source: str = "<config>"
) -> ConfigT:
    """Build the dataclass ``cls`` from a nested mapping.

    Parameters
    ----------
    cls : dataclass type
        The configuration class to build.
    mapping : mapping
        Keys are field names; nested dataclass fields take nested tables.
    source : str
        Where the mapping came from (a file name), for error messages.

    Raises
    ------
    ConfigError
        For an unknown key, a value of the wrong type or out of range.
    """
    return _build(cls, mapping, source)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, with a :class:`ConfigError` naming the file and line when malformed."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a TOML file") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot be read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None


def load_toml(cls: type[ConfigT], path: str | Path) -> ConfigT:
    """Load the dataclass ``cls`` from a TOML file; see :func:`from_mapping`."""
    return from_mapping(cls, read_toml(path), source=str(path))


def replace(config: ConfigT, **changes: Any) -> ConfigT:
    """A copy of a frozen configuration with some fields changed (validated again)."""
    return dataclasses.replace(config, **changes)  # type: ignore[type-var]


def sensor_from_tables(
    sensor: Mapping[str, Any] | None,
    scenario: Mapping[str, Any] | None = None,
    *,
    source: str = "<config>",
) -> SensorConfig:
    """The sensor of a scenario file: its ``[sensor]`` table over the named profile.

    ``profile`` (default ``"ideal"``) picks :func:`sensor_profile`; every other key of the
    table overrides one of its fields, and a ``[sensor.tracker]`` table some of its tracker's.
    ``[scenario] tracking_noise_m`` is the ``ideal`` profile's noise: giving it beside
    ``[sensor] noise_sigma_m`` under that profile is an error, and so is a nonzero one under
    another profile (whose noise is ``noise_sigma_m``; 0, the default a resolved scenario file
    writes, says nothing there). :func:`sensor_table` writes the table back.

    Parameters
    ----------
    sensor : mapping or None
        The ``[sensor]`` table, or ``None`` when the file has none.
    scenario : mapping or None
        The ``[scenario]`` table (only its ``tracking_noise_m`` is read).
    source : str
        The file, for error messages.

    Returns
    -------
    SensorConfig

    Raises
    ------
    ConfigError
        One line naming the file and the key: an unknown key or profile, a wrong type, a bad
        value, or the noise given twice.
    """
    table = dict(sensor or {})
    profile = table.get("profile", "ideal")
    if not isinstance(profile, str) or profile not in SENSOR_PROFILES:
        raise ConfigError(
            f"{source}: key 'sensor.profile': expected one of {list(SENSOR_PROFILES)}, "
            f"got {profile!r}"
        )
    noise_key = "scenario.tracking_noise_m"
    if scenario is not None and "tracking_noise_m" in scenario:
        noise = _convert(scenario["tracking_noise_m"], float, noise_key, source)
        if profile == "ideal":
            if "noise_sigma_m" in table:
                raise ConfigError(
                    f"{source}: '{noise_key}' and 'sensor.noise_sigma_m' both give the ideal "
                    "sensor's noise; keep one"
                )
            table["noise_sigma_m"] = noise
        elif noise != 0.0:
            raise ConfigError(
                f"{source}: '{noise_key}' is the ideal sensor's noise; under profile "
                f"{profile!r} give 'sensor.noise_sigma_m'"
            )
    base = sensor_profile(profile)
    tracker = table.pop("tracker", {})
    if not isinstance(tracker, Mapping):
        raise ConfigError(
            f"{source}: key 'sensor.tracker': expected a table, got {type(tracker).__name__} "
            f"{tracker!r}"
        )
    hints = typing.get_type_hints(SensorConfig)
    unknown = [key for key in table if key not in hints]
    if unknown:
        raise ConfigError(
            f"{source}: unknown key 'sensor.{unknown[0]}' (known keys: {', '.join(sorted(hints))})"
        )
    # Only the keys given are converted: the profile's own values are valid already.
    changes = {
        key: _convert(value, hints[key], f"sensor.{key}", source) for key, value in table.items()
    }
    changes["tracker"] = _build(
        TrackerConfig, {**dataclasses.asdict(base.tracker), **tracker}, source, "sensor.tracker."
    )
    try:
        return dataclasses.replace(base, **changes)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None


def sensor_table(config: SensorConfig) -> dict[str, Any]:
    """The ``[sensor]`` table that :func:`sensor_from_tables` reads back as ``config``.

    The profile and the fields that differ from it (``tracker`` a nested table of its own
    differing fields). Under the ``ideal`` profile the noise is left out: a scenario file
    carries it as ``[scenario] tracking_noise_m``. TOML has no null, so a
    ``detection_probability_far`` of ``None`` under a profile with a falloff is written as
    ``detection_probability``, which detects alike.

    Parameters
    ----------
    config : SensorConfig
        The sensor.

    Returns
    -------
    dict
        Plain TOML values (lists for tuples).
    """
    base = sensor_profile(config.profile)
    table: dict[str, Any] = {"profile": config.profile}
    for f in dataclasses.fields(SensorConfig):
        value = getattr(config, f.name)
        if f.name in ("profile", "tracker") or value == getattr(base, f.name):
            continue
        if f.name == "noise_sigma_m" and config.profile == "ideal":
            continue
        if value is None:  # only detection_probability_far can be
            value = config.detection_probability
        table[f.name] = list(value) if isinstance(value, tuple) else value
    tracker = {
        f.name: getattr(config.tracker, f.name)
        for f in dataclasses.fields(TrackerConfig)
        if getattr(config.tracker, f.name) != getattr(base.tracker, f.name)
    }
    if tracker:
        table["tracker"] = tracker
    return table


__all__ = [
    "CLEARANCE_MARGIN_M",
    "PLANNER_PARAMS",
    "SENSOR_PROFILES",
    "ConfigError",
    "DatasetConfig",
    "HumanConfig",
    "LibraryConfig",
    "MonitorConfig",
    "MonitoredParams",
    "OracleParams",
    "PlannerConfig",
    "PlannerParams",
    "PlannerTables",
    "RecedingParams",
    "RobotConfig",
    "SensorConfig",
    "SensorProfile",
    "TrackerConfig",
    "TreeRecedingParams",
    "WorldConfig",
    "from_mapping",
    "load_toml",
    "read_toml",
    "replace",
    "sensor_from_tables",
    "sensor_profile",
    "sensor_table",
]
