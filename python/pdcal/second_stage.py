"""Non-geometric errors and the second compensation stage (issue 12; docs/nongeometric.md).

``nongeometric`` reads an effects file or a preset; ``fit`` fits the second stage (actuator
error tables and a residual field, sizes by cross-validation) on what a geometric calibration
leaves; ``space_filling_plan`` plans for it; ``study`` measures what it buys: per effect alone
and for the whole file, over seeds, on verification poses never used in any fit.
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np
from tqdm import tqdm

from . import _core, progress
from ._convert import choice
from ._files import write_text
from .identification import PoseErrors, identify_options
from .mechanism import Mechanism

PathLike = Union[str, "os.PathLike[str]"]

#: The effects of a pdcal-nongeometric file, in the file's order.
EFFECTS = ("gravity", "lead_screw", "backlash", "thermal", "quantisation")
#: The presets shipped with the engine (data/nongeometric/<name>.json).
PRESETS = tuple(_core.nongeometric_presets())


def nongeometric(spec: Union[PathLike, _core.NonGeometric, None]) -> _core.NonGeometric:
    """A NonGeometric from a file path or a preset name (None: no effects)."""
    if spec is None:
        return _core.NonGeometric()
    if isinstance(spec, _core.NonGeometric):
        return spec
    return _core.read_nongeometric(str(spec))


def space_filling_plan(n: int = 100, *, both_directions: bool = True, mechanism: Optional[Mechanism] = None,
                       candidates: Optional[np.ndarray] = None) -> _core.SpaceFillingPlan:
    """Maximin configurations over the workspace grid (or the candidates), in run order;
    with both_directions each is measured twice, approached from below then from above."""
    mech = mechanism if mechanism is not None else Mechanism()
    return _core.plan_space_filling(mech, candidates, n, both_directions)


def fit_options(*, forms: Sequence[str] = ("tables", "field"), folds: Optional[int] = None,
                max_degree: Optional[int] = None) -> _core.SecondStageOptions:
    o = _core.SecondStageOptions()
    for f in forms:
        if f not in ("tables", "field"):
            raise _core.PdcalError(f"forms: unknown form '{f}' (expected tables, field)")
    o.tables = "tables" in forms
    o.field = "field" in forms
    if folds is not None:
        o.folds = folds
    if max_degree is not None:
        o.max_degree = max_degree
    return o


def fit(calibration: Any, measurements: PathLike, *, mechanism: Optional[Mechanism] = None,
        forms: Sequence[str] = ("tables", "field"), folds: Optional[int] = None,
        max_degree: Optional[int] = None) -> _core.SecondStageFit:
    """Fits the second stage on the identify rows of a measurement CSV and a geometric
    calibration of them (a path, a pdcal.Calibration or the engine's Calibration)."""
    cal = _native_calibration(calibration)
    mech = mechanism if mechanism is not None else (
        Mechanism.from_json(cal.mechanism_json, "calibration: mechanism") if cal.mechanism_json else Mechanism())
    table = _core.read_measurements(str(measurements))
    return _core.fit_second_stage(mech, cal, table, fit_options(forms=forms, folds=folds, max_degree=max_degree))


def _native_calibration(c: Any) -> _core.Calibration:
    if isinstance(c, _core.Calibration):
        return c
    if hasattr(c, "native"):
        return c.native
    return _core.read_calibration(str(c))


def linuxcnc_comp_rows(table: _core.ActuatorTable, lo: float, hi: float) -> list[tuple[float, float, float]]:
    """One actuator's table as LinuxCNC joint compensation rows (COMP_FILE_TYPE = 1): nominal
    position, forward trim, reverse trim (mm): the joint's error when it travels forward
    (approaches from below) and in reverse; LinuxCNC commands the motor to cancel it."""
    nodes = list(table.position_mm) if len(table.position_mm) >= 2 else [lo, hi]
    rows = []
    for q in nodes:
        rows.append((q, table.error(q, 1), table.error(q, -1)))
    return rows


# ---- the study ---------------------------------------------------------------------------

@dataclass
class StageStudyResult:
    rows: list[dict[str, Any]]       # one per run and case
    summary: list[dict[str, Any]]    # means over the runs, per case
    options: dict[str, Any]
    files: list[str] = field(default_factory=list)


def _stats(e: Any) -> tuple[float, float]:
    p = PoseErrors.from_native(e).stats("verify")
    return p["mean_position_mm"], p["mean_orientation_deg"]


def study(runs: int = 20, *, seed: int = 1, nongeometric_spec: Union[PathLike, None] = "paper-experiment",
          cases: Optional[Sequence[str]] = None, n_configs: int = 100, both_directions: bool = True,
          n_baseline: int = 30, n_verify: int = 20, method: str = "bundle", noise: str = "point",
          mechanism: Optional[Mechanism] = None, out: Optional[PathLike] = None, threads: int = 0,
          show_progress: bool = True) -> StageStudyResult:
    """What the second stage buys, Monte Carlo over `runs` seeds (seed, seed+1, ...).

    Cases: "geometric" (no non-geometric effect), each effect of the file alone, and "all"
    (the whole file). Each run draws the geometric errors (random_errors(seed) scaled as
    the file says: NonGeometric.random_errors), n_verify verification configurations and n_baseline
    random identification configurations from the grid; the space-filling plan has
    n_configs configurations (both approach directions: twice as many measured). For each
    case it simulates both campaigns, identifies, fits the second stage on the
    space-filling campaign (tables, field, both) and commands the verification targets on
    the simulated machine after the campaign. Reports mean position and orientation errors
    on the verification set.
    """
    if runs < 1:
        raise _core.PdcalError(f"runs: must be >= 1, got {runs}")
    ng = nongeometric(nongeometric_spec)
    mech = mechanism if mechanism is not None else Mechanism()
    all_cases = ["geometric"] + [e for e in EFFECTS if e in list(ng.effects)] + ["all"]
    cases = list(all_cases if cases is None else cases)
    for c in cases:
        if c not in all_cases:
            raise _core.PdcalError(f"case: unknown '{c}' (expected one of {', '.join(all_cases)})")
    plan = space_filling_plan(n_configs, both_directions=both_directions, mechanism=mech)
    io = identify_options("paper", method, threads=threads)
    rows: list[dict[str, Any]] = []
    bar = progress.bar(runs * len(cases), "second-stage study", unit="case") if show_progress \
        else tqdm(total=runs * len(cases), disable=True)
    try:
        for run in range(runs):
            s = seed + run
            errors = np.asarray(ng.random_errors(s))
            rnd = np.asarray(_core.random_grid_configurations(mech, n_baseline + n_verify, s))
            base_t, ve_t = rnd[:n_baseline], rnd[n_baseline:]
            for case in cases:
                bar.set_postfix_str(f"run {run} {case}")
                n_case = ng.only("none") if case == "geometric" else (ng if case == "all" else ng.only(case))
                o = _core.SimulationOptions()
                o.seed = s
                o.noise = choice(_core.NoiseKind, noise)
                o.nongeometric = n_case
                row: dict[str, Any] = {"run": run, "seed": s, "case": case, "n_baseline": n_baseline,
                                       "n_space_filling": int(plan.poses.shape[0]), "failed": ""}
                try:
                    sim_b = _core.simulate_campaign(mech, errors, base_t, ve_t, o)
                    case_b = _core.second_stage_case(mech, sim_b, io)
                    o.identify_approach = list(plan.approach)
                    sim_s = _core.simulate_campaign(mech, errors, plan.poses, ve_t, o)
                    case_s = _core.second_stage_case(mech, sim_s, io)
                except _core.PdcalError as ex:  # reported, left out of the means
                    row["failed"] = str(ex)
                    rows.append(row)
                    bar.update(1)
                    continue
                for name, e in (("before", case_s.before), ("geometric_baseline", case_b.geometric),
                                ("geometric", case_s.geometric), ("tables", case_s.tables),
                                ("field", case_s.field), ("both", case_s.both)):
                    row[f"{name}_position_mm"], row[f"{name}_orientation_deg"] = _stats(e)
                fit_both = json.loads(case_s.both_fit.stage.fit_json) if case_s.both_fit.stage.fit_json else {}
                row["table_nodes"] = fit_both.get("chosen", {}).get("table_nodes", 0)
                row["table_backlash"] = bool(fit_both.get("chosen", {}).get("table_backlash", False))
                row["field_degree"] = fit_both.get("chosen", {}).get("field_degree", -1)
                row["stage_empty"] = bool(case_s.both_fit.stage.empty())
                rows.append(row)
                bar.update(1)
    finally:
        bar.close()
    summary = _summarise(rows, cases)
    options = dict(runs=runs, seed=seed, nongeometric=ng.source, cases=cases, n_configs=n_configs,
                   both_directions=both_directions, n_baseline=n_baseline, n_verify=n_verify, method=method,
                   noise=noise)
    res = StageStudyResult(rows=rows, summary=summary, options=options)
    if out is not None:
        res.files = _write(Path(out), res)
    return res


def _summarise(rows: list[dict[str, Any]], cases: Sequence[str]) -> list[dict[str, Any]]:
    out = []
    for c in cases:
        every = [r for r in rows if r["case"] == c]
        rs = [r for r in every if not r["failed"]]
        s: dict[str, Any] = {"case": c, "runs": len(rs), "failed_runs": len(every) - len(rs),
                             "n_baseline": every[0]["n_baseline"], "n_space_filling": every[0]["n_space_filling"]}
        for k in (rs[0] if rs else {}):
            if k.endswith("_mm") or k.endswith("_deg"):
                s[k] = float(np.mean([r[k] for r in rs]))
        s["stage_empty_runs"] = sum(1 for r in rs if r["stage_empty"])
        out.append(s)
    return out


def format_table(summary: list[dict[str, Any]]) -> str:
    """The study's summary as a Markdown table (mean position mm / orientation deg)."""
    def pair(s: dict[str, Any], k: str) -> str:
        return f"{s[f'{k}_position_mm']:.4f} mm / {s[f'{k}_orientation_deg']:.4f} deg"

    nb, ns = summary[0]["n_baseline"], summary[0]["n_space_filling"]
    lines = [f"| machine | before | geometric, {nb} random | geometric, {ns} space-filling | + tables | + field "
             f"| + both | both / best geometric (position) | runs with no terms |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        if not s["runs"]:
            lines.append(f"| {s['case']} | every run failed | | | | | | | |")
            continue
        best = min(s["geometric_position_mm"], s["geometric_baseline_position_mm"])  # geometric alone, its better plan
        ratio = s["both_position_mm"] / best if best > 0 else float("nan")
        lines.append(f"| {s['case']} | {pair(s, 'before')} | {pair(s, 'geometric_baseline')} | {pair(s, 'geometric')} "
                     f"| {pair(s, 'tables')} | {pair(s, 'field')} | **{pair(s, 'both')}** | {ratio:.2f} "
                     f"| {s['stage_empty_runs']} of {s['runs']}"
                     + (f" ({s['failed_runs']} failed)" if s["failed_runs"] else "") + " |")
    return "\n".join(lines) + "\n"


def _write(out: Path, res: StageStudyResult) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    files = []
    p = out / "second_stage_runs.csv"
    with open(p, "w", newline="") as f:
        keys: list[str] = []
        for r in res.rows:
            keys += [k for k in r if k not in keys]
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(res.rows)
    files.append(str(p))
    write_text(out / "second_stage_summary.json", json.dumps(
        {"format": "pdcal-second-stage-study", "version": 1, "pdcal_version": _core.__version__,
         "options": res.options, "summary": res.summary}, indent=1) + "\n")
    files.append(str(out / "second_stage_summary.json"))
    write_text(out / "second_stage_summary.md", format_table(res.summary))
    files.append(str(out / "second_stage_summary.md"))
    return files
