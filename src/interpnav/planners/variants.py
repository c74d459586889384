"""The closed-loop ablation of the planners: one named variant per change, same seeds.

``benchmarks/planner_ablation.py`` runs these on a crowd scenario through
:func:`~interpnav.bench.run_benchmark`, so every variant faces the same crowds as the
benchmark's planners. A variant's name says what changes against the planner it ablates;
:data:`VARIANTS` documents each. The registry (:data:`interpnav.planners.registry.ABLATIONS`)
makes each row an entry built by its base's factory, so a row's options pass the planner's
own constructor and its checks; this module is the table only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["VARIANTS", "Variant"]


@dataclass(frozen=True)
class Variant:
    """One row of the ablation.

    Parameters
    ----------
    base : str
        ``cv-mpc``, ``oracle-visible``, ``dt-rh`` or a planner of the benchmark.
    what : str
        What the row changes, in a sentence.
    grid : {"fine", "narrow", "one-retreat", "forward", "ladder", "capped", "training"}
        The candidate set (see :class:`~interpnav.planners.registry.RolloutFactory`): the
        fine set (7 speeds with a stop and two retreats, 21 half-metre lanes) by default.
    options : dict
        Keyword arguments of the planner.
    decision_every_steps : int or None
        Re-planning period in control steps (None: the scenario's).
    """

    base: str
    what: str
    grid: str = "fine"
    options: dict[str, Any] = field(default_factory=dict)
    decision_every_steps: int | None = None


#: What a row changes, where the same change is a row of several planners.
_ARC = "a unicycle turns round for a retreat on the pursuit arc at |v|, not on the spot"
_NARROW = "lanes -3..3 m (not -5..5 m)"
_ONE_RETREAT = (
    "lanes -3..3 m and one retreat, at the nominal speed (the design before the wide set)"
)
_FORWARD = "lanes -3..3 m, no retreat: forward candidates only (the design before the retreat)"
_CAPPED = "lanes -3..3 m, speeds no faster than nominal (0..0.6 m/s)"


#: Every ablation row by name. The rows of options that lost or tied (breach-time ranking,
#: clearance growth and discount, hysteresis, contingency clearances, the stopping margin) left
#: with their code; ``benchmarks/results/planner-ablation/README.md`` keeps their results,
#: commands and the commit that had them.
VARIANTS: dict[str, Variant] = {
    "dt-whatif/robot-query": Variant(
        "dt-whatif",
        "asks with the robot's state, never the ghost's",
        options={"ghost_query": False},
    ),
    "dt-whatif/direct": Variant(
        "dt-whatif",
        "follows the target lane directly instead of pursuing a ghost",
        options={"ghost_query": False, "pursuit": False},
    ),
    "dt-whatif/direct-return0": Variant(
        "dt-whatif",
        "as direct, and returns to nominal on the first clear prediction",
        options={"ghost_query": False, "pursuit": False, "return_after_clear_s": 0.0},
    ),
    "cv-mpc": Variant(
        "cv-mpc", "constant velocity, fine candidates (two retreats, lanes -5..5 m), 4 s, 10 Hz"
    ),
    "cv-mpc/grid": Variant("cv-mpc", "cv-mpc on the training grid plus a stop", grid="training"),
    "cv-mpc/5hz": Variant("cv-mpc", "cv-mpc re-planned at 5 Hz", decision_every_steps=2),
    "cv-mpc/8s": Variant("cv-mpc", "cv-mpc with an 8 s horizon", options={"horizon_s": 8.0}),
    "cv-mpc/3s": Variant("cv-mpc", "cv-mpc with a 3 s horizon", options={"horizon_s": 3.0}),
    "cv-mpc/2s": Variant("cv-mpc", "cv-mpc with a 2 s horizon", options={"horizon_s": 2.0}),
    "cv-mpc/nominal": Variant(
        "cv-mpc",
        "effort also counts the speed's distance from nominal",
        options={"pull_nominal": True},
    ),
    "cv-mpc/evade": Variant(
        "cv-mpc",
        "safety layer: away from anyone within contact + 0.5 m",
        options={"evade_within_m": 1.15},
    ),
    "dt-rh/nominal": Variant(
        "dt-rh",
        "effort also counts the speed's distance from nominal",
        options={"pull_nominal": True},
    ),
    "dt-rh/evade": Variant(
        "dt-rh",
        "safety layer: away from anyone within contact + 0.5 m",
        options={"evade_within_m": 1.15},
    ),
    "cv-mpc/contact": Variant(
        "cv-mpc",
        "safety ranks the time of the first predicted contact first",
        options={"contact_m": 0.65},
    ),
    "dt-rh/contact": Variant(
        "dt-rh",
        "safety ranks the time of the first predicted contact first",
        options={"contact_m": 0.65},
    ),
    "dt-rh/rest-at-contact": Variant(
        "dt-rh",
        "the fallback at rest at every contact it predicts within its stop (on in a map)",
        options={"rest_at_contact": True},
    ),
    "dt-rh/walls-hide-only": Variant(
        "dt-rh",
        "the passive-safety limit from walls and untracked bodies only (a probe)",
        options={"passive_people_hide": False},
    ),
    "dt-rh/no-rest-at-contact": Variant(
        "dt-rh",
        "the fallback by clearance alone, also in a map",
        options={"rest_at_contact": False},
    ),
    "dt-rh/no-bend-outside": Variant(
        "dt-rh",
        "no lane kept near a bend (before H11b: the route's own lane round a blind corner)",
        options={"bend_outside_passage_m": None},
    ),
    "cv-mpc/bend-outside": Variant(
        "cv-mpc",
        "near a bend of a passage under 5 m wide, the bend's outside first (dt-rh's H11b)",
        options={"bend_outside_passage_m": 5.0},
    ),
    "cv-mpc/rest-at-contact": Variant(
        "cv-mpc",
        "the fallback at rest at every contact it predicts within its stop",
        options={"rest_at_contact_m": 0.65},
    ),
    "oracle-visible": Variant("oracle-visible", "true futures of the people in range"),
    "dt-rh": Variant(
        "dt-rh",
        "trees and the clearance check judge, fine candidates (two retreats, lanes -5..5 m)"
        " and a unicycle turning round on the spot for a retreat",
    ),
    "dt-rh/trees": Variant("dt-rh", "the trees judge alone", options={"judge": "trees"}),
    "dt-rh/trees-grid": Variant(
        "dt-rh", "the trees judge alone, training grid", grid="training", options={"judge": "trees"}
    ),
    "dt-rh/now": Variant(
        "dt-rh",
        "trees judge the command at the decision time (teleport)",
        options={"judge_after_s": 0.0},
    ),
    "dt-rh/settled": Variant(
        "dt-rh",
        "trees judge once the lane is held, up to the 4 s horizon (not 2 s)",
        options={"judge_after_s": 4.0},
    ),
    "dt-rh/grid": Variant("dt-rh", "dt-rh on the training grid plus a stop", grid="training"),
    "dt-rh/capped": Variant("dt-rh", _CAPPED, grid="capped"),
    "cv-mpc/capped": Variant("cv-mpc", _CAPPED, grid="capped"),
    "dt-rh/forward": Variant(
        "dt-rh",
        _FORWARD,
        grid="forward",
    ),
    "cv-mpc/forward": Variant(
        "cv-mpc",
        _FORWARD,
        grid="forward",
    ),
    "dt-rh/yield": Variant(
        "dt-rh",
        "among equally safe candidates, the closest to the nominal command before progress",
        options={"progress_first": False, "pull_nominal": True},
    ),
    "cv-mpc/yield": Variant(
        "cv-mpc",
        "among equally safe candidates, the closest to the nominal command before progress",
        options={"progress_first": False, "pull_nominal": True},
    ),
    "dt-rh/2s": Variant(
        "dt-rh",
        "a 2 s horizon (the trees judge at 1 s)",
        options={"horizon_s": 2.0, "judge_after_s": 1.0},
    ),
    "dt-rh/3s": Variant("dt-rh", "a 3 s horizon", options={"horizon_s": 3.0}),
    "dt-rh/narrow": Variant("dt-rh", _NARROW, grid="narrow"),
    "cv-mpc/narrow": Variant("cv-mpc", _NARROW, grid="narrow"),
    "dt-rh/one-retreat": Variant(
        "dt-rh",
        _ONE_RETREAT,
        grid="one-retreat",
    ),
    "dt-rh/ladder": Variant(
        "dt-rh",
        "lanes -3..3 m and a retreat at every forward speed 0.2..1.2 m/s",
        grid="ladder",
    ),
    "cv-mpc/one-retreat": Variant(
        "cv-mpc",
        _ONE_RETREAT,
        grid="one-retreat",
    ),
    "oracle-visible/one-retreat": Variant(
        "oracle-visible",
        _ONE_RETREAT,
        grid="one-retreat",
    ),
    "oracle-visible/narrow": Variant("oracle-visible", _NARROW, grid="narrow"),
    "dt-rh/margin0.5": Variant(
        "dt-rh",
        "0.5 m of clearance demanded beyond delta_th (not 0.2 m)",
        options={"margin_m": 0.5},
    ),
    "dt-rh/arc": Variant("dt-rh", _ARC, options={"spot_turn_retreat": False}),
    "cv-mpc/arc": Variant("cv-mpc", _ARC, options={"spot_turn_retreat": False}),
    "oracle-visible/arc": Variant("oracle-visible", _ARC, options={"spot_turn_retreat": False}),
    "dt-rh/questions80": Variant(
        "dt-rh",
        "up to 80 tree questions per decision (not 40)",
        options={"max_questions": 80},
    ),
    "dt-rh/passive-safety": Variant(
        "dt-rh",
        "the speed limit from what the robot cannot see on, whatever the sensor (under the "
        "ideal sensor nothing is hidden)",
        options={"passive_safety": True},
    ),
    "dt-rh/no-passive-safety": Variant(
        "dt-rh",
        "no speed limit from what the robot cannot see, whatever the sensor",
        options={"passive_safety": False},
    ),
    "dt-rh/margin0": Variant(
        "dt-rh",
        "no clearance demanded beyond delta_th (not 0.2 m)",
        options={"margin_m": 0.0},
    ),
}
