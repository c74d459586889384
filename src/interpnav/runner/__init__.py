"""The episode runner: one loop from a scenario, a planner and a seed to a run record.

:func:`run_episode` is shared by ``interpnav run``, every benchmark trial and (through
:func:`start_episode`) the Gymnasium environment; :func:`planner_context` is the one place a
scenario becomes what a planner may know. :class:`Navigator` is the streaming form of the
same loop for a real robot (and ``interpnav replay``): both make their decisions through
:class:`DecisionStepper`.
"""

from interpnav.runner.episode import (
    DatasetTraining,
    DecisionStep,
    DecisionStepper,
    EpisodeStart,
    LearningMode,
    decision_record,
    episode_route,
    make_planner,
    planner_context,
    planner_correction,
    run_episode,
    scenario_dataset,
    start_episode,
)
from interpnav.runner.map_record import nearest_obstacle_record
from interpnav.runner.navigator import Navigator, NavigatorError, NavigatorStep

__all__ = [
    "DatasetTraining",
    "DecisionStep",
    "DecisionStepper",
    "EpisodeStart",
    "LearningMode",
    "Navigator",
    "NavigatorError",
    "NavigatorStep",
    "decision_record",
    "episode_route",
    "make_planner",
    "nearest_obstacle_record",
    "planner_context",
    "planner_correction",
    "run_episode",
    "scenario_dataset",
    "start_episode",
]
