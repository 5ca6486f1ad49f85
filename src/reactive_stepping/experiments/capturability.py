"""Linear-inverted-pendulum capturability bounds for a robot (DESIGN.md §5, Koolen et al. 2012).

The largest push a robot of CoM height z₀, sole size, step-length limit l_max and step time Δt_s
can recover in the LIP model, as a CoM velocity change Δv (m/s), per push direction.

LIP, horizontal plane: r̈ = ω² (r − p), ω = √(g/z₀), with the CoP p anywhere in the support
polygon; the instantaneous capture point (ICP) ξ = r + ṙ/ω obeys ξ̇ = ω (ξ − p).

Reaches, along the unit push direction u(θ) = (cos θ, sin θ) (0° forward, 90° left):

- no step: the ICP must stay in the standing support polygon (both soles). From rest, the ICP
  starts at the CoM's ground point c and moves along u, so the reach is the ray distance
  d_ds(θ) from c to the polygon's boundary along u;
- stepping: the CoP is held at the edge of the stance sole, r(θ) ahead of its centre along u
  (ray distance from the sole centre to its rectangle's boundary,
  r(θ) = min(a/|cos θ|, b/|sin θ|), a and b the half length and width). The largest capturable
  ICP-to-ankle distance with N steps is (Koolen's recursion, 1-D along u)

      d₀ = r,   d_N = r + (d_{N−1} − r + l_max) e^{−ωΔt_s},   d_∞ = r + l_max/(e^{ωΔt_s} − 1).

  From standing, the best stance foot is the one farthest ahead of c along u, by
  s(θ) = max_f (p_f − c)·u (the other foot steps, across if need be: the LIP knows no legs).
  The ICP starts s(θ) behind that ankle, so the push may move it by d_N + s(θ). Offsets
  across u are ignored (1-D model), and a stepping bound is never below the no-step one
  (stepping is optional).

An instantaneous push is capturable up to Δv = ω d (d the reach above). A constant force F
acting for T seconds on mass m (a = F/m, Δv = aT), with the CoP already at the reach d:
e = ξ − p obeys ė = ω e + a/ω, e(0) = −d, so e(T) = (a/ω² − d) e^{ωT} − a/ω² ≤ 0 (and e stays
≤ 0 after the push) iff

    Δv = a T ≤ ω² T d / (1 − e^{−ωT}).

With z₀ = 0.8 m, r = 0.1 m, l_max = 0.6 m, Δt_s = 0.4 s and T = 0.5 s this gives 0.74 m/s with no
step and 1.84 / 2.11 / 2.20 m/s with 1 / 2 / unlimited steps (DESIGN §5; the step recursion
applied to the push as if it were instantaneous, as there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError, require_non_negative, require_positive
from ..model.dynamics import STANDARD_GRAVITY

#: Step counts the bounds are reported for (``None`` = unlimited).
STEP_COUNTS: tuple[int | None, ...] = (0, 1, 2, None)


def omega_radps(com_height_m: float) -> float:
    """LIP natural frequency ω = √(g/z₀) (rad/s)."""
    return math.sqrt(STANDARD_GRAVITY / require_positive("com_height_m", com_height_m))


def capturable_distance_m(
    reach_m: float,
    max_step_length_m: float,
    step_time_s: float,
    omega: float,
    steps: int | None,
) -> float:
    """d_N (``steps`` = N) or d_∞ (``steps`` = None), Koolen's recursion (module docstring)."""
    r = require_non_negative("reach_m", reach_m)
    l_max = require_non_negative("max_step_length_m", max_step_length_m)
    decay = math.exp(-omega * require_positive("step_time_s", step_time_s))
    if steps is None:
        return r + l_max * decay / (1.0 - decay)  # = r + l_max / (e^{ωΔt} − 1)
    if steps < 0:
        raise InvalidInputError(f"steps must be >= 0 or None, got {steps!r}")
    d = r
    for _ in range(steps):
        d = r + (d - r + l_max) * decay
    return d


def push_factor(omega: float, duration_s: float) -> float:
    """Δv per metre of reach (1/s): ω for an instantaneous push, ω² T / (1 − e^{−ωT}) for a
    constant force lasting T (the limit T → 0 is ω)."""
    t = require_non_negative("duration_s", duration_s)
    x = omega * t
    if x < 1e-9:
        return omega
    return omega * x / -math.expm1(-x)


def rectangle_reach_m(half_length_m: float, half_width_m: float, direction_deg: float) -> float:
    """Ray distance from a rectangle's centre to its boundary along θ (rectangle frame):
    min(a/|cos θ|, b/|sin θ|)."""
    angle = math.radians(direction_deg)
    c, s = abs(math.cos(angle)), abs(math.sin(angle))
    along = half_length_m / c if c > 1e-12 else math.inf
    across = half_width_m / s if s > 1e-12 else math.inf
    return min(along, across)


def ray_exit_distance_m(
    vertices_xy: np.ndarray, origin_xy: np.ndarray, direction_deg: float
) -> float:
    """Distance from ``origin_xy`` (inside) along θ to the boundary of a convex polygon
    (vertices counter-clockwise): the smallest positive t with n_i·(o + t u − v_i) = 0 over
    the edges whose outward normal n_i faces u."""
    angle = math.radians(direction_deg)
    u = np.array([math.cos(angle), math.sin(angle)])
    vertices = np.asarray(vertices_xy, dtype=float)
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])  # outward for counter-clockwise
    best = math.inf
    for n, v in zip(normals, vertices, strict=True):
        facing = float(n @ u)
        if facing > 1e-12:
            best = min(best, float(n @ (v - origin_xy)) / facing)
    if not math.isfinite(best) or best < 0.0:
        raise InvalidInputError(f"point {origin_xy} is not inside the polygon")
    return best


@dataclass(frozen=True)
class CapturabilityBounds:
    """A robot's LIP quantities and its per-direction bounds.

    Attributes:
        com_height_m: z₀, the standing CoM height.
        mass_kg: total mass (to convert Δv to impulse).
        sole_half_length_m / sole_half_width_m: the stance sole (sole frame = world at stance).
        com_xy_m: the standing CoM's ground point c (2,).
        feet_xy_m: each foot's standing sole centre (name -> (2,)).
        polygon_xy_m: the standing support polygon (n, 2), counter-clockwise.
        max_step_length_m: l_max.
        step_time_s: Δt_s.
    """

    com_height_m: float
    mass_kg: float
    sole_half_length_m: float
    sole_half_width_m: float
    com_xy_m: np.ndarray
    feet_xy_m: dict[str, np.ndarray]
    polygon_xy_m: np.ndarray
    max_step_length_m: float
    step_time_s: float

    @property
    def omega_radps(self) -> float:
        return omega_radps(self.com_height_m)

    def no_step_reach_m(self, direction_deg: float) -> float:
        """d_ds(θ): ray distance from c to the standing support polygon's boundary."""
        return ray_exit_distance_m(self.polygon_xy_m, self.com_xy_m, direction_deg)

    def stance_reach_m(self, direction_deg: float) -> float:
        """r(θ): ray distance from the stance sole centre to the sole's edge."""
        return rectangle_reach_m(self.sole_half_length_m, self.sole_half_width_m, direction_deg)

    def stance_lead_m(self, direction_deg: float) -> float:
        """s(θ) = max_f (p_f − c)·u: how far the best stance foot is ahead of c along u."""
        angle = math.radians(direction_deg)
        u = np.array([math.cos(angle), math.sin(angle)])
        return max(float(u @ (p - self.com_xy_m)) for p in self.feet_xy_m.values())

    def reach_m(self, direction_deg: float, steps: int | None) -> float:
        """Capturable ICP displacement from standing along θ with ``steps`` steps (m)."""
        no_step = self.no_step_reach_m(direction_deg)
        if steps == 0:
            return no_step
        stepping = capturable_distance_m(
            self.stance_reach_m(direction_deg),
            self.max_step_length_m,
            self.step_time_s,
            self.omega_radps,
            steps,
        ) + self.stance_lead_m(direction_deg)
        return max(no_step, stepping)

    def delta_v_mps(self, direction_deg: float, steps: int | None, duration_s: float) -> float:
        """Largest capturable Δv (m/s) for a push of ``duration_s`` (0: instantaneous)."""
        return push_factor(self.omega_radps, duration_s) * self.reach_m(direction_deg, steps)

    def force_n(self, direction_deg: float, steps: int | None, duration_s: float) -> float:
        """The constant force (N) of that Δv over ``duration_s`` (> 0): F = m Δv / T."""
        duration = require_positive("duration_s", duration_s)
        return self.mass_kg * self.delta_v_mps(direction_deg, steps, duration) / duration

    def table(self, direction_deg: float, duration_s: float) -> dict[str, float]:
        """{"no_step", "one_step", "two_steps", "n_steps"}: Δv bounds (m/s) along θ."""
        names = ("no_step", "one_step", "two_steps", "n_steps")
        return {
            name: self.delta_v_mps(direction_deg, steps, duration_s)
            for name, steps in zip(names, STEP_COUNTS, strict=True)
        }


def robot_bounds(
    robot: str,
    max_step_length_m: float | None = None,
    step_time_s: float = 0.4,
    max_step_length_leg_lengths: float | None = None,
) -> CapturabilityBounds:
    """The bounds of a shipped robot: z₀ and the feet from its standing configuration.

    l_max is ``max_step_length_m``, or else ``max_step_length_leg_lengths`` (default: the
    stepping controller's ``stepping.max_step_length_leg_lengths``) × the robot's leg length.
    """
    from ..control.config import SteppingConfig
    from ..control.geometry.support_polygon import SupportPolygon
    from ..model.description import load_robot
    from ..model.dynamics import RobotModel

    description = load_robot(robot)
    model = RobotModel(description)
    if max_step_length_m is None:
        fraction = max_step_length_leg_lengths
        if fraction is None:
            fraction = SteppingConfig().max_step_length_leg_lengths
        max_step_length_m = fraction * model.sizes.leg_length_m
    standing = model.compute(model.standing_configuration(), np.zeros(model.nv))
    corners = []
    feet_xy = {}
    for foot in description.feet:
        kin = standing.feet[foot.name]
        corners.append(
            kin.position_in_world_m + foot.sole_corners_in_sole @ kin.rotation_in_world.T
        )
        feet_xy[foot.name] = kin.position_in_world_m[:2].copy()
    polygon = SupportPolygon.from_points(np.vstack(corners))
    first = description.feet[0]
    return CapturabilityBounds(
        com_height_m=float(standing.com_position_in_world_m[2]),
        mass_kg=float(standing.mass_kg),
        sole_half_length_m=first.sole_half_length_m,
        sole_half_width_m=first.sole_half_width_m,
        com_xy_m=standing.com_position_in_world_m[:2].copy(),
        feet_xy_m=feet_xy,
        polygon_xy_m=polygon.vertices,
        max_step_length_m=require_non_negative("max_step_length_m", max_step_length_m),
        step_time_s=require_positive("step_time_s", step_time_s),
    )
