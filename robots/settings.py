"""Settings as flat frozen dataclasses, checked by one field validator.

Every tuning dataclass of armguard (:class:`~controllers.LocalSettings`,
:class:`~controllers.SingleStepSettings`, :class:`~avoidance.OptimizeSettings`) declares each field
with :func:`setting`, which says what the field holds (a positive number, an integer of at least
some value, a pair of positive gains, a flag) and its unit; :func:`check_settings`, called from
``__post_init__``, checks and normalises every field the same way and raises
:class:`~robots.errors.InvalidParameter` naming the field. Sweeps address fields by name
(``dataclasses.fields``), so the classes stay flat.

:func:`aliases` keeps an old field name working after a rename: the constructor (and so
``dataclasses.replace``) takes it, and it reads as a property.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["KINDS", "aliases", "check_settings", "setting"]

#: What a field may hold: ``"positive"`` (a finite number > 0), ``"nonnegative"`` (>= 0),
#: ``"count"`` (an integer >= ``low``, default 1), ``"gains"`` (two positive rates), ``"flag"``,
#: ``"fraction"`` (a number in (0, 1]).
KINDS = ("positive", "nonnegative", "count", "gains", "flag", "fraction")

T = TypeVar("T")


def setting(default: Any, kind: str, unit: str = "", *, low: int = 1) -> Any:
    """A settings field: its default, what it holds (:data:`KINDS`) and its unit.

    Args:
        default: The default value.
        kind: One of :data:`KINDS`.
        unit: Its SI unit (``"m"``, ``"1/s"``...), for tables and figures; ``""`` if none.
        low: The smallest value of a ``"count"``.
    """
    if kind not in KINDS:
        raise ValueError(f"setting kind {kind!r} is not one of {KINDS}")
    return dataclasses.field(default=default, metadata={"kind": kind, "unit": unit, "low": low})


def check_settings(obj: Any) -> None:
    """Check and normalise every field of the frozen dataclass ``obj`` (see :func:`setting`).

    Numbers become floats, gains a tuple of two floats, counts stay ints.

    Raises:
        InvalidParameter: the first bad field, named, with what is valid.
    """
    for f in dataclasses.fields(obj):
        if "kind" not in f.metadata:
            continue
        value = getattr(obj, f.name)
        checked = _CHECKS[f.metadata["kind"]](f.name, value, f.metadata)
        object.__setattr__(obj, f.name, checked)


def _positive(name: str, value: Any, meta: dict) -> float:
    return as_scalar(name, value, low=0.0, low_open=True)


def _nonnegative(name: str, value: Any, meta: dict) -> float:
    return as_scalar(name, value, low=0.0)


def _fraction(name: str, value: Any, meta: dict) -> float:
    return as_scalar(name, value, low=0.0, high=1.0, low_open=True)


def _count(name: str, value: Any, meta: dict) -> int:
    low = meta["low"]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise InvalidParameter(name, value, f"an integer >= {low}")
    return int(value)


def _gains(name: str, value: Any, meta: dict) -> tuple[float, float]:
    pair = as_vector(name, value, 2)
    if np.any(pair <= 0.0):
        raise InvalidParameter(name, value, "two positive rates (1/s)")
    return float(pair[0]), float(pair[1])


def _flag(name: str, value: Any, meta: dict) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidParameter(name, value, "True or False")
    return bool(value)


_CHECKS: dict[str, Callable[[str, Any, dict], Any]] = {
    "positive": _positive,
    "nonnegative": _nonnegative,
    "count": _count,
    "gains": _gains,
    "flag": _flag,
    "fraction": _fraction,
}


def aliases(**old_to_new: str) -> Callable[[type[T]], type[T]]:
    """Keep old field names of a settings class working (``old="new"``).

    The constructor takes the old keyword (it wins over the new one when both are given, as
    ``dataclasses.replace`` passes every field), and the old name reads the new field. Sweeps
    and ``dataclasses.fields`` see only the new names.
    """

    def decorate(cls: type[T]) -> type[T]:
        init = cls.__init__

        @functools.wraps(init)
        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:  # noqa: N807
            for old, new in old_to_new.items():
                if old in kwargs:
                    kwargs[new] = kwargs.pop(old)
            init(self, *args, **kwargs)

        cls.__init__ = __init__  # type: ignore[method-assign]
        for old, new in old_to_new.items():
            setattr(cls, old, property(lambda self, _new=new: getattr(self, _new)))
        cls.ALIASES = dict(old_to_new)  # type: ignore[attr-defined]
        return cls

    return decorate
