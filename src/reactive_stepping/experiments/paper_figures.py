"""The paper's experiments (Sec. IV-B, Figs. 9-12) as run sets: what runs, what is filmed.

Each figure is a :class:`FigureSpec`: labelled scenarios, all 0.5 s pushes (or boxes) on the
trunk of the paper's robot under the stepping controller unless said otherwise.

- Fig. 9: forward pushes of 100 ... 170 N; the first step's length against the push force
  (the paper: "when perturbed by a higher force, the robot naturally takes a longer step").
- Fig. 10: the diagonal push, 120 N at 45°, with and without foot-collision avoidance. The
  comparison is made with the paper's swing-foot rule (the foot farther from the target steps,
  which makes this a cross-over step) and with this project's default rule (a side step).
- Fig. 11: boxes thrown at the trunk from random directions (10 boxes, seed 0).
- Fig. 12: the CoM seen from the top and the swing foot in the sagittal plane during forward
  stepping (170 N forward).

:func:`run_figure` runs a figure's scenarios (in worker processes; the filmed ones in this process
with the video hook) and returns every outcome with its summary, in the spec's order.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ..errors import UnknownNameError
from ..sim.disturbances import Push, box_sim_time_s, seeded_box_throws
from .closed_loop import RunOutcome, StepHook, run_scenario
from .executor import check_workers, process_pool
from .metrics import summary
from .scenario import Scenario

#: Push duration and start of every figure's pushes (s).
PUSH_DURATION_S = 0.5
PUSH_START_S = 0.5
#: Fig. 9's forward push forces (N).
FIG9_FORCES_N = (100.0, 110.0, 120.0, 130.0, 140.0, 150.0, 160.0, 170.0)
#: Fig. 11: boxes and seed.
FIG11_BOX_COUNT = 10
FIG11_SEED = 0


@dataclass(frozen=True)
class FigureRun:
    """One labelled scenario of a figure; ``film`` asks for its video."""

    label: str
    scenario: Scenario
    film: bool = False


@dataclass(frozen=True)
class FigureSpec:
    number: int
    title: str
    runs: tuple[FigureRun, ...]


@dataclass
class FigureResult:
    """A figure's outcomes and summaries, in the order of its spec's runs."""

    spec: FigureSpec
    outcomes: list[RunOutcome] = field(default_factory=list)
    summaries: list[dict[str, Any]] = field(default_factory=list)


def _push(force_n: float, direction_deg: float, overrides: dict[str, Any]) -> Scenario:
    return Scenario(
        controller="stepping",
        sim_time_s=4.0,
        pushes=(Push(force_n, PUSH_DURATION_S, direction_deg, PUSH_START_S),),
        config_overrides=overrides,
    )


def figure_spec(number: int, overrides: dict[str, Any] | None = None) -> FigureSpec:
    """The runs of paper figure ``number`` (9-12), with controller ``overrides`` applied."""
    base = dict(overrides or {})
    if number == 9:
        runs = tuple(
            FigureRun(f"{force:g} N", _push(force, 0.0, base), film=force == FIG9_FORCES_N[-1])
            for force in FIG9_FORCES_N
        )
        return FigureSpec(9, "Step length against forward push force (0.5 s pushes)", runs)
    if number == 10:
        diagonal: list[FigureRun] = []
        for rule in ("farther", "no_crossover"):
            for avoidance in (True, False):
                cfg = {
                    **base,
                    "stepping.swing_foot_rule": rule,
                    "stepping.collision_avoidance": avoidance,
                }
                label = f"{rule}, avoidance {'on' if avoidance else 'off'}"
                diagonal.append(FigureRun(label, _push(120.0, 45.0, cfg), film=rule == "farther"))
        return FigureSpec(10, "Diagonal push 120 N × 0.5 s at 45°", tuple(diagonal))
    if number == 11:
        scenario = Scenario(
            controller="stepping",
            sim_time_s=box_sim_time_s(FIG11_BOX_COUNT),
            boxes=seeded_box_throws(FIG11_BOX_COUNT, FIG11_SEED),
            config_overrides=base,
        )
        return FigureSpec(
            11,
            f"{FIG11_BOX_COUNT} boxes thrown from random directions (seed {FIG11_SEED})",
            (FigureRun("boxes", scenario, film=True),),
        )
    if number == 12:
        return FigureSpec(
            12,
            "CoM and swing-foot trajectories during forward stepping (170 N × 0.5 s)",
            (FigureRun("170 N", _push(170.0, 0.0, base), film=True),),
        )
    raise UnknownNameError("figure", str(number), ("9", "10", "11", "12"))


def _run_and_summarise(
    scenario: Scenario, hooks: Sequence[StepHook] = ()
) -> tuple[RunOutcome, dict[str, Any]]:
    outcome = run_scenario(scenario, hooks=hooks)
    return outcome, summary(outcome)


def run_figure(
    spec: FigureSpec,
    workers: int = 2,
    hook_for: Callable[[FigureRun], Sequence[StepHook]] | None = None,
    film: bool = True,
) -> FigureResult:
    """Run every scenario of ``spec``.

    Unfilmed runs go to ``workers`` processes (:func:`.executor.process_pool`: spawned);
    filmed runs (when ``film``) are simulated in this process with the hooks ``hook_for(run)``
    returns (a video recorder needs the simulator at hand). Results are in spec order and do
    not depend on ``workers``.
    """
    check_workers(workers)
    filmed = [i for i, run in enumerate(spec.runs) if film and run.film and hook_for is not None]
    others = [i for i in range(len(spec.runs)) if i not in filmed]
    results: dict[int, tuple[RunOutcome, dict[str, Any]]] = {}
    if workers == 1 or len(others) <= 1:
        for i in others:
            results[i] = _run_and_summarise(spec.runs[i].scenario)
        for i in filmed:
            assert hook_for is not None
            results[i] = _run_and_summarise(spec.runs[i].scenario, hook_for(spec.runs[i]))
    else:
        # The unfilmed runs go to the workers while this process films the others.
        with process_pool(min(workers, len(others))) as pool:
            futures = {i: pool.submit(_run_and_summarise, spec.runs[i].scenario) for i in others}
            for i in filmed:
                assert hook_for is not None
                results[i] = _run_and_summarise(spec.runs[i].scenario, hook_for(spec.runs[i]))
            for i, future in futures.items():
                results[i] = future.result()
    out = FigureResult(spec)
    for i in range(len(spec.runs)):
        outcome, result = results[i]
        out.outcomes.append(outcome)
        out.summaries.append({"label": spec.runs[i].label, **result})
    return out


def with_engine(spec: FigureSpec, engine: str) -> FigureSpec:
    """``spec`` with every run simulated in ``engine`` ("mujoco" or "bullet")."""
    runs = tuple(replace(run, scenario=replace(run.scenario, engine=engine)) for run in spec.runs)
    return replace(spec, runs=runs)


def with_sim_time(spec: FigureSpec, sim_time_s: float) -> FigureSpec:
    """``spec`` with every run shortened/lengthened to ``sim_time_s`` (tests, quick looks).

    Boxes thrown at or after the new end are left out (a shortened volley); a push starting
    after it is refused when the scenario is built (a disturbance that never acts is not run).
    """

    def cut(scenario: Scenario) -> Scenario:
        boxes = tuple(b for b in scenario.boxes if b.start_s < sim_time_s)
        return replace(scenario, sim_time_s=sim_time_s, boxes=boxes)

    runs = tuple(replace(run, scenario=cut(run.scenario)) for run in spec.runs)
    return replace(spec, runs=runs)
