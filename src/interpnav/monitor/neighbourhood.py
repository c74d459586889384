"""Normalized attribute space and the neighbourhood index (paper Eq. 3).

Every attribute is divided by a robust scale learned from the dataset: the interquartile range
divided by 1.349 (the standard deviation of a normal distribution with that IQR), falling back to
the standard deviation and then to 1 when the data do not vary. ``theta`` is an angle, so it is
embedded as ``(R cos theta, R sin theta)`` with ``R = (180 / pi) / scale_theta``: the chord
between two embedded angles is ``2 R sin(|d theta| / 2)``, which equals the angular difference
divided by the scale for small differences and wraps correctly at +-180 degrees. The full space
(9 coordinates) indexes all 8 attributes; the human space (7 coordinates) only the six
human-side ones, for the correction sets (any ``v_r``, any ``lane``). The human coordinates
are a subset of the full ones, so a ball in the full space projects inside the ball of the same
radius in the human space: ``S_h`` is contained in ``S_c`` (paper Sec. IV-C).

Samples added at run time go to a small buffer searched by brute force; the KD tree is rebuilt
only when the buffer outgrows ``max(1024, 1 %`` of the indexed samples), so one addition never
costs a rebuild.

The monitor's fast path answers both balls with one walk of
:class:`~interpnav.monitor.ball_index.CompiledBallIndex`; :func:`split_ball` states the
arithmetic that index follows (squared distances summed coordinate by coordinate in column
order, compared with ``radius ** 2``) and the tests hold it to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from interpnav.monitor.compiled import tree_kernels
from interpnav.types import (
    ATTRIBUTE_INDEX,
    HUMAN_ATTRIBUTES,
    N_ATTRIBUTES,
    FloatArray,
    IntArray,
    InterpnavError,
)

__all__ = [
    "MIN_REBUILD_BUFFER",
    "AttributeScaler",
    "BufferedIndex",
    "NeighbourhoodError",
    "buffer_outgrown",
    "data_driven_delta",
    "exact_nearest",
    "split_ball",
    "squared_distances",
]

_THETA = ATTRIBUTE_INDEX["theta"]
#: Smallest buffer of added samples that is merged into a rebuilt tree (samples).
MIN_REBUILD_BUFFER = 1024
#: Below this the data are taken as not varying in an attribute (unit of the attribute).
_MIN_SCALE = 1e-9
#: Relative widening of a cKDTree radius before the exact test, far above the few ulps by which
#: scipy's rounding can differ from ours (dimensionless).
_SUPERSET_RELATIVE = 1e-9
#: Absolute widening of it, so squares that underflow to 0 are still candidates (normalized
#: units).
_SUPERSET_ABSOLUTE = 1e-150


def _robust_scale(values: FloatArray) -> float:
    q25, q75 = np.percentile(values, [25.0, 75.0])
    scale = float(q75 - q25) / 1.349
    if scale <= _MIN_SCALE:
        scale = float(np.std(values))
    if scale <= _MIN_SCALE:
        scale = 1.0
    return scale


@dataclass(frozen=True)
class AttributeScaler:
    """Per-attribute scales and the embedding of attributes into normalized space.

    Parameters
    ----------
    scale : tuple of 8 floats
        Scale of each attribute in its own unit (``theta`` in degrees).
    """

    scale: tuple[float, ...]

    @classmethod
    def fit(cls, attributes: FloatArray) -> AttributeScaler:
        """Robust scales of an attribute array of shape (n, 8), n >= 1."""
        return cls(tuple(_robust_scale(attributes[:, j]) for j in range(N_ATTRIBUTES)))

    def embed(self, attributes: FloatArray, *, human_only: bool = False) -> FloatArray:
        """Normalized coordinates.

        Parameters
        ----------
        attributes : array of shape (n, 8)
            Raw attributes.
        human_only : bool
            Embed only the six human-side attributes.

        Returns
        -------
        array of shape (n, 9), or (n, 7) when ``human_only``
            Dimensionless coordinates; ``theta`` becomes two of them.
        """
        names = HUMAN_ATTRIBUTES if human_only else tuple(ATTRIBUTE_INDEX)
        columns: list[FloatArray] = []
        for name in names:
            j = ATTRIBUTE_INDEX[name]
            if j == _THETA:
                radius = (180.0 / math.pi) / self.scale[j]
                angle = np.radians(attributes[:, j])
                columns.append(radius * np.cos(angle))
                columns.append(radius * np.sin(angle))
            else:
                columns.append(attributes[:, j] / self.scale[j])
        return np.ascontiguousarray(np.stack(columns, axis=1))


class BufferedIndex:
    """A KD tree over the first samples plus a brute-force buffer of the newest ones.

    Indices returned are positions in insertion order (the tree holds ``0 .. n_tree - 1``, the
    buffer the rest), so they address the dataset directly. Results are sorted ascending, which
    keeps the local trees independent of the order scipy happens to return neighbours in.

    Parameters
    ----------
    points : array of shape (n, k)
        Normalized coordinates of the initial samples.
    """

    def __init__(self, points: FloatArray) -> None:
        self._tree_points = np.ascontiguousarray(points, dtype=np.float64)
        self._tree = cKDTree(self._tree_points)
        self._buffer_points = np.zeros((0, points.shape[1]))
        self.rebuilds = 0

    def __len__(self) -> int:
        return int(self._tree_points.shape[0] + self._buffer_points.shape[0])

    @property
    def n_buffered(self) -> int:
        """Samples currently outside the KD tree."""
        return int(self._buffer_points.shape[0])

    @property
    def kdtree(self) -> cKDTree:
        """The scipy KD tree over the first ``len(self) - n_buffered`` samples."""
        return self._tree

    @property
    def nbytes(self) -> int:
        """Bytes of the tree: its points and permutation, and ~2 n / leafsize nodes of a few
        dozen bytes and two k-vectors each (estimated; the buffer is not counted)."""
        tree = self._tree
        n_nodes = int(tree.size)
        node_bytes = n_nodes * (48 + 16 * int(tree.m))
        return int(self._tree_points.nbytes) + int(tree.indices.nbytes) + node_bytes

    def add(self, points: FloatArray) -> None:
        """Append normalized points of shape (m, k)."""
        self._buffer_points = np.concatenate([self._buffer_points, points])
        if buffer_outgrown(self.n_buffered, self._tree_points.shape[0]):
            self._tree_points = np.concatenate([self._tree_points, self._buffer_points])
            self._buffer_points = np.zeros((0, self._tree_points.shape[1]))
            self._tree = cKDTree(self._tree_points)
            self.rebuilds += 1

    def _buffer_distances(self, point: FloatArray) -> FloatArray:
        diff = self._buffer_points - point
        return np.asarray(np.sqrt(np.einsum("ij,ij->i", diff, diff)), dtype=np.float64)

    def ball(self, point: FloatArray, radius: float, *, ordered: bool = True) -> IntArray:
        """Indices of every sample within ``radius`` of ``point`` (shape (k,)), ascending unless
        ``ordered`` is False (then in no particular order, which saves two sorts)."""
        inside = np.asarray(
            self._tree.query_ball_point(point, radius, return_sorted=ordered), dtype=np.int64
        )
        if self.n_buffered:
            extra = np.flatnonzero(self._buffer_distances(point) <= radius)
            inside = np.concatenate([inside, extra + self._tree_points.shape[0]])
        return np.sort(inside) if ordered else inside

    def nearest(self, point: FloatArray, k: int) -> IntArray:
        """Indices of the ``k`` samples nearest ``point`` (all of them if the index is smaller).

        Parameters
        ----------
        point : array of shape (k_dim,)
            The query point, normalized (dimensionless), in the index's coordinates.
        k : int
            How many samples, >= 1.

        Returns
        -------
        int array of shape (min(k, len(self)),)
            Ascending indices of the first ``k`` samples ordered by squared distance (summed
            coordinate by coordinate in column order, float64), then index: see
            :func:`exact_nearest`.

        Notes
        -----
        cKDTree's own distances round differently and its choice among equidistant samples
        follows its traversal, so its ``query`` alone would let ties and last-ulp differences
        decide which samples are in; the set here is fixed by the arithmetic above, the one
        :meth:`interpnav.monitor.ball_index.CompiledBallIndex.nearest` follows too.
        """
        return exact_nearest(self._tree, self._tree_points, self._buffer_points, point, k)

    def kth_distance(self, points: FloatArray, k: int) -> FloatArray:
        """Distance from each of ``points`` (shape (m, k_dim)) to its ``k``-th nearest sample."""
        k = min(k, self._tree_points.shape[0])
        distance, _ = self._tree.query(points, k=[k])
        return np.asarray(distance[:, 0], dtype=np.float64)


def buffer_outgrown(n_buffered: int, n_indexed: int) -> bool:
    """Whether ``n_buffered`` samples added since the last build should be merged into a new
    tree over ``n_indexed``: more than ``max(MIN_REBUILD_BUFFER, 1 %`` of them), so one
    addition never costs a rebuild and a long run only a few."""
    return n_buffered > max(MIN_REBUILD_BUFFER, n_indexed // 100)


class NeighbourhoodError(InterpnavError):
    """Bad input to a neighbourhood query."""


def squared_distances(points: FloatArray, query: FloatArray, n_coords: int) -> FloatArray:
    """Squared distances of ``points`` (m, >= n_coords) to ``query`` (>= n_coords,) in the first
    ``n_coords`` coordinates, summed coordinate by coordinate in column order (float64), the
    arithmetic of every exact neighbourhood query; shape (m,), dimensionless."""
    diff = points[:, :n_coords] - query[:n_coords]
    # A cumulative sum adds strictly left to right (unlike np.sum's pairwise reduction): the
    # column-order sum, in 4 array operations rather than 2 per coordinate.
    return np.asarray(np.cumsum(diff * diff, axis=1)[:, -1], dtype=np.float64)


def exact_nearest(
    tree: cKDTree,
    tree_points: FloatArray,
    buffer_points: FloatArray,
    point: FloatArray,
    k: int,
) -> IntArray:
    """The ``k`` nearest samples by one exact definition, with a cKDTree for candidates.

    Samples are ordered by (squared distance in the tree's ``n_coords = tree.m`` leading
    coordinates, summed in column order in float64 as :func:`squared_distances` does; then
    row); the first ``k`` (all, if fewer) are returned. cKDTree finds candidates only: the
    ``k + 1`` it calls nearest bound the ``k``-th key, and when its ``(k + 1)``-th distance
    is not clearly beyond that bound (a tie, or a difference within a relative 1e-9, far above
    scipy's rounding), its ball of the widened bound supplies every sample that could be in.

    Parameters
    ----------
    tree : cKDTree
        Built on ``tree_points[:, :n_coords]``.
    tree_points : array of shape (n_tree, >= n_coords)
        Normalized coordinates (dimensionless) of rows ``0 .. n_tree - 1``.
    buffer_points : array of shape (n_buffer, >= n_coords)
        Those of rows ``n_tree .. n_tree + n_buffer - 1``, searched by brute force.
    point : array of shape (n_coords,)
        The query point, normalized (dimensionless).
    k : int
        How many samples, >= 1.

    Returns
    -------
    int array of shape (min(k, n_tree + n_buffer),)
        Ascending rows.
    """
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise NeighbourhoodError(f"nearest: k must be an integer >= 1, got {k!r}")
    n_coords = int(tree.m)
    q = np.asarray(point, dtype=np.float64)
    if q.shape != (n_coords,):
        raise NeighbourhoodError(
            f"nearest: point must be {n_coords} numbers, got shape {np.shape(point)}"
        )
    if not np.all(np.isfinite(q)):
        raise NeighbourhoodError(f"nearest: point is not finite: {q}")
    q = np.ascontiguousarray(q)
    n_tree = int(tree_points.shape[0])
    n_buffer = int(buffer_points.shape[0])
    n_kept = min(int(k), n_tree + n_buffer)
    buffer_sq = squared_distances(buffer_points, q, n_coords)
    n_asked = min(n_kept + 1, n_tree)
    tree_rows = np.zeros(0, dtype=np.int64)
    tree_sq = np.zeros(0)
    if n_asked > 0:
        distance, index = tree.query(q, k=n_asked)
        tree_rows = np.atleast_1d(np.asarray(index, dtype=np.int64))
        tree_sq = squared_distances(tree_points[tree_rows], q, n_coords)
        if n_asked < n_tree:
            # The tree rows not returned are at least the last returned distance away (by
            # scipy's rounding); a sample whose key could be among the k smallest lies within
            # the bound below (by ours).
            known_sq = np.concatenate([tree_sq, buffer_sq]) if n_buffer else tree_sq
            bound_sq = float(np.partition(known_sq, n_kept - 1)[n_kept - 1])
            radius = math.sqrt(bound_sq) * (1.0 + _SUPERSET_RELATIVE) + _SUPERSET_ABSOLUTE
            if not float(np.atleast_1d(distance)[-1]) > radius:
                tree_rows = np.asarray(tree.query_ball_point(q, radius), dtype=np.int64)
                tree_sq = squared_distances(tree_points[tree_rows], q, n_coords)
    if n_buffer:
        rows = np.concatenate([tree_rows, np.arange(n_tree, n_tree + n_buffer, dtype=np.int64)])
        dist_sq = np.concatenate([tree_sq, buffer_sq])
    else:
        rows, dist_sq = tree_rows, tree_sq
    return np.sort(rows[np.lexsort((rows, dist_sq))[:n_kept]])


def data_driven_delta(
    index: BufferedIndex,
    points: FloatArray,
    *,
    target_size: int,
    n_probes: int,
    rng: np.random.Generator,
) -> float:
    """A radius whose ball around a typical sample holds about ``target_size`` samples.

    The median, over ``n_probes`` samples drawn from ``points`` (shape (n, k)), of the distance
    to the ``target_size``-th nearest sample (the sample itself included).

    Returns
    -------
    float
        The radius, dimensionless (normalized space); at least 1e-6.
    """
    n = points.shape[0]
    probes = points[rng.choice(n, size=min(n_probes, n), replace=False)]
    radius = float(np.median(index.kth_distance(probes, target_size)))
    return max(radius, 1e-6)


def split_ball(
    points: FloatArray,
    candidates: IntArray,
    query: FloatArray,
    n_human: int,
    radius: float,
    *,
    compiled: bool = True,
) -> tuple[IntArray, IntArray]:
    """The candidates within ``radius`` of ``query`` in the first ``n_human`` coordinates, and
    those of them within ``radius`` in all coordinates.

    Squared distances are summed coordinate by coordinate in column order in both the numba and
    the numpy form, so both give the same sets.

    Parameters
    ----------
    points : array of shape (n, k)
        Full normalized coordinates of every sample; the first ``n_human`` are the human ones.
    candidates : int array of shape (m,)
        Rows of ``points`` to test, ascending.
    query : array of shape (k,)
        The query point.
    n_human : int
        Number of leading (human-side) coordinates.
    radius : float
        Ball radius, dimensionless.
    compiled : bool
        Use the numba kernel when the compiled path is on (:mod:`interpnav.monitor.compiled`).

    Returns
    -------
    human_ball : int array
        Candidates within ``radius`` in the human coordinates, ascending.
    full_ball : int array
        Those also within ``radius`` in all coordinates, ascending.
    """
    radius_sq = radius * radius
    kernels = tree_kernels() if compiled else None
    if kernels is not None:
        human, full = kernels.split_ball(points, candidates, query, n_human, radius_sq)
        return np.asarray(human, dtype=np.int64), np.asarray(full, dtype=np.int64)
    rows = points[candidates]
    total = np.zeros(candidates.size)
    for j in range(n_human):
        total += (rows[:, j] - query[j]) ** 2
    inside_human = total <= radius_sq
    for j in range(n_human, points.shape[1]):
        total += (rows[:, j] - query[j]) ** 2
    return candidates[inside_human], candidates[inside_human & (total <= radius_sq)]
