"""Frozen dataclass instances built without their ``__init__`` (the per-tick snapshots and results).

A frozen dataclass's generated ``__init__`` sets each field with ``object.__setattr__`` (about
0.1 µs a field); a control tick builds a dozen such objects with 4-23 fields each, a few µs of a
tick that should fit in 200 µs. :func:`frozen_from_fields` makes the same object by handing it its
``__dict__`` at once: it compares, prints, pickles and refuses assignment as one made by
``cls(**fields)`` does.
"""

from __future__ import annotations

from collections.abc import Callable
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


class LazyFields:
    """Mixin for a frozen dataclass some of whose fields may be left to be computed on first
    read (by :func:`frozen_with_lazy_fields`): fields that are only logged need not cost the
    control tick anything. Reading any of them computes them all, once; pickling and copying
    fill them in first, so they see a plain instance."""

    def __getattr__(self, name: str) -> Any:
        """A lazy field (only called for attributes not in the instance's ``__dict__``)."""
        lazy = self.__dict__.get("_lazy")
        if lazy is None or name not in lazy[0]:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        _, compute, args = lazy
        self.__dict__.update(compute(*args))
        del self.__dict__["_lazy"]
        return self.__dict__[name]

    def __getstate__(self) -> dict[str, Any]:
        """Every field with its value."""
        lazy = self.__dict__.get("_lazy")
        if lazy is not None:
            self.__getattr__(next(iter(lazy[0])))
        return dict(self.__dict__)


def frozen_with_lazy_fields(
    cls: type[T],
    fields: dict[str, Any],
    lazy: frozenset[str],
    compute: Callable[..., dict[str, Any]],
    *args: Any,
) -> T:
    """:func:`frozen_from_fields` of a :class:`LazyFields` class with the fields ``lazy``
    missing from ``fields``: ``compute(*args)`` returns them (a dict) on first read."""
    fields["_lazy"] = (lazy, compute, args)
    return frozen_from_fields(cls, fields)
