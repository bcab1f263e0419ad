"""Inverse and forward kinematics, the tool pose and the workspace check (mm, rad)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from . import _core
from ._convert import Choice, choice, error_vector, given, options, rows
from .mechanism import Mechanism


def _kin(mechanism: Optional[Mechanism], errors: Optional[np.ndarray], model: Optional[Choice] = None,
         check_limits: Optional[bool] = None, threads: Optional[int] = None) -> Any:
    """The engine's Kinematics; arguments left None take the engine's defaults (KinematicsOptions)."""
    mech = mechanism if mechanism is not None else Mechanism()
    e = np.zeros(_core.NUM_ERRORS) if errors is None else error_vector(errors)
    o = options(_core.KinematicsOptions(), model=model, check_limits=check_limits, threads=threads)
    return _core.Kinematics(mech, e, o)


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
    summary: _core.WorkspaceSummary
    table: np.ndarray  # (N, 15): pose(5) gamma q(5) edf2 edf3 condition status

    @property
    def text(self) -> str:
        return self.summary.text


def ik(poses: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None,
       model: Optional[Choice] = None, check_limits: Optional[bool] = None, threads: Optional[int] = None) -> IkResult:
    """Poses X' = [x y z alpha beta] (N x 5, mm and rad) -> gamma and q = [g1..g5]. Options
    left None take the engine's defaults (paper model, limits checked, all cores)."""
    out = _kin(mechanism, errors, model, check_limits, threads).ik(rows(poses, "poses"))
    return IkResult(gamma=out[:, 0].copy(), q=out[:, 1:].copy())


def fk(q: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None,
       model: Optional[Choice] = None, check_limits: Optional[bool] = None, starts: Optional[np.ndarray] = None,
       threads: Optional[int] = None) -> FkResult:
    """Actuator commands (N x 5, mm) -> the pose of {O2} and the tool pose in the base frame."""
    k = _kin(mechanism, errors, model, check_limits, threads)
    X = k.fk(rows(q, "q"), None if starts is None else rows(starts, "starts"))
    return FkResult(X=X, tool=k.tool_pose(X))


def tool_pose(X: np.ndarray, mechanism: Optional[Mechanism] = None, errors: Optional[np.ndarray] = None) -> np.ndarray:
    """Poses of {O2} (N x 6) -> tool poses in the base frame (N x 6)."""
    return np.asarray(_kin(mechanism, errors).tool_pose(rows(X, "X")))


def workspace_grid(mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """The candidate grid (N x 5, mm and rad), x slowest: 304,920 rows for the reference."""
    return np.asarray(_core.workspace_grid(mechanism if mechanism is not None else Mechanism()))


def workspace_check(mechanism: Optional[Mechanism] = None, model: Optional[Choice] = None,
                    threads: Optional[int] = None, progress: Optional[Callable[[float], None]] = None) -> WorkspaceResult:
    """Reachability, actuator limits and conditioning over the grid (None: the engine's
    defaults, paper model and all cores)."""
    kw = given(model=None if model is None else choice(_core.StructuralModel, model), threads=threads)
    w = _core.check_workspace(mechanism if mechanism is not None else Mechanism(), progress=progress, **kw)
    return WorkspaceResult(summary=w.summary, table=np.asarray(w.table))
