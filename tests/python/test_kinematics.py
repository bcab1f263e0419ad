from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from conftest import cli_path, run

HOME_Q = [202.786405, 459.619408, 459.619408, 237.286971, 237.286971]
POSE2_Q = [100.215622, 450.664305, 369.156233, 262.877401, 255.736353]


def test_reference_numbers() -> None:
    poses = np.array([[0, 550, 500, 0, 0], [60, 480, 450, np.radians(3), np.radians(-4)]])
    r = pdcal.ik(poses)
    np.testing.assert_allclose(r.q[0], HOME_Q, atol=1e-6)
    np.testing.assert_allclose(r.q[1], POSE2_Q, atol=1e-6)
    assert abs(np.degrees(r.gamma[1]) + 0.521535) < 1e-6
    assert r.gamma[0] == 0.0


@pytest.mark.parametrize("model", ["paper", "joint-axes"])
def test_fk_inverts_ik_with_random_errors(model: str) -> None:
    grid = pdcal.workspace_grid()
    assert grid.shape == (304920, 5)
    rng = np.random.default_rng(4)
    poses = grid[rng.choice(len(grid), 300, replace=False)]
    e = pdcal.random_errors(9)
    r = pdcal.ik(poses, errors=e, model=model)
    f = pdcal.fk(r.q, errors=e, model=model)
    assert np.max(np.abs(f.X[:, :3] - poses[:, :3])) < 1e-9
    assert np.max(np.abs(f.X[:, 3:5] - poses[:, 3:5])) < 1e-9
    assert np.max(np.abs(f.X[:, 5] - r.gamma)) < 1e-9
    # tool pose: {O3} is 80 mm along the platform z axis
    assert np.allclose(np.linalg.norm(f.tool[:, :3] - f.X[:, :3], axis=1), 80, atol=0.5)


def test_errors_name_pose_index_and_limb() -> None:
    poses = np.array([[0, 550, 500, 0, 0], [0, 550, 2000, 0, 0]])
    with pytest.raises(ValueError, match=r"pose 1: limb 1"):
        pdcal.ik(poses)
    with pytest.raises(pdcal.PdcalError, match="N x 5"):
        pdcal.ik(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="g1 is a length"):
        pdcal.errors_from_dict({"g1_deg": 0.1})
    bad = np.array([HOME_Q])
    bad[0, 3] = 320.0
    with pytest.raises(ValueError, match="configuration 0"):
        pdcal.fk(bad)


def test_errors_dict_round_trip() -> None:
    e = pdcal.random_errors(3)
    d = pdcal.errors_to_dict(e)
    assert list(d) == pdcal.error_keys()
    np.testing.assert_allclose(pdcal.errors_from_dict(d), e, rtol=1e-14, atol=1e-18)
    assert pdcal.ERROR_NAMES[5] == "b1y" and len(pdcal.ERROR_NAMES) == 44


def test_mechanism_file(tmp_path: Path) -> None:
    m = pdcal.Mechanism()
    text = m.to_json()
    j = json.loads(text)
    j["geometry"]["l1_mm"] = 610.0
    p = tmp_path / "m.json"
    p.write_text(json.dumps(j))
    m2 = pdcal.Mechanism.from_file(str(p))
    q1 = pdcal.ik(np.array([[0, 550, 500, 0, 0]]), mechanism=m2).q
    assert abs(q1[0, 0] - HOME_Q[0]) > 1.0
    j["geometry"]["bogus_mm"] = 1.0
    p.write_text(json.dumps(j))
    with pytest.raises(ValueError, match="unknown key 'geometry.bogus_mm'"):
        pdcal.Mechanism.from_file(str(p))


def test_workspace_check_summary() -> None:
    w = pdcal.workspace_check()
    assert w.summary.within_limits == 304920
    assert w.table.shape == (304920, 15)
    assert abs(w.summary.q_min[0] - 36.7) < 0.05
    assert "304920 configurations" in w.text


def _write(p: Path, text: str) -> Path:
    p.write_text(text)
    return p


def test_cli_round_trip(cli: str, tmp_path: Path) -> None:
    poses = _write(tmp_path / "poses.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n60,480,450,3,-4\n")
    q = tmp_path / "q.csv"
    r = run([cli, "ik", "--poses", str(poses), "-o", str(q)])
    assert r.returncode == 0, r.stderr
    lines = q.read_text().splitlines()
    assert lines[0] == "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg,g1_mm,g2_mm,g3_mm,g4_mm,g5_mm"
    vals = [float(v) for v in lines[2].split(",")]
    np.testing.assert_allclose(vals[6:], POSE2_Q, atol=1e-6)
    x = tmp_path / "x.csv"
    r = run([cli, "fk", "--actuators", str(q), "-o", str(x)])
    assert r.returncode == 0, r.stderr
    head = x.read_text().splitlines()[0].split(",")
    row = [float(v) for v in x.read_text().splitlines()[2].split(",")]
    got = dict(zip(head, row))
    assert abs(got["x_mm"] - 60) < 1e-9 and abs(got["beta_deg"] + 4) < 1e-9
    assert "tool_gamma_deg" in got
    r = run([cli, "ik", "--poses", str(poses), "-o", "-"])
    assert r.returncode == 0 and r.stdout.splitlines()[0].startswith("x_mm")


def test_both_clis_agree(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    grid = pdcal.workspace_grid()[rng.choice(304920, 50, replace=False)]
    text = "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n" + "".join(
        f"{a},{b},{c},{float(np.degrees(d))!r},{float(np.degrees(e))!r}\n" for a, b, c, d, e in grid)
    poses = _write(tmp_path / "p.csv", text)
    errs = _write(tmp_path / "e.json", json.dumps({"errors": pdcal.errors_to_dict(pdcal.random_errors(2))}))
    outs = []
    for name in ("pdcal", "pdcal_cpp"):
        o = tmp_path / f"{name}.csv"
        r = run([cli_path(name), "ik", "--poses", str(poses), "--errors", str(errs), "--model", "joint-axes", "-o", str(o)])
        assert r.returncode == 0, r.stderr
        outs.append(o.read_text())
    assert outs[0] == outs[1]


@pytest.mark.parametrize("content,fragment", [
    ("x_mm,y_mm,z_mm,alpha_deg\n0,550,500,0\n", "missing column beta_deg"),
    ("x_mm,y_mm,z_mm,alpha_rad,beta_deg\n0,550,500,0,0\n", "the unit must be deg"),
    ("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,abc,0,0\n", ":2: column z_mm"),
    ("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,2000,0,0\n", "pose 1: limb 1"),
])
def test_cli_bad_input(cli: str, tmp_path: Path, content: str, fragment: str) -> None:
    poses = _write(tmp_path / "poses.csv", content)
    out = tmp_path / "out.csv"
    r = run([cli, "ik", "--poses", str(poses), "-o", str(out)])
    assert r.returncode == 2
    assert fragment in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
    assert poses.read_text() == content


def test_cli_errors_file_number_out_of_range(cli: str, tmp_path: Path) -> None:
    """Issue 14: a number out of the range of a double in an errors file (found by fuzzing)."""
    poses = _write(tmp_path / "poses.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n")
    errors = _write(tmp_path / "E.json", '{"errors": {"g1_mm": 0.011e9999}}\n')
    out = tmp_path / "out.csv"
    r = run([cli, "ik", "--poses", str(poses), "--errors", str(errors), "-o", str(out)])
    assert r.returncode == 2, r.stderr
    assert f"{errors}: malformed JSON at line 1, column 22" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_workspace(cli: str, tmp_path: Path) -> None:
    out = tmp_path / "grid.csv"
    r = run([cli, "workspace", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert "within the actuator limits: 304920" in r.stdout
    with out.open() as f:
        assert f.readline().startswith("x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg,g1_mm")
