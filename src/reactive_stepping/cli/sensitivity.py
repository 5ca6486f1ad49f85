"""``reactive-stepping sensitivity``: the campaign's recovery with every stepping parameter and
gain moved ±20 % and under model mismatch (issue 15, item 3;
:mod:`reactive_stepping.experiments.sensitivity`).

Writes DIR/sensitivity.json and DIR/sensitivity.png and prints the table; every run is cached in
DIR/runs/ (an interrupted study resumes). Bad input: one line, exit code 2, nothing written.
"""

from __future__ import annotations

import argparse
from typing import Any

from .arguments import add_engine, add_executor_options, add_robot, count, number

COMMAND = "sensitivity"


def add_command(sub: Any) -> None:
    """Register ``sensitivity`` on the main parser's subparsers."""
    p = sub.add_parser(
        COMMAND,
        help="recovery with each stepping parameter and gain ±20 %% and under model mismatch",
    )
    p.add_argument(
        "--count",
        type=count("--count", 1, 10_000),
        default=20,
        metavar="N",
        help="runs per variation (default 20)",
    )
    p.add_argument("--seed", type=count("--seed", 0), default=2, help="campaign seed (default 2)")
    p.add_argument(
        "--band",
        type=number("--band", 0.05),
        default=0.4,
        metavar="N",
        help="the runs' largest normalised Δv (default 0.4)",
    )
    p.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="LABEL",
        help="run only the variations whose label contains LABEL (repeatable; e.g. defaults, "
        "swing_kp_omega2, mass)",
    )
    add_robot(p)
    add_engine(p)
    add_executor_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output and cache directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def run(args: argparse.Namespace) -> int:
    """Run the ``sensitivity`` command."""
    import json

    from ..errors import InvalidInputError
    from ..experiments import sensitivity as sens
    from ..viz import sensitivity_plot
    from .envelope import _write_outputs, check_out

    spec = sens.SensitivitySpec(
        count=args.count, seed=args.seed, band=args.band, robot=args.robot, engine=args.engine
    )
    chosen = sens.variations()
    if args.only:
        chosen = [v for v in chosen if any(part in v.label for part in args.only)]
        if not chosen:
            raise InvalidInputError(f"--only {args.only}: no variation's label contains these")
    spec.campaign(chosen[0]).validate()
    if not any(v.label == "defaults" for v in chosen):
        chosen = [sens.variations()[0], *chosen]  # the figure compares with the defaults
    out = check_out(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = sens.sensitivity(spec, str(out), args.workers, not args.quiet, chosen, args.executor)
    text = json.dumps(result, indent=1, sort_keys=True, allow_nan=False) + "\n"
    _write_outputs(
        out,
        {"sensitivity.json": text.encode()},
        lambda p: sensitivity_plot.plot_sensitivity(result, p),
        "sensitivity.png",
    )
    print(sens.format_sensitivity(result))
    print(f"wrote {out / 'sensitivity.json'}, sensitivity.png")
    return 0
