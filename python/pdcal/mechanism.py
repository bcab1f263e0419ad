"""The mechanism and its 44 geometric errors (engine units: mm and rad)."""
from __future__ import annotations

import json
import os
from typing import Mapping, Optional, Union

import numpy as np

from . import _core

Mechanism = _core.Mechanism
#: A mechanism described by a URDF file and its closures' YAML file (docs/mechanisms.md):
#: ``DescribedMechanism.from_file("hexapod")`` or ``DescribedMechanism.from_file("x.urdf")``.
DescribedMechanism = _core.DescribedMechanism



def reference_from_file(path: Union[str, "os.PathLike[str]"]) -> Mechanism:
    """A mechanism JSON file (the reference mechanism's kind); a description is a PdcalError."""
    m = Mechanism.from_file(os.fspath(path))
    if not isinstance(m, Mechanism):
        raise _core.PdcalError(f"{os.fspath(path)}: a described mechanism; this takes a mechanism JSON file")
    return m


#: The 44 geometric errors in the paper's order.
ERROR_NAMES: list[str] = list(_core.error_names())
_IS_ANGLE: list[bool] = list(_core.error_is_angle())


def error_keys() -> list[str]:
    """File keys of the 44 errors: ``g1_mm`` ... ``phi1_deg`` ..."""
    return [_core.error_key(i) for i in range(_core.NUM_ERRORS)]


def errors_from_dict(errors: Mapping[str, float], source: str = "<dict>") -> np.ndarray:
    """A 44-vector (mm, rad) from ``{"g1_mm": 0.1, "phi1_deg": 0.01}``; names not given are zero."""
    return np.asarray(_core.errors_from_json(json.dumps({"errors": dict(errors)}), source))


def errors_to_dict(errors: np.ndarray) -> dict[str, float]:
    """The file form (mm, degrees) of a 44-vector."""
    return dict(json.loads(_core.errors_to_json(np.asarray(errors, dtype=float)))["errors"])


def load_errors(path: Optional[Union[str, "os.PathLike[str]"]]) -> np.ndarray:
    """Reads an errors JSON file; None gives zeros."""
    if path is None:
        return np.zeros(_core.NUM_ERRORS)
    return np.asarray(_core.read_errors(str(path)))


def random_errors(seed: int, length_mm: float = 0.2, angle_deg: float = 0.02) -> np.ndarray:
    """Errors drawn uniformly as the paper draws them (seeded, platform independent)."""
    return np.asarray(_core.random_errors(seed, length_mm, angle_deg))

