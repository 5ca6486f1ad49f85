"""Plots of a run: CoM, CoP and desired-CoP traces, seen from the top and against time."""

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


def plot_run(outcome: RunOutcome, path: str | Path, title: str = "") -> None:
    """Write the top view and the time traces of ``outcome`` to a PNG at ``path``."""
    log = outcome.log
    times = np.asarray(log.time_s)
    com = log.record_array("com_position_m")
    cop = log.record_array("cop_m")
    trigger = log.record_array("trigger_cop_m")
    target = log.record_array("target_cop_m")
    swing_target = log.record_array("swing_target_m")
    phases = [r.phase for r in log.records]

    fig = plt.figure(figsize=(12, 8), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.4])
    top = fig.add_subplot(grid[:, 0])
    ax_x = fig.add_subplot(grid[0, 1])
    ax_y = fig.add_subplot(grid[1, 1], sharex=ax_x)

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
    ax_y.set_xlabel("time (s)")
    ax_x.legend(loc="best", fontsize=8)
    ax_x.set_title("against time (shading: preparatory / lifting / landing)")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
