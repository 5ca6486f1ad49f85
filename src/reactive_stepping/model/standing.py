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

import math
from collections.abc import Callable, Mapping, Sequence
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

    x, r = _newton(residual, q0[unknown].copy())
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


def _newton(
    residual: Callable[[np.ndarray], np.ndarray], x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """x with residual(x) ≈ 0 and that residual: Newton's method, the Jacobian by central
    differences, the least-norm step, backtracking until the residual's norm decreases."""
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
    return x, r


def widest_stance_m(
    model: pin.Model,
    q_standing: np.ndarray,
    sole_frames: Sequence[str],
    leg_joint_indices: Sequence[Sequence[int]],
    sole_half_widths_m: Sequence[float],
    resolution_m: float = 1e-3,
) -> float:
    """The widest stance the legs stand in with the body over one foot.

    The distance w between the sole centres, side by side (equal x), such that the legs' joints
    put both soles flat on the ground, the base upright where it stands in ``q_standing``, the
    CoM at its standing height z₀ above the soles, above the soles' midpoint in x and above the
    inner edge of one sole in y (the least the CoM must move to stand on that foot alone:
    y_G = y_support ∓ the sole's half width), with every joint within its range. The leg joints
    are the unknowns (Newton's method as in :func:`solve_standing_pose`), the other joints keep
    their standing angles; w is found by bisection from the standing width (to
    ``resolution_m``), continuing each solve from the last feasible one, and the result is the
    smaller over the two choices of the foot stood on (the standing width itself if the legs
    cannot hold the CoM over an inner edge even there). A stance this wide or wider cannot be
    left by lifting the other foot without a joint at its stop.

    Args:
        model: Pinocchio model with a free flyer as joint 1.
        q_standing: its standing configuration (both soles flat on z = 0).
        sole_frames: the two sole frames, left (+y) first.
        leg_joint_indices: each leg's joints as indices in ``q`` (one coordinate each).
        sole_half_widths_m: each sole's half width.
        resolution_m: the bisection's resolution.
    """
    data = model.createData()
    frames = [model.getFrameId(f) for f in sole_frames]
    unknown = np.array([i for leg in leg_joint_indices for i in leg], dtype=int)
    com = pin.centerOfMass(model, data, q_standing)
    pin.updateFramePlacements(model, data)
    ground = float(data.oMf[frames[0]].translation[2])
    height = float(com[2]) - ground
    standing = abs(float(data.oMf[frames[0]].translation[1] - data.oMf[frames[1]].translation[1]))
    lower, upper = model.lowerPositionLimit[unknown], model.upperPositionLimit[unknown]

    def solve(width: float, support: int, x0: np.ndarray) -> np.ndarray | None:
        inner = sole_half_widths_m[support] if support == 0 else -sole_half_widths_m[support]

        def residual(x: np.ndarray) -> np.ndarray:
            q = q_standing.copy()
            q[unknown] = x
            c = pin.centerOfMass(model, data, q)
            pin.updateFramePlacements(model, data)
            pl = data.oMf[frames[0]].translation
            pr = data.oMf[frames[1]].translation
            stood = data.oMf[frames[support]].translation
            return np.concatenate(
                [
                    pin.log3(data.oMf[frames[0]].rotation),
                    pin.log3(data.oMf[frames[1]].rotation),
                    [
                        pl[0] - pr[0],
                        0.5 * (pl[0] + pr[0]) - c[0],
                        pl[1] - pr[1] - width,
                        c[1] - (stood[1] - inner),
                        pl[2] - pr[2],
                        c[2] - pl[2] - height,
                    ],
                ]
            )

        x, r = _newton(residual, x0.copy())
        if float(np.max(np.abs(r))) > TOLERANCE or np.any(x < lower) or np.any(x > upper):
            return None
        return x

    widest = math.inf
    for support in (0, 1):
        x = solve(standing, support, q_standing[unknown])
        if x is None:
            return standing
        low, high = standing, standing + 4.0 * height
        while high - low > resolution_m:
            mid = 0.5 * (low + high)
            found = solve(mid, support, x)
            if found is None:
                high = mid
            else:
                low, x = mid, found
        widest = min(widest, low)
    return widest
