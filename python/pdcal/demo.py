"""`pdcal demo`: the whole campaign on the embedded reference mechanism, simulated.

Plan 30 configurations (SFFS over the 304,920-configuration grid; index I by default, the
predicted mean tool-pose error after calibration, which identifies at least as well as O1 and
far better than the paper's O_T in mm and rad, see docs/planning.md), simulate
their measurement on a machine with random errors (seeded) seen by a laser tracker, identify
(the paper's one-step linear method, iterated linear, and the bundle adjustment), compensate
the targets, command them on the simulated machine and measure again; print the errors
before and after beside the paper's figures and write a report folder.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from . import _core
from .campaign import random_configurations, simulate
from ._files import write_text
from .identification import METHODS, PoseErrors, calibration_from_json, identify_options
from .mechanism import Mechanism
from .planning import plan
from .report import ORIENTATION_COMMANDED, ORIENTATION_WITH_GAMMA, PAPER_FIGURES, ReportInputs, build_report

PathLike = Union[str, "os.PathLike[str]"]


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _mean(p: PoseErrors, set_name: str) -> tuple[float, float, float]:
    s = p.stats(set_name)
    return s["mean_position_mm"], s["mean_orientation_deg"], s["mean_alpha_beta_deg"]


def run_demo(out: PathLike = "out/demo", *, seed: int = 7, n: int = 30, n_verify: int = 20,
             noise: str = "point", candidates: Optional[int] = None, index: str = "I", threads: int = 0,
             mechanism: Optional[Mechanism] = None) -> dict[str, Any]:
    """Runs the demo; returns the table rows and the paths written. `candidates` limits the
    planning to that many seeded grid configurations (None: the whole grid)."""
    mech = mechanism if mechanism is not None else Mechanism()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    _log(f"[1/5] planning the campaign (SFFS, index {index}) ...")
    cand = None if candidates is None else random_configurations(candidates, seed + 1000, mech)
    p = plan(n, index=index, method="sffs", candidates=cand, mechanism=mech, threads=threads)
    write_text(outdir / "plan.csv", p.csv)
    write_text(outdir / "plan.json", p.json)
    _log(f"      {len(p.poses)} configurations of {p.n_candidates}, {index} = {p.value_unscaled:.4g} "
         f"({time.perf_counter() - t0:.1f} s)")

    _log(f"[2/5] simulating the measurements ({noise} noise, 3 repeats, seed {seed}) ...")
    errors = _core.random_errors(seed)
    verify = random_configurations(n_verify, seed, mech)
    sim = simulate(p.poses, verify, errors=errors, seed=seed, noise=noise, repeats=3, mechanism=mech)
    sim.write(outdir / "measurements.csv", outdir / "truth.json")

    _log("[3/5] identifying (paper-linear, linear, bundle) and compensating ...")
    results: dict[str, _core.StudyCaseResult] = {}
    for method in METHODS:
        d = _core.study_case(mech, sim.core, identify_options(method=method, threads=threads))
        results[method] = d
        _log(f"      {method:12s} {d.calibration.summary.iterations:3d} iterations, {1000 * d.identify_time_s:.1f} ms")
    best = results["bundle"]
    best_json = best.calibration.to_json()
    write_text(outdir / "calibration.json", best_json)

    _log("[4/5] verifying ...")
    before = PoseErrors.from_native(best.before)
    rows: list[list[Any]] = []
    for set_name in ("identify", "verify"):
        b = _mean(before, set_name)
        rows.append(["before calibration", set_name, *b])
        for method in METHODS:
            comp = "paper" if method == "paper-linear" else "model"
            after = results[method].after_paper if comp == "paper" else results[method].after_model
            a = _mean(PoseErrors.from_native(after), set_name)
            rows.append([f"after: {method} + {comp} compensation", set_name, *a])

    _log("[5/5] writing the report ...")
    cal = calibration_from_json(best_json, "calibration.json")
    inputs = ReportInputs(calibration=cal, title="pdcal demo: a simulated calibration campaign on the reference mechanism")
    inputs.truth_errors = np.asarray(errors)
    inputs.compensated = PoseErrors.from_native(best.after_model)
    inputs.compensated_before = before
    inputs.plan = p
    inputs.extra_tables.append((
        "Mean errors before and after calibration (measured on the machine after compensation)",
        ["stage", "set", "|dp| mm", ORIENTATION_COMMANDED, ORIENTATION_WITH_GAMMA],
        [[r[0], r[1], f"{r[2]:.4f}", f"{r[4]:.5f}", f"{r[3]:.4f}"] for r in rows]))
    tn = _core.TrackerNoise()  # the simulation's point noise
    inputs.notes.append(
        f"Errors drawn uniformly in the paper's ranges (seed {seed}); {noise}-level tracker noise "
        f"(for point noise: across the line of sight {1000 * tn.transverse_a_mm:g} um + "
        f"{1000 * tn.transverse_b_mm_per_m:g} um/m, along it {1000 * tn.radial_a_mm:g} um + "
        f"{1000 * tn.radial_b_mm_per_m:g} um/m); each configuration measured three times. "
        "The orientation error over alpha and beta is the one commanded; |dOmega| (the paper's) includes the "
        "parasitic rotation gamma, which is not commanded and cannot be compensated.")
    report = build_report(cal, outdir, inputs=inputs, measurements=outdir / "measurements.csv")
    summary = {"rows": rows, "paper": PAPER_FIGURES, "report": str(report), "seconds": time.perf_counter() - t0,
               "plan_value": p.value_unscaled}
    write_text(outdir / "demo_summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def format_table(rows: list[list[Any]]) -> str:
    """The demo's table: per stage and set the mean position error, the mean orientation error
    over the commanded alpha, beta, and the paper's |dOmega| (which holds the parasitic gamma).
    A row is [stage, set, |dp| mm, |dOmega| deg, alpha/beta deg] (demo_summary.json's order)."""
    head = [("", "", "orientation deg", "|dOmega| deg, including"), ("set", "|dp| mm", "alpha, beta", "the parasitic gamma"),
            ("", "", "(commanded)", "(not commanded)")]
    lines = [f"{'':44s} {a:8s} {b:>9s} {c:>16s} {d:>24s}" for a, b, c, d in head]
    for r in rows:
        lines.append(f"{r[0]:44s} {r[1]:8s} {r[2]:9.4f} {r[4]:16.5f} {r[3]:24.4f}")
    lines.append("")
    lines.append("the paper (mean position mm / orientation deg): "
                 + "; ".join(f"{case}: " + ", ".join(f"{k} {v[0]} / {v[1]}" for k, v in figs.items())
                             for case, figs in PAPER_FIGURES.items()))
    return "\n".join(lines) + "\n"
