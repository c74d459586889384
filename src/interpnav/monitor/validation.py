"""Online validation checks (paper Sec. IV-F, corrected as ``docs/architecture.md``, "Terms", says).

The paper's Case 2 compares an observation with the per-attribute min/max of the convex hull of
the local data. A hull's vertices are points of the set and every point of the set lies inside
the hull, so those extremes are exactly the per-attribute min/max of the points: a bounding-box
test, no Quickhull needed. :func:`in_convex_hull` is the true hull-membership test, as a linear
feasibility program (is the point a convex combination of the points?) solved by HiGHS.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from interpnav.types import FloatArray, InterpnavError

__all__ = ["in_convex_hull", "outside_bounds"]


def _as_points(point: FloatArray, points: FloatArray) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(point, dtype=np.float64).reshape(-1)
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise InterpnavError(f"the point set must have shape (m >= 1, k), got {pts.shape}")
    if pts.shape[1] != p.shape[0]:
        raise InterpnavError(
            f"the point has {p.shape[0]} coordinates but the point set has {pts.shape[1]}"
        )
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(pts))):
        raise InterpnavError("the point and the point set must be finite")
    return p, pts


def outside_bounds(point: FloatArray, points: FloatArray) -> bool:
    """Whether ``point`` (shape (k,)) lies outside the per-coordinate [min, max] of ``points``.

    Parameters
    ----------
    point : array of shape (k,)
    points : array of shape (m, k)

    Returns
    -------
    bool
        True when any coordinate is below the minimum or above the maximum of that column.
    """
    p, pts = _as_points(point, points)
    return bool(np.any(p < pts.min(axis=0)) or np.any(p > pts.max(axis=0)))


def in_convex_hull(point: FloatArray, points: FloatArray) -> bool:
    """Exact membership of ``point`` in the convex hull of ``points`` (a linear program).

    Feasibility of ``lambda >= 0, sum(lambda) = 1, points.T @ lambda = point``, solved with
    ``scipy.optimize.linprog(method="highs")`` at HiGHS's default tolerances (1e-7), so points
    on the boundary count as inside.

    Parameters
    ----------
    point : array of shape (k,)
    points : array of shape (m, k)

    Returns
    -------
    bool
    """
    p, pts = _as_points(point, points)
    m = pts.shape[0]
    a_eq = np.vstack([pts.T, np.ones((1, m))])
    b_eq = np.concatenate([p, [1.0]])
    result = linprog(np.zeros(m), A_eq=a_eq, b_eq=b_eq, bounds=(0.0, None), method="highs")
    if result.status == 0:
        return True
    if result.status == 2:
        return False
    raise InterpnavError(f"the hull-membership program failed: {result.message}")
