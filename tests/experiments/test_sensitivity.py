"""The sensitivity study (experiments/sensitivity.py): its variations, and a real (tiny) study
through the CLI with its JSON and figure; and the closed loop under every model mismatch."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reactive_stepping.cli import main as cli
from reactive_stepping.cli.arguments import validated_overrides
from reactive_stepping.experiments import sensitivity as sens
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.scenario import Scenario, scenario_from_dict
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.sim.mismatch import PlantMismatch


def test_every_parameter_is_moved_both_ways_and_every_mismatch_is_there() -> None:
    variations = sens.variations()
    labels = [v.label for v in variations]
    assert labels[0] == "defaults" and len(set(labels)) == len(labels)
    assert len(variations) == 1 + 2 * len(sens.PARAMETERS) + len(sens.MISMATCHES)
    for v in variations:
        validated_overrides(v.overrides)  # every key and value is a valid configuration
        if v.parameter is not None:
            base = sens.default_value(v.parameter)
            (value,) = v.overrides.values()
            if isinstance(base, tuple):
                assert value == pytest.approx([b * v.factor for b in base])
            else:
                assert value == pytest.approx(base * v.factor)
    assert {v.label for v in variations if not v.mismatch.is_none} == {
        label for label, _ in sens.MISMATCHES
    }


def test_a_tiny_study_writes_its_table_json_and_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sens"
    argv = ["sensitivity", "--count", "1", "--only", "swing_kp", "--workers", "1"]
    code = cli.main([*argv, "--out", str(out), "--quiet"])
    printed = capsys.readouterr().out
    assert code == 0
    result = json.loads((out / "sensitivity.json").read_text())
    assert [r["label"] for r in result["variations"]] == [
        "defaults",
        "momentum.swing_kp_omega2 ×0.8",
        "momentum.swing_kp_omega2 ×1.2",
    ]
    for row in result["variations"]:
        assert row["runs"] == 1 and row["errors"] == 0
        assert row["rate"] == row["recovered"] / row["runs"]
    assert (out / "sensitivity.png").read_bytes()[:4] == b"\x89PNG"
    assert "momentum.swing_kp_omega2 ×1.2" in printed
    # a second call reads every run from the cache
    assert cli.main([*argv, "--out", str(out), "--quiet"]) == 0


def test_a_study_that_matches_nothing_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(["sensitivity", "--only", "nothing", "--out", str(tmp_path / "s")])
    assert code == 2
    assert "nothing" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


EVERY_MISMATCH = PlantMismatch(
    mass_scale=1.1,
    friction=0.5,
    force_noise_n=1.0,
    moment_noise_nm=0.05,
    joint_position_noise_rad=0.001,
    joint_velocity_noise_radps=0.05,
    actuation_delay_s=0.002,
    noise_seed=1,
)


@pytest.mark.parametrize("engine", ["mujoco", "bullet"])
def test_a_mild_push_is_recovered_upright_under_every_mismatch_at_once(engine: str) -> None:
    """All of the sensitivity study's mismatches together, a 40 N × 0.3 s postural push."""
    scenario = Scenario(
        controller="postural",
        sim_time_s=4.0,
        pushes=(Push(40.0, 0.3, 30.0, 0.5),),
        mismatch=EVERY_MISMATCH,
        engine=engine,
    )
    outcome = run_scenario(scenario)
    assert not outcome.fell
    assert outcome.total_mass_kg == pytest.approx(1.1 * 56.0, rel=0.02)
    from reactive_stepping.experiments.metrics import summary

    assert summary(outcome)["recovered"]
    # the same seed, the same run, bit for bit
    again = run_scenario(scenario)
    assert [t.tobytes() for t in again.log.torques_nm] == [
        t.tobytes() for t in outcome.log.torques_nm
    ]


def test_a_scenario_file_carries_its_mismatch() -> None:
    scenario = scenario_from_dict(
        {"sim_time": 1.0, "mismatch": {"mass_scale": 1.1, "actuation_delay_s": 0.002}}
    )
    assert scenario.mismatch == PlantMismatch(mass_scale=1.1, actuation_delay_s=0.002)
    from reactive_stepping.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="unknown keys"):
        scenario_from_dict({"mismatch": {"weight": 2}})
    with pytest.raises(InvalidInputError, match="must be a table"):
        scenario_from_dict({"mismatch": 3})
