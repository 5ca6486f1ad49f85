"""The ``reactive-stepping`` command line: bad input, JSON output, plots, videos, the benchmark.

Bad input is checked in-process through :func:`main` (fast); whatever must hold for the real
process (one JSON object on stdout, files written by a separate interpreter, offscreen GL) runs
the CLI as a subprocess.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from reactive_stepping.cli import main as cli
from reactive_stepping.errors import ReactiveSteppingError

PUSH = ["push", "--force", "170", "--duration", "0.5", "--direction", "0"]
SHORT = ["--sim-time", "0.6"]
SUMMARY_KEYS = {
    "fell",
    "recovered",
    "survived",
    "settle_time_s",
    "final_trunk_tilt_deg",
    "final_pelvis_tilt_deg",
    "peak_trunk_tilt_deg",
    "peak_pelvis_tilt_deg",
    "upper_body_pose_error_deg",
    "com_height_error",
    "foot_events",
    "steps",
    "step_lengths",
    "impulse",
    "delta_v",
    "max_com_speed",
    "controller",
    "robot",
    "mismatch",
    "sim_time",
    "wall_time",
    "real_time_factor",
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """``main(argv)`` in-process: (exit code, stdout, stderr)."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 1
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_process(
    args: list[str], cwd: Path, timeout_s: float = 300.0
) -> subprocess.CompletedProcess[str]:
    """The CLI in a fresh interpreter (offscreen GL through OSMesa unless MUJOCO_GL is set)."""
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "osmesa")
    return subprocess.run(
        [sys.executable, "-m", "reactive_stepping.cli.main", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        stdin=subprocess.DEVNULL,
        check=False,
    )


def files_in(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


# --------------------------------------------------------------------------- bad input
BAD_INPUTS = [
    # (label, argv after the command's required options, text the message must contain)
    ("negative force", ["push", "--force", "-5", "--duration", "0.5", "--direction", "0"], "-5"),
    ("infinite force", ["push", "--force", "inf", "--duration", "0.5", "--direction", "0"], "inf"),
    ("NaN duration", ["push", "--force", "50", "--duration", "nan", "--direction", "0"], "nan"),
    ("negative duration", ["push", "--force", "50", "--duration", "-1", "--direction", "0"], "-1"),
    (
        "direction not a number",
        ["push", "--force", "50", "--duration", "0.5", "--direction", "abc"],
        "abc",
    ),
    ("negative start", [*PUSH, "--start", "-0.1"], "-0.1"),
    ("start after the end", [*PUSH, "--start", "9", "--sim-time", "2"], "--start"),
    ("unknown body", [*PUSH, "--body", "tail"], "tail"),
    ("unknown robot", [*PUSH, "--robot", "nao"], "nao"),
    ("unknown controller", [*PUSH, "--controller", "magic"], "magic"),
    (
        "malformed --set",
        [*PUSH, "--set", "stepping.alpha_stance_widths"],
        "stepping.alpha_stance_widths",
    ),
    ("unknown --set key", [*PUSH, "--set", "stepping.nope=1"], "stepping.nope"),
    ("bad --set value", [*PUSH, "--set", "stepping.alpha_stance_widths=abc"], "abc"),
    ("missing --config", [*PUSH, "--config", "missing.toml"], "missing.toml"),
    ("sim time not a number", [*PUSH, "--sim-time", "1s"], "1s"),
    ("zero sim time", ["stand", "--sim-time", "0"], "'0'"),
    ("unknown stand robot", ["stand", "--robot", "nao"], "nao"),
    ("unknown boxes controller", ["boxes", "--controller", "magic"], "magic"),
    ("negative box count", ["boxes", "--count", "-1"], "-1"),
    ("missing scenario", ["run", "missing.toml"], "missing.toml"),
    ("unknown --mismatch key", [*PUSH, "--mismatch", "mass=1.1"], "mass"),
    ("bad --mismatch value", [*PUSH, "--mismatch", "mass_scale=heavy"], "heavy"),
    ("--mismatch out of range", [*PUSH, "--mismatch", "friction=-1"], "friction"),
    ("malformed --mismatch", ["stand", "--mismatch", "noise_seed"], "noise_seed"),
]


@pytest.mark.parametrize(("label", "argv", "named"), BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_exits_2_naming_the_value_and_writes_nothing(
    label, argv, named, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    outputs = [] if argv[0] == "bench" else ["--plot", "out.png", "--video", "out.mp4"]
    code, out, err = run_main([*argv, *outputs], capsys)
    assert code == 2, f"{label}: exit {code}, stderr {err!r}"
    assert named in err, f"{label}: {err!r} does not name {named!r}"
    assert "error" in err
    assert out == ""
    assert files_in(tmp_path) == []


def test_unknown_body_lists_the_allowed_bodies(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_main([*PUSH, "--body", "tail"], capsys)
    assert code == 2
    assert "allowed" in err and "trunk" in err and "pelvis" in err


def test_unknown_robot_lists_the_allowed_robots(capsys):
    code, _, err = run_main([*PUSH, "--robot", "nao"], capsys)
    assert code == 2 and "paper_humanoid" in err


def test_unknown_controller_lists_the_allowed_controllers(capsys):
    code, _, err = run_main([*PUSH, "--controller", "magic"], capsys)
    assert code == 2 and "postural" in err and "stepping" in err


@pytest.mark.parametrize(
    ("option", "value", "named"),
    [
        ("--plot", "out.jpg", ".png"),
        ("--plot", "out", ".png"),
        ("--video", "out.gif", ".mp4"),
        ("--plot", "missing/out.png", "missing"),
        ("--video", "missing/out.mp4", "missing"),
        ("--plot", ".png", ".png"),
    ],
)
def test_bad_output_path_exits_2_before_simulating(
    option, value, named, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated despite a bad output path")

    monkeypatch.setattr("reactive_stepping.experiments.closed_loop.run_scenario", no_simulation)
    code, out, err = run_main([*PUSH, option, value], capsys)
    assert code == 2, err
    assert value in err and named in err
    assert out == ""
    assert files_in(tmp_path) == []


def test_output_path_that_is_a_directory_is_rejected(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "plot.png").mkdir()
    code, _, err = run_main([*PUSH, "--plot", "plot.png"], capsys)
    assert code == 2 and "directory" in err
    assert files_in(tmp_path) == ["plot.png"]


# --------------------------------------------------------------------------- atomic outputs
def test_failure_while_plotting_leaves_no_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)

    def broken_plot(outcome, path, title=""):
        Path(path).write_bytes(b"partial")
        raise ReactiveSteppingError("plotting failed on purpose")

    monkeypatch.setattr("reactive_stepping.viz.plots.plot_run", broken_plot)
    code, out, err = run_main(
        [*PUSH, "--start", "0", "--sim-time", "0.05", "--json", "--plot", "out.png"], capsys
    )
    assert code == 1
    assert "plotting failed on purpose" in err
    assert out == ""
    assert files_in(tmp_path) == []


class _FailingRecorder:
    """Stands in for VideoRecorder: writes a partial file, then fails mid-run."""

    def __init__(self, sim, path, **kwargs):
        self.path = Path(path)
        self.frames = 0

    def open(self):
        self.path.write_bytes(b"partial video")
        return self

    def capture(self):
        self.frames += 1
        if self.frames == 20:
            raise ReactiveSteppingError("encoder failed on purpose")
        return True

    def close(self):
        pass


def test_failure_while_recording_leaves_no_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("reactive_stepping.viz.video.VideoRecorder", _FailingRecorder)
    code, _, err = run_main(
        [*PUSH, "--start", "0", "--sim-time", "0.1", "--plot", "out.png", "--video", "out.mp4"],
        capsys,
    )
    assert code == 1
    assert "encoder failed on purpose" in err
    assert files_in(tmp_path) == []


def test_a_fall_is_a_result_not_an_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_main(
        [*PUSH, "--controller", "postural", "--sim-time", "2.5", "--json"], capsys
    )
    assert code == 0, err
    result = json.loads(out)
    assert result["fell"] is True
    assert result["recovered"] is False
    assert result["controller"] == "postural"


# --------------------------------------------------------------------------- real process
def test_push_json_is_one_object_with_every_key_and_the_plot_is_written(tmp_path):
    proc = run_process([*PUSH, *SHORT, "--json", "--plot", "push.png"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 1, f"stdout must be one JSON line, got {proc.stdout!r}"
    result = json.loads(lines[0])
    assert isinstance(result, dict)
    missing = SUMMARY_KEYS - set(result)
    assert not missing, f"missing keys {sorted(missing)}"
    assert result["robot"] == "paper_humanoid"
    assert result["controller"] == "stepping"
    assert result["impulse"] == pytest.approx(85.0)
    assert result["delta_v"] == pytest.approx(85.0 / 56.0, rel=1e-3)
    assert result["sim_time"] == pytest.approx(0.6, abs=2e-3)
    assert result["wall_time"] > 0 and result["real_time_factor"] > 0
    assert isinstance(result["step_lengths"], list)
    assert result["steps"] == len(result["step_lengths"])
    assert isinstance(result["fell"], bool) and isinstance(result["recovered"], bool)
    plot = tmp_path / "push.png"
    assert result["plot"] == "push.png"
    assert plot.stat().st_size > 10_000
    assert plot.read_bytes()[:8] == PNG_MAGIC
    assert files_in(tmp_path) == ["push.png"]  # no temporary left behind


def test_human_readable_output(tmp_path):
    proc = run_process(["stand", "--sim-time", "0.2"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "fell: False" in proc.stdout
    assert "controller postural" in proc.stdout
    assert files_in(tmp_path) == []


def test_video_is_written(tmp_path):
    proc = run_process([*PUSH, *SHORT, "--json", "--video", "push.mp4"], cwd=tmp_path)
    if proc.returncode == 1 and "offscreen rendering failed" in proc.stderr:
        pytest.skip(
            "offscreen OpenGL unavailable (install libosmesa6 and set MUJOCO_GL=osmesa): "
            + proc.stderr.strip().splitlines()[-1]
        )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["video"] == "push.mp4"
    video = tmp_path / "push.mp4"
    assert video.stat().st_size > 5_000
    assert video.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    assert files_in(tmp_path) == ["push.mp4"]


def test_bench_quick_json(tmp_path):
    proc = run_process(["bench", "--quick", "--json"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 1, proc.stdout
    result = json.loads(lines[0])
    for key in (
        "controller_tick_us_median",
        "controller_tick_us_p99",
        "physics_step_us_median",
        "physics_step_us_p99",
        "real_time_factor",
    ):
        assert result[key] > 0, key
    assert result["controller_tick_us_p99"] >= result["controller_tick_us_median"]
    for run in ("standing", "stepping"):
        stages = result[run]["stages_us"]
        for stage in ("dynamics", "build", "solve", "torques"):
            assert stages[stage]["median"] > 0, (run, stage)
            assert stages[stage]["p99"] >= stages[stage]["median"], (run, stage)
        assert result[run]["ticks"] > 100
        assert result[run]["physics_step_us"]["median"] > 0
    assert result["standing"]["controller"] == "postural"
    assert result["stepping"]["controller"] == "stepping"
    machine = result["machine"]
    for key in ("cpu_count", "platform", "numpy", "mujoco", "pinocchio"):
        assert machine[key], key
    assert files_in(tmp_path) == []


def test_bench_help_lists_quick(capsys):
    code, out, _ = run_main(["bench", "--help"], capsys)
    assert code == 0
    assert "--quick" in out and "--json" in out and "--repeat" in out


@pytest.mark.parametrize("value", ["0", "two", "-3"])
def test_bench_refuses_a_bad_repeat_count(capsys, value):
    code, _, err = run_main(["bench", "--quick", "--repeat", value], capsys)
    assert code != 0
    assert "--repeat must be" in err and value in err


def test_push_help_names_every_option(capsys):
    code, out, _ = run_main(["push", "--help"], capsys)
    assert code == 0
    for option in (
        "--force",
        "--duration",
        "--direction",
        "--start",
        "--body",
        "--controller",
        "--sim-time",
        "--json",
        "--plot",
        "--video",
        "--set",
        "--config",
    ):
        assert option in out, option
