"""The built-in training libraries, generated once into the cache.

One open-space library per ``delta_th`` (:func:`builtin_library`), and one library per map
scenario generated in its own map (:func:`map_library`, :mod:`interpnav.library.in_map`).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Final

from interpnav.config import LibraryConfig, SensorConfig, WorldConfig, replace
from interpnav.io import Dataset, default_cache_dir, load_or_create
from interpnav.io.dataset import SCHEMA_VERSION, DatasetMetadata
from interpnav.library.generator import build_dataset, generator_recipe, library_kind_of
from interpnav.library.in_map import MapSite, generate_map_library
from interpnav.types import InterpnavError, SampleBatch

if TYPE_CHECKING:
    from interpnav.scenarios.scenario import Scenario

__all__ = [
    "LIBRARY_REVISION",
    "LIBRARY_SEED",
    "MAP_LIBRARY_REVISION",
    "build_map_dataset",
    "builtin_library",
    "builtin_library_config",
    "library_path",
    "map_library",
    "map_library_config",
    "map_library_path",
    "map_site",
    "tracked_library",
    "tracked_library_path",
]

#: Seed of the built-in libraries.
LIBRARY_SEED: Final[int] = 0
#: Bump when the generator's output changes in a way its configuration does not show (a
#: change of the simulation, the labels or the attributes), so that cached libraries made by
#: older code are rebuilt.
LIBRARY_REVISION: Final[int] = 1
#: As :data:`LIBRARY_REVISION`, for the map libraries.
MAP_LIBRARY_REVISION: Final[int] = 1


def _jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def builtin_library_config(delta_th_m: float) -> LibraryConfig:
    """The configuration of the built-in library for a threshold: the defaults but ``delta_th``."""
    return LibraryConfig(world=replace(WorldConfig(), delta_th_m=delta_th_m))


def library_path(delta_th_m: float) -> Path:
    """Where the built-in library for ``delta_th_m`` is cached.

    ``<cache>/datasets/library-dth<delta_th>-<digest>-v<schema>``, the digest being that of the
    generator's configuration, seed and :data:`LIBRARY_REVISION`: a library cached by code
    that generated it differently is never mistaken for the current one (it is rebuilt).
    """
    text = f"{delta_th_m:g}"
    if "." not in text and "e" not in text:
        text += ".0"
    recipe = {
        "revision": LIBRARY_REVISION,
        "seed": LIBRARY_SEED,
        "config": generator_recipe(builtin_library_config(delta_th_m)),
    }
    digest = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:12]
    return default_cache_dir() / "datasets" / f"library-dth{text}-{digest}-v{SCHEMA_VERSION}"


def builtin_library(
    delta_th_m: float, *, on_rebuild: Callable[[str], None] | None = None
) -> Dataset:
    """The built-in library for ``delta_th_m``: from the cache, or generated into it.

    Parameters
    ----------
    delta_th_m : float
        The interference threshold the labels are computed with, m.
    on_rebuild : callable, optional
        Told in one line why the cache is being (re)built (missing, corrupt, ...).
    """
    config = builtin_library_config(delta_th_m)
    jobs = _jobs()
    return load_or_create(
        library_path(delta_th_m),
        lambda: build_dataset(config, seed=LIBRARY_SEED, jobs=jobs),
        expect_delta_th_m=delta_th_m,
        expect_grid=config.dataset.grid,
        on_rebuild=on_rebuild,
    )


# ------------------------------------------------------------------------------ map libraries


def map_site(scenario: Scenario) -> MapSite:
    """The scenario's map and the robot's route through it, as its planners are given them.

    The route is :func:`interpnav.runner.planner_context`'s: the shortest one keeping
    ``ROUTE_MARGIN_M`` beyond the robot's radius, or the tightest where a passage is narrower.

    Raises
    ------
    InterpnavError
        The scenario has no obstacles.
    """
    from interpnav.planners.registry import ROUTE_MARGIN_M
    from interpnav.scenarios.scenario import ScenarioError

    obstacles = scenario.map
    if obstacles.is_empty:
        raise InterpnavError(f"{scenario.source}: a map library needs a scenario with obstacles")
    try:
        route = scenario.robot_route(ROUTE_MARGIN_M)
    except ScenarioError:
        route = scenario.robot_route(0.0)
    return MapSite(name=scenario.name, obstacles=obstacles, route=route)


def _one_table(scenarios: Sequence[Scenario]) -> Scenario:
    """The first scenario, after checking that all share ``delta_th`` and the training grid."""
    if not scenarios:
        raise InterpnavError("a map library needs at least one scenario")
    first = scenarios[0]
    for other in scenarios[1:]:
        if other.delta_th_m != first.delta_th_m or other.grid != first.grid:
            raise InterpnavError(
                f"{other.source}: a map library's scenarios must share delta_th and the "
                f"training grid ({first.source} has delta_th {first.delta_th_m:g} m)"
            )
    return first


def map_library_config(scenarios: Sequence[Scenario]) -> LibraryConfig:
    """The generator configuration of the map library of ``scenarios``.

    The open-space library's encounters (velocity and lane sets, encounters per command,
    duration, label horizon) in the first scenario's world (``delta_th``, sensing range,
    ``dt``), with its walkers' forces and its robot and planner (radius, turn limits,
    look-ahead of the lane following).
    """
    first = _one_table(scenarios)
    config = first.config
    defaults = builtin_library_config(first.delta_th_m)
    return LibraryConfig(
        dataset=replace(
            defaults.dataset,
            velocities_mps=first.grid.velocities,
            lanes_m=first.grid.lanes,
        ),
        world=replace(config.world, delta_th_m=first.delta_th_m),
        humans=config.humans,
        robot=config.robot,
        planner=config.planner,
    )


def _site_recipe(scenario: Scenario, site: MapSite) -> dict[str, object]:
    """What decides a site's encounters: its map, route and the tables that draw its people."""
    config = scenario.config
    return {
        "name": scenario.name,
        "obstacles": [list(map(list, o.polygon)) for o in config.obstacles],
        "route": site.route.waypoints.tolist(),
        "people": [asdict(p) for p in config.people],
        "crowd": asdict(config.crowd),
        "map_crowd": [asdict(g) for g in config.map_crowd],
        "scenario": asdict(config.scenario),
    }


def _map_recipe(scenarios: Sequence[Scenario]) -> dict[str, object]:
    config = map_library_config(scenarios)
    recipe: dict[str, object] = {
        "kind": "map",
        "sites": [_site_recipe(s, map_site(s)) for s in scenarios],
    }
    recipe.update(asdict(config))
    return recipe


def map_library_path(scenarios: Sequence[Scenario]) -> Path:
    """Where the map library of ``scenarios`` is cached.

    ``<cache>/datasets/maplib-<names>-dth<delta_th>-<digest>-v<schema>``, the digest that of
    the generator's configuration, every site's map, route and people tables, the seed and
    :data:`MAP_LIBRARY_REVISION`: a library of another map or crowd is never mistaken for it.
    """
    first = _one_table(scenarios)
    recipe = {"revision": MAP_LIBRARY_REVISION, "seed": LIBRARY_SEED, **_map_recipe(scenarios)}
    digest = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:12]
    names = "+".join(s.name for s in scenarios)
    return (
        default_cache_dir()
        / "datasets"
        / f"maplib-{names}-dth{first.delta_th_m:g}-{digest}-v{SCHEMA_VERSION}"
    )


def build_map_dataset(
    scenarios: Sequence[Scenario],
    *,
    seed: int = LIBRARY_SEED,
    jobs: int = 1,
    progress: bool | None = None,
) -> tuple[SampleBatch, DatasetMetadata]:
    """Generate the map library of ``scenarios`` and its dataset metadata.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Map scenarios sharing ``delta_th`` and the training grid; each is a site whose people
        are its own crowd for a seed (:meth:`~interpnav.scenarios.Scenario.people`).
    seed : int
        The generator seed.
    jobs : int
        Parallel worker processes.
    progress : bool or None
        Progress bar; ``None``: only on a terminal.
    """
    config = map_library_config(scenarios)
    sites = [map_site(s) for s in scenarios]
    samples = generate_map_library(
        config,
        sites,
        lambda index, people_seed: scenarios[index].people(people_seed),
        seed=seed,
        jobs=jobs,
        progress=progress,
    )
    metadata = DatasetMetadata(
        delta_th_m=config.world.delta_th_m,
        velocities_mps=config.dataset.velocities_mps,
        lanes_m=config.dataset.lanes_m,
        generator_config=_map_recipe(scenarios),
        generator_seed=seed,
        library_kind=library_kind_of(config),
    )
    return samples, metadata


def map_library(
    scenarios: Sequence[Scenario], *, on_rebuild: Callable[[str], None] | None = None
) -> Dataset:
    """The map library of ``scenarios``: from the cache, or generated into it.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The map scenarios whose maps and crowds the encounters happen in.
    on_rebuild : callable, optional
        Told in one line why the cache is being (re)built.
    """
    config = map_library_config(scenarios)
    jobs = _jobs()
    return load_or_create(
        map_library_path(scenarios),
        lambda: build_map_dataset(scenarios, seed=LIBRARY_SEED, jobs=jobs),
        expect_delta_th_m=config.world.delta_th_m,
        expect_grid=config.dataset.grid,
        on_rebuild=on_rebuild,
    )


# -------------------------------------------------------------------------- tracked libraries


def tracked_library_path(delta_th_m: float, sensor: SensorConfig) -> Path:
    """Where the built-in library seen through ``sensor`` is cached.

    ``<cache>/datasets/library-<profile>-dth<delta_th>-<digest>-v<schema>``, the digest that of
    the generator's configuration, the whole sensor configuration (its tracker included), the
    seed and :data:`LIBRARY_REVISION`.
    """
    recipe = {
        "revision": LIBRARY_REVISION,
        "seed": LIBRARY_SEED,
        "config": generator_recipe(builtin_library_config(delta_th_m)),
        "sensor": asdict(sensor),
    }
    digest = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:12]
    return (
        default_cache_dir()
        / "datasets"
        / f"library-{sensor.profile}-dth{delta_th_m:g}-{digest}-v{SCHEMA_VERSION}"
    )


def tracked_library(
    delta_th_m: float,
    sensor: SensorConfig,
    *,
    on_rebuild: Callable[[str], None] | None = None,
) -> Dataset:
    """The built-in library's encounters seen through ``sensor``: from the cache, or generated.

    The same encounters as :func:`builtin_library`'s (the same seed and configuration), their
    samples the tracks the planner would be given under ``sensor``, each labelled by the true
    person it follows (:func:`interpnav.library.generator.run_encounter`).

    Parameters
    ----------
    delta_th_m : float
        The interference threshold the labels are computed with, m.
    sensor : SensorConfig
        A non-ideal sensor (``lidar``, ``rgbd`` or a variant).
    on_rebuild : callable, optional
        Told in one line why the cache is being (re)built.

    Raises
    ------
    InterpnavError
        ``sensor`` is ideal (the built-in library is that one).
    """
    if sensor.is_ideal:
        raise InterpnavError("an ideal sensor sees the true people: use builtin_library")
    config = builtin_library_config(delta_th_m)
    jobs = _jobs()
    return load_or_create(
        tracked_library_path(delta_th_m, sensor),
        lambda: build_dataset(config, seed=LIBRARY_SEED, jobs=jobs, sensor=sensor),
        expect_delta_th_m=delta_th_m,
        expect_grid=config.dataset.grid,
        on_rebuild=on_rebuild,
    )
