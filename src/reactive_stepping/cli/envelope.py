"""``reactive-stepping envelope`` and ``reactive-stepping timing-sweep``: the issue-4 sweeps.

envelope: per controller and direction, the largest recovered push force (bisection), written
to DIR/envelope.json, envelope.csv and envelope.png. timing-sweep: success over push force ×
push start, written to DIR/timing.json, timing.csv and timing.png. Each finished run is cached
in DIR/runs/ and reused on a re-run. Bad input: one line naming the value and what is allowed,
exit code 2, before anything is written. Outputs are written to temporary files and renamed
into place once all of them are complete.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..config import parse_set_options
from ..control.controller import CONTROLLER_KINDS
from ..errors import InvalidInputError
from ..model.description import load_robot
from .arguments import (
    add_engine,
    add_executor_options,
    add_robot,
    check_body,
    check_path,
    check_writable_dir,
    count,
    number,
    positive_number,
    sim_time,
    validated_overrides,
)

COMMANDS = ("envelope", "timing-sweep")
DEFAULT_CONTROLLERS = "postural,stepping,capture-point"
DEFAULT_TIMING_CONTROLLERS = "stepping,capture-point"


# ------------------------------------------------------------------------- argument types
def _controllers(text: str) -> tuple[str, ...]:
    allowed = ", ".join(CONTROLLER_KINDS)
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(
            f"--controllers must list controllers, got {text!r}; allowed: {allowed}"
        )
    for name in names:
        if name not in CONTROLLER_KINDS:
            raise argparse.ArgumentTypeError(f"unknown controller {name!r}; allowed: {allowed}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"--controllers repeats a name: {text!r}")
    return names


def _forces(text: str) -> tuple[float, ...]:
    """``0,50,100`` or ``START:STOP:STEP`` (STOP included)."""
    parse = number("--forces", 0.0)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise argparse.ArgumentTypeError(
                f"--forces range must be START:STOP:STEP, got {text!r}"
            )
        start, stop, step = (parse(p) for p in parts)
        if step <= 0.0 or stop < start:
            raise argparse.ArgumentTypeError(
                f"--forces range needs STEP > 0 and STOP >= START, got {text!r}"
            )
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > 200:
            raise argparse.ArgumentTypeError(f"--forces gives {count} forces; at most 200 allowed")
        return tuple(round(start + i * step, 6) for i in range(count))
    values = tuple(parse(p.strip()) for p in text.split(",") if p.strip())
    if not values:
        raise argparse.ArgumentTypeError(f"--forces must list forces, got {text!r}")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"--forces repeats a value: {text!r}")
    return values


def _starts(text: str) -> tuple[str, ...]:
    from ..experiments.envelope import TIMING_STARTS

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in TIMING_STARTS]
    if not names or bad or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"--starts must list distinct names among {', '.join(TIMING_STARTS)}, got {text!r}"
        )
    return names


# ------------------------------------------------------------------------------- parser
def _add_common(p: argparse.ArgumentParser, controllers: str) -> None:
    add_robot(p)
    add_engine(p)
    p.add_argument(
        "--controllers",
        type=_controllers,
        default=_controllers(controllers),
        metavar="A,B",
        help=f"comma-separated, among {', '.join(CONTROLLER_KINDS)} (default {controllers})",
    )
    p.add_argument(
        "--duration",
        type=positive_number("--duration"),
        default=0.5,
        metavar="S",
        help="push duration, s (default 0.5)",
    )
    p.add_argument(
        "--start",
        type=number("--start", 0.0),
        default=0.5,
        metavar="S",
        help="push start, s (default 0.5)",
    )
    p.add_argument(
        "--body", default=None, metavar="NAME", help="pushed body (default: the robot's trunk)"
    )
    p.add_argument(
        "--sim-time",
        type=sim_time("--sim-time"),
        default=4.0,
        metavar="S",
        help="simulated time of each run, s (default 4; it must leave time to come to rest)",
    )
    p.add_argument(
        "--criterion",
        choices=("recovered", "not_fallen"),
        default="recovered",
        help="recovered (default): standing upright again over the last 0.5 s (DESIGN §1: at "
        "rest, both soles down, trunk and pelvis within 5° of upright, ...); not_fallen: not "
        "fallen (for short runs)",
    )
    add_executor_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output and cache directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller-config override for every run, e.g. stepping.alpha_stance_widths=0.25 or "
        "capture_point.swing_duration_time_constants=1.2 (repeatable)",
    )


def add_commands(sub: Any) -> None:
    """Register ``envelope`` and ``timing-sweep`` on the main parser's subparsers."""
    env = sub.add_parser(
        "envelope", help="largest recovered push per direction and controller (bisection)"
    )
    _add_common(env, DEFAULT_CONTROLLERS)
    env.add_argument(
        "--directions",
        type=count("--directions", 1),
        default=16,
        metavar="K",
        help="push directions 360°·k/K (default 16)",
    )
    env.add_argument(
        "--tolerance",
        type=positive_number("--tolerance"),
        default=5.0,
        metavar="N",
        help="bisection tolerance, N (default 5)",
    )
    env.add_argument(
        "--initial-force",
        type=positive_number("--initial-force"),
        default=80.0,
        metavar="N",
        help="first bracketing force, doubled until a failure, N (default 80)",
    )
    env.add_argument(
        "--max-force",
        type=positive_number("--max-force"),
        default=640.0,
        metavar="N",
        help="bracketing stops here (reported as capped), N (default 640)",
    )
    env.add_argument(
        "--hole-checks",
        type=count("--hole-checks", 0),
        default=2,
        metavar="N",
        help="extra forces evenly below each max simulated to find holes (default 2)",
    )
    env.add_argument(
        "--step-time",
        type=positive_number("--step-time"),
        default=0.4,
        metavar="S",
        help="Δt_s of the LIP capturability bound, s (default 0.4)",
    )
    env.add_argument(
        "--max-step-length",
        type=positive_number("--max-step-length"),
        default=None,
        metavar="M",
        help="l_max of the LIP bound, m (default: the stepping controller's max_step_length_m)",
    )

    timing = sub.add_parser("timing-sweep", help="success over push force × push start")
    _add_common(timing, DEFAULT_TIMING_CONTROLLERS)
    timing.add_argument(
        "--direction",
        type=number("--direction"),
        default=0.0,
        metavar="DEG",
        help="direction of the pushes: 0 = forward, 90 = left (default 0)",
    )
    timing.add_argument(
        "--forces",
        type=_forces,
        default=_forces("0:120:20"),
        metavar="LIST",
        help="swept forces: F1,F2,... or START:STOP:STEP, N (default 0:120:20)",
    )
    timing.add_argument(
        "--starts",
        type=_starts,
        default=_starts("standing,preparatory,lifting"),
        metavar="LIST",
        help="push starts: standing (at --start), preparatory, lifting (the middle of that "
        "phase of the trigger push's first step); default all three",
    )
    timing.add_argument(
        "--trigger-force",
        type=positive_number("--trigger-force"),
        default=100.0,
        metavar="N",
        help="trigger push force (same duration, start and direction), N (default 100)",
    )


# ---------------------------------------------------------------------------- validation
def check_out(text: str) -> Path:
    """The output directory: an existing writable directory, or one whose parent is."""
    out = check_path("--out", text)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"--out {text!r} exists and is not a directory")
    check_writable_dir("--out", text, out if out.is_dir() else out.parent)
    return out


def _settings(args: argparse.Namespace) -> Any:
    from ..experiments.envelope import SweepSettings

    body = args.body if args.body is not None else load_robot(args.robot).trunk_body
    check_body(args.robot, body, "--body")
    if args.start + args.duration >= args.sim_time:
        raise InvalidInputError(
            f"the push (--start {args.start:g} s + --duration {args.duration:g} s) must end "
            f"before the end of each run (--sim-time {args.sim_time:g} s)"
        )
    settings = SweepSettings(
        robot=args.robot,
        duration_s=args.duration,
        start_s=args.start,
        body=body,
        sim_time_s=args.sim_time,
        criterion=args.criterion,
        config_overrides=validated_overrides(parse_set_options(args.set)),
        engine=args.engine,
    )
    settings.validate()
    return settings


# ------------------------------------------------------------------------------ running
def _write_outputs(
    out: Path, files: dict[str, bytes], plot: Callable[[Path], None], png: str
) -> None:
    """Write every output to a temporary file first, then rename them all into place."""
    from ..atomic import write_atomic

    out.mkdir(parents=True, exist_ok=True)
    tmp_png = out / f".{png}.tmp.png"
    try:
        plot(tmp_png)
        for name, data in files.items():
            write_atomic(out / name, data)
        os.replace(tmp_png, out / png)
    finally:
        tmp_png.unlink(missing_ok=True)


def run(args: argparse.Namespace) -> int:
    """Run the ``envelope`` or ``timing-sweep`` command."""
    import time

    from ..experiments import envelope as env

    settings = _settings(args)
    out = check_out(args.out)
    if args.executor == "ray":
        from ..experiments.executor import import_ray

        import_ray()
    from ..viz import envelope_plot

    wall0 = time.perf_counter()
    if args.command == "envelope":
        spec = env.EnvelopeSpec(
            settings=settings,
            controllers=args.controllers,
            directions=args.directions,
            tolerance_n=args.tolerance,
            initial_force_n=args.initial_force,
            max_force_n=args.max_force,
            hole_checks=args.hole_checks,
            step_time_s=args.step_time,
            max_step_length_m=args.max_step_length,
        )
        spec.validate()
        out.mkdir(parents=True, exist_ok=True)
        result = env.envelope(spec, str(out), args.workers, args.executor, not args.quiet)
        _write_outputs(
            out,
            {
                "envelope.json": env.result_json(result),
                "envelope.csv": env.envelope_csv(result).encode(),
            },
            lambda p: envelope_plot.plot_envelope(result, p),
            "envelope.png",
        )
        print(env.format_envelope(result))
        stem = "envelope"
    else:
        timing = env.TimingSpec(
            settings=settings,
            controllers=args.controllers,
            direction_deg=args.direction,
            forces_n=args.forces,
            starts=args.starts,
            trigger_force_n=args.trigger_force,
        )
        timing.validate()
        out.mkdir(parents=True, exist_ok=True)
        result = env.timing_sweep(timing, str(out), args.workers, args.executor, not args.quiet)
        _write_outputs(
            out,
            {"timing.json": env.result_json(result), "timing.csv": env.timing_csv(result).encode()},
            lambda p: envelope_plot.plot_timing(result, p),
            "timing.png",
        )
        for c in result["controllers"]:
            for label in result["starts"]:
                row = " ".join(
                    "." if ok is None else ("+" if ok else "x")
                    for ok in result["success"][c][label]
                )
                print(f"{c:<14} {label:<12} {row}")
        stem = "timing"
    wall = time.perf_counter() - wall0
    print(
        f"{result['_simulated']} runs simulated, {result['_cached']} from the cache, "
        f"wall time {wall:.1f} s; wrote {out / (stem + '.json')}, {stem}.csv, {stem}.png",
    )
    return 0
