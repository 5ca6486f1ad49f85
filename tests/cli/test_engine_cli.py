"""``--engine mujoco|bullet`` on the commands that simulate; ``engine`` in scenario files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reactive_stepping.cli.main import build_parser, main
from reactive_stepping.errors import UnknownNameError
from reactive_stepping.experiments.envelope import SweepSettings, scenario_key
from reactive_stepping.experiments.scenario import Scenario, scenario_from_dict
from reactive_stepping.sim.disturbances import Push

SIMULATING = (
    ["stand"],
    ["push", "--force", "10", "--duration", "0.1", "--direction", "0"],
    ["run", "x.toml"],
    ["boxes"],
    ["figure", "9"],
    ["envelope", "--out", "d"],
    ["timing-sweep", "--out", "d"],
    ["bench"],
)


@pytest.mark.parametrize("command", SIMULATING, ids=lambda c: c[0])
def test_every_simulating_command_takes_an_engine(command: list[str]) -> None:
    parser = build_parser()
    assert parser.parse_args([*command, "--engine", "bullet"]).engine == "bullet"
    default = parser.parse_args(command).engine
    assert default == (None if command[0] == "run" else "mujoco")


def test_a_bad_engine_exits_2_naming_the_allowed_ones(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["stand", "--engine", "ode"])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert "unknown engine 'ode'" in error and "mujoco" in error and "bullet" in error


def test_stand_in_bullet_names_the_engine(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stand", "--engine", "bullet", "--sim-time", "0.05", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["engine"] == "bullet" and result["fell"] is False


def test_scenario_files_choose_the_engine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text('controller = "postural"\nsim_time = 0.05\nengine = "bullet"\n')
    assert main(["run", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["engine"] == "bullet"
    assert main(["run", str(path), "--engine", "mujoco", "--json"]) == 0  # the option wins
    assert json.loads(capsys.readouterr().out)["engine"] == "mujoco"
    path.write_text('sim_time = 0.05\nengine = "ode"\n')
    assert main(["run", str(path)]) == 2
    assert "unknown engine 'ode'" in capsys.readouterr().err
    with pytest.raises(UnknownNameError, match="engine"):
        scenario_from_dict({"engine": "physx"})
    assert scenario_from_dict({}).engine == "mujoco"


def test_videos_need_mujoco(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "v.mp4"
    assert main(["stand", "--engine", "bullet", "--sim-time", "0.05", "--video", str(video)]) == 2
    assert "--video needs --engine mujoco" in capsys.readouterr().err
    assert main(["figure", "9", "--engine", "bullet", "--out", str(tmp_path / "f")]) == 2
    assert "--no-video" in capsys.readouterr().err
    assert not video.exists() and not (tmp_path / "f").exists()


def test_sweep_cache_keys_name_a_non_default_engine() -> None:
    push = (Push(50.0, 0.5, 0.0),)
    mujoco = Scenario(pushes=push)
    bullet = Scenario(pushes=push, engine="bullet")
    assert scenario_key(mujoco) != scenario_key(bullet)
    settings = SweepSettings(engine="bullet")
    settings.validate()
    assert settings.scenario("stepping", push).engine == "bullet"
    with pytest.raises(UnknownNameError):
        SweepSettings(engine="ode").validate()
