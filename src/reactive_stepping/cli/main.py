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
from collections.abc import Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack, contextmanager, redirect_stdout
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

from ..config import flatten, load_toml, parse_set_options
from ..control.controller import CONTROLLER_KINDS
from ..errors import InvalidInputError, ReactiveSteppingError
from ..experiments.scenario import MAX_BOXES, Scenario, load_scenario
from ..model.description import load_robot
from ..sim.mismatch import parse_mismatch_options
from . import campaign as campaign_cli
from . import figure
from . import sensitivity as sensitivity_cli
from .arguments import (
    add_config_options,
    add_engine,
    add_mismatch_option,
    add_robot,
    check_body,
    check_path,
    check_writable_dir,
    count,
    number,
    sim_time,
    validated_overrides,
)
from .envelope import COMMANDS as ENVELOPE_COMMANDS
from .envelope import add_commands as add_envelope_commands
from .envelope import run as run_envelope

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with the project's exit code for usage errors."""

    def error(self, message: str) -> NoReturn:
        # One line (no usage block): the value, what is allowed, and where the help is.
        text = " ".join(message.split())
        print(f"{self.prog}: error: {text} (see: {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


# ------------------------------------------------------------------------------- parser
def _add_controller(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller",
        choices=CONTROLLER_KINDS,
        default="stepping",
        help="postural: balance in place; stepping (default): step when needed",
    )


def _add_sim_time(p: argparse.ArgumentParser, default: float | None) -> None:
    shown = "depends on --count" if default is None else f"{default:g}"
    p.add_argument(
        "--sim-time",
        type=sim_time("--sim-time"),
        default=default,
        metavar="S",
        help=f"simulated duration, s (default {shown})",
    )


def _add_outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.add_argument("--plot", metavar="PNG", help="write CoM / CoP / desired-CoP traces to a PNG")
    p.add_argument("--video", metavar="MP4", help="render an offscreen video (needs OSMesa or EGL)")
    add_config_options(p)
    add_mismatch_option(p)


def build_parser() -> argparse.ArgumentParser:
    """The ``reactive-stepping`` argument parser."""
    parser = _Parser(
        prog="reactive-stepping",
        description="Trajectory-free reactive stepping of a humanoid on momentum control "
        "(Choi et al.), simulated in MuJoCo: stand, push, run a scenario, throw boxes, benchmark, "
        "sweep, campaign.",
        epilog="Exit codes: 0 done (a fall is a result), 1 failure, 2 bad input. "
        "'reactive-stepping COMMAND --help' lists a command's options.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    stand = sub.add_parser("stand", help="stand still under postural balance")
    _add_sim_time(stand, 5.0)
    add_robot(stand)
    add_engine(stand)
    _add_outputs(stand)

    push = sub.add_parser("push", help="push the robot once")
    push.add_argument(
        "--force",
        type=number("--force", 0.0),
        required=True,
        metavar="N",
        help="force magnitude, N (>= 0)",
    )
    push.add_argument(
        "--duration",
        type=number("--duration", 0.0),
        required=True,
        metavar="S",
        help="how long the force acts, s (>= 0)",
    )
    push.add_argument(
        "--direction",
        type=number("--direction"),
        required=True,
        metavar="DEG",
        help="where the force points: 0 = forward, 90 = left, 180 = backward",
    )
    push.add_argument(
        "--start",
        type=number("--start", 0.0),
        default=0.5,
        metavar="S",
        help="when the push starts, s (default 0.5)",
    )
    push.add_argument(
        "--body",
        default=None,
        metavar="NAME",
        help="body pushed, at its centre of mass (default: the robot's trunk)",
    )
    _add_controller(push)
    _add_sim_time(push, 5.0)
    add_robot(push)
    push.add_argument(
        "--no-collision-avoidance",
        action="store_true",
        help="turn the stepping controller's foot-collision avoidance off",
    )
    add_engine(push)
    _add_outputs(push)

    run = sub.add_parser("run", help="run a scenario TOML file")
    run.add_argument("scenario", metavar="SCENARIO.toml")
    add_engine(run, default=None)
    _add_outputs(run)

    boxes = sub.add_parser("boxes", help="throw boxes at the trunk from random directions")
    boxes.add_argument(
        "--count",
        type=count("--count", 0, MAX_BOXES),
        default=10,
        help=f"boxes, 0..{MAX_BOXES} (default 10)",
    )
    boxes.add_argument("--seed", type=count("--seed"), default=0, help="random seed (default 0)")
    _add_controller(boxes)
    _add_sim_time(boxes, None)
    add_robot(boxes)
    add_engine(boxes)
    _add_outputs(boxes)

    bench = sub.add_parser(
        "bench",
        help="time the controller tick by stage, the closed loop and sweep throughput",
    )
    bench.add_argument(
        "--json", action="store_true", help="print exactly one JSON object on stdout"
    )
    bench.add_argument(
        "--quick",
        action="store_true",
        help="a few hundred ticks per run and a 2-push sweep (CI smoke test)",
    )
    bench.add_argument(
        "--repeat",
        type=count("--repeat", minimum=1),
        default=1,
        metavar="N",
        help="measure N times and report the median of every figure, with the spread of the "
        "headline ones (default 1; this machine's run-to-run spread is about ±10 %%)",
    )
    add_robot(bench)
    add_engine(bench)

    figure.add_parser(sub)
    add_envelope_commands(sub)
    campaign_cli.add_command(sub)
    sensitivity_cli.add_command(sub)
    return parser


# ---------------------------------------------------------------------------- validation
def _check_output(path: str | None, suffix: str, option: str) -> Path | None:
    """The output path, if it can be written: right suffix, an existing writable directory."""
    if path is None:
        return None
    out = check_path(option, path)
    if out.suffix.lower() != suffix or not out.stem:
        raise InvalidInputError(f"{option} must name a {suffix} file, got {path!r}")
    if out.is_dir():
        raise InvalidInputError(f"{option} {path!r} is a directory, not a {suffix} file")
    check_writable_dir(option, path, out.parent)
    return out


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """Controller-config overrides from --config, --set and flags; validated before any run."""
    overrides: dict[str, Any] = {}
    if args.config:
        check_path("--config", args.config)
        overrides.update(flatten(load_toml(args.config)))
    overrides.update(parse_set_options(args.set))
    if getattr(args, "no_collision_avoidance", False):
        overrides["stepping.collision_avoidance"] = False
    return validated_overrides(overrides)


def _scenario(args: argparse.Namespace) -> Scenario:
    """The scenario the arguments describe, fully validated (names, values, overrides)."""
    from ..sim.disturbances import Push

    overrides = _overrides(args)
    mismatch = parse_mismatch_options(args.mismatch)
    if args.command == "run":
        check_path("scenario", args.scenario)
        if not Path(args.scenario).is_file():
            raise InvalidInputError(f"scenario file {args.scenario!r} does not exist")
        loaded = load_scenario(args.scenario)
        scenario = Scenario(
            robot=loaded.robot,
            controller=loaded.controller,
            sim_time_s=loaded.sim_time_s,
            pushes=loaded.pushes,
            boxes=loaded.boxes,
            config_overrides={**loaded.config_overrides, **overrides},
            engine=loaded.engine if args.engine is None else args.engine,
            mismatch=replace(loaded.mismatch, **mismatch.changed()),
        )
        validated_overrides(scenario.config_overrides)
        for i, p in enumerate(scenario.pushes):
            check_body(scenario.robot, p.body, f"{args.scenario}: [[pushes]] #{i + 1} body")
        for i, b in enumerate(scenario.boxes):
            check_body(scenario.robot, b.target_body, f"{args.scenario}: [[boxes]] #{i + 1} body")
        return scenario
    if args.command == "stand":
        return Scenario(
            robot=args.robot,
            controller="postural",
            sim_time_s=args.sim_time,
            config_overrides=overrides,
            engine=args.engine,
            mismatch=mismatch,
        )
    if args.command == "push":
        body = args.body if args.body is not None else load_robot(args.robot).trunk_body
        check_body(args.robot, body, "--body")
        if args.start >= args.sim_time:
            raise InvalidInputError(
                f"--start {args.start:g} s must be before the end of the run "
                f"(--sim-time {args.sim_time:g} s)"
            )
        push = Push(args.force, args.duration, args.direction, args.start, body)
        return Scenario(
            robot=args.robot,
            controller=args.controller,
            sim_time_s=args.sim_time,
            pushes=(push,),
            config_overrides=overrides,
            engine=args.engine,
            mismatch=mismatch,
        )
    if args.command == "boxes":
        from ..model.dynamics import robot_sizes
        from ..sim.disturbances import box_sim_time_s, seeded_box_throws

        throws = seeded_box_throws(args.count, args.seed, robot_sizes(args.robot))
        sim_time = args.sim_time
        if sim_time is None:
            sim_time = box_sim_time_s(args.count)
        return Scenario(
            robot=args.robot,
            controller=args.controller,
            sim_time_s=sim_time,
            boxes=throws,
            config_overrides=overrides,
            engine=args.engine,
            mismatch=mismatch,
        )
    raise AssertionError(f"unhandled command {args.command!r}")  # pragma: no cover


# ------------------------------------------------------------------------------ outputs
@contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send everything written to stdout (Python or C level) to stderr meanwhile.

    Keeps ``--json`` output to exactly one JSON object whatever a library prints while the
    simulation runs.
    """
    sys.stdout.flush()
    try:
        out_fd, err_fd = sys.stdout.fileno(), sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # replaced streams (tests): Python level only
        out_fd = err_fd = -1
    saved = os.dup(out_fd) if out_fd >= 0 else -1
    try:
        if saved >= 0:
            os.dup2(err_fd, out_fd)
        with redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        if saved >= 0:
            os.dup2(saved, out_fd)
            os.close(saved)


def _route_mujoco_warnings() -> None:
    """MuJoCo warnings to stderr only (its default also writes MUJOCO_LOG.TXT in the cwd)."""
    import mujoco

    def warn(message: str) -> None:
        print(f"mujoco warning: {message}", file=sys.stderr)

    mujoco.set_mju_user_warning(warn)


def _json_ready(value: Any) -> Any:
    """``value`` with NaN/inf replaced by None (strict JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    return value


def print_json(value: Any) -> None:
    """Print one strict JSON object on one line."""
    print(json.dumps(_json_ready(value), allow_nan=False))


def _publish(tmp: Path, final: Path) -> None:
    """Rename a finished temporary file into place, with the usual permissions (umask)."""
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    tmp.replace(final)


def _temporary_beside(final: Path, stack: ExitStack) -> Path:
    """A temporary path beside ``final``; removed when ``stack`` closes unless renamed."""
    fd, name = tempfile.mkstemp(prefix=f".{final.stem}-", suffix=final.suffix, dir=final.parent)
    os.close(fd)
    tmp = Path(name)
    stack.callback(tmp.unlink, missing_ok=True)
    return tmp


class _VideoHook:
    """Adapts the video recorder to the closed loop's hook interface (opened at the first step)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.recorder: Any = None
        self.frames = 0

    def __enter__(self) -> _VideoHook:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close(failed=exc[0] is not None)

    def on_step(self, sim: Any, record: Any) -> None:
        if self.recorder is None:
            from ..viz.video import VideoRecorder

            self.recorder = VideoRecorder(sim, self.path)
            self.recorder.open()
        if self.recorder.capture():
            self.frames += 1

    def close(self, failed: bool = False) -> None:
        recorder, self.recorder = self.recorder, None
        if recorder is not None:
            recorder.close()
        if failed:
            self.path.unlink(missing_ok=True)


def _human(summary: dict[str, Any]) -> str:
    steps = summary["steps"]
    lengths = ", ".join(f"{x:.3f}" for x in summary["step_lengths"])
    lines = [
        f"robot {summary['robot']}, controller {summary['controller']}: simulated "
        f"{summary['sim_time']:.2f} s in {summary['wall_time']:.1f} s "
        f"(real-time factor {summary['real_time_factor']:.2f})",
        f"impulse {summary['impulse']:.1f} N·s (Δv {summary['delta_v']:.2f} m/s), "
        f"boxes {summary['boxes']}",
        f"fell: {summary['fell']}   survived: {summary['survived']}   recovered: "
        f"{summary['recovered']}   steps: {steps}" + (f" (lengths {lengths} m)" if steps else ""),
        "upright at the end: settle time "
        + ("-" if summary["settle_time_s"] is None else f"{summary['settle_time_s']:.2f} s")
        + f", trunk tilt {summary['final_trunk_tilt_deg']:.1f}°, pelvis tilt "
        f"{summary['final_pelvis_tilt_deg']:.1f}°, upper-body pose error "
        f"{summary['upper_body_pose_error_deg']:.1f}°, CoM height "
        f"{summary['com_height_error'] * 100:+.1f} %",
        f"max CoM speed {summary['max_com_speed']:.2f} m/s, final "
        f"{summary['final_com_speed']:.3f} m/s; max |τ|/limit {summary['max_torque_ratio']:.2f}; "
        f"measured CoP outside sole {summary['max_cop_outside_sole'] * 1000:.1f} mm; "
        f"swing-leg collisions {summary['swing_collisions']}",
    ]
    return "\n".join(lines)


def _title(scenario: Scenario) -> str:
    parts = [f"{scenario.robot}, {scenario.controller}"]
    for p in scenario.pushes:
        parts.append(f"push {p.force_n:g} N × {p.duration_s:g} s toward {p.direction_deg:g}°")
    if scenario.boxes:
        parts.append(f"{len(scenario.boxes)} boxes")
    return "; ".join(parts)


def _simulate(args: argparse.Namespace) -> int:
    """stand / push / run / boxes: validate everything, simulate, write outputs atomically."""
    scenario = _scenario(args)
    plot = _check_output(args.plot, ".png", "--plot")
    video = _check_output(args.video, ".mp4", "--video")
    if video is not None and scenario.engine != "mujoco":
        raise InvalidInputError(
            f"--video needs --engine mujoco (the renderer draws MuJoCo's scene), got engine "
            f"{scenario.engine!r}"
        )
    # Import the faces before simulating, so that a missing dependency fails fast.
    if plot is not None:
        from ..viz import plots as _plots  # noqa: F401
    if video is not None:
        from ..viz import video as _video  # noqa: F401
    from ..experiments.closed_loop import run_scenario
    from ..experiments.metrics import summary as make_summary

    _route_mujoco_warnings()

    with ExitStack() as stack:
        if args.json:
            stack.enter_context(_stdout_to_stderr())
        hooks = []
        video_hook: _VideoHook | None = None
        video_tmp: Path | None = None
        if video is not None:
            video_tmp = _temporary_beside(video, stack)
            video_hook = stack.enter_context(_VideoHook(video_tmp))
            hooks.append(video_hook)
        outcome = run_scenario(scenario, hooks=hooks)
        result = {"engine": scenario.engine, **make_summary(outcome)}
        plot_tmp: Path | None = None
        if plot is not None:
            from ..viz.plots import plot_run

            plot_tmp = _temporary_beside(plot, stack)
            plot_run(outcome, plot_tmp, title=_title(scenario))
        if video_hook is not None:
            video_hook.close()
        # Everything is written: move the outputs into place.
        if plot is not None and plot_tmp is not None:
            _publish(plot_tmp, plot)
            result["plot"] = str(plot)
        if video is not None and video_tmp is not None:
            _publish(video_tmp, video)
            result["video"] = str(video)
    if args.json:
        print_json(result)
    else:
        print(_human(result))
        for key in ("plot", "video"):
            if key in result:
                print(f"{key}: {result[key]}")
    return EXIT_OK


def _bench(args: argparse.Namespace) -> int:
    from ..experiments.benchmark import benchmark, run_benchmark

    _route_mujoco_warnings()

    if not args.json:
        return run_benchmark(
            robot=args.robot,
            quick=args.quick,
            as_json=False,
            repeats=args.repeat,
            engine=args.engine,
        )
    with _stdout_to_stderr():
        result = benchmark(args.robot, args.quick, args.repeat, args.engine)
    print_json(result)
    return EXIT_OK


def _terminated(signum: int, frame: Any) -> None:
    """SIGTERM as SIGINT: unwind (temporary outputs are removed on the way) and exit."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 also when the robot fell: a fall is a result)."""
    import signal

    previous = signal.getsignal(signal.SIGTERM)
    installed = False
    try:
        signal.signal(signal.SIGTERM, _terminated)
        installed = True
    except ValueError:  # not the main thread (an embedding program): leave its handler alone
        pass
    try:
        return _main(argv)
    finally:
        if installed:
            signal.signal(signal.SIGTERM, previous)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    prefix = f"{parser.prog} {args.command}: error:"
    try:
        if args.command == "bench":
            return _bench(args)
        if args.command in ENVELOPE_COMMANDS:
            return run_envelope(args)
        if args.command == campaign_cli.COMMAND:
            return campaign_cli.run(args)
        if args.command == sensitivity_cli.COMMAND:
            return sensitivity_cli.run(args)
        if args.command == "figure":
            return figure.run(args, _overrides(args), sys.modules[__name__])
        return _simulate(args)
    except InvalidInputError as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except ReactiveSteppingError as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:  # the system refused (disk full, a file vanished): no output written
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"{prefix} {exc.strerror or exc}{where}; no output written", file=sys.stderr)
        return EXIT_FAILURE
    except BrokenProcessPool:  # a worker was killed (e.g. SIGTERM to the process group)
        print(f"{prefix} a worker process died; no output written", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{prefix} interrupted; no output written", file=sys.stderr)
        return EXIT_INTERRUPTED


def _one_line(exc: BaseException) -> str:
    """An error's message on one line."""
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
