"""A standing pose computed from a knee bend and a stance width, both soles exactly flat.

Given the upper body's pose, a knee angle and the distance between the sole centres, the leg
joints are solved (Newton's method on Pinocchio's kinematics, the base upright at the origin) so
that:

- each sole frame's orientation is the world's (``log₃ R = 0``: flat and facing +x);
- the soles are side by side (equal x), at the same height, ``stance_width_m`` apart in y
  (``feet[0]``, the left foot, at +y);
- the CoM is above the midpoint of the sole centres (x and y);
- the mean of the knee angles is ``knee_bend_rad``.

Twelve equations for a robot with two six-joint legs, one per unknown; with more leg joints the
Newton step is the least-norm one. The solution is accurate to about 1e-14 (the residual's
infinity norm is checked against :data:`TOLERANCE`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import RobotDescriptionError

#: Largest residual accepted (rad for orientations, m for positions).
TOLERANCE = 1e-11
_MAX_ITERATIONS = 100
_FD_STEP = 1e-7
_BASE_NQ = 7


@dataclass(frozen=True)
class StandingLeg:
    """One leg for the solver: its sole frame (a Pinocchio frame), knee and joints."""

    sole_frame: str
    knee_joint: str
    joints: tuple[str, ...]


def solve_standing_pose(
    model: pin.Model,
    joint_names: Sequence[str],
    legs: Sequence[StandingLeg],
    knee_bend_rad: float,
    stance_width_m: float,
    pose_rad: Mapping[str, float],
    robot: str = "robot",
) -> dict[str, float]:
    """Every joint's angle in the standing pose (see the module docstring).

    Args:
        model: Pinocchio model with a free flyer as joint 1 and ``q[7 + k]`` = ``joint_names[k]``.
        joint_names: the actuated joints in ``q`` order.
        legs: exactly two, the left (+y) first.
        knee_bend_rad: the knees' mean angle.
        stance_width_m: distance between the sole centres.
        pose_rad: the other joints' angles (0 for those not given); a leg joint given here is
            only the solver's starting value.
        robot: the robot's name, for messages.

    Raises:
        RobotDescriptionError: bad names, no convergence, or a joint outside its range.
    """
    if len(legs) != 2:
        raise RobotDescriptionError(f"{robot}: a computed standing pose needs exactly two feet")
    index = {name: _BASE_NQ + k for k, name in enumerate(joint_names)}
    unknown_names = [j for leg in legs for j in leg.joints]
    for name in [*unknown_names, *pose_rad, *(leg.knee_joint for leg in legs)]:
        if name not in index:
            raise RobotDescriptionError(f"{robot}: [standing]: unknown joint {name!r}")
    for leg in legs:
        if leg.knee_joint not in leg.joints:
            raise RobotDescriptionError(
                f"{robot}: knee joint {leg.knee_joint!r} is not one of its leg's joints"
            )
        if not model.existFrame(leg.sole_frame):
            raise RobotDescriptionError(f"{robot}: no sole frame {leg.sole_frame!r}")
    data = model.createData()
    q0 = pin.neutral(model)
    for name, angle in pose_rad.items():
        q0[index[name]] = float(angle)
    for leg in legs:
        if leg.knee_joint not in pose_rad:
            q0[index[leg.knee_joint]] = knee_bend_rad
    unknown = np.array([index[j] for j in unknown_names], dtype=int)
    knees = np.array([index[leg.knee_joint] for leg in legs], dtype=int)
    frames = [model.getFrameId(leg.sole_frame) for leg in legs]

    def residual(x: np.ndarray) -> np.ndarray:
        q = q0.copy()
        q[unknown] = x
        com = pin.centerOfMass(model, data, q)
        pin.updateFramePlacements(model, data)
        left, right = (data.oMf[f] for f in frames)
        pl, pr = left.translation, right.translation
        return np.concatenate(
            [
                pin.log3(left.rotation),
                pin.log3(right.rotation),
                [
                    pl[0] - pr[0],
                    0.5 * (pl[0] + pr[0]) - com[0],
                    pl[1] - pr[1] - stance_width_m,
                    0.5 * (pl[1] + pr[1]) - com[1],
                    pl[2] - pr[2],
                    float(np.mean(q[knees])) - knee_bend_rad,
                ],
            ]
        )

    x = q0[unknown].copy()
    r = residual(x)
    for _ in range(_MAX_ITERATIONS):
        if np.max(np.abs(r)) < 0.1 * TOLERANCE:
            break
        jacobian = np.empty((r.size, x.size))
        for k in range(x.size):
            step = np.zeros(x.size)
            step[k] = _FD_STEP
            jacobian[:, k] = (residual(x + step) - residual(x - step)) / (2.0 * _FD_STEP)
        dx = np.linalg.lstsq(jacobian, -r, rcond=None)[0]
        scale = 1.0
        while True:  # backtracking: accept the first step that reduces the residual
            candidate = x + scale * dx
            r_candidate = residual(candidate)
            if np.linalg.norm(r_candidate) < np.linalg.norm(r) or scale < 1e-6:
                break
            scale *= 0.5
        x, r = candidate, r_candidate
    worst = float(np.max(np.abs(r)))
    if worst > TOLERANCE:
        raise RobotDescriptionError(
            f"{robot}: no standing pose with knee bend {knee_bend_rad:g} rad and stance width "
            f"{stance_width_m:g} m (residual {worst:.2e}); try a smaller bend or width"
        )
    q = q0.copy()
    q[unknown] = x
    lower = model.lowerPositionLimit
    upper = model.upperPositionLimit
    outside = [
        f"{name}={q[i]:.3f} not in [{lower[i]:.3f}, {upper[i]:.3f}]"
        for name, i in index.items()
        if not lower[i] <= q[i] <= upper[i]
    ]
    if outside:
        raise RobotDescriptionError(
            f"{robot}: the standing pose for knee bend {knee_bend_rad:g} rad and stance width "
            f"{stance_width_m:g} m puts joints outside their ranges: {outside}"
        )
    return {name: float(q[i]) for name, i in index.items()}
