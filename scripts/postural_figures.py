"""Print the postural-balance acceptance figures (developer tool).

    .venv/bin/python scripts/postural_figures.py

Standing 10 s (CoM drift, sole slip, torque use), postural balance against 50 N × 0.5 s pushes in
eight directions, and the 170 N × 0.5 s forward push it cannot absorb.
"""

from __future__ import annotations

import numpy as np

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push


class SolePositions:
    """Step hook recording the simulated sole positions."""

    def __init__(self) -> None:
        self.positions: list[np.ndarray] = []

    def on_step(self, sim, record) -> None:  # type: ignore[no-untyped-def]
        self.positions.append(np.array(list(sim.sole_positions_in_world_m().values())))


def main() -> None:
    soles = SolePositions()
    outcome = run_scenario(Scenario(controller="postural", sim_time_s=10.0), hooks=[soles])
    com = outcome.log.record_array("com_position_m")
    p = np.array(soles.positions)
    drift = np.max(np.linalg.norm(com[:, :2] - com[0, :2], axis=1))
    slip = np.max(np.linalg.norm(p[:, :, :2] - p[0, :, :2], axis=2))
    result = summary(outcome)
    print(
        f"standing 10 s: CoM drift {drift * 1e3:.2f} mm, sole slip {slip * 1e3:.3f} mm, "
        f"max |τ|/limit {result['max_torque_ratio']:.2f}"
    )
    for direction in range(0, 360, 45):
        push = Push(50.0, 0.5, float(direction))
        r = summary(run_scenario(Scenario(controller="postural", sim_time_s=3.5, pushes=(push,))))
        print(
            f"postural 50 N × 0.5 s at {direction:3d}°: fell {r['fell']}, survived "
            f"{r['survived']}, recovered {r['recovered']} (settle {r['settle_time_s']}, trunk "
            f"{r['final_trunk_tilt_deg']:.1f}°), steps {r['steps']}, max CoM speed "
            f"{r['max_com_speed']:.2f} m/s"
        )
    push = Push(170.0, 0.5, 0.0)
    r = summary(run_scenario(Scenario(controller="postural", sim_time_s=3.0, pushes=(push,))))
    print(
        f"postural 170 N × 0.5 s forward (Δv {r['delta_v']:.2f} m/s): fell {r['fell']} at "
        f"{r['fall_time']:.2f} s ({r['fall_reason']})"
    )


if __name__ == "__main__":
    main()
