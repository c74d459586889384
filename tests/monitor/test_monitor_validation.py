"""Case 2 bounds check and the exact hull test (paper Sec. IV-F; ``docs/architecture.md``,
"Terms")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, Delaunay

from interpnav.monitor import in_convex_hull, outside_bounds
from interpnav.types import InterpnavError


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 100_000), dim=st.integers(2, 5), m=st.integers(10, 60))
def test_bounds_check_equals_min_max_over_hull_vertices(seed: int, dim: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(m, dim)) * rng.uniform(0.1, 5.0, dim)
    vertices = points[ConvexHull(points).vertices]
    queries = rng.normal(size=(40, dim)) * 1.5 * points.std(axis=0)
    for q in np.concatenate([queries, points[:5]]):
        by_hull = bool(np.any(q < vertices.min(axis=0)) or np.any(q > vertices.max(axis=0)))
        assert outside_bounds(q, points) == by_hull


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 100_000), dim=st.integers(2, 3), m=st.integers(6, 30))
def test_linear_program_hull_test_agrees_with_delaunay(seed: int, dim: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1.0, 1.0, size=(m, dim))
    triangulation = Delaunay(points)
    hull = ConvexHull(points)
    for q in rng.uniform(-1.2, 1.2, size=(12, dim)):
        # Skip points within 1e-6 of a facet, where tolerances decide.
        margins = hull.equations[:, :-1] @ q + hull.equations[:, -1]
        if np.min(np.abs(margins)) < 1e-6:
            continue
        assert in_convex_hull(q, points) == bool(triangulation.find_simplex(q) >= 0)


def test_hull_test_is_stricter_than_the_bounds_check() -> None:
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    corner = np.array([0.9, 0.9])  # inside the bounding box, outside the hull
    assert not outside_bounds(corner, triangle)
    assert not in_convex_hull(corner, triangle)
    assert in_convex_hull(np.array([0.2, 0.2]), triangle)
    assert in_convex_hull(np.array([0.5, 0.5]), triangle)  # on a facet


def test_bad_point_sets_are_named() -> None:
    with pytest.raises(InterpnavError, match="coordinates"):
        outside_bounds(np.zeros(3), np.zeros((4, 2)))
    with pytest.raises(InterpnavError, match="shape"):
        in_convex_hull(np.zeros(2), np.zeros((0, 2)))
    with pytest.raises(InterpnavError, match="finite"):
        in_convex_hull(np.array([np.nan, 0.0]), np.zeros((3, 2)))
