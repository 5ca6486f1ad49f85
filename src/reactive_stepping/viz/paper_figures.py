"""Plots of the paper's experiments (Figs. 9-12) from :class:`FigureResult` run sets."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..experiments.closed_loop import RunOutcome
from ..experiments.paper_figures import FigureResult
from .plots import draw_sole_snapshots


def _top_view(ax: plt.Axes, outcome: RunOutcome, title: str) -> None:
    """Soles at the start, at every touchdown and at the end; the CoM path in red."""
    com = outcome.log.record_array("com_position_m")
    draw_sole_snapshots(
        ax,
        outcome,
        lambda foot, first: (
            "tab:blue" if foot.startswith("left") else "tab:green",
            1.4 if first else 0.9,
        ),
    )
    ax.plot(com[:, 0], com[:, 1], "r-", lw=2, label="CoM")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)


def _verdict(result: dict) -> str:
    """Recovered (upright again, with its settle time), survived (on its feet, not upright:
    with its final trunk tilt), fell, or neither (still moving at the end)."""
    if result["recovered"]:
        state = f"recovered (settled {result['settle_time_s']:.2f} s after the disturbance)"
    elif result["fell"]:
        state = "fell"
    elif result["survived"]:
        state = f"survived, not upright (trunk {result['final_trunk_tilt_deg']:.0f}°)"
    else:
        state = "not settled"
    return f"{state}, {result['steps']} steps, swing-leg contacts {result['swing_collisions']}"


def plot_figure(result: FigureResult, path: str | Path) -> None:
    """Write the PNG of ``result``'s figure to ``path``."""
    number = result.spec.number
    if number == 9:
        fig = _figure9(result)
    elif number == 10:
        fig = _figure10(result)
    elif number == 11:
        fig = _figure11(result)
    else:
        fig = _figure12(result)
    fig.suptitle(f"Fig. {number}: {result.spec.title}")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figure9(result: FigureResult) -> plt.Figure:
    fig, (ax, top) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    forces = [s["pushes"][0]["force"] for s in result.summaries]
    first = [s["step_lengths"][0] if s["step_lengths"] else np.nan for s in result.summaries]
    for force, length, s in zip(forces, first, result.summaries, strict=True):
        ok = s["recovered"]
        ax.plot(force, length, "o", ms=8, color="tab:red", mfc="tab:red" if ok else "white")
        ax.annotate(f"{s['steps']}", (force, length), textcoords="offset points", xytext=(6, -4))
    ax.plot(forces, first, "-", color="tab:red", lw=1, alpha=0.6)
    ax.set_xlabel("forward push force (N), 0.5 s")
    ax.set_ylabel("first step length (m)")
    ax.set_title("first step length (filled: recovered, hollow: not; label: steps taken)")
    ax.grid(True, alpha=0.3)
    outcome, summary = result.outcomes[-1], result.summaries[-1]
    _top_view(top, outcome, f"{summary['label']}: {_verdict(summary)}")
    return fig


def _figure10(result: FigureResult) -> plt.Figure:
    fig, axes = plt.subplots(2, 2, figsize=(11, 10), constrained_layout=True)
    for ax, outcome, summary in zip(axes.ravel(), result.outcomes, result.summaries, strict=True):
        _top_view(ax, outcome, f"{summary['label']}\n{_verdict(summary)}")
        times = [t for t, _ in outcome.log.leg_collisions]
        if times:
            com = outcome.log.record_array("com_position_m")
            first = int(np.searchsorted(outcome.log.time_s, times[0]))
            ax.plot(*com[min(first, len(com) - 1), :2], "kx", ms=10, label="first leg contact")
            ax.legend(loc="best", fontsize=8)
    return fig


def _figure11(result: FigureResult) -> plt.Figure:
    outcome, summary = result.outcomes[0], result.summaries[0]
    fig, (top, ax) = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    _top_view(top, outcome, _verdict(summary))
    for box in outcome.scenario.boxes:
        angle = np.radians(box.direction_deg)
        direction = np.array([np.cos(angle), np.sin(angle)])
        top.annotate(
            "",
            xy=0.15 * direction,
            xytext=0.45 * direction,
            arrowprops={"arrowstyle": "->", "color": "tab:orange"},
        )
    times = np.asarray(outcome.log.time_s)
    velocity = outcome.log.record_array("com_velocity_mps")
    ax.plot(times, np.linalg.norm(velocity[:, :2], axis=1), "r-", label="horizontal CoM speed")
    for box in outcome.scenario.boxes:
        ax.axvline(box.start_s, color="tab:orange", lw=0.8, alpha=0.7)
    for i, record in enumerate(outcome.log.records):
        if record.touchdown:
            ax.plot(times[i], 0.0, "k^", ms=6)
    ax.set_xlabel("time (s)  (orange: box thrown; ▲: touchdown)")
    ax.set_ylabel("m/s")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def swing_paths(outcome: RunOutcome) -> list[tuple[str, np.ndarray]]:
    """Per step, (swing foot, its sole-centre positions (n, 3)) from lift-off to touchdown."""
    paths: list[tuple[str, np.ndarray]] = []
    current: list[np.ndarray] = []
    foot: str | None = None
    for record in outcome.log.records:
        swinging = record.swing_foot if record.phase.value in ("lifting", "landing") else None
        if swinging is not None and swinging == foot:
            current.append(record.foot_positions_m[swinging])
        else:
            if foot is not None and current:
                paths.append((foot, np.array(current)))
            foot, current = swinging, []
            if swinging is not None:
                current.append(record.foot_positions_m[swinging])
    if foot is not None and current:
        paths.append((foot, np.array(current)))
    return paths


def _figure12(result: FigureResult) -> plt.Figure:
    outcome, summary = result.outcomes[0], result.summaries[0]
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    _top_view(top, outcome, f"(a) CoM seen from the top; {_verdict(summary)}")
    for k, (foot, path) in enumerate(swing_paths(outcome)):
        side.plot(path[:, 0], path[:, 2], "-", lw=1.8, label=f"step {k + 1} ({foot})")
    side.set_xlabel("x (m)")
    side.set_ylabel("sole height z (m)")
    side.set_title("(b) swing-foot trajectories in the sagittal plane", fontsize=9)
    side.grid(True, alpha=0.3)
    if side.lines:
        side.legend(loc="best", fontsize=8)
    return fig
