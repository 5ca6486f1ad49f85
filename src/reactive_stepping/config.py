"""Nested-dataclass configuration with dotted overrides and TOML files.

Every tunable number of the project lives in one documented dataclass tree (see
:class:`reactive_stepping.control.config.ControllerConfig`). This module only knows how to
override such a tree: ``apply_overrides(cfg, {"stepping.alpha": 0.04})`` or from a TOML file whose
tables mirror the groups. Unknown keys and values of the wrong type are rejected with a message
naming the key and the allowed choices.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from .errors import InvalidInputError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

T = TypeVar("T")


def _coerce(key: str, current: Any, value: Any) -> Any:
    """Convert ``value`` (possibly a CLI string) to the type of ``current``."""
    if isinstance(current, bool):
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
        raise InvalidInputError(f"{key} must be true or false, got {value!r}")
    if isinstance(current, (int, float)):
        try:
            number = float(value) if not isinstance(value, bool) else math.nan
        except (TypeError, ValueError):
            raise InvalidInputError(f"{key} must be a number, got {value!r}") from None
        if not math.isfinite(number):
            raise InvalidInputError(f"{key} must be a finite number, got {value!r}")
        if isinstance(current, int):
            if number != int(number):
                raise InvalidInputError(f"{key} must be an integer, got {value!r}")
            return int(number)
        return number
    if isinstance(current, tuple):
        items = value
        if isinstance(value, str):
            items = [v for v in value.strip("()[] ").split(",") if v.strip()]
        if not isinstance(items, (list, tuple)) or len(items) != len(current):
            raise InvalidInputError(f"{key} must be a list of {len(current)} values, got {value!r}")
        return tuple(
            _coerce(f"{key}[{i}]", c, v)
            for i, (c, v) in enumerate(zip(current, items, strict=True))
        )
    if isinstance(current, str):
        if not isinstance(value, str):
            raise InvalidInputError(f"{key} must be a string, got {value!r}")
        return value
    raise InvalidInputError(f"{key} cannot be overridden (type {type(current).__name__})")


def apply_overrides(config: T, overrides: Mapping[str, Any], key_prefix: str = "") -> T:
    """A copy of ``config`` with dotted-path overrides applied (``{"stepping.alpha": 0.04}``).

    ``key_prefix`` is how the user wrote the keys before they reached ``config`` (e.g.
    ``"capture_point."``): error messages name the keys with it.
    """
    for dotted, value in overrides.items():
        config = _set_path(config, key_prefix + dotted, dotted.split("."), value)
    return config


def _set_path(node: Any, full_key: str, parts: list[str], value: Any) -> Any:
    if not dataclasses.is_dataclass(node) or isinstance(node, type):
        raise InvalidInputError(f"{full_key}: {parts[0]!r} is not a configuration group")
    names = [f.name for f in dataclasses.fields(node)]
    head = parts[0]
    if head not in names:
        prefix = full_key[: len(full_key) - len(".".join(parts))]
        raise UnknownNameError("configuration key", prefix + head, [prefix + n for n in names])
    current = getattr(node, head)
    if len(parts) == 1:
        if dataclasses.is_dataclass(current):
            raise InvalidInputError(f"{full_key} is a group; set one of its keys instead")
        new = _coerce(full_key, current, value)
    else:
        new = _set_path(current, full_key, parts[1:], value)
    return dataclasses.replace(node, **{head: new})


def flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables to dotted keys: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def parse_set_options(items: list[str]) -> dict[str, str]:
    """``["stepping.alpha=0.04"]`` -> ``{"stepping.alpha": "0.04"}``; rejects malformed items."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InvalidInputError(
                f"--set expects KEY=VALUE (e.g. stepping.alpha_stance_widths=0.25), got {item!r}"
            )
        out[key.strip()] = value.strip()
    return out


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, with a clear error if it is missing or malformed."""
    path = Path(path)
    try:
        if not path.is_file():
            raise InvalidInputError(f"file {_shown(path)!r} does not exist")
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise InvalidInputError(
            f"file {_shown(path)!r} cannot be read ({exc.strerror or type(exc).__name__})"
        ) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(
            f"{_shown(path)}: not UTF-8 text (byte {exc.start}); a TOML file must be UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "syntax error"
        raise InvalidInputError(f"{_shown(path)}: not valid TOML ({first})") from None


def _shown(path: Path) -> str:
    """A path as error messages show it (very long ones shortened)."""
    text = str(path)
    return text if len(text) <= 120 else text[:60] + "..." + text[-40:]


def to_dict(config: Any) -> dict[str, Any]:
    """A JSON-ready nested dict of a configuration tree."""
    return dataclasses.asdict(config)
