"""``reactive-stepping figure N``: outputs written whole, bad input refused by name."""

from __future__ import annotations

import json
import os

import pytest

from reactive_stepping.cli import main as cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 1
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_figure_command_writes_png_and_json(tmp_path, capsys):
    code = cli.main(["figure", "12", "--no-video", "--sim-time", "0.55", "--out", str(tmp_path)])
    assert code == 0
    assert (tmp_path / "fig12.png").read_bytes()[:8] == PNG_MAGIC
    data = json.loads((tmp_path / "fig12.json").read_text())
    assert data["figure"] == 12 and data["runs"][0]["label"] == "170 N"
    assert sorted(os.listdir(tmp_path)) == ["fig12.json", "fig12.png"]  # no temporaries left
    assert "fig12.png" in capsys.readouterr().out


def test_figure_command_rejects_bad_input(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run_main(["figure", "12", "--no-video", "--out", str(blocker)], capsys)
    assert code == 2 and "not a directory" in err
    code, _, err = run_main(["figure", "13"], capsys)
    assert code == 2 and "13" in err
    code, _, err = run_main(["figure", "9", "--workers", "0"], capsys)
    assert code == 2 and "--workers" in err
    code, _, err = run_main(["figure", "9", "--set", "stepping.nope=1"], capsys)
    assert code == 2 and "nope" in err
    code, _, err = run_main(["figure", "12", "--sim-time", "0.2", "--out", str(tmp_path)], capsys)
    assert code == 2 and "after the end of the run" in err  # the push would start at 0.5 s
    assert blocker.read_text() == "x"


def test_figure_json_is_one_object_on_stdout(tmp_path, capsys):
    argv = ["figure", "12", "--no-video", "--sim-time", "0.55", "--out", str(tmp_path), "--json"]
    code, out, _ = run_main(argv, capsys)
    assert code == 0
    data = json.loads(out)
    assert data["figure"] == 12 and data["png"].endswith("fig12.png")
    assert data["runs"][0]["steps"] == 0  # 0.55 s: the push (from 0.5 s) has just started
