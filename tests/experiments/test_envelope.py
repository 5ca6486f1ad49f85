"""The envelope and timing sweeps: bisection, holes, cache, determinism, executors.

Most tests replace the simulation by a fake whose outcome is a known function of the push
(so the bisection's answer is known); one runs a tiny real sweep with 1 and 2 worker processes
and compares the JSON byte for byte.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from reactive_stepping.errors import SimulationDivergedError
from reactive_stepping.experiments import envelope as env
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.viz.envelope_plot import plot_envelope, plot_envelopes, plot_timing

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: Fake limits (N) per controller; backward pushes (|θ| > 90°) get 80 % of it.
LIMITS = {"postural": 90.0, "stepping": 200.0, "capture-point": 150.0}
#: The fake stepping controller also fails in this band: a hole.
HOLE_BAND_N = (60.0, 70.0)
#: The real simulate, before the ``fake`` fixture replaces it.
REAL_SIMULATE = env.simulate


class FakeSimulation:
    """Stands in for :func:`envelope.simulate`; counts its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, scenario: Scenario) -> dict[str, Any]:
        self.calls += 1
        push = scenario.pushes[-1]
        limit = LIMITS[scenario.controller]
        if math.cos(math.radians(push.direction_deg)) < 0.0:
            limit *= 0.8
        total = sum(p.force_n for p in scenario.pushes)
        hole = scenario.controller == "stepping" and HOLE_BAND_N[0] <= push.force_n < HOLE_BAND_N[1]
        ok = total <= limit and not hole
        return {
            "recovered": ok,
            "survived": ok,
            "settle_time_s": 1.25 if ok else None,
            "final_trunk_tilt_deg": 2.0 if ok else 80.0,
            "final_pelvis_tilt_deg": 1.0 if ok else 80.0,
            "upper_body_pose_error_deg": 3.0,
            "com_height_error": -0.01,
            "fell": not ok,
            "fall_time_s": None if ok else 1.5,
            "steps": 0 if scenario.controller == "postural" else 1,
            "step_lengths_m": [],
            "impulse_ns": push.impulse_ns,
            "delta_v_mps": push.impulse_ns / 56.0,
            "total_mass_kg": 56.0,
            "max_com_speed_mps": 0.0,
            "final_com_speed_mps": 0.0,
            "phase_timeline": [
                {"phase": "postural", "start": 0.0, "end": 0.7, "swing_foot": None},
                {"phase": "preparatory", "start": 0.701, "end": 0.8, "swing_foot": None},
                {"phase": "lifting", "start": 0.801, "end": 1.0, "swing_foot": "right"},
            ],
            "wall_time_s": 0.001,
        }


@pytest.fixture()
def fake(monkeypatch: pytest.MonkeyPatch) -> FakeSimulation:
    simulation = FakeSimulation()
    monkeypatch.setattr(env, "simulate", simulation)
    return simulation


def small_spec(**changes: Any) -> env.EnvelopeSpec:
    values: dict[str, Any] = {
        "controllers": ("postural", "stepping"),
        "directions": 2,
        "tolerance_n": 5.0,
        "initial_force_n": 80.0,
        "max_force_n": 640.0,
        "hole_checks": 2,
    }
    values.update(changes)
    return env.EnvelopeSpec(**values)


def test_bisection_finds_each_limit_within_the_tolerance(fake, tmp_path):
    result = env.envelope(small_spec(), str(tmp_path), progress=False)
    assert result["directions_deg"] == [0.0, 180.0]
    for controller in ("postural", "stepping"):
        rows = result["results"][controller]
        assert [r["direction_deg"] for r in rows] == [0.0, 180.0]
        for row in rows:
            limit = LIMITS[controller] * (1.0 if row["direction_deg"] == 0.0 else 0.8)
            assert row["max_force_n"] <= limit < row["first_failure_n"]
            assert row["first_failure_n"] - row["max_force_n"] <= 5.0
            assert row["delta_v_mps"] == pytest.approx(row["max_force_n"] * 0.5 / 56.0)
            assert row["impulse_ns"] == pytest.approx(row["max_force_n"] * 0.5)
            bound = row["bound_delta_v_mps"]
            assert row["ratio_to_bound"]["one_step"] == pytest.approx(
                row["delta_v_mps"] / bound["one_step"]
            )
            assert not row["capped"]
    assert fake.calls == result["_simulated"] > 0


def test_each_maximum_reports_its_settle_time_and_posture(fake, tmp_path):
    result = env.envelope(small_spec(), str(tmp_path), progress=False)
    row = result["results"]["stepping"][0]
    assert row["settle_time_s_at_max"] == 1.25  # the fake's recovered runs settle in 1.25 s
    assert row["final_trunk_tilt_deg_at_max"] == 2.0
    assert row["final_pelvis_tilt_deg_at_max"] == 1.0
    assert row["upper_body_pose_error_deg_at_max"] == 3.0
    assert row["com_height_error_at_max"] == -0.01
    failed = [r for r in row["runs"] if not r["success"]]
    assert failed and all(r["settle_time_s"] is None and not r["survived"] for r in failed)
    lines = env.envelope_csv(result).splitlines()
    header = lines[0].split(",")
    first = dict(zip(header, lines[1].split(","), strict=True))
    assert first["settle_time_s_at_max"] == "1.25"
    assert first["final_trunk_tilt_deg_at_max"] == "2.0"
    assert "settle s" in env.format_envelope(result)


def test_a_failure_below_the_max_is_reported_as_a_hole(fake, tmp_path):
    result = env.envelope(small_spec(), str(tmp_path), progress=False)
    forward = result["results"]["stepping"][0]
    assert forward["max_force_n"] > HOLE_BAND_N[1]
    assert forward["holes_n"], forward["runs"]
    assert all(HOLE_BAND_N[0] <= h < HOLE_BAND_N[1] for h in forward["holes_n"])
    assert result["results"]["postural"][0]["holes_n"] == []
    assert "holes" in env.format_envelope(result)


def test_capped_when_the_largest_force_is_recovered(fake, tmp_path):
    result = env.envelope(small_spec(max_force_n=50.0), str(tmp_path), progress=False)
    row = result["results"]["postural"][0]
    assert row["capped"] and row["max_force_n"] == 50.0 and row["first_failure_n"] is None


def test_rerun_reads_every_run_from_the_cache(fake, tmp_path):
    first = env.envelope(small_spec(), str(tmp_path), progress=False)
    calls = fake.calls
    files = sorted((tmp_path / "runs").glob("*.json"))
    assert len(files) == calls
    second = env.envelope(small_spec(), str(tmp_path), progress=False)
    assert fake.calls == calls  # nothing simulated again
    assert second["_cached"] == calls and second["_simulated"] == 0
    assert env.result_json(first) == env.result_json(second)
    # A changed controller setting is another run (another key).
    changed = Scenario(
        controller="stepping", config_overrides={"stepping.alpha_stance_widths": 0.05}
    )
    assert env.scenario_key(changed) != env.scenario_key(Scenario(controller="stepping"))
    cp = Scenario(
        controller="capture-point", config_overrides={"capture_point.apex_height_leg_lengths": 0.1}
    )
    assert env.scenario_key(cp) != env.scenario_key(Scenario(controller="capture-point"))


def test_a_corrupt_cache_file_is_simulated_again(fake, tmp_path):
    push = env.SweepSettings().push(10.0, 0.0)
    scenario = Scenario(controller="postural", sim_time_s=1.0, pushes=(push,))
    env.cached_run(scenario, str(tmp_path))
    path = tmp_path / "runs" / f"{env.scenario_key(scenario)}.json"
    path.write_text("{not json")
    record, hit = env.cached_run(scenario, str(tmp_path))
    assert not hit and fake.calls == 2
    assert json.loads(path.read_text())["result"] == record


def test_outputs_csv_and_figure(fake, tmp_path):
    result = env.envelope(small_spec(), str(tmp_path), progress=False)
    text = env.envelope_csv(result)
    lines = text.strip().splitlines()
    assert lines[0].split(",") == list(env.ENVELOPE_CSV_FIELDS)
    assert len(lines) == 1 + 2 * 2
    data = json.loads(env.result_json(result))
    assert not any(k.startswith("_") for k in data)
    assert [p["force_n"] for p in data["paper_points"]] == [170.0, 120.0]
    png = tmp_path / "envelope.png"
    plot_envelope(data, png)
    assert png.read_bytes()[:8] == PNG_MAGIC
    both = tmp_path / "engines.png"
    plot_envelopes([data, {**data, "engine": "bullet"}], both)  # two engines on one plot
    assert both.read_bytes()[:8] == PNG_MAGIC
    with pytest.raises(ValueError, match="no envelope"):
        plot_envelopes([], tmp_path / "none.png")


def test_progress_bar_counts_jobs(fake, tmp_path, capsys):
    env.envelope(small_spec(controllers=("postural",)), str(tmp_path), progress=True)
    err = capsys.readouterr().err
    assert "envelope [" in err and "2/2" in err


def test_timing_sweep_grid(fake, tmp_path):
    spec = env.TimingSpec(
        controllers=("postural", "stepping"), forces_n=(0.0, 50.0, 150.0), trigger_force_n=60.0
    )
    result = env.timing_sweep(spec, str(tmp_path), progress=False)
    times = result["start_times_s"]["stepping"]
    assert times == {"standing": 0.5, "preparatory": 0.75, "lifting": 0.901}
    # Standing: the swept push alone; mid-step: on top of the 60 N trigger (fake sums forces).
    assert result["success"]["postural"]["standing"] == [True, True, False]
    assert result["success"]["postural"]["lifting"] == [True, False, False]
    assert result["success"]["stepping"]["standing"] == [True, True, True]
    assert result["success"]["stepping"]["preparatory"] == [True, True, False]
    text = env.timing_csv(result)
    assert len(text.strip().splitlines()) == 1 + 2 * 3 * 3
    png = tmp_path / "timing.png"
    plot_timing(json.loads(env.result_json(result)), png)
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_timing_sweep_marks_phases_that_never_happen(monkeypatch, tmp_path):
    simulation = FakeSimulation()

    def no_step(scenario: Scenario) -> dict[str, Any]:
        record = simulation(scenario)
        record["phase_timeline"] = record["phase_timeline"][:1]
        return record

    monkeypatch.setattr(env, "simulate", no_step)
    spec = env.TimingSpec(controllers=("postural",), forces_n=(0.0, 50.0))
    result = env.timing_sweep(spec, str(tmp_path), progress=False)
    assert result["start_times_s"]["postural"]["lifting"] is None
    assert result["success"]["postural"]["lifting"] == [None, None]
    assert result["success"]["postural"]["standing"] == [True, True]


def test_phase_start_is_taken_from_the_first_step_only():
    """A first step that lifts at once has no preparatory start, even if a later step has one."""
    timeline = [
        {"phase": "postural", "start": 0.0, "end": 0.6},
        {"phase": "lifting", "start": 0.6, "end": 0.7},
        {"phase": "landing", "start": 0.7, "end": 0.8},
        {"phase": "postural", "start": 0.8, "end": 0.9},
        {"phase": "preparatory", "start": 0.9, "end": 0.91},
        {"phase": "lifting", "start": 0.91, "end": 1.0},
    ]
    record = {"phase_timeline": timeline}
    assert env.phase_start_s(record, "lifting") == 0.65
    assert env.phase_start_s(record, "preparatory") is None
    assert env.phase_start_s({"phase_timeline": timeline[:1]}, "lifting") is None


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"controllers": ("postural", "nope")}, "nope"),
        ({"controllers": ()}, "no controller"),
        ({"controllers": ("postural", "postural")}, "repeat"),
        ({"directions": 0}, "directions"),
        ({"tolerance_n": 0.0}, "tolerance"),
        ({"hole_checks": -1}, "hole checks"),
    ],
)
def test_bad_specs_are_rejected_before_any_run(fake, tmp_path, changes, message):
    with pytest.raises(env.InvalidInputError, match=message):
        env.envelope(small_spec(**changes), str(tmp_path), progress=False)
    assert fake.calls == 0
    assert not (tmp_path / "runs").exists()


def test_unknown_executor_is_rejected():
    with pytest.raises(env.InvalidInputError, match="executor"):
        env.run_jobs(env.timing_run, [], executor="slurm")


def real_spec(directions: int = 2) -> env.EnvelopeSpec:
    settings = env.SweepSettings(
        duration_s=0.3, start_s=0.1, sim_time_s=1.2, criterion="not_fallen"
    )
    return env.EnvelopeSpec(
        settings=settings,
        controllers=("postural",),
        directions=directions,
        tolerance_n=100.0,
        initial_force_n=100.0,
        max_force_n=400.0,
        hole_checks=0,
    )


def test_real_sweep_is_identical_for_one_and_two_workers(tmp_path: Path):
    one = env.envelope(real_spec(), str(tmp_path / "w1"), workers=1, progress=False)
    two = env.envelope(real_spec(), str(tmp_path / "w2"), workers=2, progress=False)
    assert env.result_json(one) == env.result_json(two)
    rows = one["results"]["postural"]
    assert all(r["runs"] for r in rows)
    assert sorted(p.name for p in (tmp_path / "w1" / "runs").iterdir()) == sorted(
        p.name for p in (tmp_path / "w2" / "runs").iterdir()
    )


def test_ray_executor_gives_the_same_json(tmp_path: Path):
    ray = pytest.importorskip("ray", reason="ray is not installed (optional extra [ray])")
    spec = real_spec(directions=1)
    local = env.envelope(spec, str(tmp_path / "local"), workers=1, progress=False)
    # Ray 2.x no longer has a local mode: a one-node cluster on this machine instead.
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        remote = env.envelope(spec, str(tmp_path / "ray"), executor="ray", progress=False)
    finally:
        ray.shutdown()
    assert env.result_json(remote) == env.result_json(local)
    assert remote["_simulated"] == local["_simulated"] > 0


def test_a_diverged_run_is_an_error_never_a_success(fake, tmp_path, monkeypatch):
    """A run whose simulation diverged before any fall is no result: recorded with its error,
    it counts as a failure under both criteria, and the envelope lists it (errors_n)."""
    from reactive_stepping.experiments import closed_loop

    def blow_up(scenario: Scenario, *args: Any, **kwargs: Any) -> Any:
        raise SimulationDivergedError("the simulation diverged at t = 1.6 s (test)")

    monkeypatch.setattr(closed_loop, "run_scenario", blow_up)
    record = REAL_SIMULATE(Scenario(controller="postural", pushes=(Push(80.0, 0.5, 0.0, 0.5),)))
    assert "diverged" in record["error"]
    assert not env.succeeded(record, "recovered") and not env.succeeded(record, "not_fallen")

    def mixed(scenario: Scenario) -> dict[str, Any]:
        return dict(record) if scenario.pushes[-1].force_n >= 80.0 else fake(scenario)

    monkeypatch.setattr(env, "simulate", mixed)
    for criterion in ("recovered", "not_fallen"):
        settings = env.SweepSettings(criterion=criterion)
        spec = small_spec(controllers=("postural",), settings=settings)
        result = env.envelope(spec, str(tmp_path / criterion), progress=False)
        for row in result["results"]["postural"]:
            assert row["max_force_n"] < 80.0
            assert row["errors_n"] and min(row["errors_n"]) >= 80.0
        assert "diverged at" in env.format_envelope(result)
