"""Joint armature for an engine that has none (Bullet), by a torque correction.

MuJoCo's armature (reflected rotor inertia, ``dof_armature``) adds ``A = diag(a)`` to the
joint-space inertia: ``(M + A) v̇ + b = Sᵀτ + Jᵀλ``. It belongs to the robot (its motors), and
the controller's model includes it, but Bullet's multibody has no such term and a URDF no such
field; without it, a joint of small inertia (ankle roll, wrists) answers the controller's torques
with accelerations up to 30 times those planned.

The correction: the engine is given ``τ' = τ − a ⊙ v̇*`` (joint rows), where ``v̇*`` are the
accelerations the robot *with* armature would have over the step, found from the rigid-body
dynamics with the current contacts held (the soles' floor contact points kept still, as the
engine's rigid contacts keep them; the engine passes only those):

    [M + A   Jcᵀ] [v̇*]   [Sᵀτ − b    ]
    [Jc      0  ] [λ ] = [−J̇c v      ]

If the engine then keeps those contacts still too, its own step ``M v̇ + b = Sᵀτ' + Jcᵀλ'`` is
solved by ``v̇ = v̇*`` (substitute ``τ'``): the engine's step is the armature robot's step.
This is exact in the air, and exact in contact as long as the contact set does not change
within the step and no contact slides or lifts. Not reproduced: the armature's share of
*impulses* (a touchdown's impact is resolved by the engine with ``M`` alone) and of joint-limit
reactions. Redundant contact points (four corners of a sole) make ``Jc`` rank-deficient; the
least-squares multipliers give the same ``v̇*``.

Pinocchio computes it from the MJCF the controller also uses (its model holds the armature):
ABA in the air, its KKT solver with the contact constraints otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotDescriptionError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: KKT regularisation for redundant contact rows (an edge's two ends), m/s² per N: far below
#: the feet's own compliance to a force (about 1e-2 m/s² per N for a 56 kg robot).
_REDUNDANCY_DAMPING = 1e-9
#: Contact points whose spread (m²) is below this lie on a line (an edge) or a point.
_PLANAR_AREA_M2 = 1e-6


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """a × b in plain floats (a handful per step: numpy's per-call cost would dominate)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _spans_a_plane(points: list[tuple[float, float, float]]) -> bool:
    """Whether three of the points are not collinear (the body then cannot move at all)."""
    if len(points) < 3:
        return False
    x0, y0, z0 = points[0]
    edges = [(x - x0, y - y0, z - z0) for x, y, z in points[1:]]
    longest = max(edges, key=lambda e: e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    for edge in edges:
        cx, cy, cz = _cross(longest, edge)
        if cx * cx + cy * cy + cz * cz > _PLANAR_AREA_M2 * _PLANAR_AREA_M2:
            return True
    return False


class ArmatureCompensation:
    """The torque correction of the module docstring for one robot.

    Args:
        mjcf_path: the robot's MJCF (Pinocchio's model of it is the rigid-body robot).
        joint_names: the actuated joints, in the order of the torques and of Pinocchio's
            ``v[6:]``.
        armature: per joint (same order), the armature (kg·m²).
    """

    def __init__(
        self,
        mjcf_path: Path,
        joint_names: Sequence[str],
        armature: np.ndarray,
        mass_scale: float = 1.0,
    ) -> None:
        """``mass_scale``: the simulated robot's links weigh this many times the MJCF's (a
        model mismatch, :mod:`.mismatch`); the correction uses the robot the engine simulates."""
        model = pin.buildModelFromMJCF(str(mjcf_path))
        if mass_scale != 1.0:
            for i in range(1, model.njoints):
                inertia = model.inertias[i]
                model.inertias[i] = pin.Inertia(
                    inertia.mass * mass_scale, inertia.lever, inertia.inertia * mass_scale
                )
        n = len(joint_names)
        if model.nv != 6 + n:
            raise RobotDescriptionError(
                f"{Path(mjcf_path).name}: Pinocchio has {model.nv} velocities, expected 6 + {n}"
            )
        self._armature = np.asarray(armature, dtype=float).reshape(n)
        model.armature[:] = np.concatenate([np.zeros(6), self._armature])  # M + A in Pinocchio
        self._model = model
        self._data = model.createData()
        self._n = n
        self._zero_v = np.zeros(model.nv)
        self._tau = np.zeros(model.nv)

    @property
    def armature(self) -> np.ndarray:
        return self._armature.copy()

    @property
    def active(self) -> bool:
        """Whether any joint has armature (otherwise the correction is zero)."""
        return bool(self._armature.any())

    def frame_id(self, body: str) -> int:
        """Pinocchio's frame of an MJCF body (contact points are given on it)."""
        if not self._model.existFrame(body):
            raise RobotDescriptionError(f"Pinocchio has no frame for body {body!r}")
        return int(self._model.getFrameId(body))

    def accelerations(
        self,
        q: np.ndarray,
        v: np.ndarray,
        joint_torques_nm: np.ndarray,
        contacts: Sequence[tuple[int, np.ndarray]] = (),
    ) -> np.ndarray:
        """``v̇*`` (nv,): the armature robot's accelerations with these contact points still.

        Pinocchio's ABA without contacts; with contacts its KKT solver (``forwardDynamics``),
        one constraint per body: the body's whole 6-D motion when its points span a plane (a
        sole flat on the floor: the same constraint as its four corners, without their
        redundancy), else the 3-D motion of each point.

        Args:
            q, v: Pinocchio's configuration and velocity.
            joint_torques_nm: the motor torques (n,).
            contacts: (frame id, contact point in the world frame) of each contact point held.
        """
        model, data = self._model, self._data
        tau = self._tau
        tau[6:] = joint_torques_nm
        if not contacts:
            return np.asarray(pin.aba(model, data, q, v, tau))
        by_frame: dict[int, list[tuple[float, float, float]]] = {}
        for frame, point in contacts:
            x, y, z = (float(c) for c in point)
            by_frame.setdefault(frame, []).append((x, y, z))
        pin.forwardKinematics(model, data, q, v, self._zero_v)  # bias accelerations (v̇ = 0)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows: list[np.ndarray] = []
        drift: list[np.ndarray] = []
        for frame, points in by_frame.items():
            jacobian = pin.getFrameJacobian(model, data, frame, _LWA)
            acc = pin.getFrameClassicalAcceleration(model, data, frame, _LWA)
            if _spans_a_plane(points):
                rows.append(jacobian)
                drift.append(np.concatenate([acc.linear, acc.angular]))
                continue
            ox, oy, oz = data.oMf[frame].translation.tolist()
            omega = pin.getFrameVelocity(model, data, frame, _LWA).angular.tolist()
            alpha = acc.angular.tolist()
            linear = acc.linear.tolist()
            ax, ay, az = jacobian[3], jacobian[4], jacobian[5]
            for px, py, pz in points:
                rx, ry, rz = px - ox, py - oy, pz - oz
                # the point's velocity is v_o + ω × r: J_p = J_lin − [r]× J_ang; its classical
                # acceleration at v̇ = 0 is a_o + α × r + ω × (ω × r)
                rows.append(
                    np.vstack(
                        [
                            jacobian[0] - (ry * az - rz * ay),
                            jacobian[1] - (rz * ax - rx * az),
                            jacobian[2] - (rx * ay - ry * ax),
                        ]
                    )
                )
                r = (rx, ry, rz)
                tangential = _cross(alpha, r)
                centripetal = _cross(omega, _cross(omega, r))
                drift.append(
                    np.array([linear[i] + tangential[i] + centripetal[i] for i in range(3)])
                )
        constraint = np.vstack(rows)
        # J v̇ = −J̇ v; a tiny damping keeps redundant point rows (an edge's two ends) solvable
        return np.asarray(
            pin.forwardDynamics(
                model, data, q, v, tau, constraint, np.concatenate(drift), _REDUNDANCY_DAMPING
            )
        )

    def corrected_torques(
        self,
        q: np.ndarray,
        v: np.ndarray,
        joint_torques_nm: np.ndarray,
        contacts: Sequence[tuple[int, np.ndarray]] = (),
    ) -> np.ndarray:
        """``τ' = τ − a ⊙ v̇*`` (n,): the torques to give an engine without armature."""
        if not self.active:
            return np.asarray(joint_torques_nm, dtype=float).copy()
        accelerations = self.accelerations(q, v, joint_torques_nm, contacts)
        return np.asarray(joint_torques_nm - self._armature * accelerations[6:])
