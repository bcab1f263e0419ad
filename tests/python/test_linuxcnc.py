"""LinuxCNC: the configuration writer (``pdcal linuxcnc-config``) and a headless run of the
generated configuration through LinuxCNC 2.9 with the kinematics module pdcalkins.

The headless run (as LinuxCNC's own tests: ``linuxcnc -r`` with a Python [DISPLAY] program,
tests/python/linuxcnc_ui.py) homes, runs the workspace tour, moves to each target by MDI and
runs a program that leaves the workspace. For every sample the joints must equal ``pdcal
compensate`` of the world pose (1e-6 mm) and forward(inverse) must return the pose (1e-9).
The commanded joints are then put into the simulated true machine: the calibrated
configuration lands within the calibration's accuracy, the nominal one about 0.6 mm off.

As root (CI), LinuxCNC runs with RTAPI_UID=65534 and a FIFO path that uid may write. The run
is limited in time and every LinuxCNC process it started (told by its unique RTAPI_FIFO_PATH
in the process environment) is ended by pid afterwards, also on failure."""
from __future__ import annotations

import configparser
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pdcal
from pdcal import campaign, linuxcnc

from conftest import ROOT, cli_path, run

# the module `make linuxcnc-module` builds; $PDCAL_PDCALKINS: another build's
BUILT_MODULE = Path(os.environ.get("PDCAL_PDCALKINS", str(ROOT / "build" / "cpp" / "linuxcnc" / "pdcalkins.so")))
UI = Path(__file__).with_name("linuxcnc_ui.py")
LCNC_PROCS = ("rtapi_app", "milltask", "io", "halui", "linuxcncsvr", "halcmd")


def read_ini(path: Path) -> configparser.ConfigParser:
    p = configparser.ConfigParser(interpolation=None, strict=True, inline_comment_prefixes=None)
    p.optionxform = str  # type: ignore[assignment,method-assign]
    p.read(path)
    return p


# ---- the writer --------------------------------------------------------------------------

def test_nominal_config_limits_home_and_files(tmp_path: Path) -> None:
    cfg = linuxcnc.write_config(tmp_path / "nom")
    d = cfg.directory
    assert sorted(p.name for p in d.glob("*.ini")) == ["pdcal.ini"]
    assert {p.name for p in d.iterdir()} == {"pdcal.ini", "pdcal.hal", "tool.tbl", "workspace-tour.ngc"}
    ini = read_ini(cfg.ini)
    assert ini["KINS"]["KINEMATICS"] == "pdcalkins"
    assert ini["KINS"]["JOINTS"] == "5"
    assert ini["DISPLAY"]["DISPLAY"] == "axis"
    assert ini["TRAJ"]["COORDINATES"] == "X Y Z A B"
    assert ini["TRAJ"]["LINEAR_UNITS"] == "mm" and ini["TRAJ"]["ANGULAR_UNITS"] == "degree"
    # joint limits = the strokes of the reference mechanism
    strokes = [(0, 460), (280, 640), (280, 640), (140, 300), (140, 300)]
    for j, (lo, hi) in enumerate(strokes):
        sec = ini[f"JOINT_{j}"]
        assert (float(sec["MIN_LIMIT"]), float(sec["MAX_LIMIT"])) == (lo, hi)
        assert float(sec["HOME_SEARCH_VEL"]) == 0 and float(sec["HOME_LATCH_VEL"]) == 0
        assert sec["HOME"] == sec["HOME_OFFSET"]
    # home: the nominal IK of the mechanism's home X' = (0, 550, 500, 0, 0)
    q_home = pdcal.ik(np.array([[0.0, 550.0, 500.0, 0.0, 0.0]])).q[0]
    assert [float(ini[f"JOINT_{j}"]["HOME"]) for j in range(5)] == pytest.approx(q_home, abs=1e-12)
    assert [float(v) for v in ini["TRAJ"]["HOME"].split()] == pytest.approx([0, 550, 580, 0, 0], abs=1e-9)
    # axis limits (default outer): the platform box x [-100, 100], y [450, 650], z [420, 580]
    # grown by the tool offset R e_z 80 mm over alpha, beta in [-5, 5] deg (80 sin 5 deg in x, y;
    # 80 cos^2 5 deg .. 80 in z; the parasitic gamma turns the offset a little), rounded outwards
    s5, c5 = np.sin(np.radians(5)), np.cos(np.radians(5))
    want = [(-100 - 80 * s5, 100 + 80 * s5), (450 - 80 * s5, 650 + 80 * s5), (420 + 80 * c5 * c5, 580 + 80),
            (-5, 5), (-5, 5)]
    assert cfg.axis_limits_kind == "outer"
    for i, ax in enumerate("XYZAB"):
        lo, hi = float(ini[f"AXIS_{ax}"]["MIN_LIMIT"]), float(ini[f"AXIS_{ax}"]["MAX_LIMIT"])
        assert (lo, hi) == tuple(cfg.axis_limits[i])
        assert want[i][0] - 0.05 <= lo <= want[i][0] + 1e-9 and want[i][1] - 1e-9 <= hi <= want[i][1] + 0.05, (ax, lo, hi)
    assert cfg.grid_size == len(pdcal.workspace_grid()) and cfg.grid_cut_off == 0
    # inner: the platform box shrunk by the same offset: every position reachable at every A, B
    inner = linuxcnc.write_config(tmp_path / "inner", axis_limits="inner")
    want = [(-100 + 80 * s5, 100 - 80 * s5), (450 + 80 * s5, 650 - 80 * s5), (420 + 80, 580 + 80 * c5 * c5),
            (-5, 5), (-5, 5)]
    ini_in = read_ini(inner.ini)
    for i, ax in enumerate("XYZAB"):
        lo, hi = float(ini_in[f"AXIS_{ax}"]["MIN_LIMIT"]), float(ini_in[f"AXIS_{ax}"]["MAX_LIMIT"])
        assert want[i][0] <= lo < want[i][0] + 1e-3 and want[i][1] - 1e-3 < hi <= want[i][1], (ax, lo, hi)
    # the inner box cuts off part of the grid, counted: the tool poses outside it
    tool = linuxcnc.grid_tool_poses(pdcal.Mechanism())
    assert inner.grid_cut_off == int(linuxcnc.outside_limits(tool, inner.axis_limits).sum())
    assert 0.2 * inner.grid_size < inner.grid_cut_off < 0.6 * inner.grid_size
    assert (inner.directory / "workspace-tour.ngc").read_text() == (d / "workspace-tour.ngc").read_text()
    with pytest.raises(pdcal.PdcalError, match="axis-limits: unknown value 'middle'"):
        linuxcnc.write_config(tmp_path / "bad", axis_limits="middle")
    hal = (d / "pdcal.hal").read_text()
    assert "loadrt [KINS]KINEMATICS" in hal and "loadusr" not in hal  # nothing that needs an X display
    assert hal.count("motor-pos-cmd =>") == 5
    tour = (d / "workspace-tour.ngc").read_text()
    assert "G3 " in tour and tour.strip().endswith("M2")
    assert "X93.027 Y643.027 Z659.392 A5 B5" in tour  # the workspace corner


def test_calibrated_config_homes_at_the_compensated_commands(tmp_path: Path, calibration: Path) -> None:
    out = tmp_path / "cal"
    r = run([cli_path("pdcal"), "linuxcnc-config", "--calibration", str(calibration), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert "run it: linuxcnc" in r.stdout
    ini = read_ini(out / "pdcal.ini")
    assert ini["KINS"]["KINEMATICS"] == f"pdcalkins calibration={out.resolve() / 'calibration.json'}"
    assert (out / "calibration.json").read_text() == calibration.read_text()
    home = [float(v) for v in ini["TRAJ"]["HOME"].split()]
    t = np.array([home[:3] + list(np.radians(home[3:]))])
    q = campaign.compensate(t, calibration).q[0]
    assert [float(ini[f"JOINT_{j}"]["HOME"]) for j in range(5)] == pytest.approx(q, abs=1e-12)
    q_nom = pdcal.ik(np.array([[0.0, 550.0, 500.0, 0.0, 0.0]])).q[0]
    assert np.max(np.abs(q - q_nom)) > 0.05  # the calibration moves the home commands
    # the display is the user's to choose
    r = run([cli_path("pdcal"), "linuxcnc-config", "--calibration", str(calibration), "--display", "./ui.py",
             "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert read_ini(out / "pdcal.ini")["DISPLAY"]["DISPLAY"] == "./ui.py"


def test_outer_limits_admit_every_verification_target_the_inner_cut_some_off(tmp_path: Path,
                                                                              campaign_sim: dict[str, Any]) -> None:
    """The verification targets of a simulated campaign (drawn from the workspace grid), as
    LinuxCNC world poses: all inside the default (outer) axis limits; the inner box leaves some
    out. The command says which box it wrote and how much of the grid it cuts off."""
    sim = campaign_sim["sim"]
    verify = np.array([s == "verify" for s in sim.sets])
    world = np.asarray(sim.target_tool)[verify, :5].copy()
    world[:, 3:] = np.degrees(world[:, 3:])
    assert len(world) == 20
    outs = {}
    for kind in linuxcnc.AXIS_LIMITS:
        out = tmp_path / kind
        r = run([cli_path("pdcal"), "linuxcnc-config", "--calibration", str(campaign_sim["path"]),
                 "--axis-limits", kind, "-o", str(out)])
        assert r.returncode == 0, r.stderr
        ini = read_ini(out / "pdcal.ini")
        lim = np.array([[float(ini[f"AXIS_{ax}"]["MIN_LIMIT"]), float(ini[f"AXIS_{ax}"]["MAX_LIMIT"])] for ax in "XYZAB"])
        outs[kind] = (int(linuxcnc.outside_limits(world, lim).sum()), r.stdout)
        assert f"axis limits ({kind}): X [{linuxcnc._fmt(lim[0, 0])}, {linuxcnc._fmt(lim[0, 1])}]" in r.stdout
    print(f"verification targets outside the axis limits: outer {outs['outer'][0]}, inner {outs['inner'][0]} of 20")
    assert outs["outer"][0] == 0
    assert outs["inner"][0] >= 3
    n_grid = len(pdcal.workspace_grid())
    assert f"they cut off 0 of the {n_grid} workspace grid configurations (0.0 %)" in outs["outer"][1]
    cut = int(outs["inner"][1].split("they cut off ")[1].split(" ")[0])
    assert 0.2 * n_grid < cut < 0.6 * n_grid
    r = run([cli_path("pdcal"), "linuxcnc-config", "--axis-limits", "middle", "-o", str(tmp_path / "bad")])
    assert r.returncode == 2 and "middle" in r.stderr and not (tmp_path / "bad").exists()


def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "cal.json"
    bad.write_text('{"format": "pdcal-calibration", "version": 1}')
    out = tmp_path / "out"
    r = run([cli_path("pdcal"), "linuxcnc-config", "--calibration", str(bad), "-o", str(out)])
    assert r.returncode == 2
    assert str(bad) in r.stderr, r.stderr
    assert not out.exists()
    r = run([cli_path("pdcal"), "linuxcnc-config", "--calibration", str(tmp_path / "none.json"), "-o", str(out)])
    assert r.returncode == 2 and "none.json" in r.stderr
    out.mkdir()
    (out / "other.ini").write_text("[EMC]\n")
    r = run([cli_path("pdcal"), "linuxcnc-config", "-o", str(out)])
    assert r.returncode == 2 and "other.ini" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["other.ini"]
    r = run([cli_path("pdcal"), "linuxcnc-config", "-o", str(tmp_path / "with space")])
    assert r.returncode == 2 and "spaces" in r.stderr


def _config_with_module_dir(tmp_path: Path, module_dir: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, **{linuxcnc.MODULE_DIR_ENV: str(module_dir)})
    out = tmp_path / "lcnc"
    return subprocess.run([cli_path("pdcal"), "linuxcnc-config", "-o", str(out)], capture_output=True, text=True,
                          env=env, timeout=300)


def test_missing_module_is_a_warning_naming_the_install_command(tmp_path: Path) -> None:
    empty = tmp_path / "modules"
    empty.mkdir()
    r = _config_with_module_dir(tmp_path, empty)
    assert r.returncode == 0, r.stderr
    warning = [line for line in r.stderr.splitlines() if line.startswith("pdcal: warning: ")]
    assert len(warning) == 1, r.stderr
    assert f"pdcalkins.so is not in LinuxCNC's module directory {empty}" in warning[0]
    assert "install it with `make linuxcnc-module`" in warning[0]
    # the configuration is still written whole, and the last line says to install first
    assert (tmp_path / "lcnc" / "pdcal.ini").is_file() and (tmp_path / "lcnc" / "pdcal.hal").is_file()
    assert r.stdout.splitlines()[-1] == f"then run it: linuxcnc {(tmp_path / 'lcnc' / 'pdcal.ini').resolve()}"


def test_installed_module_gives_no_warning(tmp_path: Path) -> None:
    modules = tmp_path / "modules"
    modules.mkdir()
    (modules / "pdcalkins.so").write_bytes(b"\x7fELF")
    r = _config_with_module_dir(tmp_path, modules)
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr, r.stderr
    assert r.stdout.splitlines()[-1] == f"run it: linuxcnc {(tmp_path / 'lcnc' / 'pdcal.ini').resolve()}"


def test_module_dir_is_where_make_linuxcnc_module_installs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(linuxcnc.MODULE_DIR_ENV, raising=False)
    cache = ROOT / "build" / "cpp" / "CMakeCache.txt"
    assert cache.is_file(), f"{cache} is missing: run `make setup`"
    entries = [line.split("=", 1)[1] for line in cache.read_text().splitlines()
               if line.startswith("PDCAL_LINUXCNC_MODULE_DIR:")]
    # CMake's install directory of the component linuxcnc; without LinuxCNC's headers, Debian's default
    expected = Path(entries[0]) if entries else linuxcnc.MODULE_DIR
    assert linuxcnc.module_dir() == expected
    monkeypatch.setenv(linuxcnc.MODULE_DIR_ENV, "/nowhere/modules")
    assert linuxcnc.module_dir() == Path("/nowhere/modules")
    assert linuxcnc.module_warning() is not None and "/nowhere/modules" in str(linuxcnc.module_warning())


# ---- a simulated campaign and its calibration ----------------------------------------------

@pytest.fixture(scope="module")
def campaign_sim(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """30 random configurations, tracker point noise, seed 5; bundle identification."""
    d = tmp_path_factory.mktemp("campaign")
    sim = campaign.simulate(seed=5, n_identify=30, n_verify=20, noise="point")
    meas = d / "meas.csv"
    sim.write(meas)
    cal = pdcal.identify(meas, method="bundle")
    path = d / "cal.json"
    pdcal.save_calibration(cal, path)
    return {"sim": sim, "cal": cal, "path": path}


@pytest.fixture()
def calibration(campaign_sim: dict[str, Any]) -> Path:
    return Path(campaign_sim["path"])


def true_tool_positions(q: np.ndarray, sim: Any, cal: Any) -> np.ndarray:
    """The tool positions the simulated true machine reaches with commands q (N x 5), in the
    calibration's base frame (as the engine's check_compensation sees them)."""
    f = pdcal.fk(q, errors=sim.errors, check_limits=False)
    T = np.asarray(sim.core.options.tracker_pose_in_base)  # x_true_base = T x_tracker
    M = np.asarray(cal.tracker_to_base) @ np.linalg.inv(T)
    P = np.column_stack([f.tool[:, :3], np.ones(len(q))])
    return (P @ M.T)[:, :3]


# ---- the headless run ----------------------------------------------------------------------

def _module_ready() -> None:
    assert shutil.which("linuxcnc"), "LinuxCNC is not installed (make test installs linuxcnc-uspace)"
    installed = linuxcnc.module_dir() / linuxcnc.MODULE_NAME
    if BUILT_MODULE.exists() and (not installed.exists() or installed.read_bytes() != BUILT_MODULE.read_bytes()):
        if os.access(installed.parent, os.W_OK):
            linuxcnc.install_module(BUILT_MODULE)
    assert installed.exists(), f"{installed} is missing: run `make linuxcnc-module`"
    if BUILT_MODULE.exists():
        assert installed.read_bytes() == BUILT_MODULE.read_bytes(), \
            f"{installed} is older than {BUILT_MODULE}: run `make linuxcnc-module`"


def _our_processes(marker: str) -> list[int]:
    """LinuxCNC processes whose environment holds our unique RTAPI_FIFO_PATH."""
    pids = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            comm = (p / "comm").read_text().strip()
            if comm not in LCNC_PROCS:
                continue
            if marker.encode() in (p / "environ").read_bytes():
                pids.append(int(p.name))
        except OSError:
            continue
    return pids


def _end(pids: list[int]) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        t0 = time.time()
        while time.time() - t0 < 5 and any(Path(f"/proc/{pid}").exists() for pid in pids):
            time.sleep(0.1)


def run_headless(cfg_dir: Path, targets: np.ndarray, timeout: float = 300, wide_x: float = 0) -> dict[str, Any]:
    """Runs LinuxCNC on cfg_dir/pdcal.ini with the test UI; returns what the UI saw. wide_x > 0
    widens the X axis of the copy to +-wide_x and adds a program to X = wide_x - 40, beyond
    an actuator's stroke: only the kinematics module can refuse it. The run's directory is
    removed afterwards, also on failure (the assertion messages carry the log)."""
    work = Path(tempfile.mkdtemp(prefix="pdcal-lcnc-"))
    try:
        return _run_headless(work, cfg_dir, targets, timeout, wide_x)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run_headless(work: Path, cfg_dir: Path, targets: np.ndarray, timeout: float, wide_x: float) -> dict[str, Any]:
    os.chmod(work, 0o777)
    run_dir = work / "config"
    shutil.copytree(cfg_dir, run_dir)
    ui = run_dir / "ui.py"
    shutil.copyfile(UI, ui)
    os.chmod(ui, 0o755)
    ini = run_dir / "pdcal.ini"
    text = ini.read_text()
    ini.write_text(text.replace("DISPLAY = axis", "DISPLAY = ./ui.py"))
    if "calibration=" in text:  # the copy's calibration
        ini.write_text(ini.read_text().replace(str(cfg_dir.resolve()), str(run_dir)))
    hi = float(read_ini(ini)["AXIS_Y"]["MAX_LIMIT"])
    (run_dir / "bad.ngc").write_text(f"G21 G90\nF2400\nG1 X0 Y{hi - 20:.3f}\nG1 X10 Y{hi + 20:.3f}\nG1 X0 Y{hi - 30}\nM2\n")
    extra: dict[str, str] = {}
    if wide_x > 0:
        ini.write_text(_set_axis_limits(ini.read_text(), "X", -wide_x, wide_x))
        (run_dir / "unreach.ngc").write_text(f"G21 G90\nF2400\nG1 X0 Y550 Z580 A0 B0\nG1 X{wide_x - 40:.3f}\nM2\n")
        extra["PDCAL_UI_UNREACH"] = str(run_dir / "unreach.ngc")
    extra.update({"PDCAL_UI_TOUR": str(run_dir / "workspace-tour.ngc"), "PDCAL_UI_BAD": str(run_dir / "bad.ngc"),
                  "PDCAL_UI_TARGETS": json.dumps(targets.tolist())})
    return launch(work, run_dir, ini, ui, extra, timeout)


def launch(work: Path, run_dir: Path, ini: Path, ui: Path, ui_env: dict[str, str], timeout: float) -> dict[str, Any]:
    """Runs `linuxcnc -r ini` (its [DISPLAY] the headless UI `ui`, which writes PDCAL_UI_OUT),
    as nobody when root, limited in time; ends every LinuxCNC process it started; returns the
    UI's JSON with the log."""
    for p in run_dir.rglob("*"):
        os.chmod(p, 0o777 if p.is_dir() else 0o666 if p != ui else 0o755)
    os.chmod(run_dir, 0o777)
    out = work / "ui.json"
    fifo_dir = work / "fifo"
    fifo_dir.mkdir()
    env = dict(os.environ)
    env.update({"PDCAL_UI_OUT": str(out), "RTAPI_FIFO_PATH": str(fifo_dir / "rtapi_fifo"), "PYTHONPATH": ""},
               **ui_env)
    env.pop("VIRTUAL_ENV", None)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if str(Path(sys.executable).parent) != p)
    if os.getuid() == 0:
        env["RTAPI_UID"] = "65534"
        os.chown(fifo_dir, 65534, -1)
        os.chmod(work, 0o777)
    log = work / "linuxcnc.log"
    marker = str(fifo_dir / "rtapi_fifo")
    try:
        with open(log, "w") as lf:
            proc = subprocess.Popen(["linuxcnc", "-r", str(ini)], cwd=run_dir, env=env, stdout=lf,
                                    stderr=subprocess.STDOUT, start_new_session=True)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(10)
                raise AssertionError(f"LinuxCNC did not finish in {timeout} s; log:\n{log.read_text()[-4000:]}")
    finally:
        left = _our_processes(marker)
        _end(left)
    logtext = log.read_text()
    assert out.exists(), f"the UI wrote nothing; log:\n{logtext[-4000:]}"
    res = dict(json.loads(out.read_text()))
    res["log"] = logtext
    res["left_processes"] = left
    assert res.get("ok"), f"UI failed:\n{res.get('exception')}\nlog:\n{logtext[-4000:]}"
    return res


def _set_axis_limits(text: str, axis: str, lo: float, hi: float) -> str:
    out, sec = [], ""
    for line in text.splitlines():
        if line.startswith("["):
            sec = line.strip()
        elif sec == f"[AXIS_{axis}]" and line.startswith("MIN_LIMIT"):
            line = f"MIN_LIMIT = {lo}"
        elif sec == f"[AXIS_{axis}]" and line.startswith("MAX_LIMIT"):
            line = f"MAX_LIMIT = {hi}"
        out.append(line)
    return "\n".join(out) + "\n"


def _engine(world: np.ndarray) -> np.ndarray:
    t = np.array(world, dtype=float).reshape(-1, 5).copy()
    t[:, 3:] = np.radians(t[:, 3:])
    return t


@pytest.fixture(scope="module")
def headless(campaign_sim: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    _module_ready()
    d = tmp_path_factory.mktemp("lcnc")
    cal_cfg = linuxcnc.write_config(d / "calibrated", campaign_sim["path"])
    nom_cfg = linuxcnc.write_config(d / "nominal")
    assert np.allclose(cal_cfg.tour, nom_cfg.tour)
    # the calibrated run also goes to the verification targets the inner axis limits refuse
    sim = campaign_sim["sim"]
    world = np.asarray(sim.target_tool)[np.array([s == "verify" for s in sim.sets]), :5].copy()
    world[:, 3:] = np.degrees(world[:, 3:])
    beyond = world[linuxcnc.outside_limits(world, linuxcnc.world_limits(pdcal.Mechanism()))]
    assert len(beyond) >= 3
    cal_targets = np.vstack([cal_cfg.tour, beyond])
    return {"cal_cfg": cal_cfg, "nom_cfg": nom_cfg, "cal_targets": cal_targets,
            "cal": run_headless(cal_cfg.directory, cal_targets),
            "nom": run_headless(nom_cfg.directory, nom_cfg.tour, wide_x=300)}


def _check_run(res: dict[str, Any], calibration: Path | None, tour: np.ndarray,
               targets: np.ndarray | None = None) -> dict[str, float]:
    """The run's checks; `targets` (default: the tour's) are those the UI went to at rest."""
    targets = tour if targets is None else targets
    samples = res["samples"]
    assert len(samples) > 200, f"only {len(samples)} samples of the tour"
    W = np.array([s["actual"] for s in samples])
    # the tour went through the workspace: X, Y, Z, A and B all moved over most of their range
    assert np.all(np.ptp(W, axis=0) > 0.6 * np.ptp(tour, axis=0)), np.ptp(W, axis=0)
    cal = pdcal.load_calibration(calibration) if calibration else None

    def check(snaps: list[dict[str, Any]]) -> tuple[np.ndarray, float]:
        J = np.array([s["joints"] for s in snaps])
        W = np.array([s["actual"] for s in snaps])
        comp = campaign.compensate(_engine(W), calibration)
        dj = np.max(np.abs(comp.q - J), axis=1)
        # forward(inverse(pose)) with the identified machine = the pose
        f = pdcal.fk(comp.q, errors=None if cal is None else cal.errors, model="paper" if cal is None else cal.model)
        back = f.tool[:, :5].copy()
        back[:, 3:] = np.degrees(back[:, 3:])
        dfi = float(np.max(np.abs(back - W) * np.array([1, 1, 1, np.radians(1) * 1000, np.radians(1) * 1000])))
        return dj, dfi

    # standing on the path (feed holds through the tour): every sample exact
    paused = res["paused"]
    assert len(paused) >= 20, f"only {len(paused)} samples at feed holds"
    dj_p, dfi_p = check(paused)
    assert float(dj_p.max()) < 1e-6, f"joints differ from pdcal compensate of the world pose by {dj_p.max()} mm"
    assert dfi_p < 1e-9, f"forward(inverse(pose)) - pose = {dfi_p}"
    # while moving: LinuxCNC's status now and then pairs the joints and the world pose of
    # neighbouring servo cycles (a few in 10,000 samples, one cycle of motion apart: <= 0.05 mm
    # at 50 mm/s); all others are exact
    dj_m, dfi_m = check(samples)
    torn = int(np.sum(dj_m >= 1e-6))
    assert torn <= max(3, len(samples) // 500), f"{torn} of {len(samples)} moving samples off by > 1e-6 mm"
    assert float(dj_m.max()) < 0.1, f"a moving sample is off by {dj_m.max()} mm"
    assert dfi_m < 1e-9, f"forward(inverse(pose)) - pose = {dfi_m}"
    dj, dfi = float(dj_p.max()), max(dfi_p, dfi_m)
    # at rest on each target: the commanded world pose is the target, the joints its compensation,
    # and the module's forward kinematics of those joints returns the target
    rest = res["rest"]
    assert len(rest) == len(targets)
    T = np.array([r["target"] for r in rest])
    Jr = np.array([r["joints"] for r in rest])
    Wr = np.array([r["actual"] for r in rest])
    assert np.allclose(T, targets, atol=1e-9)
    assert np.allclose(np.array([r["commanded"] for r in rest]), T, atol=1e-9)
    qr = campaign.compensate(_engine(T), calibration).q
    djr = float(np.max(np.abs(qr - Jr)))
    assert djr < 1e-6, f"at rest: joints differ from pdcal compensate of the target by {djr} mm"
    dw = float(np.max(np.abs(Wr - T)))
    assert dw < 1e-9, f"at rest: the module's forward of the joints differs from the target by {dw}"
    # no kinematics failures in the tour
    assert res["tour_errors"] == [], res["tour_errors"]
    # a program that leaves the workspace stops with LinuxCNC's message; LinuxCNC keeps running
    msgs = [m[1] for m in res["bad_errors"]]
    assert any("would exceed Y's positive limit" in m for m in msgs), msgs
    assert res["after_bad"]["interp_state"] == 1  # INTERP_IDLE: the program stopped
    rec = res["after_recovery"]
    assert rec["task_state"] == 4  # STATE_ON
    assert np.allclose(rec["actual"], rec["target"], atol=1e-9)
    assert "pdcalkins" not in "".join(m for m in msgs if "inverse" in m)
    return {"joints_vs_compensate_mm": max(dj, djr), "forward_inverse": dfi, "moving_samples": len(samples),
            "torn_moving_samples": torn, "paused_samples": len(paused), "rest_samples": len(rest)}


def test_headless_calibrated_run(headless: dict[str, Any], calibration: Path) -> None:
    stats = _check_run(headless["cal"], calibration, headless["cal_cfg"].tour, headless["cal_targets"])
    print(f"calibrated run: {stats}")


def test_headless_nominal_run(headless: dict[str, Any]) -> None:
    stats = _check_run(headless["nom"], None, headless["nom_cfg"].tour)
    print(f"nominal run: {stats}")


def test_headless_kinematics_refuses_a_move_beyond_the_strokes(headless: dict[str, Any]) -> None:
    """With the X axis widened to +-300 mm, X = 260 is within the axis limits but beyond
    actuator g2's stroke: pdcalkins refuses it, motion reports the move and stops, the joints
    stay finite where they were, and LinuxCNC keeps running."""
    res = headless["nom"]
    msgs = [m[1] for m in res["unreach_errors"]]
    assert any("fails kinematicsInverse" in m for m in msgs), msgs
    assert any(m.startswith("pdcalkins: inverse kinematics of (260.000000") and "outside its stroke" in m
               for m in msgs), msgs
    after = res["after_unreach"]
    assert after["interp_state"] == 1 and after["task_state"] == 4
    assert np.all(np.isfinite(after["joints"])) and np.all(np.isfinite(after["actual"]))
    assert after["actual"][0] <= 93.03  # refused at the start: the tool never left the workspace
    rec = res["after_recovery"]
    assert rec["task_state"] == 4 and np.allclose(rec["actual"], rec["target"], atol=1e-9)


def test_landing_on_the_true_machine(headless: dict[str, Any], campaign_sim: dict[str, Any]) -> None:
    """The joints LinuxCNC commanded at the G-code targets, put into the simulated true
    machine (the README's table). As the project reports before and after calibration: the
    nominal machine against its own base frame {O1'} (the simulation's "before"), the
    calibrated one in the calibration's base frame (the compensation check's "after"); and
    the nominal machine in the calibration's frame too."""
    sim, cal = campaign_sim["sim"], campaign_sim["cal"]
    out = {}
    for key in ("cal", "nom"):
        rest = headless[key]["rest"][:len(headless[f"{key}_cfg"].tour)]  # the tour's targets
        T = np.array([r["target"] for r in rest])
        q = np.array([r["joints"] for r in rest])
        in_cal = np.linalg.norm(true_tool_positions(q, sim, cal) - T[:, :3], axis=1)
        in_true = np.linalg.norm(pdcal.fk(q, errors=sim.errors, check_limits=False).tool[:, :3] - T[:, :3], axis=1)
        out[key] = {"cal_frame": (float(in_cal.mean()), float(in_cal.max())),
                    "true_frame": (float(in_true.mean()), float(in_true.max()))}
    print(f"landing error on the true machine (mean, max mm over the tour's targets): {out}")
    print(f"the simulation's before: {sim.before.stats('verify')}; the calibration's verification after: "
          f"{cal.stats('after', 'verify')}")
    assert out["cal"]["cal_frame"][1] < 0.02, out
    assert 0.2 < out["nom"]["true_frame"][0] < 1.5, out
    assert out["nom"]["cal_frame"][0] > 5 * out["cal"]["cal_frame"][0], out
