"""The compiled SO(3) logarithm and the stage-2 kernels built on it give ``pin.log3``'s and
NumPy's bits (values and signs of zeros)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from reactive_stepping.control import joint_accelerations as joint_accelerations_module
from reactive_stepping.control import kernels as kernels_module


def _same(got: np.ndarray, expected: np.ndarray) -> bool:
    return bool(
        np.array_equal(got, expected) and np.array_equal(np.signbit(got), np.signbit(expected))
    )


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.asarray(pin.exp3(np.asarray(axis, dtype=float) / np.linalg.norm(axis) * angle))


def _random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random rotation matrices (n, 3, 3)."""
    return Rotation.random(n, random_state=rng).as_matrix()


def _special_matrices(rng: np.random.Generator) -> list[np.ndarray]:
    """Identity, tiny angles, angles near and at π, diagonal half turns."""
    out = [np.eye(3)]
    axes = [np.eye(3)[k] for k in range(3)] + [rng.normal(size=3) for _ in range(3)]
    for exponent in range(3, 13):
        for scale in (1.0, 2.0, 5.0):
            small = scale * 10.0**-exponent
            for axis in axes:
                for angle in (small, -small, math.pi - small, small - math.pi):
                    out.append(_rotation(axis, angle))
    for axis in axes + [-a for a in axes] + [rng.normal(size=3) for _ in range(200)]:
        out.append(_rotation(axis, math.pi))
    for diagonal in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]):
        out.append(np.diag(diagonal))
    for _ in range(2000):
        out.append(_rotation(rng.normal(size=3), math.pi - 10.0 ** rng.uniform(-12.0, -1.0)))
        out.append(_rotation(rng.normal(size=3), 10.0 ** rng.uniform(-14.0, -2.0)))
    return out


def test_log3_is_pinocchios_bit_for_bit() -> None:
    """Random rotations, the special cases, products A Bᵀ / Aᵀ B as the controller forms them
    (slightly non-orthonormal), perturbed and general matrices."""
    rng = np.random.default_rng(20240917)
    matrices = list(_random_rotations(rng, 20000)) + _special_matrices(rng)
    for _ in range(3000):
        a, b = _random_rotations(rng, 2)
        near = a @ _rotation(rng.normal(size=3), 10.0 ** rng.uniform(-12.0, -3.0))
        far = a @ _rotation(rng.normal(size=3), math.pi - 10.0 ** rng.uniform(-12.0, -2.0))
        matrices += [a @ b.T, a.T @ b, a @ near.T, a.T @ near, a @ far.T]
        matrices += [a + rng.normal(size=(3, 3)) * 1e-9, rng.normal(size=(3, 3))]
    for k, matrix in enumerate(matrices):
        got = kernels_module.k_log3(matrix)
        assert _same(got, np.asarray(pin.log3(matrix))), (k, matrix.tolist())


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 0.0])
def test_log3_is_nan_where_pinocchio_is(bad: float) -> None:
    """Non-finite or degenerate input: NaN in the same entries (a NaN's sign may differ)."""
    rng = np.random.default_rng(3)
    for k in range(9):
        for matrix in (np.eye(3), _random_rotations(rng, 1)[0]):
            matrix = matrix.copy()
            matrix.flat[k] = bad
            got = kernels_module.k_log3(matrix)
            expected = np.asarray(pin.log3(matrix))
            assert np.array_equal(got, expected, equal_nan=True)
            assert np.array_equal(np.isnan(got), np.isnan(expected))


def test_transposed_product_is_numpys() -> None:
    """The fma chain of R_d Rᵀ gives ``desired @ current.T``'s bits (where the check says so)."""
    if not kernels_module.transposed_product_matches_numpy():
        pytest.skip("NumPy's BLAS does not compute a @ b.T as the fma chain here")
    rng = np.random.default_rng(11)
    for _ in range(5000):
        a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        a[rng.random((3, 3)) < 0.3] = 0.0
        b[rng.random((3, 3)) < 0.3] = -0.0
        for x, y in ((a, b), (b, a), (_random_rotations(rng, 1)[0], b)):
            assert _same(kernels_module.k_transposed_product(x, y), x @ y.T)
    for fma in (True, False):
        assert _same(kernels_module._transposed_product(a, b, fma), a @ b.T)


def test_swing_and_selection_kernels_match_the_python_path() -> None:
    """k_swing_rhs_rotations == k_swing_rhs of rotation_error, and k_selection_task_values ==
    the concatenation of the Python path, bit for bit."""
    rng = np.random.default_rng(17)
    gains = (400.0, 40.0, 50.0, 2500.0, 100.0, 300.0)
    for _ in range(500):
        desired, current, base, left, right = _random_rotations(rng, 5)
        c, s = math.cos(rng.uniform(-4, 4)), math.sin(rng.uniform(-4, 4))
        for target in (desired, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])):
            vectors = [rng.normal(size=3), rng.normal(size=3)] + [rng.normal(size=6)] * 3
            expected = kernels_module.k_swing_rhs(
                vectors[0],
                vectors[1],
                joint_accelerations_module.rotation_error(target, current),
                *vectors[2:],
                *gains,
            )
            for fma in (kernels_module.transposed_product_matches_numpy(), False):
                got = kernels_module.k_swing_rhs_rotations(
                    vectors[0], vectors[1], target, current, fma, *vectors[2:], *gains
                )
                assert _same(got, expected)
        upper, q, v = rng.normal(size=5), rng.normal(size=40), rng.normal(size=39)
        relative = base.T @ joint_accelerations_module.level_heading_rotation([left, right])
        expected = np.concatenate([pin.log3(relative), upper, q[7:], v])
        got = kernels_module.k_selection_task_values(base, (left, right), upper, q, v)
        assert _same(got, expected)
