"""Support polygon geometry in the ground plane (x, y).

The support polygon is the convex hull of the sole corners of the feet in contact (SciPy's Qhull).
A polygon *scaled by s* is scaled by s about its area centroid (the paper tests the lift indicator
against the support polygon scaled to 70 %): the area centroid, not the mean of the vertices, since
two nearly aligned soles give hull vertices bunched on one side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

#: A ground point: (x, y, ...) as an array or a sequence of floats (later entries ignored).
Point = np.ndarray | Sequence[float]


@dataclass(frozen=True)
class SupportPolygon:
    """A convex polygon, vertices counter-clockwise (n, 2)."""

    vertices: np.ndarray

    @classmethod
    def from_points(cls, points_xy: np.ndarray) -> SupportPolygon:
        """Convex hull of ground points (m, 2 or 3; z ignored). Raises ValueError if the points
        are not finite or span no area."""
        pts = np.asarray(points_xy, dtype=float)[:, :2]
        if not np.isfinite(pts).all():
            raise ValueError("support polygon points must be finite")
        try:
            hull = ConvexHull(pts)
        except QhullError as exc:
            raise ValueError(f"support polygon points span no area: {exc}") from None
        return cls(pts[hull.vertices])  # counter-clockwise in 2-D

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid: c = Σ (v_i + v_{i+1}) (v_i × v_{i+1}) / (6 A)."""
        v0 = self.vertices
        v1 = np.roll(v0, -1, axis=0)
        cross = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
        area2 = cross.sum()
        if abs(area2) < 2e-12:
            return v0.mean(axis=0)
        return ((v0 + v1) * cross[:, None]).sum(axis=0) / (3.0 * area2)

    def scaled(self, factor: float) -> SupportPolygon:
        """The polygon scaled by ``factor`` about its area centroid."""
        c = self.centroid
        return SupportPolygon(c + factor * (self.vertices - c))

    def _nearest_on_boundary(self, p: np.ndarray) -> tuple[np.ndarray, bool]:
        """(nearest boundary point, whether p is outside)."""
        start = self.vertices
        edge = np.roll(start, -1, axis=0) - start
        rel = p - start
        # Counter-clockwise: p is outside an edge when it lies to its right (cross < 0).
        outside = bool(np.any(edge[:, 0] * rel[:, 1] - edge[:, 1] * rel[:, 0] < 0.0))
        t = np.clip(np.einsum("ij,ij->i", rel, edge) / np.einsum("ij,ij->i", edge, edge), 0, 1)
        candidates = start + t[:, None] * edge
        return candidates[int(np.argmin(np.linalg.norm(candidates - p, axis=1)))], outside

    def signed_distance(self, point_xy: Point) -> float:
        """Distance from the boundary, negative inside, positive outside (m)."""
        p = np.array([float(point_xy[0]), float(point_xy[1])])
        nearest, outside = self._nearest_on_boundary(p)
        distance = float(np.linalg.norm(nearest - p))
        return distance if outside else -distance

    def contains(self, point_xy: Point) -> bool:
        """Whether the point is inside or on the boundary."""
        return self.signed_distance(point_xy) <= 0.0

    def clamp(self, point_xy: Point) -> np.ndarray:
        """The point itself if inside, else the nearest point of the boundary (2,)."""
        p = np.array([float(point_xy[0]), float(point_xy[1])])
        nearest, outside = self._nearest_on_boundary(p)
        return nearest if outside else p

    def clamp_along_ray(self, origin_xy: Point, point_xy: Point) -> np.ndarray:
        """The point itself if inside; else, if ``origin_xy`` is inside, where the segment from
        the origin to the point leaves the polygon (the direction from the origin kept);
        otherwise the nearest boundary point (:meth:`clamp`).

        With the edges as half-planes n_i · x ≤ b_i (n_i outward), the exit is o + t* d with
        d = p − o and t* = min over edges with n_i · d > 0 of (b_i − n_i · o) / (n_i · d).
        """
        o = np.array([float(origin_xy[0]), float(origin_xy[1])])
        p = np.array([float(point_xy[0]), float(point_xy[1])])
        start = self.vertices
        edge = np.roll(start, -1, axis=0) - start
        normal = np.column_stack((edge[:, 1], -edge[:, 0]))  # outward for counter-clockwise
        offset = np.einsum("ij,ij->i", normal, start)  # b_i
        if np.all(normal @ p <= offset):
            return p
        slack = offset - normal @ o  # ≥ 0 on every edge: o inside
        if np.any(slack < 0.0):
            return self.clamp(p)
        d = p - o
        rate = normal @ d
        leaving = rate > 0.0
        t = float(np.min(slack[leaving] / rate[leaving])) if np.any(leaving) else 1.0
        return o + min(max(t, 0.0), 1.0) * d


#: Sole corners are rounded to this (m) before their hull is taken, so that feet standing still
#: (whose poses jitter at the solver's 1e-9 m) reuse one hull instead of calling Qhull every tick.
HULL_RESOLUTION_M = 1e-4
_HULLS: dict[bytes, SupportPolygon] = {}


def soles_polygon(
    positions: Sequence[np.ndarray],
    rotations: Sequence[np.ndarray],
    corners_in_sole: Sequence[np.ndarray],
) -> SupportPolygon:
    """The convex hull of the sole corners ``p_i + R_i c_ij`` of one or more soles, the corners
    rounded to :data:`HULL_RESOLUTION_M` (a pure function of them, cached)."""
    corners = np.concatenate(
        [p + c @ r.T for p, r, c in zip(positions, rotations, corners_in_sole, strict=True)]
    )[:, :2]
    rounded = np.round(corners / HULL_RESOLUTION_M) * HULL_RESOLUTION_M
    key = rounded.tobytes()
    polygon = _HULLS.get(key)
    if polygon is None:
        polygon = SupportPolygon.from_points(rounded)
        if len(_HULLS) >= 256:
            _HULLS.clear()
        _HULLS[key] = polygon
    return polygon
