"""The virtual prototype, compensation and the paper's Section 5.1 study (mm, rad).

``simulate`` and ``compensate`` are thin twins of the engine (``pdcal simulate``,
``pdcal compensate``); ``study`` orchestrates the engine's study cases over noise kinds,
identification methods and Monte Carlo runs, with a progress bar, and writes a summary
(CSV, JSON) and plots like the paper's Figs. 17, 18 and 21.
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence, Union

import numpy as np
from tqdm import tqdm

from . import _core, progress
from ._convert import Choice, choice, error_vector, options, rows
from ._files import atomic_path, write_text
from .identification import METHODS as _METHODS
from .identification import STAT_KEYS, NoiseModel, PoseErrors, identify_options, set_noise_model

#: The statistics of the covariance's prediction the study reports beside the Monte Carlo means.
PREDICTED_KEYS: tuple[str, ...] = ("mean_position_mm", "mean_alpha_beta_deg")
from .paper import PAPER
from .mechanism import Mechanism

PathLike = Union[str, "os.PathLike[str]"]

#: The paper's Section 5.1 numbers (mean over the configurations).
PAPER_FIGURES = {
    "noise_free_before": {"position_mm": PAPER["simulation, noise-free"]["before"][0],
                          "orientation_deg": PAPER["simulation, noise-free"]["before"][1]},
    "noise_free_after": {"position_mm": PAPER["simulation, noise-free"]["after"][0],
                         "orientation_deg": PAPER["simulation, noise-free"]["after"][1]},
    "noisy_after": {"position_mm": PAPER["simulation, with noise"]["after"][0],
                    "orientation_deg": PAPER["simulation, with noise"]["after"][1]},
}

#: Identification methods and noise kinds by name, in the engine's order.
METHODS = _METHODS
NOISES = tuple(str(v) for v in _core.NoiseKind.__members__.values())


@dataclass
class SimulationResult:
    """A simulated campaign: the measurement CSV text, the truth, and the engine object."""

    measurements_csv: str
    truth: dict[str, Any]
    errors: np.ndarray  # (44,) true errors, mm and rad
    targets: np.ndarray  # (N, 5) X' of {O2}
    q: np.ndarray  # (N, 5) commands
    tool: np.ndarray  # (N, 6) reached tool pose, base frame
    target_tool: np.ndarray  # (N, 6) nominal tool pose of the target
    sets: list[str]
    configs: list[int]
    before: PoseErrors
    core: Any = field(repr=False, default=None)

    def write(self, measurements: PathLike, truth: Optional[PathLike] = None) -> None:
        """Writes the measurement CSV (and the truth JSON) whole."""
        write_text(measurements, self.measurements_csv)
        if truth is not None:
            write_text(truth, json.dumps(self.truth, indent=1) + "\n")


def read_targets(path: PathLike) -> np.ndarray:
    """x_mm..beta_deg of a CSV (e.g. a plan from ``pdcal plan``) -> N x 5 (mm, rad)."""
    return np.asarray(_core.read_pose_targets(str(path)))


def random_configurations(n: int, seed: int, mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """n distinct configurations from the workspace grid (N x 5, mm and rad), seeded."""
    return np.asarray(_core.random_grid_configurations(mechanism if mechanism is not None else Mechanism(), n, seed))


def _vec3(v: Sequence[float], name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise _core.PdcalError(f"{name}: expected 3 finite numbers, got {v!r}")
    return a


def simulation_options(*, seed: Optional[int] = None, noise: Optional[Choice] = None, repeats: Optional[int] = None,
                       tracker_pose: Optional[np.ndarray] = None, model: Optional[Choice] = None,
                       point_a_mm: Optional[float] = None, point_b_mm_per_m: Optional[float] = None,
                       pose_sigma_mm: Optional[float] = None, pose_sigma_rad: Optional[float] = None,
                       check_limits: Optional[bool] = None, noise_model: Optional[NoiseModel] = None,
                       missing_fraction: Optional[float] = None, outliers: Optional[int] = None,
                       outlier_mm: Optional[float] = None, seconds_per_config: Optional[float] = None,
                       seconds_per_repeat: Optional[float] = None, drift_mm_per_h: Optional[Sequence[float]] = None,
                       drift_rad_per_h: Optional[Sequence[float]] = None,
                       drift_check_every: Optional[int] = None) -> _core.SimulationOptions:
    """The engine's SimulationOptions; arguments left None keep the engine's defaults.
    seconds_per_config / seconds_per_repeat: the campaign clock (rows get time_s);
    drift_mm_per_h / drift_rad_per_h: the tracker's drift (3 each); drift_check_every: the home
    pose (set drift) every K configurations."""
    o = options(_core.SimulationOptions(), seed=seed, noise=noise, repeats=repeats, model=model,
                tracker_pose_in_base=None if tracker_pose is None else np.asarray(tracker_pose, dtype=float),
                pose_sigma_mm=pose_sigma_mm, pose_sigma_rad=pose_sigma_rad, check_limits=check_limits,
                missing_fraction=missing_fraction, outliers=outliers, outlier_mm=outlier_mm,
                seconds_per_config=seconds_per_config, seconds_per_repeat=seconds_per_repeat,
                drift_translation_mm_per_h=None if drift_mm_per_h is None else _vec3(drift_mm_per_h, "drift_mm_per_h"),
                drift_rotation_rad_per_h=None if drift_rad_per_h is None else _vec3(drift_rad_per_h, "drift_rad_per_h"),
                drift_check_every=drift_check_every)
    set_noise_model(o.tracker, noise_model)
    options(o.tracker, a_mm=point_a_mm, b_mm_per_m=point_b_mm_per_m)
    return o


def simulate(identify: Optional[np.ndarray] = None, verify: Optional[np.ndarray] = None, *,
             errors: Optional[np.ndarray] = None, seed: Optional[int] = None, n_identify: int = 30,
             n_verify: int = 20, noise: Optional[Choice] = None, repeats: Optional[int] = None,
             tracker_pose: Optional[np.ndarray] = None, model: Optional[Choice] = None,
             mechanism: Optional[Mechanism] = None, point_a_mm: Optional[float] = None,
             point_b_mm_per_m: Optional[float] = None, pose_sigma_mm: Optional[float] = None,
             pose_sigma_rad: Optional[float] = None, check_limits: Optional[bool] = None,
             noise_model: Optional[NoiseModel] = None, missing_fraction: Optional[float] = None,
             outliers: Optional[int] = None, outlier_mm: Optional[float] = None,
             seconds_per_config: Optional[float] = None, seconds_per_repeat: Optional[float] = None,
             drift_mm_per_h: Optional[Sequence[float]] = None, drift_rad_per_h: Optional[Sequence[float]] = None,
             drift_check_every: Optional[int] = None,
             nongeometric: Any = None, identify_approach: Optional[Sequence[int]] = None) -> SimulationResult:
    """Simulates a campaign on a machine with errors (``random_errors(seed)`` when not given).

    nongeometric: non-geometric errors of the machine (a pdcal-nongeometric file, a preset
    name such as "paper-experiment", or a NonGeometric; see pdcal.second_stage); without
    errors the geometric ones are then ``random_errors(seed)`` times its geometric_error_scale.
    identify_approach: per identification configuration +1 / -1 (approached from below /
    above, e.g. a space-filling plan's) or 0 (the run order).

    identify / verify: N x 5 targets X' (mm, rad); when None, drawn at random from the grid
    (distinct, seeded), as ``pdcal simulate`` does. tracker_pose: 4x4 pose of the tracker
    frame in the base frame. Options left None keep the engine's defaults (SimulationOptions:
    seed 1, point noise, 3 repeats, the default tracker pose, the paper model, ...).
    noise_model: "anisotropic" (default) or "isotropic" or a tracker_noise(); missing_fraction,
    outliers, outlier_mm: an imperfect campaign (identify set: points not observed, gross outliers).
    """
    mech = mechanism if mechanism is not None else Mechanism()
    for name, n in (("n_identify", n_identify), ("n_verify", n_verify)):
        if n < 0:
            raise _core.PdcalError(f"{name}: must be >= 0, got {n}")
    if tracker_pose is not None and np.shape(tracker_pose) != (4, 4):
        raise _core.PdcalError(f"tracker_pose: expected a 4 x 4 rigid transform, got shape {np.shape(tracker_pose)}")
    o = simulation_options(seed=seed, noise=noise, repeats=repeats, tracker_pose=tracker_pose, model=model,
                           point_a_mm=point_a_mm, point_b_mm_per_m=point_b_mm_per_m, pose_sigma_mm=pose_sigma_mm,
                           pose_sigma_rad=pose_sigma_rad, check_limits=check_limits, noise_model=noise_model,
                           missing_fraction=missing_fraction, outliers=outliers, outlier_mm=outlier_mm,
                           seconds_per_config=seconds_per_config, seconds_per_repeat=seconds_per_repeat,
                           drift_mm_per_h=drift_mm_per_h, drift_rad_per_h=drift_rad_per_h,
                           drift_check_every=drift_check_every)
    id_t = None if identify is None else rows(identify, "identify")
    ve_t = None if verify is None else rows(verify, "verify")
    n_rand = (n_identify if id_t is None else 0) + (n_verify if ve_t is None else 0)
    rnd = random_configurations(n_rand, o.seed, mech) if n_rand else np.zeros((0, 5))
    if id_t is None:
        id_t = rnd[:n_identify]
    if ve_t is None:
        ve_t = rnd[len(rnd) - n_verify:] if n_verify else np.zeros((0, 5))
    if nongeometric is not None:
        from .second_stage import nongeometric as _nongeometric

        o.nongeometric = _nongeometric(nongeometric)
    if identify_approach is not None:
        o.identify_approach = [int(a) for a in identify_approach]
    e = np.asarray(o.nongeometric.random_errors(o.seed)) if errors is None else np.asarray(errors, dtype=float)
    r = _core.simulate_campaign(mech, e, id_t, ve_t, o)
    return SimulationResult(measurements_csv=r.measurements_csv, truth=json.loads(r.truth_json),
                            errors=np.asarray(r.errors), targets=np.asarray(r.targets), q=np.asarray(r.q),
                            tool=np.asarray(r.tool), target_tool=np.asarray(r.target_tool), sets=list(r.sets),
                            configs=list(r.configs), before=PoseErrors.from_native(r.before), core=r)


@dataclass(frozen=True)
class CompensationResult:
    q: np.ndarray  # (N, 5) actuator commands g1..g5 (mm)
    gamma: np.ndarray  # (N,) predicted tool gamma in the base frame (rad)


def compensator(calibration: Optional[PathLike] = None, *, errors: Optional[np.ndarray] = None,
                model: Optional[Choice] = None, method: Optional[Choice] = None,
                mechanism: Optional[Mechanism] = None, check_limits: Optional[bool] = None) -> _core.Compensator:
    """The engine's compensator, from a calibration file (its structural model) or from errors
    and a structural model; options left None keep the engine's defaults (CompensationOptions)."""
    o = options(_core.CompensationOptions(), method=method, check_limits=check_limits)
    if calibration is not None:
        return _core.Compensator.from_calibration(str(calibration), mechanism, o)
    mech = mechanism if mechanism is not None else Mechanism()
    e = np.zeros(_core.NUM_ERRORS) if errors is None else error_vector(errors)
    m = _core.StructuralModel.Paper if model is None else choice(_core.StructuralModel, model)
    return _core.Compensator(mech, e, m, o)


def compensate(targets: np.ndarray, calibration: Optional[PathLike] = None, *, errors: Optional[np.ndarray] = None,
               model: Optional[Choice] = None, method: Optional[Choice] = None, mechanism: Optional[Mechanism] = None,
               check_limits: Optional[bool] = None) -> CompensationResult:
    """Tool targets (N x 5: x, y, z mm, alpha, beta rad, base frame) -> commands and gamma."""
    c = compensator(calibration, errors=errors, model=model, method=method, mechanism=mechanism,
                    check_limits=check_limits)
    out = np.asarray(c.compensate(rows(targets, "targets")))
    return CompensationResult(q=out[:, :5].copy(), gamma=out[:, 5].copy())


# ---- the study -------------------------------------------------------------------------

@dataclass
class StudyResult:
    rows: list[dict[str, Any]]  # one per run, noise, method, compensation and set
    summary: list[dict[str, Any]]  # means over the runs
    cases: dict[tuple[str, str], dict[str, PoseErrors]]  # run 0: (noise, method) -> before/after_model/after_paper
    files: list[str] = field(default_factory=list)


def study(runs: int = 2, *, seed: int = 1, n_identify: int = 30, n_verify: int = 20,
          plan: Optional[PathLike] = None, methods: Sequence[str] = METHODS, noises: Sequence[str] = NOISES,
          repeats: Optional[int] = None, model: Choice = "paper", mechanism: Optional[Mechanism] = None,
          out: Optional[PathLike] = None, plots: bool = True, threads: int = 0,
          show_progress: bool = True, fit: Optional[Choice] = None,
          truth_model: Optional[Choice] = None) -> StudyResult:
    """The paper's Section 5.1 end to end, Monte Carlo over `runs` seeds (seed, seed+1, ...).

    Each run draws errors in the paper's ranges, 30 identification configurations (or the
    plan's) and 20 verification ones from the grid, simulates each noise kind, identifies
    with each method and compensates (model-based and the paper's Q_a = Q_n - dQ'_n), then
    commands the compensated targets on the true machine and measures the errors. Beside each
    after-calibration mean: the covariance's (Cramér-Rao) prediction of it, the mean over the
    set of E|dp| and E|d(alpha, beta)| of the Gaussian predicted pose error. fit: the parameter
    set (physical or paper); truth_model: the structural model the machine is simulated with
    (default: ``model``, the one identified with).
    """
    repeats = _core.SimulationOptions().repeats if repeats is None else repeats
    if runs < 1:
        raise _core.PdcalError(f"runs: must be >= 1, got {runs}")
    for m in methods:
        if m not in METHODS:
            raise _core.PdcalError(f"method: unknown '{m}' (expected one of {', '.join(METHODS)})")
    for n in noises:
        if n not in NOISES:
            raise _core.PdcalError(f"noise: unknown '{n}' (expected one of {', '.join(NOISES)})")
    mech = mechanism if mechanism is not None else Mechanism()
    plan_targets = read_targets(plan) if plan is not None else None
    rows: list[dict[str, Any]] = []
    cases: dict[tuple[str, str], dict[str, PoseErrors]] = {}
    total = runs * len(noises) * len(methods)
    bar = progress.bar(total, "study", unit="case") if show_progress else tqdm(total=total, disable=True)
    try:
        for run in range(runs):
            s = seed + run
            errors = _core.random_errors(s)
            if plan_targets is None:
                rnd = random_configurations(n_identify + n_verify, s, mech)
                id_t, ve_t = rnd[:n_identify], rnd[n_identify:]
            else:
                rnd = random_configurations(n_verify, s, mech)
                id_t, ve_t = plan_targets, rnd
            for noise in noises:
                sim = simulate(id_t, ve_t, errors=errors, seed=s, noise=noise, repeats=repeats,
                               model=model if truth_model is None else truth_model, mechanism=mech)
                for method in methods:
                    bar.set_postfix_str(f"run {run} {noise} {method}")
                    d = _core.study_case(mech, sim.core, identify_options(model, method, threads=threads, fit=fit))
                    predicted = PoseErrors.from_native(d.calibration.predicted_mean)
                    before = PoseErrors.from_native(d.before)
                    after = {"model": PoseErrors.from_native(d.after_model),
                             "paper": PoseErrors.from_native(d.after_paper)}
                    if run == 0:
                        cases[(noise, method)] = {"before": before, "after_model": after["model"],
                                                  "after_paper": after["paper"]}
                    rows += _case_rows({"run": run, "seed": s, "noise": noise, "method": method},
                                       {"identify_time_s": d.identify_time_s,
                                        "converged": d.calibration.summary.converged}, before, after, predicted)
                    bar.update(1)
    finally:
        bar.close()
    summary = _summarise(rows)
    res = StudyResult(rows=rows, summary=summary, cases=cases)
    if out is not None:
        res.files = _write_study(Path(out), res, plots, dict(runs=runs, seed=seed, n_identify=len(id_t),
                                                             n_verify=n_verify, plan=str(plan) if plan else None,
                                                             methods=list(methods), noises=list(noises),
                                                             repeats=repeats, model=model))
    return res


def _case_rows(head: dict[str, Any], extra: dict[str, Any], before: PoseErrors, after: dict[str, PoseErrors],
               predicted: PoseErrors) -> list[dict[str, Any]]:
    """The study's rows of one case: per compensation and set, the means before and after and
    the covariance's prediction."""
    rows = []
    for comp, a in after.items():
        for set_name in ("identify", "verify"):
            row: dict[str, Any] = {**head, "compensation": comp, "set": set_name, **extra}
            b, af, pr = before.stats(set_name), a.stats(set_name), predicted.stats(set_name)
            for k in STAT_KEYS:
                row[f"before_{k}"] = b[k]
                row[f"after_{k}"] = af[k]
            for k in PREDICTED_KEYS:
                row[f"predicted_{k}"] = pr[k]
            rows.append(row)
    return rows


def _summarise(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["noise"], r["method"], r["compensation"], r["set"]), []).append(r)
    out = []
    for (noise, method, comp, set_name), rs in groups.items():
        s: dict[str, Any] = {"noise": noise, "method": method, "compensation": comp, "set": set_name, "runs": len(rs)}
        for k in STAT_KEYS:
            for w in ("before", "after"):
                v = np.array([r[f"{w}_{k}"] for r in rs])
                s[f"{w}_{k}"] = float(v.mean()) if k.startswith("mean") else float(v.max())
        for k in PREDICTED_KEYS:
            s[f"predicted_{k}"] = float(np.mean([r[f"predicted_{k}"] for r in rs]))
        s["mean_identify_time_s"] = float(np.mean([r["identify_time_s"] for r in rs]))
        s["all_converged"] = all(r["converged"] for r in rs)
        out.append(s)
    return out


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    keys = list(rows[0].keys())
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


def _write_study(out: Path, res: StudyResult, plots: bool, options: dict[str, Any]) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    files = []
    _write_csv(out / "study_runs.csv", res.rows)
    _write_csv(out / "study_summary.csv", res.summary)
    files += [str(out / "study_runs.csv"), str(out / "study_summary.csv")]
    write_text(out / "study_summary.json", json.dumps(
        {"format": "pdcal-study", "version": 1, "pdcal_version": _core.__version__, "options": options,
         "paper": PAPER_FIGURES, "summary": res.summary}, indent=1) + "\n")
    files.append(str(out / "study_summary.json"))
    if plots:
        for noise, fig in (("none", "fig17"), ("pose", "fig18"), ("point", "fig21")):
            if any(k[0] == noise for k in res.cases):
                p = out / f"{fig}_{noise}.png"
                plot_case(res.cases, noise, p)
                files.append(str(p))
    return files


def plot_case(cases: dict[tuple[str, str], dict[str, PoseErrors]], noise: str, path: PathLike) -> None:
    """Errors per configuration before and after calibration, (a) position, (b) orientation
    (the paper's |dOmega|) and (c) alpha, beta alone (like the paper's Figs. 17, 18 and 21);
    one line per identification method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in cases if k[0] == noise]
    if not keys:
        raise _core.PdcalError(f"plot: no case with noise '{noise}'")
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.4))
    before = cases[keys[0]]["before"]
    x = np.arange(1, len(before.position_mm) + 1)
    n_id = int(np.sum(before.mask("identify")))
    titles = {"none": "noise-free", "pose": "pose-level noise (paper)", "point": "point-level tracker noise"}
    for ax, attr, unit, name in ((axes[0], "position_mm", "mm", "(a) position error"),
                                 (axes[1], "orientation_deg", "deg", "(b) orientation error"),
                                 (axes[2], "alpha_beta_deg", "deg", "(c) alpha, beta error")):
        ax.plot(x, getattr(before, attr), "o-", color="0.3", label="before calibration", ms=4)
        for (_, method) in keys:
            c = cases[(noise, method)]
            ax.plot(x, getattr(c["after_model"], attr), ".-", label=f"after: {method}, model-based", ms=5)
            if method == "paper-linear":
                ax.plot(x, getattr(c["after_paper"], attr), "x--", label="after: paper-linear, Q_a = Q_n - dQ'", ms=5)
        ax.axvline(n_id + 0.5, color="0.6", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel(f"configuration (1-{n_id} identify, {n_id + 1}-{len(x)} verify)")
        ax.set_ylabel(f"{name.split(') ')[1]} ({unit})")
        ax.title.set_fontsize(10)
        ax.set_title(f"{name}, {titles.get(noise, noise)}")
        ax.grid(True, which="both", alpha=0.3)
    axes[2].legend(fontsize=7, loc="best")
    fig.text(0.5, 0.005, "(b) is the paper's |dOmega| incl. gamma, which is not commanded; (c) the commanded "
             "alpha, beta alone", ha="center", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _ratio(s: dict[str, Any]) -> str:
    """Monte Carlo mean position error over the Cramér-Rao prediction, or '-'."""
    p = s["predicted_mean_position_mm"]
    return f"{s['after_mean_position_mm'] / p:.2f}" if p > 0 else "-"


def format_summary(summary: list[dict[str, Any]]) -> str:
    """A text table of the study's summary (means over runs)."""
    lines = [f"{'noise':6} {'method':13} {'comp':6} {'set':9} {'before mm':>10} {'before deg':>10} "
             f"{'after mm':>10} {'after deg':>10} {'after a,b deg':>13} {'CR mm':>9} {'CR a,b deg':>10} {'MC/CR':>6}"]
    for s in summary:
        lines.append(f"{s['noise']:6} {s['method']:13} {s['compensation']:6} {s['set']:9} "
                     f"{s['before_mean_position_mm']:10.4f} {s['before_mean_orientation_deg']:10.4f} "
                     f"{s['after_mean_position_mm']:10.3g} {s['after_mean_orientation_deg']:10.3g} "
                     f"{s['after_mean_alpha_beta_deg']:13.3g} {s['predicted_mean_position_mm']:9.3g} "
                     f"{s['predicted_mean_alpha_beta_deg']:10.3g} {_ratio(s):>6}")
    p = PAPER_FIGURES
    lines.append(f"paper: noise-free {p['noise_free_before']['position_mm']} mm / "
                 f"{p['noise_free_before']['orientation_deg']} deg before -> {p['noise_free_after']['position_mm']} mm / "
                 f"{p['noise_free_after']['orientation_deg']} deg after; noisy {p['noisy_after']['position_mm']} mm / "
                 f"{p['noisy_after']['orientation_deg']} deg after")
    return "\n".join(lines) + "\n"
