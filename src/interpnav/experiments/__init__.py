"""Experiments: the training library, runs of scenarios with planners, and benchmarks."""

from interpnav.experiments.library import (
    EncounterPlan,
    build_dataset,
    generate_library,
    label_interfering,
    plan_encounters,
    run_encounter,
)

__all__ = [
    "EncounterPlan",
    "build_dataset",
    "generate_library",
    "label_interfering",
    "plan_encounters",
    "run_encounter",
]
