"""Described mechanisms (docs/mechanisms.md) checked against the field's reference
implementation, Pinocchio (PyPI ``pin``, a test dependency only): pdcal's FK of the UR5 gives
Pinocchio's framesForwardKinematics; at pdcal's FK and IK solutions of the closed chains, the
closures computed from Pinocchio's frame placements (pinocchio.buildModelFromUrdf, which ignores
the loops) close."""
from __future__ import annotations

import numpy as np
import pinocchio as pin  # installed with the test tools (scripts/setup.sh test): a missing oracle fails
import pytest

import pdcal


def _pin_model(mech: pdcal.DescribedMechanism):  # type: ignore[no-untyped-def]
    model = pin.buildModelFromUrdf(mech.urdf_path)
    return model, model.createData()


def _pin_q(mech: pdcal.DescribedMechanism, model, q: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """pdcal's joint values (mm, rad) as Pinocchio's configuration (m, rad); joints pdcal fixed stay 0."""
    out = pin.neutral(model)
    for k, name in enumerate(mech.dof_names):
        j = model.getJointId(name)
        assert j < model.njoints, name
        scale = 1e-3 if model.joints[j].shortname() in ("JointModelPZ", "JointModelPrismaticUnaligned", "JointModelPX",
                                                        "JointModelPY") else 1.0
        out[model.joints[j].idx_q] = q[k] * scale
    return out


def _rot_xyz(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


def test_ur5_fk_equals_pinocchio() -> None:
    mech = pdcal.DescribedMechanism.from_file("ur5")
    assert mech.actuator_columns[0] == "shoulder_pan_joint_deg"
    assert mech.pose_columns == ["x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "gamma_deg"]
    model, data = _pin_model(mech)
    fid = model.getFrameId(mech.tool_frame)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, size=(1000, 6))
    poses, _, qs, ok = mech.fk(q)
    assert all(ok)
    worst_p = worst_r = 0.0
    for i in range(len(q)):
        pin.framesForwardKinematics(model, data, _pin_q(mech, model, qs[i]))
        T = data.oMf[fid]
        worst_p = max(worst_p, float(np.abs(poses[i, :3] * 1e-3 - T.translation).max()))
        worst_r = max(worst_r, float(np.abs(_rot_xyz(*poses[i, 3:]) - T.rotation).max()))
    print(f"UR5: pdcal FK vs Pinocchio over 1000 configurations: {worst_p:.3g} m, rotation {worst_r:.3g}")
    assert worst_p < 1e-12
    assert worst_r < 1e-12


def _closure_residual(mech: pdcal.DescribedMechanism, model, data, q: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    pin.framesForwardKinematics(model, data, _pin_q(mech, model, q))
    worst = 0.0
    for a, b, kind in mech.closures:
        A, B = data.oMf[model.getFrameId(a)], data.oMf[model.getFrameId(b)]
        worst = max(worst, float(np.abs(A.translation - B.translation).max()))
        if kind == "6d":  # as a length: the rotation's angle times 1 m
            worst = max(worst, float(np.abs(pin.log3(A.rotation.T @ B.rotation)).max()))
    return worst


@pytest.mark.parametrize("name", ["hexapod", "5bar_linkage"])
def test_closed_chains_close_in_pinocchio(name: str) -> None:
    mech = pdcal.DescribedMechanism.from_file(name)
    model, data = _pin_model(mech)
    rng = np.random.default_rng(5)
    grid = {"hexapod": [(-50, 50), (-50, 50), (750, 850), (-0.0873, 0.0873), (-0.0873, 0.0873), (-0.0873, 0.0873)],
            "5bar_linkage": [(-10, 50), (-910, -850)]}[name]
    targets = np.column_stack([rng.uniform(lo, hi, 200) for lo, hi in grid])
    poses, act, q_ik, ok = mech.ik(targets)
    assert all(ok)
    np.testing.assert_allclose(poses, targets, atol=1e-9)
    poses_fk, _, q_fk, ok_fk = mech.fk(act)
    assert all(ok_fk)
    np.testing.assert_allclose(poses_fk, targets, atol=1e-9)  # FK(IK(x)) = x
    worst = max(max(_closure_residual(mech, model, data, q) for q in q_ik),
                max(_closure_residual(mech, model, data, q) for q in q_fk))
    # the tool frame too: pdcal's pose at its solution is Pinocchio's at the same joints
    fid = model.getFrameId(mech.tool_frame)
    commanded = mech.commanded
    tool = 0.0
    for i in range(len(q_fk)):
        pin.framesForwardKinematics(model, data, _pin_q(mech, model, q_fk[i]))
        p = data.oMf[fid].translation * 1e3
        for c, coord in enumerate(commanded):
            if coord in "xyz":
                tool = max(tool, abs(poses_fk[i, c] - p["xyz".index(coord)]))
    print(f"{name}: closure residuals from Pinocchio's frames at pdcal's FK and IK solutions: {worst:.3g} m; "
          f"tool position vs Pinocchio {tool:.3g} mm")
    assert worst < 1e-12
    assert tool < 1e-9


def test_described_mechanism_errors() -> None:
    with pytest.raises(pdcal.PdcalError, match="neither a file nor a shipped description"):
        pdcal.DescribedMechanism.from_file("tricept")
    mech = pdcal.DescribedMechanism.from_file("hexapod")
    with pytest.raises(pdcal.PdcalError, match="poses: expected N x 6"):
        mech.ik(np.zeros((2, 3)))


def test_cli_ik_fk_on_a_description(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Both CLIs: ik and fk take --mechanism by short name or URDF path; the columns are the
    commanded coordinates and <joint>_mm / <joint>_deg; FK(IK(x)) = x through the files."""
    from conftest import ROOT, run

    poses = tmp_path / "poses.csv"
    poses.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n10,-5,800,1,-2,3\n-30,20,770,0,0,-4\n")
    r = run([cli, "ik", "--mechanism", "hexapod", "--poses", str(poses), "-o", str(tmp_path / "legs.csv")])
    assert r.returncode == 0, r.stderr
    legs = (tmp_path / "legs.csv").read_text().splitlines()
    assert legs[0].split(",")[-6:] == [f"leg{k}_mm" for k in range(1, 7)]
    urdf = ROOT / "data" / "mechanisms" / "hexapod" / "hexapod.urdf"
    r = run([cli, "fk", "--mechanism", str(urdf), "--actuators", str(tmp_path / "legs.csv"), "-o", str(tmp_path / "back.csv")])
    assert r.returncode == 0, r.stderr
    back = np.genfromtxt(tmp_path / "back.csv", delimiter=",", names=True)
    np.testing.assert_allclose(back["x_mm"], [10, -30], atol=1e-9)
    np.testing.assert_allclose(back["gamma_deg"], [3, -4], atol=1e-9)
    r = run([cli, "ik", "--mechanism", "tricept", "--poses", str(poses), "-o", str(tmp_path / "no.csv")])
    # a name that is neither a shipped description nor a .urdf path is read as a mechanism JSON file
    assert r.returncode == 2 and "cannot read tricept" in r.stderr
    assert not (tmp_path / "no.csv").exists()
