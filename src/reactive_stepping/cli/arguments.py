"""Argument types and checks shared by the command-line modules.

Every error names the option and the value it got, and says what is allowed.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

from ..errors import InvalidInputError, UnknownNameError
from ..experiments.executor import EXECUTORS
from ..experiments.scenario import DEFAULT_ROBOT
from ..model.description import available_robots, check_robot, load_robot


def number(option: str, minimum: float | None = None) -> Callable[[str], float]:
    """A finite float, optionally >= ``minimum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{option} must be a finite number, got {text!r}")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"{option} must be >= {minimum:g}, got {text!r}")
        return value

    return parse


def positive_number(option: str) -> Callable[[str], float]:
    """A finite float > 0."""
    non_negative = number(option, 0.0)

    def parse(text: str) -> float:
        value = non_negative(text)
        if value <= 0.0:
            raise argparse.ArgumentTypeError(f"{option} must be > 0, got {text!r}")
        return value

    return parse


def count(option: str, minimum: int = 0, maximum: int | None = None) -> Callable[[str], int]:
    """An integer >= ``minimum`` (and <= ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{option} must be >= {minimum}, got {text!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{option} must be <= {maximum}, got {text!r}")
        return value

    return parse


def check_path(option: str, text: str) -> Path:
    """``text`` as a path, if the system could name it: no NUL byte, every component within
    the file system's name limit (255 bytes), the whole within PATH_MAX (4096 bytes)."""
    if "\0" in text:
        raise InvalidInputError(f"{option} {text!r}: a path cannot contain a NUL byte")
    encoded = os.fsencode(text)
    if len(encoded) >= 4096:
        raise InvalidInputError(
            f"{option}: path of {len(encoded)} bytes is too long (at most 4095 allowed)"
        )
    for part in Path(text).parts:
        if len(os.fsencode(part)) > 255:
            raise InvalidInputError(
                f"{option}: path component {part[:40]!r}... of {len(os.fsencode(part))} bytes is "
                "too long (at most 255 allowed)"
            )
    return Path(text)


def check_writable_dir(option: str, text: str, directory: Path) -> None:
    """``directory`` must exist and accept a new file (tried: a permission bit can say yes
    where the file system says no, as /proc does)."""
    import tempfile

    if not directory.is_dir():
        raise InvalidInputError(f"{option} {text!r}: directory {str(directory)!r} does not exist")
    try:
        fd, name = tempfile.mkstemp(prefix=".write-test-", dir=directory)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InvalidInputError(
            f"{option} {text!r}: directory {str(directory)!r} is not writable ({reason})"
        ) from None
    os.close(fd)
    os.unlink(name)


def sim_time(option: str) -> Callable[[str], float]:
    """A simulated time in [MIN_SIM_TIME_S, MAX_SIM_TIME_S] (s)."""
    from ..experiments.scenario import MAX_SIM_TIME_S, MIN_SIM_TIME_S

    parse_number = number(option)

    def parse(text: str) -> float:
        value = parse_number(text)
        if not MIN_SIM_TIME_S <= value <= MAX_SIM_TIME_S:
            raise argparse.ArgumentTypeError(
                f"{option} must be {MIN_SIM_TIME_S:g}..{MAX_SIM_TIME_S:g} s, got {text!r}"
            )
        return value

    return parse


def robot(text: str) -> str:
    """A shipped robot's name, or the path of a robot TOML file (docs/robots.md)."""
    try:
        check_path("path", text)
        return check_robot(text)
    except (UnknownNameError, InvalidInputError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    except OSError as exc:
        raise argparse.ArgumentTypeError(
            f"--robot {text[:60]!r}: cannot be read ({exc.strerror or type(exc).__name__})"
        ) from None


def add_robot(p: argparse.ArgumentParser) -> None:
    """``--robot NAME`` or ``--robot PATH.toml`` (default: the paper's robot)."""
    p.add_argument(
        "--robot",
        type=robot,
        default=DEFAULT_ROBOT,
        metavar="NAME|PATH.toml",
        help=f"a shipped robot ({', '.join(available_robots())}; default {DEFAULT_ROBOT}) "
        "or the path of a robot TOML file",
    )


def engine(text: str) -> str:
    """A physics engine's name (mujoco, bullet)."""
    from ..sim.engines import ENGINES

    if text not in ENGINES:
        raise argparse.ArgumentTypeError(f"unknown engine {text!r}; allowed: {', '.join(ENGINES)}")
    return text


def add_engine(p: argparse.ArgumentParser, default: str | None = "mujoco") -> None:
    """``--engine mujoco|bullet`` (``default`` None: the scenario file's engine)."""
    shown = "the scenario file's, else mujoco" if default is None else default
    p.add_argument(
        "--engine",
        type=engine,
        default=default,
        metavar="NAME",
        help=f"physics engine: mujoco or bullet (default {shown})",
    )


def add_config_options(p: argparse.ArgumentParser) -> None:
    """``--config FILE`` and repeatable ``--set KEY=VALUE`` controller overrides."""
    p.add_argument("--config", metavar="FILE", help="TOML file of controller-config overrides")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller-config override, e.g. stepping.alpha_stance_widths=0.25 (repeatable)",
    )


def add_mismatch_option(p: argparse.ArgumentParser) -> None:
    """Repeatable ``--mismatch KEY=VALUE``: how the simulated robot departs from its model."""
    p.add_argument(
        "--mismatch",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="simulate a robot that differs from the controller's model, e.g. mass_scale=1.1, "
        "friction=0.5, force_noise_n=1, moment_noise_nm=0.05, joint_position_noise_rad=0.001, "
        "joint_velocity_noise_radps=0.05, actuation_delay_s=0.002, noise_seed=0 (repeatable)",
    )


@cache
def robot_body_names(robot_name: str) -> tuple[str, ...]:
    """The robot's MJCF bodies a push can act on (every body but the world)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(load_robot(robot_name).mjcf_path))
    return tuple(model.body(i).name for i in range(1, model.nbody))


def check_body(robot_name: str, body: str | None, option: str) -> None:
    """``body`` must be one of the robot's bodies (None: its trunk, always there)."""
    if body is None:
        return
    bodies = robot_body_names(robot_name)
    if body not in bodies:
        allowed = ", ".join(sorted(bodies))
        raise InvalidInputError(
            f"{option}: unknown body {body!r} on robot {robot_name!r}; allowed: {allowed}"
        )


def validated_overrides(overrides: dict[str, Any]) -> dict[str, Any]:
    """``overrides`` unchanged, once every key and value is known to be valid: balance-controller
    keys against ``ControllerConfig`` (types and ranges: ``validate_config``), ``capture_point.*``
    keys against ``CapturePointConfig``."""
    from ..config import apply_overrides
    from ..control.behaviors.capture_point import capture_point_config, split_overrides
    from ..control.config import ControllerConfig, validate_config

    balance, capture_point = split_overrides(overrides)
    validate_config(apply_overrides(ControllerConfig(), balance))
    capture_point_config(capture_point)
    return overrides


def add_executor_options(p: argparse.ArgumentParser) -> None:
    """``--workers W`` (default: the CPU count) and ``--executor local|ray`` of the sweeps."""
    p.add_argument(
        "--workers",
        type=count("--workers", 1),
        default=os.cpu_count() or 1,
        metavar="W",
        help="parallel worker processes (default: the CPU count)",
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local (default): this machine's processes; ray: Ray tasks (RAY_ADDRESS or a "
        "local Ray), needs the [ray] extra",
    )
