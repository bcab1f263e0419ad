"""The calibration report: one self-contained HTML file (PNG plots embedded) plus the PNGs.

    pdcal.report.build_report("cal.json", "report/", measurements="meas.csv", truth="truth.json")

Every number comes from the calibration file or the engine; this module only plots and formats.
"""
from __future__ import annotations

import base64
import html
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ._files import write_text
from .identification import Calibration, PoseErrors, load_calibration
from .mechanism import ERROR_NAMES, _IS_ANGLE
from .paper import PAPER as PAPER_FIGURES
from .planning import Plan, load_plan, plot_configurations, plot_history
from ._plots import pyplot, save
from . import report_second_stage, report_tracker
from .report_summary import summary_parts, table as _table

PathLike = Union[str, "os.PathLike[str]"]



@dataclass
class ReportInputs:
    """What a report can show beyond the calibration file itself."""

    calibration: Calibration
    title: str = "pdcal calibration report"
    truth_errors: Optional[np.ndarray] = None  # (44,) engine units
    compensated: Optional[PoseErrors] = None  # errors measured after compensation
    compensated_before: Optional[PoseErrors] = None  # the same configurations before (nominal commands)
    singular_values: Optional[np.ndarray] = None
    singular_tolerance: Optional[float] = None
    identifiable_names: Optional[list[str]] = None
    plan: Optional[Plan] = None  # the measurement plan (pdcal plan)
    notes: list[str] = field(default_factory=list)
    extra_tables: list[tuple[str, list[str], list[list[str]]]] = field(default_factory=list)
    map_calibration: Optional[Calibration] = None  # the same data identified with a prior (--prior), shown beside
    environment: Optional[dict[str, np.ndarray]] = None  # the measurement file's air columns (report_tracker)


def _combination_rows(cal: Calibration, k: int) -> list[list[str]]:
    """The k best and k worst determined combinations (eigenvectors of the covariance)."""
    comb = list(cal.native.combinations)
    pick = comb if len(comb) <= 2 * k else comb[:k] + comb[-k:]
    return [[f"{c.sigma:.3g}", html.escape(c.text)] for c in pick]


def accuracy_sections(cal: Calibration, map_cal: Optional[Calibration] = None) -> list[str]:
    """HTML: the prediction beside the residual, the plain and MAP bundles side by side, the
    determined combinations and what to fix mechanically (errors beyond tolerance, 95 %)."""
    shown = [("plain", cal)] + ([("MAP (prior " + map_cal.native.prior_source + ")", map_cal)] if map_cal else [])
    rows = []
    for name, c in shown:
        pred = c.predicted_mean.stats("verify")
        rows.append([html.escape(name), len(c.identified_indices), c.rank, c.native.scaled_rank or "",
                     f"{c.stats('after', 'verify')['mean_position_mm']:.5f}", f"{pred['mean_position_mm']:.5f}",
                     f"{pred['mean_alpha_beta_deg']:.5f}"])
    parts = ["<h2>Accuracy and what the data determine</h2>",
             _table(["bundle", "identified", "rank", "rank scaled by tolerances", "verify model residual mm",
                     "predicted E|dp| mm", "predicted E|d(a,b)| deg"], rows),
             "<p>Combinations of errors the data determine (eigenvectors of the covariance in units of the "
             "tolerances, best and worst determined; sigma in tolerances):</p>"]
    scale = np.array([180 / np.pi if a else 1.0 for a in _IS_ANGLE])
    for name, c in shown:
        parts += [f"<p>{html.escape(name)}:</p>", _table(["sigma", "combination"], _combination_rows(c, 5))]
        flags = [[ERROR_NAMES[f.index], f"{f.value * scale[f.index]:+.4f}", f"{f.stddev * scale[f.index]:.4f}",
                  f"{f.tolerance * scale[f.index]:.4f}"] for f in c.native.tolerance_check]
        parts.append(f"<p>{html.escape(name)}: fix mechanically (95 % interval beyond the tolerance): "
                     + ("none" if not flags else "") + "</p>")
        if flags:
            parts.append(_table(["error", "value", "sigma", "tolerance"], flags))
    return parts


# ---- plots ----------------------------------------------------------------------------------
def plot_errors_per_configuration(before: PoseErrors, after: PoseErrors, path: PathLike,
                                  title: str = "Errors per configuration", after_label: str = "after",
                                  alpha_beta: bool = False) -> str:
    """Position and orientation errors per configuration, before and after (paper Figs. 17, 18, 21);
    with alpha_beta, the commanded angles alone come before the paper's |dOmega| (which holds
    the parasitic gamma, not commanded)."""
    plt = pyplot()
    panels = [("position_mm", "position |dp| (mm)")]
    if alpha_beta:
        panels.append(("alpha_beta_deg", "orientation, alpha and\nbeta (commanded) (deg)"))
    panels.append(("orientation_deg", "|dOmega| (deg), incl. the\nparasitic gamma\n(not commanded)"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 3.3 * len(panels)), sharex=True)
    n = len(before.position_mm)
    x = np.arange(1, n + 1)
    w = 0.4
    for ax, (key, label) in zip(axes, panels):
        b = getattr(before, key)
        a = getattr(after, key)
        ax.bar(x - w / 2, b, w, label="before", color="#c44e52")
        ax.bar(x + w / 2, a, w, label=after_label, color="#4c72b0")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(True, axis="y", alpha=0.3)
        # identify / verify boundary
        sets = list(before.set)
        if "verify" in sets and "identify" in sets:
            k = sets.index("verify")
            ax.axvline(k + 0.5, color="k", lw=0.8, ls="--")
    axes[0].legend(loc="lower left", ncol=2, fontsize=8, framealpha=0.9)
    sets = list(before.set)
    if "verify" in sets and "identify" in sets:
        k = sets.index("verify")
        axes[0].text(k / 2, 1.02, "identification set", transform=axes[0].get_xaxis_transform(), ha="center")
        axes[0].text(k + (n - k) / 2, 1.02, "verification set", transform=axes[0].get_xaxis_transform(),
                     ha="center")
    axes[-1].set_xlabel("configuration")
    fig.suptitle(title)
    return save(fig, path, 110)


def plot_point_residuals(cal: Calibration, path: PathLike) -> str:
    """Residual of each reflector after identification, per identification configuration."""
    plt = pyplot()
    r = np.linalg.norm(cal.point_residuals_mm, axis=1).reshape(-1, 3) * 1000.0
    fig, ax = plt.subplots(figsize=(10, 3.5))
    x = np.arange(1, r.shape[0] + 1)
    for k, (name, c) in enumerate(zip(("M1", "M2", "M3"), ("#4c72b0", "#55a868", "#c44e52"))):
        ax.bar(x + (k - 1) * 0.27, r[:, k], 0.27, label=name, color=c)
    ax.set_xlabel("identification configuration")
    ax.set_ylabel("|residual| (um)")
    ax.set_title(f"Reflector residuals after identification (rms {cal.rms_point_residual_mm * 1000:.1f} um)")
    ax.legend()
    ax.grid(True, axis="y", alpha=0.3)
    return save(fig, path, 110)


def drift_section(cal: Calibration) -> Optional[dict[str, Any]]:
    """The calibration's drift section (rates, reference per time), or None without drift checks."""
    d: Optional[dict[str, Any]] = json.loads(cal.to_json()).get("drift")
    return d


def plot_drift(cal: Calibration, path: PathLike) -> Optional[str]:
    """The reference (home pose) against time: measured displacement and the fitted drift."""
    d = drift_section(cal)
    if d is None:
        return None
    plt = pyplot()
    ref = d["reference"]
    t_h = np.asarray(ref["time_s"], dtype=float) / 3600.0
    rate = float(np.linalg.norm(d["translation_mm_per_h"])) * 1000.0
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t_h, np.asarray(ref["displacement_mm"]) * 1000.0, "o", label="reference, measured")
    ax.plot(t_h, np.asarray(ref["residual_mm"]) * 1000.0, "x", label="after the drift correction")
    ax.plot(t_h, rate * t_h, "-", label=f"fitted drift {rate:.1f} um/h")
    ax.axhline(d["warning_mm"] * 1000.0, color="#c44e52", ls="--", lw=1, label="warning threshold")
    ax.set_xlabel("time since the campaign's start (h)")
    ax.set_ylabel("displacement (um)")
    ax.set_title("Tracker drift" + (" (warning)" if d["warning"] else ""))
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return save(fig, path)


def _drift_figures(cal: Calibration, out: Path) -> list[tuple[str, str]]:
    png = plot_drift(cal, out / "drift.png")
    return [] if png is None else [(png, "Tracker drift against time (reference repeats at the home pose)")]


#: How the report names a fixed error's value (Calibration.fixed_source): its marker, colour and label.
FIXED_SOURCES: dict[str, tuple[str, str, str]] = {
    "registration": ("D", "#dd8452", "fixed: set by the registration (base frame), not an estimate"),
    "linear": ("s", "#8172b3", "fixed: taken over from the linear step (registered frame), not an estimate"),
    "nominal": ("x", "0.5", "fixed at 0 (not identifiable, or held), not an estimate"),
    "": ("x", "0.5", "fixed (redundant), not an estimate"),
}

FIXED_LABELS = {v[2] for v in FIXED_SOURCES.values()}


def fixed_status(cal: Calibration, i: int) -> str:
    """The errors table's status of error i: identified, or where its fixed value comes from."""
    if cal.identified[i]:
        return "identified"
    src = cal.fixed_source.get(ERROR_NAMES[i], "")
    return {"registration": "fixed: from the registration", "linear": "fixed: from the linear step",
            "nominal": "fixed at 0"}.get(src, "fixed")


def plot_identified_errors(cal: Calibration, path: PathLike, truth: Optional[np.ndarray] = None) -> str:
    """The identified errors with 2-sigma bars (file units); the fixed ones marked by where their
    value comes from (they are not estimates); the truth if known."""
    plt = pyplot()
    scale = np.array([180 / np.pi if a else 1.0 for a in _IS_ANGLE])
    val = cal.errors * scale
    sd = cal.stddev * scale
    angle = np.array(_IS_ANGLE)
    src = cal.fixed_source
    source = np.array([src.get(n, "") for n in ERROR_NAMES])
    fig, (*axes, legend_ax) = plt.subplots(3, 1, figsize=(11, 8), gridspec_kw={"height_ratios": [3, 1.3, 0.35]})
    for ax, sel, unit in ((axes[0], ~angle, "mm"), (axes[1], angle, "deg")):
        idx = np.flatnonzero(sel)
        x = np.arange(len(idx))
        ident = cal.identified[idx]
        ax.errorbar(x[ident], val[idx][ident], yerr=2 * sd[idx][ident], fmt="o", color="#4c72b0", ms=4,
                    capsize=2, label="identified (2 sigma)")
        for key, (marker, colour, label) in FIXED_SOURCES.items():
            k = ~ident & (source[idx] == key)
            if k.any():
                ax.plot(x[k], val[idx][k], marker, color=colour, ms=6, mfc="none", mew=1.5, label=label)
        if truth is not None:
            ax.plot(x, truth[idx] * scale[idx], "_", color="#c44e52", ms=12, mew=2, label="truth")
        ax.set_xticks(x)
        ax.set_xticklabels([ERROR_NAMES[i] for i in idx], rotation=90, fontsize=8)
        ax.set_ylabel(f"error ({unit})")
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(True, axis="y", alpha=0.3)
    legend: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    legend_ax.axis("off")  # the legend's row, below both panels
    legend_ax.legend(list(legend.values()), list(legend), loc="center", ncol=3, fontsize=8, framealpha=0.9)
    axes[0].set_title("Identified geometric errors (the fixed ones hold values, they are not estimated)")
    return save(fig, path, 110)


def plot_correlation(cal: Calibration, path: PathLike) -> str:
    plt = pyplot()
    C = cal.correlation
    names = cal.identified_names
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    im = ax.imshow(C, cmap="RdBu_r", vmin=-1, vmax=1)
    ax.set_xticks(range(len(names)))
    ax.set_yticks(range(len(names)))
    ax.set_xticklabels(names, rotation=90, fontsize=6)
    ax.set_yticklabels(names, fontsize=6)
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title("Correlation of the identified errors")
    return save(fig, path, 110)


def plot_spectrum(sv: np.ndarray, tol: Optional[float], path: PathLike) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    s = np.sort(np.asarray(sv))[::-1]
    ax.semilogy(np.arange(1, len(s) + 1), np.maximum(s, 1e-18), "o-", ms=4)
    if tol is not None:
        ax.axhline(tol, color="#c44e52", ls="--", label=f"rank tolerance {tol:.2e}")
        ax.legend()
    ax.set_xlabel("index")
    ax.set_ylabel("singular value")
    ax.set_title("Singular values of the stacked identification matrix (44 columns)")
    ax.grid(True, alpha=0.3)
    return save(fig, path, 110)


# ---- HTML -------------------------------------------------------------------------------------
def _img(path: str, caption: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}"/>'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _stats(e: PoseErrors, set_name: str) -> tuple[float, float, float, float]:
    if not e.mask(set_name).any():
        return (float("nan"),) * 4
    s = e.stats(set_name)
    return (s["mean_position_mm"], s["max_position_mm"], s["mean_alpha_beta_deg"], s["mean_orientation_deg"])


#: The orientation columns: the commanded angles first, then the paper's |dOmega|, which holds gamma.
ORIENTATION_COMMANDED = "mean orientation error (alpha, beta: commanded) deg"
ORIENTATION_WITH_GAMMA = "mean |dOmega| deg, including the parasitic gamma (not commanded)"


def summary_rows(cal: Calibration, compensated: Optional[PoseErrors] = None) -> list[list[str]]:
    """Rows: what, set, mean |dp| mm, max |dp| mm, mean alpha/beta deg (commanded), mean |dOmega|
    deg (including the parasitic gamma, which is not commanded)."""
    rows = []
    stages = [("measured vs target (registered frame)", cal.before), ("model residual after identification", cal.after)]
    if compensated is not None:
        stages.append(("after compensation (measured)", compensated))
    for label, e in stages:
        for s in ("identify", "verify"):
            st = _stats(e, s)
            if np.isfinite(st[0]):
                rows.append([label, s] + [f"{v:.4f}" for v in st])
    return rows


def observation_parts(cal: Calibration) -> list[str]:
    """The report's section on missing points and gross outliers (empty for a complete, clean campaign)."""
    ob = cal.observations
    parts: list[str] = []
    if ob.rows_incomplete or ob.notes:
        parts += ["<h2>Missing points</h2>",
                  _table(["identify rows", "rows with a reflector not observed", "points observed",
                          "configurations without a complete triangle"],
                         [[ob.rows, ob.rows_incomplete, f"{ob.points_observed} of {ob.points_expected}",
                           ob.configs_without_triangle]])]
        parts += [f"<p>{html.escape(n)}</p>" for n in ob.notes]
    if cal.outliers:
        thr = cal.native.outlier_threshold_sigmas
        parts += [f"<h2>Gross outliers (rejected beyond {thr:.2f} sigmas)</h2>",
                  _table(["config", "repeat", "reflector", "line", "residual (sigmas)"],
                         [[o["config"], o["repeat"], f"M{o['reflector']}", o["line"], f"{o['sigmas']:.1f}"]
                          for o in cal.outliers])]
    return parts


def _fill_inputs(inp: ReportInputs, cal: Calibration, truth: Optional[PathLike], measurements: Optional[PathLike],
                 plan: Optional[PathLike], map_calibration: Optional[PathLike] = None) -> None:
    """What the files given add to the report: the true errors, the spectrum of the
    identification configurations, the plan."""
    if truth is not None and inp.truth_errors is None:
        from .mechanism import errors_from_dict

        inp.truth_errors = errors_from_dict(json.loads(Path(truth).read_text())["errors"], str(truth))
    if measurements is not None and inp.singular_values is None:
        from .measurement import read_measurements
        from .model import identifiability

        table = read_measurements(measurements)
        targets = np.asarray(table.target)[np.array([s == "identify" for s in table.set])]
        _, first = np.unique(targets, axis=0, return_index=True)
        res = identifiability(model=cal.model, configurations=targets[np.sort(first)])
        inp.singular_values = np.asarray(res.singular_values)
        inp.singular_tolerance = float(res.tolerance)
        inp.identifiable_names = list(res.identifiable)
    if measurements is not None and inp.environment is None:
        inp.environment = report_tracker.environment(measurements)
        warn = None if inp.environment is None else report_tracker.temperature_warning(inp.environment)
        if warn is not None:
            inp.notes.append("Warning: " + warn)
            warnings.warn(f"report: {warn}", RuntimeWarning, stacklevel=3)
    if plan is not None and inp.plan is None:
        inp.plan = load_plan(plan)
    if map_calibration is not None and inp.map_calibration is None:
        inp.map_calibration = load_calibration(map_calibration)



def _figures(inp: ReportInputs, cal: Calibration, out: Path) -> list[tuple[str, str]]:
    """The report's PNGs (path, caption)."""
    figs: list[tuple[str, str]] = []
    figs.append((plot_errors_per_configuration(cal.before, cal.after, out / "errors_model.png",
                                               "Pose errors before calibration and model residuals after identification",
                                               "model residual", alpha_beta=True),
                 "Errors per configuration: before calibration and residual of the identified model (Figs. 17, 18)"))
    if inp.compensated is not None:
        cb = inp.compensated_before if inp.compensated_before is not None else cal.before
        figs.append((plot_errors_per_configuration(cb, inp.compensated, out / "errors_compensated.png",
                                                   "Pose errors before and after compensation", "after compensation",
                                                   alpha_beta=True),
                     "Errors per configuration before and after compensation, measured on the machine (Fig. 21)"))
    figs.append((plot_identified_errors(cal, out / "identified_errors.png", inp.truth_errors),
                 "Identified errors with their 2-sigma uncertainty" + (" against the truth" if inp.truth_errors is not None else "")))
    if len(cal.point_residuals_mm):
        figs.append((plot_point_residuals(cal, out / "residuals.png"), "Residuals per configuration and reflector"))
    figs += _drift_figures(cal, out)
    if inp.environment is not None:
        figs.append((report_tracker.plot_environment(inp.environment, out / "environment.png"),
                     "Temperature, pressure and humidity at the tracker over the campaign"))
    if cal.correlation.size:
        figs.append((plot_correlation(cal, out / "correlation.png"), "Correlation matrix of the identified errors"))
    if inp.singular_values is not None:
        figs.append((plot_spectrum(inp.singular_values, inp.singular_tolerance, out / "singular_values.png"),
                     "Singular-value spectrum of the identification matrix at the identification configurations"))
    if inp.plan is not None:
        figs.append((plot_history(inp.plan, out / "plan_history.png"),
                     "Measurement planning: the index per cycle (Fig. 14)"))
        figs.append((plot_configurations(inp.plan, out / "plan_configurations.png"),
                     "The chosen configurations, numbered in run order (Fig. 15)"))
    figs += report_second_stage.figures(cal, _mechanism(cal).q_lo, _mechanism(cal).q_hi, out)
    return figs


def _mechanism(cal: Calibration) -> Any:
    from .mechanism import Mechanism

    mj = cal.native.mechanism_json
    return Mechanism.from_json(mj, "calibration: mechanism") if mj else Mechanism()


def _errors_table(cal: Calibration, truth: Optional[np.ndarray]) -> tuple[list[str], list[list[str]]]:
    """The 44 errors: status, value, sigma (and the truth)."""
    scale = np.array([180 / np.pi if a else 1.0 for a in _IS_ANGLE])
    err_rows = []
    for i, name in enumerate(ERROR_NAMES):
        unit = "deg" if _IS_ANGLE[i] else "mm"
        row = [f"{i + 1}", name, unit, fixed_status(cal, i),
               f"{cal.errors[i] * scale[i]:+.5f}", f"{cal.stddev[i] * scale[i]:.5f}" if cal.identified[i] else ""]
        if truth is not None:
            row.append(f"{truth[i] * scale[i]:+.5f}")
        err_rows.append(row)
    err_header = ["#", "error", "unit", "status", "value", "sigma"] + (["truth"] if truth is not None else [])

    return err_header, err_rows


def _body(inp: ReportInputs, cal: Calibration, figs: list[tuple[str, str]]) -> list[str]:
    """The HTML of the report's sections."""
    err_header, err_rows = _errors_table(cal, inp.truth_errors)
    paper_rows = [[k, f"{v['before'][0]:.3f} / {v['before'][1]:.3f}" if "before" in v else "",
                   f"{v['after'][0]:.3f} / {v['after'][1]:.3f}"] for k, v in PAPER_FIGURES.items()]
    solver = cal.summary
    parts = [f"<h1>{html.escape(inp.title)}</h1>"]
    parts += summary_parts(cal, inp.compensated, inp.compensated_before, inp.plan)
    parts += [
        f"<p>Structural model <b>{html.escape(cal.model)}</b>, method <b>{html.escape(cal.method)}</b>, "
        f"{len(cal.identified_indices)} of 44 errors identified (rank {cal.rank}); "
        f"input sha256 <code>{html.escape(cal.input_sha256[:16])}…</code>.</p>",
        "<h2>Errors before and after, in detail</h2>",
        _table(["stage", "set", "mean |dp| mm", "max |dp| mm", ORIENTATION_COMMANDED, ORIENTATION_WITH_GAMMA],
               summary_rows(cal, inp.compensated)),
        "<p>The paper's figures (mean position mm / orientation deg):</p>",
        _table(["case", "before", "after"], paper_rows),
    ]
    parts += observation_parts(cal)
    parts += report_tracker.noise_parts(cal)
    for t, h, rows in list(inp.extra_tables) + report_second_stage.tables(cal):
        parts += [f"<h2>{html.escape(t)}</h2>", _table(h, rows)]
    parts += [
        "<h2>Solver</h2>",
        _table(["method", "iterations", "initial cost", "final cost", "termination", "time s"],
               [[solver.method, solver.iterations, f"{solver.initial_cost:.6g}", f"{solver.final_cost:.6g}",
                 solver.termination, f"{solver.time_s:.4f}"]]),
        f"<p>Registration rms {cal.registration_rms_mm:.4f} mm; rms reflector residual "
        f"{cal.rms_point_residual_mm * 1000:.2f} um.</p>",
    ]
    if inp.identifiable_names is not None:
        parts.append("<p>Identifiable set at these configurations: " + html.escape(", ".join(inp.identifiable_names)) + "</p>")
    parts += accuracy_sections(cal, inp.map_calibration)
    parts += ["<h2>Figures</h2>"] + [_img(p, c) for p, c in figs]
    parts += ["<h2>The 44 geometric errors</h2>", _table(err_header, err_rows)]
    for n in inp.notes:
        parts.append(f"<p>{html.escape(n)}</p>")
    return parts


def _page(title: str, parts: list[str]) -> str:
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 8px;"
             "font-size:13px;text-align:right}th{background:#f0f0f0}figure{margin:1em 0}img{max-width:100%}"
             "figcaption{font-size:13px;color:#555}")
    doc = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
           f"<style>{style}</style></head><body>{''.join(parts)}</body></html>\n")
    return doc


def build_report(calibration: Union[PathLike, Calibration], out_dir: PathLike, *,
                 inputs: Optional[ReportInputs] = None, truth: Optional[PathLike] = None,
                 measurements: Optional[PathLike] = None, plan: Optional[PathLike] = None,
                 title: str = "pdcal calibration report", map_calibration: Optional[PathLike] = None) -> Path:
    """Writes out_dir/report.html (self-contained) and the PNGs; returns the HTML path."""
    cal = calibration if isinstance(calibration, Calibration) else load_calibration(calibration)
    inp = inputs if inputs is not None else ReportInputs(calibration=cal, title=title)
    inp.calibration = cal
    _fill_inputs(inp, cal, truth, measurements, plan, map_calibration)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _figures(inp, cal, out)
    target = out / "report.html"
    write_text(target, _page(inp.title, _body(inp, cal, figs)))
    return target
