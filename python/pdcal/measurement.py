"""Measurement processing: the measurement CSV, three reflectors -> tool pose (Eq. 38),
repeats averaged, and the SVD registration of the tracker frame (Eqs. 39-44). mm and rad."""
from __future__ import annotations

import os
import warnings
from typing import Optional, Union

import numpy as np

from . import _core
from ._files import write_text
from .identification import Measurements
from .mechanism import Mechanism

PathLike = Union[str, "os.PathLike[str]"]

#: One configuration with its repeats averaged (the engine's): set, config, target, q,
#: n_repeats, n_rejected, mean_points (3 x 3, columns M1..M3, tracker frame),
#: tool_pose_tracker (4 x 4), spread_mm, lines and the triangle check of each line.
ConfigMeasurement = _core.ConfigMeasurement
#: A rigid registration (the engine's): T (4 x 4, x_base = T x_tracker), residuals_mm, rms_mm, max_mm.
Registration = _core.Registration


def read_measurements(path: PathLike) -> Measurements:
    """Reads a measurement CSV (any column order; errors name the file, line and column)."""
    t = _core.read_measurements(os.fspath(path))
    return Measurements(set=list(t.set), config=np.asarray(t.config), repeat=np.asarray(t.repeat),
                        target=np.asarray(t.target), q=np.asarray(t.q), points=np.asarray(t.points), source=t.source)


def import_points(points: PathLike, plan: PathLike, output: Optional[PathLike] = None, *,
                  pattern: str = "C{config}_R{repeat}_P{reflector}", units: str = "",
                  allow_missing: bool = False, mechanism: Optional[Mechanism] = None, order: str = "auto",
                  repeats: int = 0) -> Measurements:
    """A tracker's point list (name, x, y, z [, time [s]] [, sigma]), Leica CSV export,
    SpatialAnalyzer export or plain x,y,z list (docs/tracker-import.md) measured on `plan` (a plan
    CSV; its drift_check rows are set drift): the measurements, written to `output` when given.
    Point names follow `pattern` ({config}: the plan's row, {repeat}, {reflector} 1..3); `order`
    "plan" (or "auto" on an export without names) maps the rows in measurement order (plan row,
    repeat, reflector; `repeats` per row, 0: from the count); units mm, m or in ('' = the
    header's, else mm); the units are checked against the reflector layout of ``mechanism``
    (default: the reference). Errors name the file and line; notes (rows flagged Delete, unused
    columns, a flagged U(95)) are warnings (UserWarning)."""
    layout = (mechanism if mechanism is not None else Mechanism()).reflectors
    t = _core.import_points(os.fspath(points), os.fspath(plan), pattern, units, allow_missing,
                            np.asarray(layout, dtype=float), order, repeats)
    for note in t.notes:
        warnings.warn(f"import-points: {note}", UserWarning, stacklevel=2)
    if output is not None:
        write_text(output, t.to_csv())
    return Measurements(set=list(t.set), config=np.asarray(t.config), repeat=np.asarray(t.repeat),
                        target=np.asarray(t.target), q=np.asarray(t.q), points=np.asarray(t.points), source=t.source)


def tool_pose_from_reflectors(points: np.ndarray, mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """The 4x4 pose of the tool frame {O3} in the tracker frame from M1, M2, M3 (9 values, mm)."""
    layout = (mechanism if mechanism is not None else Mechanism()).reflectors
    return np.asarray(_core.tool_pose_from_reflectors(np.asarray(points, dtype=float).reshape(9), layout))


def average_repeats(path: PathLike, mechanism: Optional[Mechanism] = None,
                    triangle_tolerance_mm: Optional[float] = None,
                    drop_bad_triangles: bool = False) -> list[ConfigMeasurement]:
    """Repeats averaged per configuration (identify first, then verify), with their spread;
    the triangle tolerance defaults to the engine's (IdentifyOptions)."""
    layout = (mechanism if mechanism is not None else Mechanism()).reflectors
    tol = _core.IdentifyOptions().triangle_tolerance_mm if triangle_tolerance_mm is None else triangle_tolerance_mm
    return list(_core.average_repeats(os.fspath(path), layout, tol, drop_bad_triangles))


def register_points(tracker_points: np.ndarray, base_points: np.ndarray) -> Registration:
    """Rigid transform (det +1) mapping tracker points (N x 3) onto base points (N x 3)."""
    t = np.asarray(tracker_points, dtype=float).T
    b = np.asarray(base_points, dtype=float).T
    return _core.register_points(t, b)
