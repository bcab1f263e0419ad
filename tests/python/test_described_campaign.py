"""The campaign on a described mechanism (docs/mechanisms.md): simulate, identify and study
--mechanism M in both CLIs and in Python, with the same numbers; bad input exits 2 naming it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from conftest import cli_path, run


def _campaign(cli: str, tmp, name: str = "hexapod", extra: tuple[str, ...] = ()) -> tuple[str, str]:  # type: ignore[no-untyped-def]
    meas, truth = str(tmp / f"{name}.csv"), str(tmp / f"{name}_truth.json")
    r = run([cli, "simulate", "--mechanism", name, "--n-identify", "40", "--seed", "4", "-o", meas, "--truth", truth, *extra])
    assert r.returncode == 0, r.stderr
    assert "before calibration: mean position error" in r.stdout
    return meas, truth


def test_simulate_and_identify_in_both_clis_agree(tmp_path) -> None:  # type: ignore[no-untyped-def]
    outs = []
    for cli in ("pdcal", "pdcal_cpp"):
        d = tmp_path / cli
        d.mkdir()
        meas, _ = _campaign(cli_path(cli), d, extra=("--error-set", "classic"))
        cal = str(d / "cal.json")
        r = run([cli_path(cli), "identify", "--mechanism", "hexapod", "--error-set", "classic", meas, "-o", cal])
        assert r.returncode == 0, r.stderr
        assert "identified 42 errors of hexapod's set classic" in r.stdout
        outs.append((Path(meas).read_text(), json.loads(Path(cal).read_text())))
    assert outs[0][0] == outs[1][0]  # the same measurements, to the last digit
    a, b = outs[0][1], outs[1][1]
    assert a["errors"] == b["errors"] and a["mechanism"] == b["mechanism"]
    assert a["format"] == "pdcal-described-calibration"
    m = pdcal.DescribedMechanism.from_file("hexapod")
    assert a["mechanism"]["name"] == "hexapod" and len(a["mechanism"]["urdf_sha256"]) == 64
    # the Python API gives the CLI's numbers
    r = m.identify(str(tmp_path / "pdcal" / "hexapod.csv"), error_set="classic")
    assert r["errors"] == pytest.approx(a["errors"], abs=1e-12)
    assert r["verify_after"]["mean_position_mm"] < 0.3 * r["verify_before"]["mean_position_mm"]


def test_python_simulate_identify_and_the_truth() -> None:
    m = pdcal.DescribedMechanism.from_file("ur5")
    names = m.error_names()
    errors = np.zeros(len(names))
    errors[names.index("elbow_joint.dx_mm")] = 0.3
    errors[names.index("wrist_1_joint.offset_deg")] = np.radians(0.02)
    s = m.simulate(errors=errors, n_identify=40, n_verify=10, noise="none", seed=3)
    assert s["identify_before"]["mean_position_mm"] > 0.05
    assert s["measurements"].startswith("set,config,repeat,x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg,shoulder_pan_joint_deg")
    r = m.identify(s["measurements"], noise_model="fixed")
    assert r["converged"] and r["rms_point_residual_mm"] < 1e-6
    assert r["verify_after"]["max_position_mm"] < 1e-6  # noise-free: the identified machine predicts every point
    truth = json.loads(s["truth"])
    assert truth["errors"]["elbow_joint.dx_mm"] == pytest.approx(0.3)


def test_study_on_a_description_in_both_clis(tmp_path) -> None:  # type: ignore[no-untyped-def]
    outs = []
    for cli in ("pdcal", "pdcal_cpp"):
        r = run([cli_path(cli), "study", "--mechanism", "ur5", "--runs", "4", "--out", str(tmp_path / cli)])
        assert r.returncode == 0, r.stderr
        assert "study of ur5_robot over 4 seeds" in r.stdout
        outs.append(json.loads((tmp_path / cli / "study.json").read_text()))
    for o in outs:
        for c in o["cases"]:
            assert c.pop("time_s") > 0  # the one field that differs between runs
    assert outs[0] == outs[1]
    s = outs[0]
    assert s["mean_verify_mm"] < 0.1 * s["mean_before_mm"]
    assert 0.7 < s["ratio"] < 1.3
    py = pdcal.DescribedMechanism.from_file("ur5").study(runs=4)
    assert py["mean_verify_mm"] == pytest.approx(s["mean_verify_mm"], rel=1e-12)


def test_bad_input_on_a_description(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    meas, _ = _campaign(cli, tmp_path, name="ur5")
    # the UR5's measurements are not the hexapod's
    r = run([cli, "identify", "--mechanism", "hexapod", meas, "-o", str(tmp_path / "cal.json")])
    assert r.returncode == 2 and "unknown columns" in r.stderr and "missing columns" in r.stderr, r.stderr
    assert not (tmp_path / "cal.json").exists()
    # the reference's options
    r = run([cli, "identify", "--mechanism", "ur5", "--method", "linear", meas, "-o", str(tmp_path / "cal.json")])
    assert r.returncode == 2 and "identified by the bundle" in r.stderr, r.stderr
    r = run([cli, "simulate", "--mechanism", "ur5", "--nongeometric", "paper-experiment", "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "paper-experiment" in r.stderr, r.stderr  # a description's is a file of its own
    # a NaN in a measurement: the file and line
    text = Path(meas).read_text().splitlines()
    text[3] = text[3].rsplit(",", 1)[0] + ",nan"
    (tmp_path / "nan.csv").write_text("\n".join(text) + "\n")
    r = run([cli, "identify", "--mechanism", "ur5", str(tmp_path / "nan.csv"), "-o", str(tmp_path / "cal.json")])
    assert r.returncode == 2 and "nan.csv:4: column m1z_mm" in r.stderr, r.stderr
    # more configurations than the five-bar's grid has
    r = run([cli, "simulate", "--mechanism", "5bar_linkage", "--n-identify", "40", "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "25 reachable configurations, fewer than 60" in r.stderr, r.stderr
