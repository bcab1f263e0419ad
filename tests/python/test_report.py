from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import measurement, report
from pdcal.demo import run_demo
from conftest import DATA, cli_path, run

@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cal = pdcal.identify(DATA / "measurements.csv", method="bundle")
    p = tmp_path_factory.mktemp("cal") / "cal.json"
    pdcal.save_calibration(cal, p)
    return p

def test_measurement_api() -> None:
    m = measurement.read_measurements(DATA / "measurements.csv")
    assert m.target.shape == (150, 5) and m.points.shape == (150, 9)
    assert m.set.count("identify") == 90
    layout = pdcal.Mechanism().reflectors
    T = measurement.tool_pose_from_reflectors(layout.T.reshape(9))
    np.testing.assert_allclose(T, np.eye(4), atol=1e-12)
    groups = measurement.average_repeats(DATA / "measurements.csv")
    assert len(groups) == 50 and all(g.n_repeats == 3 for g in groups)
    assert max(g.spread_mm for g in groups) < 0.1
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(10, 3)) * 100
    a = np.radians(20)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    reg = measurement.register_points(pts, pts @ R.T + [1, 2, 3])
    np.testing.assert_allclose(reg.T[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(reg.T[:3, 3], [1, 2, 3], atol=1e-10)
    assert reg.rms_mm < 1e-10
    with pytest.raises(ValueError, match="collinear"):
        measurement.register_points(np.outer(np.arange(5.0), [1, 1, 1]), np.outer(np.arange(5.0), [1, 1, 1]))
    with pytest.raises(ValueError, match="nope.csv"):
        measurement.read_measurements("nope.csv")

def test_report_from_calibration(calibration_file: Path, tmp_path: Path) -> None:
    out = report.build_report(calibration_file, tmp_path / "rep", truth=DATA / "truth.json",
                              measurements=DATA / "measurements.csv")
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>")
    images = re.findall(r'src="data:image/png;base64,', text)
    assert len(images) >= 5  # errors, identified errors, residuals, correlation, spectrum
    for name in ("errors_model.png", "identified_errors.png", "residuals.png", "singular_values.png"):
        assert (tmp_path / "rep" / name).stat().st_size > 10000
    cal = pdcal.load_calibration(calibration_file)
    verify_before = np.mean(cal.before.select("verify").position_mm)
    assert f"{verify_before:.4f}" in text
    assert "b1y" in text and "truth" in text

def test_report_cli_python(calibration_file: Path, tmp_path: Path) -> None:
    r = run([cli_path("pdcal"), "report", str(calibration_file), "-o", str(tmp_path / "r")])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "report.html").exists()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "pdcal-calibration", "version": 1}))
    r = run([cli_path("pdcal"), "report", str(bad), "-o", str(tmp_path / "r2")])
    assert r.returncode == 2 and "bad.json" in r.stderr
    assert not (tmp_path / "r2" / "report.html").exists()

def test_demo_small(tmp_path: Path) -> None:
    s = run_demo(tmp_path / "demo", candidates=2000, seed=3)
    rows = {(r[0], r[1]): r[2:] for r in s["rows"]}
    before = rows[("before calibration", "verify")]
    after = rows[("after: bundle + model compensation", "verify")]
    assert before[0] > 0.1  # mm: the machine is off before calibration
    assert after[0] < 0.03 and after[2] < 0.02  # mm, deg (alpha/beta)
    assert after[0] < before[0] / 10
    for f in ("plan.csv", "measurements.csv", "truth.json", "calibration.json", "report.html", "plan_history.png"):
        assert (tmp_path / "demo" / f).exists(), f
    # deterministic for a seed
    s2 = run_demo(tmp_path / "demo2", candidates=2000, seed=3)
    assert s2["rows"] == s["rows"]


def test_report_cli_with_plan(tmp_path: Path) -> None:
    run_demo(tmp_path / "demo", candidates=1000, seed=5)
    d = tmp_path / "demo"
    r = run([cli_path("pdcal"), "report", str(d / "calibration.json"), "--plan", str(d / "plan.csv"),
             "--measurements", str(d / "measurements.csv"), "--truth", str(d / "truth.json"), "-o", str(tmp_path / "r")])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "plan_configurations.png").stat().st_size > 10000
    assert "Fig. 14" in (tmp_path / "r" / "report.html").read_text()
    (d / "plan.json").write_text("{}")
    r = run([cli_path("pdcal"), "report", str(d / "calibration.json"), "--plan", str(d / "plan.csv"), "-o",
             str(tmp_path / "r3")])
    assert r.returncode == 2 and "missing key 'index'" in r.stderr
