"""Run the reactive-stepping case set and print one line per push (developer tool).

    .venv/bin/python scripts/stepping_cases.py [--set KEY=VALUE ...]

Eight 4 s closed-loop runs (two processes): forward 170, 140, 110 N; diagonal 120 N at 45° and
315°; lateral 100 N at 90° and 270°; backward 100 N; all for 0.5 s on the trunk at t = 0.5 s.
Controller overrides are applied to every run.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from reactive_stepping.config import parse_set_options
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

CASES = [(170, 0), (140, 0), (110, 0), (120, 45), (100, 90), (100, 270), (100, 180), (120, 315)]


def run(case: tuple[float, float, dict[str, Any]]) -> dict[str, Any]:
    force, direction, overrides = case
    push = Push(force, 0.5, direction, 0.5)
    scenario = Scenario(
        controller="stepping", sim_time_s=4.0, pushes=(push,), config_overrides=overrides
    )
    result = summary(run_scenario(scenario))
    result["case"] = (force, direction)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    overrides = parse_set_options(parser.parse_args().set)
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(run, [(f, d, overrides) for f, d in CASES]))
    for r in results:
        force, direction = r["case"]
        lengths = ", ".join(f"{x:.2f}" for x in r["step_lengths"])
        print(
            f"{force:5.0f} N {direction:5.0f}°  recovered {r['recovered']!s:5}"
            f"  survived {r['survived']!s:5}  fell {r['fell']!s:5}"
            f"  settle {'-' if r['settle_time_s'] is None else format(r['settle_time_s'], '.2f')}"
            f"  trunk {r['final_trunk_tilt_deg']:4.1f}°  pelvis {r['final_pelvis_tilt_deg']:4.1f}°"
            f"  steps {r['steps']} [{lengths}]  swing collisions {r['swing_collisions']}"
            f"  max |τ|/τ_max commanded {r['max_commanded_torque_ratio']:.3f}"
            f"  {r['fall_reason'] or ''}"
        )
    print(
        f"recovered {sum(r['recovered'] for r in results)} / {len(results)}, "
        f"survived {sum(r['survived'] for r in results)} / {len(results)}"
    )


if __name__ == "__main__":
    main()
