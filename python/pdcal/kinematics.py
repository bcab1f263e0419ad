"""Inverse and forward kinematics, the tool pose and the workspace check (mm, rad)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from . import _core
from .mechanism import Mechanism


def _kin(mechanism: Optional[Mechanism], errors: Optional[np.ndarray], model: str,
         check_limits: bool = True, threads: int = 0) -> Any:
    mech = mechanism if mechanism is not None else Mechanism()
    e = np.zeros(_core.NUM_ERRORS) if errors is None else np.asarray(errors, dtype=float)
    return _core.Kinematics(mech, e, model, check_limits, threads)


def _rows(a: np.ndarray, k: int, name: str) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(a, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != k:
        raise _core.PdcalError(f"{name}: expected an N x {k} array, got shape {np.shape(a)}")
    return np.ascontiguousarray(arr)


@dataclass(frozen=True)
class IkResult:
    """Inverse kinematics of N poses: the parasitic rotation and the actuator commands."""

    gamma: np.ndarray  # (N,) rad
    q: np.ndarray  # (N, 5) mm


@dataclass(frozen=True)
class FkResult:
    """Forward kinematics of N command sets."""

    X: np.ndarray  # (N, 6) pose of {O2} in {O1}: x y z (mm), alpha beta gamma (rad)
    tool: np.ndarray  # (N, 6) tool pose {O3} in the base frame {O1'}


@dataclass(frozen=True)
class WorkspaceResult:
    summary: dict[str, Any]
    table: np.ndarray  # (N, 15): pose(5) gamma q(5) edf2 edf3 condition status

    @property
    def text(self) -> str:
        return str(self.summary["text"])


def ik(poses: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None,
       model: str = "paper", check_limits: bool = True, threads: int = 0) -> IkResult:
    """Poses X' = [x y z alpha beta] (N x 5, mm and rad) -> gamma and q = [g1..g5]."""
    out = _kin(mechanism, errors, model, check_limits, threads).ik(_rows(poses, 5, "poses"))
    return IkResult(gamma=out[:, 0].copy(), q=out[:, 1:].copy())


def fk(q: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None,
       model: str = "paper", check_limits: bool = True, starts: Optional[np.ndarray] = None,
       threads: int = 0) -> FkResult:
    """Actuator commands (N x 5, mm) -> the pose of {O2} and the tool pose in the base frame."""
    k = _kin(mechanism, errors, model, check_limits, threads)
    s = None if starts is None else _rows(starts, 6, "starts")
    X = k.fk(_rows(q, 5, "q"), s)
    return FkResult(X=X, tool=k.tool_pose(X))


def tool_pose(X: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None) -> np.ndarray:
    """Poses of {O2} (N x 6) -> tool poses in the base frame (N x 6)."""
    return np.asarray(_kin(mechanism, errors, "paper").tool_pose(_rows(X, 6, "X")))


def workspace_grid(mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """The candidate grid (N x 5, mm and rad), x slowest: 304,920 rows for the reference."""
    return np.asarray(_core.workspace_grid(mechanism if mechanism is not None else Mechanism()))


def workspace_check(mechanism: Optional[Mechanism] = None, model: str = "paper", threads: int = 0,
                    progress: Optional[Callable[[float], None]] = None) -> WorkspaceResult:
    """Reachability, actuator limits and conditioning over the grid."""
    summary, table = _core.check_workspace(mechanism if mechanism is not None else Mechanism(), model, threads, progress)
    return WorkspaceResult(summary=dict(summary), table=np.asarray(table))
