"""How much the recovery owes to the defaults and to a perfect model (issue 15, item 3).

One band-filtered campaign (:class:`.campaign.CampaignSpec` with ``max_normalized``: the first
``count`` pushes and double pushes of normalised Δv ≤ ``band`` drawn by the seed) is run under
the defaults and under each *variation*:

- every stepping parameter and gain of :data:`PARAMETERS` moved to 0.8 and to 1.2 times its
  default (a vector gain: every component);
- each model mismatch of :data:`MISMATCHES` (:mod:`reactive_stepping.sim.mismatch`): the
  simulated robot 10 % lighter or heavier than the controller's model, a sole-floor friction of
  0.5 (the controller assumes the description's 1.0), force/torque sensor noise, joint encoder
  noise, a 2 ms actuation delay.

The same runs (the same pushes; with a mass mismatch the forces follow the plant's mass, so
that each push keeps its normalised Δv) are simulated under every variation, so the rates
compare run for run. Every run goes through the campaign's cache (``DIR/runs``, keyed by the
scenario and the resolved configuration): a study that stops resumes, and the defaults' runs
are the defaults' campaign's. The result lists, per variation, recovered / runs and the runs
that fell or did not recover (with the command that reproduces each).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..control.config import ControllerConfig
from ..errors import InvalidInputError
from ..sim.mismatch import NO_MISMATCH, PlantMismatch
from .campaign import CampaignJob, CampaignSpec, _run_entry, draw_runs, simulate_job
from .executor import Progress, run_jobs

#: The factors each parameter is moved by.
FACTORS = (0.8, 1.2)

#: The stepping parameters and gains the study moves (dotted ControllerConfig keys).
PARAMETERS = (
    "stepping.alpha_stance_widths",
    "stepping.lift_polygon_scale",
    "stepping.lift_length_factor",
    "stepping.max_step_length_leg_lengths",
    "stepping.max_swing_height_leg_lengths",
    "stepping.landing_press_leg_lengths",
    "stepping.step_time_constants",
    "stepping.crossover_margin_sole_widths",
    "stepping.landing_clearance_sole_widths",
    "stepping.com_stiffness_omega2",
    "indicators.trigger.linear_omega",
    "indicators.lift.linear_omega",
    "indicators.target.linear_omega",
    "indicators.external_wrench_time_constant_s",
    "postural.com_stiffness_omega2",
    "momentum.swing_kp_omega2",
    "momentum.swing_kd_omega",
    "momentum.pelvis_kp_omega2",
    "contact.touchdown_force_weights",
)

#: Sensor noise of a real humanoid's sensors (standard deviations): a six-axis F/T sensor at
#: the ankle (1 N, 0.05 N·m: about 0.2 % of a 0.5-1 kN range), joint encoders seen through the
#: gearbox (1 mrad) and their velocity differentiated at 1 kHz (0.05 rad/s).
MISMATCHES: tuple[tuple[str, PlantMismatch], ...] = (
    ("mass -10 %", PlantMismatch(mass_scale=0.9)),
    ("mass +10 %", PlantMismatch(mass_scale=1.1)),
    ("friction 0.5", PlantMismatch(friction=0.5)),
    ("F/T noise", PlantMismatch(force_noise_n=1.0, moment_noise_nm=0.05)),
    (
        "joint noise",
        PlantMismatch(joint_position_noise_rad=0.001, joint_velocity_noise_radps=0.05),
    ),
    ("2 ms delay", PlantMismatch(actuation_delay_s=0.002)),
)


@dataclass(frozen=True)
class Variation:
    """One condition of the study: a label, controller overrides and a plant mismatch."""

    label: str
    overrides: dict[str, Any]
    mismatch: PlantMismatch = NO_MISMATCH
    parameter: str | None = None
    factor: float | None = None


def default_value(key: str) -> Any:
    """The default of a dotted ControllerConfig key."""
    node: Any = ControllerConfig()
    for part in key.split("."):
        if not dataclasses.is_dataclass(node):
            raise InvalidInputError(f"{key}: not a configuration key")
        node = getattr(node, part)
    return node


def scaled(value: Any, factor: float) -> Any:
    """``value`` (a number or a vector) times ``factor``."""
    if isinstance(value, tuple):
        return [float(v) * factor for v in value]
    return float(value) * factor


def variations(parameters: tuple[str, ...] = PARAMETERS) -> list[Variation]:
    """The defaults, then each parameter at each factor, then each mismatch."""
    out = [Variation("defaults", {})]
    for key in parameters:
        base = default_value(key)
        for factor in FACTORS:
            out.append(
                Variation(
                    f"{key} ×{factor:g}",
                    {key: scaled(base, factor)},
                    parameter=key,
                    factor=factor,
                )
            )
    out += [Variation(label, {}, mismatch) for label, mismatch in MISMATCHES]
    return out


@dataclass(frozen=True)
class SensitivitySpec:
    """The study: ``count`` runs of normalised Δv ≤ ``band`` from seed ``seed``."""

    count: int
    seed: int = 2
    band: float = 0.4
    robot: str = "paper_humanoid"
    engine: str = "mujoco"

    def campaign(self, variation: Variation) -> CampaignSpec:
        return CampaignSpec(
            count=self.count,
            seed=self.seed,
            robot=self.robot,
            engine=self.engine,
            config_overrides=dict(variation.overrides),
            mismatch=variation.mismatch,
            max_normalized=self.band,
        )


def sensitivity(
    spec: SensitivitySpec,
    cache_dir: str | None,
    workers: int = 1,
    progress: bool = True,
    chosen: list[Variation] | None = None,
    executor: str = "local",
) -> dict[str, Any]:
    """Run every variation's campaign in one pool (or on Ray); the JSON-ready result."""
    conditions = chosen if chosen is not None else variations()
    drawn = [draw_runs(spec.campaign(v)) for v in conditions]
    jobs = [CampaignJob(r.scenario, cache_dir) for runs in drawn for r in runs]
    bar = Progress("sensitivity", len(jobs), enabled=progress)
    outcomes = iter(run_jobs(simulate_job, jobs, workers, executor, bar))
    rows = []
    for variation, runs in zip(conditions, drawn, strict=True):
        entries = [_run_entry(r, next(outcomes)) for r in runs]
        recovered = sum(1 for e in entries if e["recovered"])
        rows.append(
            {
                "label": variation.label,
                "parameter": variation.parameter,
                "factor": variation.factor,
                "overrides": variation.overrides,
                "mismatch": variation.mismatch.changed(),
                "runs": len(entries),
                "recovered": recovered,
                "fell": sum(1 for e in entries if e["fell"]),
                "errors": sum(1 for e in entries if e["error"] is not None),
                "rate": recovered / len(entries),
                "not_recovered": [
                    {
                        "index": e["index"],
                        "normalized_delta_v": e["normalized_delta_v"],
                        "fell": e["fell"],
                        "command": e["command"],
                    }
                    for e in entries
                    if not e["recovered"]
                ],
            }
        )
    return {
        "kind": "sensitivity",
        "count": spec.count,
        "seed": spec.seed,
        "band_max_normalized": spec.band,
        "robot": spec.robot,
        "engine": spec.engine,
        "factors": list(FACTORS),
        "variations": rows,
    }


def format_sensitivity(result: dict[str, Any]) -> str:
    """The table: one line per variation."""
    lines = [
        f"sensitivity: {result['count']} runs of normalised Δv ≤ "
        f"{result['band_max_normalized']:g} (seed {result['seed']}, {result['robot']}, "
        f"{result['engine']})",
        f"{'variation':44s} {'recovered':>10s} {'fell':>5s}",
    ]
    for row in result["variations"]:
        lines.append(f"{row['label']:44s} {row['recovered']:4d}/{row['runs']:<5d} {row['fell']:5d}")
    return "\n".join(lines)
