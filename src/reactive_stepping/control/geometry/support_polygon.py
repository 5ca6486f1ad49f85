"""Support polygon geometry in the ground plane (x, y).

The support polygon is the convex hull of the sole corners of the feet in contact (Andrew's
monotone chain). A polygon *scaled by s* is scaled by s about its area centroid (the paper tests
the lift indicator against the support polygon scaled to 70 %): the area centroid, not the mean of
the vertices, since two nearly aligned soles give hull vertices bunched on one side.

The polygons are small (4 sole corners per foot, at most 8 vertices), so the hull and the point
tests work on plain Python floats: a NumPy call costs more than the arithmetic of a whole polygon.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: A ground point: (x, y, ...) as an array or a sequence of floats (later entries ignored).
Point = np.ndarray | Sequence[float]

#: The points span no area if twice the hull's area is at most this fraction of the square of
#: their bounding box's larger side (rounding leaves about 1e-16 of it for collinear points).
FLAT_HULL_TOLERANCE = 1e-12


def convex_hull(points: Sequence[Sequence[float]]) -> list[tuple[float, float]]:
    """The convex hull of ground points, pairs of floats (x, y), counter-clockwise from the point
    of least (x, y), without repeated or collinear vertices. Raises ValueError if the points are
    not finite or span no area."""
    pts: list[tuple[float, float]] = sorted(map(tuple, points))  # type: ignore[arg-type]
    if not all(math.isfinite(x) and math.isfinite(y) for x, y in pts):
        raise ValueError("support polygon points must be finite")

    # Andrew's monotone chain, the lower then the upper half: only left turns are kept (a point
    # that makes a right turn, runs straight on or repeats the last one pops it).
    hull: list[tuple[float, float]] = []
    for ordered in (pts, pts[::-1]):
        kept: list[tuple[float, float]] = []
        for point in ordered:
            x, y = point
            while len(kept) >= 2:
                ax, ay = kept[-2]
                bx, by = kept[-1]
                if (bx - ax) * (y - ay) - (by - ay) * (x - ax) > 0.0:
                    break
                kept.pop()
            kept.append(point)
        hull += kept[:-1]
    if len(hull) < 3:
        raise ValueError("support polygon points span no area: they are collinear")
    ys = [y for _, y in hull]
    extent = max(pts[-1][0] - pts[0][0], max(ys) - min(ys))
    if _twice_area(hull) <= FLAT_HULL_TOLERANCE * extent * extent:
        raise ValueError("support polygon points span no area: they are nearly collinear")
    return hull


def _twice_area(xy: Sequence[tuple[float, float]]) -> float:
    """Σ v_i × v_{i+1}: twice the signed area (positive counter-clockwise)."""
    total = 0.0
    x0, y0 = xy[-1]
    for x1, y1 in xy:
        total += x0 * y1 - x1 * y0
        x0, y0 = x1, y1
    return total


@dataclass(frozen=True)
class SupportPolygon:
    """A convex polygon, vertices counter-clockwise (n, 2)."""

    vertices: np.ndarray
    #: the vertices as plain floats, for the point tests
    _xy: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)
    #: whether an edge has no length (a polygon scaled to a point): distances are then NaN
    _flat: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._set_xy(tuple((x, y) for x, y in self.vertices.tolist()))

    def _set_xy(self, xy: tuple[tuple[float, float], ...]) -> None:
        object.__setattr__(self, "_xy", xy)
        x0, y0 = xy[-1] if xy else (0.0, 0.0)
        flat = False
        for x1, y1 in xy:
            ex, ey = x1 - x0, y1 - y0
            flat = flat or ex * ex + ey * ey == 0.0
            x0, y0 = x1, y1
        object.__setattr__(self, "_flat", flat)

    @classmethod
    def from_points(cls, points_xy: np.ndarray | Sequence[Sequence[float]]) -> SupportPolygon:
        """Convex hull of ground points (m, 2 or 3; z ignored). Raises ValueError if the points
        are not finite or span no area."""
        pts = np.asarray(points_xy, dtype=float)
        if pts.ndim != 2 or pts.shape[1] < 2:
            raise ValueError(f"support polygon points must be (m, 2 or 3), not {pts.shape}")
        return cls._of_hull(convex_hull(pts[:, :2].tolist()))

    @classmethod
    def _of_hull(cls, hull: list[tuple[float, float]]) -> SupportPolygon:
        """The polygon of :func:`convex_hull`'s vertices (without converting them back)."""
        polygon = cls.__new__(cls)
        object.__setattr__(polygon, "vertices", np.array(hull))
        polygon._set_xy(tuple(hull))
        return polygon

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid: c = Σ (v_i + v_{i+1}) (v_i × v_{i+1}) / (6 A)."""
        return np.array(self._centroid_xy())

    def _centroid_xy(self) -> tuple[float, float]:
        xy = self._xy
        area2 = sx = sy = 0.0
        x0, y0 = xy[0]
        for x1, y1 in xy[1:] + xy[:1]:  # the edges v_i → v_{i+1} from the first vertex on
            cross = x0 * y1 - x1 * y0
            area2 += cross
            sx += (x0 + x1) * cross
            sy += (y0 + y1) * cross
            x0, y0 = x1, y1
        if abs(area2) < 2e-12:
            return sum(x for x, _ in xy) / len(xy), sum(y for _, y in xy) / len(xy)
        return sx / (3.0 * area2), sy / (3.0 * area2)

    def scaled(self, factor: float) -> SupportPolygon:
        """The polygon scaled by ``factor`` about its area centroid."""
        cx, cy = self._centroid_xy()
        polygon = SupportPolygon.__new__(SupportPolygon)
        xy = tuple((cx + factor * (x - cx), cy + factor * (y - cy)) for x, y in self._xy)
        object.__setattr__(polygon, "vertices", np.array(xy))
        polygon._set_xy(xy)
        return polygon

    def _outside(self, px: float, py: float) -> bool:
        """Whether p lies strictly to the right of an edge (counter-clockwise: outside)."""
        xy = self._xy
        x0, y0 = xy[-1]
        for x1, y1 in xy:
            if (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0) < 0.0:
                return True
            x0, y0 = x1, y1
        return False

    def _nearest_on_boundary(self, px: float, py: float) -> tuple[float, float, float]:
        """(x, y, distance) of the nearest boundary point: the nearest of each edge's nearest
        points, the first on ties; NaN if an edge has no length (a polygon scaled to a point)
        or p is not finite."""
        xy = self._xy
        best = (math.nan, math.nan, math.inf)
        for i, (x0, y0) in enumerate(xy):
            x1, y1 = xy[i + 1] if i + 1 < len(xy) else xy[0]
            ex, ey = x1 - x0, y1 - y0
            length2 = ex * ex + ey * ey
            if length2 == 0.0:
                return math.nan, math.nan, math.nan
            t = ((px - x0) * ex + (py - y0) * ey) / length2
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            cx, cy = x0 + t * ex, y0 + t * ey
            dx, dy = cx - px, cy - py
            distance = math.sqrt(dx * dx + dy * dy)
            if math.isnan(distance):
                return cx, cy, distance
            if distance < best[2]:
                best = (cx, cy, distance)
        return best

    def signed_distance(self, point_xy: Point) -> float:
        """Distance from the boundary, negative inside, positive outside (m)."""
        px, py = float(point_xy[0]), float(point_xy[1])
        distance = self._nearest_on_boundary(px, py)[2]
        return distance if self._outside(px, py) else -distance

    def contains(self, point_xy: Point) -> bool:
        """Whether the point is inside or on the boundary: ``signed_distance <= 0``, False for a
        point that is not finite."""
        px, py = float(point_xy[0]), float(point_xy[1])
        if self._flat or not (math.isfinite(px) and math.isfinite(py)):
            return False  # the distance is NaN
        if not self._outside(px, py):
            return True
        # A rounding-level right turn of a point on the boundary: the distance is exactly 0.
        return self._nearest_on_boundary(px, py)[2] <= 0.0

    def clamp(self, point_xy: Point) -> np.ndarray:
        """The point itself if inside, else the nearest point of the boundary (2,)."""
        px, py = float(point_xy[0]), float(point_xy[1])
        if self._outside(px, py):
            cx, cy, _ = self._nearest_on_boundary(px, py)
            return np.array([cx, cy])
        return np.array([px, py])

    def clamp_along_ray(self, origin_xy: Point, point_xy: Point) -> np.ndarray:
        """The point itself if inside; else, if ``origin_xy`` is inside, where the segment from
        the origin to the point leaves the polygon (the direction from the origin kept);
        otherwise the nearest boundary point (:meth:`clamp`).

        With the edges as half-planes n_i · x ≤ b_i (n_i outward), the exit is o + t* d with
        d = p − o and t* = min over edges with n_i · d > 0 of (b_i − n_i · o) / (n_i · d).
        """
        ox, oy = float(origin_xy[0]), float(origin_xy[1])
        px, py = float(point_xy[0]), float(point_xy[1])
        xy = self._xy
        # Outward normals n_i = (e_y, −e_x) of the edges e_i = v_{i+1} − v_i; b_i = n_i · v_i.
        planes = []
        for i, (x0, y0) in enumerate(xy):
            x1, y1 = xy[i + 1] if i + 1 < len(xy) else xy[0]
            nx, ny = y1 - y0, x0 - x1
            planes.append((nx, ny, nx * x0 + ny * y0))
        if all(nx * px + ny * py <= b for nx, ny, b in planes):
            return np.array([px, py])
        slacks = [b - (nx * ox + ny * oy) for nx, ny, b in planes]  # ≥ 0 on every edge: o inside
        if any(s < 0.0 for s in slacks):
            return self.clamp((px, py))
        dx, dy = px - ox, py - oy
        t = math.inf
        for (nx, ny, _), slack in zip(planes, slacks, strict=True):
            rate = nx * dx + ny * dy
            if rate > 0.0:
                t = min(t, slack / rate)
        if t == math.inf:
            t = 1.0
        t = min(max(t, 0.0), 1.0)
        return np.array([ox + t * dx, oy + t * dy])


#: Sole corners are rounded to this (m) before their hull is taken: feet standing still (whose
#: poses jitter at the solver's 1e-9 m) give the same polygon every tick.
HULL_RESOLUTION_M = 1e-4


def soles_polygon(
    positions: Sequence[np.ndarray],
    rotations: Sequence[np.ndarray],
    corners_in_sole: Sequence[np.ndarray],
) -> SupportPolygon:
    """The convex hull of the sole corners ``p_i + R_i c_ij`` of one or more soles, the corners
    rounded to :data:`HULL_RESOLUTION_M` (half to even, as ``np.round``)."""
    corners = []
    for p, r, c in zip(positions, rotations, corners_in_sole, strict=True):
        px, py, _ = p.tolist()
        (r00, r01, r02), (r10, r11, r12), _ = r.tolist()
        for cx, cy, cz in c.tolist():
            x = px + (r00 * cx + r01 * cy + r02 * cz)
            y = py + (r10 * cx + r11 * cy + r12 * cz)
            if not (math.isfinite(x) and math.isfinite(y)):  # round() would refuse them
                raise ValueError("support polygon points must be finite")
            corners.append(
                (
                    round(x / HULL_RESOLUTION_M) * HULL_RESOLUTION_M,
                    round(y / HULL_RESOLUTION_M) * HULL_RESOLUTION_M,
                )
            )
    return SupportPolygon._of_hull(convex_hull(corners))
