"""Draw several envelope results (e.g. the same sweep in MuJoCo and in Bullet) on one polar plot.

    .venv/bin/python scripts/compare_envelopes.py DIR_A/envelope.json DIR_B/envelope.json \\
        --out docs/envelope/engines.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from reactive_stepping.viz.envelope_plot import plot_envelopes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="+", type=Path, help="envelope.json files")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = parser.parse_args()
    plot_envelopes([json.loads(p.read_text(encoding="utf-8")) for p in args.results], args.out)


if __name__ == "__main__":
    main()
