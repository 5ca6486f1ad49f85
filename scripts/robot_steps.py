"""Issue 14's stepping pushes on one robot, one JSON line per direction (developer tool).

    .venv/bin/python scripts/robot_steps.py talos [--sim-time 6] [--directions 0,45,...]
        [--set KEY=VALUE ...]

0.5 s pushes on the robot's trunk body at t = 0.5 s with the Δv issue 14 asks for: 0.9 m/s
forward and backward, 0.6 m/s to either side, 0.7 m/s on the diagonals (force = Δv m / 0.5 s),
the stepping controller with the shipped defaults, in MuJoCo. Each line gives the outcome, the
steps, the settle time after the push, the trunk tilt at the end and its peak, and, read from
the simulator, the share of ticks with a joint at its stop (per joint) and the largest |τ|/τ_max.
"""

from __future__ import annotations

import argparse
import json

from reactive_stepping.config import parse_set_options
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.joint_stops import JointStopCounter
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import robot_sizes
from reactive_stepping.sim.disturbances import Push


def asked_delta_v_mps(direction_deg: float) -> float:
    """Issue 14's Δv: 0.9 m/s along the sagittal axis, 0.6 sideways, 0.7 on the diagonals."""
    axis = direction_deg % 180.0
    if axis == 0.0:
        return 0.9
    return 0.6 if axis == 90.0 else 0.7


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot")
    parser.add_argument("--sim-time", type=float, default=6.0)
    parser.add_argument("--directions", default="0,45,90,135,180,225,270,315")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    overrides = parse_set_options(args.set)
    description = load_robot(args.robot)
    mass_kg = robot_sizes(args.robot).mass_kg
    for direction_deg in (float(d) for d in args.directions.split(",")):
        delta_v = asked_delta_v_mps(direction_deg)
        push = Push(delta_v * mass_kg / 0.5, 0.5, direction_deg, 0.5, body=description.trunk_body)
        counter = JointStopCounter()
        scenario = Scenario(
            robot=args.robot,
            controller="stepping",
            sim_time_s=args.sim_time,
            pushes=(push,),
            config_overrides=overrides,
        )
        result = summary(run_scenario(scenario, hooks=[counter]))
        line = {
            "direction_deg": direction_deg,
            "delta_v_mps": delta_v,
            "force_n": round(push.force_n, 1),
            "recovered": result["recovered"],
            "fell": result["fell"],
            "steps": result["steps"],
            "step_lengths_m": [round(x, 2) for x in result["step_lengths"]],
            "settle_time_s": result["settle_time_s"],
            "final_trunk_tilt_deg": round(result["final_trunk_tilt_deg"], 1),
            "peak_trunk_tilt_deg": round(result["peak_trunk_tilt_deg"], 0),
            "ticks_at_stop_pct": round(100 * counter.fraction_at_stop, 2),
            "ticks_at_stop_by_joint": counter.ticks_at_stop_by_joint,
            "max_torque_ratio": round(counter.max_torque_ratio, 4),
            "max_commanded_torque_ratio": round(result["max_commanded_torque_ratio"], 4),
        }
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
