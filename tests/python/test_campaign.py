from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import _core, campaign
from conftest import DATA, cli_path, run


def _cal_json(path: Path, errors: np.ndarray, model: str = "paper") -> None:
    d = pdcal.errors_to_dict(errors)
    cal = {"format": "pdcal-calibration", "version": 1, "structural_model": model, "method": "test",
           "errors": d, "identified": {k: False for k in d}, "stddev": {k: 0.0 for k in d},
           "tracker_to_base": np.eye(4).tolist()}
    path.write_text(json.dumps(cal))


def _targets_csv(path: Path, T: np.ndarray) -> None:
    lines = ["tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg"]
    for r in T:
        lines.append(",".join(repr(float(v)) for v in [r[0], r[1], r[2], np.degrees(r[3]), np.degrees(r[4])]))
    path.write_text("\n".join(lines) + "\n")


def test_simulate_is_deterministic_and_exact() -> None:
    a = campaign.simulate(seed=4, n_identify=6, n_verify=3, noise="point", repeats=2)
    b = campaign.simulate(seed=4, n_identify=6, n_verify=3, noise="point", repeats=2)
    c = campaign.simulate(seed=5, n_identify=6, n_verify=3, noise="point", repeats=2)
    assert a.measurements_csv == b.measurements_csv
    assert a.measurements_csv != c.measurements_csv
    assert a.measurements_csv.count("\n") == 1 + 9 * 2
    # the truth is the exact FK of the commands on the machine with errors
    f = pdcal.fk(a.q, errors=a.errors)
    np.testing.assert_allclose(f.tool, a.tool, atol=1e-9)
    np.testing.assert_array_equal(a.errors, pdcal.random_errors(4))
    # before: the errors of the reached tool poses against the nominal targets
    dp = np.linalg.norm(a.tool[:, :3] - a.target_tool[:, :3], axis=1)
    np.testing.assert_allclose(a.before.position_mm, dp, rtol=1e-12)
    assert a.sets == ["identify"] * 6 + ["verify"] * 3
    # the truth file has the shared data's keys
    shared = json.loads((DATA / "truth.json").read_text())
    assert set(shared) <= set(a.truth)
    assert set(shared["poses"][0]) == set(a.truth["poses"][0])
    np.testing.assert_allclose(a.truth["tracker_pose_in_base"], shared["tracker_pose_in_base"], atol=1e-12)


def test_compensate_with_the_true_errors_is_exact() -> None:
    e = pdcal.random_errors(7)
    X5 = campaign.random_configurations(20, 7)
    T = np.asarray(_core.nominal_tool_targets(pdcal.Mechanism(), _core.StructuralModel.Paper, X5))
    r = campaign.compensate(T[:, :5], errors=e)
    f = pdcal.fk(r.q, errors=e)
    assert np.max(np.abs(f.tool[:, :3] - T[:, :3])) < 1e-9
    assert np.max(np.abs(f.tool[:, 3:5] - T[:, 3:5])) < 1e-9
    np.testing.assert_allclose(f.tool[:, 5], r.gamma, atol=1e-10)
    # the paper's method: better than nothing, worse than exact
    p = campaign.compensate(T[:, :5], errors=e, method="paper")
    fp = pdcal.fk(p.q, errors=e)
    nominal = campaign.compensate(T[:, :5])
    fn = pdcal.fk(nominal.q, errors=e)
    err_p = np.linalg.norm(fp.tool[:, :3] - T[:, :3], axis=1).mean()
    err_n = np.linalg.norm(fn.tool[:, :3] - T[:, :3], axis=1).mean()
    assert 1e-6 < err_p < 0.05 * err_n


def test_controller_status_path() -> None:
    c = campaign.compensator(errors=pdcal.random_errors(2))
    T = np.array([[0, 550, 580, 0, 0], [0, 550, 5000, 0, 0], [0, 550, np.nan, 0, 0]], dtype=float)
    out, codes = c.compensate_status(T)
    assert codes[0] == 0 and codes[1] != 0 and codes[2] == 1
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1])) and np.all(np.isnan(out[2]))
    assert _core.kin_code_name(int(codes[2])) != ""
    np.testing.assert_array_equal(c.compensate(T[:1]), out[:1])
    with pytest.raises(pdcal.PdcalError, match="row 1"):
        c.compensate(T[:2])


def test_simulate_cli_round_trip(cli: str, tmp_path: Path) -> None:
    m = tmp_path / "m.csv"
    t = tmp_path / "t.json"
    r = run([cli, "simulate", "--seed", "3", "--n-identify", "5", "--n-verify", "2", "--noise", "pose",
             "--repeats", "2", "-o", str(m), "--truth", str(t)])
    assert r.returncode == 0, r.stderr
    assert "before calibration" in r.stdout
    sim = campaign.simulate(seed=3, n_identify=5, n_verify=2, noise="pose", repeats=2)
    assert m.read_text() == sim.measurements_csv
    assert json.loads(t.read_text()) == sim.truth
    # bad inputs
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm,z_mm,alpha_rad,beta_deg\n0,550,500,0,0\n")
    r = run([cli, "simulate", "--identify", str(bad), "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "alpha_deg" in r.stderr
    far = tmp_path / "far.csv"
    far.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,5000,0,0\n")
    r = run([cli, "simulate", "--identify", str(far), "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "identify configuration 1" in r.stderr
    r = run([cli, "simulate", "--tracker-pose", "1,2", "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "--tracker-pose" in r.stderr
    assert not (tmp_path / "x.csv").exists()


def test_compensate_cli_round_trip(cli: str, tmp_path: Path) -> None:
    e = pdcal.random_errors(12)
    cal = tmp_path / "cal.json"
    _cal_json(cal, e)
    T = np.asarray(_core.nominal_tool_targets(pdcal.Mechanism(), _core.StructuralModel.Paper, campaign.random_configurations(5, 12)))
    tc = tmp_path / "targets.csv"
    _targets_csv(tc, T)
    out = tmp_path / "cmd.csv"
    for method in ("model", "paper"):
        r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(tc), "--method", method, "-o", str(out)])
        assert r.returncode == 0, r.stderr
        lines = out.read_text().splitlines()
        assert lines[0] == ("tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg,"
                            "g1_mm,g2_mm,g3_mm,g4_mm,g5_mm,gamma_deg")
        got = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
        ref = campaign.compensate(np.column_stack([got[:, :3], np.radians(got[:, 3:5])]), cal, method=method)
        np.testing.assert_allclose(got[:, 5:10], ref.q, atol=1e-12)
        np.testing.assert_allclose(np.radians(got[:, 10]), ref.gamma, atol=1e-14)
    # the model method with the true errors lands the machine on the targets
    r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(tc), "-o", str(out)])
    got = np.array([[float(v) for v in ln.split(",")] for ln in out.read_text().splitlines()[1:]])
    f = pdcal.fk(got[:, 5:10], errors=e)
    assert np.max(np.abs(f.tool[:, :3] - T[:, :3])) < 1e-9
    # bad inputs: exit 2, the row or column named
    bad = tmp_path / "bad.csv"
    bad.write_text("tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,0,0\n0,550,5000,0,0\n")
    r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(bad), "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "data row 2" in r.stderr, r.stderr
    bad.write_text("tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg\n0,550,580,0\n")
    r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(bad), "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "beta_deg" in r.stderr
    bad.write_text("tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,x,0\n")
    r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(bad), "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "alpha_deg" in r.stderr
    r = run([cli, "compensate", "--calibration", str(tmp_path / "none.json"), "--targets", str(tc),
             "-o", str(tmp_path / "x.csv")])
    assert r.returncode == 2 and "none.json" in r.stderr
    assert not (tmp_path / "x.csv").exists()


def test_study_small_is_deterministic(tmp_path: Path) -> None:
    # the paper-model machine, recovered exactly by the paper's parameter set
    kw = dict(n_identify=10, n_verify=5, repeats=2, seed=3, fit="paper")
    a = campaign.study(2, out=tmp_path / "a", **kw)  # type: ignore[arg-type]
    b = campaign.study(2, plots=False, **kw)  # type: ignore[arg-type]
    assert len(a.rows) == 2 * 3 * 3 * 2 * 2
    strip = [{k: v for k, v in r.items() if k != "identify_time_s"} for r in a.rows]
    assert strip == [{k: v for k, v in r.items() if k != "identify_time_s"} for r in b.rows]
    for name in ("study_runs.csv", "study_summary.csv", "study_summary.json", "fig17_none.png", "fig18_pose.png",
                 "fig21_point.png"):
        assert (tmp_path / "a" / name).stat().st_size > 100, name
    s = {(r["noise"], r["method"], r["compensation"], r["set"]): r for r in a.summary}
    # noise-free: errors of the paper's size before, none after the exact identification and compensation
    nf = s[("none", "linear", "model", "verify")]
    assert nf["before_mean_position_mm"] > 0.1
    assert nf["after_mean_position_mm"] < 1e-6
    assert nf["after_mean_alpha_beta_deg"] < 1e-6
    # the paper's method (one linear step, linear compensation) leaves a few microns
    pl = s[("none", "paper-linear", "paper", "verify")]
    assert 1e-5 < pl["after_mean_position_mm"] < 0.05
    # with noise: better than before, not exact
    for noise in ("pose", "point"):
        r = s[(noise, "bundle", "model", "verify")]
        assert 1e-4 < r["after_mean_position_mm"] < 0.2 * r["before_mean_position_mm"]
    js = json.loads((tmp_path / "a" / "study_summary.json").read_text())
    assert js["paper"]["noise_free_after"]["position_mm"] == 0.004
    assert "paper:" in campaign.format_summary(a.summary)


def test_study_cli(tmp_path: Path) -> None:
    r = run([cli_path("pdcal"), "study", "--runs", "1", "--n-identify", "8", "--n-verify", "3", "--repeats", "1",
             "--methods", "linear", "--noises", "none,pose", "--out", str(tmp_path), "--no-plots"])
    assert r.returncode == 0, r.stderr
    assert "linear" in r.stdout and (tmp_path / "study_summary.csv").exists()
    assert not (tmp_path / "fig17_none.png").exists()
    r = run([cli_path("pdcal"), "study", "--methods", "magic"])
    assert r.returncode == 2 and "magic" in r.stderr
    plan = tmp_path / "plan.csv"
    plan.write_text("x_mm,y_mm,z_mm,alpha_deg\n0,550,500,0\n")
    r = run([cli_path("pdcal"), "study", "--plan", str(plan), "--runs", "1"])
    assert r.returncode == 2 and "beta_deg" in r.stderr
