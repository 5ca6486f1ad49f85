"""Push-recovery envelope and timing sweep (issue 4): sweeps of closed-loop runs.

Envelope: for each controller and each of K push directions θ_k = 360° k/K (0° forward, 90°
left), the largest force F (N) of a push of fixed duration T that is recovered, found by

1. bracketing: F = F₀, 2F₀, 4F₀, ... until a run fails (or ``max_force_n`` is recovered);
2. bisection between the largest recovered and the smallest failed force until they are at
   most ``tolerance_n`` apart; the maximum is the largest recovered force;
3. hole check: ``hole_checks`` more forces evenly spaced below the maximum are simulated, and
   every force below the maximum that failed is reported as a *hole* (recovery is not monotone
   in the force), not hidden.

Reported per (controller, direction): max force, impulse F·T (N·s), Δv = F·T/m (m/s), the steps
taken at the max, the holes, and the ratio of Δv to the LIP capturability bounds
(:mod:`.capturability`).

Timing sweep: success over push force × push start, the start being "standing" (the push
alone at ``start_s``), or "preparatory" / "lifting": the middle of that phase of the first step
a *trigger push* alone produces (a reference run per controller), the swept push then arriving
on top of the trigger push. A row whose phase the first step does not have is left empty.

Every run is ``run_scenario(Scenario(...))``. Sweeps are made of independent jobs (one bisection
per (controller, direction); one run per timing cell) whose results depend on nothing but the
job, collected in job order: the JSON is bit-identical for any number of workers. Each finished
run is cached in ``DIR/runs/<key>.json``, key = SHA-256 of the scenario and the resolved
controller configuration, and read back instead of simulated on a re-run (delete ``DIR/runs``
after changing controller code). Jobs run through :mod:`.executor`, the package's one process
pool: in-process (1 worker), on spawned worker processes, or on Ray (``executor="ray"``).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import write_atomic
from ..config import to_dict
from ..control.behaviors.capture_point import capture_point_config, config_dict, split_overrides
from ..control.config import ControllerConfig
from ..errors import (
    InvalidInputError,
    SimulationDivergedError,
    UnknownNameError,
    require_non_negative,
    require_positive,
)
from ..sim.disturbances import PAPER_ROBOT_MASS_KG, Push
from .capturability import CapturabilityBounds, robot_bounds
from .executor import Progress, run_jobs
from .scenario import DEFAULT_ROBOT, Scenario

#: Bump when the cached run record changes shape or meaning (2: "recovered" is the upright
#: criterion of DESIGN §1, the posture fields and "survived" added, steps from foot contacts).
CACHE_VERSION = 2
#: Success criteria: "recovered" (metrics.recovery: standing upright again over the run's last
#: 0.5 s, DESIGN §1) or "not_fallen" (for short runs).
CRITERIA = ("recovered", "not_fallen")
TIMING_STARTS = ("standing", "preparatory", "lifting")
#: The paper's two reported pushes: (force N, duration s, direction deg), on its 56 kg robot;
#: drawn for every robot at the Δv they gave the paper's (PAPER_ROBOT_MASS_KG).
PAPER_POINTS = ((170.0, 0.5, 0.0), (120.0, 0.5, 45.0))
#: Bounds drawn in the plot at this angular resolution (deg).
BOUND_CURVE_STEP_DEG = 5.0


# ----------------------------------------------------------------------------- one run
def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """A JSON-ready, canonical dict of a scenario.

    The engine is named only when it is not MuJoCo, the boxes only when there are some and the
    plant mismatch only where the plant departs from the model, so that the cache keys of
    push-only MuJoCo runs stay those of the caches made before there was a second engine, a
    campaign throwing boxes or a mismatch.
    """
    engine = {} if scenario.engine == "mujoco" else {"engine": scenario.engine}
    boxes = {"boxes": [asdict(b) for b in scenario.boxes]} if scenario.boxes else {}
    mismatch = scenario.mismatch.changed()
    return {
        **engine,
        **boxes,
        **({"mismatch": mismatch} if mismatch else {}),
        "robot": scenario.robot,
        "controller": scenario.controller,
        "sim_time_s": scenario.sim_time_s,
        "pushes": [asdict(p) for p in scenario.pushes],
        "config_overrides": {
            k: scenario.config_overrides[k] for k in sorted(scenario.config_overrides)
        },
        "stop_on_fall_s": scenario.stop_on_fall_s,
    }


def resolved_config(scenario: Scenario) -> dict[str, Any]:
    """The controller configuration the run will use (defaults + overrides), as a dict."""
    from ..config import apply_overrides

    base, cp = split_overrides(scenario.config_overrides)
    resolved: dict[str, Any] = {"controller": to_dict(apply_overrides(ControllerConfig(), base))}
    if scenario.controller == "capture-point":
        resolved["capture_point"] = config_dict(capture_point_config(cp))
    return resolved


def scenario_key(scenario: Scenario) -> str:
    """Cache key: SHA-256 (hex, 24 digits) of the scenario and its resolved configuration."""
    payload = {
        "version": CACHE_VERSION,
        "scenario": scenario_to_dict(scenario),
        "config": resolved_config(scenario),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _normalise(record: dict[str, Any]) -> dict[str, Any]:
    """The record as JSON reads it back (fresh and cached runs then compare equal)."""
    result: dict[str, Any] = json.loads(json.dumps(record, allow_nan=False))
    return result


def simulate(scenario: Scenario) -> dict[str, Any]:
    """Run one scenario; the small record the sweeps keep (wall time kept apart)."""
    from .closed_loop import run_scenario
    from .metrics import summary

    try:
        outcome = run_scenario(scenario)
    except SimulationDivergedError as exc:
        # Not a result (the engine blew up before any fall): recorded as an error, which never
        # counts as a success under either criterion and is reported with its force.
        return {
            "error": str(exc),
            "recovered": False,
            "survived": False,
            "fell": False,
            "settle_time_s": None,
            "final_trunk_tilt_deg": None,
            "steps": 0,
        }
    s = summary(outcome)
    return {
        "recovered": bool(s["recovered"]),
        "survived": bool(s["survived"]),
        "settle_time_s": s["settle_time_s"],
        "final_trunk_tilt_deg": float(s["final_trunk_tilt_deg"]),
        "final_pelvis_tilt_deg": float(s["final_pelvis_tilt_deg"]),
        "upper_body_pose_error_deg": float(s["upper_body_pose_error_deg"]),
        "com_height_error": float(s["com_height_error"]),
        "fell": bool(s["fell"]),
        "fall_time_s": s["fall_time"],
        "steps": int(s["steps"]),
        "step_lengths_m": [float(x) for x in s["step_lengths"]],
        "impulse_ns": float(s["impulse"]),
        "delta_v_mps": float(s["delta_v"]),
        "total_mass_kg": float(s["total_mass"]),
        "max_com_speed_mps": float(s["max_com_speed"]),
        "final_com_speed_mps": float(s["final_com_speed"]),
        "phase_timeline": s["phase_timeline"],
        "wall_time_s": float(s["wall_time"]),
    }


def cached_run(scenario: Scenario, cache_dir: str | None) -> tuple[dict[str, Any], bool]:
    """(record, was cached): the run's record from ``cache_dir/runs`` or a fresh simulation."""
    key = scenario_key(scenario)
    path = Path(cache_dir) / "runs" / f"{key}.json" if cache_dir else None
    if path is not None and path.is_file():
        try:
            stored = json.loads(path.read_text())
            if stored.get("key") == key:
                return stored["result"], True
        except (OSError, ValueError, KeyError):
            pass  # unreadable: simulate again and overwrite
    result = _normalise(simulate(scenario))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        entry = {"key": key, "scenario": scenario_to_dict(scenario), "result": result}
        write_atomic(path, (json.dumps(entry, sort_keys=True, default=str) + "\n").encode())
    return result, False


def succeeded(record: dict[str, Any], criterion: str) -> bool:
    """Whether a run counts as a recovery under ``criterion`` (a run that ended in an error
    never does)."""
    if record.get("error"):
        return False
    return bool(record["recovered"]) if criterion == "recovered" else not record["fell"]


# ------------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class SweepSettings:
    """What every run of a sweep shares.

    Attributes:
        robot: shipped robot.
        duration_s: push duration T.
        start_s: push start (the "standing" start of the timing sweep).
        body: pushed body (None: the robot's trunk).
        sim_time_s: simulated time of each run (must leave time to come to rest).
        criterion: "recovered" or "not_fallen".
        config_overrides: controller overrides for every run (``capture_point.*`` included).
        engine: the physics engine of every run ("mujoco" or "bullet").
    """

    robot: str = DEFAULT_ROBOT
    duration_s: float = 0.5
    start_s: float = 0.5
    body: str | None = None
    sim_time_s: float = 4.0
    criterion: str = "recovered"
    config_overrides: dict[str, Any] = field(default_factory=dict)
    engine: str = "mujoco"

    def validate(self) -> None:
        from ..model.description import check_robot
        from ..sim.engines import check_engine

        check_robot(self.robot)
        check_engine(self.engine)
        require_positive("duration (s)", self.duration_s)
        require_non_negative("start (s)", self.start_s)
        require_positive("sim_time (s)", self.sim_time_s)
        if self.criterion not in CRITERIA:
            raise UnknownNameError("criterion", self.criterion, CRITERIA)
        if self.start_s >= self.sim_time_s:
            raise InvalidInputError(
                f"push start {self.start_s:g} s must be before the end of the run "
                f"(sim_time {self.sim_time_s:g} s)"
            )

    def push_body(self) -> str:
        from ..model.description import load_robot

        return self.body if self.body is not None else load_robot(self.robot).trunk_body

    def scenario(self, controller: str, pushes: tuple[Push, ...]) -> Scenario:
        return Scenario(
            robot=self.robot,
            controller=controller,
            sim_time_s=self.sim_time_s,
            pushes=pushes,
            config_overrides=dict(self.config_overrides),
            engine=self.engine,
        )

    def push(self, force_n: float, direction_deg: float, start_s: float | None = None) -> Push:
        return Push(
            force_n,
            self.duration_s,
            direction_deg,
            self.start_s if start_s is None else start_s,
            self.push_body(),
        )


def check_controllers(controllers: Sequence[str]) -> tuple[str, ...]:
    """The controller kinds, validated: known, at least one, no repeats."""
    from ..control.controller import CONTROLLER_KINDS

    names = tuple(controllers)
    if not names:
        raise InvalidInputError(f"no controller given; allowed: {', '.join(CONTROLLER_KINDS)}")
    for name in names:
        if name not in CONTROLLER_KINDS:
            raise UnknownNameError("controller", name, CONTROLLER_KINDS)
    if len(set(names)) != len(names):
        raise InvalidInputError(f"controllers repeat a name: {', '.join(names)}")
    return names


def directions_deg(count: int) -> list[float]:
    """K directions 360° k/K, k = 0..K−1."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidInputError(f"directions must be an integer >= 1, got {count!r}")
    return [360.0 * k / count for k in range(count)]


@dataclass(frozen=True)
class BisectionJob:
    """One (controller, direction) bisection (an independent job)."""

    settings: SweepSettings
    controller: str
    direction_deg: float
    tolerance_n: float
    initial_force_n: float
    max_force_n: float
    hole_checks: int
    cache_dir: str | None


@dataclass(frozen=True)
class RunJob:
    """One run of the timing sweep (an independent job)."""

    scenario: Scenario
    cache_dir: str | None
    criterion: str


def _force(value: float) -> float:
    """Forces are simulated rounded to 1 mN (tidy JSON; the same values on every re-run)."""
    return round(value, 3)


#: Run-record fields reported for the run at each direction's maximum (as ``<field>_at_max``).
AT_MAX_FIELDS = (
    "settle_time_s",
    "final_trunk_tilt_deg",
    "final_pelvis_tilt_deg",
    "upper_body_pose_error_deg",
    "com_height_error",
)


def bisect_direction(job: BisectionJob) -> dict[str, Any]:
    """Bracketing, bisection and hole check for one (controller, direction) (module docstring)."""
    settings = job.settings
    runs: dict[float, dict[str, Any]] = {}
    cached = 0

    def recovered(force_n: float) -> bool:
        nonlocal cached
        force_n = _force(force_n)
        if force_n not in runs:
            scenario = settings.scenario(
                job.controller, (settings.push(force_n, job.direction_deg),)
            )
            record, hit = cached_run(scenario, job.cache_dir)
            cached += int(hit)
            runs[force_n] = record
        return succeeded(runs[force_n], settings.criterion)

    lo, hi = 0.0, math.inf
    force = min(job.initial_force_n, job.max_force_n)
    while True:
        if recovered(force):
            lo = force
            if force >= job.max_force_n:
                break
            force = min(2.0 * force, job.max_force_n)
        else:
            hi = force
            break
    while math.isfinite(hi) and hi - lo > job.tolerance_n:
        mid = _force(0.5 * (lo + hi))
        if mid in (lo, hi):
            break
        if recovered(mid):
            lo = mid
        else:
            hi = mid
    if lo > 0.0:
        for i in range(1, job.hole_checks + 1):
            recovered(lo * i / (job.hole_checks + 1))
    holes = sorted(f for f, r in runs.items() if f < lo and not succeeded(r, settings.criterion))
    at_max = runs.get(_force(lo))
    masses = [r["total_mass_kg"] for r in runs.values() if "total_mass_kg" in r]
    if not masses:
        first = runs[min(runs)]
        raise SimulationDivergedError(
            f"{job.controller} at {job.direction_deg:g}°: {first['error']}"
        )
    mass = masses[0]
    impulse = lo * settings.duration_s
    return {
        "controller": job.controller,
        "direction_deg": job.direction_deg,
        "max_force_n": lo,
        "first_failure_n": hi if math.isfinite(hi) else None,
        "capped": not math.isfinite(hi),
        "impulse_ns": impulse,
        "delta_v_mps": impulse / mass,
        "steps_at_max": at_max["steps"] if at_max is not None else 0,
        **{f"{key}_at_max": at_max[key] if at_max is not None else None for key in AT_MAX_FIELDS},
        "holes_n": holes,
        "errors_n": sorted(f for f, r in runs.items() if r.get("error")),
        "runs": [
            {
                "force_n": f,
                "success": succeeded(runs[f], settings.criterion),
                "fell": runs[f]["fell"],
                "survived": runs[f]["survived"],
                "steps": runs[f]["steps"],
                "settle_time_s": runs[f]["settle_time_s"],
                "final_trunk_tilt_deg": runs[f]["final_trunk_tilt_deg"],
                "error": runs[f].get("error"),
            }
            for f in sorted(runs)
        ],
        "_mass_kg": mass,
        "_simulated": len(runs) - cached,
        "_cached": cached,
    }


def timing_run(job: RunJob) -> dict[str, Any]:
    """One timing-sweep cell."""
    record, hit = cached_run(job.scenario, job.cache_dir)
    return {"record": record, "success": succeeded(record, job.criterion), "_cached": int(hit)}


# ---------------------------------------------------------------------------- envelope
@dataclass(frozen=True)
class EnvelopeSpec:
    """An envelope sweep.

    Attributes:
        settings: what every run shares.
        controllers: controller kinds, in report order.
        directions: K.
        tolerance_n: bisection stops when the bracket is this narrow (N).
        initial_force_n: first force of the bracketing (N).
        max_force_n: bracketing stops here; a direction recovered at this force is "capped".
        hole_checks: forces below the max simulated to look for holes.
        step_time_s: Δt_s of the LIP bound (s).
        max_step_length_m: l_max of the LIP bound (m); None: the stepping controller's.
    """

    settings: SweepSettings = field(default_factory=SweepSettings)
    controllers: tuple[str, ...] = ("postural", "stepping", "capture-point")
    directions: int = 16
    tolerance_n: float = 5.0
    initial_force_n: float = 80.0
    max_force_n: float = 640.0
    hole_checks: int = 2
    step_time_s: float = 0.4
    max_step_length_m: float | None = None

    def validate(self) -> None:
        self.settings.validate()
        check_controllers(self.controllers)
        directions_deg(self.directions)
        require_positive("tolerance (N)", self.tolerance_n)
        require_positive("initial force (N)", self.initial_force_n)
        require_positive("max force (N)", self.max_force_n)
        require_positive("step time (s)", self.step_time_s)
        if self.max_step_length_m is not None:
            require_positive("max step length (m)", self.max_step_length_m)
        if isinstance(self.hole_checks, bool) or self.hole_checks < 0:
            raise InvalidInputError(f"hole checks must be >= 0, got {self.hole_checks!r}")

    def jobs(self, cache_dir: str | None) -> list[BisectionJob]:
        """One job per (controller, direction), controllers outermost."""
        return [
            BisectionJob(
                self.settings,
                controller,
                direction,
                self.tolerance_n,
                self.initial_force_n,
                self.max_force_n,
                self.hole_checks,
                cache_dir,
            )
            for controller in self.controllers
            for direction in directions_deg(self.directions)
        ]

    def bounds(self) -> CapturabilityBounds:
        return robot_bounds(self.settings.robot, self.max_step_length_m, self.step_time_s)


def _bound_entry(bounds: CapturabilityBounds, direction: float, duration: float) -> dict[str, Any]:
    return {"direction_deg": direction, **bounds.table(direction, duration)}


def envelope(
    spec: EnvelopeSpec,
    cache_dir: str | None = None,
    workers: int = 1,
    executor: str = "local",
    progress: bool = True,
) -> dict[str, Any]:
    """Run the envelope sweep; the JSON-ready result (nothing time- or worker-dependent)."""
    spec.validate()
    jobs = spec.jobs(cache_dir)
    bar = Progress("envelope", len(jobs), enabled=progress)
    results = run_jobs(
        bisect_direction,
        jobs,
        workers,
        executor,
        bar,
        describe=lambda j: f"{j.controller} {j.direction_deg:g}°",
    )
    bounds = spec.bounds()
    duration = spec.settings.duration_s
    mass = bounds.mass_kg
    per_controller: dict[str, list[dict[str, Any]]] = {c: [] for c in spec.controllers}
    simulated = cached = 0
    for result in results:
        simulated += result.pop("_simulated")
        cached += result.pop("_cached")
        result.pop("_mass_kg")
        bound = bounds.table(result["direction_deg"], duration)
        result["bound_delta_v_mps"] = bound
        result["ratio_to_bound"] = {k: result["delta_v_mps"] / v for k, v in bound.items()}
        per_controller[result["controller"]].append(result)
    curve_n = round(360.0 / BOUND_CURVE_STEP_DEG)
    settings = spec.settings
    return {
        "kind": "envelope",
        "robot": settings.robot,
        "engine": settings.engine,
        "controllers": list(spec.controllers),
        "directions_deg": directions_deg(spec.directions),
        "push": {
            "duration_s": duration,
            "start_s": settings.start_s,
            "body": settings.push_body(),
        },
        "sim_time_s": settings.sim_time_s,
        "criterion": settings.criterion,
        "tolerance_n": spec.tolerance_n,
        "initial_force_n": spec.initial_force_n,
        "max_force_n": spec.max_force_n,
        "hole_checks": spec.hole_checks,
        "config_overrides": dict(sorted(settings.config_overrides.items())),
        "total_mass_kg": mass,
        "bound": {
            "model": "linear inverted pendulum, DESIGN.md §5",
            "com_height_m": bounds.com_height_m,
            "omega_radps": bounds.omega_radps,
            "max_step_length_m": bounds.max_step_length_m,
            "step_time_s": bounds.step_time_s,
            "sole_half_length_m": bounds.sole_half_length_m,
            "sole_half_width_m": bounds.sole_half_width_m,
            "curve": [
                _bound_entry(bounds, BOUND_CURVE_STEP_DEG * i, duration) for i in range(curve_n)
            ],
        },
        "paper_points": [
            {
                "force_n": f,
                "duration_s": t,
                "direction_deg": d,
                "impulse_ns": f * t,
                "delta_v_mps": f * t / PAPER_ROBOT_MASS_KG,
            }
            for f, t, d in PAPER_POINTS
        ],
        "results": per_controller,
        "runs_total": sum(len(r["runs"]) for rs in per_controller.values() for r in rs),
        "_simulated": simulated,
        "_cached": cached,
    }


ENVELOPE_CSV_FIELDS = (
    "controller",
    "direction_deg",
    "max_force_n",
    "first_failure_n",
    "capped",
    "impulse_ns",
    "delta_v_mps",
    "steps_at_max",
    "settle_time_s_at_max",
    "final_trunk_tilt_deg_at_max",
    "holes_n",
    "errors_n",
    "bound_no_step_mps",
    "bound_one_step_mps",
    "bound_n_steps_mps",
    "ratio_no_step",
    "ratio_one_step",
    "ratio_n_steps",
)


def _blank_none(value: Any) -> Any:
    return "" if value is None else value


def envelope_csv(result: dict[str, Any]) -> str:
    """One CSV row per (controller, direction)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(ENVELOPE_CSV_FIELDS)
    for controller in result["controllers"]:
        for r in result["results"][controller]:
            b, q = r["bound_delta_v_mps"], r["ratio_to_bound"]
            writer.writerow(
                [
                    controller,
                    r["direction_deg"],
                    r["max_force_n"],
                    "" if r["first_failure_n"] is None else r["first_failure_n"],
                    r["capped"],
                    r["impulse_ns"],
                    r["delta_v_mps"],
                    r["steps_at_max"],
                    _blank_none(r["settle_time_s_at_max"]),
                    _blank_none(r["final_trunk_tilt_deg_at_max"]),
                    " ".join(f"{h:g}" for h in r["holes_n"]),
                    " ".join(f"{h:g}" for h in r.get("errors_n", [])),
                    b["no_step"],
                    b["one_step"],
                    b["n_steps"],
                    q["no_step"],
                    q["one_step"],
                    q["n_steps"],
                ]
            )
    return out.getvalue()


def public(result: dict[str, Any]) -> dict[str, Any]:
    """The result without its bookkeeping keys (those starting with "_")."""
    return {k: v for k, v in result.items() if not k.startswith("_")}


def result_json(result: dict[str, Any]) -> bytes:
    """Canonical JSON bytes (sorted keys): bit-identical for equal results."""
    return (json.dumps(public(result), indent=1, sort_keys=True, allow_nan=False) + "\n").encode()


def format_envelope(result: dict[str, Any]) -> str:
    """A readable table of the per-direction maxima."""
    lines = [
        f"robot {result['robot']}, push {result['push']['duration_s']:g} s at "
        f"{result['push']['start_s']:g} s on {result['push']['body']}, tolerance "
        f"{result['tolerance_n']:g} N, criterion {result['criterion']}",
        f"{'controller':<14}{'dir °':>7}{'max N':>9}{'Δv m/s':>9}{'steps':>7}{'settle s':>10}"
        f"{'trunk °':>9}{'/no-step':>10}{'/1-step':>9}{'/N-step':>9}  holes",
    ]
    for controller in result["controllers"]:
        for r in result["results"][controller]:
            q = r["ratio_to_bound"]
            capped = "+" if r["capped"] else " "
            holes = ", ".join(f"{h:g}" for h in r["holes_n"]) or "-"
            if r.get("errors_n"):
                holes += " (diverged at " + ", ".join(f"{h:g}" for h in r["errors_n"]) + " N)"
            settle, trunk = r.get("settle_time_s_at_max"), r.get("final_trunk_tilt_deg_at_max")
            lines.append(
                f"{controller:<14}{r['direction_deg']:>7.1f}{r['max_force_n']:>8.1f}{capped}"
                f"{r['delta_v_mps']:>9.3f}{r['steps_at_max']:>7d}"
                f"{'-' if settle is None else f'{settle:.2f}':>10}"
                f"{'-' if trunk is None else f'{trunk:.1f}':>9}{q['no_step']:>10.2f}"
                f"{q['one_step']:>9.2f}{q['n_steps']:>9.2f}  {holes}"
            )
    return "\n".join(lines)


# ------------------------------------------------------------------------ timing sweep
@dataclass(frozen=True)
class TimingSpec:
    """A timing sweep: success over push force × push start.

    Attributes:
        settings: what every run shares (``start_s`` is the "standing" start).
        controllers: controller kinds.
        direction_deg: direction of both pushes.
        forces_n: swept push forces (N).
        starts: labels among TIMING_STARTS.
        trigger_force_n: force of the trigger push (duration and start from ``settings``)
            whose first step's phases give the "preparatory" and "lifting" starts.
    """

    settings: SweepSettings = field(default_factory=SweepSettings)
    controllers: tuple[str, ...] = ("stepping", "capture-point")
    direction_deg: float = 0.0
    forces_n: tuple[float, ...] = (0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0)
    starts: tuple[str, ...] = TIMING_STARTS
    trigger_force_n: float = 100.0

    def validate(self) -> None:
        self.settings.validate()
        check_controllers(self.controllers)
        if not self.forces_n:
            raise InvalidInputError("forces: give at least one force")
        for f in self.forces_n:
            require_non_negative("force (N)", f)
        if not self.starts:
            raise InvalidInputError(f"starts: give at least one of {', '.join(TIMING_STARTS)}")
        for s in self.starts:
            if s not in TIMING_STARTS:
                raise UnknownNameError("push start", s, TIMING_STARTS)
        require_positive("trigger force (N)", self.trigger_force_n)


def phase_start_s(record: dict[str, Any], phase: str) -> float | None:
    """The middle of ``phase`` in the first step of a run's phase timeline; None if the run
    takes no step or its first step has no such phase (a step may lift at once, without a
    preparatory weight shift: a later step's phase would not be the one the row names)."""
    for interval in record["phase_timeline"]:
        if interval["phase"] == phase:
            return round(0.5 * (interval["start"] + interval["end"]), 3)
        if interval["phase"] == "landing":  # the first step is over
            return None
    return None


def timing_sweep(
    spec: TimingSpec,
    cache_dir: str | None = None,
    workers: int = 1,
    executor: str = "local",
    progress: bool = True,
) -> dict[str, Any]:
    """Run the timing sweep; the JSON-ready result."""
    spec.validate()
    settings = spec.settings
    trigger = settings.push(spec.trigger_force_n, spec.direction_deg)
    references = [
        RunJob(settings.scenario(c, (trigger,)), cache_dir, settings.criterion)
        for c in spec.controllers
    ]
    ref_results = run_jobs(
        timing_run,
        references,
        workers,
        executor,
        Progress("timing reference", len(references), enabled=progress),
    )
    starts: dict[str, dict[str, float | None]] = {}
    for controller, ref in zip(spec.controllers, ref_results, strict=True):
        starts[controller] = {
            "standing": settings.start_s,
            "preparatory": phase_start_s(ref["record"], "preparatory"),
            "lifting": phase_start_s(ref["record"], "lifting"),
        }
    cells: list[tuple[str, str, float]] = []
    jobs: list[RunJob] = []
    for controller in spec.controllers:
        for label in spec.starts:
            start = starts[controller][label]
            if start is None or start >= settings.sim_time_s:
                continue
            for force in spec.forces_n:
                push = settings.push(force, spec.direction_deg, start)
                pushes = (push,) if label == "standing" else (trigger, push)
                jobs.append(
                    RunJob(settings.scenario(controller, pushes), cache_dir, settings.criterion)
                )
                cells.append((controller, label, force))
    results = run_jobs(
        timing_run,
        jobs,
        workers,
        executor,
        Progress("timing sweep", len(jobs), enabled=progress),
        describe=lambda j: f"{j.scenario.controller}",
    )
    grid: dict[str, dict[str, list[bool | None]]] = {
        c: {label: [None] * len(spec.forces_n) for label in spec.starts} for c in spec.controllers
    }
    steps: dict[str, dict[str, list[int | None]]] = {
        c: {label: [None] * len(spec.forces_n) for label in spec.starts} for c in spec.controllers
    }
    cached = sum(r["_cached"] for r in ref_results)
    for (controller, label, force), result in zip(cells, results, strict=True):
        j = spec.forces_n.index(force)
        grid[controller][label][j] = result["success"]
        steps[controller][label][j] = result["record"]["steps"]
        cached += result["_cached"]
    return {
        "kind": "timing",
        "robot": settings.robot,
        "engine": settings.engine,
        "controllers": list(spec.controllers),
        "direction_deg": spec.direction_deg,
        "forces_n": list(spec.forces_n),
        "starts": list(spec.starts),
        "push": {"duration_s": settings.duration_s, "body": settings.push_body()},
        "trigger_push": {
            "force_n": spec.trigger_force_n,
            "duration_s": settings.duration_s,
            "start_s": settings.start_s,
            "note": "present in the preparatory and lifting rows, absent in the standing row",
        },
        "start_times_s": starts,
        "reference_success": {
            c: r["success"] for c, r in zip(spec.controllers, ref_results, strict=True)
        },
        "sim_time_s": settings.sim_time_s,
        "criterion": settings.criterion,
        "config_overrides": dict(sorted(settings.config_overrides.items())),
        "success": grid,
        "steps": steps,
        "_cached": cached,
        "_simulated": len(jobs) + len(references) - cached,
    }


def timing_csv(result: dict[str, Any]) -> str:
    """One CSV row per (controller, start, force)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(("controller", "start", "start_s", "force_n", "success", "steps"))
    for c in result["controllers"]:
        for label in result["starts"]:
            for j, force in enumerate(result["forces_n"]):
                ok = result["success"][c][label][j]
                writer.writerow(
                    (
                        c,
                        label,
                        result["start_times_s"][c][label],
                        force,
                        "" if ok is None else ok,
                        "" if ok is None else result["steps"][c][label][j],
                    )
                )
    return out.getvalue()
