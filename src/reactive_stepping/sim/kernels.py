"""The compiled kernels (numba) of the simulator layer: the per-tick bookkeeping around
``mj_step`` of :class:`~reactive_stepping.sim.mujoco_backend.MujocoSimulation`.

Each kernel is one call for what the NumPy / Python code of the backend does in a dozen small
calls (``REACTIVE_STEPPING_JIT=0`` runs that code; ``tests/sim/test_kernels.py`` checks the two
give the same bits):

- :func:`k_torques_to_ctrl`: the torque check, the gear division, the clip to the control
  range and the scatter into ``data.ctrl``;
- :func:`k_ground_reactions`: the ground reaction on each sole from its force/torque sensors,
  in world axes (the formulas of the backend's module docstring);
- :func:`k_contact_facts`: one pass over MuJoCo's contacts for every contact fact of a tick.

The sole rotation ``R·f`` is the chain of fused multiply-adds that OpenBLAS's ``dgemv`` (what
``np.matmul`` calls for a 3 × 3 matrix times a vector) computes on FMA hardware
(:func:`_rotate`); :func:`rotation_matches_numpy` checks this on the machine at hand, and the
backend keeps ``np.matmul`` where it does not hold. Plain float arithmetic is plain in both
(numba does not contract ``a * b + c``).

Why one module: numba's on-disk cache (``cache=True``: compiled once per machine into
``__pycache__``) notices a change of a function's own source file only, not of the functions
it calls in other files, so the helpers (:func:`_fma`, :func:`_rotate`) live here too.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, cast

import numba
import numpy as np
from llvmlite import ir as _llvm_ir
from numba import types as _nb_types
from numba.core import cgutils as _cgutils
from numba.extending import intrinsic as _intrinsic

#: :func:`k_torques_to_ctrl`'s status: written, wrong number of torques, a torque not finite.
TORQUES_SET, TORQUES_WRONG_SHAPE, TORQUES_NOT_FINITE = 0, 1, 2

#: Bits of the per-geom flags of :func:`k_contact_facts`: a floor geom, a robot geom, a geom of
#: the first foot's leg, of the second foot's leg; from bit :data:`GEOM_SOLE_SHIFT` on, the
#: feet (bit i: ``feet[i]``) whose sole the geom is part of.
GEOM_FLOOR, GEOM_ROBOT, GEOM_LEG_0, GEOM_LEG_1 = 1, 2, 4, 8
GEOM_SOLE_SHIFT = 4
#: Geom ids below this fit in :func:`k_contact_facts`'s floor-geom key (a bit mask in int64).
FLOOR_KEY_GEOMS = 62


def _njit(function: Any) -> Any:
    """``numba.njit`` with an on-disk cache (compiled once per machine)."""
    return numba.njit(cache=True, nogil=True)(function)


def _fma_typer(typingctx: Any, a: Any, b: Any, c: Any) -> Any:  # pragma: no cover - compiled
    """a * b + c rounded once (LLVM's fma: the FMA instruction, or libm's fma)."""
    signature = _nb_types.float64(_nb_types.float64, _nb_types.float64, _nb_types.float64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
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


@_njit
def _rotate(  # pragma: no cover - compiled
    xmat: np.ndarray, row: int, x0: float, x1: float, x2: float, i: int
) -> float:
    """Component ``i`` of ``R·x``, ``R`` = ``xmat[row]`` (a row-major 3 × 3 matrix as 9 values).

    The bits of ``np.matmul(R, x[:, None])`` on FMA hardware: OpenBLAS's ``dgemv`` kernel for
    three columns computes ``y_i = 0 + (R_i0·x0 + R_i1·x1 + R_i2·x2)``, contracted to
    ``fma(R_i2, x2, fma(R_i0, x0, R_i1·x1))``; ``0.0 +`` turns a -0 into +0 as it does.
    """
    base = 3 * i
    inner = _fma(xmat[row, base], x0, xmat[row, base + 1] * x1)
    return 0.0 + _fma(xmat[row, base + 2], x2, inner)


@_njit
def k_rotate(xmat: np.ndarray, vectors: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``R_k·v_k`` (n, 3) of n rotations ``xmat`` (n, 9, row-major) and vectors (n, 3), by
    :func:`_rotate` (the self-check and the tests of the product)."""
    n = xmat.shape[0]
    out = np.empty((n, 3))
    for k in range(n):
        x0, x1, x2 = vectors[k, 0], vectors[k, 1], vectors[k, 2]
        for i in range(3):
            out[k, i] = _rotate(xmat, k, x0, x1, x2, i)
    return out


@functools.cache
def rotation_matches_numpy() -> bool:
    """Whether :func:`_rotate` gives the bits of ``np.matmul`` here (checked once a process).

    The check calls ``np.matmul`` the way the backend does ((n_feet, 3, 3) rotations times
    (2, n_feet, 3, 1) force and torque readings) on 2048 fixed random rotations and readings
    of magnitudes 1e-3 to 1e3, plus zero readings (signed zeros).
    """
    rng = np.random.default_rng(20240613)
    n = 2048
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    w, x, y, z = quats.T
    xmat = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        axis=1,
    )  # fmt: skip
    vectors = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-3, 4, size=(n, 1))
    vectors[:8] = 0.0
    vectors[4:8] = -0.0
    expected = np.empty((n, 3))
    for k in range(0, n, 2):
        readings = np.stack([vectors[k : k + 2], vectors[k : k + 2][::-1]])
        product = np.matmul(xmat[k : k + 2].reshape(-1, 3, 3), readings[..., None])
        expected[k : k + 2] = product[0, :, :, 0]
    got = k_rotate(xmat, vectors)
    same_values = bool(np.array_equal(got, expected))
    return same_values and bool(np.array_equal(np.signbit(got), np.signbit(expected)))


@_njit
def k_torques_to_ctrl(  # pragma: no cover - compiled
    torques: np.ndarray, ctrl: np.ndarray, actuator_ids: np.ndarray, gear_low_high: np.ndarray
) -> int:
    """Write joint torques (N·m) as actuator controls; the status says whether it did.

    ``ctrl[actuator_ids[i]] = clip(torques[i] / gear_i, low_i, high_i)`` with
    ``gear_low_high`` = (gear, ctrl low, ctrl high) (3, n). The clip is NumPy's:
    ``min(max(x, low), high)`` with ``max(a, b) = a if a > b else b`` and
    ``min(a, b) = a if a < b else b`` (so also for signed zeros). Nothing is written unless the
    status is :data:`TORQUES_SET`: :data:`TORQUES_WRONG_SHAPE` (not n torques) or
    :data:`TORQUES_NOT_FINITE` (a NaN or infinite torque).
    """
    n = actuator_ids.shape[0]
    if torques.shape[0] != n:
        return TORQUES_WRONG_SHAPE
    for i in range(n):
        if not np.isfinite(torques[i]):
            return TORQUES_NOT_FINITE
    for i in range(n):
        x = torques[i] / gear_low_high[0, i]  # x / 1.0 is x exactly
        low = gear_low_high[1, i]
        x = x if x > low else low
        high = gear_low_high[2, i]
        ctrl[actuator_ids[i]] = x if x < high else high
    return TORQUES_SET


@_njit
def k_ground_reactions(  # pragma: no cover - compiled
    sensordata: np.ndarray,
    site_xmat: np.ndarray,
    site_xpos: np.ndarray,
    subtree_com: np.ndarray,
    foot_addresses: np.ndarray,
    plate_weights_n: np.ndarray,
) -> np.ndarray:
    """Ground reaction on each sole (n_feet, 2, 3): [force (N), moment about the sole site
    (N·m)], world axes, from MuJoCo's data right after ``mj_step2``.

    Per foot, ``foot_addresses`` row = (sole site, plate body, force sensor adr, torque sensor
    adr) and ``plate_weights_n`` row = m_plate·g (N, world); with R the site's rotation,
    ``F = -R·f - m·g`` and ``τ = -R·τ_s - (c_plate - p_site) × m·g`` (the backend's module
    docstring), each operation as the NumPy path does it (:func:`_rotate` for the products).
    """
    n_feet = foot_addresses.shape[0]
    out = np.empty((n_feet, 2, 3))
    for f in range(n_feet):
        site = foot_addresses[f, 0]
        plate = foot_addresses[f, 1]
        wx, wy, wz = plate_weights_n[f, 0], plate_weights_n[f, 1], plate_weights_n[f, 2]
        a = foot_addresses[f, 2]
        f0, f1, f2 = sensordata[a], sensordata[a + 1], sensordata[a + 2]
        out[f, 0, 0] = -_rotate(site_xmat, site, f0, f1, f2, 0) - wx
        out[f, 0, 1] = -_rotate(site_xmat, site, f0, f1, f2, 1) - wy
        out[f, 0, 2] = -_rotate(site_xmat, site, f0, f1, f2, 2) - wz
        a = foot_addresses[f, 3]
        t0, t1, t2 = sensordata[a], sensordata[a + 1], sensordata[a + 2]
        lx = subtree_com[plate, 0] - site_xpos[site, 0]
        ly = subtree_com[plate, 1] - site_xpos[site, 1]
        lz = subtree_com[plate, 2] - site_xpos[site, 2]
        out[f, 1, 0] = -_rotate(site_xmat, site, t0, t1, t2, 0) - (ly * wz - lz * wy)
        out[f, 1, 1] = -_rotate(site_xmat, site, t0, t1, t2, 1) - (lz * wx - lx * wz)
        out[f, 1, 2] = -_rotate(site_xmat, site, t0, t1, t2, 2) - (lx * wy - ly * wx)
    return out


@_njit
def k_non_sole_on_floor(  # pragma: no cover - compiled
    contact_geoms: np.ndarray, contact_dist_m: np.ndarray, geom_flags: np.ndarray
) -> bool:
    """Bit ``2 n_feet`` of :func:`k_contact_facts` alone (a robot geom that is no sole touches
    the floor), stopping at the first such contact: what ``fallen`` asks every tick."""
    for c in range(contact_geoms.shape[0]):
        if not contact_dist_m[c] <= 0.0:
            continue
        flags1, flags2 = geom_flags[contact_geoms[c, 0]], geom_flags[contact_geoms[c, 1]]
        if flags2 & GEOM_FLOOR and flags1 & GEOM_ROBOT and flags1 >> GEOM_SOLE_SHIFT == 0:
            return True
        if flags1 & GEOM_FLOOR and flags2 & GEOM_ROBOT and flags2 >> GEOM_SOLE_SHIFT == 0:
            return True
    return False


@_njit
def k_contact_facts(  # pragma: no cover - compiled
    contact_geoms: np.ndarray,
    contact_dist_m: np.ndarray,
    geom_flags: np.ndarray,
    n_feet: int,
    scratch: np.ndarray,
) -> tuple[int, int, int, int]:
    """One pass over the contacts (``data.contact.geom`` (ncon, 2), ``.dist``) that touch
    (distance <= 0): ``(facts, floor_key, n_floor, n_legs)``.

    ``geom_flags`` (ngeom,) holds the ``GEOM_*`` bits. ``facts`` bits: i < n_feet, ``feet[i]``'s
    sole touches the floor; n_feet + i, it touches something not the floor; 2 n_feet, a robot
    geom that is no sole touches the floor. The robot geoms on the floor go to
    ``scratch[:n_floor]`` in increasing id order, ``floor_key`` is their set as a bit mask (-1
    if an id is >= :data:`FLOOR_KEY_GEOMS`); the leg collisions (geom of the first foot's leg,
    geom of the second's), one per contact in contact order, go to ``scratch[ngeom:]`` as pairs
    (as many as fit: the caller gives more room and calls again if ``n_legs`` is larger).
    """
    n_geom = geom_flags.shape[0]
    capacity = (scratch.shape[0] - n_geom) // 2
    on_floor = np.zeros(n_geom, dtype=np.bool_)
    soles_touching_other = 0
    n_legs = 0
    for c in range(contact_geoms.shape[0]):
        if not contact_dist_m[c] <= 0.0:
            continue
        g1, g2 = contact_geoms[c, 0], contact_geoms[c, 1]
        flags1, flags2 = geom_flags[g1], geom_flags[g2]
        if flags2 & GEOM_FLOOR:
            if flags1 & GEOM_ROBOT:
                on_floor[g1] = True
        else:
            soles_touching_other |= flags1 >> GEOM_SOLE_SHIFT
        if flags1 & GEOM_FLOOR:
            if flags2 & GEOM_ROBOT:
                on_floor[g2] = True
        else:
            soles_touching_other |= flags2 >> GEOM_SOLE_SHIFT
        first, second = -1, -1
        if flags1 & GEOM_LEG_0 and flags2 & GEOM_LEG_1:
            first, second = g1, g2
        elif flags2 & GEOM_LEG_0 and flags1 & GEOM_LEG_1:
            first, second = g2, g1
        if first >= 0:
            if n_legs < capacity:
                scratch[n_geom + 2 * n_legs] = first
                scratch[n_geom + 2 * n_legs + 1] = second
            n_legs += 1
    n_floor = 0
    floor_key = 0
    soles_on_floor = 0
    non_sole_on_floor = 0
    for g in range(n_geom):
        if on_floor[g]:
            scratch[n_floor] = g
            n_floor += 1
            sole_of = geom_flags[g] >> GEOM_SOLE_SHIFT
            soles_on_floor |= sole_of
            if sole_of == 0:
                non_sole_on_floor = 1
            if g >= FLOOR_KEY_GEOMS:
                floor_key = -1
            elif floor_key >= 0:
                floor_key |= 1 << g
    all_feet = (1 << n_feet) - 1
    facts = (
        (soles_on_floor & all_feet)
        | ((soles_touching_other & all_feet) << n_feet)
        | (non_sole_on_floor << (2 * n_feet))
    )
    return facts, floor_key, n_floor, n_legs
