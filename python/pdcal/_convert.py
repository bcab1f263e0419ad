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


def rows(a: Any, what: str = "array", finite: bool = True) -> np.ndarray:
    """An N x k float array for the engine (one row may be given as a 1-D array); the engine
    checks the shape and names the argument. Anything that is not real numbers (strings,
    objects, complex numbers), and NaN or infinite values (unless finite is False: cells that may
    be empty), are a PdcalError naming the row."""
    from ._core import PdcalError

    try:
        arr = np.asarray(a)
    except ValueError as e:  # ragged nested lists
        raise PdcalError(f"{what}: expected an N x k array of numbers: {e}") from None
    if arr.dtype.kind not in "biuf":
        raise PdcalError(f"{what}: expected an array of real numbers, got dtype {arr.dtype}")
    out = np.atleast_2d(arr.astype(float, copy=False))
    if out.ndim != 2:
        raise PdcalError(f"{what}: expected an N x k array, got shape {arr.shape}")
    if finite and not np.isfinite(out).all():
        bad = int(np.argwhere(~np.isfinite(out))[0][0])
        raise PdcalError(f"{what}: row {bad} is not finite (NaN or infinite)")
    return out


def error_vector(e: Any) -> np.ndarray:
    """The 44 geometric errors as the engine takes them; another shape is a PdcalError (the
    engine checks the values)."""
    from ._core import NUM_ERRORS, PdcalError

    out = rows(e, "errors", finite=False)
    if out.shape != (1, NUM_ERRORS):
        raise PdcalError(f"errors: expected {NUM_ERRORS} values, got an array of shape {np.shape(e)}")
    return out[0]
