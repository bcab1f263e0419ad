"""Issue 24 in both CLIs and the Python API: the tracker noise estimated from the campaign (the
default) with its global test, --noise-model fixed, plan --noise-from, and the Leica export of
data/tracker-sim-B read as it comes (its notes, the environment in the measurement file and the
report's plot and warning)."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import measurement, report
from conftest import cli_path
from conftest import run as _run

ROOT = Path(__file__).resolve().parents[2]
SIMB = ROOT / "data" / "tracker-sim-B"
# A small campaign with isotropic 15 um noise: the datasheet (anisotropic) is wrong for it.


def run(cmd: list[str]) -> "subprocess.CompletedProcess[str]":
    r = _run(cmd)
    assert r.returncode == 0, r.stderr
    return r


SIM = ["--n-identify", "14", "--n-verify", "6", "--seed", "5", "--noise-model", "isotropic"]


@pytest.mark.parametrize("name", ["pdcal", "pdcal_cpp"])
def test_identify_estimates_the_noise_and_tests_itself(tmp_path: Path, name: str) -> None:
    meas, cal, fixed = tmp_path / "meas.csv", tmp_path / "cal.json", tmp_path / "fixed.json"
    run([cli_path(name), "simulate", *SIM, "-o", str(meas), "--truth", str(tmp_path / "truth.json")])
    r = run([cli_path(name), "identify", str(meas), "-o", str(cal)])
    assert "tracker noise: radial" in r.stdout and "global test passed" in r.stdout, r.stdout
    assert "differs from its datasheet by more than 1.5x" in r.stderr  # radial 15 um against 5 + 0.5 um/m
    d = json.loads(cal.read_text())
    est, gt = d["noise_estimation"], d["global_test"]
    assert est["estimated"] and est["datasheet_off"] and gt["passed"]
    assert abs(est["radial_mm"] - 0.0167) < 0.0035 and abs(est["transverse_mm"] - 0.0167) < 0.0025
    assert d["noise_model"]["radial_a_mm"] == pytest.approx(est["radial_mm"] / est["datasheet_radial_mm"] * 0.005)
    r = run([cli_path(name), "identify", str(meas), "--noise-model", "fixed", "-o", str(fixed)])
    f = json.loads(fixed.read_text())
    assert not f["noise_estimation"]["estimated"] and not f["global_test"]["passed"]
    assert f["global_test"]["variance_factor"] == pytest.approx(gt["datasheet_variance_factor"], rel=1e-6)
    assert "global test failed" in r.stdout and "the global test failed" in r.stderr


def test_python_identify_noise_models(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    run([cli_path("pdcal"), "simulate", *SIM, "-o", str(meas)])
    with pytest.warns(RuntimeWarning, match="1.5x"):
        c = pdcal.identify(meas)
    n = c.native.noise
    assert n.available and n.estimated and n.global_test_passed and 0.9 < n.variance_factor < 1.1
    assert "tracker noise: radial" in n.describe()
    with pytest.warns(RuntimeWarning, match="global test failed"):
        f = pdcal.identify(meas, noise_model="fixed")
    assert not f.native.noise.estimated and not f.native.noise.global_test_passed
    iso = pdcal.identify(meas, noise_model="isotropic")  # the truth, fixed: passes its test
    assert iso.native.noise.global_test_passed and not iso.native.noise.estimated


def test_plan_takes_the_noise_of_a_calibration(tmp_path: Path) -> None:
    meas, cal, out = tmp_path / "meas.csv", tmp_path / "cal.json", tmp_path / "plan.csv"
    run([cli_path("pdcal_cpp"), "simulate", *SIM, "-o", str(meas)])
    run([cli_path("pdcal_cpp"), "identify", str(meas), "-o", str(cal)])
    cand = tmp_path / "cand.csv"
    poses = pdcal._core.random_grid_poses(pdcal.Mechanism(), 60, 6)
    cand.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n" + "".join(
        ",".join(repr(float(v)) for v in (p[0], p[1], p[2], np.degrees(p[3]), np.degrees(p[4]))) + "\n" for p in np.asarray(poses)))
    r = run([cli_path("pdcal_cpp"), "plan", "-n", "8", "--index", "I", "--candidates", str(cand), "--method", "greedy",
             "--noise-from", str(cal), "-o", str(out)])
    noise = json.loads(cal.read_text())["noise_model"]
    js = json.loads(out.with_suffix(".json").read_text())
    assert js["predicted_error"]["tracker_noise"] == noise, r.stdout


@pytest.mark.parametrize("name", ["pdcal", "pdcal_cpp"])
def test_leica_export_of_sim_b_imports_as_it_comes(tmp_path: Path, name: str) -> None:
    out = tmp_path / "meas.csv"
    r = run([cli_path(name), "import-points", str(SIMB / "leica-export.csv"), "--plan", str(SIMB / "plan.csv"),
             "--allow-missing", "-o", str(out)])
    assert "leica-export.csv:11: row flagged Delete = TRUE: skipped" in r.stderr
    assert "columns not used by pdcal (ignored): Tilt  [deg]" in r.stderr
    head = out.read_text().splitlines()[0].split(",")
    assert head[-13:-9] == ["time_s", "temperature_c", "pressure_hpa", "humidity_pct"]
    assert head[-9:] == [f"m{k}{a}_sigma_mm" for k in (1, 2, 3) for a in "xyz"]  # U(95) / 1.96
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert len(rows) == 41 * 3


def test_leica_export_python_api_and_report(tmp_path: Path) -> None:
    out = tmp_path / "meas.csv"
    with pytest.warns(UserWarning) as notes:
        m = measurement.import_points(SIMB / "leica-export.csv", SIMB / "plan.csv", out, allow_missing=True)
    texts = [str(n.message) for n in notes]
    assert any("leica-export.csv:11: row flagged Delete = TRUE" in t for t in texts), texts
    assert sum("the point was not measured" in t for t in texts) == 3, texts
    assert len(m.set) == 123 and set(m.set) == {"identify", "drift"}
    ref = measurement.read_measurements(SIMB / "measurements.csv")
    keep = np.array([s != "verify" for s in ref.set])
    np.testing.assert_array_equal(np.isnan(m.points), np.isnan(ref.points[keep]))
    ok = ~np.isnan(m.points)
    np.testing.assert_array_equal(m.points[ok], ref.points[keep][ok])
    sig = pdcal._core.read_measurements(str(out)).sigma  # U(95) X/Y/Z / 1.96
    np.testing.assert_allclose(sig[ok], 0.0139 / 1.959963984540054, rtol=1e-12)
    calib = tmp_path / "cal.json"
    run([cli_path("pdcal"), "identify", str(out), "--no-covariance", "-o", str(calib)])
    with pytest.warns(RuntimeWarning, match="temperature at the tracker spans 1.3"):
        html = report.build_report(calib, tmp_path / "rep", measurements=out)
    text = html.read_text()
    assert (tmp_path / "rep" / "environment.png").exists()
    assert "Tracker noise at" in text and "Global test" in text and "spans 1.3" in text
