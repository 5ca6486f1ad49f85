"""The run plot (``--plot``): its tilt panel shows the trunk and pelvis tilt of the run."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import UPRIGHT_MAX_TILT_DEG
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.viz.plots import plot_run, run_figure


def test_the_plot_shows_trunk_and_pelvis_tilt_over_time(tmp_path: Path) -> None:
    push = Push(60.0, 0.3, 0.0, start_s=0.1)
    outcome = run_scenario(Scenario(controller="postural", sim_time_s=0.8, pushes=(push,)))
    fig = run_figure(outcome, title="tilt")
    try:
        lines = {line.get_label(): line for ax in fig.axes for line in ax.get_lines()}
        times = np.asarray(outcome.log.time_s)
        for label, trace in (
            ("trunk tilt", outcome.log.trunk_tilt_rad),
            ("pelvis tilt", outcome.log.pelvis_tilt_rad),
        ):
            x, y = lines[label].get_data()
            assert np.array_equal(np.asarray(x), times)
            assert np.allclose(np.asarray(y), np.degrees(trace))
        bound = lines["upright bound"].get_ydata()
        assert np.allclose(np.asarray(bound, dtype=float), UPRIGHT_MAX_TILT_DEG)
        assert np.asarray(lines["disturbance ends"].get_xdata(), dtype=float)[0] == push.end_s
    finally:
        plt.close(fig)
    path = tmp_path / "run.png"
    plot_run(outcome, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
