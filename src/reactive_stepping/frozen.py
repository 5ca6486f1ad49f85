"""Frozen dataclass instances built without their ``__init__`` (the per-tick snapshots and results).

A frozen dataclass's generated ``__init__`` sets each field with ``object.__setattr__`` (about
0.1 µs a field); a control tick builds a dozen such objects with 4-23 fields each, a few µs of a
tick that should fit in 200 µs. :func:`frozen_from_fields` makes the same object by handing it its
``__dict__`` at once: it compares, prints, pickles and refuses assignment as one made by
``cls(**fields)`` does.
"""

from __future__ import annotations

from typing import Any, TypeVar

T = TypeVar("T")


def frozen_from_fields(cls: type[T], fields: dict[str, Any]) -> T:
    """What ``cls(**fields)`` makes, for a frozen dataclass ``cls`` without ``__post_init__``.

    ``fields`` must hold every field of ``cls`` (defaults are not filled in) and becomes the
    instance's ``__dict__`` (do not reuse it).
    """
    instance = object.__new__(cls)
    object.__setattr__(instance, "__dict__", fields)
    return instance
