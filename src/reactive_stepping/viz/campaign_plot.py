"""The campaign's figure (from its JSON result): recovery rate against the normalised Δv
(Δv over the LIP one-step bound for the push's duration and direction), one panel by push
direction sector and one by push-duration band, each point labelled with its run count; box
volleys as a bar of their own."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _band_centres(labels: list[str]) -> list[float]:
    centres = []
    for label in labels:
        if label.startswith(">="):
            lo = float(label[2:])
            centres.append(lo + 0.1)
        else:
            lo, hi = (float(x) for x in label.split("-"))
            centres.append(0.5 * (lo + hi))
    return centres


def _panel(ax: Any, table: dict[str, dict[str, Any]], title: str) -> None:
    bands = list(table)
    x = _band_centres(bands)
    groups = list(next(iter(table.values())))
    for group in groups:
        xs, ys, ns = [], [], []
        for xi, band in zip(x, bands, strict=True):
            cell = table[band][group]
            if cell["runs"]:
                xs.append(xi)
                ys.append(cell["rate"])
                ns.append(cell["runs"])
        if not xs:
            continue
        (line,) = ax.plot(xs, ys, "o-", label=group)
        for xi, yi, n in zip(xs, ys, ns, strict=True):
            ax.annotate(
                str(n),
                (xi, yi),
                textcoords="offset points",
                xytext=(3, 4),
                fontsize=7,
                color=line.get_color(),
            )
    ax.set_xticks(x, bands, rotation=30)
    ax.set_ylim(-0.05, 1.08)
    ax.set_xlabel("normalised Δv (Δv / LIP one-step bound)")
    ax.set_ylabel("recovered fraction")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")


def plot_campaign(result: dict[str, Any], path: str | Path) -> None:
    """Write the campaign figure of a :func:`~..experiments.campaign.campaign` result."""
    tables = result["tables"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), gridspec_kw={"width_ratios": [3, 3, 1]})
    _panel(axes[0], tables["by_band_sector"], "by push direction (90° sectors)")
    _panel(axes[1], tables["by_band_duration"], "by push duration")
    kinds = tables["by_kind"]
    names = [k for k in kinds if kinds[k]["runs"]]
    rates = [kinds[k]["rate"] for k in names]
    axes[2].bar(np.arange(len(names)), rates, color="0.6")
    for i, k in enumerate(names):
        axes[2].annotate(f"{kinds[k]['recovered']}/{kinds[k]['runs']}", (i, rates[i]), ha="center")
    axes[2].set_xticks(np.arange(len(names)), names)
    axes[2].set_ylim(0.0, 1.12)
    axes[2].set_title("by kind")
    fig.suptitle(
        f"campaign: {result['count']} runs, seed {result['seed']}, {result['robot']}, "
        f"{result['controller']} ({result['engine']}); errors {result['errors']}"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
