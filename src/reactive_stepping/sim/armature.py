"""Joint armature for an engine that has none (Bullet), by a torque correction.

MuJoCo's armature (reflected rotor inertia, ``dof_armature``) adds ``A = diag(a)`` to the
joint-space inertia: ``(M + A) v̇ + b = Sᵀτ + Jᵀλ``. It belongs to the robot (its motors), and
the controller's model includes it, but Bullet's multibody has no such term and a URDF no such
field; without it, a joint of small inertia (ankle roll, wrists) answers the controller's torques
with accelerations up to 30 times those planned.

The correction: the engine is given ``τ' = τ − a ⊙ v̇*`` (joint rows), where ``v̇*`` are the
accelerations the robot *with* armature would have over the step, found from the rigid-body
dynamics with the current contacts held (every floor contact point kept still, as the engine's
rigid contacts keep it):

    [M + A   Jcᵀ] [v̇*]   [Sᵀτ − b    ]
    [Jc      0  ] [λ ] = [−J̇c v      ]

If the engine then keeps those contacts still too, its own step ``M v̇ + b = Sᵀτ' + Jcᵀλ'`` is
solved by ``v̇ = v̇*`` (substitute ``τ'``): the engine's step is the armature robot's step.
This is exact in the air, and exact in contact as long as the contact set does not change
within the step and no contact slides or lifts. Not reproduced: the armature's share of
*impulses* (a touchdown's impact is resolved by the engine with ``M`` alone) and of joint-limit
reactions. Redundant contact points (four corners of a sole) make ``Jc`` rank-deficient; the
least-squares multipliers give the same ``v̇*``.

Pinocchio computes ``M``, ``b`` and the contact Jacobians from the MJCF the controller also
uses (armature zeroed there: it is ``A``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..errors import RobotDescriptionError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ArmatureCompensation:
    """The torque correction of the module docstring for one robot.

    Args:
        mjcf_path: the robot's MJCF (Pinocchio's model of it is the rigid-body robot).
        joint_names: the actuated joints, in the order of the torques and of Pinocchio's
            ``v[6:]``.
        armature: per joint (same order), the armature (kg·m²).
    """

    def __init__(self, mjcf_path: Path, joint_names: Sequence[str], armature: np.ndarray) -> None:
        model = pin.buildModelFromMJCF(str(mjcf_path))
        n = len(joint_names)
        if model.nv != 6 + n:
            raise RobotDescriptionError(
                f"{Path(mjcf_path).name}: Pinocchio has {model.nv} velocities, expected 6 + {n}"
            )
        model.armature[:] = 0.0  # M is the rigid-body inertia; A is added here
        self._model = model
        self._data = model.createData()
        self._armature = np.asarray(armature, dtype=float).reshape(n)
        self._a = np.concatenate([np.zeros(6), self._armature])
        self._n = n
        self._zero_v = np.zeros(model.nv)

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

        Args:
            q, v: Pinocchio's configuration and velocity.
            joint_torques_nm: the motor torques (n,).
            contacts: (frame id, contact point in the world frame) of each contact point held.
        """
        model, data = self._model, self._data
        pin.computeAllTerms(model, data, q, v)  # M (upper triangle), nle, joint Jacobians
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        mass[np.diag_indices_from(mass)] += self._a
        force = -data.nle
        force[6:] += joint_torques_nm
        factor = scipy.linalg.cho_factor(mass)
        free = scipy.linalg.cho_solve(factor, force)
        if not contacts:
            return np.asarray(free)
        pin.forwardKinematics(model, data, q, v, self._zero_v)  # bias accelerations (v̇ = 0)
        pin.updateFramePlacements(model, data)
        rows: list[np.ndarray] = []
        bias: list[np.ndarray] = []
        frames: dict[int, tuple[np.ndarray, ...]] = {}
        for frame, point in contacts:
            if frame not in frames:
                jacobian = pin.getFrameJacobian(model, data, frame, _LWA)
                twist = pin.getFrameVelocity(model, data, frame, _LWA)
                acc = pin.getFrameClassicalAcceleration(model, data, frame, _LWA)
                frames[frame] = (
                    jacobian[:3],
                    jacobian[3:],
                    np.asarray(data.oMf[frame].translation),
                    np.asarray(twist.angular),
                    np.asarray(acc.linear),
                    np.asarray(acc.angular),
                )
            linear, angular, origin, omega, acc_linear, alpha = frames[frame]
            r = np.asarray(point, dtype=float) - origin
            # the point's velocity is v_o + ω × r: J_p = J_lin − [r]× J_ang; its classical
            # acceleration at v̇ = 0 is a_o + α × r + ω × (ω × r)
            skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
            rows.append(linear - skew @ angular)
            bias.append(acc_linear + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r)))
        jc = np.vstack(rows)
        rhs = jc @ free + np.concatenate(bias)
        response = scipy.linalg.cho_solve(factor, jc.T)
        delassus = jc @ response
        multipliers = np.linalg.lstsq(delassus, rhs, rcond=1e-10)[0]
        return np.asarray(free - response @ multipliers)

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
