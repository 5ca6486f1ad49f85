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
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from scipy.spatial import ConvexHull

#: A ground point: (x, y, ...) as an array or a sequence of floats (later entries ignored).
Point = np.ndarray | Sequence[float]

#: Point sets up to this size use the monotone chain; larger ones Qhull.
_SMALL_HULL = 32
#: Three points count as collinear when |cross| ≤ this × the product of the two edge lengths
#: (an angle of 1e-12 rad): rounding must not turn a straight edge into a vertex.
_COLLINEAR_TOLERANCE = 1e-12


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
                vertices = _k_hull(pts)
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
            return float(_k_signed_distance(self.vertices, px, py))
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
            return _k_clamp(self.vertices, float(point_xy[0]), float(point_xy[1]))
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
            vertices = _k_soles_hull1(positions[0], rotations[0], corners_in_sole[0])
        else:
            vertices = _k_soles_hull2(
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


# ------------------------------------------------------------------------- compiled kernels
# The same algorithms as above (monotone chain with the same collinearity tolerance, the
# same distance and nearest-point rules), compiled: the controller builds a hull and tests a
# point against it every tick, and in Python that is some 20 µs of small calls.

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None  # type: ignore[assignment]
else:
    from llvmlite import ir as _llvm_ir
    from numba.core import cgutils as _cgutils
    from numba.core import types as _nb_types
    from numba.extending import intrinsic as _intrinsic

#: Whether the polygon uses its compiled kernels (``REACTIVE_STEPPING_JIT=0``: plain Python).
_USE_KERNELS = numba is not None and os.environ.get("REACTIVE_STEPPING_JIT", "1") != "0"

if _USE_KERNELS:

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_turns_left(  # pragma: no cover - compiled
        ox: float, oy: float, ax: float, ay: float, bx: float, by: float, tolerance: float
    ) -> bool:
        ax, ay = ax - ox, ay - oy
        bx, by = bx - ox, by - oy
        cross = ax * by - ay * bx
        return cross > tolerance * math.sqrt((ax * ax + ay * ay) * (bx * bx + by * by))

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_monotone_chain(  # pragma: no cover - compiled
        points: np.ndarray, tolerance: float
    ) -> np.ndarray:
        """:func:`_monotone_chain` of (m, 2) points: the hull vertices (k, 2), the same ones."""
        m = points.shape[0]
        order = np.arange(m)
        for i in range(1, m):  # insertion sort by (x, y), stable like sorted()
            j = i
            while j > 0:
                a, b = order[j - 1], order[j]
                if points[a, 0] > points[b, 0] or (
                    points[a, 0] == points[b, 0] and points[a, 1] > points[b, 1]
                ):
                    order[j - 1], order[j] = b, a
                    j -= 1
                else:
                    break
        chain = np.empty(2 * m + 1, dtype=np.int64)
        k = 0
        for i in range(m):  # lower hull
            p = order[i]
            while k >= 2 and not _k_turns_left(
                points[chain[k - 2], 0],
                points[chain[k - 2], 1],
                points[chain[k - 1], 0],
                points[chain[k - 1], 1],
                points[p, 0],
                points[p, 1],
                tolerance,
            ):
                k -= 1
            chain[k] = p
            k += 1
        lower = k
        start = k
        k_upper = 0
        for i in range(m - 1, -1, -1):  # upper hull
            p = order[i]
            while k_upper >= 2 and not _k_turns_left(
                points[chain[start + k_upper - 2], 0],
                points[chain[start + k_upper - 2], 1],
                points[chain[start + k_upper - 1], 0],
                points[chain[start + k_upper - 1], 1],
                points[p, 0],
                points[p, 1],
                tolerance,
            ):
                k_upper -= 1
            chain[start + k_upper] = p
            k_upper += 1
        n_lower = max(lower - 1, 0)
        n_upper = max(k_upper - 1, 0)
        vertices = np.empty((n_lower + n_upper, 2))
        for i in range(n_lower):
            vertices[i, 0] = points[chain[i], 0]
            vertices[i, 1] = points[chain[i], 1]
        for i in range(n_upper):
            vertices[n_lower + i, 0] = points[chain[start + i], 0]
            vertices[n_lower + i, 1] = points[chain[start + i], 1]
        return vertices

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_drop_collinear(vertices: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
        """:func:`_drop_collinear` of (k, 2) hull vertices: the same vertices kept."""
        kept = list(range(vertices.shape[0]))
        changed = True
        while changed and len(kept) > 3:
            changed = False
            n = len(kept)
            for i in range(n):
                o, a, b = kept[i - 1], kept[i], kept[(i + 1) % n]
                if not _k_turns_left(
                    vertices[o, 0],
                    vertices[o, 1],
                    vertices[a, 0],
                    vertices[a, 1],
                    vertices[b, 0],
                    vertices[b, 1],
                    _COLLINEAR_TOLERANCE,
                ):
                    kept.pop(i)
                    changed = True
                    break
        out = np.empty((len(kept), 2))
        for i in range(len(kept)):
            out[i, 0] = vertices[kept[i], 0]
            out[i, 1] = vertices[kept[i], 1]
        return out

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_hull(points: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
        """The hull vertices of :meth:`SupportPolygon.from_points`' small-set path, (k, 2), from
        columns 0 and 1 of (m, ≥ 2) points; none (0, 2) if a coordinate is not finite."""
        for i in range(points.shape[0]):
            if not (np.isfinite(points[i, 0]) and np.isfinite(points[i, 1])):
                return np.empty((0, 2))
        return _k_drop_collinear(_k_monotone_chain(points, 0.0))

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_signed_distance(  # pragma: no cover - compiled
        vertices: np.ndarray, px: float, py: float
    ) -> float:
        """:meth:`SupportPolygon.signed_distance`."""
        n = vertices.shape[0]
        outside = False
        nearest_sq = math.inf
        x0, y0 = vertices[n - 1, 0], vertices[n - 1, 1]
        for i in range(n):
            x1, y1 = vertices[i, 0], vertices[i, 1]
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

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_clamp(  # pragma: no cover - compiled
        vertices: np.ndarray, px: float, py: float
    ) -> np.ndarray:
        """:meth:`SupportPolygon.clamp`: the point if inside, else the nearest boundary point
        (the first edge's, on a tie, as np.argmin)."""
        out = np.empty(2)
        if _k_signed_distance(vertices, px, py) <= 0.0:
            out[0], out[1] = px, py
            return out
        n = vertices.shape[0]
        best = math.inf
        for i in range(n):
            sx, sy = vertices[i, 0], vertices[i, 1]
            j = (i + 1) % n
            ex, ey = vertices[j, 0] - sx, vertices[j, 1] - sy
            t = ((px - sx) * ex + (py - sy) * ey) / (ex * ex + ey * ey)
            t = min(max(t, 0.0), 1.0)
            cx, cy = sx + t * ex, sy + t * ey
            distance = math.sqrt((cx - px) ** 2 + (cy - py) ** 2)
            if distance < best:
                best = distance
                out[0], out[1] = cx, cy
        return out

    def _fma_typer(typingctx, a, b, c):  # pragma: no cover - compiled
        """a * b + c rounded once (LLVM's fma: the FMA instruction, or libm's fma)."""
        signature = _nb_types.float64(_nb_types.float64, _nb_types.float64, _nb_types.float64)

        def codegen(context, builder, sig, args):
            double = _llvm_ir.DoubleType()
            function = _cgutils.get_or_insert_function(
                builder.module,
                _llvm_ir.FunctionType(double, (double, double, double)),
                "llvm.fma.f64",
            )
            return builder.call(function, args)

        return signature, codegen

    #: The intrinsic, typed for mypy as what it is inside a kernel.
    _fma = cast("Callable[[float, float, float], float]", _intrinsic(_fma_typer))

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_sole_corners_xy(  # pragma: no cover - compiled
        out: np.ndarray, row: int, p: np.ndarray, r: np.ndarray, c: np.ndarray
    ) -> None:
        """Rows ``row``.. of ``out``: x, y of p + c Rᵀ, each product as OpenBLAS's fma chain."""
        for j in range(c.shape[0]):
            for i in range(2):
                out[row + j, i] = p[i] + _fma(
                    c[j, 2], r[i, 2], _fma(c[j, 1], r[i, 1], c[j, 0] * r[i, 0])
                )

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_soles_hull1(  # pragma: no cover - compiled
        p0: np.ndarray, r0: np.ndarray, c0: np.ndarray
    ) -> np.ndarray:
        """:func:`soles_polygon`'s vertices for one sole."""
        points = np.empty((c0.shape[0], 2))
        _k_sole_corners_xy(points, 0, p0, r0, c0)
        return _k_hull(points)

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_soles_hull2(  # pragma: no cover - compiled
        p0: np.ndarray,
        r0: np.ndarray,
        c0: np.ndarray,
        p1: np.ndarray,
        r1: np.ndarray,
        c1: np.ndarray,
    ) -> np.ndarray:
        """:func:`soles_polygon`'s vertices for two soles."""
        points = np.empty((c0.shape[0] + c1.shape[0], 2))
        _k_sole_corners_xy(points, 0, p0, r0, c0)
        _k_sole_corners_xy(points, c0.shape[0], p1, r1, c1)
        return _k_hull(points)
