"""Issue 11b in both CLIs and the Python API: import-points, plan/simulate drift checks,
the drift estimate in the calibration file and the report's drift plot."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import campaign, measurement, planning, report
from pdcal.cli import main as pdcal_main
from conftest import run

SIM = ["--n-identify", "12", "--n-verify", "0", "--seed", "4", "--seconds-per-config", "300",
       "--seconds-per-repeat", "10", "--drift-check-every", "4", "--drift-mm-per-h", "0.012,-0.016,0"]


def _export(meas: Path, plan: Path, points: Path, scale: float = 1.0, unit: str = "mm") -> None:
    """The plan (run order, drift_check) and the point list of a simulated measurement file."""
    lines = meas.read_text().splitlines()
    head = lines[0].split(",")
    rows = [dict(zip(head, line.split(","))) for line in lines[1:]]
    order: dict[tuple[str, str], int] = {}
    plan_lines = ["x_mm,y_mm,z_mm,alpha_deg,beta_deg,g1_mm,g2_mm,g3_mm,g4_mm,g5_mm,drift_check"]
    pts = [f"name,x [{unit}],y [{unit}],z [{unit}],time [s]"]
    for r in rows:
        key = (r["set"], r["config"])
        if key not in order:
            order[key] = len(order)
            cols = ["x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg"] + [f"g{j}_mm" for j in range(1, 6)]
            plan_lines.append(",".join([r[c] for c in cols] + ["1" if r["set"] == "drift" else "0"]))
        for k in range(1, 4):
            xyz = [repr(float(r[f"m{k}{a}_mm"]) / scale) for a in "xyz"]
            pts.append(",".join([f"C{order[key]}_R{r['repeat']}_P{k}"] + xyz + [r["time_s"]]))
    plan.write_text("\n".join(plan_lines) + "\n")
    points.write_text("\n".join(pts) + "\n")


def test_import_points_round_trip_and_bad_units(cli: str, tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    r = run([cli, "simulate", *SIM, "-o", str(meas)])
    assert r.returncode == 0, r.stderr
    plan, pts, out = tmp_path / "plan.csv", tmp_path / "pts.csv", tmp_path / "imported.csv"
    _export(meas, plan, pts)
    r = run([cli, "import-points", str(pts), "--plan", str(plan), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert out.read_text() == meas.read_text()
    # metres read as millimetres: exit 2, a clear message, nothing written
    _export(meas, plan, pts, 1000.0, "m")
    bad = tmp_path / "bad.csv"
    r = run([cli, "import-points", str(pts), "--plan", str(plan), "--units", "mm", "-o", str(bad)])
    assert r.returncode == 2 and "says m" in r.stderr and not bad.exists()
    r = run([cli, "import-points", str(pts), "--plan", str(plan), "--pattern", "P{config}-{repeat}-{reflector}",
             "-o", str(bad)])
    assert r.returncode == 2 and "does not match the naming pattern" in r.stderr and not bad.exists()


def test_identify_reports_the_drift(cli: str, tmp_path: Path) -> None:
    meas, cal = tmp_path / "meas.csv", tmp_path / "cal.json"
    assert run([cli, "simulate", *SIM, "-o", str(meas)]).returncode == 0
    r = run([cli, "identify", str(meas), "--method", "linear", "-o", str(cal)])
    assert r.returncode == 0, r.stderr
    assert "warning: the tracker drifted" in r.stderr
    d = json.loads(cal.read_text())["drift"]
    assert d["warning"] and d["time_basis"] == "time_s"
    assert np.linalg.norm(np.array(d["translation_mm_per_h"]) - [0.012, -0.016, 0]) < 0.015
    assert len(d["reference"]["time_s"]) == 4 * 3


def test_python_api_import_and_report(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    assert pdcal_main(["simulate", *SIM, "-o", str(meas)]) == 0
    plan, pts, out = tmp_path / "plan.csv", tmp_path / "pts.csv", tmp_path / "imported.csv"
    _export(meas, plan, pts, 25.4, "in")
    m = measurement.import_points(pts, plan, out)
    want = measurement.read_measurements(meas)
    assert np.allclose(m.points, want.points, atol=1e-9) and m.set == want.set
    assert measurement.read_measurements(out).set == want.set
    assert m.set.count("drift") == 4 * 3 and len(m.set) == (12 + 4) * 3
    cal = pdcal.identify(str(meas), method="linear")
    png = report.plot_drift(cal, tmp_path / "drift.png")
    assert png is not None and Path(png).stat().st_size > 1000


def test_python_api_drift_simulate_identify_plan() -> None:
    """The drift options through the Python API: simulate with a clock, a drift and drift
    checks; identify estimates and removes it; plan inserts the drift checks."""
    sim = campaign.simulate(n_identify=12, n_verify=0, seed=4, seconds_per_config=300, seconds_per_repeat=10,
                         drift_check_every=4, drift_mm_per_h=[0.012, -0.016, 0])
    cal = pdcal.identify(sim, method="linear", drift_warning_mm=0.001)
    d = cal.native.drift
    assert d.estimated and d.time_basis == "time_s" and d.warning
    assert np.linalg.norm(np.asarray(d.translation_mm_per_h) - [0.012, -0.016, 0]) < 0.015
    quiet = pdcal.identify(sim, method="linear", drift_warning_mm=1.0)
    assert not quiet.native.drift.warning
    with pytest.raises(pdcal.PdcalError, match="drift_mm_per_h"):
        campaign.simulate(n_identify=3, n_verify=0, drift_mm_per_h=[0.0, 1.0])
    grid = np.asarray(pdcal._core.workspace_grid(pdcal.Mechanism()))[::997][:60]
    p = planning.plan(9, index="O1", candidates=grid, show_progress=False, certificate=False, drift_check_every=3)
    lines = p.csv.strip().splitlines()
    head = lines[0].split(",")
    flags = [line.split(",")[head.index("drift_check")] for line in lines[1:]]
    assert len(lines) - 1 == 9 + 4 and flags.count("1") == 4 and flags[0] == "1" and flags[-1] == "1"
