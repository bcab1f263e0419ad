from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from conftest import DATA, run

MEAS = DATA / "measurements.csv"


def _euler_xyz(R: np.ndarray) -> np.ndarray:
    return np.array([np.arctan2(-R[1, 2], R[2, 2]), np.arcsin(np.clip(R[0, 2], -1, 1)), np.arctan2(-R[0, 1], R[0, 0])])


def _rot_xyz(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.array([[cb * cc, -cb * sc, sb],
                     [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -cb * sa],
                     [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb]])


def _read_arrays(path: Path) -> pdcal.Measurements:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    deg = np.pi / 180
    target = np.array([[float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"]), float(r["alpha_deg"]) * deg,
                        float(r["beta_deg"]) * deg] for r in rows])
    q = np.array([[float(r[f"g{i}_mm"]) for i in range(1, 6)] for r in rows])
    pts = np.array([[float(r[f"m{k}{c}_mm"]) for k in (1, 2, 3) for c in "xyz"] for r in rows])
    return pdcal.Measurements(set=[r["set"] for r in rows], config=np.array([int(r["config"]) for r in rows]),
                              repeat=np.array([int(r["repeat"]) for r in rows]), target=target, q=q, points=pts,
                              source=str(path))


@pytest.fixture(scope="module")
def bundle() -> pdcal.Calibration:
    # data/tracker-sim-A: isotropic point noise on a paper-model machine (its README): identified
    # with that noise model and the paper's parameter set, as the C++ test does.
    return pdcal.identify(MEAS, method="bundle", noise_model="isotropic", fit="paper")


def test_bundle_predicts_the_truth(bundle: pdcal.Calibration) -> None:
    """Predicted verification tool poses, mapped into the truth's base frame through the tracker
    frame (D = T_true T_cal^-1), against the true poses: within the noise (see the C++ test)."""
    truth = json.loads((DATA / "truth.json").read_text())
    T_true = np.array(truth["tracker_pose_in_base"])
    D = T_true @ np.linalg.inv(bundle.tracker_to_base)
    with open(MEAS, newline="") as f:
        rows = {(r["set"], int(r["config"])): r for r in csv.DictReader(f)}
    deg = np.pi / 180
    dps, dabs = [], []
    for p in truth["poses"]:
        if p["set"] != "verify":
            continue
        r = rows[("verify", p["config"])]
        q = np.array([[float(r[f"g{i}_mm"]) for i in range(1, 6)]])
        tool = pdcal.fk(q, errors=bundle.errors, check_limits=False).tool[0]
        P = D[:3, :3] @ tool[:3] + D[:3, 3]
        R = D[:3, :3] @ _rot_xyz(*tool[3:])
        dps.append(np.linalg.norm(P - np.array(p["tool_position_mm"])))
        de = _euler_xyz(R) - np.array(p["tool_euler_xyz_deg"]) * deg
        dabs.append(np.linalg.norm(de[:2]) / deg)
    assert len(dps) == 20
    assert np.mean(dps) < 0.010  # paper: 0.015 mm
    pred = bundle.predicted_sd.select("verify")
    assert 0.4 * np.mean(pred.position_mm) < np.mean(dps) < 2 * np.mean(pred.position_mm)
    assert np.mean(dabs) < 0.006  # paper: 0.019 deg
    assert bundle.stats("before", "verify")["mean_position_mm"] > 0.1


def test_result_fields(bundle: pdcal.Calibration) -> None:
    k = len(bundle.identified_indices)
    assert bundle.covariance.shape == (k, k)
    assert np.allclose(np.diag(bundle.correlation), 1.0)
    assert np.all(bundle.stddev[bundle.identified] > 0)
    assert np.all(bundle.stddev[~bundle.identified] == 0)
    assert {"x0", "y0", "z0", "a0", "b0", "c0"} <= set(bundle.fixed_names)
    assert bundle.point_residuals_mm.shape == (90, 3)
    assert bundle.summary.converged and bundle.summary.termination == "CONVERGENCE"
    assert bundle.before.select("verify").position_mm.shape == (20,)
    assert len(bundle.input_sha256) == 64
    assert bundle.input_sha256 == pdcal._core.sha256_hex(MEAS.read_bytes())
    assert "verify" in bundle.summary_text()


@pytest.mark.parametrize("method", ["paper-linear", "linear"])
def test_pose_level_methods(method: str) -> None:
    cal = pdcal.identify(MEAS, method=method)
    assert cal.method == method
    assert cal.stats("after", "verify")["mean_position_mm"] < 0.03
    if method == "paper-linear":
        assert cal.fixed_names == ["b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"]


def test_arrays_give_the_file_result() -> None:
    m = _read_arrays(MEAS)
    a = pdcal.identify(m, method="linear")
    b = pdcal.identify(MEAS, method="linear")
    np.testing.assert_allclose(a.errors, b.errors, rtol=0, atol=1e-9)
    bad = pdcal.Measurements(m.set, m.config, m.repeat, m.target, m.q, m.points.copy(), "bad")
    bad.points[3, 4] = np.nan
    with pytest.raises(pdcal.PdcalError, match="bad"):
        pdcal.identify(bad)
    few = pdcal.Measurements(m.set[:9], m.config[:9], m.repeat[:9], m.target[:9], m.q[:9], m.points[:9], "few")
    with pytest.raises(pdcal.PdcalError, match="rank-deficient"):
        pdcal.identify(few, method="linear")


def test_save_load_round_trip(bundle: pdcal.Calibration, tmp_path: Path) -> None:
    p = tmp_path / "cal.json"
    pdcal.save_calibration(bundle, p)
    c = pdcal.load_calibration(p)
    np.testing.assert_allclose(c.errors, bundle.errors, rtol=1e-15, atol=1e-18)
    assert list(c.identified) == list(bundle.identified)
    np.testing.assert_allclose(c.tracker_to_base, bundle.tracker_to_base, rtol=1e-15, atol=1e-12)
    assert c.to_json() == bundle.to_json()
    d = json.loads(p.read_text())
    assert d["format"] == "pdcal-calibration" and d["version"] == 1
    assert d["provenance"]["pdcal_version"] == pdcal.__version__
    d["stddev"]["l1_mm"] = "x"
    (tmp_path / "bad.json").write_text(json.dumps(d))
    with pytest.raises(pdcal.PdcalError, match="stddev.l1_mm"):
        pdcal.load_calibration(tmp_path / "bad.json")


def test_cli_identify(cli: str, tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    r = run([cli, "identify", str(MEAS), "--method", "linear", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert "verify" in r.stdout and "after" in r.stdout
    cal = pdcal.load_calibration(out)
    assert cal.method == "linear"
    r = run([cli, "identify", str(tmp_path / "missing.csv"), "-o", str(out)])
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "missing.csv" in r.stderr


def test_both_clis_write_the_same_file(tmp_path: Path) -> None:
    from conftest import cli_path

    outs = []
    for name in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"{name}.json"
        r = run([cli_path(name), "identify", str(MEAS), "--method", "bundle", "--threads", "1", "-o", str(out)])
        assert r.returncode == 0, r.stderr
        d = json.loads(out.read_text())
        d["solver"].pop("time_s")
        outs.append(d)
    a, b = outs
    # The covariance (SuiteSparse QR) agrees to rounding, not bit for bit; the rest exactly.
    for key in ("stddev", "covariance"):
        x, y = a.pop(key), b.pop(key)
        if key == "stddev":
            x, y = list(x.values()), list(y.values())
        else:
            x, y = x["matrix"], y["matrix"]
        np.testing.assert_allclose(np.array(x), np.array(y), rtol=1e-8, atol=1e-30)
    # Propagated through a covariance whose weak directions have sigma ~ 10 mm, the predicted
    # pose sd (~4 um) keeps about 8 digits of that rounding.
    x, y = a["residuals"].pop("predicted_sd"), b["residuals"].pop("predicted_sd")
    np.testing.assert_allclose(x["position_mm"], y["position_mm"], rtol=1e-6)
    assert a == b


# ---- where the fixed errors' values come from (issue 25) ---------------------------------------

BASE = ("x0", "y0", "z0", "a0", "b0", "c0")


@pytest.mark.parametrize("method", ["bundle", "linear", "paper-linear"])
def test_fixed_errors_say_where_their_values_come_from(cli: str, method: str, tmp_path: Path) -> None:
    """Every error not identified has a source in the file and in the CLI's summary; the base
    errors come from the registration, the bundle's other held errors from its linear start,
    and those held at 0 are exactly 0."""
    out = tmp_path / "cal.json"
    r = run([cli, "identify", str(MEAS), "--method", method, "-o", str(out)])
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    fixed = {k: v for k, v in d["identified"].items() if not v}
    assert sorted(d["fixed"]) == sorted(fixed), (d["fixed"], fixed)
    cal = pdcal.load_calibration(out)
    src = cal.fixed_source
    assert sorted(src) == sorted(cal.fixed_names) and all(src.values())
    for name, how in src.items():
        i = pdcal.ERROR_NAMES.index(name)
        if name in BASE:
            assert how == "registration"
        elif how == "nominal":
            assert cal.errors[i] == 0.0, name
        else:
            assert method == "bundle" and how == "linear" and cal.errors[i] != 0.0, (name, how)
    if method == "bundle":
        assert {"x0", "z0"} <= set(src) and "linear" in src.values()
        lin = pdcal.identify(MEAS, method="linear")
        for name, how in src.items():  # taken over: the linear start's value (the same options)
            if how == "linear":
                assert lin.identified[pdcal.ERROR_NAMES.index(name)], name
    line = [s for s in r.stdout.splitlines() if s.startswith("fixed (values held, not estimated):")]
    assert len(line) == 1, r.stdout
    assert all(f"{n} ({h})" in line[0] for n, h in src.items())


def test_fixed_key_is_checked_on_reading(tmp_path: Path) -> None:
    cal = pdcal.identify(MEAS, method="bundle", noise_model="isotropic")  # sim-A's tracker: no datasheet warning
    d = json.loads(cal.to_json())
    for bad, needle in (({"g1_mm": "linear"}, "key 'fixed.g1_mm': the error is identified, not fixed"),
                        ({"b1y_mm": "guess"}, "key 'fixed.b1y_mm': expected registration, linear or nominal"),
                        ({"nope_mm": "nominal"}, "key 'fixed.nope_mm': not one of the 44 errors")):
        e = dict(d, fixed=bad)
        (tmp_path / "bad.json").write_text(json.dumps(e))
        with pytest.raises(pdcal.PdcalError, match=needle):
            pdcal.load_calibration(tmp_path / "bad.json")
    old = {k: v for k, v in d.items() if k != "fixed"}  # a file written before the key: reads, sources unknown
    (tmp_path / "old.json").write_text(json.dumps(old))
    c = pdcal.load_calibration(tmp_path / "old.json")
    assert set(c.fixed_source.values()) == {""}
