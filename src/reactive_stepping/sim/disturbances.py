"""Disturbances a simulation applies to the robot: pushes and thrown boxes.

Both are plain, frozen values validated on construction; the backend decides how to apply them.

Conventions (DESIGN §1):

- A :class:`Push` is a horizontal force of constant magnitude pointing toward ``direction_deg``
  (0° = +x, the robot's forward; 90° = +y, its left), applied at the centre of mass of ``body``
  during ``[start_s, start_s + duration_s)``.
- A :class:`BoxThrow`'s ``direction_deg`` is where the box COMES FROM: 0° means it comes from the
  front (+x) and travels toward −x, so it pushes the robot backward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError, require_finite, require_non_negative, require_positive
from ..model.description import RobotDescription
from ..model.sizes import RobotSizes

#: Tolerance (s) on the start/end of a push, so that a push starting at 0.5 s is active on the
#: step that starts at 0.5 s even if accumulated sim time reads 0.49999999999.
TIME_TOLERANCE_S = 1e-9


def _horizontal_unit(direction_deg: float) -> np.ndarray:
    angle = math.radians(direction_deg)
    return np.array([math.cos(angle), math.sin(angle), 0.0])


def _snap(t_s: float, reference_s: float) -> float:
    """``reference_s`` if ``t_s`` is within :data:`TIME_TOLERANCE_S` of it, else ``t_s``."""
    return reference_s if abs(t_s - reference_s) <= TIME_TOLERANCE_S else t_s


def _require_name(what: str, value: object) -> str | None:
    """A body name, or None (the robot's trunk)."""
    if value is not None and (not isinstance(value, str) or not value):
        raise InvalidInputError(f"{what} must be a non-empty body name, got {value!r}")
    return value


def body_or_trunk(body: str | None, description: RobotDescription) -> str:
    """The body a disturbance acts on: the one named, or the robot's ``trunk_body``."""
    return description.trunk_body if body is None else body


@dataclass(frozen=True)
class Push:
    """A constant horizontal force on one body's centre of mass for a while.

    Attributes:
        force_n: force magnitude (N), >= 0.
        duration_s: how long it acts (s), >= 0.
        direction_deg: where the force points, in the horizontal plane: 0° = +x (forward),
            90° = +y (left), 180° = backward.
        start_s: when it starts (s of sim time), >= 0.
        body: the MJCF body it acts on; None: the robot's trunk (its ``trunk_body``).
    """

    force_n: float
    duration_s: float
    direction_deg: float
    start_s: float = 0.5
    body: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_n", require_non_negative("push force_n (N)", self.force_n))
        object.__setattr__(
            self, "duration_s", require_non_negative("push duration_s (s)", self.duration_s)
        )
        object.__setattr__(
            self, "direction_deg", require_finite("push direction_deg (deg)", self.direction_deg)
        )
        object.__setattr__(self, "start_s", require_non_negative("push start_s (s)", self.start_s))
        _require_name("push body", self.body)

    @property
    def end_s(self) -> float:
        """The time the push stops acting (exclusive)."""
        return self.start_s + self.duration_s

    @property
    def impulse_ns(self) -> float:
        """Magnitude of the impulse, force × duration (N·s)."""
        return self.force_n * self.duration_s

    def delta_v_mps(self, total_mass_kg: float) -> float:
        """The CoM speed change the impulse would cause on a free body of that mass (m/s)."""
        return self.impulse_ns / require_positive("total_mass_kg", total_mass_kg)

    @property
    def direction_in_world(self) -> np.ndarray:
        """Unit vector (3,) the force points along."""
        return _horizontal_unit(self.direction_deg)

    @property
    def force_in_world_n(self) -> np.ndarray:
        """The force vector (3,) while the push is active (N, world frame)."""
        return self.force_n * self.direction_in_world

    def active(self, t_s: float) -> bool:
        """Whether the push acts at time ``t_s`` (``start_s <= t < start_s + duration_s``)."""
        return (
            self.start_s - TIME_TOLERANCE_S <= t_s < self.end_s - TIME_TOLERANCE_S
            and self.duration_s > 0.0
        )

    def fraction_active_over(self, t0_s: float, t1_s: float) -> float:
        """The fraction (0 to 1) of ``[t0_s, t1_s)`` during which the push acts.

        Start and end within :data:`TIME_TOLERANCE_S` of a step boundary count as on it; a
        fraction within 1e-6 of 1 is 1 (the rounding noise of accumulated time).
        """
        if (
            t1_s <= t0_s
            or self.duration_s <= 0.0
            # clear of the push even after snapping (the cheap answer for most steps)
            or t1_s < self.start_s - TIME_TOLERANCE_S
            or t0_s > self.start_s + self.duration_s + TIME_TOLERANCE_S
        ):
            return 0.0
        t0 = _snap(_snap(t0_s, self.start_s), self.end_s)
        t1 = _snap(_snap(t1_s, self.start_s), self.end_s)
        overlap = min(t1, self.end_s) - max(t0, self.start_s)
        if overlap <= 0.0:
            return 0.0
        fraction = overlap / (t1_s - t0_s)
        return 1.0 if fraction > 1.0 - 1e-6 else fraction

    def mean_force_over(self, t0_s: float, t1_s: float) -> np.ndarray:
        """The force (3,) averaged over ``[t0_s, t1_s)``.

        A simulator applying this during a step of ``[t0, t1)`` delivers exactly the push's
        impulse in total, even when the push starts, ends or lasts a fraction of a step.
        """
        fraction = self.fraction_active_over(t0_s, t1_s)
        if fraction == 0.0:
            return np.zeros(3)
        return fraction * self.force_in_world_n


@dataclass(frozen=True)
class BoxThrow:
    """A cube thrown horizontally at a body of the robot.

    At ``start_s`` the cube appears ``launch_distance_m`` away (horizontally) from the target
    body's current centre of mass, on the side ``direction_deg`` points to, at height
    ``height_m``, moving horizontally toward the body at ``speed_mps``. Before that it is parked
    out of the way.

    Attributes:
        mass_kg: cube mass (kg), > 0.
        size_m: cube edge length (m), > 0.
        speed_mps: launch speed (m/s), >= 0.
        direction_deg: where the box comes FROM: 0° = from the front (+x side), travelling toward
            −x and pushing the robot backward; 90° = from the robot's left.
        height_m: launch height of the cube centre above the ground (m), > 0.
        start_s: launch time (s of sim time), >= 0.
        target_body: the MJCF body it is aimed at; None: the robot's trunk.
        launch_distance_m: horizontal distance from the target's CoM at launch (m), > 0.
    """

    mass_kg: float = 3.0
    size_m: float = 0.2
    speed_mps: float = 6.0
    direction_deg: float = 0.0
    height_m: float = 1.1
    start_s: float = 0.5
    target_body: str | None = None
    launch_distance_m: float = 0.6

    def __post_init__(self) -> None:
        checks = (
            ("mass_kg", require_positive, "box mass_kg (kg)"),
            ("size_m", require_positive, "box size_m (m)"),
            ("speed_mps", require_non_negative, "box speed_mps (m/s)"),
            ("direction_deg", require_finite, "box direction_deg (deg)"),
            ("height_m", require_positive, "box height_m (m)"),
            ("start_s", require_non_negative, "box start_s (s)"),
            ("launch_distance_m", require_positive, "box launch_distance_m (m)"),
        )
        for attr, check, label in checks:
            object.__setattr__(self, attr, check(label, getattr(self, attr)))
        _require_name("box target_body", self.target_body)
        if self.launch_distance_m <= self.size_m / 2:
            raise InvalidInputError(
                f"box launch_distance_m must exceed half the box size ({self.size_m / 2} m), "
                f"got {self.launch_distance_m!r}"
            )

    @property
    def momentum_ns(self) -> float:
        """Launch momentum magnitude, mass × speed (N·s)."""
        return self.mass_kg * self.speed_mps

    @property
    def origin_direction_in_world(self) -> np.ndarray:
        """Unit vector (3,) from the target toward where the box comes from."""
        return _horizontal_unit(self.direction_deg)

    @property
    def velocity_in_world_mps(self) -> np.ndarray:
        """Launch velocity (3,): horizontal, toward the target (m/s)."""
        return -self.speed_mps * self.origin_direction_in_world

    def launch_position_in_world_m(self, target_in_world_m: np.ndarray) -> np.ndarray:
        """Where the cube centre starts, given the target body's current position (3,)."""
        target = np.asarray(target_in_world_m, dtype=float)
        position = target + self.launch_distance_m * self.origin_direction_in_world
        position[2] = self.height_m
        return position

    def launched(self, t_s: float) -> bool:
        """Whether the launch time has come at ``t_s``."""
        return t_s >= self.start_s - TIME_TOLERANCE_S


#: The robot the paper's boxes (2-4 kg, launched 0.95-1.2 m high) were thrown at: its mass and
#: standing CoM height (the bundled robot's, as RobotModel measures them). Other robots get boxes
#: scaled by their own (:func:`seeded_box_throws`).
PAPER_ROBOT_MASS_KG = 56.00000000000001
PAPER_ROBOT_COM_HEIGHT_M = 0.7984379365951544
#: Seeded box throws (paper Fig. 11): one every BOX_INTERVAL_S from BOX_FIRST_S; a run goes on
#: BOX_SETTLE_S after the last throw.
BOX_FIRST_S = 0.5
BOX_INTERVAL_S = 1.5
BOX_SETTLE_S = 3.0


def seeded_box_throws(
    count: int, seed: int, sizes: RobotSizes | None = None
) -> tuple[BoxThrow, ...]:
    """``count`` boxes thrown at the trunk from uniformly random directions (paper Fig. 11).

    For the paper's robot: mass 2-4 kg, speed 4-6 m/s, launch height 0.95-1.2 m, one every
    :data:`BOX_INTERVAL_S` from :data:`BOX_FIRST_S`; the same ``seed`` gives the same throws.
    For a robot of other ``sizes`` the masses scale with its mass m and the heights with its
    CoM height z₀ (× m / 56 kg, × z₀ / 0.80 m): the same speed change of the robot, aimed at
    the same part of its body. ``sizes`` None: the paper's robot.
    """
    if count < 0:
        raise InvalidInputError(f"box count must be >= 0, got {count}")
    if seed < 0:
        raise InvalidInputError(f"box seed must be >= 0, got {seed}")
    mass_scale = 1.0 if sizes is None else sizes.mass_kg / PAPER_ROBOT_MASS_KG
    height_scale = 1.0 if sizes is None else sizes.com_height_m / PAPER_ROBOT_COM_HEIGHT_M
    rng = np.random.default_rng(seed)
    return tuple(
        BoxThrow(
            mass_kg=float(rng.uniform(2.0, 4.0)) * mass_scale,
            speed_mps=float(rng.uniform(4.0, 6.0)),
            direction_deg=float(rng.uniform(0.0, 360.0)),
            height_m=float(rng.uniform(0.95, 1.2)) * height_scale,
            start_s=BOX_FIRST_S + BOX_INTERVAL_S * i,
        )
        for i in range(count)
    )


def box_sim_time_s(count: int) -> float:
    """Simulated time for ``count`` seeded throws: until BOX_SETTLE_S after the last one."""
    return BOX_FIRST_S + BOX_INTERVAL_S * count + BOX_SETTLE_S
