"""Identification of the geometric errors from laser-tracker measurements (mm, rad).

The engine does the work (``pdcal._core``); this module turns its result into a dataclass of
numpy arrays and reads and writes calibration files.

    cal = pdcal.identify("measurements.csv", method="bundle")
    cal.stats("after", "verify")["mean_position_mm"]
    pdcal.save_calibration(cal, "cal.json")
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import _core
from .mechanism import ERROR_NAMES, Mechanism

PathLike = Union[str, "os.PathLike[str]"]

METHODS = ("paper-linear", "linear", "bundle")
ROBUST_LOSSES = ("none", "huber", "cauchy")


@dataclass(frozen=True)
class PoseErrors:
    """Per configuration: |dp| (mm), the paper's |dOmega| (deg, Euler-angle differences incl.
    gamma) and over alpha, beta alone (deg)."""

    set: list[str]
    config: np.ndarray
    position_mm: np.ndarray
    orientation_deg: np.ndarray
    alpha_beta_deg: np.ndarray

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "PoseErrors":
        return PoseErrors(list(d["set"]), np.asarray(d["config"], dtype=int), np.asarray(d["position_mm"]),
                          np.asarray(d["orientation_deg"]), np.asarray(d["alpha_beta_deg"]))

    def mask(self, set_name: str = "") -> np.ndarray:
        s = np.asarray(self.set)
        return np.ones(len(s), dtype=bool) if not set_name else s == set_name

    def select(self, set: str) -> "PoseErrors":
        m = self.mask(set)
        return PoseErrors([s for s, k in zip(self.set, m) if k], self.config[m], self.position_mm[m],
                          self.orientation_deg[m], self.alpha_beta_deg[m])

    def stats(self, set_name: str = "") -> dict[str, float]:
        """Mean and max of each error over a set ("identify", "verify" or "" for all)."""
        m = self.mask(set_name)
        out: dict[str, float] = {}
        for k in ("position_mm", "orientation_deg", "alpha_beta_deg"):
            v = getattr(self, k)[m]
            out[f"mean_{k}"] = float(v.mean()) if v.size else 0.0
            out[f"max_{k}"] = float(v.max()) if v.size else 0.0
        return out


def _pose_errors(d: dict[str, Any]) -> PoseErrors:
    return PoseErrors.from_dict(d)


@dataclass(frozen=True)
class Calibration:
    """The result of an identification, also the calibration file (engine units: mm, rad)."""

    model: str
    method: str
    errors: np.ndarray  # (44,)
    identified: np.ndarray  # (44,) bool
    stddev: np.ndarray  # (44,), 0 where fixed
    identified_indices: np.ndarray  # (k,)
    covariance: np.ndarray  # (k, k) over the identified errors, index order
    correlation: np.ndarray  # (k, k)
    tracker_to_base: np.ndarray  # (4, 4): x_base = T x_tracker
    point_residuals_mm: np.ndarray  # (3 n_identify, 3): config-major, reflectors M1..M3
    rms_point_residual_mm: float
    registration_rms_mm: float
    rank: int
    before: PoseErrors  # measured vs target (after registration)
    after: PoseErrors  # measured vs the identified model's prediction
    predicted_sd: PoseErrors  # the covariance propagated to each predicted tool pose (sqrt of traces)
    summary: dict[str, Any]
    input_sha256: str
    options: dict[str, Any]
    native: Any = field(repr=False, compare=False)  # the engine's Calibration

    @property
    def identified_names(self) -> list[str]:
        return [ERROR_NAMES[i] for i in self.identified_indices]

    @property
    def fixed_names(self) -> list[str]:
        return [n for n, f in zip(ERROR_NAMES, self.identified) if not f]

    def stats(self, which: str = "after", set: str = "verify") -> dict[str, float]:
        """Mean and max errors of ``which`` ("before" or "after") over a set ("identify", "verify", "")."""
        return dict(self.native.stats(which, set))

    def to_json(self) -> str:
        return str(self.native.to_json())

    def summary_text(self) -> str:
        """The table the CLI prints: before/after on both sets and the solver summary."""
        return str(self.native.summary_text())


def _wrap(c: Any) -> Calibration:
    ident = np.asarray(c.identified, dtype=bool)
    return Calibration(
        model=c.model, method=c.method, errors=np.asarray(c.errors), identified=ident,
        stddev=np.asarray(c.stddev), identified_indices=np.asarray(c.identified_indices, dtype=int),
        covariance=np.asarray(c.covariance), correlation=np.asarray(c.correlation),
        tracker_to_base=np.asarray(c.tracker_to_base), point_residuals_mm=np.asarray(c.point_residuals_mm),
        rms_point_residual_mm=float(c.rms_point_residual_mm), registration_rms_mm=float(c.registration_rms_mm),
        rank=int(c.rank), before=_pose_errors(c.before), after=_pose_errors(c.after),
        predicted_sd=_pose_errors(c.predicted_sd), summary=dict(c.summary),
        input_sha256=str(c.input_sha256), options=json.loads(c.options_json) if c.options_json else {}, native=c)


@dataclass(frozen=True)
class Measurements:
    """A measurement table as arrays (engine units): one row per configuration and repeat."""

    set: Sequence[str]
    config: np.ndarray  # (N,) int
    repeat: np.ndarray  # (N,) int
    target: np.ndarray  # (N, 5) x y z (mm) alpha beta (rad) of {O2} in {O1}
    q: np.ndarray  # (N, 5) actuator commands (mm)
    points: np.ndarray  # (N, 9) reflector centres M1, M2, M3 in the tracker frame (mm)
    source: str = "<arrays>"


def identify_options(model: str = "paper", method: str = "bundle", robust: str = "none", robust_scale: float = 3.0,
                     drop_bad_triangles: bool = False, triangle_tolerance_mm: float = 0.5,
                     noise_a_mm: float = 0.015, noise_b_mm_per_m: float = 0.0005, max_iterations: int = 50,
                     identify_only: Optional[Sequence[str]] = None, threads: int = 0) -> Any:
    """The engine's IdentifyOptions (see identify())."""
    o = _core.IdentifyOptions()
    o.model = model
    o.method = method
    o.robust_loss = robust
    o.robust_scale = float(robust_scale)
    o.drop_bad_triangles = bool(drop_bad_triangles)
    o.triangle_tolerance_mm = float(triangle_tolerance_mm)
    o.noise_a_mm = float(noise_a_mm)
    o.noise_b_mm_per_m = float(noise_b_mm_per_m)
    o.max_iterations = int(max_iterations)
    o.identify_only = list(identify_only or [])
    o.threads = int(threads)
    return o


def identify(measurements: Union[PathLike, Measurements, Any], mechanism: Optional[Mechanism] = None,
             model: str = "paper", method: str = "bundle", robust: str = "none", robust_scale: float = 3.0,
             drop_bad_triangles: bool = False, triangle_tolerance_mm: float = 0.5, noise_a_mm: float = 0.015,
             noise_b_mm_per_m: float = 0.0005, max_iterations: int = 50,
             identify_only: Optional[Sequence[str]] = None, threads: int = 0) -> Calibration:
    """Identifies the geometric errors.

    measurements: a measurement CSV path, a :class:`Measurements`, or an object with a
    ``measurements_csv`` attribute (a simulation result). method: paper-linear (one step of the
    paper's Eq. 36), linear (weighted, iterated Gauss-Newton on the exact model) or bundle
    (Ceres on the reflector points with the tracker pose free). robust: none, huber or cauchy
    (bundle), scale in sigmas. Tracker noise: sigma = noise_a_mm + noise_b_mm_per_m * distance.
    """
    mech = mechanism if mechanism is not None else Mechanism()
    o = identify_options(model, method, robust, robust_scale, drop_bad_triangles, triangle_tolerance_mm,
                         noise_a_mm, noise_b_mm_per_m, max_iterations, identify_only, threads)
    if isinstance(measurements, Measurements):
        pts = np.ascontiguousarray(np.asarray(measurements.points, dtype=float))
        c = _core.identify_arrays(mech, list(measurements.set), np.asarray(measurements.config, dtype=np.int32),
                                  np.asarray(measurements.repeat, dtype=np.int32),
                                  np.ascontiguousarray(np.asarray(measurements.target, dtype=float)),
                                  np.ascontiguousarray(np.asarray(measurements.q, dtype=float)), pts,
                                  measurements.source, o)
    elif hasattr(measurements, "measurements_csv"):
        c = _core.identify_text(mech, str(measurements.measurements_csv), "<simulation>", o)
    else:
        c = _core.identify_file(mech, os.fspath(measurements), o)
    return _wrap(c)


def load_calibration(path: PathLike) -> Calibration:
    """Reads a calibration file (format pdcal-calibration, version 1); errors name the key."""
    return _wrap(_core.read_calibration(os.fspath(path)))


def calibration_from_json(text: str, source: str = "<text>") -> Calibration:
    return _wrap(_core.calibration_from_json(text, source))


def save_calibration(calibration: Calibration, path: PathLike) -> None:
    """Writes the calibration file whole (or not at all)."""
    _core.write_calibration(calibration.native, os.fspath(path))
