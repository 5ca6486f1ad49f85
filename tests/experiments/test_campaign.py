"""The random-disturbance campaign: its distribution, the commands that reproduce its runs, and
short real campaigns (no crash, no NaN, no error; the schema; determinism; resume)."""

from __future__ import annotations

import json
import math
import os
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from reactive_stepping.cli import main as cli
from reactive_stepping.cli.arguments import robot_body_names
from reactive_stepping.errors import InvalidInputError
from reactive_stepping.experiments import campaign as cmp
from reactive_stepping.experiments import envelope as env
from reactive_stepping.experiments.scenario import scenario_from_dict
from reactive_stepping.sim.mismatch import PlantMismatch

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: Seed 7's first runs: push, double, push, boxes, push, ... (every kind in the first four).
SEED = 7


# ------------------------------------------------------------------------ the distribution
def test_bodies_come_from_the_robot_tree() -> None:
    bodies = cmp.push_bodies("paper_humanoid")
    assert bodies == {
        "trunk": ("trunk",),
        "pelvis": ("pelvis",),
        "upper_arm": ("left_upper_arm", "right_upper_arm"),
        "thigh": ("left_thigh", "right_thigh"),
    }


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_the_urdf_robots_have_every_body_group(robot: str) -> None:
    from reactive_stepping.errors import RobotDescriptionError
    from reactive_stepping.model.packages import package_directory

    try:
        package_directory("example-robot-data")
    except RobotDescriptionError:
        pytest.skip("example-robot-data is not installed (extra 'robots')")
    bodies = cmp.push_bodies(robot)
    assert all(len(bodies[g]) == (1 if g in ("trunk", "pelvis") else 2) for g in cmp.BODY_GROUPS)
    names = set(robot_body_names(robot))
    assert {b for group in bodies.values() for b in group} <= names
    run = cmp.draw_runs(cmp.CampaignSpec(count=5, seed=0, robot=robot))
    assert all(r.scenario.robot == robot for r in run)


def test_draws_are_deterministic_and_a_prefix_of_longer_campaigns() -> None:
    short = cmp.draw_runs(cmp.CampaignSpec(count=20, seed=3))
    again = cmp.draw_runs(cmp.CampaignSpec(count=20, seed=3))
    longer = cmp.draw_runs(cmp.CampaignSpec(count=40, seed=3))
    assert short == again
    assert longer[:20] == short
    other = cmp.draw_runs(cmp.CampaignSpec(count=20, seed=4))
    assert other != short


def test_distribution_follows_its_documentation() -> None:
    runs = cmp.draw_runs(cmp.CampaignSpec(count=600, seed=11))
    kinds = {k: sum(1 for r in runs if r.kind == k) for k in cmp.KINDS}
    for kind, probability in zip(cmp.KINDS, cmp.KIND_PROBABILITIES, strict=True):
        assert abs(kinds[kind] / len(runs) - probability) < 0.06, kinds
    bodies = cmp.push_bodies("paper_humanoid")
    allowed = {b for names in bodies.values() for b in names}
    normalized = []
    for r in runs:
        s = r.scenario
        if r.kind == "boxes":
            assert r.normalized == () and 2 <= len(s.boxes) <= 6
            assert s.sim_time_s == pytest.approx(cmp.box_sim_time_s(len(s.boxes)))
            continue
        assert len(s.pushes) == (1 if r.kind == "push" else 2)
        for push, n, bound in zip(s.pushes, r.normalized, r.bounds_mps, strict=True):
            assert push.body in allowed
            assert 0.05 <= push.duration_s <= 1.0
            assert 0.0 <= push.direction_deg < 360.0
            assert push.force_n >= 0.0
            assert n == pytest.approx(push.impulse_ns / 56.0 / bound)
            assert n <= (1.1 if r.kind == "push" else 0.8) + 1e-3
            normalized.append(n)
        assert 0.2 <= s.pushes[0].start_s <= 1.0
        if r.kind == "double":
            assert s.pushes[1].start_s >= s.pushes[0].end_s - 1e-9
        assert s.sim_time_s == pytest.approx(max(p.end_s for p in s.pushes) + cmp.SETTLE_S)
    assert min(normalized) < 0.05 and max(normalized) > 1.0  # spans roughly 0-1


def test_a_fixed_sim_time_fits_every_disturbance_inside_the_run() -> None:
    runs = cmp.draw_runs(cmp.CampaignSpec(count=200, seed=5, sim_time_s=1.5))
    for r in runs:
        assert r.scenario.sim_time_s == 1.5
        for p in r.scenario.pushes:
            assert p.end_s <= 1.5 - cmp.END_MARGIN_S + 2e-3  # times are rounded to 1 ms
        for b in r.scenario.boxes:
            assert b.start_s <= 1.5 - cmp.END_MARGIN_S
        assert r.kind != "boxes" or len(r.scenario.boxes) == 1


@pytest.mark.parametrize(
    "spec",
    [
        cmp.CampaignSpec(count=0),
        cmp.CampaignSpec(count=cmp.MAX_COUNT + 1),
        cmp.CampaignSpec(count=3, seed=-1),
        cmp.CampaignSpec(count=3, sim_time_s=0.5),
        cmp.CampaignSpec(count=3, controller="nope"),
    ],
)
def test_bad_specs_are_rejected(spec: cmp.CampaignSpec) -> None:
    with pytest.raises(InvalidInputError):
        spec.validate()


# ------------------------------------------------------------------------ reproducing
def _cli_scenario(command: str) -> Any:
    argv = shlex.split(command)
    assert argv[0] == "reactive-stepping"
    args = cli.build_parser().parse_args(argv[1:])
    return cli._scenario(args)


@pytest.mark.parametrize("sim_time", [None, 2.0])
def test_every_command_reproduces_its_run(sim_time: float | None) -> None:
    spec = cmp.CampaignSpec(
        count=60,
        seed=1,
        sim_time_s=sim_time,
        config_overrides={"stepping.alpha_stance_widths": 0.05},
    )
    runs = cmp.draw_runs(spec)
    assert {r.kind for r in runs} == set(cmp.KINDS)
    for r in runs:
        text = cmp.command(r)
        if r.kind == "double":
            got = scenario_from_dict(tomllib.loads(text))
            assert got == r.scenario
        else:
            got = _cli_scenario(text)
            # --set gives strings ("0.05"), the campaign typed values: the same configuration
            assert replace(got, config_overrides={}) == replace(r.scenario, config_overrides={})
        assert env.resolved_config(got) == env.resolved_config(r.scenario)


def test_a_band_keeps_the_pushes_at_most_that_hard_with_their_indices() -> None:
    full = cmp.draw_runs(cmp.CampaignSpec(count=80, seed=3))
    band = cmp.draw_runs(cmp.CampaignSpec(count=12, seed=3, max_normalized=0.4))
    expected = [r for r in full if r.normalized and max(r.normalized) <= 0.4][:12]
    assert [r.index for r in band] == [r.index for r in expected]
    assert [r.scenario for r in band] == [r.scenario for r in expected]
    assert all(r.kind != "boxes" and max(r.normalized) <= 0.4 for r in band)
    with pytest.raises(InvalidInputError, match="max normalised"):
        cmp.CampaignSpec(count=3, max_normalized=0.0).validate()


def test_a_mass_mismatch_pushes_the_plant_as_hard_and_the_command_says_so() -> None:
    nominal = cmp.draw_runs(cmp.CampaignSpec(count=30, seed=4))
    heavy = cmp.draw_runs(cmp.CampaignSpec(count=30, seed=4, mismatch=PlantMismatch(1.1)))
    for a, b in zip(nominal, heavy, strict=True):
        assert b.normalized == pytest.approx(a.normalized, abs=1e-3)
        for pa, pb in zip(a.scenario.pushes, b.scenario.pushes, strict=True):
            assert pb.force_n == pytest.approx(1.1 * pa.force_n, abs=0.01)
        text = cmp.command(b)
        got = scenario_from_dict(tomllib.loads(text)) if b.kind == "double" else _cli_scenario(text)
        assert got.mismatch == PlantMismatch(mass_scale=1.1)
        assert env.scenario_key(got) == env.scenario_key(b.scenario)
        assert env.scenario_key(b.scenario) != env.scenario_key(a.scenario)


# ------------------------------------------------------------------------- real campaigns
def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


RUN_KEYS = {
    "index",
    "kind",
    "robot",
    "controller",
    "engine",
    "sim_time_s",
    "pushes",
    "boxes",
    "normalized_delta_v",
    "direction_deg",
    "duration_s",
    "body_group",
    "error",
    "command",
    *cmp.RECORD_FIELDS,
}


def _check_finite(value: Any, where: str) -> None:
    if isinstance(value, float):
        assert math.isfinite(value), where
    elif isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(v, f"{where}[{i}]")


def _check_campaign(result: dict[str, Any], count: int) -> None:
    assert result["kind"] == "campaign" and result["count"] == count
    assert len(result["runs"]) == count
    assert result["errors"] == 0, [r["error"] for r in result["runs"] if r["error"]]
    for i, r in enumerate(result["runs"]):
        assert set(r) == RUN_KEYS
        assert r["index"] == i
        assert r["error"] is None
        assert isinstance(r["recovered"], bool) and isinstance(r["fell"], bool)
        assert not (r["recovered"] and r["fell"])
        if r["kind"] == "boxes":
            assert r["normalized_delta_v"] is None and r["boxes"]["count"] >= 1
        else:
            assert r["normalized_delta_v"] >= 0.0 and r["pushes"]
        _check_finite(r, f"runs[{i}]")
    assert set(result["tables"]) == {
        "by_kind",
        "by_band",
        "by_band_kind",
        "by_band_sector",
        "by_band_duration",
        "by_band_body",
    }
    failed = sum(1 for r in result["runs"] if not r["recovered"])
    assert len(result["worst_cases"]) == min(failed, cmp.WORST_COUNT)


def test_short_campaign_runs_resumes_and_is_deterministic(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """8 real runs of every kind (1.5 s each, one worker), then the same again from the cache,
    then the first four simulated afresh: bit-identical runs."""
    out = tmp_path / "campaign"
    argv = ["campaign", "--count", "8", "--seed", str(SEED), "--sim-time", "1.5"]
    argv += ["--workers", "1", "--quiet"]
    t0 = time.perf_counter()
    code, stdout, err = _run([*argv, "--out", str(out)], capsys)
    wall = time.perf_counter() - t0
    assert code == 0, err
    assert "8 runs simulated, 0 from the cache" in stdout
    assert "Traceback" not in err
    data = (out / "campaign.json").read_bytes()
    result = json.loads(data)
    _check_campaign(result, 8)
    assert {r["kind"] for r in result["runs"]} == set(cmp.KINDS)
    assert (out / "campaign.png").read_bytes().startswith(PNG_MAGIC)
    rows = (out / "campaign.csv").read_text().splitlines()
    assert rows[0].split(",")[:3] == ["index", "kind", "normalized_delta_v"] and len(rows) >= 9
    assert len(list((out / "runs").glob("*.json"))) == 8
    assert not [p for p in out.iterdir() if p.name.startswith(".")]

    code, stdout, err = _run([*argv, "--out", str(out)], capsys)
    assert code == 0, err
    assert "0 runs simulated, 8 from the cache" in stdout
    assert (out / "campaign.json").read_bytes() == data

    fresh = tmp_path / "fresh"
    argv[2] = "4"
    code, stdout, err = _run([*argv, "--out", str(fresh)], capsys)
    assert code == 0, err
    again = json.loads((fresh / "campaign.json").read_bytes())
    assert again["runs"] == result["runs"][:4]
    print(f"short campaign: 8 runs in {wall:.1f} s")


def test_a_run_that_raises_is_recorded_not_fatal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def boom(scenario: Any) -> dict[str, Any]:
        if scenario.boxes:
            raise RuntimeError("boom\nsecond line")
        return {
            "recovered": True,
            "survived": True,
            "fell": False,
            "fall_time_s": None,
            "settle_time_s": 0.5,
            "final_trunk_tilt_deg": 1.0,
            "final_pelvis_tilt_deg": 1.0,
            "upper_body_pose_error_deg": 1.0,
            "com_height_error": 0.0,
            "steps": 0,
            "step_lengths_m": [],
            "impulse_ns": 1.0,
            "delta_v_mps": 0.1,
            "total_mass_kg": 56.0,
            "max_com_speed_mps": 0.1,
            "final_com_speed_mps": 0.0,
            "phase_timeline": [],
            "wall_time_s": 0.0,
        }

    monkeypatch.setattr(env, "simulate", boom)
    spec = cmp.CampaignSpec(count=4, seed=SEED, sim_time_s=1.5)
    result = cmp.campaign(spec, str(tmp_path), progress=False)
    errors = [r for r in result["runs"] if r["error"] is not None]
    assert [r["kind"] for r in errors] == ["boxes"]
    assert errors[0]["error"] == "RuntimeError: boom"
    assert errors[0]["recovered"] is False and errors[0]["fell"] is False
    assert result["errors"] == 1
    assert result["worst_cases"][0]["index"] == errors[0]["index"]
    json.loads(cmp.result_json(result))  # strict JSON


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("REACTIVE_STEPPING_CAMPAIGN_40"),
    reason="the 40-run CI campaign (several minutes): set REACTIVE_STEPPING_CAMPAIGN_40=1",
)
def test_ci_campaign_40_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The CI campaign of issue 15: 40 runs at the default distribution and sim time; fails on
    any crash, NaN or error."""
    workers = os.environ.get("REACTIVE_STEPPING_CAMPAIGN_WORKERS", "2")
    argv = ["campaign", "--count", "40", "--seed", "0", "--workers", workers, "--quiet"]
    code, stdout, err = _run([*argv, "--out", str(tmp_path)], capsys)
    assert code == 0, err
    _check_campaign(json.loads((tmp_path / "campaign.json").read_bytes()), 40)
    print(stdout)


def test_a_run_that_diverged_is_recorded_as_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A diverged simulation comes back from :func:`envelope.simulate` as a record with an
    ``error`` field (and none of the outcome's fields): an error of the campaign, not its end."""
    diverged = {"error": "simulation diverged at t=1.2 s", "recovered": False, "survived": False}
    diverged.update({"fell": False, "settle_time_s": None, "final_trunk_tilt_deg": None})
    diverged["steps"] = 0
    monkeypatch.setattr(env, "simulate", lambda scenario: dict(diverged))
    spec = cmp.CampaignSpec(count=3, seed=SEED, sim_time_s=1.5)
    result = cmp.campaign(spec, str(tmp_path), progress=False)
    assert result["errors"] == 3
    assert {r["error"] for r in result["runs"]} == {"simulation diverged at t=1.2 s"}
    assert all(r["recovered"] is False and r["fall_time_s"] is None for r in result["runs"])
    again = cmp.campaign(spec, str(tmp_path), progress=False)  # read back from the cache
    assert again["runs"] == result["runs"]
    json.loads(cmp.result_json(result))
