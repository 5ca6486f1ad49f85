"""Plots of a run: CoM, CoP and desired-CoP traces, seen from the top and against time, and the
trunk and pelvis tilt against time (with the recovery criterion's bound)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from ..control.behaviors.stepping import Phase
from ..experiments.closed_loop import RunOutcome
from ..experiments.metrics import UPRIGHT_MAX_TILT_DEG, last_disturbance_end_s, recovery

PHASE_COLOURS = {
    Phase.PREPARATORY: "#fde0a0",
    Phase.LIFTING: "#bde0fe",
    Phase.LANDING: "#caffbf",
}


def _sole_outline(
    position: np.ndarray, rotation: np.ndarray, half: tuple[float, float]
) -> np.ndarray:
    a, b = half
    corners = np.array([[a, b, 0], [-a, b, 0], [-a, -b, 0], [a, -b, 0]])
    return (position + corners @ rotation.T)[:, :2]


def draw_sole_snapshots(
    ax: plt.Axes,
    outcome: RunOutcome,
    edge: Callable[[str, bool], tuple[str, float]] = lambda foot, first: (
        "0.3" if first else "0.6",
        1.0,
    ),
) -> None:
    """Every sole's outline at the start, at every touchdown and at the end of the run;
    ``edge(foot, first)`` gives the outline's colour and line width."""
    log = outcome.log
    snapshots = [0, *[i for i, r in enumerate(log.records) if r.touchdown], len(log.records) - 1]
    for k, i in enumerate(snapshots):
        record = log.records[i]
        for name, pos in record.foot_positions_m.items():
            outline = _sole_outline(
                pos, record.foot_rotations[name], outcome.sole_half_sizes_m[name]
            )
            colour, width = edge(name, k == 0)
            ax.add_patch(Polygon(outline, closed=True, fill=False, ec=colour, lw=width))


def _phase_spans(ax: plt.Axes, times: np.ndarray, phases: list[Phase]) -> None:
    start = 0
    for i in range(1, len(phases) + 1):
        if i == len(phases) or phases[i] is not phases[start]:
            colour = PHASE_COLOURS.get(phases[start])
            if colour:
                ax.axvspan(times[start], times[i - 1], color=colour, alpha=0.6, lw=0)
            start = i


def _tilt_axes(ax: plt.Axes, outcome: RunOutcome, times: np.ndarray, phases: list[Phase]) -> None:
    """Trunk and pelvis tilt (deg) against time, the upright bound, the disturbance's end and,
    if the robot recovered, when it settled."""
    log = outcome.log
    _phase_spans(ax, times, phases)
    ax.plot(times, np.degrees(log.trunk_tilt_rad), "-", color="tab:brown", label="trunk tilt")
    ax.plot(times, np.degrees(log.pelvis_tilt_rad), "-", color="tab:cyan", label="pelvis tilt")
    ax.axhline(UPRIGHT_MAX_TILT_DEG, color="k", ls="--", lw=0.8, label="upright bound")
    end = last_disturbance_end_s(outcome)
    if outcome.scenario.pushes or outcome.scenario.boxes:
        ax.axvline(end, color="tab:red", ls=":", lw=1, label="disturbance ends")
    result = recovery(outcome)
    if result.settle_time_s is not None:
        ax.axvline(end + result.settle_time_s, color="tab:green", ls="-.", lw=1, label="settled")
    verdict = "recovered" if result.recovered else "not recovered"
    ax.set_title(f"tilt from upright (angle of the body's z axis to the world's): {verdict}")
    ax.set_ylabel("tilt (deg)")
    ax.set_xlabel("time (s)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def plot_run(outcome: RunOutcome, path: str | Path, title: str = "") -> None:
    """Write the top view and the time traces of ``outcome`` to a PNG at ``path``."""
    fig = run_figure(outcome, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_figure(outcome: RunOutcome, title: str = "") -> plt.Figure:
    """The figure :func:`plot_run` writes: the top view; x, y and the tilts against time."""
    log = outcome.log
    times = np.asarray(log.time_s)
    com = log.record_array("com_position_m")
    cop = log.record_array("cop_m")
    trigger = log.record_array("trigger_cop_m")
    target = log.record_array("target_cop_m")
    swing_target = log.record_array("swing_target_m")
    phases = [r.phase for r in log.records]

    fig = plt.figure(figsize=(12, 10), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1.4])
    top = fig.add_subplot(grid[:, 0])
    ax_x = fig.add_subplot(grid[0, 1])
    ax_y = fig.add_subplot(grid[1, 1], sharex=ax_x)
    ax_tilt = fig.add_subplot(grid[2, 1], sharex=ax_x)

    draw_sole_snapshots(top, outcome)
    top.plot(com[:, 0], com[:, 1], "r-", lw=2, label="CoM")
    top.plot(cop[:, 0], cop[:, 1], "b-", lw=0.8, alpha=0.7, label="CoP (admissible)")
    top.plot(
        trigger[:, 0], trigger[:, 1], "--", color="orange", lw=0.8, label="trigger desired CoP"
    )
    top.plot(target[:, 0], target[:, 1], ":", color="purple", lw=0.8, label="target desired CoP")
    if np.any(np.isfinite(swing_target[:, 0])):
        top.plot(
            swing_target[:, 0],
            swing_target[:, 1],
            ".",
            color="green",
            ms=1,
            label="swing target s_proj",
        )
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view")
    top.legend(loc="best", fontsize=8)
    top.grid(True, alpha=0.3)

    for ax, axis, name in ((ax_x, 0, "x"), (ax_y, 1, "y")):
        _phase_spans(ax, times, phases)
        ax.plot(times, com[:, axis], "r-", label="CoM")
        ax.plot(times, cop[:, axis], "b-", lw=0.8, label="CoP")
        ax.plot(times, trigger[:, axis], "--", color="orange", lw=0.8, label="trigger desired CoP")
        ax.plot(times, target[:, axis], ":", color="purple", lw=0.8, label="target desired CoP")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
    _tilt_axes(ax_tilt, outcome, times, phases)
    ax_x.legend(loc="best", fontsize=8)
    ax_x.set_title("against time (shading: preparatory / lifting / landing)")
    if title:
        fig.suptitle(title)
    return fig
