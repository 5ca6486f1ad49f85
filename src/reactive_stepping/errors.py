"""Project-specific exceptions, each carrying an actionable message."""

from __future__ import annotations


class ReactiveSteppingError(Exception):
    """Base class of every error this package raises on purpose."""


class InvalidInputError(ReactiveSteppingError, ValueError):
    """A user-supplied value is out of its allowed range or malformed.

    The message names the offending value and what is allowed.
    """


class UnknownNameError(InvalidInputError, KeyError):
    """A name (robot, body, controller, parameter) that does not exist."""

    def __init__(self, kind: str, name: str, allowed: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.allowed = tuple(allowed)
        super().__init__(f"unknown {kind} {name!r}; allowed: {', '.join(sorted(self.allowed))}")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0])


class RobotDescriptionError(ReactiveSteppingError):
    """A robot description (TOML + MJCF) is inconsistent."""


class ControllerError(ReactiveSteppingError):
    """The controller was given a state it cannot work with (e.g. non-finite values)."""


class SimulationDivergedError(ReactiveSteppingError):
    """The simulation left the physically possible (non-finite or absurd state, a solver reset):
    its outcome is not a result."""


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`InvalidInputError` if it is NaN or infinite."""
    import math
    import numbers

    if isinstance(value, bool | str) or not isinstance(value, numbers.Real):
        raise InvalidInputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InvalidInputError(f"{name} must be a finite number, got {value!r}")
    return value


def require_non_negative(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is negative, NaN or infinite."""
    value = require_finite(name, value)
    if value < 0.0:
        raise InvalidInputError(f"{name} must be >= 0, got {value!r}")
    return value


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not strictly positive and finite."""
    value = require_finite(name, value)
    if value <= 0.0:
        raise InvalidInputError(f"{name} must be > 0, got {value!r}")
    return value
