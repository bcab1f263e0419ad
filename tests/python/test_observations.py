"""Real campaigns (issue 11, first part) through both CLIs and the Python API: reflector cells
left empty, half-filled reflectors, gross outliers, and the tracker's anisotropic noise model."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import _core, campaign
from conftest import run


def _simulate(cli: str, tmp: Path, *extra: str) -> Path:
    meas = tmp / "meas.csv"
    r = run([cli, "simulate", "--n-identify", "30", "--n-verify", "10", "--seed", "3", "-o", str(meas),
             "--truth", str(tmp / "truth.json"), *extra])
    assert r.returncode == 0, r.stderr
    return meas


def test_cli_missing_points_and_outliers(cli: str, tmp_path: Path) -> None:
    meas = _simulate(cli, tmp_path, "--missing-fraction", "0.05", "--outliers", "2", "--outlier-mm", "1.0")
    assert ",," in meas.read_text()  # empty cells
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert len(truth["outliers"]) == 2 and truth["n_missing_points"] > 0
    assert truth["noise_model"]["kind"] == "anisotropic"
    cal = tmp_path / "cal.json"
    r = run([cli, "identify", str(meas), "-o", str(cal)])
    assert r.returncode == 0, r.stderr
    assert "outlier: identify config" in r.stdout and "observations:" in r.stdout
    j = json.loads(cal.read_text())
    found = {(p["config"], p["repeat"], p["reflector"]) for p in j["outliers"]["points"]}
    assert found == {(p["config"], p["repeat"], p["reflector"]) for p in truth["outliers"]}
    assert j["observations"]["points_observed"] == j["observations"]["points_expected"] - truth["n_missing_points"]
    assert j["noise_model"]["kind"] == "anisotropic"
    kept = tmp_path / "kept.json"
    r = run([cli, "identify", str(meas), "-o", str(kept), "--keep-outliers", "--triangle-tolerance-mm", "5"])
    assert r.returncode == 0, r.stderr
    assert json.loads(kept.read_text())["outliers"]["points"] == []


def test_cli_half_filled_reflector_is_exit_2(cli: str, tmp_path: Path) -> None:
    meas = _simulate(cli, tmp_path)
    lines = meas.read_text().splitlines()
    header = lines[0].split(",")
    row = lines[3].split(",")
    row[header.index("m2y_mm")] = ""
    lines[3] = ",".join(row)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "cal.json"
    r = run([cli, "identify", str(bad), "-o", str(out)])
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "bad.csv:4:" in r.stderr and "column m2y_mm" in r.stderr
    assert not out.exists()


def test_cli_isotropic_noise_model(cli: str, tmp_path: Path) -> None:
    meas = _simulate(cli, tmp_path, "--noise-model", "isotropic")
    assert json.loads((tmp_path / "truth.json").read_text())["noise_model"]["kind"] == "isotropic"
    cal = tmp_path / "cal.json"
    r = run([cli, "identify", str(meas), "-o", str(cal), "--noise-model", "isotropic", "--noise-a-mm", "0.015"])
    assert r.returncode == 0, r.stderr
    assert json.loads(cal.read_text())["noise_model"] == {"kind": "isotropic", "a_mm": 0.015, "b_mm_per_m": 0.0005}


def test_python_api_partial_and_outliers(tmp_path: Path) -> None:
    sim = campaign.simulate(seed=4, n_identify=30, n_verify=10, missing_fraction=0.1, outliers=3)
    assert sim.core.n_missing > 0 and len(sim.core.outliers) == 3
    cal = pdcal.identify(sim)
    assert len(cal.outliers) == 3 and all(o["sigmas"] > cal.native.outlier_threshold_sigmas for o in cal.outliers)
    assert cal.observations.rows_incomplete > 0
    pdcal.save_calibration(cal, tmp_path / "cal.json")
    back = pdcal.load_calibration(tmp_path / "cal.json")
    assert back.outliers == cal.outliers
    lin = pdcal.identify(sim, method="linear", triangle_tolerance_mm=5.0)
    assert any("left out" in n for n in lin.observations.notes)
    assert pdcal.identify(sim, keep_outliers=True, triangle_tolerance_mm=5.0).outliers == []


def test_python_noise_model() -> None:
    n = pdcal.tracker_noise()
    assert n.kind == _core.NoiseModelKind.Anisotropic
    x = np.array([0.0, 0.0, 4000.0])
    assert np.allclose(np.diag(n.covariance(x)), [(0.015 + 0.024) ** 2, (0.015 + 0.024) ** 2, (0.005 + 0.002) ** 2])
    iso = pdcal.tracker_noise("isotropic", a_mm=0.01, b_mm_per_m=0.0)
    assert np.allclose(iso.covariance(x), 1e-4 * np.eye(3))
    assert _core.outlier_threshold(1e-6) == pytest.approx(5.5376, abs=1e-4)
    with pytest.raises(pdcal.PdcalError):
        pdcal.tracker_noise("round")
