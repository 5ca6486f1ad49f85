"""Figures of the push-recovery envelope and the timing sweep (from their JSON results).

- :func:`plot_envelope`: polar plot, angle = push direction (0° forward at the top, 90° left
  to the left: a top view of the robot), radius = the largest recovered Δv = F·T/m (m/s) per
  controller, with the LIP capturability bounds (no step, one step, unlimited steps) and the
  paper's two pushes (170 N forward and 120 N diagonal, × 0.5 s) at the Δv they gave its 56 kg
  robot (for another robot: the paper's yardstick, not the same force).
- :func:`plot_timing`: per controller a success heatmap over push force × push start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

_BOUNDS = (
    ("no_step", "LIP bound, no step", ":"),
    ("one_step", "LIP bound, one step", "--"),
    ("n_steps", "LIP bound, unlimited steps", "-."),
)


def _closed(angles_deg: list[float], radii: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Angles (rad) and radii with the first point repeated at the end (a closed curve)."""
    a = np.radians(np.asarray([*angles_deg, angles_deg[0]], dtype=float))
    return a, np.asarray([*radii, radii[0]], dtype=float)


def plot_envelope(result: dict[str, Any], path: str | Path) -> None:
    """Write the envelope figure of an :func:`~..experiments.envelope.envelope` result."""
    plot_envelopes([result], path)


def plot_envelopes(results: list[dict[str, Any]], path: str | Path) -> None:
    """Write one polar figure of several envelope results of the same robot and push (e.g. the
    same sweep in MuJoCo and in Bullet): each controller's curve labelled with its engine when
    the results come from more than one engine, solid for the first result, dashed after."""
    if not results:
        raise ValueError("no envelope results to plot")
    result = results[0]
    engines = [r.get("engine", "mujoco") for r in results]
    several = len(set(engines)) > 1
    fig = plt.figure(figsize=(7.5, 7.0))
    ax: Any = fig.add_subplot(projection="polar")  # a PolarAxes
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)  # counter-clockwise: 90° (left) to the left
    curve = result["bound"]["curve"]
    angles = [c["direction_deg"] for c in curve]
    for key, label, style in _BOUNDS:
        a, r = _closed(angles, [c[key] for c in curve])
        ax.plot(a, r, style, color="0.35", linewidth=1.2, label=label)
    for index, (one, engine) in enumerate(zip(results, engines, strict=True)):
        for controller in one["controllers"]:
            rows = one["results"][controller]
            a, r = _closed([x["direction_deg"] for x in rows], [x["delta_v_mps"] for x in rows])
            label = f"{controller} ({engine})" if several else controller
            style = "o-" if index == 0 else "s--"
            ax.plot(a, r, style, markersize=4, linewidth=1.8, label=label)
            holes = [x for x in rows if x["holes_n"]]
            if holes:
                ax.plot(
                    np.radians([x["direction_deg"] for x in holes]),
                    [x["delta_v_mps"] for x in holes],
                    "x",
                    color="red",
                    markersize=9,
                    label=f"{label}: hole below max",
                )
    for point in result["paper_points"]:
        ax.plot(
            np.radians(point["direction_deg"]),
            point["delta_v_mps"],
            "*",
            color="black",
            markersize=13,
        )
        ax.annotate(
            f"paper {point['force_n']:g} N × {point['duration_s']:g} s "
            f"({point['delta_v_mps']:.2f} m/s)",
            (np.radians(point["direction_deg"]), point["delta_v_mps"]),
            textcoords="offset points",
            xytext=(6, 6),
            fontsize=8,
        )
    push = result["push"]
    bound = result["bound"]
    where = f" ({', '.join(dict.fromkeys(engines))})"
    ax.set_title(
        f"{result['robot']}{where}: largest recovered Δv (m/s), {push['duration_s']:g} s push on "
        f"{push['body']}\nLIP: z₀ = {bound['com_height_m']:.3f} m, "
        f"l_max = {bound['max_step_length_m']:g} m, Δt_s = {bound['step_time_s']:g} s",
        fontsize=10,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(-0.12, -0.07), ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def plot_timing(result: dict[str, Any], path: str | Path) -> None:
    """Write the timing-sweep heatmaps of a :func:`~..experiments.envelope.timing_sweep` result.

    Cells: green recovered, red not, grey not run (the trigger push produced no such phase).
    """
    controllers = result["controllers"]
    forces = result["forces_n"]
    starts = result["starts"]
    fig, axes = plt.subplots(
        len(controllers),
        1,
        figsize=(max(7.5, 3.0 + 0.6 * len(forces)), 1.0 + 2.0 * len(controllers)),
    )
    axes = np.atleast_1d(axes)
    cmap = ListedColormap(["#d9534f", "#5cb85c", "#cccccc"])
    for ax, controller in zip(axes, controllers, strict=True):
        grid = np.array(
            [
                [2 if ok is None else int(ok) for ok in result["success"][controller][label]]
                for label in starts
            ]
        )
        ax.imshow(grid, cmap=cmap, vmin=0, vmax=2, aspect="auto")
        ax.set_xticks(range(len(forces)), [f"{f:g}" for f in forces])
        times = result["start_times_s"][controller]
        ax.set_yticks(
            range(len(starts)),
            [
                f"{label} ({times[label]:.3f} s)" if times[label] is not None else f"{label} (-)"
                for label in starts
            ],
        )
        for i, label in enumerate(starts):
            for j in range(len(forces)):
                n = result["steps"][controller][label][j]
                if n is not None:
                    ax.text(j, i, str(n), ha="center", va="center", fontsize=8)
        ax.set_title(f"{controller}: recovered (green) by push force × start; numbers: steps")
        ax.set_xlabel("push force (N)")
    trigger = result["trigger_push"]
    fig.suptitle(
        f"{result['robot']}, pushes toward {result['direction_deg']:g}°, "
        f"{result['push']['duration_s']:g} s; trigger push {trigger['force_n']:g} N at "
        f"{trigger['start_s']:g} s (preparatory/lifting rows)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
