"""Metrics of a run: fell / survived / recovered, foot events and steps, CoP and torque checks,
the JSON summary.

Definitions (DESIGN.md §1):

- *fell*: the pelvis below 50 % of its standing height or any geometry other than the soles on
  the ground (decided by the simulator).
- *recovered*: standing upright again. Not fallen, and over the last
  :data:`RECOVERY_WINDOW_S` of the run, at every tick: the CoM's horizontal speed under
  :data:`RECOVERED_COM_SPEED_MPS`; both soles on the ground (the simulator's contacts), each
  carrying at least :data:`SOLE_LOADED_WEIGHT_FRACTION` of the robot's weight (its force
  sensing) and level within :data:`SOLE_LEVEL_MAX_DEG`; the trunk and the pelvis within
  :data:`UPRIGHT_MAX_TILT_DEG` of upright (the angle between the body's z axis and the world's);
  every upper-body joint within :data:`UPPER_BODY_MAX_POSE_ERROR_DEG` of its standing pose; the
  CoM height within :data:`COM_HEIGHT_MAX_RELATIVE_ERROR` of its standing height.
  ``settle_time_s``: from the end of the last disturbance until this holds for good (None if it
  never does).
- *survived*: the old, looser test: not fallen, and at the end the CoM slower than
  :data:`RECOVERED_COM_SPEED_MPS` with both feet on the ground. A robot that stays on its feet
  bent over has survived, not recovered.
- *step*: a lift-off of a foot followed by a touchdown more than :data:`STEP_MIN_DISPLACEMENT_M`
  (horizontally) from where it left, whatever the controller's phase (the foot postural balance
  lifts and puts back down counts too). Lift-offs and touchdowns come from the simulator's foot
  contacts; contact breaks shorter than :data:`CONTACT_BOUNCE_MAX_S` (a landing's bounce) and
  touches shorter than it in mid-air (a scuff) are not events.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..model.description import load_robot
from ..sim.disturbances import body_or_trunk
from .closed_loop import RunOutcome

# ------------------------------------------------------------ the recovery criterion (DESIGN §1)
#: The criterion must hold at every tick of the run's last this many seconds.
RECOVERY_WINDOW_S = 0.5
#: CoM horizontal speed below which the robot is at rest (m/s).
RECOVERED_COM_SPEED_MPS = 0.05
#: A sole is level when its normal is within this of the world's z axis (deg).
SOLE_LEVEL_MAX_DEG = 3.0
#: A sole is loaded when its normal force is at least this fraction of the robot's weight.
SOLE_LOADED_WEIGHT_FRACTION = 0.1
#: Trunk and pelvis: largest tilt from upright (deg).
UPRIGHT_MAX_TILT_DEG = 5.0
#: Upper-body joints: largest distance from the standing (default) pose (deg).
UPPER_BODY_MAX_POSE_ERROR_DEG = 10.0
#: CoM height: largest relative distance from the standing CoM height.
COM_HEIGHT_MAX_RELATIVE_ERROR = 0.05
#: The criterion's conditions, in report order (keys of ``recovery_checks``).
RECOVERY_CONDITIONS = (
    "com_at_rest",
    "soles_down_loaded_level",
    "trunk_upright",
    "pelvis_upright",
    "upper_body_pose",
    "com_height",
)

# ------------------------------------------------------------------------ steps (DESIGN §1)
#: A flight of a foot is a step when it lands more than this far from where it left (m).
STEP_MIN_DISPLACEMENT_M = 0.02
#: Contact breaks (and mid-air touches) shorter than this are bounces, not events (s).
CONTACT_BOUNCE_MAX_S = 0.005

GRAVITY_MPS2 = 9.81
COP_CHECK_MIN_FORCE_N = 50.0
COP_CHECK_MAX_TILT_DEG = 5.0
COP_CHECK_SETTLE_TICKS = 20  # 20 ms at 1 kHz
#: Times in the summary are rounded to this many decimals (sim time accumulates float noise).
TIME_DECIMALS = 6


# ------------------------------------------------------------------------------ foot events
@dataclass(frozen=True)
class FootEvent:
    """A lift-off or a touchdown of one foot (from the simulator's contacts)."""

    kind: str  # "liftoff" | "touchdown"
    time_s: float
    foot: str
    position_m: list[float]
    #: the controller's phase at that tick
    phase: str


@dataclass(frozen=True)
class StepEvent:
    """One step: a lift-off and the touchdown that followed, more than 2 cm away."""

    liftoff_time_s: float
    touchdown_time_s: float
    swing_foot: str
    liftoff_position_m: list[float]
    touchdown_position_m: list[float]
    length_m: float
    #: the controller's phase at lift-off ("postural" when postural balance lifted the foot)
    phase_at_liftoff: str


def _debounced(contact: np.ndarray, min_ticks: int) -> np.ndarray:
    """``contact`` with breaks shorter than ``min_ticks`` filled, then touches shorter than
    ``min_ticks`` between two breaks removed (a run's leading state is kept as it is)."""
    out = contact.copy()
    for value in (False, True):  # first short breaks (False runs), then short touches
        n = len(out)
        i = 0
        while i < n:
            j = i
            while j < n and out[j] == out[i]:
                j += 1
            inner = i > 0 and j < n  # bounded on both sides by the other state
            if out[i] == value and inner and j - i < min_ticks:
                out[i:j] = not value
            i = j
    return out


def foot_events(outcome: RunOutcome) -> list[FootEvent]:
    """Every lift-off and touchdown of every foot, in time order (ties: in foot order).

    From the simulator's sole contacts (``log.feet_in_contact``), debounced by
    :data:`CONTACT_BOUNCE_MAX_S`; a foot not on the ground at the first tick has no lift-off
    before its first touchdown. Positions: the sole centre at the tick.
    """
    log = outcome.log
    if not log.records:
        return []
    contacts = np.asarray(log.feet_in_contact, dtype=bool).reshape(len(log.records), -1)
    times = np.asarray(log.time_s, dtype=float)
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1e-3
    min_ticks = max(1, round(CONTACT_BOUNCE_MAX_S / dt))
    events: list[tuple[int, int, FootEvent]] = []
    for k, foot in enumerate(log.foot_names):
        contact = _debounced(contacts[:, k], min_ticks)
        changes = np.flatnonzero(np.diff(contact.astype(np.int8))) + 1
        for i in changes.tolist():
            landed = bool(contact[i])
            if not landed and not contact[:i].any():
                continue  # never on the ground before: not a lift-off
            # the sole where it was last on the ground (lift-off) / where it touches (touchdown)
            at = i if landed else i - 1
            record = log.records[at]
            events.append(
                (
                    i,
                    k,
                    FootEvent(
                        kind="touchdown" if landed else "liftoff",
                        time_s=round(float(times[i]), TIME_DECIMALS),
                        foot=foot,
                        position_m=[float(x) for x in record.foot_positions_m[foot]],
                        phase=log.records[i].phase.value,
                    ),
                )
            )
    events.sort(key=lambda e: (e[0], e[1]))
    return [e for _, _, e in events]


def extract_steps(outcome: RunOutcome, events: list[FootEvent] | None = None) -> list[StepEvent]:
    """The steps: every lift-off whose touchdown lands more than :data:`STEP_MIN_DISPLACEMENT_M`
    (horizontally) from where the foot left, in the order of the lift-offs."""
    events = foot_events(outcome) if events is None else events
    steps: list[StepEvent] = []
    liftoffs: dict[str, FootEvent] = {}
    for event in events:
        if event.kind == "liftoff":
            liftoffs[event.foot] = event
            continue
        start = liftoffs.pop(event.foot, None)
        if start is None:
            continue
        p0, p1 = np.asarray(start.position_m), np.asarray(event.position_m)
        length = float(np.linalg.norm((p1 - p0)[:2]))
        if length > STEP_MIN_DISPLACEMENT_M:
            steps.append(
                StepEvent(
                    liftoff_time_s=start.time_s,
                    touchdown_time_s=event.time_s,
                    swing_foot=event.foot,
                    liftoff_position_m=start.position_m,
                    touchdown_position_m=event.position_m,
                    length_m=length,
                    phase_at_liftoff=start.phase,
                )
            )
    steps.sort(key=lambda s: s.liftoff_time_s)
    return steps


def phase_timeline(outcome: RunOutcome) -> list[dict[str, Any]]:
    """Consecutive phase intervals of the controller: [{"phase", "swing_foot", "start", "end"}].

    An interval runs from its first tick to the first tick of the next one (the last one to the
    last tick), so none has zero length; the touchdown tick, on which the controller clears its
    swing foot, still belongs to the landing it ends. ``swing_foot`` is the controller's: under
    postural balance, a foot it does not count as supporting (the simulator's view of the feet
    is ``foot_events``).
    """
    out: list[dict[str, Any]] = []
    for record in outcome.log.records:
        key = (record.phase.value, record.swing_foot)
        time_s = round(record.time_s, TIME_DECIMALS)
        if out and (
            (out[-1]["phase"], out[-1]["swing_foot"]) == key
            or (record.touchdown and out[-1]["phase"] == key[0])
        ):
            out[-1]["end"] = time_s
            continue
        if out:
            out[-1]["end"] = time_s
        out.append({"phase": key[0], "swing_foot": key[1], "start": time_s, "end": time_s})
    return out


def cop_violation_m(outcome: RunOutcome) -> float:
    """Largest distance of a measured foot CoP outside its sole (0 if always inside).

    Counted while the foot lies flat (sole within 5° of level) and has carried at least 50 N for
    the last 20 ms: the CoP from the F/T reading, p = o + (−τ_y, τ_x) / f_z, is the sole's CoP
    only for a flat sole resting on the ground; for a tilted foot it is the force line's
    crossing of the horizontal plane through the sole origin, and in the first milliseconds of
    a touchdown the sensor also feels the sole plate's deceleration. Ticks when the sole also
    touches something other than the floor (a thrown box lying there, the other foot) are left
    out, with the 20 ms after such a contact: the sensor then reads that force too.
    """
    log = outcome.log
    worst = 0.0
    forces = log.array("foot_normal_force_n")
    cops = log.array("measured_cop_m")
    for i, name in enumerate(log.foot_names):
        half_l, half_w = outcome.sole_half_sizes_m[name]
        rotations = np.array([r.foot_rotations[name] for r in log.records])
        flat = rotations[:, 2, 2] >= np.cos(np.radians(COP_CHECK_MAX_TILT_DEG))
        loaded = forces[:, i] >= COP_CHECK_MIN_FORCE_N
        window = COP_CHECK_SETTLE_TICKS
        settled = np.convolve(loaded.astype(int), np.ones(window, dtype=int), "full")[: len(loaded)]
        counted = (settled >= window) & flat
        if log.soles_touching_objects:
            # ... and for the settle window after such a contact (it flickers on and off).
            touching = log.array("soles_touching_objects")[:, i].astype(int)
            recent = np.convolve(touching, np.ones(window, dtype=int), "full")[: len(touching)]
            counted &= recent == 0
        if not np.any(counted):
            continue
        positions = np.array([r.foot_positions_m[name] for r in log.records])[counted]
        offset = cops[counted, i] - positions
        local = np.einsum("nji,nj->ni", rotations[counted], offset)[:, :2]  # Rᵀ (p − o)
        excess = np.maximum(np.abs(local) - np.array([half_l, half_w]), 0.0)
        worst = max(worst, float(np.max(np.linalg.norm(excess, axis=1))))
    return worst


def max_torque_ratio(outcome: RunOutcome) -> float:
    """max_t max_j |τ_j| / τ_max,j of the torques sent to the motors (≤ 1 means within limits;
    the controller's guard clip keeps them there: see :func:`max_commanded_torque_ratio`)."""
    torques = outcome.log.array("torques_nm")
    return float(np.max(np.abs(torques) / outcome.torque_limits_nm)) if torques.size else 0.0


def max_commanded_torque_ratio(outcome: RunOutcome) -> float:
    """max_t max_j |τ_j| / τ_max,j of stage 3's torques before the guard clip: above 1, the
    optimisation missed a torque limit (it relaxed it, or a fallback) and the clip took
    (ratio − 1) τ_max off the largest torque."""
    return max((r.torque_ratio for r in outcome.log.records), default=0.0)


def survived(outcome: RunOutcome) -> bool:
    """The loose test: not fallen, and at the end the CoM at rest with both feet down."""
    if outcome.fell or not outcome.log.records:
        return False
    final = outcome.log.records[-1]
    both_down = bool(np.all(outcome.log.feet_in_contact[-1]))
    return both_down and float(np.linalg.norm(final.com_velocity_mps)) < RECOVERED_COM_SPEED_MPS


def last_disturbance_end_s(outcome: RunOutcome) -> float:
    """When the last disturbance ends: a push's end, a box's arrival at its target (launch time
    + launch distance / speed); 0 without any."""
    scenario = outcome.scenario
    ends = [p.end_s for p in scenario.pushes]
    ends += [
        b.start_s + (b.launch_distance_m / b.speed_mps if b.speed_mps > 0 else 0.0)
        for b in scenario.boxes
    ]
    return max(ends, default=0.0)


@dataclass(frozen=True)
class Recovery:
    """The recovery criterion applied to a run (module docstring).

    Attributes:
        recovered: the criterion holds over the last :data:`RECOVERY_WINDOW_S`.
        settle_time_s: from the end of the last disturbance until the criterion holds for good
            (0 if it held throughout from then on), None if not recovered.
        checks: per condition of :data:`RECOVERY_CONDITIONS`, whether it holds over the window.
        final_trunk_tilt_deg, final_pelvis_tilt_deg: at the last tick.
        upper_body_pose_error_deg: at the last tick, the largest over the upper-body joints.
        com_height_error: at the last tick, (z_CoM − z_standing) / z_standing.
    """

    recovered: bool
    settle_time_s: float | None
    checks: dict[str, bool]
    final_trunk_tilt_deg: float
    final_pelvis_tilt_deg: float
    upper_body_pose_error_deg: float
    com_height_error: float


def upright_conditions(outcome: RunOutcome) -> dict[str, np.ndarray]:
    """Per condition of :data:`RECOVERY_CONDITIONS`, whether it holds at each tick (n,)."""
    log = outcome.log
    n = len(log.records)
    velocity = log.record_array("com_velocity_mps").reshape(n, 3)
    com_z = log.record_array("com_position_m").reshape(n, 3)[:, 2]
    contact = np.asarray(log.feet_in_contact, dtype=bool).reshape(n, -1)
    force = np.asarray(log.foot_normal_force_n, dtype=float).reshape(n, -1)
    level_cos = math.cos(math.radians(SOLE_LEVEL_MAX_DEG))
    level = np.array(
        [[r.foot_rotations[f][2, 2] >= level_cos for f in log.foot_names] for r in log.records],
        dtype=bool,
    ).reshape(n, -1)
    weight = outcome.total_mass_kg * GRAVITY_MPS2
    loaded = force >= SOLE_LOADED_WEIGHT_FRACTION * weight
    max_tilt = math.radians(UPRIGHT_MAX_TILT_DEG)
    standing_z = log.standing_com_height_m
    with np.errstate(invalid="ignore"):
        return {
            "com_at_rest": np.linalg.norm(velocity[:, :2], axis=1) < RECOVERED_COM_SPEED_MPS,
            "soles_down_loaded_level": np.all(contact & loaded & level, axis=1),
            "trunk_upright": np.asarray(log.trunk_tilt_rad) < max_tilt,
            "pelvis_upright": np.asarray(log.pelvis_tilt_rad) < max_tilt,
            "upper_body_pose": np.asarray(log.upper_body_pose_error_rad)
            < math.radians(UPPER_BODY_MAX_POSE_ERROR_DEG),
            "com_height": np.abs(com_z / standing_z - 1.0) < COM_HEIGHT_MAX_RELATIVE_ERROR,
        }


def recovery(outcome: RunOutcome) -> Recovery:
    """The recovery criterion of DESIGN §1 on ``outcome`` (see :class:`Recovery`)."""
    log = outcome.log
    n = len(log.records)
    if n == 0:
        nan = math.nan
        checks = dict.fromkeys(RECOVERY_CONDITIONS, False)
        return Recovery(False, None, checks, nan, nan, nan, nan)
    times = np.asarray(log.time_s, dtype=float)
    conditions = upright_conditions(outcome)
    upright = np.logical_and.reduce([conditions[c] for c in RECOVERY_CONDITIONS])
    dt = float(np.median(np.diff(times))) if n > 1 else 0.0
    # the window: the ticks of the last RECOVERY_WINDOW_S; the run must be that long
    window = times > times[-1] - RECOVERY_WINDOW_S + 0.5 * dt
    long_enough = bool(times[-1] >= RECOVERY_WINDOW_S - 0.5 * dt)
    checks = {c: bool(long_enough and np.all(conditions[c][window])) for c in RECOVERY_CONDITIONS}
    recovered = not outcome.fell and long_enough and bool(np.all(upright[window]))
    settle: float | None = None
    if recovered:
        failed = np.flatnonzero(~upright)
        since = times[failed[-1] + 1] if failed.size else times[0] - dt  # holds for good from
        settle = round(max(0.0, float(since) - last_disturbance_end_s(outcome)), TIME_DECIMALS)
    com_z = float(log.records[-1].com_position_m[2])
    return Recovery(
        recovered=recovered,
        settle_time_s=settle,
        checks=checks,
        final_trunk_tilt_deg=math.degrees(float(log.trunk_tilt_rad[-1])),
        final_pelvis_tilt_deg=math.degrees(float(log.pelvis_tilt_rad[-1])),
        upper_body_pose_error_deg=math.degrees(float(log.upper_body_pose_error_rad[-1])),
        com_height_error=com_z / log.standing_com_height_m - 1.0,
    )


def recovered(outcome: RunOutcome) -> bool:
    """Whether the robot stands upright again at the end (:func:`recovery`)."""
    return recovery(outcome).recovered


def summary(outcome: RunOutcome) -> dict[str, Any]:
    """The JSON summary of a run (the CLI's ``--json`` output)."""
    scenario = outcome.scenario
    log = outcome.log
    events = foot_events(outcome)
    steps = extract_steps(outcome, events)
    upright = recovery(outcome)
    com_velocity = log.record_array("com_velocity_mps")
    impulse = float(sum(p.impulse_ns for p in scenario.pushes))
    description = load_robot(scenario.robot) if scenario.pushes else None
    torques = log.array("torques_nm")
    times = np.array([[r.stage_times_us.get(k, 0.0) for k in ("total",)] for r in log.records])
    return {
        "robot": scenario.robot,
        "controller": scenario.controller,
        "mismatch": scenario.mismatch.changed(),
        "fell": outcome.fell,
        "fall_time": outcome.fall_time_s,
        "fall_reason": outcome.fall_reason,
        "recovered": upright.recovered,
        "survived": survived(outcome),
        "settle_time_s": upright.settle_time_s,
        "final_trunk_tilt_deg": upright.final_trunk_tilt_deg,
        "final_pelvis_tilt_deg": upright.final_pelvis_tilt_deg,
        # How far over the robot bent on the way (a recovery through a trunk bent double is
        # upright at the end but not a graceful one).
        "peak_trunk_tilt_deg": math.degrees(float(np.max(log.trunk_tilt_rad))),
        "peak_pelvis_tilt_deg": math.degrees(float(np.max(log.pelvis_tilt_rad))),
        "upper_body_pose_error_deg": upright.upper_body_pose_error_deg,
        "com_height_error": upright.com_height_error,
        "recovery_checks": upright.checks,
        "steps": len(steps),
        "step_lengths": [s.length_m for s in steps],
        "step_events": [asdict(s) for s in steps],
        "foot_events": [asdict(e) for e in events],
        "phase_timeline": phase_timeline(outcome),
        "swing_collisions": len(log.leg_collisions),
        "swing_collision_events": [
            {"time": t, "geoms": list(pair)} for t, pair in log.leg_collisions[:50]
        ],
        "pushes": [
            {
                "force": p.force_n,
                "duration": p.duration_s,
                "direction": p.direction_deg,
                "start": p.start_s,
                "body": body_or_trunk(p.body, description) if description else p.body,
                "impulse": p.impulse_ns,
                "delta_v": p.impulse_ns / outcome.total_mass_kg,
            }
            for p in scenario.pushes
        ],
        "boxes": len(scenario.boxes),
        "impulse": impulse,
        "delta_v": impulse / outcome.total_mass_kg,
        "total_mass": outcome.total_mass_kg,
        "max_com_speed": float(np.max(np.linalg.norm(com_velocity, axis=1)))
        if len(com_velocity)
        else 0.0,
        "final_com_speed": float(np.linalg.norm(com_velocity[-1])) if len(com_velocity) else 0.0,
        "max_cop_outside_sole": cop_violation_m(outcome),
        "max_torque_ratio": max_torque_ratio(outcome),
        "max_commanded_torque_ratio": max_commanded_torque_ratio(outcome),
        "torques_finite": bool(np.all(np.isfinite(torques))),
        "sim_time": log.time_s[-1] if log.time_s else 0.0,
        "wall_time": outcome.wall_time_s,
        "real_time_factor": (log.time_s[-1] / outcome.wall_time_s)
        if log.time_s and outcome.wall_time_s > 0
        else 0.0,
        "controller_tick_us_median": float(np.median(times)) if len(times) else 0.0,
    }
