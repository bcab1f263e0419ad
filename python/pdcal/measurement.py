"""Measurement processing: the measurement CSV, three reflectors -> tool pose (Eq. 38),
repeats averaged, and the SVD registration of the tracker frame (Eqs. 39-44). mm and rad."""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np

from . import _core
from .identification import Measurements
from .mechanism import Mechanism

PathLike = Union[str, "os.PathLike[str]"]


def read_measurements(path: PathLike) -> Measurements:
    """Reads a measurement CSV (any column order; errors name the file, line and column)."""
    d = _core.read_measurements(os.fspath(path))
    return Measurements(set=list(d["set"]), config=np.asarray(d["config"]), repeat=np.asarray(d["repeat"]),
                        target=np.asarray(d["target"]), q=np.asarray(d["q"]), points=np.asarray(d["points"]),
                        source=str(d["source"]))


def tool_pose_from_reflectors(points: np.ndarray, mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """The 4x4 pose of the tool frame {O3} in the tracker frame from M1, M2, M3 (9 values, mm)."""
    layout = (mechanism if mechanism is not None else Mechanism()).reflectors
    return np.asarray(_core.tool_pose_from_reflectors(np.asarray(points, dtype=float).reshape(9), layout))


@dataclass(frozen=True)
class ConfigMeasurement:
    set: str
    config: int
    target: np.ndarray
    q: np.ndarray
    n_repeats: int
    n_rejected: int
    mean_points: np.ndarray  # (3, 3) columns M1..M3, tracker frame
    tool_pose_tracker: np.ndarray  # (4, 4)
    spread_mm: float
    lines: list[int]
    triangle_deviation_mm: list[float]


def average_repeats(path: PathLike, mechanism: Optional[Mechanism] = None, triangle_tolerance_mm: float = 0.5,
                    drop_bad_triangles: bool = False) -> list[ConfigMeasurement]:
    """Repeats averaged per configuration (identify first, then verify), with their spread."""
    layout = (mechanism if mechanism is not None else Mechanism()).reflectors
    out: list[Any] = _core.average_repeats(os.fspath(path), layout, triangle_tolerance_mm, drop_bad_triangles)
    return [ConfigMeasurement(set=str(d["set"]), config=int(d["config"]), target=np.asarray(d["target"]),
                              q=np.asarray(d["q"]), n_repeats=int(d["n_repeats"]), n_rejected=int(d["n_rejected"]),
                              mean_points=np.asarray(d["mean_points"]), tool_pose_tracker=np.asarray(d["tool_pose_tracker"]),
                              spread_mm=float(d["spread_mm"]), lines=list(d["lines"]),
                              triangle_deviation_mm=list(d["triangle_deviation_mm"])) for d in out]


@dataclass(frozen=True)
class Registration:
    T: np.ndarray  # (4, 4): x_base = T x_tracker
    residuals_mm: np.ndarray
    rms_mm: float
    max_mm: float


def register_points(tracker_points: np.ndarray, base_points: np.ndarray) -> Registration:
    """Rigid transform (det +1) mapping tracker points (N x 3) onto base points (N x 3)."""
    t = np.ascontiguousarray(np.asarray(tracker_points, dtype=float).T)
    b = np.ascontiguousarray(np.asarray(base_points, dtype=float).T)
    T, res, rms, mx = _core.register_points(t, b)
    return Registration(np.asarray(T), np.asarray(res), float(rms), float(mx))
