"""``reactive-stepping figure N``: run one of the paper's experiments (Figs. 9-12), plot it.

Outputs in ``--out DIR`` (default ``out/figN``): ``figN.png``, ``figN.json`` (one summary per run,
in the figure's order) and, unless ``--no-video``, one MP4 per filmed run. Everything is written
to temporary files first and renamed into place only once all of it is done.
"""

from __future__ import annotations

import argparse
import json
import re
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from ..errors import InvalidInputError
from .arguments import add_config_options, add_engine, count, sim_time

FIGURE_NUMBERS = ("9", "10", "11", "12")


def add_parser(sub: Any) -> None:
    """Register the ``figure`` subcommand on the CLI's subparsers."""
    p = sub.add_parser("figure", help="run one of the paper's experiments and write its figure")
    p.add_argument("number", choices=FIGURE_NUMBERS, help="paper figure: 9, 10, 11 or 12")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (out/figN)")
    p.add_argument("--no-video", action="store_true", help="skip the videos")
    p.add_argument(
        "--workers", type=count("--workers", minimum=1), default=2, help="processes (default 2)"
    )
    p.add_argument(
        "--sim-time",
        type=sim_time("--sim-time"),
        default=None,
        metavar="S",
        help="simulate every run for S seconds instead of the figure's own duration",
    )
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    add_engine(p)
    add_config_options(p)


def _slug(label: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")


def _out_dir(args: argparse.Namespace) -> Path:
    out = Path(args.out or f"out/fig{args.number}")
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"--out {str(out)!r} exists and is not a directory")
    return out


def run(args: argparse.Namespace, overrides: dict[str, Any], helpers: Any) -> int:
    """Run the figure; ``helpers`` is the CLI module (atomic publishing, video hook, JSON)."""
    from ..experiments.paper_figures import figure_spec, run_figure, with_engine, with_sim_time
    from ..viz.paper_figures import plot_figure

    number = int(args.number)
    out = _out_dir(args)
    spec = figure_spec(number, overrides)
    if args.sim_time is not None:
        spec = with_sim_time(spec, args.sim_time)
    spec = with_engine(spec, args.engine)
    film = not args.no_video
    if film and args.engine != "mujoco":
        raise InvalidInputError(
            f"the figure's videos need --engine mujoco (the renderer draws MuJoCo's scene); "
            f"with --engine {args.engine} add --no-video"
        )
    if film:
        from ..viz import video as _video  # noqa: F401  (fail fast without a renderer)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"fig{number}"
    with ExitStack() as stack:
        if args.json:
            stack.enter_context(helpers._stdout_to_stderr())
        videos: dict[str, tuple[Path, Path, Any]] = {}

        def hook_for(figure_run: Any) -> list[Any]:
            final = out / f"{stem}_{_slug(figure_run.label)}.mp4"
            tmp = helpers._temporary_beside(final, stack)
            hook = stack.enter_context(helpers._VideoHook(tmp))
            videos[figure_run.label] = (tmp, final, hook)
            return [hook]

        result = run_figure(spec, workers=args.workers, hook_for=hook_for, film=film)
        png = out / f"{stem}.png"
        png_tmp = helpers._temporary_beside(png, stack)
        plot_figure(result, png_tmp)
        record = {
            "figure": number,
            "title": spec.title,
            "engine": args.engine,
            "runs": [
                {k: v for k, v in s.items() if k not in ("swing_collision_events",)}
                for s in result.summaries
            ],
        }
        for _tmp, _final, hook in videos.values():
            hook.close()
        json_final = out / f"{stem}.json"
        json_tmp = helpers._temporary_beside(json_final, stack)
        record["png"] = str(png)
        record["videos"] = {label: str(final) for label, (_t, final, _h) in videos.items()}
        json_tmp.write_text(json.dumps(helpers._json_ready(record), allow_nan=False, indent=1))
        helpers._publish(png_tmp, png)
        for tmp, final, _hook in videos.values():
            helpers._publish(tmp, final)
        helpers._publish(json_tmp, json_final)
    if args.json:
        helpers.print_json(record)
    else:
        print(f"Fig. {number}: {spec.title}")
        for s in result.summaries:
            lengths = ", ".join(f"{x:.2f}" for x in s["step_lengths"])
            settle = "-" if s["settle_time_s"] is None else f"{s['settle_time_s']:.2f} s"
            print(
                f"  {s['label']:28s} recovered {s['recovered']!s:5} (settle {settle}, trunk "
                f"{s['final_trunk_tilt_deg']:.0f}°)  survived {s['survived']!s:5}  steps "
                f"{s['steps']} [{lengths}]  swing-leg contacts {s['swing_collisions']}"
            )
        print(f"figure: {png}\ndata: {json_final}")
        for _t, final, _h in videos.values():
            print(f"video: {final}")
    return 0
