"""The monitor's growable sample store and its indices.

:class:`SampleStore` holds what :class:`~interpnav.monitor.monitor.InterferenceMonitor` learns
from at run time: every sample's attributes and label, the number of its ``(v_r, lane)`` cell,
the compiled neighbourhood index over the normalized coordinates
(:class:`~interpnav.monitor.ball_index.CompiledBallIndex`), the scipy KD trees only the
reference pipeline and a few slow paths use (built on first use), and, for the what-if search,
copies of the attributes and labels in the index's walk order (made in a thread after each
rebuild). Samples are only ever appended; the arrays grow by doubling.

The store knows nothing of trees or decisions: the monitor asks it for samples and
neighbourhoods (``docs/architecture.md``, "One decision").
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from interpnav.monitor.ball_index import CompiledBallIndex
from interpnav.monitor.fast_cart import LocalRows
from interpnav.monitor.inputs import MonitorError
from interpnav.monitor.neighbourhood import AttributeScaler, BufferedIndex
from interpnav.types import (
    ATTRIBUTE_INDEX,
    N_ATTRIBUTES,
    ROBOT_ATTRIBUTES,
    BoolArray,
    FloatArray,
    IntArray,
    SampleBatch,
)

__all__ = ["N_HUMAN_COORDS", "ROBOT_COLUMNS", "CorrectionSet", "SampleStore"]

#: Human-side coordinates of the full normalized embedding come first (dx, dy, theta as two, d,
#: d_dot, v_h), so the human embedding is the full one's first seven columns.
N_HUMAN_COORDS = 7
#: Columns of the controllable attributes ``(v_r, lane)`` in an attribute row.
ROBOT_COLUMNS = [ATTRIBUTE_INDEX[a] for a in ROBOT_ATTRIBUTES]


@dataclass(frozen=True, eq=False)
class CorrectionSet:
    """One human's correction set, as the correction tree uses it.

    Parameters
    ----------
    size : int
        Samples in the set, ``|S_c,i|``.
    counts : int array of shape (>= n_codes,)
        Samples per code ``2 * cell + label`` (cells numbered by the store, in order met).
    members : int array of shape (size,) or None
        The samples' dataset indices, when they were looked up one by one.
    """

    size: int
    counts: IntArray
    members: IntArray | None

    def cell_counts(self, n_codes: int) -> IntArray:
        """``counts`` cut or padded with zeros to ``n_codes``."""
        out = np.zeros(n_codes, dtype=np.int64)
        m = min(n_codes, self.counts.size)
        out[:m] = self.counts[:m]
        return out

    def sample_members(self) -> IntArray:
        """The members; an error when only the counts are known."""
        if self.members is None:
            raise MonitorError("this correction set holds counts only, not its members")
        return self.members


#: A walk order, the thread copying the dataset into it, and where the thread puts the copy.
_PendingCopy = tuple[IntArray, threading.Thread, dict[str, tuple[IntArray, FloatArray, BoolArray]]]


def _in_walk_order(
    order: IntArray, attributes: FloatArray, labels: BoolArray
) -> tuple[IntArray, FloatArray, BoolArray]:
    """The walk order with the dataset's attributes (contiguous) and labels in that order."""
    return order, np.ascontiguousarray(attributes[order]), labels[order]


class SampleStore:
    """Samples, their cells and their neighbourhood indices; samples are only appended.

    Parameters
    ----------
    samples : SampleBatch
        The initial samples, n >= 1.
    scaler : AttributeScaler
        The normalization (fixed at fit: added samples are embedded with it).
    full_space_forest : bool
        Give the compiled index its per-cell forest for full-space balls (the what-if search
        asks ~30 of them a decision, the tree correction none).
    compiled : bool
        Build the compiled index when the compiled path is on; False: the numpy path.

    Attributes
    ----------
    index : CompiledBallIndex
        The neighbourhood index over the normalized coordinates; a sample's code is
        ``2 * cell + label``.
    scaler : AttributeScaler
        As given.
    """

    def __init__(
        self,
        samples: SampleBatch,
        scaler: AttributeScaler,
        *,
        full_space_forest: bool = False,
        compiled: bool = True,
    ) -> None:
        self.scaler = scaler
        self._attributes = np.array(samples.attributes, dtype=np.float64)
        self._labels = np.array(samples.interfering, dtype=np.bool_)
        self._n = len(samples)
        self._cell_of_pair: dict[tuple[float, float], int] = {}
        self._cell_pairs: list[tuple[float, float]] = []
        self._cell_code = self._cell_codes(self._attributes)
        self._kd_indices: tuple[BufferedIndex, BufferedIndex] | None = None
        self._walk_copy: tuple[IntArray, FloatArray, BoolArray] | None = None
        self._walk_copy_pending: _PendingCopy | None = None
        self.index = CompiledBallIndex(
            scaler.embed(samples.attributes),
            2 * self._cell_code + self._labels,
            2 * len(self._cell_pairs),
            N_HUMAN_COORDS,
            compiled=compiled,
            full_space_forest=full_space_forest,
            # Learning at run time must not stall a decision for a rebuild (~0.3 s at the
            # default library's size, ~2 s at 1M samples).
            background_rebuild=True,
        )

    def __len__(self) -> int:
        return self._n

    @property
    def attributes(self) -> FloatArray:
        """Every sample's attributes, shape (n, 8) (a view)."""
        return self._attributes[: self._n]

    @property
    def labels(self) -> BoolArray:
        """Every sample's label, shape (n,) (a view)."""
        return self._labels[: self._n]

    @property
    def cell_codes(self) -> IntArray:
        """Every sample's cell number, shape (n,) (a view)."""
        return self._cell_code[: self._n]

    @property
    def cell_pairs(self) -> list[tuple[float, float]]:
        """The ``(v_r m/s, lane m)`` of each cell number, in the order they were met."""
        return self._cell_pairs

    @property
    def n_codes(self) -> int:
        """Number of codes ``2 * cell + label`` there are."""
        return 2 * len(self._cell_pairs)

    def _cell_codes(self, attributes: FloatArray) -> IntArray:
        """One integer per distinct (v_r, lane) pair, new pairs numbered as they are met."""
        pairs, inverse = np.unique(attributes[:, ROBOT_COLUMNS], axis=0, return_inverse=True)
        codes = np.empty(pairs.shape[0], dtype=np.int64)
        for k, (v, lane) in enumerate(pairs.tolist()):
            key = (float(v), float(lane))
            if key not in self._cell_of_pair:
                self._cell_of_pair[key] = len(self._cell_pairs)
                self._cell_pairs.append(key)
            codes[k] = self._cell_of_pair[key]
        return np.asarray(codes[inverse.reshape(-1)], dtype=np.int64)

    def add(self, samples: SampleBatch) -> None:
        """Append labelled samples to the arrays and the indices (no full rebuild per call)."""
        m = len(samples)
        if m == 0:
            return
        needed = self._n + m
        if needed > self._attributes.shape[0]:
            # Doubling keeps a run of single additions linear in total copying.
            capacity = max(needed, 2 * self._attributes.shape[0])
            grown = np.empty((capacity, N_ATTRIBUTES))
            grown[: self._n] = self.attributes
            labels = np.zeros(capacity, dtype=np.bool_)
            labels[: self._n] = self.labels
            codes = np.zeros(capacity, dtype=np.int64)
            codes[: self._n] = self.cell_codes
            self._attributes, self._labels, self._cell_code = grown, labels, codes
        embedded = self.scaler.embed(samples.attributes)
        new_codes = self._cell_codes(samples.attributes)
        self._attributes[self._n : needed] = samples.attributes
        self._labels[self._n : needed] = samples.interfering
        self._cell_code[self._n : needed] = new_codes
        self._n = needed
        if self._kd_indices is not None:
            self._kd_indices[0].add(embedded)
            self._kd_indices[1].add(np.ascontiguousarray(embedded[:, :N_HUMAN_COORDS]))
        self.index.add(embedded, 2 * new_codes + samples.interfering)

    def correction_set_of(self, members: IntArray) -> CorrectionSet:
        """A correction set given by its members (dataset indices)."""
        codes = 2 * self._cell_code[members] + self._labels[members]
        counts = np.bincount(codes, minlength=self.n_codes).astype(np.int64)
        return CorrectionSet(size=int(members.size), counts=counts, members=members)

    # ------------------------------------------------------------------ neighbourhoods

    def local_set(
        self, point: FloatArray, delta: float, min_size: int
    ) -> tuple[IntArray, bool, IntArray | None]:
        """The local set of an embedded observation: the samples within ``delta`` in the full
        normalized space (ascending dataset indices), or the nearest ``min_size`` when fewer;
        whether the nearest were taken; and the members' positions in the index's walk order
        (None when not known).

        ``point`` must be the embedding of a checked row (finite, contiguous float64).
        """
        index = self.index
        positions: IntArray | None = None
        if self.ordered_reads:
            n_local = index.query_full_unchecked(point, delta * delta)
            local = index.last_rows[:n_local].copy()
            positions = index.last_positions[:n_local].copy()
        else:
            local = index.query_full(point, delta)
        if local.size < min_size:
            return index.nearest(point, min_size), True, None
        return local, False, positions

    def neighbourhoods(
        self, point: FloatArray, delta: float, min_size: int, *, members: bool
    ) -> tuple[IntArray, bool, CorrectionSet, bool]:
        """Local set and correction set of an embedded observation, each with its 'expanded'
        flag (fewer than ``min_size`` samples within ``delta``: the nearest were taken).

        One walk of the compiled index gives both; the correction set's members are looked up
        (in the human-space KD tree) only with ``members``, else its counts suffice.
        """
        index = self.index
        counts, size, local = index.query(point, delta)
        local_expanded = local.size < min_size
        if local_expanded:
            local = index.nearest(point, min_size)
        correction_expanded = size < min_size
        if correction_expanded:
            correction = self.correction_set_of(index.nearest(point, min_size, human_space=True))
        elif members:
            human_point = point[:N_HUMAN_COORDS]
            correction = self.correction_set_of(self.kd_trees()[1].ball(human_point, delta))
        else:
            correction = CorrectionSet(size=size, counts=counts, members=None)
        return local, local_expanded, correction, correction_expanded

    def correction_set(
        self, human_point: FloatArray, delta: float, min_size: int
    ) -> tuple[IntArray, bool]:
        """Dataset indices of the correction set of an observation embedded in the human-side
        coordinates, looked up in the human-space KD tree.

        Parameters
        ----------
        human_point : array of shape (7,)
            The observation, embedded with ``human_only=True``.
        delta : float
            Neighbourhood radius (dimensionless).
        min_size : int
            Fewer samples than this within ``delta``: the nearest ``min_size`` are taken.

        Returns
        -------
        indices : int array of shape (k,)
            Samples within ``delta`` in the six human-side attributes (any ``v_r``, ``lane``),
            or the nearest ``min_size`` of them when fewer.
        expanded : bool
            Whether the nearest were taken.
        """
        human_index = self.kd_trees()[1]
        inside = human_index.ball(human_point, delta)
        if inside.size >= min_size:
            return inside, False
        return human_index.nearest(human_point, min_size), True

    def pooled_samples(
        self, sets: list[IntArray]
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """The weighted union of several humans' correction sets, sample by sample.

        Parameters
        ----------
        sets : list of int arrays
            Each human's correction set (dataset indices), one per human in range.

        Returns
        -------
        x : array of shape (k, 2)
            ``(v_r, lane)`` of every pooled sample (a sample in two sets appears twice).
        y : bool array of shape (k,)
            Labels.
        weight : array of shape (k,)
            ``1 / |S_c,i|`` for the samples of human i, so each human's total is 1.
        owner : int array of shape (k,)
            The human (position in ``sets``) each sample was pooled for.
        """
        indices = np.concatenate(sets)
        owner = np.concatenate([np.full(s.size, i, dtype=np.int64) for i, s in enumerate(sets)])
        weight = np.concatenate([np.full(s.size, 1.0 / s.size) for s in sets])
        x = self.attributes[indices][:, ROBOT_COLUMNS]
        return np.ascontiguousarray(x), self.labels[indices], weight, owner

    def pooled_sample_rows(
        self, sets: Sequence[CorrectionSet]
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """The pooled correction sets sample by sample, members in ascending order: their
        ``(v_r, lane)``, labels, weights ``1 / |S_c,i|`` and counts (1 each)."""
        indices = np.concatenate([np.sort(m.sample_members()) for m in sets])
        return (
            np.ascontiguousarray(self.attributes[indices][:, ROBOT_COLUMNS]),
            self.labels[indices],
            np.concatenate([np.full(m.size, 1.0 / m.size) for m in sets]),
            np.ones(indices.size, dtype=np.int64),
        )

    # ------------------------------------------------------------------ scipy KD trees

    @property
    def has_kd_trees(self) -> bool:
        """Whether the scipy KD trees have been built (they are on first use)."""
        return self._kd_indices is not None

    def kd_trees(self) -> tuple[BufferedIndex, BufferedIndex]:
        """KD trees over every sample's normalized coordinates, full space and human space;
        built on first use and kept up to date from then on."""
        if self._kd_indices is None:
            # The compiled index keeps the coordinates exactly as embedded at fit and addition.
            full, _ = self.index.points()
            self._kd_indices = (
                BufferedIndex(full),
                BufferedIndex(np.ascontiguousarray(full[:, :N_HUMAN_COORDS])),
            )
        return self._kd_indices

    # ------------------------------------------------------------------ walk-order copies

    @property
    def ordered_reads(self) -> bool:
        """Whether local sets are read from copies in the index's walk order: with the
        what-if's forest (memory for speed, as the forest itself), compiled."""
        return self.index.compiled and self.index.full_space_forest

    def walk_copies(self, *, block: bool = False) -> tuple[FloatArray, BoolArray] | None:
        """Attributes and labels of the index's tree in its walk order, or None while the
        copies for a new order (after a rebuild) are being made.

        The copies are made in a thread (numpy's gather releases the GIL): in line, at 1M
        samples, they took ~90 ms of the first decision after each rebuild. Meanwhile local
        sets are read by row, with the same result. ``block`` waits for them instead.
        """
        order = self.index.walk_order
        copy = self._walk_copy
        if copy is not None and copy[0] is order:
            return copy[1], copy[2]
        pending = self._walk_copy_pending
        if pending is None or pending[0] is not order:
            # The rows of the tree are never written again (samples are only appended, and
            # a grown dataset is a new array), so the thread may read them while we go on.
            attributes, labels = self._attributes, self._labels
            outcome: dict[str, tuple[IntArray, FloatArray, BoolArray]] = {}

            def work() -> None:
                outcome["copy"] = _in_walk_order(order, attributes, labels)

            thread = threading.Thread(target=work, name="interpnav walk copies", daemon=True)
            thread.start()
            pending = (order, thread, outcome)
            self._walk_copy_pending = pending
        _, thread, outcome = pending
        if block:
            thread.join()
        if thread.is_alive():
            return None
        self._walk_copy_pending = None
        if "copy" not in outcome:  # the thread failed (memory): copy here, raising its error
            outcome["copy"] = _in_walk_order(order, self._attributes, self._labels)
        copy = outcome["copy"]
        self._walk_copy = copy
        return copy[1], copy[2]

    def local_rows(
        self, indices: IntArray, positions: IntArray | None
    ) -> tuple[LocalRows, IntArray]:
        """Where to read a local set's rows from, and the members' positions there: the
        walk-order copies when the members' walk ``positions`` are known and the copies are
        ready (at 1M samples scattered rows cost ~40 us a what-if question, a tenth of it),
        else every row by row (positions: the ``indices`` themselves)."""
        if positions is not None and (copies := self.walk_copies()) is not None:
            walk_x, walk_y = copies
            source = LocalRows(walk_x, walk_y, self.attributes, self.labels, walk_x.shape[0])
            return source, positions
        return LocalRows.by_row(self.attributes, self.labels), indices

    @property
    def copying(self) -> bool:
        """Whether walk-order copies are being made in a thread."""
        return self._walk_copy_pending is not None

    # ------------------------------------------------------------------ housekeeping

    def warm_up(self, delta: float) -> None:
        """Run the index's kernels once and make the walk-order copies, so that the first
        decision does not pay for loading machine code (~50 ms) or copying (~0.1 s at 1M
        samples). Pure: no answer changes."""
        point = self.scaler.embed(self._attributes[:1])[0]
        self.index.query(point, delta)
        self.index.query_full(point, delta)
        self.index.nearest(point, 1)
        self.index.nearest(point, 1, human_space=True)
        if self.ordered_reads:
            self.walk_copies(block=True)

    def wait(self) -> None:
        """Finish a pending background rebuild of the index (the walk copies follow lazily)."""
        self.index.wait()

    @property
    def rebuilds(self) -> int:
        """Rebuilds the compiled index went through since it was built."""
        return int(self.index.rebuilds)

    @property
    def nbytes(self) -> int:
        """Bytes of the numpy arrays held for the samples and indices: the sample arrays (their
        whole capacity), the compiled index, the walk-order copies and, when built, the scipy
        KD trees (cKDTree nodes estimated at ~48 bytes and two k-vectors each)."""
        arrays = [self._attributes, self._labels, self._cell_code]
        total = sum(int(a.nbytes) for a in arrays) + self.index.nbytes
        if self._walk_copy is not None:
            total += sum(int(a.nbytes) for a in self._walk_copy[1:])
        for kd in self._kd_indices or ():
            total += kd.nbytes
        return total

    def __getstate__(self) -> dict[str, Any]:
        # A thread cannot be pickled: a pending copy is finished first.
        if self._walk_copy_pending is not None:
            self.walk_copies(block=True)
        return self.__dict__.copy()
