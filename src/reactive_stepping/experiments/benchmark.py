"""``reactive-stepping bench``: time a controller tick, by stage, and the closed loop's pace.

Two closed-loop runs on the robot, each built here from the same parts as
:func:`~reactive_stepping.experiments.closed_loop.run_scenario` (controller from
:func:`~reactive_stepping.experiments.closed_loop.build_controller`, the engine's backend:
MuJoCo's by default, Bullet's with ``engine="bullet"``), but with every part of a tick timed on
its own:

- *standing*: quiet standing under postural balance;
- *stepping*: the paper's forward push (170 N × 0.5 s on the trunk) under the stepping controller.
  If the robot falls, the ticks up to the fall are measured and the run stops there.

Per tick:

- ``controller``: the whole ``BalanceController.step`` call, timed from outside (what a real-time
  loop must fit in one period);
- its stages, from ``ControlRecord.stage_times_us``: ``dynamics`` (Pinocchio: M, b, A_G, Ȧ_G v,
  foot Jacobians), ``build`` (stage 1's basis and the tasks and limits of the QP, assembled),
  ``solve`` (the QP solver's calls: stage 1 and stage 2; ``solver_share_of_tick`` is its median
  over the tick's), ``torques`` (stage 3 and the contact
  read-out), and ``other`` = the controller call minus these four (contact estimation,
  supervisor, stepping phases, the record);
- ``physics``: the backend's ``step`` alone; ``read_state``: reading the next measurement.

Beside them, ``physics_by_engine``: every engine's physics step and state read during quiet
standing under the postural controller (the benchmarked engine's from its standing run, the
others' from a :data:`ENGINE_COMPARISON_S` run), so that MuJoCo's and Bullet's step costs are
reported side by side.

The same statistics are also given for the ticks of the stepping run spent in a stepping phase
(preparatory, lifting, landing: ``stepping_phases``, the table's "steps" columns): the push run
also holds postural ticks before the push and after the recovery, and a stepping tick costs more
(single support: the swing-foot task, and limits that may need softening).

Sweep throughput: a fixed batch of pushes (:data:`SWEEP_PUSHES`, stepping controller) run through
:func:`~reactive_stepping.experiments.closed_loop.run_scenario` by a
:func:`.executor.process_pool` (the package's one pool) with 1 and with 2 worker processes; pushes
simulated per minute = batch size / wall time of the batch × 60. The workers are started and
warmed up (imports, one model load) before the clock starts, so the figure is the steady rate
of a long sweep.

The closed loop's real-time factor is simulated time over wall time, everything included
(controller, physics, state reading, the fall check, the clock reads); above 1 is faster than real
time. The statistics are computed after the loop, which only keeps each tick's clock readings,
stage times and phase. The first
:data:`WARMUP_TICKS` ticks of each run (first-call allocations) are left out of the statistics,
and an untimed 0.5 s run with a push first compiles (or loads) the numba kernels
(:func:`_warm_up`).

``repeats`` (``bench --repeat N``) makes the whole measurement N times and reports the median of
every figure, with the spread of the headline ones (``repeat_ranges``): on a shared machine
single runs vary by about ±10 %.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.behaviors.stepping import Phase
from ..errors import InvalidInputError
from ..model.description import check_robot, load_robot
from ..sim.disturbances import Push
from ..sim.engines import ENGINES, check_engine, make_simulation
from .closed_loop import build_controller, run_scenario
from .executor import process_pool
from .scenario import Scenario

#: Stages reported, in order: the controller's own ones, then the rest of the tick.
STAGES = ("dynamics", "build", "solve", "torques")
#: Ticks at the start of each run excluded from the statistics.
WARMUP_TICKS = 10
#: Simulated seconds of the quiet-standing run that times the other engines' physics step.
ENGINE_COMPARISON_S = 2.0
#: The stepping run's push: the paper's forward push (DESIGN §5: Δv = 1.52 m/s on 56 kg).
BENCH_PUSH_FORCE_N = 170.0
BENCH_PUSH_DURATION_S = 0.5
BENCH_PUSH_DIRECTION_DEG = 0.0


@dataclass(frozen=True)
class BenchPlan:
    """Lengths of the two runs (simulated seconds) and the push start."""

    standing_s: float
    stepping_s: float
    push_start_s: float


FULL_PLAN = BenchPlan(standing_s=5.0, stepping_s=3.0, push_start_s=0.5)
QUICK_PLAN = BenchPlan(standing_s=0.3, stepping_s=0.4, push_start_s=0.1)

#: The sweep batch: (force N, duration s, direction deg) pushes on the trunk, stepping controller.
SWEEP_PUSHES = (
    (120.0, 0.3, 0.0),
    (120.0, 0.3, 90.0),
    (120.0, 0.3, 180.0),
    (120.0, 0.3, 270.0),
    (90.0, 0.3, 45.0),
    (90.0, 0.3, 135.0),
)
#: Simulated seconds per sweep push (the push starts at SWEEP_PUSH_START_S), full and quick.
SWEEP_SIM_S = 1.5
SWEEP_QUICK_SIM_S = 0.15
SWEEP_QUICK_PUSHES = 2
SWEEP_PUSH_START_S = 0.1
SWEEP_WORKERS = (1, 2)


def sweep_scenarios(robot: str, quick: bool = False, engine: str = "mujoco") -> list[Scenario]:
    """The fixed batch of push scenarios of the sweep-throughput measurement."""
    body = load_robot(robot).trunk_body
    pushes = SWEEP_PUSHES[:SWEEP_QUICK_PUSHES] if quick else SWEEP_PUSHES
    return [
        Scenario(
            robot=robot,
            controller="stepping",
            sim_time_s=SWEEP_QUICK_SIM_S if quick else SWEEP_SIM_S,
            pushes=(Push(force, duration, direction, start_s=SWEEP_PUSH_START_S, body=body),),
            engine=engine,
        )
        for force, duration, direction in pushes
    ]


def _sweep_worker_init(robot: str) -> None:
    """Worker start-up: imports and one model load, before the timed batch."""
    from ..model.dynamics import RobotModel

    RobotModel(load_robot(robot))


def _sweep_warmup(_: int) -> int:
    return os.getpid()


def _sweep_push(scenario: Scenario) -> tuple[bool, float]:
    """One sweep push: (fell, simulated seconds)."""
    outcome = run_scenario(scenario)
    return outcome.fell, float(outcome.log.time_s[-1]) if outcome.log.time_s else 0.0


def sweep_throughput(
    robot: str, workers: int, quick: bool = False, engine: str = "mujoco"
) -> dict[str, Any]:
    """Pushes simulated per minute by ``workers`` processes on the fixed batch.

    The workers are spawned (not forked): a script calling this must guard its own top level
    with ``if __name__ == "__main__":``, as for any spawned process pool.
    """
    scenarios = sweep_scenarios(robot, quick, engine)
    # The package's one pool (spawned workers: no fork of a process holding BLAS threads),
    # with exactly ``workers`` processes, each warmed up by the initializer.
    with process_pool(workers, initializer=_sweep_worker_init, initargs=(robot,)) as pool:
        list(pool.map(_sweep_warmup, range(workers)))  # start every worker before the clock
        t0 = time.perf_counter()
        results = list(pool.map(_sweep_push, scenarios))
        wall = time.perf_counter() - t0
    simulated = sum(sim_s for _, sim_s in results)
    return {
        "workers": workers,
        "pushes": len(scenarios),
        "sim_time_per_push": scenarios[0].sim_time_s,
        "simulated_s": simulated,
        "wall_time": wall,
        "falls": sum(1 for fell, _ in results if fell),
        "pushes_per_minute": 60.0 * len(scenarios) / wall if wall > 0 else 0.0,
        "simulated_s_per_wall_s": simulated / wall if wall > 0 else 0.0,
    }


@dataclass
class _Timings:
    """Per-tick wall times (µs) of one run."""

    controller: list[float] = field(default_factory=list)
    physics: list[float] = field(default_factory=list)
    read_state: list[float] = field(default_factory=list)
    stages: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    other: list[float] = field(default_factory=list)
    #: per measured tick: the controller was in a stepping phase (not postural balance)
    stepping_phase: list[bool] = field(default_factory=list)


def _stats(values: Sequence[float]) -> dict[str, float]:
    """Median, 99th percentile, mean and max (µs) of a list of durations."""
    if not values:
        return {"median": 0.0, "p99": 0.0, "mean": 0.0, "max": 0.0}
    array = np.asarray(values, dtype=float)
    return {
        "median": float(np.median(array)),
        "p99": float(np.percentile(array, 99)),
        "mean": float(np.mean(array)),
        "max": float(np.max(array)),
    }


def _run(name: str, scenario: Scenario) -> dict[str, Any]:
    """Run ``scenario`` tick by tick with every part timed; stop at a fall."""
    controller = build_controller(scenario)
    sim = make_simulation(scenario.engine, load_robot(scenario.robot), pushes=scenario.pushes)
    state = sim.reset()
    controller.reset()
    n_ticks = round(scenario.sim_time_s / sim.timestep_s)
    fell = False
    clock = time.perf_counter
    # The loop only reads the clocks and keeps what the statistics need; the bookkeeping runs
    # after it, so that the real-time factor is the closed loop's, not the benchmark's.
    samples: list[tuple[float, float, float, float, dict[str, float], Phase]] = []
    append = samples.append
    wall0 = clock()
    for _ in range(n_ticks):
        t0 = clock()
        out = controller.step(state)
        t1 = clock()
        sim.step(out.torques_nm)
        t2 = clock()
        state = sim.read_state()
        t3 = clock()
        record = out.record
        append((t0, t1, t2, t3, record.stage_times_us, record.phase))
        if sim.fallen():
            fell = True
            break
    wall = clock() - wall0
    ticks = len(samples)
    timings = _Timings()
    phases: dict[str, int] = {}
    for tick, (t0, t1, t2, t3, stage_times, phase) in enumerate(samples):
        phases[phase.value] = phases.get(phase.value, 0) + 1
        if tick < WARMUP_TICKS:
            continue
        controller_us = (t1 - t0) * 1e6
        timings.controller.append(controller_us)
        timings.physics.append((t2 - t1) * 1e6)
        timings.read_state.append((t3 - t2) * 1e6)
        staged = 0.0
        for stage in STAGES:
            value = float(stage_times.get(stage, 0.0))
            timings.stages[stage].append(value)
            staged += value
        timings.other.append(max(controller_us - staged, 0.0))
        timings.stepping_phase.append(phase is not Phase.POSTURAL)
    sim_time = float(state.time_s)
    stages = {stage: _stats(values) for stage, values in timings.stages.items()}
    stages["other"] = _stats(timings.other)
    return {
        "name": name,
        "controller": scenario.controller,
        "ticks": ticks,
        "measured_ticks": len(timings.controller),
        "sim_time": sim_time,
        "wall_time": wall,
        "real_time_factor": sim_time / wall if wall > 0 else 0.0,
        "fell": fell,
        "phases": phases,
        "controller_tick_us": _stats(timings.controller),
        "stages_us": stages,
        "physics_step_us": _stats(timings.physics),
        "read_state_us": _stats(timings.read_state),
        "_raw": timings,
    }


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on."""
    import mujoco
    import numba
    import pinocchio
    import scipy

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = os.cpu_count() or 0
    cpu_model = platform.processor()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu_model = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover - not Linux
        pass
    return {
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "cpu_model": cpu_model,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "numba": numba.__version__,
    }


#: Simulated length of the untimed warm-up run (s): long enough for a push from t = 0 to reach
#: single support, so that every compiled kernel of the tick is compiled or loaded from cache.
WARM_UP_S = 0.5


def _warm_up(robot: str, push: Push) -> None:
    """An untimed closed-loop run through standing, preparatory and lifting ticks.

    The numba kernels of stages 1-3 compile on their first call (about 12 s on a fresh machine,
    then loaded from the on-disk cache); without this, that one-time cost lands in the first
    run's wall time and real-time factor.
    """
    early = Push(push.force_n, push.duration_s, push.direction_deg, start_s=0.0, body=push.body)
    run_scenario(
        Scenario(robot=robot, controller="stepping", sim_time_s=WARM_UP_S, pushes=(early,))
    )


def _stepping_phase_stats(timings: _Timings) -> dict[str, Any]:
    """The ticks of a run spent in a stepping phase (preparatory, lifting, landing) alone."""
    mask = timings.stepping_phase

    def pick(values: list[float]) -> list[float]:
        return [x for x, stepping in zip(values, mask, strict=True) if stepping]

    stages = {stage: _stats(pick(timings.stages[stage])) for stage in STAGES}
    stages["other"] = _stats(pick(timings.other))
    return {
        "ticks": sum(mask),
        "controller_tick_us": _stats(pick(timings.controller)),
        "stages_us": stages,
        "physics_step_us": _stats(pick(timings.physics)),
        "read_state_us": _stats(pick(timings.read_state)),
    }


#: The figures whose spread over repeated benchmarks is reported (``repeat_ranges``).
RANGE_KEYS = (
    "real_time_factor",
    "controller_tick_us_median",
    "controller_tick_us_p99",
    "stepping_phase_tick_us_median",
    "stepping_phase_tick_us_p99",
)


def benchmark(
    robot: str, quick: bool = False, repeats: int = 1, engine: str = "mujoco"
) -> dict[str, Any]:
    """Both runs and the combined figures, as a JSON-ready dict (see the module docstring).

    With ``repeats`` > 1 the whole measurement (both runs and the sweeps) is made that many
    times, one after the other, and every figure is the median over the repeats (a shared
    machine's run-to-run spread is ±10 %); ``repeat_ranges`` gives the smallest and largest
    value of the figures of :data:`RANGE_KEYS`.
    """
    check_robot(robot)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InvalidInputError(f"repeats must be an integer >= 1, got {repeats!r}")
    check_engine(engine)
    plan = QUICK_PLAN if quick else FULL_PLAN
    push = Push(
        BENCH_PUSH_FORCE_N,
        BENCH_PUSH_DURATION_S,
        BENCH_PUSH_DIRECTION_DEG,
        start_s=plan.push_start_s,
        body=load_robot(robot).trunk_body,
    )
    _warm_up(robot, push)
    results = [_measure(robot, quick, plan, push, engine) for _ in range(repeats)]
    if repeats == 1:
        return results[0]
    combined: dict[str, Any] = _median_over(results)
    combined["repeats"] = repeats
    combined["repeat_ranges"] = {
        key: [min(r[key] for r in results), max(r[key] for r in results)] for key in RANGE_KEYS
    }
    return combined


def _median_over(values: list[Any]) -> Any:
    """The per-figure median of results with the same structure: numbers by their median
    (integers that all agree stay integers), flags by any, anything else from the first."""
    first = values[0]
    if isinstance(first, dict):
        return {key: _median_over([v[key] for v in values]) for key in first}
    if isinstance(first, list) and all(len(v) == len(first) for v in values):
        return [_median_over([v[i] for v in values]) for i in range(len(first))]
    if isinstance(first, bool):
        return any(values)
    if isinstance(first, int) and all(v == first for v in values):
        return first
    if isinstance(first, int | float):
        return float(np.median(values))
    return first


def _engine_steps(robot: str, plan: BenchPlan, measured: str, run: dict[str, Any]) -> Any:
    """Per engine, the physics step and state read of quiet standing (µs): ``run``'s for the
    benchmarked engine, a shorter standing run (:data:`ENGINE_COMPARISON_S`) for the others."""
    by_engine = {}
    for engine in ENGINES:
        if engine == measured:
            standing = run
        else:
            seconds = min(plan.standing_s, ENGINE_COMPARISON_S)
            scenario = Scenario(
                robot=robot, controller="postural", sim_time_s=seconds, engine=engine
            )
            standing = _run("standing", scenario)
            standing.pop("_raw")
        by_engine[engine] = {
            "physics_step_us": standing["physics_step_us"],
            "read_state_us": standing["read_state_us"],
            "ticks": standing["measured_ticks"],
        }
    return by_engine


def _measure(
    robot: str, quick: bool, plan: BenchPlan, push: Push, engine: str = "mujoco"
) -> dict[str, Any]:
    """One measurement: both runs, the combined figures and the sweeps."""
    runs = [
        _run(
            "standing",
            Scenario(robot=robot, controller="postural", sim_time_s=plan.standing_s, engine=engine),
        ),
        _run(
            "stepping",
            Scenario(
                robot=robot,
                controller="stepping",
                sim_time_s=plan.stepping_s,
                pushes=(push,),
                engine=engine,
            ),
        ),
    ]
    raw: list[_Timings] = [run.pop("_raw") for run in runs]
    controller_all = [x for r in raw for x in r.controller]
    physics_all = [x for r in raw for x in r.physics]
    total_sim = sum(r["sim_time"] for r in runs)
    total_wall = sum(r["wall_time"] for r in runs)
    controller_stats = _stats(controller_all)
    physics_stats = _stats(physics_all)
    result: dict[str, Any] = {
        "robot": robot,
        "engine": engine,
        "quick": quick,
        "warmup_ticks_excluded": WARMUP_TICKS,
        "controller_tick_us_median": controller_stats["median"],
        "controller_tick_us_p99": controller_stats["p99"],
        "physics_step_us_median": physics_stats["median"],
        "physics_step_us_p99": physics_stats["p99"],
        # The controller tick as a multiple of the physics step, both measured in this run: a
        # figure that holds while the machine's speed varies with its neighbours' load.
        "tick_to_physics_ratio": controller_stats["median"] / physics_stats["median"]
        if physics_stats["median"] > 0
        else 0.0,
        "real_time_factor": total_sim / total_wall if total_wall > 0 else 0.0,
        "stages_us": {stage: _stats([x for r in raw for x in r.stages[stage]]) for stage in STAGES},
        "push": {
            "force": push.force_n,
            "duration": push.duration_s,
            "direction": push.direction_deg,
            "start": push.start_s,
            "body": push.body,
        },
        "machine": machine_info(),
    }
    result["stages_us"]["other"] = _stats([x for r in raw for x in r.other])
    # The QP solver's share of the tick: its median over the tick's median (both runs).
    result["solver_share_of_tick"] = (
        result["stages_us"]["solve"]["median"] / controller_stats["median"]
        if controller_stats["median"] > 0
        else 0.0
    )
    for run in runs:
        result[run["name"]] = run
    result["stepping_phases"] = _stepping_phase_stats(raw[1])
    result["stepping_phase_tick_us_median"] = result["stepping_phases"]["controller_tick_us"][
        "median"
    ]
    result["stepping_phase_tick_us_p99"] = result["stepping_phases"]["controller_tick_us"]["p99"]
    result["physics_by_engine"] = _engine_steps(robot, plan, engine, runs[0])
    sweeps = [sweep_throughput(robot, workers, quick, engine) for workers in SWEEP_WORKERS]
    result["pushes_per_minute"] = {str(s["workers"]): s["pushes_per_minute"] for s in sweeps}
    result["sweep"] = sweeps
    return result


def format_table(result: dict[str, Any]) -> str:
    """The benchmark as a readable table (µs per tick)."""
    machine = result["machine"]
    lines = [
        f"robot {result['robot']}{' (quick)' if result['quick'] else ''}, engine "
        f"{result.get('engine', 'mujoco')}; "
        f"{machine['cpu_model']}, {machine['cpus_usable']} usable CPUs; "
        f"numpy {machine['numpy']}, mujoco {machine['mujoco']}, pinocchio {machine['pinocchio']}",
    ]
    repeats = result.get("repeats", 1)
    if repeats > 1:
        ranges = result["repeat_ranges"]
        lines.append(
            f"every figure: the median of {repeats} measurements; over them the real-time factor "
            f"ranged {ranges['real_time_factor'][0]:.2f}-{ranges['real_time_factor'][1]:.2f}, "
            "the steps' median tick "
            f"{ranges['stepping_phase_tick_us_median'][0]:.1f}-"
            f"{ranges['stepping_phase_tick_us_median'][1]:.1f} µs, their p99 "
            f"{ranges['stepping_phase_tick_us_p99'][0]:.1f}-"
            f"{ranges['stepping_phase_tick_us_p99'][1]:.1f} µs"
        )
    columns = (("standing", "standing"), ("stepping", "stepping"), ("stepping_phases", "steps"))
    header = f"{'µs per tick':<22}" + "".join(
        f"{title + ' ' + stat:>16}" for _, title in columns for stat in ("median", "p99")
    )
    lines += ["", header, "-" * len(header)]

    def row(label: str, getter: Any) -> str:
        cells = []
        for run, _ in columns:
            stats = getter(result[run])
            cells += [f"{stats['median']:>16.1f}", f"{stats['p99']:>16.1f}"]
        return f"{label:<22}" + "".join(cells)

    for stage in (*STAGES, "other"):
        lines.append(row(f"  {stage}", lambda r, s=stage: r["stages_us"][s]))
    lines.append(row("controller tick", lambda r: r["controller_tick_us"]))
    lines.append(row("physics step", lambda r: r["physics_step_us"]))
    lines.append(row("read state", lambda r: r["read_state_us"]))
    lines.append("")
    for run in ("standing", "stepping"):
        r = result[run]
        fell = ", fell (measured up to the fall)" if r["fell"] else ""
        phases = ", ".join(f"{k} {v}" for k, v in r["phases"].items())
        lines.append(
            f"{run}: {r['ticks']} ticks ({r['sim_time']:.2f} s simulated in "
            f"{r['wall_time']:.2f} s, real-time factor {r['real_time_factor']:.2f}{fell}); "
            f"phases: {phases}"
        )
    lines.append(
        f"steps: the {result['stepping_phases']['ticks']} ticks of the stepping run spent in "
        "a stepping phase (preparatory, lifting, landing)"
    )
    lines.append(
        f"all: controller tick median {result['controller_tick_us_median']:.1f} µs, "
        f"p99 {result['controller_tick_us_p99']:.1f} µs; physics step median "
        f"{result['physics_step_us_median']:.1f} µs (tick = "
        f"{result['tick_to_physics_ratio']:.1f} × physics step); QP solver "
        f"{result['stages_us']['solve']['median']:.1f} µs of the tick median "
        f"({100.0 * result.get('solver_share_of_tick', 0.0):.0f} %); closed-loop "
        f"real-time factor {result['real_time_factor']:.2f}"
    )
    engines = result.get("physics_by_engine", {})
    if engines:
        lines.append(
            "physics step by engine (quiet standing, median / p99): "
            + "; ".join(
                f"{name} {e['physics_step_us']['median']:.1f} / "
                f"{e['physics_step_us']['p99']:.1f} µs (state read "
                f"{e['read_state_us']['median']:.1f} µs)"
                for name, e in engines.items()
            )
        )
    for sweep in result["sweep"]:
        lines.append(
            f"sweep, {sweep['workers']} worker{'s' if sweep['workers'] > 1 else ''}: "
            f"{sweep['pushes']} pushes of {sweep['sim_time_per_push']:.2f} s in "
            f"{sweep['wall_time']:.2f} s, {sweep['pushes_per_minute']:.1f} pushes per minute "
            f"({sweep['simulated_s_per_wall_s']:.2f} simulated s per s; {sweep['falls']} fell)"
        )
    return "\n".join(lines)


def run_benchmark(
    robot: str, quick: bool, as_json: bool, repeats: int = 1, engine: str = "mujoco"
) -> int:
    """The ``bench`` command: print the table, or one JSON object with ``as_json``."""
    result = benchmark(robot, quick, repeats, engine)
    if as_json:
        print(json.dumps(result))
    else:
        print(format_table(result))
    return 0
