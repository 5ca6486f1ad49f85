"""RobotModel.compute: the compiled snapshot path against the plain one.

Copies and the base rotation are the same bits; h = A_G v is a plain sum in the kernel and a BLAS
product in NumPy, equal to rounding."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from reactive_stepping.model import RobotModel
from reactive_stepping.model import dynamics as dynamics_module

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


def test_kernel_snapshot_matches_the_plain_one(
    robot: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    if not dynamics_module._USE_KERNELS:
        pytest.skip("compiled kernels disabled")
    fields = ("mass_matrix", "centroidal_matrix", "nonlinear_effects", "base_rotation_in_world")
    for q, v in _random_states(robot, seed=3):
        compiled = robot.compute(q, v)
        # the rotation Pinocchio's own forward kinematics left for the free flyer
        np.testing.assert_array_equal(compiled.base_rotation_in_world, robot._data.oMi[1].rotation)
        with monkeypatch.context() as patch:
            patch.setattr(dynamics_module, "_USE_KERNELS", False)
            plain = robot.compute(q, v)
        for name in fields:
            a, b = getattr(compiled, name), getattr(plain, name)
            np.testing.assert_array_equal(a, b, err_msg=name)
            assert np.array_equal(np.signbit(a), np.signbit(b)), name
        for name in ("centroidal_momentum", "com_velocity_in_world_mps"):
            a, b = getattr(compiled, name), getattr(plain, name)
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=name)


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
