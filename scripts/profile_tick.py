"""Where a controller tick's time goes, part by part (developer tool, docs/performance.md).

    .venv/bin/python scripts/profile_tick.py [--repeats 3]

1. Runs the bench's two closed loops (quiet standing 2 s under postural balance; the paper's
   170 N × 0.5 s forward push, 3 s, stepping controller) and keeps every measured state and the
   in-loop tick time.
2. Replays the states through fresh controllers (no simulator in between): the whole tick and
   each part below, timed with ``time.perf_counter`` around the call (a wrapper adds ~0.2 µs per
   call); per tick the minimum over ``--repeats`` replays, then the median over the ticks, for
   the postural ticks and for the stepping-phase ticks (preparatory, lifting, landing) apart.
3. Replays once more with a MuJoCo step before every tick, which shows how much of the in-loop
   time is the physics engine evicting the controller's code and data from the CPU caches.

Parts nest (``MomentumController.compute`` contains the stage-1 arguments, the kernel, ...), so
the column does not add up; "tick" is the whole ``BalanceController.step``.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

import reactive_stepping.control.controller as controller_module
import reactive_stepping.control.kernels as kernels_module
import reactive_stepping.control.momentum_controller as momentum_module
from reactive_stepping.control.contact_estimation import ContactEstimator
from reactive_stepping.control.joint_accelerations import JointAccelerationTasks
from reactive_stepping.control.stepping import ReactiveStep
from reactive_stepping.control.upper_body import UpperBodyPose
from reactive_stepping.experiments.closed_loop import build_controller
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import RobotModel
from reactive_stepping.model.state import RobotState
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.sim.mujoco_backend import MujocoSimulation

ROBOT = "paper_humanoid"
RUNS = {
    "standing": Scenario(robot=ROBOT, controller="postural", sim_time_s=2.0),
    "push": Scenario(
        robot=ROBOT,
        controller="stepping",
        sim_time_s=3.0,
        pushes=(Push(170.0, 0.5, 0.0, start_s=0.5),),
    ),
}
WARMUP_TICKS = 10
#: (owner, attribute, label): what the controller calls, wrapped where the caller looks it up.
PARTS: list[tuple[Any, str, str]] = [
    (controller_module, "checked_to_pinocchio", "state check and conversion"),
    (RobotModel, "compute", "RobotModel.compute (Pinocchio + snapshot)"),
    (ContactEstimator, "update", "ContactEstimator.update"),
    (UpperBodyPose, "accelerations", "UpperBodyPose.accelerations"),
    (
        controller_module.BalanceController,
        "_fused_postural_tick",
        "supervisor + postural balance in one call",
    ),
    (controller_module.BalanceController, "_inset_support_polygon", "inset support polygon"),
    (controller_module, "needs_step", "needs_step (supervisor)"),
    (controller_module, "postural_inputs", "postural_inputs"),
    (ReactiveStep, "tick", "ReactiveStep.tick (stepping phases)"),
    (momentum_module.MomentumController, "compute", "MomentumController.compute (stages 1-3)"),
    (momentum_module.MomentumController, "_check_inputs", "  input checks"),
    (momentum_module, "stage1_kernel_arguments", "  stage-1 arguments"),
    (JointAccelerationTasks, "tick_ingredients", "  stage-2 arguments"),
    (kernels_module, "k_momentum_tick", "  k_momentum_tick (compiled stages 1-3)"),
    (momentum_module, "accept_kernel_solution", "  stage-1 solution objects"),
]


class _Clock:
    """Per-tick accumulated seconds of every wrapped part."""

    def __init__(self) -> None:
        self.tick: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, owner: Any, name: str, label: str) -> None:
        function: Callable[..., Any] = getattr(owner, name)
        clock = self

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                clock.tick[label] += time.perf_counter() - start
                clock.calls[label] += 1

        setattr(owner, name, timed)


def record(scenario: Scenario) -> tuple[list[RobotState], np.ndarray]:
    """The closed loop's states and its in-loop controller tick times (µs)."""
    controller = build_controller(scenario)
    sim = MujocoSimulation(load_robot(scenario.robot), pushes=scenario.pushes)
    state = sim.reset()
    controller.reset()
    states, ticks = [], []
    for _ in range(round(scenario.sim_time_s / sim.timestep_s)):
        states.append(state)
        start = time.perf_counter()
        out = controller.step(state)
        ticks.append(time.perf_counter() - start)
        sim.step(out.torques_nm)
        state = sim.read_state()
    return states, np.array(ticks) * 1e6


def replay(
    scenario: Scenario, states: list[RobotState], clock: _Clock, physics: bool = False
) -> tuple[np.ndarray, list[dict[str, float]], np.ndarray]:
    """Tick times (µs), per-tick part times (µs) and stepping-phase flags of one replay."""
    controller = build_controller(scenario)
    controller.reset()
    sim = MujocoSimulation(load_robot(scenario.robot)) if physics else None
    if sim is not None:
        sim.reset()
    zero = np.zeros(len(controller.model.joint_names))
    ticks, parts, stepping = [], [], []
    for state in states:
        if sim is not None:  # something else runs on the core between ticks, as in the loop
            sim.step(zero)
        clock.tick.clear()
        start = time.perf_counter()
        out = controller.step(state)
        ticks.append(time.perf_counter() - start)
        parts.append({k: v * 1e6 for k, v in clock.tick.items()})
        stepping.append(out.record.phase.value != "postural")
    return np.array(ticks) * 1e6, parts, np.array(stepping)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="replays per run (minimum kept)")
    args = parser.parse_args()
    recorded = {name: record(scenario) for name, scenario in RUNS.items()}  # also warms up
    clock = _Clock()
    for owner, name, label in PARTS:
        clock.wrap(owner, name, label)
    labels = ["tick"] + [label for _, _, label in PARTS]
    for name, scenario in RUNS.items():
        states, in_loop = recorded[name]
        best: dict[str, np.ndarray] = {}
        stepping = np.zeros(len(states), dtype=bool)
        clock.calls.clear()
        for _ in range(args.repeats):
            ticks, parts, stepping = replay(scenario, states, clock)
            table = {"tick": ticks} | {
                label: np.array([p.get(label, 0.0) for p in parts]) for label in labels[1:]
            }
            best = table if not best else {k: np.minimum(best[k], v) for k, v in table.items()}
        calls = dict(clock.calls)
        polluted, _, _ = replay(scenario, states, clock, physics=True)
        measured = slice(WARMUP_TICKS, None)
        groups = {"postural": ~stepping[measured], "stepping phases": stepping[measured]}
        groups = {k: v for k, v in groups.items() if v.any()}
        print(f"\n{name}: {len(states)} ticks, µs (median over ticks of the per-tick minimum)")
        header = f"{'part':<46}{'calls/tick':>11}" + "".join(f"{g:>18}" for g in groups)
        print(header)
        print("-" * len(header))
        n_calls = len(states) * args.repeats
        for label in labels:
            per_tick = calls.get(label, 0) / n_calls if label != "tick" else 1.0
            cells = "".join(
                f"{np.median(best[label][measured][mask]):>18.1f}" for mask in groups.values()
            )
            print(f"{label:<46}{per_tick:>11.2f}{cells}")
        print(
            f"whole tick: replay {np.median(best['tick'][measured]):.1f}, replay with a MuJoCo "
            f"step before each tick {np.median(polluted[measured]):.1f}, in the closed loop "
            f"{np.median(in_loop[measured]):.1f} (median µs; the loop's figure is one run)"
        )


if __name__ == "__main__":
    main()
