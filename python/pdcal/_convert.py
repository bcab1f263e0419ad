"""Conversions at the boundary of the engine (the Python side of bindings/convert.hpp):
choices by name, options structs from keyword arguments, array inputs."""
from __future__ import annotations

from typing import Any, TypeVar, Union

import numpy as np

E = TypeVar("E")
O = TypeVar("O")

#: A choice as users write it ("paper", "joint-axes", "bundle") or the ``_core`` enum itself.
Choice = Union[str, Any]


def choice(kind: type[E], value: Union[str, E]) -> E:
    """An engine choice (a ``_core`` enum) from the name users write (``"joint-axes"``,
    ``"bundle"``; case-insensitive) or the enum itself; an unknown name raises PdcalError."""
    if isinstance(value, kind):
        return value
    parsed: E = getattr(kind, "parse")(str(value))
    return parsed


def is_choice(value: Any) -> bool:
    return hasattr(type(value), "__members__") and hasattr(type(value), "parse")


def options(native: O, **given: Any) -> O:
    """Sets the given keyword arguments that are not None on an engine options struct (whose
    defaults are the engine's); a name for a choice field is parsed with :func:`choice`."""
    for name, value in given.items():
        if value is None:
            continue
        current = getattr(native, name)
        setattr(native, name, choice(type(current), value) if is_choice(current) else value)
    return native


def given(**kwargs: Any) -> dict[str, Any]:
    """The keyword arguments that are not None (the others take the engine's defaults)."""
    return {k: v for k, v in kwargs.items() if v is not None}


def rows(a: Any) -> np.ndarray:
    """An N x k float array for the engine (one row may be given as a 1-D array); the engine
    checks the shape and names the argument."""
    return np.atleast_2d(np.asarray(a, dtype=float))
