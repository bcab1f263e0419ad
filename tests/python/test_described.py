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
    # the file's degrees are the API's radians: the CLI's legs are the API's at the same poses
    x = np.array([[10, -5, 800, 1, -2, 3], [-30, 20, 770, 0, 0, -4]], dtype=float)
    x[:, 3:] = np.radians(x[:, 3:])
    _, api_legs, _, ok = pdcal.DescribedMechanism.from_file("hexapod").ik(x)
    assert all(ok)
    cli_legs = np.genfromtxt(tmp_path / "legs.csv", delimiter=",", names=True)
    for k in range(6):
        np.testing.assert_allclose(cli_legs[f"leg{k + 1}_mm"], api_legs[:, k], rtol=0, atol=1e-9)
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


def test_cli_closures_file_elsewhere(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """--closures FILE: the description's YAML from another place than beside the URDF (a URDF
    copied alone); the same numbers as with the YAML beside it; a missing closures file, or
    --closures with a mechanism that is not a description, is exit 2 naming it, nothing written."""
    import shutil

    from conftest import ROOT, run

    src = ROOT / "data" / "mechanisms" / "hexapod"
    alone = tmp_path / "urdf-only"
    alone.mkdir()
    shutil.copy(src / "hexapod.urdf", alone / "machine.urdf")
    shutil.copy(src / "hexapod.yaml", tmp_path / "closures-v2.yaml")
    poses = tmp_path / "poses.csv"
    poses.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n10,-5,800,1,-2,3\n-30,20,770,0,0,-4\n")

    def ik(out: str, *extra: str):  # type: ignore[no-untyped-def]
        return run([cli, "ik", "--poses", str(poses), "-o", str(tmp_path / out), *extra])

    r = ik("beside.csv", "--mechanism", "hexapod")
    assert r.returncode == 0, r.stderr
    r = ik("no-yaml.csv", "--mechanism", str(alone / "machine.urdf"))
    assert r.returncode == 2 and "machine.yaml" in r.stderr, r.stderr
    assert not (tmp_path / "no-yaml.csv").exists()
    r = ik("elsewhere.csv", "--mechanism", str(alone / "machine.urdf"), "--closures", str(tmp_path / "closures-v2.yaml"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "elsewhere.csv").read_text() == (tmp_path / "beside.csv").read_text()
    r = run([cli, "fk", "--mechanism", str(alone / "machine.urdf"), "--closures", str(tmp_path / "closures-v2.yaml"),
             "--actuators", str(tmp_path / "elsewhere.csv"), "-o", str(tmp_path / "back.csv")])
    assert r.returncode == 0, r.stderr
    back = np.genfromtxt(tmp_path / "back.csv", delimiter=",", names=True)
    np.testing.assert_allclose(back["z_mm"], [800, 770], atol=1e-9)

    r = ik("missing.csv", "--mechanism", str(alone / "machine.urdf"), "--closures", str(tmp_path / "nope.yaml"))
    assert r.returncode == 2 and "nope.yaml" in r.stderr, r.stderr
    r = ik("json.csv", "--closures", str(tmp_path / "closures-v2.yaml"))
    assert r.returncode == 2 and "--closures" in r.stderr and "embedded reference mechanism" in r.stderr, r.stderr
    for name in ("missing.csv", "json.csv"):
        assert not (tmp_path / name).exists()


def test_python_closures_file_elsewhere(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """DescribedMechanism.from_file(path, closures=...): the same machine as with the YAML beside it."""
    import shutil

    from conftest import ROOT

    src = ROOT / "data" / "mechanisms" / "hexapod"
    shutil.copy(src / "hexapod.urdf", tmp_path / "machine.urdf")
    shutil.copy(src / "hexapod.yaml", tmp_path / "other.yaml")
    x = np.array([[10.0, -5.0, 800.0, np.radians(1), np.radians(-2), np.radians(3)]])
    _, ref, _, ok = pdcal.DescribedMechanism.from_file("hexapod").ik(x)
    moved = pdcal.DescribedMechanism.from_file(str(tmp_path / "machine.urdf"), closures=str(tmp_path / "other.yaml"))
    _, act, _, ok2 = moved.ik(x)
    assert all(ok) and all(ok2)
    np.testing.assert_array_equal(act, ref)
    with pytest.raises(pdcal.PdcalError, match="machine.yaml"):
        pdcal.DescribedMechanism.from_file(str(tmp_path / "machine.urdf"))


def test_cli_workspace_on_a_description(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """workspace --mechanism: the description's pdcal.workspace grid checked by both CLIs; the
    summary's counts are the Python API's; the CSV is its table in file units (mm, degrees); the
    actuators of reachable rows give their poses back through fk."""
    from conftest import run

    out = tmp_path / "grid.csv"
    r = run([cli, "workspace", "--mechanism", "hexapod", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    mech = pdcal.DescribedMechanism.from_file("hexapod")
    w = mech.check_workspace()
    assert w["n"] == 5 * 5 * 5 * 3 * 3 * 3 and w["failed"] == 0
    assert f"workspace grid of hexapod: {w['n']} configurations" in r.stdout
    assert f"reachable: {w['reachable']}, within the actuator limits: {w['within_limits']}" in r.stdout
    cols = mech.pose_columns + mech.actuator_columns + ["condition", "status"]
    grid = np.genfromtxt(out, delimiter=",", names=True)
    assert list(grid.dtype.names) == cols
    assert len(grid) == w["n"]
    table = np.array(w["table"], copy=True)
    for k, c in enumerate(cols):
        if c.endswith("_deg"):
            table[:, k] = np.degrees(table[:, k])
        np.testing.assert_allclose(grid[c], table[:, k], rtol=1e-12, atol=1e-12, err_msg=c)
    np.testing.assert_allclose(mech.workspace_grid(), w["table"][:, :6], rtol=0, atol=0)
    assert set(np.unique(grid["status"])) <= {0.0, 1.0}
    lim = mech.actuator_limits
    act = w["table"][:, 6:12]
    inside = np.all((act >= lim[:, 0]) & (act <= lim[:, 1]) | (lim[:, 0] == lim[:, 1]), axis=1)
    np.testing.assert_array_equal(grid["status"] == 0, inside)
    # fk of 25 rows' actuators: their poses
    rows = np.arange(0, w["n"], w["n"] // 25)[:25]
    acts = tmp_path / "legs.csv"
    header = ",".join(mech.actuator_columns)
    np.savetxt(acts, np.column_stack([grid[c][rows] for c in mech.actuator_columns]), delimiter=",",
               header=header, comments="", fmt="%.17g")
    r = run([cli, "fk", "--mechanism", "hexapod", "--actuators", str(acts), "-o", str(tmp_path / "back.csv")])
    assert r.returncode == 0, r.stderr
    back = np.genfromtxt(tmp_path / "back.csv", delimiter=",", names=True)
    for c in mech.pose_columns:
        np.testing.assert_allclose(back[c], grid[c][rows], atol=1e-8, err_msg=c)


def test_cli_workspace_of_an_arm_out_of_reach(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A workspace axis beyond the UR5's reach: those rows unreachable (status 2, zeros), the
    first named in the summary, exit 0 (the check is the answer); --closures selects the YAML."""
    import shutil

    from conftest import ROOT, run

    src = ROOT / "data" / "mechanisms" / "ur5"
    text = (src / "ur5_robot.yaml").read_text()
    assert "x: [0.38, 0.48, 5]" in text
    (tmp_path / "far.yaml").write_text(text.replace("x: [0.38, 0.48, 5]", "x: [0.43, 2.0, 2]"))
    shutil.copy(src / "ur5_robot.urdf", tmp_path / "ur5_robot.urdf")
    out = tmp_path / "grid.csv"
    r = run([cli, "workspace", "--mechanism", str(tmp_path / "ur5_robot.urdf"), "--closures",
             str(tmp_path / "far.yaml"), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    grid = np.genfromtxt(out, delimiter=",", names=True)
    n = 2 * 5 * 5 * 3 * 3 * 3
    assert len(grid) == n
    far = grid["x_mm"] == 2000.0
    assert far.sum() == n // 2
    assert np.all(grid["status"][far] == 2) and np.all(grid["condition"][far] == 0)
    assert np.all(grid["status"][~far] != 2)
    assert f"failing: {n // 2}" in r.stdout
    assert "first failure: row " in r.stdout and "x 2000 mm" in r.stdout


def test_generic_errors_python() -> None:
    """DescribedMechanism's generic errors: names and sets, the identification Jacobian (its
    reflector rows the first-order change of FK on the true machine), identifiability."""
    mech = pdcal.DescribedMechanism.from_file("hexapod")
    names = mech.error_names()
    assert len(names) == 6 * 28 + 6 and names[0] == "u1_x.dx_mm" and names[-1] == "leg6.offset_mm"
    assert mech.error_sets == ["full", "classic"] and len(mech.error_names("classic")) == 42
    legs = np.array([5.0, -3.0, 2.0, 0.0, 4.0, -1.0])
    J = mech.error_jacobian(legs)
    assert J["tool"].shape == (6, len(names)) and J["points"].shape == (9, len(names)) and not J["breaks_closure"]
    p = np.zeros(len(names))
    p[names.index("anchor3.dy_mm")] = 1e-3
    p[names.index("u2_x.dry_deg")] = 1e-6  # rad: the names carry the file units, the values the engine's
    p[names.index("leg4.offset_mm")] = -2e-3
    true = mech.with_errors(p)
    poses0, _, _, ok0 = mech.fk(legs[None, :])
    poses1, _, _, ok1 = true.fk(legs[None, :])
    assert ok0[0] and ok1[0]
    np.testing.assert_allclose(poses1[0] - poses0[0], J["tool"] @ p, rtol=1e-3, atol=1e-9)
    r = mech.identifiability("classic")
    assert len(r["identifiable"]) == 36 and len(r["redundant"]) == 6
    assert all("tracker." in red["reason"] for red in r["redundant"])
    with pytest.raises(pdcal.PdcalError, match="error set 'nope': not defined for hexapod"):
        mech.identifiability("nope")


# The measured counts (docs/mechanisms.md, "The generic error model"): the hexapod's classic set
# gives the textbook 36; the UR5 is seen through its one reflector; the five-bar's out-of-plane
# errors break its 6d closure and are left out.
@pytest.mark.parametrize("name,error_set,n_errors,identifiable,breaks", [
    ("hexapod", "classic", 42, 36, 0),
    ("hexapod", "full", 174, 45, 0),
    ("ur5", "full", 66, 19, 0),
    ("5bar_linkage", "full", 44, 9, 18),
])
def test_cli_identifiability_on_a_description(cli: str, tmp_path, name: str, error_set: str, n_errors: int,  # type: ignore[no-untyped-def]
                                              identifiable: int, breaks: int) -> None:
    """identifiability --mechanism: both CLIs print the counts and the redundant errors with
    their reasons, and -o writes them; the numbers are the Python API's."""
    import json

    from conftest import run

    out = tmp_path / "ident.json"
    args = [cli, "identifiability", "--mechanism", name, "-o", str(out)]
    r = run(args + (["--error-set", error_set] if error_set != "full" else []))
    assert r.returncode == 0, r.stderr
    mech = pdcal.DescribedMechanism.from_file(name)
    assert f"identifiability of {mech.name}, error set {error_set}: {n_errors} errors" in r.stdout
    assert f"identifiable: {identifiable} of {n_errors}" in r.stdout
    j = json.loads(out.read_text())
    assert j["mechanism"] == mech.name and j["error_set"] == error_set
    assert j["n_errors"] == n_errors and j["n_identifiable"] == identifiable and len(j["breaks_closure"]) == breaks
    assert j["n_columns"] == 6 + n_errors - breaks and j["order"][:6] == [f"tracker.{c}" for c in
                                                                           ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg")]
    api = mech.identifiability(error_set)
    assert j["identifiable_errors"] == api["identifiable"]
    assert [e["name"] for e in j["redundant_errors"]] == [e["name"] for e in api["redundant"]]
    for e in j["redundant_errors"]:
        assert f"    {e['name']}: {e['reason']}" in r.stdout
    assert j["breaks_closure"] == api["breaks_closure"]


def test_cli_validate_model_on_a_description(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """validate-model --mechanism: the generic error model within a percent of the exact kinematics
    with errors, the JSON and CSV written, the numbers the Python API's (same seed)."""
    import json

    from conftest import run

    out = tmp_path / "val"
    r = run([cli, "validate-model", "--mechanism", "hexapod", "--error-set", "classic", "--n", "15", "--seed", "3",
             "--out", str(out)])
    assert r.returncode == 0, r.stderr
    assert "validate-model: hexapod, error set classic: 42 errors drawn (seed 3), 15 configurations" in r.stdout
    j = json.loads((out / "validation.json").read_text())
    assert j["n_configurations"] == 15 and len(j["errors"]) == 42
    assert 0 < j["max_dp_deviation_percent"] < 1 and 0 < j["max_dOmega_deviation_percent"] < 1
    rows = np.genfromtxt(out / "validation_described.csv", delimiter=",", names=True)
    assert len(rows) == 15 and "gamma_deg" in rows.dtype.names
    assert np.max(rows["dp_deviation_percent"]) == pytest.approx(j["max_dp_deviation_percent"], rel=1e-12)
    api = pdcal.DescribedMechanism.from_file("hexapod").validate_model("classic", n=15, seed=3)
    assert api["max_dp_percent"] == pytest.approx(j["max_dp_deviation_percent"], rel=1e-12)
    assert api["exact"].shape == (15, 6)
    assert np.allclose(api["exact"][:, :3], np.column_stack([rows["dx_exact_mm"], rows["dy_exact_mm"], rows["dz_exact_mm"]]))
    assert not list(out.glob("*.png"))  # the reference's plots are not drawn for a description


def test_cli_identifiability_with_a_prior_on_generic_names(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """identifiability --mechanism ... --prior: a tolerances file over the generic names (a joint's
    groups too); the redundant errors it holds are named with their sigma, as in the Python API."""
    import json

    from conftest import run

    tol = tmp_path / "tol.json"
    tol.write_text(json.dumps({"format": "pdcal-tolerances", "version": 1,
                               "tolerances": {"leg1.dx_mm": 0.05, "u1_x.rotation": 0.01}}))
    out = tmp_path / "ident.json"
    r = run([cli, "identifiability", "--mechanism", "hexapod", "--prior", str(tol), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert f"with the prior {tol}: 4 redundant errors held by their tolerance alone, 125 undetermined" in r.stdout
    j = json.loads(out.read_text())
    assert j["held_by_prior"] == {"u1_x.drx_deg": 0.01, "u1_x.dry_deg": 0.01, "u1_x.drz_deg": 0.01, "leg1.dx_mm": 0.05}
    api = pdcal.DescribedMechanism.from_file("hexapod").identifiability(prior=str(tol))
    assert api["held_by_prior"] == j["held_by_prior"] and api["undetermined"] == j["undetermined"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "pdcal-tolerances", "version": 1, "tolerances": {"leg9.dx_mm": 0.1}}))
    r = run([cli, "identifiability", "--mechanism", "hexapod", "--prior", str(bad)])
    assert r.returncode == 2 and f"{bad}: tolerances: 'leg9.dx_mm': no joint 'leg9'" in r.stderr


def test_mechanism_from_file_reads_a_description(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """pdcal.Mechanism.from_file takes what --mechanism takes: a URDF path or a shipped name is a
    DescribedMechanism, a JSON file the reference kind."""
    from pathlib import Path

    h = pdcal.Mechanism.from_file("hexapod")
    assert isinstance(h, pdcal.DescribedMechanism) and h.name == "hexapod"
    urdf = Path(pdcal.DescribedMechanism.from_file("5bar_linkage").urdf_path)
    assert isinstance(pdcal.Mechanism.from_file(str(urdf)), pdcal.DescribedMechanism)
    p = tmp_path / "m.json"
    p.write_text(pdcal.Mechanism().to_json())
    assert isinstance(pdcal.Mechanism.from_file(str(p)), pdcal.Mechanism)
    with pytest.raises(pdcal.PdcalError, match="a described mechanism"):
        pdcal.mechanism.reference_from_file("hexapod")
