"""Random-disturbance campaign (issue 15): N seeded random disturbances, each run once.

The distribution (run ``i`` of seed ``S`` is drawn from its own generator
``numpy.random.default_rng([S, i])``: a campaign of N runs is the first N runs of any longer
campaign with the same seed, and the same seed gives the same runs bit for bit):

- kind: ``push`` (a single push) with probability 0.7, ``double`` (two pushes in a row) 0.2,
  ``boxes`` (a volley of thrown boxes) 0.1;
- a push: the body group ``trunk`` 0.4, ``pelvis`` 0.2, ``upper_arm`` 0.2, ``thigh`` 0.2 (left
  or right with equal chance; the bodies come from the robot's description, :func:`push_bodies`);
  direction uniform in [0°, 360°) (0° forward, 90° left), rounded to 0.1°; duration
  log-uniform in [0.05, 1.0] s, rounded to 1 ms; start uniform in [0.2, 1.0] s, rounded to
  1 ms; a target normalised Δv n uniform in [0, 1.1] (each push of a double: [0, 0.8]), turned
  into the force F = m · n · bound / T rounded to 0.01 N (m the simulated robot's mass: the
  described one times a mismatch's ``mass_scale``, so that n is the plant's);
- a double push: two pushes drawn as above, the second starting 0-1 s (uniform) after the first
  ends;
- boxes: ``seeded_box_throws(count, seed, sizes)`` of the ``boxes`` command (paper Fig. 11: 2-4
  kg at 4-6 m/s from uniformly random directions, one every 1.5 s from 0.5 s; masses and heights
  scaled to the robot) with a count uniform in 2..6 and a seed uniform in [0, 2³¹).

Normalisation (DESIGN §5): each push's Δv = F·T/m is divided by the robot's LIP one-step bound for
that push's duration and direction (:mod:`.capturability`, l_max the stepping controller's
``max_step_length_leg_lengths`` × the leg length, Δt_s = :data:`STEP_TIME_S`):
``normalized_delta_v`` = Δv / bound, 1 at the one-step limit of the linear inverted pendulum. A
double push reports the larger of its two pushes' values; a box volley none (null).

Simulated time: by default each run lasts until :data:`SETTLE_S` after its last disturbance
ends (the boxes command's own time for a volley). With ``sim_time_s`` T every run lasts T; a
run whose disturbances would end later than T − :data:`END_MARGIN_S` has its timeline (start
after 0.2 s, durations, gap) scaled down as a whole to end then (the normalised Δv is kept, so
the force grows), and a volley keeps the boxes thrown by then (at least one).

Each run is ``run_scenario`` on its scenario, cached in ``DIR/runs/`` like the envelope's runs
(:func:`.envelope.cached_run`; a re-run reads finished runs back). A run that raises or
diverges is recorded with its ``error`` (the message), not fallen and not recovered, and the
campaign goes on; it is simulated again on a re-run. Every run carries the ``command`` that
reproduces it: the ``push`` or ``boxes`` command line, or (double pushes) the text of a scenario
TOML file for ``reactive-stepping run``.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import shlex
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from ..errors import InvalidInputError, UnknownNameError
from ..model.dynamics import robot_sizes
from ..sim.disturbances import (
    BOX_FIRST_S,
    BOX_INTERVAL_S,
    Push,
    box_sim_time_s,
    seeded_box_throws,
)
from ..sim.mismatch import NO_MISMATCH, PlantMismatch
from .capturability import CapturabilityBounds, robot_bounds
from .executor import Progress, run_jobs
from .scenario import DEFAULT_ROBOT, MAX_SIM_TIME_S, Scenario

KINDS = ("push", "double", "boxes")
KIND_PROBABILITIES = (0.7, 0.2, 0.1)
BODY_GROUPS = ("trunk", "pelvis", "upper_arm", "thigh")
BODY_PROBABILITIES = (0.4, 0.2, 0.2, 0.2)
DURATION_RANGE_S = (0.05, 1.0)
START_RANGE_S = (0.2, 1.0)
SINGLE_NORMALIZED_RANGE = (0.0, 1.1)
DOUBLE_NORMALIZED_RANGE = (0.0, 0.8)
DOUBLE_GAP_RANGE_S = (0.0, 1.0)
BOX_COUNT_RANGE = (2, 6)
#: Default simulated time after the last disturbance (s).
SETTLE_S = 3.0
#: With a fixed sim time, disturbances end at least this long before the end (s).
END_MARGIN_S = 0.5
#: Shortest fixed sim time (s).
MIN_SIM_TIME_S = 1.0
#: Δt_s of the LIP bound (s), as the envelope's default.
STEP_TIME_S = 0.4
#: Largest campaign (runs).
MAX_COUNT = 100_000
#: A band-filtered campaign looks at most this many draws per run it keeps.
MAX_FILTER_DRAWS = 50
#: Normalised-Δv bands of the report (upper edges; the last is open).
NORMALIZED_BANDS = (0.2, 0.4, 0.6, 0.8, 1.0, math.inf)
#: Push-duration bands of the report (upper edges, s).
DURATION_BANDS_S = (0.15, 0.4, math.inf)
#: Direction sectors of the report: 90° wide, centred on these (forward, left, back, right).
SECTORS = (("forward", 0.0), ("left", 90.0), ("backward", 180.0), ("right", 270.0))
#: Worst cases listed.
WORST_COUNT = 10


# ------------------------------------------------------------------------------ bodies
def _chain_to(parents: np.ndarray, root: int, leaf: int) -> list[int]:
    """Bodies from ``root``'s child down to ``leaf`` (empty if ``leaf`` is not below ``root``)."""
    chain = []
    body = leaf
    while body not in (root, 0):
        chain.append(body)
        body = int(parents[body])
    return chain[::-1] if body == root else []


#: The upper segment of a limb is the body spanning this fraction of the limb's length.
UPPER_SEGMENT_FRACTION = 0.35


def _upper_segment(positions: np.ndarray, chain: list[int]) -> int | None:
    """The limb's upper segment (thigh, upper arm): along ``chain`` (root side first), each
    body spans from its origin to the next body's origin; the upper segment is the body whose
    span contains the point :data:`UPPER_SEGMENT_FRACTION` of the limb's length from its root
    (past the short links of a 3-axis hip or shoulder, before the knee or the elbow)."""
    if len(chain) < 2:
        return None
    segments = [
        float(np.linalg.norm(positions[b] - positions[c])) for b, c in itertools.pairwise(chain)
    ]
    total = sum(segments)
    if total <= 0.0:
        return None
    reached = 0.0
    for body, length in zip(chain[:-1], segments, strict=True):
        reached += length
        if reached >= UPPER_SEGMENT_FRACTION * total:
            return body
    return None  # pragma: no cover - the last span always reaches the total


@cache
def push_bodies(robot: str) -> dict[str, tuple[str, ...]]:
    """The bodies of each body group of ``robot`` (group -> names; an empty group is drawn as
    the trunk).

    trunk and pelvis: the description's ``trunk_body`` and ``pelvis_body``. thigh: per foot,
    the upper segment (:func:`_upper_segment`) of the chain from the pelvis to the foot's body
    (for a 6-joint leg, a body of the hip's last joints or the thigh link itself).
    upper_arm: per side, the upper segment of the chain from the trunk to the leaf body
    farthest from it along the tree on that side (the hand; the head is on neither side), in
    the model's zero pose. The description names no limbs; this finds them in its model tree.
    """
    import mujoco

    from ..model.description import load_robot

    description = load_robot(robot)
    model = mujoco.MjModel.from_xml_path(str(description.mjcf_path))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    parents = np.asarray(model.body_parentid)
    positions = np.asarray(data.xpos)
    name_to_id = {model.body(i).name: i for i in range(model.nbody)}
    pelvis = name_to_id[description.pelvis_body]
    trunk = name_to_id[description.trunk_body]
    legs: set[int] = set()
    thighs = []
    for foot in description.feet:
        chain = _chain_to(parents, pelvis, name_to_id[foot.body])
        legs.update(chain)
        thigh = _upper_segment(positions, chain)
        if thigh is not None and thigh not in (pelvis, trunk):
            thighs.append(model.body(thigh).name)
    children = {int(parents[i]) for i in range(1, model.nbody)}
    leaves = [i for i in range(1, model.nbody) if i not in children and i not in legs]
    arms = []
    lateral = positions[trunk, 1]
    for side in (1.0, -1.0):
        best: tuple[float, list[int]] | None = None
        for leaf in leaves:
            chain = _chain_to(parents, trunk, leaf)
            if not chain or side * (positions[leaf, 1] - lateral) < 0.02:
                continue
            length = sum(
                float(np.linalg.norm(positions[b] - positions[int(parents[b])])) for b in chain
            )
            if best is None or length > best[0] + 1e-9:
                best = (length, chain)
        if best is not None:
            arm = _upper_segment(positions, best[1])
            if arm is not None:
                arms.append(model.body(arm).name)
    return {
        "trunk": (description.trunk_body,),
        "pelvis": (description.pelvis_body,),
        "upper_arm": tuple(arms),
        "thigh": tuple(thighs),
    }


# --------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class CampaignSpec:
    """A campaign.

    Attributes:
        count: runs N.
        seed: campaign seed S (>= 0).
        robot, controller, engine: of every run.
        sim_time_s: every run's simulated time; None: until :data:`SETTLE_S` after its last
            disturbance.
        config_overrides: controller overrides of every run (typed values).
        mismatch: how every run's simulated robot departs from the controller's model.
        max_normalized: None, or keep only the pushes and double pushes whose normalised Δv is
            at most this (the first ``count`` such runs of the seed's stream, each keeping its
            index; no box volleys): a campaign of one band, e.g. the sensitivity study's.
    """

    count: int
    seed: int = 0
    robot: str = DEFAULT_ROBOT
    controller: str = "stepping"
    engine: str = "mujoco"
    sim_time_s: float | None = None
    config_overrides: dict[str, Any] = field(default_factory=dict)
    mismatch: PlantMismatch = NO_MISMATCH
    max_normalized: float | None = None

    def validate(self) -> None:
        from ..control.controller import CONTROLLER_KINDS
        from ..model.description import check_robot
        from ..sim.engines import check_engine

        for name, value, top in (("count", self.count, MAX_COUNT), ("seed", self.seed, 2**63)):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= top:
                low = 1 if name == "count" else 0
                raise InvalidInputError(f"{name} must be an integer {low}..{top}, got {value!r}")
        if self.count < 1:
            raise InvalidInputError(f"count must be an integer 1..{MAX_COUNT}, got {self.count}")
        check_robot(self.robot)
        check_engine(self.engine)
        if self.controller not in CONTROLLER_KINDS:
            raise UnknownNameError("controller", self.controller, CONTROLLER_KINDS)
        if self.max_normalized is not None and not (
            isinstance(self.max_normalized, int | float)
            and not isinstance(self.max_normalized, bool)
            and 0.05 <= self.max_normalized <= 2.0
        ):
            raise InvalidInputError(
                f"max normalised Δv must be a number in [0.05, 2], got {self.max_normalized!r}"
            )
        if self.sim_time_s is not None and not (
            MIN_SIM_TIME_S <= self.sim_time_s <= MAX_SIM_TIME_S
        ):
            raise InvalidInputError(
                f"campaign sim time must be {MIN_SIM_TIME_S:g}..{MAX_SIM_TIME_S:g} s, "
                f"got {self.sim_time_s!r}"
            )

    def bounds(self) -> CapturabilityBounds:
        return _bounds(self.robot, _max_step_length_leg_lengths(self.config_overrides))


def _max_step_length_leg_lengths(overrides: dict[str, Any]) -> float:
    from ..config import apply_overrides
    from ..control.behaviors.capture_point import split_overrides
    from ..control.config import ControllerConfig

    base, _ = split_overrides(overrides)
    return float(apply_overrides(ControllerConfig(), base).stepping.max_step_length_leg_lengths)


@cache
def _bounds(robot: str, max_step_length_leg_lengths: float) -> CapturabilityBounds:
    return robot_bounds(robot, None, STEP_TIME_S, max_step_length_leg_lengths)


# ------------------------------------------------------------------------- the draws
@dataclass(frozen=True)
class DrawnPush:
    """A push as drawn: the group and normalised Δv it was drawn for."""

    group: str
    body: str
    direction_deg: float
    duration_s: float
    start_s: float
    normalized: float


@dataclass(frozen=True)
class CampaignRun:
    """One run of a campaign: what was drawn and the scenario that simulates it."""

    index: int
    kind: str
    scenario: Scenario
    groups: tuple[str, ...] = ()
    normalized: tuple[float, ...] = ()
    bounds_mps: tuple[float, ...] = ()
    box_count: int | None = None
    box_seed: int | None = None


def _draw_push(
    rng: np.random.Generator, bodies: dict[str, tuple[str, ...]], normalized: tuple[float, float]
) -> tuple[str, str, float, float, float, float]:
    """(group, body, direction, duration, start offset after 0.2 s, n): always 6 draws."""
    group = BODY_GROUPS[int(rng.choice(len(BODY_GROUPS), p=BODY_PROBABILITIES))]
    side = float(rng.random())
    direction = float(rng.uniform(0.0, 360.0))
    lo, hi = DURATION_RANGE_S
    duration = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    start = float(rng.uniform(*START_RANGE_S))
    n = float(rng.uniform(*normalized))
    names = bodies[group] or bodies["trunk"]
    body = names[min(int(side * len(names)), len(names) - 1)]
    return group, body, direction % 360.0, duration, start, n


def _round(value: float, decimals: int) -> float:
    return float(round(value, decimals))


def draw_run(spec: CampaignSpec, index: int) -> CampaignRun:
    """Run ``index`` of the campaign (module docstring)."""
    rng = np.random.default_rng([spec.seed, index])
    kind = KINDS[int(rng.choice(len(KINDS), p=KIND_PROBABILITIES))]
    common: dict[str, Any] = {
        "robot": spec.robot,
        "controller": spec.controller,
        "engine": spec.engine,
        "config_overrides": dict(spec.config_overrides),
        "mismatch": spec.mismatch,
    }
    if kind == "boxes":
        count = int(rng.integers(BOX_COUNT_RANGE[0], BOX_COUNT_RANGE[1] + 1))
        box_seed = int(rng.integers(0, 2**31))
        sim_time = box_sim_time_s(count)
        if spec.sim_time_s is not None:
            sim_time = spec.sim_time_s
            latest = sim_time - END_MARGIN_S
            count = max(1, min(count, math.floor((latest - BOX_FIRST_S) / BOX_INTERVAL_S) + 1))
        boxes = seeded_box_throws(count, box_seed, robot_sizes(spec.robot))
        scenario = Scenario(sim_time_s=sim_time, boxes=boxes, **common)
        return CampaignRun(index, kind, scenario, box_count=count, box_seed=box_seed)
    bodies = push_bodies(spec.robot)
    bounds = spec.bounds()
    n_range = SINGLE_NORMALIZED_RANGE if kind == "push" else DOUBLE_NORMALIZED_RANGE
    first = _draw_push(rng, bodies, n_range)
    drawn = [first]
    gap = 0.0
    if kind == "double":
        drawn.append(_draw_push(rng, bodies, n_range))
        gap = float(rng.uniform(*DOUBLE_GAP_RANGE_S))
    # The timeline: offset of the first start after START_RANGE_S[0], durations, the gap.
    offset = first[4] - START_RANGE_S[0]
    durations = [d[3] for d in drawn]
    end = START_RANGE_S[0] + offset + sum(durations) + (gap if kind == "double" else 0.0)
    scale = 1.0
    if spec.sim_time_s is not None:
        latest = spec.sim_time_s - END_MARGIN_S
        if end > latest:
            scale = (latest - START_RANGE_S[0]) / (end - START_RANGE_S[0])
    starts = [START_RANGE_S[0] + offset * scale]
    durations = [max(_round(d * scale, 3), 0.001) for d in durations]
    starts[0] = _round(starts[0], 3)
    if kind == "double":
        starts.append(_round(starts[0] + durations[0] + gap * scale, 3))
    pushes = []
    normalized = []
    limits = []
    for (_, body, direction, _, _, n), start, duration in zip(
        drawn, starts, durations, strict=True
    ):
        direction = _round(direction, 1) % 360.0
        bound = bounds.delta_v_mps(direction, 1, duration)
        mass = bounds.mass_kg * spec.mismatch.mass_scale  # the plant's (the robot pushed)
        force = _round(mass * n * bound / duration, 2)
        pushes.append(Push(force, duration, direction, start, body))
        normalized.append(force * duration / mass / bound)
        limits.append(bound)
    last_end = max(p.end_s for p in pushes)
    sim_time = spec.sim_time_s if spec.sim_time_s is not None else _round(last_end + SETTLE_S, 3)
    scenario = Scenario(sim_time_s=sim_time, pushes=tuple(pushes), **common)
    return CampaignRun(
        index,
        kind,
        scenario,
        groups=tuple(d[0] for d in drawn),
        normalized=tuple(normalized),
        bounds_mps=tuple(limits),
    )


def draw_runs(spec: CampaignSpec) -> list[CampaignRun]:
    """Every run of the campaign, in index order."""
    spec.validate()
    if spec.max_normalized is None:
        return [draw_run(spec, i) for i in range(spec.count)]
    runs: list[CampaignRun] = []
    for index in range(MAX_FILTER_DRAWS * spec.count):
        run = draw_run(spec, index)
        if run.normalized and max(run.normalized) <= spec.max_normalized:
            runs.append(run)
            if len(runs) == spec.count:
                return runs
    raise InvalidInputError(  # pragma: no cover - a band of ≥ 0.05 holds ~5 % of the draws
        f"fewer than {spec.count} runs at normalised Δv ≤ {spec.max_normalized:g} in the first "
        f"{MAX_FILTER_DRAWS * spec.count} draws of seed {spec.seed}"
    )


# ------------------------------------------------------------------------ reproducing
def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return json.dumps(str(value))


def scenario_toml(scenario: Scenario) -> str:
    """The text of a scenario TOML file that ``reactive-stepping run`` reads back as
    ``scenario`` (:func:`.scenario.scenario_from_dict`)."""
    lines = [
        f"robot = {_toml_value(scenario.robot)}",
        f"controller = {_toml_value(scenario.controller)}",
        f"engine = {_toml_value(scenario.engine)}",
        f"sim_time = {_toml_value(float(scenario.sim_time_s))}",
    ]
    for p in scenario.pushes:
        lines += [
            "",
            "[[pushes]]",
            f"force = {_toml_value(float(p.force_n))}",
            f"duration = {_toml_value(float(p.duration_s))}",
            f"direction = {_toml_value(float(p.direction_deg))}",
            f"start = {_toml_value(float(p.start_s))}",
            *(() if p.body is None else (f"body = {_toml_value(p.body)}",)),
        ]
    for b in scenario.boxes:
        lines += [
            "",
            "[[boxes]]",
            f"mass = {_toml_value(float(b.mass_kg))}",
            f"size = {_toml_value(float(b.size_m))}",
            f"speed = {_toml_value(float(b.speed_mps))}",
            f"direction = {_toml_value(float(b.direction_deg))}",
            f"height = {_toml_value(float(b.height_m))}",
            f"start = {_toml_value(float(b.start_s))}",
            *(() if b.target_body is None else (f"body = {_toml_value(b.target_body)}",)),
        ]
    if scenario.config_overrides:
        lines += ["", "[config]"]
        for key in sorted(scenario.config_overrides):
            lines.append(f"{key} = {_toml_value(scenario.config_overrides[key])}")
    mismatch = scenario.mismatch.changed()
    if mismatch:
        lines += ["", "[mismatch]"]
        lines += [f"{key} = {_toml_value(mismatch[key])}" for key in sorted(mismatch)]
    return "\n".join(lines) + "\n"


def _set_args(overrides: dict[str, Any]) -> list[str]:
    out = []
    for key in sorted(overrides):
        value = overrides[key]
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, list | tuple):
            text = ",".join(repr(v) for v in value)
        else:
            text = repr(value) if isinstance(value, float) else str(value)
        out += ["--set", f"{key}={text}"]
    return out


def _mismatch_args(changed: dict[str, Any]) -> list[str]:
    return [a for key in sorted(changed) for a in ("--mismatch", f"{key}={changed[key]!r}")]


def command(run: CampaignRun) -> str:
    """The command line (single push, boxes) or scenario TOML text (double push) that
    reproduces ``run``."""
    s = run.scenario
    common = [
        "--controller",
        s.controller,
        "--robot",
        s.robot,
        "--engine",
        s.engine,
        "--sim-time",
        repr(float(s.sim_time_s)),
        *_set_args(s.config_overrides),
        *_mismatch_args(s.mismatch.changed()),
    ]
    if run.kind == "push":
        p = s.pushes[0]
        args = [
            "reactive-stepping",
            "push",
            "--force",
            repr(p.force_n),
            "--duration",
            repr(p.duration_s),
            "--direction",
            repr(p.direction_deg),
            "--start",
            repr(p.start_s),
            *(() if p.body is None else ("--body", p.body)),
            *common,
        ]
        return shlex.join(args)
    if run.kind == "boxes":
        args = [
            "reactive-stepping",
            "boxes",
            "--count",
            str(run.box_count),
            "--seed",
            str(run.box_seed),
            *common,
        ]
        return shlex.join(args)
    return scenario_toml(s)


# ----------------------------------------------------------------------------- running
#: Run-record fields copied into each campaign run (the envelope's record, wall time left out).
RECORD_FIELDS = (
    "recovered",
    "survived",
    "fell",
    "fall_time_s",
    "settle_time_s",
    "final_trunk_tilt_deg",
    "final_pelvis_tilt_deg",
    "upper_body_pose_error_deg",
    "com_height_error",
    "steps",
    "step_lengths_m",
    "impulse_ns",
    "delta_v_mps",
    "max_com_speed_mps",
    "final_com_speed_mps",
)


@dataclass(frozen=True)
class CampaignJob:
    """One run to simulate (an independent job)."""

    scenario: Scenario
    cache_dir: str | None


def simulate_job(job: CampaignJob) -> dict[str, Any]:
    """The run's record (cached), or ``{"error": message}`` if anything went wrong (a raise, or
    a simulation that diverged: :func:`.envelope.simulate` records that as an ``error`` field)."""
    from .envelope import cached_run

    try:
        record, hit = cached_run(job.scenario, job.cache_dir)
    except Exception as exc:  # a crash is a finding of the campaign, not its end
        message = str(exc).strip().splitlines()
        text = f"{type(exc).__name__}: {message[0] if message else ''}".strip()
        return {"error": text, "_cached": False}
    if record.get("error"):
        return {"error": str(record["error"]), "_cached": hit}
    return {"error": None, "record": record, "_cached": hit}


def _run_entry(run: CampaignRun, outcome: dict[str, Any]) -> dict[str, Any]:
    s = run.scenario
    record = outcome.get("record")
    mass = _bounds(s.robot, _max_step_length_leg_lengths(s.config_overrides)).mass_kg
    mass *= s.mismatch.mass_scale
    pushes = [
        {
            "force_n": p.force_n,
            "duration_s": p.duration_s,
            "direction_deg": p.direction_deg,
            "start_s": p.start_s,
            "body": p.body,
            "body_group": group,
            "impulse_ns": p.impulse_ns,
            "delta_v_mps": p.impulse_ns / mass,
            "bound_one_step_mps": bound,
            "normalized_delta_v": n,
        }
        for p, group, bound, n in zip(
            s.pushes, run.groups, run.bounds_mps, run.normalized, strict=True
        )
    ]
    main = int(np.argmax(run.normalized)) if run.normalized else None
    entry: dict[str, Any] = {
        "index": run.index,
        "kind": run.kind,
        "robot": s.robot,
        "controller": s.controller,
        "engine": s.engine,
        "sim_time_s": s.sim_time_s,
        "pushes": pushes,
        "boxes": None
        if run.kind != "boxes"
        else {"count": run.box_count, "seed": run.box_seed, "throws": len(s.boxes)},
        "normalized_delta_v": None if main is None else run.normalized[main],
        "direction_deg": None if main is None else s.pushes[main].direction_deg,
        "duration_s": None if main is None else s.pushes[main].duration_s,
        "body_group": None if main is None else run.groups[main],
        "error": outcome["error"],
    }
    if record is not None:
        entry.update({k: record[k] for k in RECORD_FIELDS})
    else:
        entry.update({k: None for k in RECORD_FIELDS})
        entry.update({"recovered": False, "survived": False, "fell": False})
    entry["command"] = command(run)
    return entry


def band_label(value: float, edges: Sequence[float], unit: str = "") -> str:
    lo = 0.0
    for hi in edges:
        if value < hi:
            return f"{lo:g}-{hi:g}{unit}" if math.isfinite(hi) else f">={lo:g}{unit}"
        lo = hi
    raise AssertionError("bands end with inf")  # pragma: no cover


def band_labels(edges: Sequence[float], unit: str = "") -> list[str]:
    lo = 0.0
    out = []
    for hi in edges:
        out.append(f"{lo:g}-{hi:g}{unit}" if math.isfinite(hi) else f">={lo:g}{unit}")
        lo = hi
    return out


def sector(direction_deg: float) -> str:
    """The report sector (90° wide) a push direction falls in."""
    index = int(((direction_deg + 45.0) % 360.0) // 90.0)
    return SECTORS[index][0]


def _rate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    recovered = sum(1 for r in runs if r["recovered"])
    return {
        "runs": len(runs),
        "recovered": recovered,
        "fell": sum(1 for r in runs if r["fell"]),
        "errors": sum(1 for r in runs if r["error"] is not None),
        "rate": recovered / len(runs) if runs else None,
    }


def tables(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Recovery counts by kind and by normalised-Δv band × (kind, sector, duration, body)."""
    pushed = [r for r in runs if r["normalized_delta_v"] is not None]

    def split(key: Any, labels: Sequence[str], subset: list[dict[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for band in band_labels(NORMALIZED_BANDS):
            in_band = [
                r for r in subset if band_label(r["normalized_delta_v"], NORMALIZED_BANDS) == band
            ]
            out[band] = {label: _rate([r for r in in_band if key(r) == label]) for label in labels}
        return out

    return {
        "by_kind": {k: _rate([r for r in runs if r["kind"] == k]) for k in KINDS},
        "by_band": {
            band: _rate(
                [r for r in pushed if band_label(r["normalized_delta_v"], NORMALIZED_BANDS) == band]
            )
            for band in band_labels(NORMALIZED_BANDS)
        },
        "by_band_kind": split(lambda r: r["kind"], ("push", "double"), pushed),
        "by_band_sector": split(
            lambda r: sector(r["direction_deg"]), [s[0] for s in SECTORS], pushed
        ),
        "by_band_duration": split(
            lambda r: band_label(r["duration_s"], DURATION_BANDS_S, " s"),
            band_labels(DURATION_BANDS_S, " s"),
            pushed,
        ),
        "by_band_body": split(lambda r: r["body_group"], BODY_GROUPS, pushed),
    }


def worst_cases(runs: list[dict[str, Any]], count: int = WORST_COUNT) -> list[dict[str, Any]]:
    """The runs that went worst: errors first, then falls and other non-recoveries, each by
    increasing normalised Δv (a failure at a small push is the most telling; boxes last)."""
    failed = [r for r in runs if not r["recovered"]]

    def key(r: dict[str, Any]) -> tuple[int, float, int]:
        severity = 0 if r["error"] is not None else (1 if r["fell"] else 2)
        n = r["normalized_delta_v"]
        return severity, math.inf if n is None else n, r["index"]

    return [
        {
            k: r[k]
            for k in (
                "index",
                "kind",
                "normalized_delta_v",
                "fell",
                "error",
                "final_trunk_tilt_deg",
                "command",
            )
        }
        for r in sorted(failed, key=key)[:count]
    ]


def campaign(
    spec: CampaignSpec,
    cache_dir: str | None = None,
    workers: int = 1,
    executor: str = "local",
    progress: bool = True,
) -> dict[str, Any]:
    """Run the campaign; the JSON-ready result (nothing time- or worker-dependent)."""
    runs = draw_runs(spec)
    jobs = [CampaignJob(r.scenario, cache_dir) for r in runs]
    bar = Progress("campaign", len(jobs), enabled=progress)
    outcomes = run_jobs(
        simulate_job,
        jobs,
        workers,
        executor,
        bar,
        describe=lambda j: f"{len(j.scenario.pushes)} push(es), {len(j.scenario.boxes)} box(es)",
    )
    entries = [_run_entry(r, o) for r, o in zip(runs, outcomes, strict=True)]
    bounds = spec.bounds()
    cached = sum(1 for o in outcomes if o["_cached"])
    return {
        "kind": "campaign",
        "count": spec.count,
        "seed": spec.seed,
        "robot": spec.robot,
        "controller": spec.controller,
        "engine": spec.engine,
        "sim_time_s": spec.sim_time_s,
        "config_overrides": dict(sorted(spec.config_overrides.items())),
        "mismatch": spec.mismatch.changed(),
        "max_normalized": spec.max_normalized,
        "distribution": {
            "kind_probabilities": dict(zip(KINDS, KIND_PROBABILITIES, strict=True)),
            "body_probabilities": dict(zip(BODY_GROUPS, BODY_PROBABILITIES, strict=True)),
            "bodies": {k: list(v) for k, v in push_bodies(spec.robot).items()},
            "duration_range_s": list(DURATION_RANGE_S),
            "duration_law": "log-uniform",
            "start_range_s": list(START_RANGE_S),
            "single_normalized_range": list(SINGLE_NORMALIZED_RANGE),
            "double_normalized_range": list(DOUBLE_NORMALIZED_RANGE),
            "double_gap_range_s": list(DOUBLE_GAP_RANGE_S),
            "box_count_range": list(BOX_COUNT_RANGE),
            "settle_s": SETTLE_S,
        },
        "bound": {
            "model": "linear inverted pendulum, one step, DESIGN.md §5",
            "com_height_m": bounds.com_height_m,
            "omega_radps": bounds.omega_radps,
            "max_step_length_m": bounds.max_step_length_m,
            "step_time_s": bounds.step_time_s,
            "total_mass_kg": bounds.mass_kg,
        },
        "runs": entries,
        "tables": tables(entries),
        "worst_cases": worst_cases(entries),
        "errors": sum(1 for e in entries if e["error"] is not None),
        "_cached": cached,
        "_simulated": len(entries) - cached,
    }


CSV_FIELDS = (
    "index",
    "kind",
    "normalized_delta_v",
    "body_group",
    "direction_deg",
    "duration_s",
    "pushes",
    "boxes",
    "sim_time_s",
    "recovered",
    "fell",
    "survived",
    "error",
    "settle_time_s",
    "final_trunk_tilt_deg",
    "final_pelvis_tilt_deg",
    "steps",
    "command",
)


def _cell(value: Any) -> Any:
    return "" if value is None else value


def campaign_csv(result: dict[str, Any]) -> str:
    """One CSV row per run (pushes as ``F N x T s @ θ° from t s on body``, separated by ``;``)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for r in result["runs"]:
        pushes = "; ".join(
            f"{p['force_n']:g} N x {p['duration_s']:g} s @ {p['direction_deg']:g} deg from "
            f"{p['start_s']:g} s on {p['body']}"
            for p in r["pushes"]
        )
        boxes = "" if r["boxes"] is None else f"{r['boxes']['count']} (seed {r['boxes']['seed']})"
        row = {**r, "pushes": pushes, "boxes": boxes}
        writer.writerow([_cell(row[k]) for k in CSV_FIELDS])
    return out.getvalue()


def format_campaign(result: dict[str, Any]) -> str:
    """Readable tables: recovery by normalised-Δv band × kind / sector / duration / body, the
    kinds, and the worst cases with their commands."""
    t = result["tables"]
    lines = [
        f"campaign of {result['count']} runs, seed {result['seed']}, robot {result['robot']}, "
        f"controller {result['controller']}, engine {result['engine']}; errors: "
        f"{result['errors']}",
        "recovered / runs by kind: "
        + ", ".join(f"{k} {v['recovered']}/{v['runs']}" for k, v in t["by_kind"].items()),
    ]

    def block(title: str, table: dict[str, Any]) -> None:
        labels = list(next(iter(table.values())).keys())
        width = max(12, *(len(x) + 2 for x in labels))
        lines.append(f"{title:<14}" + "".join(f"{x:>{width}}" for x in labels))
        for band, row in table.items():
            cells = "".join(
                f"{(str(c['recovered']) + '/' + str(c['runs'])) if c['runs'] else '-':>{width}}"
                for c in row.values()
            )
            lines.append(f"{band:<14}{cells}")

    lines.append("normalised Δv: recovered / runs")
    block("Δv/bound", {b: {"all": v} for b, v in t["by_band"].items()})
    block("Δv/bound", t["by_band_kind"])
    block("Δv/bound", t["by_band_sector"])
    block("Δv/bound", t["by_band_duration"])
    block("Δv/bound", t["by_band_body"])
    if result["worst_cases"]:
        lines.append("worst cases (errors, then falls, by normalised Δv):")
        for w in result["worst_cases"]:
            n = w["normalized_delta_v"]
            what = w["error"] or ("fell" if w["fell"] else "not recovered")
            cmd = w["command"] if "\n" not in w["command"] else "(scenario TOML in campaign.json)"
            lines.append(
                f"  #{w['index']} {w['kind']} Δv/bound {'-' if n is None else f'{n:.2f}'}: "
                f"{what}; {cmd}"
            )
    return "\n".join(lines)


def result_json(result: dict[str, Any]) -> bytes:
    """Canonical JSON bytes (sorted keys, bookkeeping keys left out)."""
    public = {k: v for k, v in result.items() if not k.startswith("_")}
    return (json.dumps(public, indent=1, sort_keys=True, allow_nan=False) + "\n").encode()
