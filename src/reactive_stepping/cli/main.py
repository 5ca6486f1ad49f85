"""``reactive-stepping``: stand, push, run a scenario, throw boxes, benchmark.

Errors in the user's input print one line naming the value and what is allowed, exit with
code 2, and leave no output file behind. A fall is a result, not an error (exit 0).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from ..config import apply_overrides, flatten, load_toml, parse_set_options
from ..control.config import ControllerConfig
from ..errors import InvalidInputError, ReactiveSteppingError
from ..experiments.scenario import DEFAULT_ROBOT, Scenario, load_scenario

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def _finite(kind: str, allow_negative: bool = True) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be a finite number, got {text!r}")
        if not allow_negative and value < 0:
            raise argparse.ArgumentTypeError(f"{kind} must be >= 0, got {text!r}")
        return value

    return parse


def _positive_int(kind: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be an integer, got {text!r}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"{kind} must be >= 0, got {text!r}")
        return value

    return parse


def _add_common(p: argparse.ArgumentParser, outputs: Sequence[str] = ("plot", "video")) -> None:
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    if "plot" in outputs:
        p.add_argument("--plot", metavar="PNG", help="write CoM / CoP / desired-CoP traces")
    if "video" in outputs:
        p.add_argument("--video", metavar="MP4", help="render an offscreen video")
    p.add_argument("--config", metavar="FILE", help="TOML file of controller-config overrides")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="controller-config override"
    )


def _add_push_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", type=_finite("--force", False), required=True, help="N")
    p.add_argument("--duration", type=_finite("--duration", False), required=True, help="s")
    p.add_argument("--direction", type=_finite("--direction"), required=True, help="deg, 0 = forward, 90 = left")
    p.add_argument("--start", type=_finite("--start", False), default=0.5, help="s (default 0.5)")
    p.add_argument("--body", default="trunk", help="body pushed (default trunk)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="reactive-stepping", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    stand = sub.add_parser("stand", help="stand still under postural balance")
    stand.add_argument("--sim-time", type=_finite("--sim-time", False), default=5.0)
    stand.add_argument("--robot", default=DEFAULT_ROBOT)
    _add_common(stand)

    push = sub.add_parser("push", help="push the robot once")
    _add_push_args(push)
    push.add_argument("--controller", default="stepping", help="postural | stepping (default)")
    push.add_argument("--sim-time", type=_finite("--sim-time", False), default=5.0)
    push.add_argument("--robot", default=DEFAULT_ROBOT)
    push.add_argument("--no-collision-avoidance", action="store_true")
    _add_common(push)

    run = sub.add_parser("run", help="run a scenario TOML file")
    run.add_argument("scenario", metavar="SCENARIO.toml")
    _add_common(run)

    boxes = sub.add_parser("boxes", help="throw boxes at the trunk from random directions")
    boxes.add_argument("--count", type=_positive_int("--count"), default=10)
    boxes.add_argument("--seed", type=_positive_int("--seed"), default=0)
    boxes.add_argument("--controller", default="stepping")
    boxes.add_argument("--sim-time", type=_finite("--sim-time", False), default=None)
    boxes.add_argument("--robot", default=DEFAULT_ROBOT)
    _add_common(boxes)

    bench = sub.add_parser("bench", help="time the controller tick by stage and the closed loop")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--quick", action="store_true", help="short smoke run (CI)")
    bench.add_argument("--robot", default=DEFAULT_ROBOT)
    return parser


def _check_output(path: str | None, suffix: str, option: str) -> Path | None:
    if path is None:
        return None
    out = Path(path)
    if out.suffix.lower() != suffix:
        raise InvalidInputError(f"{option} must name a {suffix} file, got {path!r}")
    if not out.parent.exists() or not out.parent.is_dir():
        raise InvalidInputError(f"{option}: directory {str(out.parent)!r} does not exist")
    return out


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    overrides: dict[str, Any] = {}
    if getattr(args, "config", None):
        overrides.update(flatten(load_toml(args.config)))
    overrides.update(parse_set_options(getattr(args, "set", [])))
    if getattr(args, "no_collision_avoidance", False):
        overrides["stepping.collision_avoidance"] = False
    apply_overrides(ControllerConfig(), overrides)  # validate early, before any simulation
    return overrides


def _scenario(args: argparse.Namespace) -> Scenario:
    from ..sim.disturbances import BoxThrow, Push

    if args.command == "run":
        scenario = load_scenario(args.scenario)
        extra = _overrides(args)
        return Scenario(
            robot=scenario.robot,
            controller=scenario.controller,
            sim_time_s=scenario.sim_time_s,
            pushes=scenario.pushes,
            boxes=scenario.boxes,
            config_overrides={**scenario.config_overrides, **extra},
        )
    overrides = _overrides(args)
    if args.command == "stand":
        return Scenario(robot=args.robot, controller="postural", sim_time_s=args.sim_time, config_overrides=overrides)
    if args.command == "push":
        if args.controller not in ("postural", "stepping"):
            raise InvalidInputError(f"--controller must be postural or stepping, got {args.controller!r}")
        push = Push(args.force, args.duration, args.direction, args.start, args.body)
        return Scenario(
            robot=args.robot,
            controller=args.controller,
            sim_time_s=args.sim_time,
            pushes=(push,),
            config_overrides=overrides,
        )
    # boxes
    import numpy as np

    rng = np.random.default_rng(args.seed)
    throws = []
    for i in range(args.count):
        throws.append(
            BoxThrow(
                mass_kg=float(rng.uniform(2.0, 4.0)),
                speed_mps=float(rng.uniform(4.0, 6.0)),
                direction_deg=float(rng.uniform(0.0, 360.0)),
                height_m=float(rng.uniform(0.95, 1.2)),
                start_s=0.5 + 1.5 * i,
            )
        )
    sim_time = args.sim_time if args.sim_time is not None else 0.5 + 1.5 * args.count + 3.0
    return Scenario(
        robot=args.robot, controller=args.controller, sim_time_s=sim_time, boxes=tuple(throws), config_overrides=overrides
    )


def _atomic_target(final: Path, stack: ExitStack) -> Path:
    """A temporary path beside ``final``; removed on failure, renamed by the caller on success."""
    fd, tmp = tempfile.mkstemp(prefix=f".{final.stem}-", suffix=final.suffix, dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    stack.callback(lambda: tmp_path.unlink(missing_ok=True))
    return tmp_path


def _human(summary: dict[str, Any]) -> str:
    lines = [
        f"robot {summary['robot']}, controller {summary['controller']}, "
        f"simulated {summary['sim_time']:.2f} s in {summary['wall_time']:.1f} s "
        f"(real-time factor {summary['real_time_factor']:.2f})",
        f"impulse {summary['impulse']:.1f} N·s (Δv {summary['delta_v']:.2f} m/s), boxes {summary['boxes']}",
        f"fell: {summary['fell']}   recovered: {summary['recovered']}   steps: {summary['steps']}"
        + (f"  lengths: {', '.join(f'{x:.3f}' for x in summary['step_lengths'])} m" if summary["steps"] else ""),
        f"max CoM speed {summary['max_com_speed']:.2f} m/s, final {summary['final_com_speed']:.3f} m/s; "
        f"max |τ|/limit {summary['max_torque_ratio']:.2f}; CoP outside sole {summary['max_cop_outside_sole'] * 1000:.1f} mm; "
        f"swing collisions {summary['swing_collisions']}",
    ]
    return "\n".join(lines)


def _simulate(args: argparse.Namespace) -> int:
    from ..experiments.closed_loop import run_scenario
    from ..experiments.metrics import summary as make_summary

    plot = _check_output(getattr(args, "plot", None), ".png", "--plot")
    video = _check_output(getattr(args, "video", None), ".mp4", "--video")
    scenario = _scenario(args)
    with ExitStack() as stack:
        hooks = []
        video_tmp = None
        video_hook: _VideoHook | None = None
        if video is not None:
            video_tmp = _atomic_target(video, stack)
            video_hook = stack.enter_context(_VideoHook(video_tmp))
            hooks.append(video_hook)
        outcome = run_scenario(scenario, hooks=hooks)
        if video_hook is not None:
            video_hook.close()
        result = make_summary(outcome)
        if plot is not None:
            from ..viz.plots import plot_run

            plot_tmp = _atomic_target(plot, stack)
            plot_run(outcome, plot_tmp, title=_title(scenario))
            plot_tmp.replace(plot)
            result["plot"] = str(plot)
        if video_tmp is not None and video is not None:
            video_tmp.replace(video)
            result["video"] = str(video)
    if args.json:
        print(json.dumps(result))
    else:
        print(_human(result))
        for key in ("plot", "video"):
            if key in result:
                print(f"{key}: {result[key]}")
    return 0


def _title(scenario: Scenario) -> str:
    parts = [f"{scenario.robot}, {scenario.controller}"]
    for p in scenario.pushes:
        parts.append(f"push {p.force_n:g} N × {p.duration_s:g} s at {p.direction_deg:g}°")
    if scenario.boxes:
        parts.append(f"{len(scenario.boxes)} boxes")
    return "; ".join(parts)


class _VideoHook:
    """Adapts the video recorder to the closed loop's hook interface (created lazily per sim)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.recorder: Any = None

    def __enter__(self) -> _VideoHook:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.recorder is not None:
            self.recorder.__exit__(*exc)
            self.recorder = None

    def on_step(self, sim: Any, record: Any) -> None:
        if self.recorder is None:
            from ..viz.video import VideoRecorder

            self.recorder = VideoRecorder(sim, self.path)
            self.recorder.__enter__()
        self.recorder.capture()

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.__exit__(None, None, None)
            self.recorder = None


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "bench":
            from ..experiments.benchmark import run_benchmark

            return run_benchmark(robot=args.robot, quick=args.quick, as_json=args.json)
        return _simulate(args)
    except InvalidInputError as exc:
        print(f"reactive-stepping {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ReactiveSteppingError as exc:
        print(f"reactive-stepping {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
