"""LinuxCNC with a described mechanism: `pdcal linuxcnc-config --mechanism hexapod` and the
kinematics module pdcalkins loaded with urdf= (cpp/c/pdcalkins.c), checked against the field's
own code and on a calibrated machine.

- LinuxCNC's genhexkins (its module, /usr/lib/linuxcnc/modules/genhexkins.so) loaded with the
  nominal hexapod's joint coordinates (data/mechanisms/hexapod: the base universal joints'
  centres in the base frame and the platform spherical joints' centres in the tool frame, mm)
  and pdcalkins' nominal inverse give the same legs over the hexapod's workspace grid. Both
  modules' own kinematicsInverse are run outside rtapi_app by tests/linuxcnc/kins_harness.c
  (dlopen, the module parameters set as rtapi_app sets them, the pins as `setp` would), which
  calls them directly: motion would pass the same EmcPose. The conventions converted: genhexkins'
  A B C are roll, pitch, yaw (R = Rz(C) Ry(B) Rx(A)) where pdcal's are R = Rx(A) Ry(B) Rz(C); its
  joints are the strut lengths, pdcal's legs the extensions from the home length.
- The headless G-code run (as test_linuxcnc.py's): a calibration whose errors are a seeded random
  draw of the classic set (+-0.2 mm), pdcalkins driving it; the joints LinuxCNC commands at the
  targets, put into the simulated true machine (FK of the description with those errors), land
  on the programmed points; the nominal module's joints (the same module without calibration,
  through the harness) miss by the errors' size."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pdcal
from pdcal import _core
from pdcal.linuxcnc_described import to_engine, to_world, write_described_config

from conftest import cli_path, run
from test_described import _rot_xyz
from test_described_compensation import classic_errors
from test_linuxcnc import BUILT_MODULE, _module_ready, launch, read_ini

HARNESS = Path(os.environ.get("PDCAL_KINS_HARNESS", str(BUILT_MODULE.parent / "kins_harness")))
GENHEXKINS = Path("/usr/lib/linuxcnc/modules/genhexkins.so")
UI = Path(__file__).with_name("linuxcnc_ui.py")


def genhex_pose(x: np.ndarray) -> list[float]:
    """pdcal's tool pose (mm, rad; R = Rx Ry Rz) as genhexkins' EmcPose (mm; A B C roll, pitch,
    yaw in degrees: R = Rz(C) Ry(B) Rx(A), posemath's pmRpyMatConvert)."""
    R = _rot_xyz(*x[3:])
    roll, pitch, yaw = np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(R[2, 0]), np.arctan2(R[1, 0], R[0, 0])
    return [*x[:3], *np.degrees([roll, pitch, yaw])]


def hexapod_joints(mech: pdcal.DescribedMechanism) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The base joints' centres (base frame), the platform joints' centres (tool frame), both 6 x 3
    mm, and the home leg lengths, from the description at home."""
    names = list(mech.link_names)
    P = mech.link_placements(mech.home)
    tool = P[names.index("tool")]
    base = np.array([P[names.index(f"u{k}_cross")][:3, 3] for k in range(1, 7)])
    tips = np.array([P[names.index(f"leg{k}_tip")][:3, 3] for k in range(1, 7)])
    platform = (np.linalg.inv(tool) @ np.column_stack([tips, np.ones(6)]).T).T[:, :3]
    return base, platform, np.linalg.norm(tips - base, axis=1)


def harness(module: Path, joints: int, args: list[str], lines: list[str]) -> np.ndarray:
    assert HARNESS.is_file(), f"{HARNESS} is missing: build the target kins_harness"
    r = subprocess.run([str(HARNESS), str(module), str(joints), *args], input="\n".join(lines) + "\n",
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert len(out) == len(lines) and not any(o.startswith("fail") for o in out), (r.stderr, out[:5])
    return np.array([[float(v) for v in o.split()] for o in out])


def pdcalkins_inverse(mech: pdcal.DescribedMechanism, x: np.ndarray, calibration: str = "") -> np.ndarray:
    """pdcalkins' own kinematicsInverse (urdf=, calibration=) of poses x (mm, rad): the joints."""
    w = to_world(mech, x)
    args = [f"param:urdf={mech.urdf_path}"] + ([f"param:calibration={calibration}"] if calibration else [])
    return harness(BUILT_MODULE, 6, args, ["i " + " ".join(repr(float(v)) for v in row) for row in w])


def test_genhexkins_and_pdcalkins_give_the_same_legs() -> None:
    assert GENHEXKINS.is_file(), f"{GENHEXKINS} is missing (LinuxCNC, linuxcnc-uspace)"
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    base, platform, L0 = hexapod_joints(hexapod)
    pins = [f"pin:genhexkins.{kind}.{k}.{ax}={v!r}" for kind, pts in (("base", base), ("platform", platform))
            for k in range(6) for ax, v in zip("xyz", pts[k].tolist())]
    grid = np.asarray(hexapod.workspace_grid())
    struts = harness(GENHEXKINS, 6, pins, ["i " + " ".join(repr(float(v)) for v in genhex_pose(x)) for x in grid])
    legs = pdcalkins_inverse(hexapod, grid)
    diff = float(np.max(np.abs((struts - L0) - legs)))
    print(f"genhexkins vs pdcalkins over the {len(grid)} poses of the hexapod's grid: {diff:.3g} mm "
          f"(legs over {float(np.ptp(legs)):.1f} mm)")
    assert len(grid) == 3375
    assert diff < 1e-9
    assert float(np.ptp(legs)) > 50  # the grid moves the legs


def test_pdcalkins_drives_the_ur5_in_degrees() -> None:
    """Revolute actuators: pdcalkins' joints are degrees, its world A B C degrees; its inverse is
    pdcal's compensation of the pose, its forward (seeded with its last solution) the pose back."""
    ur5 = pdcal.DescribedMechanism.from_file("ur5")
    grid = np.asarray(ur5.workspace_grid())
    x = grid[np.linspace(0, len(grid) - 1, 40).astype(int)]
    lines = []
    for row in to_world(ur5, x):
        lines.append("i " + " ".join(repr(float(v)) for v in row))
    joints = harness(BUILT_MODULE, 6, [f"param:urdf={ur5.urdf_path}"], lines)
    np.testing.assert_allclose(joints, np.degrees(ur5.compensate(x)), rtol=0, atol=1e-9)
    back = harness(BUILT_MODULE, 6, [f"param:urdf={ur5.urdf_path}"],
                   ["f " + " ".join(repr(float(v)) for v in j) for j in joints])
    np.testing.assert_allclose(back, to_world(ur5, x), rtol=0, atol=1e-8)


# ---- the configuration and the headless run on a calibrated hexapod --------------------------

@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("hexcal")
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    e = classic_errors(hexapod, 11)
    cal = d / "cal.json"
    cal.write_text(_core.described_calibration_json(hexapod, e, "classic"))
    return {"mech": hexapod, "errors": e, "cal": cal, "dir": d}


def test_described_config_files(calibrated: dict[str, Any]) -> None:
    hexapod = calibrated["mech"]
    cfg = write_described_config(calibrated["dir"] / "cfg", hexapod, calibrated["cal"])
    names = {p.name for p in cfg.directory.iterdir()}
    assert names == {"pdcal.ini", "pdcal.hal", "tool.tbl", "workspace-tour.ngc", "hexapod.urdf", "hexapod.yaml",
                     "calibration.json"}
    ini = read_ini(cfg.ini)
    assert ini["KINS"]["JOINTS"] == "6"
    assert ini["KINS"]["KINEMATICS"] == (f"pdcalkins urdf={cfg.directory / 'hexapod.urdf'} "
                                         f"calibration={cfg.directory / 'calibration.json'}")
    assert ini["TRAJ"]["COORDINATES"] == "X Y Z A B C"
    assert ini["JOINT_5"]["TYPE"] == "LINEAR" and ini["JOINT_5"]["MAX_LIMIT"] == "150"
    assert float(ini["AXIS_Z"]["MIN_LIMIT"]) == 750 and float(ini["AXIS_C"]["MAX_LIMIT"]) == pytest.approx(5.0018, abs=1e-3)
    # home: the compensated readings of the nominal home pose
    home = hexapod.compensate(np.asarray(hexapod.home_commanded)[None], str(calibrated["cal"]))[0]
    assert float(ini["JOINT_2"]["HOME"]) == pytest.approx(home[2], abs=1e-12)
    assert abs(home[2]) > 1e-3  # the calibration moves it
    assert "pdcal.hal" in ini["HAL"]["HALFILE"] and "joint.5.motor-pos-cmd" in (cfg.directory / "pdcal.hal").read_text()
    # the CLI writes the same INI
    r = run([cli_path("pdcal"), "linuxcnc-config", "--mechanism", "hexapod", "--calibration", str(calibrated["cal"]),
             "-o", str(calibrated["dir"] / "cli")])
    assert r.returncode == 0, r.stderr
    assert (calibrated["dir"] / "cli" / "pdcal.ini").read_text() == cfg.ini.read_text().replace(
        str(cfg.directory), str((calibrated["dir"] / "cli").resolve()))


def test_headless_gcode_on_the_calibrated_hexapod(calibrated: dict[str, Any]) -> None:
    _module_ready()
    hexapod, e, cal = calibrated["mech"], calibrated["errors"], calibrated["cal"]
    cfg = write_described_config(calibrated["dir"] / "run", hexapod, cal)
    grid = np.asarray(hexapod.workspace_grid())
    targets = to_world(hexapod, grid[np.linspace(0, len(grid) - 1, 8).astype(int)])
    work = Path(tempfile.mkdtemp(prefix="pdcal-lcnc-described-"))
    try:
        os.chmod(work, 0o777)
        run_dir = work / "config"
        shutil.copytree(cfg.directory, run_dir)
        ini = run_dir / "pdcal.ini"
        ini.write_text(ini.read_text().replace("DISPLAY = axis", "DISPLAY = ./ui.py").replace(
            str(cfg.directory), str(run_dir)))
        ui = run_dir / "ui.py"
        shutil.copyfile(UI, ui)
        env = {"PDCAL_UI_TOUR": str(run_dir / "workspace-tour.ngc"), "PDCAL_UI_AXES": cfg.axes,
               "PDCAL_UI_JOINTS": "6", "PDCAL_UI_TARGETS": json.dumps(targets.tolist())}
        res = launch(work, run_dir, ini, ui, env, 300)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert res["tour_errors"] == [], res["tour_errors"]
    rest = res["rest"]
    assert len(rest) == len(targets)
    J = np.array([r["joints"] for r in rest])
    assert np.allclose(np.array([r["commanded"] for r in rest]), targets, atol=1e-9)
    # the joints are pdcal's compensation of the targets
    x = to_engine(hexapod, targets)
    assert float(np.max(np.abs(J - hexapod.compensate(x, str(cal))))) < 1e-6
    truth = hexapod.with_errors(e)
    reached, _, _, ok = truth.fk(J)
    assert all(ok)
    landed = np.linalg.norm(reached[:, :3] - x[:, :3], axis=1)
    nominal_joints = pdcalkins_inverse(hexapod, x)
    missed_at, _, _, ok = truth.fk(nominal_joints)
    assert all(ok)
    missed = np.linalg.norm(missed_at[:, :3] - x[:, :3], axis=1)
    print(f"calibrated hexapod through LinuxCNC: lands within {landed.max():.2g} mm of the {len(x)} targets; "
          f"the nominal module's joints miss by {missed.mean():.3f} mm on average (max {missed.max():.3f})")
    assert float(landed.max()) < 1e-6
    assert float(np.max(np.abs(reached[:, 3:] - x[:, 3:]))) < 1e-9
    assert 0.05 < float(missed.mean()) < 2.0
