"""The interface between the closed loop and a physics engine.

Any simulator (MuJoCo, :mod:`.mujoco_backend`; Bullet, :mod:`.bullet_backend`) implements
:class:`SimulationBackend`. The closed loop only ever
talks to this interface: it resets, reads a :class:`~reactive_stepping.model.state.RobotState`
(what a real robot would measure), hands joint torques to :meth:`SimulationBackend.step`, and
asks a few ground-truth questions for metrics (contacts, whether the robot fell, sole poses).
Disturbances (pushes, thrown boxes) are given to the backend at construction and applied by
it at their scheduled times, so the control loop never has to know about them.

Contract:

- Units SI, world frame z up with the ground at z = 0 (DESIGN §1).
- ``step`` advances exactly one physics step of ``timestep_s`` with the given torques held
  constant; torques are in ``description.joint_names`` order and are clipped to the motor limits.
  Wrong shapes or non-finite values raise instead of being simulated.
- ``read_state`` returns the state after the last step; the feet's force sensing is what the
  sensors measured during that step.
- Same construction + same torque sequence => bit-identical results (no hidden randomness).
- Position-dependent queries (contacts, sole poses, CoM, ``fallen``) describe the state after
  the last step, the same state ``read_state`` reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..model.description import RobotDescription
from ..model.state import RobotState


@dataclass(frozen=True)
class ContactFacts:
    """What the current contacts say, from one pass over them (only touching ones, distance <= 0).

    Per-foot tuples follow ``description.feet``; geoms are MuJoCo geom ids (every backend
    numbers the robot's geoms as MuJoCo compiles its MJCF).

    Attributes:
        feet_in_contact: per foot, one of its sole geoms touches the floor.
        soles_touching_other_than_floor: per foot, one of its sole geoms touches something that
            is not the floor (a thrown box lying on the ground, the other foot): the sole's F/T
            reading then includes that force.
        leg_collisions: (geom of ``feet[0]``'s leg, geom of ``feet[1]``'s leg) name pairs, in
            contact order.
        robot_floor_geoms: the robot geoms touching the floor.
        non_sole_on_floor: a robot geom other than a sole touches the floor.
    """

    feet_in_contact: tuple[bool, ...]
    soles_touching_other_than_floor: tuple[bool, ...]
    leg_collisions: tuple[tuple[str, str], ...]
    robot_floor_geoms: frozenset[int]
    non_sole_on_floor: bool


@runtime_checkable
class SimulationBackend(Protocol):
    """A physics engine simulating one robot on flat ground, with scheduled disturbances."""

    @property
    def description(self) -> RobotDescription:
        """The robot being simulated."""
        ...

    @property
    def timestep_s(self) -> float:
        """Physics step (s)."""
        ...

    @property
    def time_s(self) -> float:
        """Current simulation time (s); 0 after :meth:`reset`."""
        ...

    @property
    def total_mass_kg(self) -> float:
        """Mass of the robot alone (thrown boxes excluded)."""
        ...

    def reset(self) -> RobotState:
        """Stand the robot in its default pose, soles flat on the ground, at rest; time 0."""
        ...

    def read_state(self) -> RobotState:
        """What the robot measures now (joint, base and foot force/torque sensing)."""
        ...

    def step(self, joint_torques_nm: np.ndarray) -> None:
        """Advance one physics step with these joint torques (``description.joint_names`` order)."""
        ...

    def contact_facts(self) -> ContactFacts:
        """Every contact fact of the current state (one pass over the contacts, cached)."""
        ...

    def foot_contact_bodies(self) -> frozenset[str]:
        """Names of the robot bodies touching the floor (normally only the sole bodies)."""
        ...

    def feet_in_contact(self) -> dict[str, bool]:
        """Per foot name: whether its sole touches the floor."""
        ...

    def fallen(self) -> bool:
        """Whether the robot counts as fallen now (DESIGN §1); callers latch it if needed."""
        ...

    def pelvis_height_m(self) -> float:
        """Height of the pelvis frame origin (m)."""
        ...

    def non_sole_floor_contacts(self) -> list[str]:
        """Names of the robot geoms other than soles that touch the floor."""
        ...

    def leg_collisions(self) -> list[tuple[str, str]]:
        """Active contacts between a left-leg geom and a right-leg geom, as geom-name pairs."""
        ...

    def sole_positions_in_world_m(self) -> dict[str, np.ndarray]:
        """Per foot name: the sole frame origin (3,) in the world frame."""
        ...

    def com_position_in_world_m(self) -> np.ndarray:
        """The robot's centre of mass (3,), world frame (ground truth)."""
        ...

    def com_velocity_in_world_mps(self) -> np.ndarray:
        """The robot's centre-of-mass velocity (3,), world frame (ground truth)."""
        ...
