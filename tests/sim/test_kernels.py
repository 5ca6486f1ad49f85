"""The simulator's kernels (sim/kernels.py) give the bits of the backend's NumPy / Python path.

Each kernel against its reference: the sole rotation against ``np.matmul`` on 100 000 random
rotations and readings, the torque write against NumPy's clip, the contact pass against a direct
reading of the contact list, and whole closed-loop runs with and without the kernels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reactive_stepping.errors import ControllerError, InvalidInputError
from reactive_stepping.model import RobotDescription
from reactive_stepping.model.state import RobotState
from reactive_stepping.sim import kernels
from reactive_stepping.sim import mujoco_backend as backend
from reactive_stepping.sim.disturbances import BoxThrow, Push
from reactive_stepping.sim.mujoco_backend import MujocoSimulation

MakeController = Callable[[MujocoSimulation], Callable[[RobotState], np.ndarray]]

needs_kernels = pytest.mark.skipif(
    not backend._USE_KERNELS, reason="REACTIVE_STEPPING_JIT=0: the kernels are off"
)


def _random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random rotations (n, 9), row-major (MuJoCo's ``xmat`` layout)."""
    return Rotation.random(n, random_state=rng).as_matrix().reshape(n, 9)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@needs_kernels
def test_rotation_is_numpys_matmul_bit_for_bit() -> None:
    """100 000 rotations times readings of every magnitude (and zeros), in the backend's call
    form: exactly the bits of np.matmul, signed zeros included."""
    if not kernels.rotation_matches_numpy():
        pytest.skip("this machine's BLAS rounds R·f otherwise: the backend keeps np.matmul")
    rng = np.random.default_rng(7)
    n = 100_000
    xmat = _random_rotations(rng, n)
    xmat[:100] = np.eye(3).ravel()
    xmat[100:200] = np.diag([-1.0, 1.0, -1.0]).ravel()
    vectors = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-6, 7, size=(n, 1))
    vectors[:300:3] = 0.0
    vectors[1:300:3] = -0.0
    vectors[300:400, 1] = 0.0
    pairs = np.stack([vectors.reshape(-1, 2, 3), vectors.reshape(-1, 2, 3)[:, ::-1]], axis=1)
    expected = np.empty((n, 3))
    for k in range(n // 2):  # (n_feet, 3, 3) @ (2, n_feet, 3, 1), as the backend calls it
        product = np.matmul(xmat[2 * k : 2 * k + 2].reshape(-1, 3, 3), pairs[k][..., None])
        expected[2 * k : 2 * k + 2] = product[0, :, :, 0]
    assert _same_bits(kernels.k_rotate(xmat, vectors), expected)


def _scramble_sensing_inputs(sim: MujocoSimulation, rng: np.random.Generator) -> None:
    """Random sensor readings, sole poses and plate CoMs in the data (foot sensing inputs)."""
    data = sim.data
    scale = 10.0 ** rng.integers(-3, 4, size=data.sensordata.shape)
    data.sensordata[:] = rng.normal(size=data.sensordata.shape) * scale
    data.site_xmat[:] = _random_rotations(rng, data.site_xmat.shape[0])
    data.site_xpos[:] = rng.normal(size=data.site_xpos.shape)
    data.subtree_com[:] = rng.normal(size=data.subtree_com.shape)


@needs_kernels
def test_ground_reactions_equal_the_numpy_path(
    robot: RobotDescription, monkeypatch: pytest.MonkeyPatch
) -> None:
    sim = MujocoSimulation(robot)
    if not sim._kernel_rotation:
        pytest.skip("this machine's BLAS rounds R·f otherwise: the backend keeps np.matmul")
    rng = np.random.default_rng(11)
    for trial in range(2000):
        _scramble_sensing_inputs(sim, rng)
        if trial == 0:
            sim.data.sensordata[:] = 0.0  # a foot in the air with a massless plate: zeros
        sim._read_foot_sensors()
        assert not sim._sensor_snapshot  # the kernel's
        compiled = sim._foot_sensing()
        with monkeypatch.context() as patch:
            patch.setattr(backend, "_USE_KERNELS", False)
            sim._read_foot_sensors()
            reference = sim._foot_sensing()
        assert compiled.keys() == reference.keys()
        for name, sensing in compiled.items():
            assert _same_bits(sensing.force_in_world_n, reference[name].force_in_world_n)
            assert _same_bits(
                sensing.torque_at_sole_in_world_nm, reference[name].torque_at_sole_in_world_nm
            )


@needs_kernels
def test_torque_write_is_numpys_clip() -> None:
    """Random torques, huge ones, signed zeros and ties with the bounds, geared or not."""
    rng = np.random.default_rng(3)
    n = 40
    for trial in range(500):
        gear = np.ones(n) if trial % 2 else rng.choice([0.5, 1.0, 3.0, 100.0], size=n)
        low = -rng.uniform(0.0, 200.0, size=n)
        high = rng.uniform(0.0, 200.0, size=n)
        low[:4] = (0.0, -0.0, 0.0, -0.0)
        high[4:8] = (0.0, -0.0, 0.0, -0.0)
        torques = rng.normal(size=n) * 10.0 ** rng.integers(-3, 6, size=n)
        torques[:8] = (0.0, -0.0, -0.0, 0.0, 0.0, -0.0, -0.0, 0.0)
        torques[8:10] = low[8:10] * gear[8:10]
        torques[10:12] = high[10:12] * gear[10:12]
        torques[12] = 1e308
        actuators = rng.permutation(n + 5)[:n]
        ctrl = np.full(n + 5, 7.0)
        status = kernels.k_torques_to_ctrl(torques, ctrl, actuators, np.array([gear, low, high]))
        assert status == kernels.TORQUES_SET
        expected = np.full(n + 5, 7.0)
        with np.errstate(over="ignore"):  # 1e308 / 0.5: inf, clipped to the bound
            expected[actuators] = (torques / gear).clip(low, high)
        assert _same_bits(ctrl, expected)


@needs_kernels
def test_torque_write_refuses_bad_torques_without_writing() -> None:
    limits = np.array([np.ones(3), -np.ones(3), np.ones(3)])
    actuators = np.arange(3)
    ctrl = np.full(3, 5.0)
    assert (
        kernels.k_torques_to_ctrl(np.zeros(2), ctrl, actuators, limits)
        == kernels.TORQUES_WRONG_SHAPE
    )
    for bad in (np.nan, np.inf, -np.inf):
        torques = np.array([0.5, bad, 0.5])
        status = kernels.k_torques_to_ctrl(torques, ctrl, actuators, limits)
        assert status == kernels.TORQUES_NOT_FINITE
    assert np.array_equal(ctrl, np.full(3, 5.0))


@pytest.mark.parametrize("path", ["kernels", "numpy"])
def test_step_refuses_bad_torques_on_both_paths(
    robot: RobotDescription, monkeypatch: pytest.MonkeyPatch, path: str
) -> None:
    if path == "numpy":
        monkeypatch.setattr(backend, "_USE_KERNELS", False)
    sim = MujocoSimulation(robot)
    n = len(robot.joint_names)
    ctrl_before = sim.data.ctrl.copy()
    for wrong in (np.zeros(n - 1), np.zeros((n, 1)), np.zeros(n + 1, dtype=np.float32)):
        with pytest.raises(InvalidInputError, match=rf"shape \({n},\).*got shape"):
            sim.step(wrong)
    bad = np.zeros(n)
    bad[2], bad[7] = np.nan, -np.inf
    with pytest.raises(ControllerError, match=rf"{robot.joint_names[2]}.*{robot.joint_names[7]}"):
        sim.step(bad)
    with pytest.raises(ControllerError, match=r"nan.*-inf.*must be a finite number"):
        sim.step(bad)
    assert np.array_equal(sim.data.ctrl, ctrl_before)
    assert sim.time_s == 0.0


def test_step_takes_any_array_like_of_torques_the_same(
    robot: RobotDescription, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Lists, float32 and int arrays, strided views: the same controls on both paths."""
    n = len(robot.joint_names)
    rng = np.random.default_rng(5)
    wide = rng.normal(size=2 * n) * 300.0
    inputs = [
        wide[::2],  # a strided view
        wide[:n].tolist(),
        wide[:n].astype(np.float32),
        np.round(wide[:n]).astype(int),
        np.ascontiguousarray(wide[n:]),
    ]
    controls = {}
    for path in (True, False):
        monkeypatch.setattr(backend, "_USE_KERNELS", path)
        sim = MujocoSimulation(robot)
        rows = []
        for torques in inputs:
            sim.step(torques)
            rows.append(sim.data.ctrl.copy())
        controls[path] = np.array(rows)
    assert _same_bits(controls[True], controls[False])


def _reference_facts(sim: MujocoSimulation) -> backend.ContactFacts:
    """The backend's Python pass over the contacts (the kernel's reference)."""
    return sim._scan_contacts()


def _facts_tuple(facts: backend.ContactFacts) -> tuple:
    return tuple(getattr(facts, f.name) for f in dataclasses.fields(facts))


@needs_kernels
def test_contact_kernel_equals_the_python_pass(
    robot: RobotDescription, crossed_legs: Callable[[MujocoSimulation, float], RobotState]
) -> None:
    """Limp under a thrown box, then dropped with crossed legs (scratch too small for the leg
    collisions at first): the same facts at every tick, every kind of fact seen."""
    sim = MujocoSimulation(robot, boxes=[BoxThrow(direction_deg=90.0, start_s=0.05, height_m=0.3)])
    zero = np.zeros(len(robot.joint_names))
    seen = np.zeros(6, dtype=bool)
    for tick in range(2600):
        if tick == 2000:
            sim.set_state(crossed_legs(sim, 0.3))
            sim._contact_scratch = np.zeros(sim.model.ngeom, dtype=np.int64)  # no room
        elif tick:
            sim.step(zero)
        compiled = sim._kernel_contact_facts()
        assert _facts_tuple(compiled) == _facts_tuple(_reference_facts(sim))
        contact = sim.data.contact
        lean = kernels.k_non_sole_on_floor(contact.geom, contact.dist, sim._geom_flags)
        assert lean == compiled.non_sole_on_floor
        assert type(compiled.robot_floor_geoms) is frozenset
        seen |= [
            any(compiled.feet_in_contact),
            any(compiled.soles_touching_other_than_floor),
            bool(compiled.leg_collisions),
            compiled.non_sole_on_floor,
            not all(compiled.feet_in_contact),
            len(compiled.leg_collisions) > 1,
        ]
    assert seen.all(), seen
    assert sim._contact_scratch.shape[0] > sim.model.ngeom  # it grew


def _python_contact_facts(
    pairs: np.ndarray, dist: np.ndarray, flags: np.ndarray, n_feet: int
) -> tuple[int, set[int], list[tuple[int, int]]]:
    """The kernel's answer by the letter of its docstring: (facts bits, floor geoms, legs)."""
    on_floor: set[int] = set()
    other: set[int] = set()
    legs = []
    for (g1, g2), d in zip(pairs.tolist(), dist.tolist(), strict=True):
        if not d <= 0.0:
            continue
        for a, b in ((g1, g2), (g2, g1)):
            if flags[b] & kernels.GEOM_FLOOR:
                if flags[a] & kernels.GEOM_ROBOT:
                    on_floor.add(a)
            else:
                other.add(a)
        if flags[g1] & kernels.GEOM_LEG_0 and flags[g2] & kernels.GEOM_LEG_1:
            legs.append((g1, g2))
        elif flags[g2] & kernels.GEOM_LEG_0 and flags[g1] & kernels.GEOM_LEG_1:
            legs.append((g2, g1))
    code = 0
    for i in range(n_feet):
        sole = {g for g in range(len(flags)) if flags[g] >> (kernels.GEOM_SOLE_SHIFT + i) & 1}
        code |= bool(sole & on_floor) << i
        code |= bool(sole & other) << (n_feet + i)
    code |= any(flags[g] >> kernels.GEOM_SOLE_SHIFT == 0 for g in on_floor) << (2 * n_feet)
    return code, on_floor, legs


@needs_kernels
def test_contact_kernel_on_random_contact_lists() -> None:
    """Synthetic scenes of 100 geoms (ids past the floor key's 62 too) and random flags."""
    rng = np.random.default_rng(13)
    n_geom, n_feet = 100, 3
    for trial in range(300):
        flags = rng.integers(0, 16, size=n_geom)
        flags |= rng.integers(0, 1 << n_feet, size=n_geom) * (rng.random(n_geom) < 0.3) << 4
        flags[0] = kernels.GEOM_FLOOR
        n_contacts = int(rng.integers(0, 40))
        pairs = rng.integers(0, n_geom if trial % 2 else 60, size=(n_contacts, 2))
        pairs[rng.random(n_contacts) < 0.4, 1] = 0  # on the floor
        stored = np.empty((n_contacts, 4), dtype=np.int32)  # strided, as MuJoCo's
        stored[:, :2] = pairs
        dist = rng.normal(size=(n_contacts, 2))[:, 0] * 1e-3
        dist[: n_contacts // 4] = 0.0
        scratch = np.zeros(n_geom + 2 * 50, dtype=np.int64)
        code, key, n_floor, n_legs = kernels.k_contact_facts(
            stored[:, :2], dist, flags.astype(np.int64), n_feet, scratch
        )
        expected_code, on_floor, legs = _python_contact_facts(pairs, dist, flags, n_feet)
        assert code == expected_code
        lean = kernels.k_non_sole_on_floor(stored[:, :2], dist, flags.astype(np.int64))
        assert lean == bool(expected_code >> (2 * n_feet) & 1)
        assert scratch[:n_floor].tolist() == sorted(on_floor)
        if any(g >= kernels.FLOOR_KEY_GEOMS for g in on_floor):
            assert key == -1
        else:
            assert key == sum(1 << g for g in on_floor)
        assert n_legs == len(legs)
        got_legs = scratch[n_geom : n_geom + 2 * n_legs].reshape(-1, 2).tolist()
        assert [tuple(p) for p in got_legs] == legs


def _trace(
    sim: MujocoSimulation,
    controller: Callable[[RobotState], np.ndarray],
    crossed_legs: Callable[[MujocoSimulation, float], RobotState],
) -> list:
    """Every value the closed loop reads, per tick, as raw bytes."""

    def facts_of(s: MujocoSimulation) -> tuple:
        return (
            _facts_tuple(s.contact_facts()),
            s.fallen(),
            s.non_sole_floor_contacts(),
            sorted(s.foot_contact_bodies()),
            s.feet_in_contact(),
            s.leg_collisions(),
        )

    def state_of(state: RobotState) -> tuple:
        arrays = [getattr(state, f.name) for f in dataclasses.fields(state)[1:-1]]
        feet = [
            (name, f.force_in_world_n.tobytes(), f.torque_at_sole_in_world_nm.tobytes())
            for name, f in state.feet.items()
        ]
        return (state.time_s, [a.tobytes() for a in arrays], [a.shape for a in arrays], feet)

    rows = []
    state = sim.read_state()
    for tick in range(700):
        if tick == 400:
            sim.set_state(crossed_legs(sim, 0.25))
            state = sim.read_state()
        torques = controller(state)
        sim.step(torques)
        state = sim.read_state()
        data = sim.data
        rows.append(
            (
                state_of(state),
                facts_of(sim),
                {k: v.tobytes() for k, v in sim.sole_positions_in_world_m().items()},
                data.ctrl.tobytes(),
                data.xfrc_applied.tobytes(),
                data.qpos.tobytes(),
            )
        )
    return rows


def test_closed_loop_runs_are_bit_identical_on_both_paths(
    robot: RobotDescription,
    pd_hold: MakeController,
    crossed_legs: Callable[[MujocoSimulation, float], RobotState],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """PD standing under a push (one lasting half a step) and a box, then a crossed-legs drop:
    every state, contact fact, sole position and MuJoCo input the same with and without the
    kernels."""

    def run() -> list:
        sim = MujocoSimulation(
            robot,
            pushes=[
                Push(120.0, 0.1, 30.0, start_s=0.05),
                Push(80.0, 0.0005, 200.0, start_s=0.2003, body="pelvis"),
            ],
            boxes=[BoxThrow(direction_deg=180.0, start_s=0.1, speed_mps=4.0)],
        )
        return _trace(sim, pd_hold(sim), crossed_legs)

    compiled = run()
    monkeypatch.setattr(backend, "_USE_KERNELS", False)
    reference = run()
    assert len(compiled) == len(reference)
    for tick, (a, b) in enumerate(zip(compiled, reference, strict=True)):
        assert a == b, tick


def test_state_fields_are_fresh_disjoint_arrays(
    robot: RobotDescription, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On both paths: no field shares memory with MuJoCo's buffers or with another field."""
    for path in (backend._USE_KERNELS, False):
        monkeypatch.setattr(backend, "_USE_KERNELS", path)
        sim = MujocoSimulation(robot)
        sim.step(np.zeros(len(robot.joint_names)))
        state = sim.read_state()
        fields = [getattr(state, f.name) for f in dataclasses.fields(state)[1:-1]]
        fields += [
            a
            for f in state.feet.values()
            for a in (f.force_in_world_n, f.torque_at_sole_in_world_nm)
        ]
        fields += list(sim.sole_positions_in_world_m().values())
        data = sim.data
        buffers = [data.qpos, data.qvel, data.sensordata, data.site_xpos, data.site_xmat]
        buffers.append(data.subtree_com)
        assert not any(np.shares_memory(a, b) for a in fields for b in buffers)
        for i, a in enumerate(fields):
            assert a.dtype == np.float64 and a.ndim == 1
            assert not any(np.shares_memory(a, b) for b in fields[i + 1 :])


@needs_kernels
def test_torques_made_by_a_kernel_take_the_kernel_path(
    robot: RobotDescription, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The controller's torques come out of a numba kernel, whose float64 arrays carry a dtype
    equal to, but not the same object as, ``np.dtype(float)``: they must not fall back to the
    NumPy path."""
    import numba

    made = numba.njit(lambda n: np.zeros(n))(len(robot.joint_names))
    assert made.dtype == np.dtype(float)
    sim = MujocoSimulation(robot)

    def refuse(torques: np.ndarray) -> None:
        raise AssertionError("the NumPy path was taken")

    monkeypatch.setattr(sim, "_torques_to_ctrl", refuse)
    sim.step(made)
