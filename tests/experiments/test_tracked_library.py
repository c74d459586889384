"""The training library seen through a sensor and its tracker (issue 32, item 6)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from interpnav.config import (
    DatasetConfig,
    HumanConfig,
    LibraryConfig,
    WorldConfig,
    replace,
    sensor_profile,
)
from interpnav.library import builtin
from interpnav.library.generator import (
    TRACK_MATCH_M,
    EncounterPlan,
    generate_library,
    plan_encounters,
    run_encounter,
)
from interpnav.types import ATTRIBUTE_INDEX, InterpnavError, SampleBatch

SMALL = DatasetConfig(runs_per_command=1, encounter_duration_s=12.0)
WORLD = replace(WorldConfig(), delta_th_m=1.5)


def _plans() -> list[EncounterPlan]:
    return plan_encounters(SMALL, np.random.default_rng(3))[::3]


def _same(a: SampleBatch, b: SampleBatch) -> None:
    for column in ("attributes", "interfering", "run_id", "human_id", "time", "seed"):
        np.testing.assert_array_equal(getattr(a, column), getattr(b, column))


def test_the_ideal_sensor_gives_the_true_library_bit_for_bit() -> None:
    for plan in _plans()[:4]:
        truth = run_encounter(plan, SMALL, WORLD, HumanConfig(), generator_seed=0)
        ideal = run_encounter(
            plan, SMALL, WORLD, HumanConfig(), generator_seed=0, sensor=sensor_profile("ideal")
        )
        _same(truth, ideal)


def test_tracked_samples_are_the_tracks_of_true_people_labelled_by_them() -> None:
    lidar = sensor_profile("lidar")
    compared = 0
    fewer = 0
    for plan in _plans():
        truth = run_encounter(plan, SMALL, WORLD, HumanConfig(), generator_seed=0)
        seen = run_encounter(plan, SMALL, WORLD, HumanConfig(), generator_seed=0, sensor=lidar)
        fewer += len(truth) - len(seen)
        # The robot holds its lane and the people walk as they do without a sensor: the same
        # person at the same moment has the same label, and the track is near them.
        index = {
            (int(h), round(float(t), 6)): k
            for k, (h, t) in enumerate(zip(truth.human_id, truth.time, strict=True))
        }
        dxdy = [ATTRIBUTE_INDEX["dx"], ATTRIBUTE_INDEX["dy"]]
        for k in range(len(seen)):
            key = (int(seen.human_id[k]), round(float(seen.time[k]), 6))
            if key not in index:
                continue  # in range by the track's estimate, not by the truth
            j = index[key]
            assert seen.interfering[k] == truth.interfering[j]
            gap = seen.attributes[k, dxdy] - truth.attributes[j, dxdy]
            # Matched within TRACK_MATCH_M now; the track is a frame (0.1 s) old.
            assert float(np.hypot(*gap)) <= TRACK_MATCH_M + 0.2
            compared += 1
        # Tracks are estimates: the attributes are not the true ones.
        assert len(seen) == 0 or not np.array_equal(seen.attributes, truth.attributes[: len(seen)])
    assert compared > 500
    # A track is confirmed only after some hits: the first moments of each person are missing.
    assert fewer > 0


def test_same_seed_same_tracked_library_whatever_the_jobs() -> None:
    lidar = sensor_profile("lidar")
    config = replace(SMALL, runs_per_command=1, encounter_duration_s=6.0)
    one = generate_library(config, seed=4, jobs=1, world_config=WORLD, sensor=lidar)
    again = generate_library(config, seed=4, jobs=2, world_config=WORLD, sensor=lidar)
    assert len(one) > 0
    _same(one, again)


def test_a_sensor_library_of_the_counterfactual_kind_is_refused() -> None:
    with pytest.raises(InterpnavError, match="paper's library"):
        generate_library(
            replace(SMALL, counterfactual=True), world_config=WORLD, sensor=sensor_profile("lidar")
        )
    with pytest.raises(InterpnavError, match="ideal"):
        builtin.tracked_library(1.5, sensor_profile("ideal"))


def test_the_tracked_library_is_cached_by_its_sensor(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("INTERPNAV_CACHE", str(tmp_path))
    real = builtin.builtin_library_config

    def tiny(delta_th_m: float) -> LibraryConfig:
        config = real(delta_th_m)
        return replace(
            config, dataset=replace(config.dataset, runs_per_command=1, encounter_duration_s=3.0)
        )

    monkeypatch.setattr(builtin, "builtin_library_config", tiny)
    lidar = sensor_profile("lidar")
    built: list[str] = []
    first = builtin.tracked_library(1.5, lidar, on_rebuild=built.append)
    second = builtin.tracked_library(1.5, lidar, on_rebuild=built.append)
    assert len(built) == 1
    assert first.path == second.path and first.path.name.startswith("library-lidar-dth1.5-")
    assert first.metadata.generator_config["sensor"]["profile"] == "lidar"
    assert builtin.tracked_library_path(1.5, sensor_profile("rgbd")) != first.path
    assert builtin.tracked_library_path(1.5, replace(lidar, noise_sigma_m=0.1)) != first.path
