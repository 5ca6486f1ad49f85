"""RobotModel.compute: the compiled snapshot path against the plain one.

Copies and the base rotation are the same bits; h = A_G v is a plain sum in the kernel and a BLAS
product in NumPy, equal to rounding."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactive_stepping.model import RobotModel

N_STATES = 50


def _random_states(robot: RobotModel, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(N_STATES):
        q = robot.standing_configuration().copy()
        q[:3] += rng.normal(scale=0.1, size=3)
        quaternion = rng.normal(size=4)
        q[3:7] = quaternion / np.linalg.norm(quaternion)
        q[7:] += rng.normal(scale=0.3, size=robot.nv - 6)
        states.append((q, rng.normal(size=robot.nv)))
    return states


def test_hip_positions_and_straight_leg_lengths(robot: RobotModel) -> None:
    """The hip is the leg's first joint; with every leg joint at zero the leg is straight, so the
    hip-to-sole distance is the longest the leg gets (longer than standing, knees bent)."""
    snapshot = robot.compute(robot.standing_configuration(), np.zeros(robot.nv))
    lengths = robot.straight_leg_lengths_m()
    for name, kin in snapshot.feet.items():
        standing = float(np.linalg.norm(kin.hip_position_in_world_m - kin.position_in_world_m))
        assert 0.3 < standing < lengths[name], name
        assert kin.hip_position_in_world_m[2] > 0.5 * lengths[name], name


def test_snapshot_owns_its_arrays(robot: RobotModel) -> None:
    (q, v), (q2, v2) = _random_states(robot, seed=4)[:2]
    snapshot = robot.compute(q, v)
    kept = {
        "mass_matrix": snapshot.mass_matrix.copy(),
        "nonlinear_effects": snapshot.nonlinear_effects.copy(),
        "base_rotation_in_world": snapshot.base_rotation_in_world.copy(),
    }
    robot.compute(q2, v2)  # overwrites Pinocchio's buffers
    for name, before in kept.items():
        np.testing.assert_array_equal(getattr(snapshot, name), before, err_msg=name)
    assert snapshot.base_rotation_in_world.flags.c_contiguous


def test_base_rotation_is_the_quaternion_rotation(robot: RobotModel) -> None:
    for q, v in _random_states(robot, seed=5)[:5]:
        snapshot = robot.compute(q, v)
        x, y, z, w = q[3:7]
        expected = pin.Quaternion(w, x, y, z).toRotationMatrix()
        np.testing.assert_allclose(snapshot.base_rotation_in_world, expected, atol=1e-15)
