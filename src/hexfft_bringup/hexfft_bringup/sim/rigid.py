"""Rigid-body helpers of the fake robot: least-squares fit and support polygon (pure).

Rotations are 3x3 matrices that map body coordinates to world coordinates
(``p_world = R @ p_body + t``); conversions between rotations, Euler angles and quaternions are
:mod:`hexfft_interfaces.transforms`.
"""

import math

import numpy as np


def fit_rigid(body_points, world_points, min_extent_m=1e-3):
    """Least-squares rigid transform that maps body points onto world points (Kabsch).

    Finds ``R, t`` minimising ``sum_i |R @ b_i + t - w_i|^2`` with ``R`` a proper rotation.

    Parameters
    ----------
    body_points : array_like, shape (N, 3)
        Points in the body frame (m), N >= 3 and not collinear.
    world_points : array_like, shape (N, 3)
        The same points in the world frame (m).
    min_extent_m : float
        Minimum RMS spread (m) of the points across their best-fit line; below it the
        rotation about that line is undetermined.

    Returns
    -------
    R : numpy.ndarray, shape (3, 3)
    t : numpy.ndarray, shape (3,)
        World position (m) of the body origin.

    Raises
    ------
    ValueError
        For mismatched shapes, fewer than 3 points, or (nearly) collinear points.
    """
    b = np.asarray(body_points, dtype=np.float64)
    w = np.asarray(world_points, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 3 or b.shape != w.shape:
        raise ValueError(f'body_points and world_points must both be (N, 3), got {b.shape} '
                         f'and {w.shape}')
    fit = try_fit_rigid(b, w, min_extent_m)
    if fit is None:
        raise ValueError('a rigid fit needs at least 3 points that are not collinear')
    return fit


def try_fit_rigid(b, w, min_extent_m=1e-3):
    """:func:`fit_rigid` for validated float (N, 3) arrays; None when the fit is undetermined.

    The spread test reuses the SVD of the cross-covariance: for matching point sets its
    singular values are N times the squared RMS spreads along the principal axes.
    """
    n = b.shape[0]
    if n < 3:
        return None
    bc = b.sum(axis=0) / n
    wc = w.sum(axis=0) / n
    H = (b - bc).T @ (w - wc)
    U, S, Vt = np.linalg.svd(H)
    if S[1] < n * min_extent_m * min_extent_m:
        return None
    d = np.linalg.det(Vt.T @ U.T)
    if d < 0:
        Vt = Vt.copy()
        Vt[2] = -Vt[2]
    R = Vt.T @ U.T
    return R, wc - R @ bc


def is_well_spread(points, min_extent_m=1e-3):
    """Whether points span a plane: RMS spread across their best-fit line >= ``min_extent_m``.

    Parameters
    ----------
    points : array_like, shape (N, 3)
    min_extent_m : float
        Minimum spread (m).
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] < 3:
        return False
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    return bool(s[1] / math.sqrt(p.shape[0]) >= min_extent_m)


def support_margin(points_xy, query_xy):
    """Signed distance (m) from a point to the edge of the convex hull of support points.

    Parameters
    ----------
    points_xy : array_like, shape (N, 2)
        Stance foot positions on the ground (m).
    query_xy : array_like, shape (2,)
        The point to test, e.g. the body centre's ground projection (m).

    Returns
    -------
    float
        Positive inside the support polygon, negative outside; ``-inf`` for fewer than 3
        points or a degenerate (collinear) hull.
    """
    q = np.asarray(query_xy, dtype=np.float64)
    edges = _edge_distances(points_xy, q)
    if edges is None:
        return -math.inf
    hull, _, cross = edges
    if np.all(cross >= 0):
        return float(cross.min())
    return -float(min(_segment_distance(q, a, b)
                      for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True)))


def tipping_edge(points_xy, query_xy):
    """The support-polygon edge a point lies beyond: the axis a body would tip over.

    Parameters are those of :func:`support_margin` (stance feet (N, 2) m, and the body
    centre's ground projection (2,) m).

    Returns
    -------
    tuple of int or None
        Indices ``(i, j)`` into ``points_xy`` of the hull edge whose line the point lies
        furthest outside of, ordered counter-clockwise (the outside is to the right of
        ``i -> j``); None when the point lies inside the polygon or there is no polygon (fewer
        than 3 points, or collinear ones).
    """
    edges = _edge_distances(points_xy, query_xy)
    if edges is None:
        return None
    _, index, cross = edges
    k = int(np.argmin(cross))
    if cross[k] >= 0:
        return None
    return index[k], index[(k + 1) % len(index)]


def _edge_distances(points_xy, query_xy):
    """Counter-clockwise hull of the points, the index of each hull vertex in ``points_xy``,
    and the signed distance (m) of the query from each edge's line (positive inside); None
    for fewer than 3 points or a collinear hull."""
    pts = np.asarray(points_xy, dtype=np.float64)
    q = np.asarray(query_xy, dtype=np.float64)
    if pts.shape[0] < 3:
        return None
    index = _convex_hull(pts)
    if len(index) < 3:
        return None
    hull = pts[index]
    edge = np.roll(hull, -1, axis=0) - hull
    cross = (edge[:, 0] * (q[1] - hull[:, 1]) - edge[:, 1] * (q[0] - hull[:, 0])) / \
        np.hypot(edge[:, 0], edge[:, 1])
    return hull, index, cross


def _segment_distance(q, a, b):
    ab = b - a
    s = np.clip(np.dot(q - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(q - (a + s * ab)))


def _convex_hull(pts):
    """Indices into ``pts`` (N, 2) of its counter-clockwise convex hull (Andrew's monotone
    chain; plain Python floats: the fake robot calls this every physics step)."""
    xy = pts.tolist()
    order = sorted(range(len(xy)), key=lambda i: (xy[i][0], xy[i][1]))

    def cross(o, a, b):
        (ox, oy), (ax, ay), (bx, by) = xy[o], xy[a], xy[b]
        return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)

    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 1e-15:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 1e-15:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]
