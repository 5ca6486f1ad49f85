"""The upright-recovery table of issue 13: 6 s runs, 0.5 s pushes on the trunk at 0.5 s, read at
the end (trunk and pelvis tilt, largest upper-body joint error against the standing pose), with
the recovery verdict of DESIGN §1 and the peak trunk tilt over the run.

    .venv/bin/python scripts/upright_table.py [--engine mujoco|bullet]
"""

from __future__ import annotations

import argparse

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

RUNS = (
    ("postural, no push", "postural", None),
    ("postural, 50 N forward", "postural", (50.0, 0.0)),
    ("postural, 50 N at 45°", "postural", (50.0, 45.0)),
    ("postural, 50 N at 90°", "postural", (50.0, 90.0)),
    ("stepping, 100 N backward", "stepping", (100.0, 180.0)),
    ("stepping, 100 N left", "stepping", (100.0, 90.0)),
    ("stepping, 120 N at 45°", "stepping", (120.0, 45.0)),
    ("stepping, 140 N forward", "stepping", (140.0, 0.0)),
    ("stepping, 170 N forward", "stepping", (170.0, 0.0)),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="mujoco")
    args = parser.parse_args()
    print("| run | summary | trunk tilt | pelvis tilt | upper-body error | peak trunk tilt |")
    print("|---|---|---|---|---|---|")
    for label, controller, push in RUNS:
        pushes = () if push is None else (Push(push[0], 0.5, push[1], 0.5),)
        scenario = Scenario(
            controller=controller, sim_time_s=6.0, pushes=pushes, engine=args.engine
        )
        s = summary(run_scenario(scenario))
        verdict = "recovered" if s["recovered"] else ("fell" if s["fell"] else "not recovered")
        print(
            f"| {label} | {verdict} | {s['final_trunk_tilt_deg']:.1f}° | "
            f"{s['final_pelvis_tilt_deg']:.1f}° | {s['upper_body_pose_error_deg']:.1f}° | "
            f"{s['peak_trunk_tilt_deg']:.0f}° |"
        )


if __name__ == "__main__":
    main()
