"""The sensitivity study's figure (from its JSON result): the recovery rate of each variation,
a row per parameter with its ×0.8 and ×1.2 runs side by side, then the model mismatches, beside
the defaults' rate and the 95 % the study asks of the band."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

#: The recovery rate each variation must keep (issue 15's acceptance for the ≤ 0.4 band).
TARGET_RATE = 0.95


def plot_sensitivity(result: dict[str, Any], path: str | Path) -> None:
    """Write the figure to ``path`` (PNG)."""
    rows = result["variations"]
    defaults = next(r for r in rows if r["label"] == "defaults")
    parameters: list[str] = []
    for row in rows:
        if row["parameter"] is not None and row["parameter"] not in parameters:
            parameters.append(row["parameter"])
    mismatches = [r for r in rows if r["parameter"] is None and r["label"] != "defaults"]
    labels = parameters + [r["label"] for r in mismatches]
    fig, ax = plt.subplots(figsize=(8.0, 0.28 * len(labels) + 1.6))
    y = {label: len(labels) - 1 - i for i, label in enumerate(labels)}
    markers = {0.8: ("<", "tab:blue", "× 0.8"), 1.2: (">", "tab:red", "× 1.2")}
    shown: set[float] = set()
    for row in rows:
        if row["parameter"] is None:
            continue
        marker, color, name = markers[row["factor"]]
        offset = -0.15 if row["factor"] < 1.0 else 0.15
        ax.plot(
            row["rate"],
            y[row["parameter"]] + offset,
            marker,
            color=color,
            label=None if row["factor"] in shown else name,
        )
        shown.add(row["factor"])
    for i, row in enumerate(mismatches):
        ax.plot(
            row["rate"], y[row["label"]], "s", color="tab:green", label=None if i else "mismatch"
        )
    ax.axvline(defaults["rate"], color="k", lw=1, label=f"defaults ({defaults['rate']:.0%})")
    ax.axvline(TARGET_RATE, color="k", lw=1, ls="--", label=f"{TARGET_RATE:.0%}")
    ax.set_yticks(list(y.values()), list(y.keys()), fontsize=7)
    ax.set_xlim(min(0.5, min(r["rate"] for r in rows) - 0.05), 1.02)
    ax.set_xlabel(
        f"recovered fraction of {result['count']} runs of normalised Δv ≤ "
        f"{result['band_max_normalized']:g} (seed {result['seed']})"
    )
    ax.set_title(f"Sensitivity: each parameter ±20 %, and model mismatch ({result['robot']})")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
