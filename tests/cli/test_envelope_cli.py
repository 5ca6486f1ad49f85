"""``reactive-stepping envelope`` / ``timing-sweep``: bad input, outputs, resume.

The simulation is replaced by a fake (tests/experiments/test_envelope.py checks the real one),
so these run in-process in well under a second each.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from reactive_stepping.cli import main as cli
from reactive_stepping.experiments import envelope as env
from reactive_stepping.experiments.scenario import Scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY = ["--directions", "2", "--tolerance", "20", "--workers", "1", "--quiet"]


def fake_simulate(scenario: Scenario) -> dict[str, Any]:
    push = scenario.pushes[-1]
    limit = {"postural": 90.0, "stepping": 200.0, "capture-point": 150.0}[scenario.controller]
    ok = sum(p.force_n for p in scenario.pushes) <= limit * (
        1.0 if math.cos(math.radians(push.direction_deg)) >= 0 else 0.8
    )
    return {
        "recovered": ok,
        "survived": ok,
        "settle_time_s": 1.25 if ok else None,
        "final_trunk_tilt_deg": 2.0 if ok else 80.0,
        "final_pelvis_tilt_deg": 1.0 if ok else 80.0,
        "upper_body_pose_error_deg": 3.0,
        "com_height_error": -0.01,
        "fell": not ok,
        "fall_time_s": None,
        "steps": 1,
        "step_lengths_m": [],
        "impulse_ns": push.impulse_ns,
        "delta_v_mps": push.impulse_ns / 56.0,
        "total_mass_kg": 56.0,
        "max_com_speed_mps": 0.0,
        "final_com_speed_mps": 0.0,
        "phase_timeline": [
            {"phase": "preparatory", "start": 0.7, "end": 0.8, "swing_foot": None},
            {"phase": "lifting", "start": 0.8, "end": 1.0, "swing_foot": "left"},
        ],
        "wall_time_s": 0.0,
    }


@pytest.fixture(autouse=True)
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(env, "simulate", fake_simulate)


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 1
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--controllers", "postural,nope"], "'nope'"),
        (["--controllers", "postural,postural"], "repeats"),
        (["--controllers", ","], "--controllers"),
        (["--directions", "0"], "--directions"),
        (["--directions", "two"], "'two'"),
        (["--tolerance", "-5"], "--tolerance"),
        (["--tolerance", "nan"], "--tolerance"),
        (["--duration", "0"], "--duration"),
        (["--start", "-1"], "--start"),
        (["--workers", "0"], "--workers"),
        (["--executor", "slurm"], "slurm"),
        (["--robot", "atlas"], "'atlas'"),
        (["--body", "wing"], "'wing'"),
        (["--start", "3.8"], "--sim-time"),
        (["--set", "stepping.nope=1"], "stepping.nope"),
        (["--set", "capture_point.respected=both"], "respected"),
    ],
)
def test_bad_envelope_input_exits_2_and_writes_nothing(args, named, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_main(["envelope", *TINY, "--out", str(out), *args], capsys)
    assert code == 2, err
    assert named in err
    assert not out.exists()
    assert stdout == ""


def test_out_must_be_a_directory(tmp_path, capsys):
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    code, _, err = run_main(["envelope", *TINY, "--out", str(afile)], capsys)
    assert code == 2 and "not a directory" in err
    code, _, err = run_main(["envelope", *TINY, "--out", str(tmp_path / "a" / "b")], capsys)
    assert code == 2 and "does not exist" in err


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--forces", "0:100"], "START:STOP:STEP"),
        (["--forces", "10:0:5"], "STOP >= START"),
        (["--forces", "-5,10"], "--forces"),
        (["--starts", "standing,flying"], "flying"),
        (["--trigger-force", "0"], "--trigger-force"),
    ],
)
def test_bad_timing_input_exits_2(args, named, tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = run_main(["timing-sweep", "--quiet", "--out", str(out), *args], capsys)
    assert code == 2, err
    assert named in err
    assert not out.exists()


def test_envelope_writes_its_outputs_and_resumes(tmp_path, capsys):
    out = tmp_path / "env"
    argv = ["envelope", *TINY, "--controllers", "postural,capture-point", "--out", str(out)]
    code, stdout, err = run_main(argv, capsys)
    assert code == 0, err
    data = json.loads((out / "envelope.json").read_text())
    assert data["controllers"] == ["postural", "capture-point"]
    rows = data["results"]["capture-point"]
    assert [r["direction_deg"] for r in rows] == [0.0, 180.0]
    assert 130.0 <= rows[0]["max_force_n"] <= 150.0
    assert (out / "envelope.png").read_bytes()[:8] == PNG_MAGIC
    csv_lines = (out / "envelope.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 1 + 4
    assert "capture-point" in stdout and "0 from the cache" in stdout
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left
    before = (out / "envelope.json").read_bytes()
    code, stdout, _ = run_main(argv, capsys)
    assert code == 0
    assert "\n0 runs simulated" in stdout
    assert (out / "envelope.json").read_bytes() == before


def test_timing_sweep_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "timing"
    argv = ["timing-sweep", "--quiet", "--forces", "0,150", "--workers", "1", "--out", str(out)]
    code, stdout, err = run_main(argv, capsys)
    assert code == 0, err
    data = json.loads((out / "timing.json").read_text())
    assert data["controllers"] == ["stepping", "capture-point"]
    assert data["success"]["stepping"]["standing"] == [True, True]
    assert data["success"]["stepping"]["lifting"] == [True, False]  # 150 + 100 N trigger > 200
    assert (out / "timing.png").read_bytes()[:8] == PNG_MAGIC
    assert (out / "timing.csv").read_text().startswith("controller,start,start_s,force_n")
    assert "lifting" in stdout


def test_help_lists_the_new_commands(capsys):
    code, stdout, _ = run_main(["--help"], capsys)
    assert code == 0
    assert "envelope" in stdout and "timing-sweep" in stdout
