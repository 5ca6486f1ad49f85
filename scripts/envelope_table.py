"""Table several envelope results side by side, one row per direction: per result (robot and
engine), each controller's largest recovered force, its Δv and, for stepping, Δv over that
robot's one-step LIP bound (DESIGN §5) — the README's robots × directions table.

    .venv/bin/python scripts/envelope_table.py DIR_A/envelope.json DIR_B/envelope.json ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _cell(result: dict[str, Any], with_ratio: bool) -> str:
    force, delta_v = result["max_force_n"], result["delta_v_mps"]
    if force is None:
        return "–"
    text = f"{force:g} N, {delta_v:.2f} m/s"
    if with_ratio:
        text += f" ({result['ratio_to_bound']['one_step']:.2f})"
    return text + (" (capped)" if result.get("capped") else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="+", type=Path, help="envelope.json files")
    args = parser.parse_args()
    sweeps = [json.loads(p.read_text(encoding="utf-8")) for p in args.results]
    columns = [
        (sweep, controller)
        for sweep in sweeps
        for controller in sweep["controllers"]
        if controller in sweep["results"]
    ]
    header = [f"{s['robot']}, {s['engine']}, {c}" for s, c in columns]
    print("| direction | " + " | ".join(header) + " |")
    print("|---" * (len(header) + 1) + "|")
    for k, direction in enumerate(sweeps[0]["directions_deg"]):
        cells = [_cell(s["results"][c][k], c != "postural") for s, c in columns]
        print(f"| {direction:g}° | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
