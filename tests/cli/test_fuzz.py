"""Fuzz the command line and the scenario parser with seeded random bad input.

Every case starts from a valid command (or scenario file) and corrupts one to three of its values
with values known to be invalid for them: wrong types, non-finite or out-of-range numbers,
unknown names, over-long or unwritable paths, non-UTF-8 or broken TOML. Each must exit with code
2 and exactly one line on stderr, raise nothing (no traceback), simulate nothing, and leave the
output directory empty. In-process and without simulation: the whole file runs in seconds.
"""

from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any

import pytest

from reactive_stepping.cli import main as cli
from reactive_stepping.experiments import closed_loop, paper_figures

SEED = 20261217
CLI_CASES = 160
SCENARIO_CASES = 160
LONG = "a" * 300


@pytest.fixture(autouse=True)
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fuzz case that reaches the simulation is a bug of the fuzzer or of the validation."""

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a fuzz case was accepted and reached the simulation")

    monkeypatch.setattr(closed_loop, "run_scenario", refuse)
    monkeypatch.setattr(paper_figures, "run_scenario", refuse)


@pytest.fixture()
def dirs(tmp_path: Path) -> tuple[Path, Path]:
    """(inputs, outputs): inputs holds the bad files, outputs must stay empty."""
    inputs, outputs = tmp_path / "in", tmp_path / "out"
    inputs.mkdir()
    outputs.mkdir()
    (inputs / "not-utf8.toml").write_bytes(b"[stepping]\nalpha_m = 0.04 # \xff\xfe\n")
    (inputs / "broken.toml").write_text("[stepping\nalpha_m = = 1\n")
    (inputs / "bad-type.toml").write_text('[stepping]\nalpha_m = "abc"\n')
    (inputs / "bad-sign.toml").write_text("[stepping]\nalpha_m = -1.0\n")
    (inputs / "file").write_text("x")
    return inputs, outputs


def _bad_values(inputs: Path, outputs: Path) -> dict[str, list[str]]:
    """Per option, values that are invalid whatever the rest of the command."""
    numbers = ["abc", "", "nan", "inf", "-inf", "1,5", "0x1p3z", "1e400"]
    paths = [f"{outputs}/{LONG}.png", "/proc/x.png", "/nonexistent/dir/x.png", f"{outputs}"]
    return {
        "--sim-time": [*numbers, "0", "-1", "0.0001", "1e9", "601"],
        "--force": [*numbers, "-1", "1e9", "6000"],
        "--duration": [*numbers, "-0.1", "1e6"],
        "--direction": numbers,
        "--start": [*numbers, "-1", "100"],
        "--body": ["nope", "", LONG, "world"],
        "--controller": ["nope", "", "Stepping"],
        "--robot": ["nope", "", f"/tmp/{LONG}.toml", "/nonexistent.toml", str(inputs / "file")],
        "--engine": ["nope", "", "MuJoCo"],
        "--set": [
            "stepping.alpha_stance_widths=-1",
            "stepping.alpha_stance_widths=abc",
            "stepping.alpha_stance_widths=1e9",
            "stepping.alpha_stance_widths=nan",
            "nope=1",
            "stepping=1",
            "=",
            "stepping.alpha_stance_widths",
            "momentum.friction_margin=2",
            "stepping.collision_avoidance=maybe",
        ],
        "--config": [
            str(inputs / "not-utf8.toml"),
            str(inputs / "broken.toml"),
            str(inputs / "bad-type.toml"),
            str(inputs / "bad-sign.toml"),
            "/nonexistent.toml",
            f"/tmp/{LONG}/x.toml",
            str(inputs),
        ],
        "--plot": [*paths, f"{outputs}/x.jpg", f"{outputs}/.png"],
        "--video": [p.replace(".png", ".mp4") for p in paths] + [f"{outputs}/x.avi"],
        "--count": ["-1", "abc", "1.5", "100000", "nan"],
        "--seed": ["-1", "abc", "1.5"],
        "--workers": ["0", "-2", "abc"],
        "--out": [f"{outputs}/{LONG}", "/proc/x", str(inputs / "file"), "/nonexistent/dir/x"],
        "--directions": ["0", "-1", "abc"],
        "--tolerance": ["0", "-1", "nan", "abc"],
        "--mismatch": [
            "mass_scale=0",
            "mass_scale=abc",
            "mass_scale=nan",
            "friction=-1",
            "nope=1",
            "=",
            "noise_seed=1.5",
            "actuation_delay_s=1",
            "force_noise_n",
        ],
        "--band": ["0", "-1", "abc", "nan", "3"],
        "--max-normalized": ["0", "-1", "abc", "inf", "3"],
        "--only": ["nothing-matches", LONG],
    }


def _valid_commands(outputs: Path) -> dict[str, list[str]]:
    """Valid commands (never run: each case corrupts at least one of their options)."""
    return {
        "stand": ["stand", "--sim-time", "1", "--plot", f"{outputs}/a.png"],
        "push": [
            "push",
            "--force",
            "100",
            "--duration",
            "0.2",
            "--direction",
            "45",
            "--start",
            "0.5",
            "--body",
            "trunk",
            "--controller",
            "stepping",
            "--robot",
            "paper_humanoid",
            "--engine",
            "mujoco",
            "--sim-time",
            "2",
            "--set",
            "stepping.alpha_stance_widths=0.05",
            "--mismatch",
            "mass_scale=1.1",
            "--plot",
            f"{outputs}/p.png",
        ],
        "boxes": ["boxes", "--count", "1", "--seed", "1", "--sim-time", "2"],
        "campaign": [
            "campaign",
            "--count",
            "3",
            "--seed",
            "0",
            "--sim-time",
            "2",
            "--workers",
            "1",
            "--max-normalized",
            "0.4",
            "--out",
            f"{outputs}/c",
            "--quiet",
        ],
        "sensitivity": [
            "sensitivity",
            "--count",
            "1",
            "--band",
            "0.4",
            "--only",
            "swing_kp",
            "--workers",
            "1",
            "--out",
            f"{outputs}/s",
            "--quiet",
        ],
        "envelope": [
            "envelope",
            "--directions",
            "2",
            "--tolerance",
            "20",
            "--workers",
            "1",
            "--out",
            f"{outputs}/e",
            "--quiet",
        ],
    }


#: Options a command does not take are added with their bad value anyway: argparse must refuse.
def _corrupt(rng: random.Random, argv: list[str], bad: dict[str, list[str]]) -> list[str]:
    out = list(argv)
    options = [o for o in bad if o in out] or list(bad)
    for option in rng.sample(options, k=min(len(options), rng.randint(1, 3))):
        value = rng.choice(bad[option])
        if option in out:
            out[out.index(option) + 1] = value
        else:
            out += [option, value]
    return out


def _check_refused(
    argv: list[str], capsys: pytest.CaptureFixture[str], outputs: Path, case: str
) -> None:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = int(exc.code) if isinstance(exc.code, int) else -1
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, f"{case}: exit {code}, stderr {err!r}, argv {argv}"
    assert err and "\n" not in err, f"{case}: stderr not one line: {err!r}"
    assert "Traceback" not in err
    assert err.startswith("reactive-stepping"), err
    left = sorted(p.name for p in outputs.iterdir())
    assert not left, f"{case}: files left in the output directory: {left}"


def test_fuzz_command_line(dirs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    inputs, outputs = dirs
    rng = random.Random(SEED)
    bad = _bad_values(inputs, outputs)
    commands = _valid_commands(outputs)
    for i in range(CLI_CASES):
        name = rng.choice(sorted(commands))
        argv = _corrupt(rng, commands[name], bad)
        _check_refused(argv, capsys, outputs, f"cli case {i}")


# --------------------------------------------------------------------------- scenarios
def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def _scenario_text(doc: dict[str, Any]) -> str:
    lines = [f"{k} = {_toml(v)}" for k, v in doc.items() if k not in ("pushes", "boxes", "config")]
    for table in ("pushes", "boxes"):
        value = doc.get(table)
        if isinstance(value, list) and all(isinstance(v, dict) for v in value):
            for item in value:
                lines += [f"[[{table}]]", *(f"{k} = {_toml(v)}" for k, v in item.items())]
        elif value is not None:
            lines.insert(0, f"{table} = {_toml(value)}")
    config = doc.get("config")
    if isinstance(config, dict):
        lines.append("[config]")
        lines += [f"{k} = {_toml(v)}" for k, v in config.items()]
    elif config is not None:
        lines.insert(0, f"config = {_toml(config)}")
    return "\n".join(lines) + "\n"


NAN = float("nan")
WRONG_TYPES: list[Any] = ["abc", "100", True, [1.0], {"a": 1}]
SCENARIO_BAD: dict[tuple[str, ...], list[Any]] = {
    ("sim_time",): [*WRONG_TYPES, -1.0, 0.0, 0.0001, 1e9, NAN],
    ("robot",): [5, "nope", "", f"/tmp/{LONG}.toml"],
    ("controller",): [5, "nope", ""],
    ("engine",): [5, "nope"],
    ("pushes",): [3, "x", [1, 2], {"force": 1.0}],
    ("boxes",): [3, "x", [1.0]],
    ("config",): [5, "x", [1.0]],
    ("unknown",): [1, "x"],
    ("pushes", "force"): [*WRONG_TYPES, -1.0, 1e9, NAN],
    ("pushes", "duration"): [*WRONG_TYPES, -0.1, 1e6, NAN],
    ("pushes", "direction"): [*WRONG_TYPES, NAN, float("inf")],
    ("pushes", "start"): [*WRONG_TYPES, -1.0, 2.0, 100.0],
    ("pushes", "body"): [5, "", "nope", True],
    ("pushes", "color"): [1.0],
    ("boxes", "mass"): [*WRONG_TYPES, -1.0, 0.0, 1000.0],
    ("boxes", "speed"): [*WRONG_TYPES, -1.0, 1e6],
    ("boxes", "start"): [-1.0, 5.0],
    ("boxes", "body"): [5, "nope"],
    ("config", "stepping.alpha_stance_widths"): ["abc", -1.0, 1e9, True, NAN],
    ("config", "nope"): [1.0],
    ("config", "stepping.nope"): [1.0],
}


def _valid_scenario() -> dict[str, Any]:
    return {
        "sim_time": 1.0,
        "robot": "paper_humanoid",
        "controller": "stepping",
        "engine": "mujoco",
        "pushes": [
            {"force": 100.0, "duration": 0.1, "direction": 0.0, "start": 0.5, "body": "trunk"}
        ],
        "boxes": [{"mass": 3.0, "speed": 5.0, "start": 0.6, "body": "trunk"}],
        "config": {"stepping.alpha_stance_widths": 0.05},
    }


def _corrupt_scenario(rng: random.Random) -> bytes:
    doc = _valid_scenario()
    for path in rng.sample(sorted(SCENARIO_BAD), k=rng.randint(1, 2)):
        value = rng.choice(SCENARIO_BAD[path])
        if len(path) == 1:
            doc[path[0]] = value
        else:
            table = doc.get(path[0])
            if isinstance(table, list) and table and isinstance(table[0], dict):
                table[0][path[1]] = value
            elif isinstance(table, dict):
                table[path[1]] = value
            else:  # the table itself was corrupted already: the file is bad anyway
                continue
    text = _scenario_text(doc).encode()
    mangle = rng.random()
    if mangle < 0.1:  # a stray non-UTF-8 byte
        at = rng.randrange(len(text))
        text = text[:at] + b"\xff" + text[at:]
    elif mangle < 0.2:  # broken TOML
        text += b"\n[[[ = \n"
    return text


def test_fuzz_scenario_files(dirs: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    inputs, outputs = dirs
    rng = random.Random(SEED + 1)
    for i in range(SCENARIO_CASES):
        path = inputs / f"case{i}.toml"
        path.write_bytes(_corrupt_scenario(rng))
        argv = ["run", str(path), "--plot", f"{outputs}/run.png"]
        _check_refused(argv, capsys, outputs, f"scenario case {i} ({path.read_bytes()[:300]!r})")


def test_the_fuzzers_base_inputs_are_valid(dirs: tuple[Path, Path]) -> None:
    """The uncorrupted commands and scenario parse and validate (so each case's refusal comes
    from its corruption)."""
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    from reactive_stepping.experiments.scenario import scenario_from_dict

    _, outputs = dirs
    for name in ("stand", "push", "boxes"):
        args = cli.build_parser().parse_args(_valid_commands(outputs)[name])
        cli._scenario(args)
    scenario = scenario_from_dict(tomllib.loads(_scenario_text(_valid_scenario())))
    assert len(scenario.pushes) == 1 and len(scenario.boxes) == 1
