"""Support polygon geometry in the ground plane (x, y).

The support polygon is the convex hull of the sole corners of the feet in contact. A polygon
*scaled by s* is scaled by s about its area centroid (the paper tests the lift indicator
against the support polygon scaled to 70 %). The area centroid, not the mean of the vertices:
two nearly aligned soles give hull vertices bunched on one side, whose mean is off centre.

Speed: the controller builds a hull of 4-8 sole corners and tests one point against it every
tick. For so few points Andrew's monotone chain in plain Python floats costs a few µs where
SciPy's Qhull costs tens (its set-up dominates); larger point sets and degenerate inputs (fewer
than three hull vertices, for which Qhull raises) go to Qhull. Both give the hull vertices
counter-clockwise without collinear points (the starting vertex may differ).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from .. import jit
from . import kernels

#: A ground point: (x, y, ...) as an array or a sequence of floats (later entries ignored).
Point = np.ndarray | Sequence[float]

#: Point sets up to this size use the monotone chain; larger ones Qhull.
_SMALL_HULL = 32
#: Three points count as collinear when |cross| ≤ this × the product of the two edge lengths
#: (an angle of 1e-12 rad): rounding must not turn a straight edge into a vertex.
_COLLINEAR_TOLERANCE = kernels.COLLINEAR_TOLERANCE


def _turns_left(
    o: tuple[float, float],
    a: tuple[float, float],
    b: tuple[float, float],
    tolerance: float = _COLLINEAR_TOLERANCE,
) -> bool:
    """Whether o → a → b turns strictly counter-clockwise (collinear within tolerance: no)."""
    ax, ay = a[0] - o[0], a[1] - o[1]
    bx, by = b[0] - o[0], b[1] - o[1]
    cross = ax * by - ay * bx
    return cross > tolerance * math.sqrt((ax * ax + ay * ay) * (bx * bx + by * by))


def _monotone_chain(
    points: list[tuple[float, float]], tolerance: float = 0.0
) -> list[tuple[float, float]]:
    """Convex hull vertices, counter-clockwise from the lowest-x point (Andrew's algorithm).

    Built with the exact turn test (``tolerance`` 0): the points are ordered by x, and when
    corners share an x only up to rounding that order is decided by rounding, so a tolerant
    test inside the chain can drop a true outer corner as "collinear". Nearly collinear
    vertices are removed afterwards, on the closed hull (:func:`_drop_collinear`).
    """
    ordered = sorted(points)
    lower: list[tuple[float, float]] = []
    for p in ordered:
        while len(lower) >= 2 and not _turns_left(lower[-2], lower[-1], p, tolerance):
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(ordered):
        while len(upper) >= 2 and not _turns_left(upper[-2], upper[-1], p, tolerance):
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _drop_collinear(hull: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The closed hull without the vertices where it goes straight on (within tolerance)."""
    kept = list(hull)
    changed = True
    while changed and len(kept) > 3:
        changed = False
        for i in range(len(kept)):
            if not _turns_left(kept[i - 1], kept[i], kept[(i + 1) % len(kept)]):
                del kept[i]
                changed = True
                break
    return kept


@dataclass(frozen=True)
class SupportPolygon:
    """A convex polygon, vertices counter-clockwise (n, 2)."""

    vertices: np.ndarray

    @classmethod
    def from_points(cls, points_xy: np.ndarray) -> SupportPolygon:
        """Convex hull of ground points (m, 2 or 3; z ignored)."""
        pts = np.asarray(points_xy, dtype=float)
        if pts.shape[0] <= _SMALL_HULL:
            if _USE_KERNELS:
                # The kernel reads columns 0 and 1 of a C-contiguous (m, ≥ 2) array, so sole
                # corners (m, 3) go in without a copy; it returns no vertices if any is not
                # finite.
                if not (pts.ndim == 2 and pts.shape[1] >= 2 and pts.flags.c_contiguous):
                    pts = np.ascontiguousarray(pts[:, :2])
                vertices = kernels.k_hull(pts)
                if vertices.shape[0] >= 3:
                    return cls(vertices)
            elif np.isfinite(pts[:, :2]).all():
                hull = _drop_collinear(_monotone_chain([(x, y) for x, y, *_ in pts.tolist()]))
                if len(hull) >= 3:
                    return cls(np.array(hull))
        pts = pts[:, :2]
        qhull = ConvexHull(pts)  # raises on degenerate input
        return cls(pts[qhull.vertices])  # Qhull returns 2-D hull vertices counter-clockwise

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid: c = Σ (v_i + v_{i+1}) (v_i × v_{i+1}) / (6 A)."""
        vertices = self.vertices.tolist()
        area2 = cx = cy = 0.0
        x0, y0 = vertices[-1]
        for x1, y1 in vertices:
            cross = x0 * y1 - x1 * y0
            area2 += cross
            cx += (x0 + x1) * cross
            cy += (y0 + y1) * cross
            x0, y0 = x1, y1
        if abs(area2) < 2e-12:
            return self.vertices.mean(axis=0)
        return np.array([cx, cy]) / (3.0 * area2)

    def scaled(self, factor: float) -> SupportPolygon:
        """The polygon scaled by ``factor`` about its area centroid."""
        c = self.centroid
        return SupportPolygon(c + factor * (self.vertices - c))

    def signed_distance(self, point_xy: Point) -> float:
        """Distance from the boundary, negative inside, positive outside (m)."""
        px, py = float(point_xy[0]), float(point_xy[1])
        if _USE_KERNELS:
            return float(kernels.k_signed_distance(self.vertices, px, py))
        vertices = self.vertices.tolist()
        outside = False
        nearest_sq = math.inf
        x0, y0 = vertices[-1]
        for x1, y1 in vertices:
            # Edge (x0, y0) -> (x1, y1); counter-clockwise, so the outward normal is (ey, -ex).
            ex, ey = x1 - x0, y1 - y0
            dx, dy = px - x0, py - y0
            length_sq = ex * ex + ey * ey
            if ey * dx - ex * dy > 0.0:
                outside = True
            t = min(max((dx * ex + dy * ey) / length_sq, 0.0), 1.0)
            rx, ry = dx - t * ex, dy - t * ey
            nearest_sq = min(nearest_sq, rx * rx + ry * ry)
            x0, y0 = x1, y1
        distance = math.sqrt(nearest_sq)
        return distance if outside else -distance

    def contains(self, point_xy: Point) -> bool:
        """Whether the point is inside or on the boundary."""
        return self.signed_distance(point_xy) <= 0.0

    def clamp(self, point_xy: Point) -> np.ndarray:
        """The point itself if inside, else the nearest point of the boundary (2,)."""
        if _USE_KERNELS:
            return kernels.k_clamp(self.vertices, float(point_xy[0]), float(point_xy[1]))
        p = np.asarray(point_xy, dtype=float)[:2]
        if self.contains(p):
            return p.copy()
        start = self.vertices
        edge = np.roll(self.vertices, -1, axis=0) - start
        t = np.clip(
            np.einsum("ij,ij->i", p - start, edge) / np.einsum("ij,ij->i", edge, edge), 0, 1
        )
        candidates = start + t[:, None] * edge
        return candidates[int(np.argmin(np.linalg.norm(candidates - p, axis=1)))]


def soles_polygon(
    positions: Sequence[np.ndarray],
    rotations: Sequence[np.ndarray],
    corners_in_sole: Sequence[np.ndarray],
) -> SupportPolygon:
    """:meth:`SupportPolygon.from_points` of the sole corners ``p_i + c_i R_iᵀ`` of one or more
    soles (``corners_in_sole[i]`` (4, 3) C-contiguous, at pose ``positions[i]`` (3,),
    ``rotations[i]`` (3, 3)), without building the corner array (speed).

    Compiled, the corner products are written as the chain of fused multiply-adds that
    OpenBLAS's small matrix product computes on FMA hardware, so the corners (and the hull)
    are those of the NumPy form bit for bit there, and within rounding elsewhere.
    """
    n = len(positions)
    if _USE_KERNELS and n in (1, 2):
        if n == 1:
            vertices = kernels.k_soles_hull1(positions[0], rotations[0], corners_in_sole[0])
        else:
            vertices = kernels.k_soles_hull2(
                positions[0],
                rotations[0],
                corners_in_sole[0],
                positions[1],
                rotations[1],
                corners_in_sole[1],
            )
        if vertices.shape[0] >= 3:
            return SupportPolygon(vertices)
    return SupportPolygon.from_points(
        np.concatenate(
            [p + c @ r.T for p, r, c in zip(positions, rotations, corners_in_sole, strict=True)]
        )
    )


#: Whether the polygon uses its compiled kernels (:mod:`.kernels`; ``REACTIVE_STEPPING_JIT=0``:
#: plain Python).
_USE_KERNELS = jit.ENABLED
