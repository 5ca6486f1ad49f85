"""SIGTERM while the outputs are being finalised: handled as SIGINT (exit 130), and no
temporary (``.x-XXXX.png``, ``.campaign.png.tmp.png``, ...) or partial file is left behind."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

import pytest

from reactive_stepping.cli import main as cli


def _terminate_while_writing(path: Any) -> None:
    Path(path).write_bytes(b"\x89PNG partial")
    os.kill(os.getpid(), signal.SIGTERM)


def test_sigterm_while_plotting_a_run_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from reactive_stepping.viz import plots

    monkeypatch.setattr(
        plots, "plot_run", lambda outcome, path, title="": _terminate_while_writing(path)
    )
    before = signal.getsignal(signal.SIGTERM)
    code = cli.main(["stand", "--sim-time", "0.05", "--plot", str(tmp_path / "x.png")])
    assert code == cli.EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == []
    assert signal.getsignal(signal.SIGTERM) == before  # main put the old handler back


def test_sigterm_while_finalising_a_campaign_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from reactive_stepping.experiments import campaign as cmp
    from reactive_stepping.viz import campaign_plot

    def fake_job(job: Any) -> dict[str, Any]:
        return {"error": "RuntimeError: not simulated", "_cached": False}

    monkeypatch.setattr(cmp, "simulate_job", fake_job)
    monkeypatch.setattr(
        campaign_plot, "plot_campaign", lambda result, path: _terminate_while_writing(path)
    )
    out = tmp_path / "c"
    argv = ["campaign", "--count", "2", "--sim-time", "1.5", "--workers", "1", "--quiet"]
    code = cli.main([*argv, "--out", str(out)])
    assert code == cli.EXIT_INTERRUPTED
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == []
