"""`pdcal demo --mechanism M`: the whole campaign on a described mechanism, simulated.

Plan n configurations on the description's workspace grid (SFFS, index I by default), simulate their
measurement on a machine with errors drawn within 0.2 mm on joint centres and offsets, seen by a laser
tracker with its anisotropic noise, identify (the bundle with the tracker's pose), compensate the
verify targets, command them on the simulated true machine, and write a report folder.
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
from ._files import write_text
from .report_described import build_described_report

PathLike = Union[str, "os.PathLike[str]"]


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def default_error_set(m: _core.DescribedMechanism) -> str:
    """classic when the description has it (the hexapod's), else full."""
    return "classic" if "classic" in m.error_sets else "full"


def run_described_demo(out: PathLike, mechanism: str, *, seed: int = 7, n: int = 30, n_verify: int = 20,
                       index: str = "I", error_set: Optional[str] = None, threads: int = 0) -> dict[str, Any]:
    """Runs the demo on a description; returns the table rows and the paths written."""
    m = _core.DescribedMechanism.from_file(mechanism)
    es = error_set or default_error_set(m)
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _log(f"[1/5] planning {n} configurations of {mechanism} (SFFS, index {index}, error set {es}) ...")
    p = m.plan(n=n, index=index, error_set=es, threads=threads)
    write_text(outdir / "plan.csv", p.csv)
    write_text(outdir / "plan.json", p.json)
    _log(f"      {len(p.poses)} of {p.n_candidates} candidates; predicted {1000 * p.predicted_position_mm:.1f} um "
         f"({time.perf_counter() - t0:.1f} s)")
    _log(f"[2/5] simulating the measurements (3 repeats, seed {seed}) ...")
    s = m.simulate(identify=p.poses, n_verify=n_verify, seed=seed, error_set=es)
    write_text(outdir / "measurements.csv", s["measurements"])
    write_text(outdir / "truth.json", s["truth"])
    _log("[3/5] identifying (bundle, tracker pose free) ...")
    r = m.identify(str(outdir / "measurements.csv"), error_set=es, threads=max(threads, 1))
    write_text(outdir / "calibration.json", r["calibration"])
    _log(f"      {len(r['identified'])} errors, RMS residual {1000 * r['rms_point_residual_mm']:.1f} um, "
         f"{1000 * r['time_s']:.0f} ms")
    _log("[4/5] compensating the verify targets on the simulated machine ...")
    verify = np.array([k for k, name in enumerate(s["set"]) if name == "verify"], dtype=int)
    c = m.compensation_check(r["calibration"], s["errors"], s["targets"][verify], s["actuators"][verify])
    rows = [["before calibration (nominal commands)", c["before"]["mean_position_mm"], c["before"]["max_position_mm"],
             c["before"]["mean_orientation_deg"]],
            ["after: bundle + compensation", c["after"]["mean_position_mm"], c["after"]["max_position_mm"],
             c["after"]["mean_orientation_deg"]]]
    _log("[5/5] writing the report ...")
    report = build_described_report(
        outdir / "calibration.json", outdir, truth=outdir / "truth.json",
        title=f"pdcal demo: a simulated calibration campaign on {m.name}",
        extra_tables=[("Verify set, measured on the simulated machine", ["stage", "mean |dp| mm", "max |dp| mm",
                                                                          "mean |dOmega| deg"],
                       [[row[0], f"{row[1]:.4f}", f"{row[2]:.4f}", f"{row[3]:.5f}"] for row in rows])],
        compensation={"before": np.asarray(c["before_mm"]), "after": np.asarray(c["after_mm"])},
        notes=[f"Plan: {n} configurations, index {index}, error set {es}; errors drawn within 0.2 mm on joint "
               f"centres and offsets (seed {seed}); the tracker's anisotropic point noise; 3 repeats; "
               f"{n_verify} verify configurations drawn from the grid."])
    summary = {"mechanism": m.name, "rows": rows, "report": str(report), "seconds": time.perf_counter() - t0,
               "predicted_mm": p.predicted_position_mm, "identified": len(r["identified"])}
    write_text(outdir / "demo_summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def format_described_table(rows: list[list[Any]]) -> str:
    """The demo's table: per stage the verify set's mean and max position error and mean orientation error."""
    lines = [f"{'verify set, on the machine':40s} {'mean |dp| mm':>13s} {'max |dp| mm':>12s} {'|dOmega| deg':>13s}"]
    lines += [f"{r[0]:40s} {r[1]:13.4f} {r[2]:12.4f} {r[3]:13.5f}" for r in rows]
    return "\n".join(lines) + "\n"
