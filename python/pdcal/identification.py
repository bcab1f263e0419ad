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
import warnings
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import _core
from ._convert import Choice, options, rows
from .mechanism import ERROR_NAMES, Mechanism

PathLike = Union[str, "os.PathLike[str]"]

#: The identification methods by name, in the engine's order.
METHODS = tuple(str(v) for v in _core.IdentifyMethod.__members__.values())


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
    def from_native(p: _core.PoseErrors) -> "PoseErrors":
        return PoseErrors(list(p.set), np.asarray(p.config, dtype=int), np.asarray(p.position_mm),
                          np.asarray(p.orientation_deg), np.asarray(p.alpha_beta_deg))

    def native(self) -> _core.PoseErrors:
        return _core.PoseErrors(list(self.set), [int(c) for c in self.config], self.position_mm,
                                self.orientation_deg, self.alpha_beta_deg)

    def mask(self, set_name: str = "") -> np.ndarray:
        s = np.asarray(self.set)
        return np.ones(len(s), dtype=bool) if not set_name else s == set_name

    def select(self, set: str) -> "PoseErrors":
        m = self.mask(set)
        return PoseErrors([s for s, k in zip(self.set, m) if k], self.config[m], self.position_mm[m],
                          self.orientation_deg[m], self.alpha_beta_deg[m])

    def stats(self, set_name: str = "") -> dict[str, float]:
        """Mean and max of each error over a set ("identify", "verify" or "" for all): the
        engine's error_stats."""
        return stats_dict(_core.error_stats(self.native(), set_name))


def stats_dict(s: _core.ErrorStats) -> dict[str, float]:
    """ErrorStats as a dict (mean_position_mm, max_position_mm, ...)."""
    return {str(k): float(v) for k, v in s.as_dict().items()}


#: The keys of stats_dict, in order.
STAT_KEYS: tuple[str, ...] = tuple(stats_dict(_core.ErrorStats()))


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
    predicted_mean: PoseErrors  # the expected |dp|, |dOmega| of that Gaussian prediction
    summary: _core.SolverSummary
    input_sha256: str
    options: dict[str, Any]
    native: _core.Calibration = field(repr=False, compare=False)  # the engine's Calibration

    @property
    def identified_names(self) -> list[str]:
        return [ERROR_NAMES[i] for i in self.identified_indices]

    @property
    def fixed_names(self) -> list[str]:
        return [n for n, f in zip(ERROR_NAMES, self.identified) if not f]

    @property
    def fixed_source(self) -> dict[str, str]:
        """Where each fixed error's value comes from, by bare name (file key ``fixed``):
        "registration" (a base-frame error set by the registration), "linear" (the bundle's,
        taken over from its linear start), "nominal" (held at 0); "" when the file does not say.
        Not estimates of this calibration."""
        src = list(self.native.fixed_source)
        return {n: src[i] for i, n in enumerate(ERROR_NAMES) if not self.identified[i]}

    @property
    def outliers(self) -> list[dict[str, Any]]:
        """Points rejected as gross outliers: config, repeat, reflector (1..3), line, sigmas."""
        return [{"config": o.config, "repeat": o.repeat, "reflector": o.reflector, "line": o.line, "sigmas": o.sigmas}
                for o in self.native.outliers]

    @property
    def observations(self) -> Any:
        """What of the identify set was observed (_core.Observations: counts and notes)."""
        return self.native.observations

    def stats(self, which: str = "after", set: str = "verify") -> dict[str, float]:
        """Mean and max errors of ``which`` ("before" or "after") over a set ("identify", "verify", "")."""
        return stats_dict(self.native.stats(which, set))

    def to_json(self) -> str:
        return self.native.to_json()

    def summary_text(self) -> str:
        """The table the CLI prints: before/after on both sets and the solver summary."""
        return self.native.summary_text()


def wrap_calibration(c: _core.Calibration) -> Calibration:
    """The engine's Calibration as the dataclass (numpy arrays)."""
    return Calibration(
        model=str(c.model), method=c.method, errors=np.asarray(c.errors), identified=np.asarray(c.identified, dtype=bool),
        stddev=np.asarray(c.stddev), identified_indices=np.asarray(c.identified_indices, dtype=int),
        covariance=np.asarray(c.covariance), correlation=np.asarray(c.correlation),
        tracker_to_base=np.asarray(c.tracker_to_base), point_residuals_mm=np.asarray(c.point_residuals_mm),
        rms_point_residual_mm=float(c.rms_point_residual_mm), registration_rms_mm=float(c.registration_rms_mm),
        rank=int(c.rank), before=PoseErrors.from_native(c.before), after=PoseErrors.from_native(c.after),
        predicted_sd=PoseErrors.from_native(c.predicted_sd), predicted_mean=PoseErrors.from_native(c.predicted_mean),
        summary=c.summary,
        input_sha256=c.input_sha256, options=json.loads(c.options_json) if c.options_json else {}, native=c)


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


NoiseModel = Union[str, Any]  # "estimated" | "fixed" | "anisotropic" | "isotropic" | a _core.TrackerNoise


def tracker_noise(kind: Optional[Choice] = None, *, a_mm: Optional[float] = None, b_mm_per_m: Optional[float] = None,
                  transverse_a_mm: Optional[float] = None, transverse_b_mm_per_m: Optional[float] = None,
                  radial_a_mm: Optional[float] = None, radial_b_mm_per_m: Optional[float] = None) -> Any:
    """The tracker's point noise model (_core.TrackerNoise): anisotropic (default: transverse
    15 um + 6 um/m, radial 5 um + 0.5 um/m) or isotropic (a + b * distance on each coordinate)."""
    return options(_core.TrackerNoise(), kind=kind, a_mm=a_mm, b_mm_per_m=b_mm_per_m, transverse_a_mm=transverse_a_mm,
                   transverse_b_mm_per_m=transverse_b_mm_per_m, radial_a_mm=radial_a_mm,
                   radial_b_mm_per_m=radial_b_mm_per_m)


def set_noise_model(native: Any, model: Optional[NoiseModel]) -> None:
    """Sets a noise model given by kind name or as a TrackerNoise on native (a TrackerNoise)."""
    if model is None:
        return
    if not isinstance(model, _core.TrackerNoise):
        options(native, kind=model)
        return
    for name in ("kind", "a_mm", "b_mm_per_m", "transverse_a_mm", "transverse_b_mm_per_m", "radial_a_mm",
                 "radial_b_mm_per_m"):
        setattr(native, name, getattr(model, name))


def identify_options(model: Optional[Choice] = None, method: Optional[Choice] = None, robust: Optional[str] = None,
                     robust_scale: Optional[float] = None, drop_bad_triangles: Optional[bool] = None,
                     triangle_tolerance_mm: Optional[float] = None, noise_a_mm: Optional[float] = None,
                     noise_b_mm_per_m: Optional[float] = None, max_iterations: Optional[int] = None,
                     identify_only: Optional[Sequence[str]] = None, threads: Optional[int] = None, *,
                     noise_model: Optional[NoiseModel] = None,
                     keep_outliers: Optional[bool] = None, fit: Optional[Choice] = None,
                     prior: Optional[PathLike] = None, drift_rotation: Optional[bool] = None,
                     drift_warning_mm: Optional[float] = None,
                     compute_covariance: Optional[bool] = None) -> _core.IdentifyOptions:
    """The engine's IdentifyOptions (see identify()); arguments left None keep the engine's defaults.
    ``fit``: "physical" or "paper"; ``prior``: a tolerances file (maximum a posteriori bundle)."""
    o = options(_core.IdentifyOptions(), model=model, method=method, fit=fit, robust_loss=robust, robust_scale=robust_scale,
                drop_bad_triangles=drop_bad_triangles, triangle_tolerance_mm=triangle_tolerance_mm,
                max_iterations=max_iterations, identify_only=None if identify_only is None else list(identify_only),
                threads=threads, reject_outliers=None if keep_outliers is None else not keep_outliers,
                compute_covariance=compute_covariance)
    if noise_model is not None:  # the CLI's rule: estimated (the default), else the model as given
        o.estimate_noise = isinstance(noise_model, str) and noise_model == "estimated"
    set_noise_model(o.noise, "anisotropic" if noise_model in ("estimated", "fixed") else noise_model)
    options(o.noise, a_mm=noise_a_mm, b_mm_per_m=noise_b_mm_per_m)
    if prior is not None:
        o.prior = _core.read_tolerances(os.fspath(prior))
    o.drift = options(o.drift, rotation=drift_rotation, warning_mm=drift_warning_mm)
    return o


def identify(measurements: Union[PathLike, Measurements, Any], mechanism: Optional[Mechanism] = None,
             model: Optional[Choice] = None, method: Optional[Choice] = None, robust: Optional[str] = None,
             robust_scale: Optional[float] = None, drop_bad_triangles: Optional[bool] = None,
             triangle_tolerance_mm: Optional[float] = None, noise_a_mm: Optional[float] = None,
             noise_b_mm_per_m: Optional[float] = None, max_iterations: Optional[int] = None,
             identify_only: Optional[Sequence[str]] = None, threads: Optional[int] = None,
             options: Optional[_core.IdentifyOptions] = None, *, noise_model: Optional[NoiseModel] = None,
             keep_outliers: Optional[bool] = None, fit: Optional[Choice] = None,
             prior: Optional[PathLike] = None, drift_rotation: Optional[bool] = None,
             drift_warning_mm: Optional[float] = None, compute_covariance: Optional[bool] = None) -> Calibration:
    """Identifies the geometric errors.

    measurements: a measurement CSV path, a :class:`Measurements`, or an object with a
    ``measurements_csv`` attribute (a simulation result). method: paper-linear (one step of the
    paper's Eq. 36), linear (weighted, iterated Gauss-Newton on the exact model) or bundle
    (Ceres on the reflector points with the tracker pose free; the default). robust: none,
    huber or cauchy (bundle), scale in sigmas. Tracker noise: noise_model "estimated" (the
    default: the bundle estimates the radial and transverse components from the campaign, the
    anisotropic datasheet as start and prior; ``calibration.native.noise`` has them and the
    global test), "fixed" or "anisotropic" (the datasheet's radial and transverse parts as given),
    "isotropic" (sigma = noise_a_mm + noise_b_mm_per_m * distance), or a :func:`tracker_noise`
    (fixed). The bundle rejects gross outliers unless
    keep_outliers. Reflector cells may be NaN (not observed). Arguments left None keep the
    engine's defaults (or those of ``options``, an IdentifyOptions). fit: physical (default) or
    paper (the paper's 35 errors under the paper model); prior: a tolerances file (bundle:
    maximum a posteriori). A drift set (the home pose repeated, set "drift") gives the tracker's
    drift, removed before identifying (drift_rotation: its rotation too; a warning above
    drift_warning_mm; ``calibration.native.drift``). compute_covariance False (or a covariance
    that cannot be computed): the calibration has no covariance (``native.covariance_available``
    False, NaN sigmas; the file has covariance null) and a RuntimeWarning says so.
    """
    mech = mechanism if mechanism is not None else Mechanism()
    o = identify_options(model, method, robust, robust_scale, drop_bad_triangles, triangle_tolerance_mm,
                         noise_a_mm, noise_b_mm_per_m, max_iterations, identify_only, threads,
                         noise_model=noise_model, keep_outliers=keep_outliers, fit=fit, prior=prior,
                         drift_rotation=drift_rotation, drift_warning_mm=drift_warning_mm,
                         compute_covariance=compute_covariance) \
        if options is None else options
    if isinstance(measurements, Measurements):
        m = measurements
        table = _core.MeasurementTable.from_arrays(list(m.set), np.asarray(m.config, dtype=np.int32),
                                                   np.asarray(m.repeat, dtype=np.int32), rows(m.target, "target"), rows(m.q, "q"),
                                                   rows(m.points, "points", finite=False), m.source)
        c = _core.identify(mech, table, o)
    elif hasattr(measurements, "measurements_csv"):
        c = _core.identify_text(mech, str(measurements.measurements_csv), "<simulation>", o)
    else:
        c = _core.identify_file(mech, os.fspath(measurements), o)
    if not c.summary.converged:
        warnings.warn(f"identify: the solver did not converge ({c.summary.termination} after {c.summary.iterations} "
                      "iterations): raise max_iterations or check the data", RuntimeWarning, stacklevel=2)
    for w in c.warnings:
        warnings.warn(f"identify: {w}", RuntimeWarning, stacklevel=2)
    return wrap_calibration(c)


def load_calibration(path: PathLike) -> Calibration:
    """Reads a calibration file (format pdcal-calibration, version 1); errors name the key."""
    return wrap_calibration(_core.read_calibration(os.fspath(path)))


def calibration_from_json(text: str, source: str = "<text>") -> Calibration:
    return wrap_calibration(_core.calibration_from_json(text, source))


def save_calibration(calibration: Calibration, path: PathLike) -> None:
    """Writes the calibration file whole (or not at all)."""
    _core.write_calibration(calibration.native, os.fspath(path))
