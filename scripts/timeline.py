"""Print a per-tick timeline of one stepping run (developer tool for diagnosing falls).

    .venv/bin/python scripts/timeline.py FORCE DIRECTION [--duration S] [--start S]
        [--sim-time S] [--every N] [--robot NAME] [--set KEY=VALUE ...]

Every N ticks (default 20): time, phase, swing foot, contacts, CoM x/y and velocity, each
foot's sole centre (x, y, z), s_des and s_proj, the trunk's tilt and the knee angles. Touchdowns
and phase changes are always printed.
"""

from __future__ import annotations

import argparse

import numpy as np

from reactive_stepping.config import parse_set_options
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push


def _xy(v: np.ndarray | None) -> str:
    return "      -      " if v is None else f"{v[0]:+.3f},{v[1]:+.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("force", type=float)
    parser.add_argument("direction", type=float)
    parser.add_argument("--duration", type=float, default=0.5)
    parser.add_argument("--start", type=float, default=0.5)
    parser.add_argument("--sim-time", type=float, default=3.0)
    parser.add_argument("--every", type=int, default=20)
    parser.add_argument("--robot", default="paper_humanoid")
    parser.add_argument("--body", default=None, help="default: the robot's trunk_body")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    scenario = Scenario(
        robot=args.robot,
        controller="stepping",
        sim_time_s=args.sim_time,
        pushes=(Push(args.force, args.duration, args.direction, args.start, body=args.body),),
        config_overrides=parse_set_options(args.set),
    )
    outcome = run_scenario(scenario)
    log = outcome.log
    previous = None
    for i, r in enumerate(log.records):
        key = (r.phase, r.swing_foot, tuple(sorted(f for f, c in r.contacts.items() if c)))
        if i % args.every and key == previous and not r.touchdown:
            continue
        previous = key
        feet = "  ".join(
            f"{f[0]}({p[0]:+.3f},{p[1]:+.3f},{p[2]:.3f})" for f, p in r.foot_positions_m.items()
        )
        contacts = "".join(f[0] if c else "." for f, c in r.contacts.items())
        print(
            f"{r.time_s:6.3f} {r.phase.value[:5]:5} {str(r.swing_foot)[:1]} {contacts:2}"
            f" com({r.com_position_m[0]:+.3f},{r.com_position_m[1]:+.3f},"
            f"{r.com_position_m[2]:.3f}) v({r.com_velocity_mps[0]:+.2f},"
            f"{r.com_velocity_mps[1]:+.2f})  {feet}  sdes {_xy(r.target_step_m)}"
            f"  sproj {_xy(r.swing_target_m)}"
            f"{f' z{r.swing_target_m[2]:.3f}' if r.swing_target_m is not None else ''}"
            f"{'  TOUCHDOWN' if r.touchdown else ''}"
        )
    result = summary(outcome)
    print(
        f"recovered {result['recovered']} fell {result['fell']} at"
        f" {result.get('fall_time_s')} steps {result['steps']}"
        f" {[round(x, 3) for x in result['step_lengths']]} trunk"
        f" {result['final_trunk_tilt_deg']:.1f} settle {result['settle_time_s']}"
    )


if __name__ == "__main__":
    main()
