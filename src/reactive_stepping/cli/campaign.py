"""``reactive-stepping campaign``: N seeded random disturbances (issue 15).

Writes DIR/campaign.json (every run, the recovery tables and the worst cases), campaign.csv and
campaign.png (recovery rate against the normalised Δv, by direction sector and duration band);
prints the tables and the worst cases. Each finished run is cached in DIR/runs/ and reused on a
re-run (an interrupted campaign resumes). The distribution is documented in
:mod:`reactive_stepping.experiments.campaign` and docs/campaign.md. Bad input: one line naming
the value and what is allowed, exit code 2, before anything is written.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import parse_set_options
from ..control.controller import CONTROLLER_KINDS
from ..sim.mismatch import parse_mismatch_options
from .arguments import (
    add_engine,
    add_executor_options,
    add_mismatch_option,
    add_robot,
    count,
    number,
    sim_time,
    validated_overrides,
)

COMMAND = "campaign"


def _typed(text: str) -> Any:
    """A ``--set`` value as the TOML value it reads as (true/false, integer, float, string)."""
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def add_command(sub: Any) -> None:
    """Register ``campaign`` on the main parser's subparsers."""
    from ..experiments.campaign import MAX_COUNT

    p = sub.add_parser(
        COMMAND,
        help="N seeded random pushes, double pushes and box volleys; recovery by normalised Δv",
    )
    p.add_argument(
        "--count",
        type=count("--count", 1, MAX_COUNT),
        required=True,
        metavar="N",
        help=f"runs, 1..{MAX_COUNT}",
    )
    p.add_argument("--seed", type=count("--seed", 0), default=0, help="campaign seed (default 0)")
    add_robot(p)
    p.add_argument(
        "--controller",
        choices=CONTROLLER_KINDS,
        default="stepping",
        help="the controller of every run (default stepping)",
    )
    add_engine(p)
    p.add_argument(
        "--sim-time",
        type=sim_time("--sim-time"),
        default=None,
        metavar="S",
        help="simulated time of every run, s (default: 3 s after the run's last disturbance; "
        "given, disturbances are fitted to end 0.5 s before it)",
    )
    add_executor_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output and cache directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller-config override for every run, e.g. stepping.alpha_stance_widths=0.25 "
        "(repeatable)",
    )
    add_mismatch_option(p)
    p.add_argument(
        "--max-normalized",
        type=number("--max-normalized", 0.05),
        default=None,
        metavar="N",
        help="only pushes and double pushes of normalised Δv ≤ N (the first --count such runs "
        "of the seed; no box volleys), e.g. 0.4 for the band the sensitivity study checks",
    )


def run(args: argparse.Namespace) -> int:
    """Run the ``campaign`` command."""
    import time

    from ..experiments import campaign as cmp
    from .envelope import _write_outputs, check_out

    overrides = {k: _typed(v) for k, v in parse_set_options(args.set).items()}
    spec = cmp.CampaignSpec(
        count=args.count,
        seed=args.seed,
        robot=args.robot,
        controller=args.controller,
        engine=args.engine,
        sim_time_s=args.sim_time,
        config_overrides=validated_overrides(overrides),
        mismatch=parse_mismatch_options(args.mismatch),
        max_normalized=args.max_normalized,
    )
    spec.validate()
    out = check_out(args.out)
    if args.executor == "ray":
        from ..experiments.executor import import_ray

        import_ray()
    from ..viz import campaign_plot

    cmp.draw_runs(spec)  # every run's scenario is valid before anything runs
    wall0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    result = cmp.campaign(spec, str(out), args.workers, args.executor, not args.quiet)
    _write_outputs(
        out,
        {
            "campaign.json": cmp.result_json(result),
            "campaign.csv": cmp.campaign_csv(result).encode(),
        },
        lambda p: campaign_plot.plot_campaign(result, p),
        "campaign.png",
    )
    print(cmp.format_campaign(result))
    wall = time.perf_counter() - wall0
    print(
        f"{result['_simulated']} runs simulated, {result['_cached']} from the cache, "
        f"wall time {wall:.1f} s; wrote {out / 'campaign.json'}, campaign.csv, campaign.png"
    )
    return 0
