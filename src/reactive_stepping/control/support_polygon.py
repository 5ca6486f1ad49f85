"""Support polygon geometry in the ground plane (x, y).

The support polygon is the convex hull of the sole corners of the feet in contact (SciPy's Qhull).
A polygon *scaled by s* is scaled by s about its area centroid (the paper tests the lift
indicator against the support polygon scaled to 70 %). The area centroid, not the mean of the
vertices: two nearly aligned soles give hull vertices bunched on one side, whose mean is off
centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull


@dataclass(frozen=True)
class SupportPolygon:
    """A convex polygon, vertices counter-clockwise (n, 2)."""

    vertices: np.ndarray

    @classmethod
    def from_points(cls, points_xy: np.ndarray) -> SupportPolygon:
        """Convex hull of ground points (m, 2 or 3; z ignored)."""
        pts = np.asarray(points_xy, dtype=float)[:, :2]
        hull = ConvexHull(pts)
        return cls(pts[hull.vertices])  # Qhull returns 2-D hull vertices counter-clockwise

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid: c = Σ (v_i + v_{i+1}) (v_i × v_{i+1}) / (6 A)."""
        v = self.vertices
        w = np.roll(v, -1, axis=0)
        cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        area = cross.sum() / 2.0
        if abs(area) < 1e-12:
            return v.mean(axis=0)
        return ((v + w) * cross[:, None]).sum(axis=0) / (6.0 * area)

    def scaled(self, factor: float) -> SupportPolygon:
        """The polygon scaled by ``factor`` about its area centroid."""
        c = self.centroid
        return SupportPolygon(c + factor * (self.vertices - c))

    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        start = self.vertices
        end = np.roll(self.vertices, -1, axis=0)
        return start, end

    def signed_distance(self, point_xy: np.ndarray) -> float:
        """Distance from the boundary, negative inside, positive outside (m)."""
        p = np.asarray(point_xy, dtype=float)[:2]
        start, end = self._edges()
        edge = end - start
        length = np.linalg.norm(edge, axis=1)
        normal_out = np.column_stack([edge[:, 1], -edge[:, 0]]) / length[:, None]
        offsets = np.einsum("ij,ij->i", p - start, normal_out)
        t = np.clip(np.einsum("ij,ij->i", p - start, edge) / length**2, 0.0, 1.0)
        nearest = start + t[:, None] * edge
        distance = float(np.min(np.linalg.norm(p - nearest, axis=1)))
        return distance if np.any(offsets > 0.0) else -distance

    def contains(self, point_xy: np.ndarray) -> bool:
        """Whether the point is inside or on the boundary."""
        return self.signed_distance(point_xy) <= 0.0
