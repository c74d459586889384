"""What a dataset holds, in numbers and as a text table (``interpnav dataset info PATH``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interpnav.io.dataset import GRID_TOLERANCE, RUNTIME_SOURCES, SCHEMA_VERSION, Dataset
from interpnav.types import ATTRIBUTE_INDEX, ATTRIBUTE_NAMES, ATTRIBUTE_UNITS


@dataclass(frozen=True)
class CommandBalance:
    """Class balance of the samples taken at one (velocity, lane) of the grid.

    Parameters
    ----------
    velocity_mps : float
        Robot speed of the grid cell, m/s.
    lane_m : float
        Lane of the grid cell, m.
    n_samples : int
        Samples whose ``v_r`` and ``lane`` are this cell's.
    n_interfering : int
        How many of them are interfering.
    """

    velocity_mps: float
    lane_m: float
    n_samples: int
    n_interfering: int

    @property
    def interfering_fraction(self) -> float:
        """Share of interfering samples in [0, 1]; NaN for an empty cell."""
        return self.n_interfering / self.n_samples if self.n_samples else float("nan")


@dataclass(frozen=True)
class AttributeRange:
    """Smallest and largest value of one attribute (NaN for an empty dataset).

    Parameters
    ----------
    name : str
        Attribute name, one of :data:`interpnav.types.ATTRIBUTE_NAMES`.
    unit : str
        Its unit.
    minimum, maximum : float
        Range of the stored values, in ``unit``.
    """

    name: str
    unit: str
    minimum: float
    maximum: float


@dataclass(frozen=True)
class DatasetSummary:
    """Counts and ranges of a dataset.

    Parameters
    ----------
    path : str
        The dataset directory.
    n_samples : int
        Number of samples.
    n_interfering : int
        Number of interfering samples.
    per_command : tuple of CommandBalance
        Balance per (velocity, lane) of the grid, velocity-major (the grid's order).
    n_off_grid : int
        Samples whose ``v_r`` is in no cell of the grid (run-time additions at other speeds).
    attribute_ranges : tuple of AttributeRange
        Range of each attribute, in :data:`interpnav.types.ATTRIBUTE_NAMES` order.
    runtime_additions : tuple of (str, int)
        Number of run-time additions per reason, for every reason of
        :data:`interpnav.io.dataset.RUNTIME_SOURCES`.
    delta_th_m : float
        Interference threshold of the labels, m.
    generator_seed : int
        Seed of the generator.
    interpnav_version : str
        Version that created the dataset.
    created_utc : str
        Creation time, ISO 8601.
    library_kind : str
        "paper" or "counterfactual" (:data:`interpnav.types.LibraryKind`).
    """

    path: str
    n_samples: int
    n_interfering: int
    per_command: tuple[CommandBalance, ...]
    n_off_grid: int
    attribute_ranges: tuple[AttributeRange, ...]
    runtime_additions: tuple[tuple[str, int], ...]
    delta_th_m: float
    generator_seed: int
    interpnav_version: str
    created_utc: str
    library_kind: str = "paper"

    @property
    def interfering_fraction(self) -> float:
        """Share of interfering samples in [0, 1]; NaN for an empty dataset."""
        return self.n_interfering / self.n_samples if self.n_samples else float("nan")

    @property
    def n_runtime_additions(self) -> int:
        """Number of samples added at run time, any reason."""
        return sum(count for _, count in self.runtime_additions)

    def render(self) -> str:
        """The summary as a plain-text report with aligned tables."""
        lines = [
            f"dataset {self.path}",
            f"  schema version {SCHEMA_VERSION}, interpnav {self.interpnav_version}, "
            f"created {self.created_utc}, generator seed {self.generator_seed}",
            f"  delta_th {self.delta_th_m:g} m, {self.library_kind} library"
            + (
                " (lane: the displacement the command asks for)"
                if self.library_kind == "counterfactual"
                else ""
            ),
            f"  samples {self.n_samples}: {self.n_interfering} interfering "
            f"({_percent(self.interfering_fraction)}), "
            f"{self.n_samples - self.n_interfering} not interfering",
            "  run-time additions "
            f"{self.n_runtime_additions}: "
            + ", ".join(f"{reason} {count}" for reason, count in self.runtime_additions),
            "",
            "class balance per (velocity, lane):",
            f"  {'v_r [m/s]':>9}  {'lane [m]':>8}  {'samples':>9}  {'interfering':>11}  "
            f"{'share':>7}",
        ]
        for cell in self.per_command:
            lines.append(
                f"  {cell.velocity_mps:>9g}  {cell.lane_m:>8g}  {cell.n_samples:>9}  "
                f"{cell.n_interfering:>11}  {_percent(cell.interfering_fraction):>7}"
            )
        if self.n_off_grid:
            lines.append(f"  {'other v_r':>19}  {self.n_off_grid:>9}")
        lines += ["", "attribute ranges:", f"  {'name':<8}  {'unit':<5}  {'min':>10}  {'max':>10}"]
        for attribute in self.attribute_ranges:
            lines.append(
                f"  {attribute.name:<8}  {attribute.unit:<5}  {_number(attribute.minimum):>10}  "
                f"{_number(attribute.maximum):>10}"
            )
        return "\n".join(lines)


def _percent(fraction: float) -> str:
    return "-" if np.isnan(fraction) else f"{100.0 * fraction:.1f}%"


def _number(value: float) -> str:
    return "-" if np.isnan(value) else f"{value:.4g}"


def summarize(dataset: Dataset) -> DatasetSummary:
    """Count a dataset's samples, classes per grid cell, ranges and run-time additions.

    Parameters
    ----------
    dataset : Dataset
        A loaded dataset.

    Returns
    -------
    DatasetSummary
        Its summary; ``render()`` gives the text of ``interpnav dataset info``.
    """
    samples = dataset.samples
    metadata = dataset.metadata
    v_r = samples.attributes[:, ATTRIBUTE_INDEX["v_r"]]
    lane = samples.attributes[:, ATTRIBUTE_INDEX["lane"]]
    per_command = []
    on_grid = np.zeros(len(samples), dtype=bool)
    for velocity, lane_value in metadata.grid.commands():
        cell = (np.abs(v_r - velocity) <= GRID_TOLERANCE) & (
            np.abs(lane - lane_value) <= GRID_TOLERANCE
        )
        on_grid |= cell
        per_command.append(
            CommandBalance(
                velocity_mps=velocity,
                lane_m=lane_value,
                n_samples=int(cell.sum()),
                n_interfering=int(samples.interfering[cell].sum()),
            )
        )
    if len(samples):
        minima, maxima = samples.attributes.min(axis=0), samples.attributes.max(axis=0)
    else:
        minima = maxima = np.full(len(ATTRIBUTE_NAMES), np.nan)
    ranges = tuple(
        AttributeRange(name=name, unit=unit, minimum=float(low), maximum=float(high))
        for name, unit, low, high in zip(
            ATTRIBUTE_NAMES, ATTRIBUTE_UNITS, minima, maxima, strict=True
        )
    )
    return DatasetSummary(
        path=str(dataset.path),
        n_samples=len(samples),
        n_interfering=int(samples.interfering.sum()),
        per_command=tuple(per_command),
        n_off_grid=int((~on_grid).sum()),
        attribute_ranges=ranges,
        runtime_additions=tuple(
            (reason, int((samples.source == reason).sum())) for reason in RUNTIME_SOURCES
        ),
        delta_th_m=metadata.delta_th_m,
        generator_seed=metadata.generator_seed,
        interpnav_version=metadata.interpnav_version,
        created_utc=metadata.created_utc,
        library_kind=metadata.library_kind,
    )
