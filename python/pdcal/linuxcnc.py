"""A LinuxCNC 2.9 configuration for the calibrated machine (``pdcal linuxcnc-config``).

The configuration drives simulated joints (motor command looped back to feedback, no
hardware) through the kinematics module ``pdcalkins`` (``cpp/c/pdcalkins.c``), which reads
the calibration at ``loadrt`` time. World coordinates X Y Z A B are the tool pose in the
calibration's base frame (mm; A = alpha, B = beta in degrees); joints 0..4 are g1..g5 (mm).

- Joint limits: the mechanism's actuator strokes.
- Axis limits (``--axis-limits``, docs/linuxcnc.md): ``outer`` (the default), the box of the tool
  positions of every configuration of the mechanism's workspace grid, so that LinuxCNC admits
  every pose of the workspace and the kinematics module refuses what the machine cannot reach;
  or ``inner``, the tool positions for which the platform stays inside the workspace box at
  every orientation of it, every corner of which is checked to be reachable, within the
  strokes, by the machine. A, B: the workspace's alpha, beta ranges. The command says how much
  of the workspace grid the limits cut off.
- Homing at the home pose without switches: HOME = HOME_OFFSET = the compensated commands of
  the home tool pose (the nominal tool pose at the mechanism's home), search and latch
  velocities 0.
- No display-dependent HAL (no hal_manualtoolchange: tool changes are acknowledged at once),
  so the configuration also runs headless with a Python ``[DISPLAY]DISPLAY`` program.

Files in the output directory: one INI file (``pdcal.ini``), its HAL file (``pdcal.hal``), the
tool table, a copy of the calibration (and mechanism) the module loads, and a G-code program
through the workspace (``workspace-tour.ngc``).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np

from . import _core
from ._files import atomic_path, write_text
from .campaign import compensate
from .kinematics import ik, tool_pose
from .mechanism import Mechanism, reference_from_file

PathLike = Union[str, "os.PathLike[str]"]

#: Where rtapi_app loads modules from (Debian's linuxcnc-uspace), unless LinuxCNC's
#: Makefile.modinc says otherwise (see :func:`module_dir`).
MODULE_DIR = Path("/usr/lib/linuxcnc/modules")
#: Overrides the module directory :func:`module_dir` finds (e.g. a test's empty directory).
MODULE_DIR_ENV = "PDCAL_LINUXCNC_MODULE_DIR"
MODULE_NAME = "pdcalkins.so"
#: The one command that builds pdcalkins and installs it into LinuxCNC's module directory.
INSTALL_COMMAND = "make linuxcnc-module"
_MODINC = (Path("/usr/share/linuxcnc/Makefile.modinc"), Path("/usr/local/share/linuxcnc/Makefile.modinc"))
INI_NAME = "pdcal.ini"
HAL_NAME = "pdcal.hal"
TOUR_NAME = "workspace-tour.ngc"
AXES = "XYZAB"

# Speeds of the configuration (mm/s, deg/s and their accelerations per second).
LINEAR_VELOCITY = 50.0
LINEAR_ACCELERATION = 500.0
ANGULAR_VELOCITY = 20.0
ANGULAR_ACCELERATION = 200.0
JOINT_VELOCITY = 100.0
JOINT_ACCELERATION = 1000.0

#: The choices of --axis-limits (docs/linuxcnc.md); the first is the default.
AXIS_LIMITS = ("outer", "inner")


@dataclass(frozen=True)
class LinuxcncConfig:
    directory: Path
    ini: Path
    files: list[Path]
    axis_limits: np.ndarray  # (5, 2): X Y Z (mm), A B (deg)
    joint_limits: np.ndarray  # (5, 2): g1..g5 (mm)
    home_world: np.ndarray  # (5,): X Y Z (mm), A B (deg)
    home_joints: np.ndarray  # (5,): g1..g5 (mm)
    tour: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 5)))  # the tour's targets (mm, deg)
    module_warning: Optional[str] = None  # set when pdcalkins is not where LinuxCNC loads it from
    axis_limits_kind: str = AXIS_LIMITS[0]  # outer | inner
    grid_size: int = 0  # configurations of the workspace grid
    grid_cut_off: int = 0  # of them, those whose tool pose lies outside the axis limits


def _workspace(mech: Mechanism) -> dict[str, list[float]]:
    return dict(json.loads(mech.to_json())["workspace"])


def grid_tool_poses(mech: Mechanism) -> np.ndarray:
    """The nominal tool pose of every workspace grid configuration (N x 5: mm, deg)."""
    t = np.asarray(_core.nominal_tool_targets(mech, _core.StructuralModel.Paper, np.asarray(_core.workspace_grid(mech))))
    out = t[:, :5].copy()
    out[:, 3:] = np.degrees(out[:, 3:])
    return out


def outer_limits(mech: Mechanism, tool: Optional[np.ndarray] = None) -> np.ndarray:
    """Axis limits (5 x 2) that hold the tool pose of every workspace grid configuration: the
    extremes of its tool positions rounded outwards to 1 um (A, B: the workspace's ranges)."""
    w = _workspace(mech)
    t = grid_tool_poses(mech) if tool is None else tool
    lim = np.zeros((5, 2))
    lim[:3, 0] = np.floor(t[:, :3].min(axis=0) * 1000 + 1e-9) / 1000
    lim[:3, 1] = np.ceil(t[:, :3].max(axis=0) * 1000 - 1e-9) / 1000
    lim[3] = w["alpha_deg"][:2]
    lim[4] = w["beta_deg"][:2]
    return lim


def outside_limits(tool: np.ndarray, lim: np.ndarray) -> np.ndarray:
    """Which tool poses (N x 5: mm, deg) lie outside the axis limits (a boolean per pose)."""
    t = np.asarray(tool, dtype=float).reshape(-1, 5)
    return np.any((t < lim[:, 0] - 1e-9) | (t > lim[:, 1] + 1e-9), axis=1)


def world_limits(mech: Mechanism) -> np.ndarray:
    """The inner axis limits (5 x 2: X Y Z mm, A B deg) from the mechanism's workspace box of {O2}.

    The tool offset p_tool - p over the workspace's orientations (and its x, z extremes, on
    which the nominal gamma depends) shrinks the platform box to the tool positions that keep
    the platform inside it at every A, B; rounded inwards to 1 um."""
    w = _workspace(mech)
    (x0, x1, _), (y0, y1, _), (z0, z1, _) = w["x_mm"], w["y_mm"], w["z_mm"]
    a0, a1, na = w["alpha_deg"]
    b0, b1, nb = w["beta_deg"]
    a = np.radians(np.linspace(a0, a1, max(int(na), 2)))
    b = np.radians(np.linspace(b0, b1, max(int(nb), 2)))
    ym = 0.5 * (y0 + y1)
    poses = np.array([[x, ym, z, ai, bi] for x in (x0, x1) for z in (z0, z1) for ai in a for bi in b])
    r = ik(poses, mechanism=mech, check_limits=False)
    X = np.column_stack([poses, r.gamma])
    off = tool_pose(X, mechanism=mech)[:, :3] - poses[:, :3]
    lo = np.array([x0, y0, z0]) + off.max(axis=0)
    hi = np.array([x1, y1, z1]) + off.min(axis=0)
    lim = np.zeros((5, 2))
    lim[:3, 0] = np.ceil(lo * 1000 - 1e-9) / 1000
    lim[:3, 1] = np.floor(hi * 1000 + 1e-9) / 1000
    lim[3] = (a0, a1)
    lim[4] = (b0, b1)
    if np.any(lim[:, 0] >= lim[:, 1]):
        raise _core.PdcalError(f"mechanism {mech.name}: the workspace leaves no tool positions for every orientation "
                               f"(axis limits {lim.tolist()})")
    return lim


def _to_engine(world: np.ndarray) -> np.ndarray:
    """X Y Z (mm), A B (deg) -> tool targets (mm, rad)."""
    t = np.array(world, dtype=float).reshape(-1, 5).copy()
    t[:, 3:] = np.radians(t[:, 3:])
    return t


def tour_targets(lim: np.ndarray, home: np.ndarray) -> np.ndarray:
    """The endpoints of the workspace tour (mm, deg): linear moves that change X, Y, Z, A and B
    together, an arc (see :func:`tour_program`) and a move to the workspace corner."""
    lo, hi = lim[:, 0], lim[:, 1]
    f = lambda s: lo + (hi - lo) * np.asarray(s, dtype=float)  # noqa: E731 - fractions of the box
    return np.array([
        home,
        f([0.2, 0.25, 0.3, 0.2, 0.75]),
        f([0.8, 0.7, 0.75, 0.8, 0.2]),
        f([0.2, 0.7, 0.6, 0.3, 0.4]),   # the arc's end (G3 from the previous point)
        f([1.0, 1.0, 1.0, 1.0, 1.0]),   # the workspace corner
        f([0.0, 0.0, 0.0, 0.0, 0.0]),   # the opposite corner
        home,
    ])


def _fmt(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if abs(v) < 1e9 else repr(v)


def tour_program(targets: np.ndarray, feed_mm_min: float = 2400.0) -> str:
    """G-code through the tour's targets; the move to target 3 is a counter-clockwise arc in
    XY (centre halfway between its ends, shifted perpendicular), with Z, A and B changing
    along it."""
    def words(t: np.ndarray) -> str:
        return " ".join(f"{ax}{_fmt(float(v))}" for ax, v in zip(AXES, t))

    lines = ["(pdcal: a tour through the workspace; world = tool pose in the calibration's base frame)",
             "G21 G90 G94 G17 G40 G49 G80", f"F{_fmt(feed_mm_min)}", f"G1 {words(targets[0])}"]
    for i in range(1, len(targets)):
        t = targets[i]
        if i == 3:
            p, q = targets[i - 1][:2], t[:2]
            mid, d = 0.5 * (p + q), q - p
            c = mid + 0.25 * np.array([-d[1], d[0]])  # the centre, left of the chord
            ij = c - p
            lines.append(f"G3 {words(t)} I{_fmt(float(ij[0]))} J{_fmt(float(ij[1]))}")
        else:
            lines.append(f"G1 {words(t)}")
    lines.append("M2")
    return "\n".join(lines) + "\n"


_LIMITS_NOTE = {
    "outer": "# Axis limits (--axis-limits outer): the box of every workspace pose's tool position; a move the\n"
             "# machine cannot reach inside it is refused by the kinematics module (pdcalkins).",
    "inner": "# Axis limits (--axis-limits inner): tool positions reachable at every A, B of the workspace;\n"
             "# they leave out part of the workspace (`pdcal linuxcnc-config` says how much).",
}


def _ini_text(*, name: str, display: str, kinematics: str, lim: np.ndarray, jlim: np.ndarray, home_world: np.ndarray,
              home_joints: np.ndarray, description: str, comp_files: Optional[list[str]] = None,
              limits_kind: str = AXIS_LIMITS[0]) -> str:
    lines = [
        f"# LinuxCNC 2.9 configuration written by `pdcal linuxcnc-config` ({description}).",
        "# Simulated joints: each joint's motor command is looped back to its feedback (pdcal.hal).",
        "# World X Y Z A B: the tool pose in the calibration's base frame (mm, degrees);",
        "# joints 0..4: the actuators g1..g5 (mm).", _LIMITS_NOTE[limits_kind],
        "[EMC]", "VERSION = 1.1", f"MACHINE = {name}", "DEBUG = 0", "",
        "[DISPLAY]", f"DISPLAY = {display}", "POSITION_OFFSET = RELATIVE", "POSITION_FEEDBACK = ACTUAL",
        "CYCLE_TIME = 0.100", "PROGRAM_PREFIX = .", f"OPEN_FILE = ./{TOUR_NAME}",
        f"MAX_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY)}", f"MAX_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY)}",
        "INCREMENTS = 10 mm, 1 mm, 0.1 mm, 0.01 mm", "",
        "[TASK]", "TASK = milltask", "CYCLE_TIME = 0.001", "",
        "[RS274NGC]", "PARAMETER_FILE = pdcal.var", "RS274NGC_STARTUP_CODE = G21 G17 G40 G49 G54 G80 G90 G94", "",
        "[EMCMOT]", "EMCMOT = motmod", "COMM_TIMEOUT = 4.0", "SERVO_PERIOD = 1000000", "",
        "[EMCIO]", "EMCIO = io", "CYCLE_TIME = 0.100", "TOOL_TABLE = tool.tbl", "",
        "[HAL]", f"HALFILE = {HAL_NAME}", "",
        "[KINS]", f"KINEMATICS = {kinematics}", "JOINTS = 5", "",
        "[TRAJ]", f"COORDINATES = {' '.join(AXES)}", "LINEAR_UNITS = mm", "ANGULAR_UNITS = degree",
        f"HOME = {' '.join(_fmt(float(v)) for v in home_world)}",
        f"DEFAULT_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY / 2)}", f"MAX_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY)}",
        f"DEFAULT_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY / 2)}", f"MAX_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY)}",
        f"MAX_LINEAR_ACCELERATION = {_fmt(LINEAR_ACCELERATION)}", "NO_FORCE_HOMING = 0", "",
    ]
    for i, ax in enumerate(AXES):
        lin = i < 3
        lines += [f"[AXIS_{ax}]", f"MIN_LIMIT = {_fmt(float(lim[i, 0]))}", f"MAX_LIMIT = {_fmt(float(lim[i, 1]))}",
                  f"MAX_VELOCITY = {_fmt(LINEAR_VELOCITY if lin else ANGULAR_VELOCITY)}",
                  f"MAX_ACCELERATION = {_fmt(LINEAR_ACCELERATION if lin else ANGULAR_ACCELERATION)}", ""]
    for j in range(5):
        h = repr(float(home_joints[j]))
        lines += [f"[JOINT_{j}]", f"# actuator g{j + 1} (mm)", "TYPE = LINEAR",
                  f"MIN_LIMIT = {_fmt(float(jlim[j, 0]))}", f"MAX_LIMIT = {_fmt(float(jlim[j, 1]))}",
                  f"MAX_VELOCITY = {_fmt(JOINT_VELOCITY)}", f"MAX_ACCELERATION = {_fmt(JOINT_ACCELERATION)}",
                  "FERROR = 1.0", "MIN_FERROR = 0.5", "BACKLASH = 0",
                  f"HOME = {h}", f"HOME_OFFSET = {h}", "HOME_SEARCH_VEL = 0", "HOME_LATCH_VEL = 0",
                  "HOME_USE_INDEX = NO", "HOME_IGNORE_LIMITS = NO", "HOME_SEQUENCE = 0"]
        if comp_files:
            lines += ["# the calibration's actuator error table (second stage): nominal, forward trim, reverse trim",
                      f"COMP_FILE = {comp_files[j]}", "COMP_FILE_TYPE = 1"]
        lines.append("")
    return "\n".join(lines)


def joint_comp_text(table: "_core.ActuatorTable", lo: float, hi: float, actuator: int) -> str:
    """A LinuxCNC joint compensation file (COMP_FILE_TYPE = 1) of one actuator's error table."""
    from .second_stage import linuxcnc_comp_rows

    lines = [f"# pdcal: actuator g{actuator} error table (second stage), mm: nominal forward-trim reverse-trim"]
    for q, f, r in linuxcnc_comp_rows(table, lo, hi):
        lines.append(f"{q!r} {f!r} {r!r}")
    return "\n".join(lines) + "\n"


def _hal_text(joints: int = 5) -> str:
    lines = [
        "# HAL of the pdcal configuration: the kinematics module, motion, simulated joints.",
        "loadrt [KINS]KINEMATICS",
        "loadrt [EMCMOT]EMCMOT servo_period_nsec=[EMCMOT]SERVO_PERIOD num_joints=[KINS]JOINTS",
        "addf motion-command-handler servo-thread",
        "addf motion-controller servo-thread",
        "# simulated joints: motor command looped back to feedback",
    ]
    lines += [f"net g{j + 1}-pos joint.{j}.motor-pos-cmd => joint.{j}.motor-pos-fb" for j in range(joints)]
    lines += [
        "# no E-stop chain and no manual tool change dialog (hal_manualtoolchange needs an X display)",
        "net estop-loop iocontrol.0.user-enable-out => iocontrol.0.emc-enable-in",
        "net tool-prepare iocontrol.0.tool-prepare => iocontrol.0.tool-prepared",
        "net tool-change iocontrol.0.tool-change => iocontrol.0.tool-changed",
    ]
    return "\n".join(lines) + "\n"


def _check_path(p: Path, what: str) -> None:
    if any(c.isspace() for c in str(p)) or '"' in str(p):
        raise _core.PdcalError(f"{what} {p}: the path has spaces or quotes, which a HAL loadrt argument cannot hold")


def _check_output_dir(d: Path) -> None:
    _check_path(d, "output directory")
    if d.exists() and not d.is_dir():
        raise _core.PdcalError(f"output directory {d}: exists and is not a directory")
    if d.is_dir():
        others = sorted(p.name for p in d.glob("*.ini") if p.name != INI_NAME)
        if others:
            raise _core.PdcalError(f"output directory {d}: holds another INI file ({', '.join(others)}); "
                                   "a configuration directory has exactly one")


@dataclass
class _Inputs:
    mech: Mechanism
    cal_path: Optional[Path]
    cal_text: Optional[str]
    mech_text: Optional[str]


def _load_inputs(calibration: Optional[PathLike], mechanism: Optional[PathLike]) -> _Inputs:
    """The calibration (validated, naming the file and key) and the mechanism: given, else the
    calibration's, else the embedded one."""
    cal_text: Optional[str] = None
    mech_text: Optional[str] = None
    cal_mech = None
    cal_path = Path(calibration) if calibration else None
    if cal_path is not None:
        from .identification import load_calibration

        load_calibration(cal_path)
        cal_text = cal_path.read_text()
        cal_mech = json.loads(cal_text).get("mechanism")
    if mechanism:
        mech = reference_from_file(mechanism)
        mech_text = Path(mechanism).read_text()
    elif cal_mech:
        mech = Mechanism.from_json(json.dumps(cal_mech), f"{calibration}: mechanism")
    else:
        mech = Mechanism()
    return _Inputs(mech, cal_path, cal_text, mech_text)


def _home_world(mech: Mechanism) -> np.ndarray:
    """The tool pose of the home configuration in world units (mm, deg)."""
    home = np.asarray(_core.nominal_tool_targets(mech, _core.StructuralModel.Paper, np.asarray([mech.home()])))[0, :5]
    home[3:] = np.degrees(home[3:])
    return np.asarray(np.round(home, 9) + 0.0)


def _check_reach(inp: _Inputs, lim: np.ndarray, home_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every axis-box corner, the home pose and the tour within reach of the machine the module
    drives; returns the home joints and the tour."""
    def commands(world: np.ndarray, what: str) -> np.ndarray:
        try:
            return compensate(_to_engine(world), inp.cal_path, mechanism=inp.mech).q
        except ValueError as e:
            raise _core.PdcalError(f"{what}: {e}") from None

    corners = np.array([[lim[k, (i >> k) & 1] for k in range(5)] for i in range(32)])
    for i, c in enumerate(corners):
        commands(c, f"axis-box corner {i} ({', '.join(f'{a}={_fmt(float(v))}' for a, v in zip(AXES, c))})")
    home_joints = commands(home_world, "the home pose")[0]
    tour = tour_targets(lim, home_world)
    commands(tour, "the workspace tour")
    return home_joints, tour


def write_config(out: PathLike, calibration: Optional[PathLike] = None, mechanism: Optional[PathLike] = None,
                 display: str = "axis", name: str = "pdcal PUU-2PR(RPRR)S", joint_comp: bool = False,
                 axis_limits: str = AXIS_LIMITS[0]) -> LinuxcncConfig:
    """Writes a ready LinuxCNC configuration into ``out`` (see the module's docstring).

    axis_limits: ``outer`` (every workspace pose admitted; the kinematics module refuses the
    unreachable) or ``inner`` (every position reachable at every tilt; part of the workspace
    refused). The workspace tour stays inside the inner box either way.

    Everything is computed and checked before the first file is written; each file is written
    whole (temporary file, then rename). Errors (a bad calibration or mechanism file, an
    unreachable workspace corner, another INI file in ``out``) raise PdcalError naming it.

    joint_comp: the calibration's actuator error tables (its second stage, calibration version
    2) go to LinuxCNC's joint compensation files (g1.comp .. g5.comp, COMP_FILE_TYPE = 1, which
    LinuxCNC applies by the direction of travel, backlash included) and the module leaves
    them out (tables=0); without it the module applies their mean over both directions."""
    if axis_limits not in AXIS_LIMITS:
        raise _core.PdcalError(f"axis-limits: unknown value '{axis_limits}' (expected {' or '.join(AXIS_LIMITS)})")
    d = Path(out).resolve()
    _check_output_dir(d)
    inp = _load_inputs(calibration, mechanism)
    mech = inp.mech
    inner = world_limits(mech)
    grid_tool = grid_tool_poses(mech)
    lim = outer_limits(mech, grid_tool) if axis_limits == "outer" else inner
    cut_off = int(outside_limits(grid_tool, lim).sum())
    jlim = np.column_stack([np.asarray(mech.q_lo, dtype=float), np.asarray(mech.q_hi, dtype=float)])
    home_world = _home_world(mech)
    home_joints, tour = _check_reach(inp, inner, home_world)

    files: dict[str, str] = {}
    kin = "pdcalkins"
    desc = "the nominal machine"
    if inp.cal_text is not None and inp.cal_path is not None:
        files["calibration.json"] = inp.cal_text
        kin += f" calibration={d / 'calibration.json'}"
        desc = f"calibration {inp.cal_path.name}"
    if inp.mech_text is not None:
        files["mechanism.json"] = inp.mech_text
        kin += f" mechanism={d / 'mechanism.json'}"
    comp_files: Optional[list[str]] = None
    if joint_comp:
        stage = _core.read_calibration(str(inp.cal_path)).second_stage if inp.cal_path is not None else None
        if stage is None or not stage.has_tables():
            raise _core.PdcalError(f"--joint-comp: {inp.cal_path or 'the nominal machine'} has no actuator error tables "
                                   "(fit them with `pdcal second-stage`)")
        comp_files = [f"g{j + 1}.comp" for j in range(5)]
        for j in range(5):
            files[comp_files[j]] = joint_comp_text(stage.tables[j], float(jlim[j, 0]), float(jlim[j, 1]), j + 1)
        kin += " tables=0"
    files[INI_NAME] = _ini_text(name=name, display=display, kinematics=kin, lim=lim, jlim=jlim, home_world=home_world,
                                home_joints=home_joints, description=desc, comp_files=comp_files,
                                limits_kind=axis_limits)
    files[HAL_NAME] = _hal_text()
    files["tool.tbl"] = "T1 P1 D0 Z0 ;pdcal: no tool offsets (the tool frame is the calibration's)\n"
    files[TOUR_NAME] = tour_program(tour)

    d.mkdir(parents=True, exist_ok=True)
    written = []
    for fname, text in files.items():
        write_text(d / fname, text)  # mode 0644: LinuxCNC may run as another user
        written.append(d / fname)
    for stale, keep in (("calibration.json", inp.cal_text), ("mechanism.json", inp.mech_text)):
        if keep is None and (d / stale).exists():
            (d / stale).unlink()  # left from an earlier configuration in the same directory
    return LinuxcncConfig(directory=d, ini=d / INI_NAME, files=written, axis_limits=lim, joint_limits=jlim,
                          home_world=home_world, home_joints=np.asarray(home_joints), tour=tour,
                          module_warning=module_warning(), axis_limits_kind=axis_limits,
                          grid_size=len(grid_tool), grid_cut_off=cut_off)


def module_dir() -> Path:
    """LinuxCNC's module directory, where rtapi_app loads ``loadrt`` modules from (by name only).

    ``$PDCAL_LINUXCNC_MODULE_DIR`` when set; else the RTLIBDIR of LinuxCNC's Makefile.modinc
    (the first existing literal directory, as CMake finds it for ``make linuxcnc-module``);
    else Debian's /usr/lib/linuxcnc/modules."""
    env = os.environ.get(MODULE_DIR_ENV)
    if env:
        return Path(env)
    for modinc in _MODINC:
        try:
            lines = modinc.read_text(errors="replace").splitlines()
        except OSError:
            continue
        for line in lines:
            key, sep, value = line.partition("=")
            value = value.strip()
            if sep and key.rstrip(" :") == "RTLIBDIR" and "$" not in value and Path(value).is_dir():
                return Path(value)
    return MODULE_DIR


def module_warning() -> Optional[str]:
    """None when pdcalkins is in LinuxCNC's module directory, else what to do about it: LinuxCNC
    cannot start a configuration whose kinematics module it does not find there."""
    d = module_dir()
    if (d / MODULE_NAME).is_file():
        return None
    return (f"the kinematics module {MODULE_NAME} is not in LinuxCNC's module directory {d}, so LinuxCNC "
            f"cannot start this configuration; install it with `{INSTALL_COMMAND}` in the pdcal source tree "
            "(builds it and copies it there, with sudo when not root)")


def install_module(built: PathLike, directory: Optional[PathLike] = None) -> Path:
    """Copies a built pdcalkins.so into LinuxCNC's module directory (default: :func:`module_dir`;
    whole: copy, then rename)."""
    dst = Path(directory) / MODULE_NAME if directory is not None else module_dir() / MODULE_NAME
    with atomic_path(dst) as tmp:
        shutil.copyfile(built, tmp)
    return dst


# ---- the CLI: pdcal linuxcnc-config ------------------------------------------------------

def _described(mechanism: str, closures: str) -> Optional["_core.DescribedMechanism"]:
    """The description --mechanism names (with --closures), or None for a mechanism JSON file."""
    m = _core.Mechanism.from_file(mechanism) if mechanism else None  # a DescribedMechanism for a description
    if closures:
        if not isinstance(m, _core.DescribedMechanism):
            raise _core.PdcalError(f"--closures {closures}: closures belong to a described mechanism (--mechanism "
                                   "FILE.urdf or a shipped name)")
        return _core.DescribedMechanism.from_file(mechanism, closures)
    return m if isinstance(m, _core.DescribedMechanism) else None


def _command(a: argparse.Namespace) -> int:
    described = _described(a.mechanism, a.closures)
    if described is not None:
        from .linuxcnc_described import write_described_config

        if a.joint_comp or a.axis_limits != AXIS_LIMITS[0]:
            raise _core.PdcalError("--joint-comp and --axis-limits are the reference mechanism's options, not a "
                                   f"described mechanism's ({a.mechanism})")
        dcfg = write_described_config(a.output, described, a.calibration or None, display=a.display)
        for p in dcfg.files:
            print(f"wrote {p}")
        lim = dcfg.axis_limits
        print("axis limits (the workspace grid's box): "
              + ", ".join(f"{ax} [{_fmt(float(lim[i, 0]))}, {_fmt(float(lim[i, 1]))}]" for i, ax in enumerate(dcfg.axes)))
        _print_run(dcfg.ini, dcfg.module_warning)
        return 0
    cfg = write_config(a.output, a.calibration or None, a.mechanism or None, display=a.display,
                       joint_comp=a.joint_comp, axis_limits=a.axis_limits)
    for p in cfg.files:
        print(f"wrote {p}")
    print(limits_text(cfg))
    _print_run(cfg.ini, cfg.module_warning)
    return 0


def _print_run(ini: Path, warning: Optional[str]) -> None:
    if warning is not None:
        print(f"pdcal: warning: {warning}", file=sys.stderr)
        print(f"then run it: linuxcnc {ini}")
    else:
        print(f"run it: linuxcnc {ini}")


def limits_text(cfg: LinuxcncConfig) -> str:
    """The axis limits and how much of the workspace grid they cut off, as the command prints them."""
    lim = cfg.axis_limits
    text = (f"axis limits ({cfg.axis_limits_kind}): "
            + ", ".join(f"{ax} [{_fmt(float(lim[i, 0]))}, {_fmt(float(lim[i, 1]))}]" for i, ax in enumerate(AXES)))
    pct = 100.0 * cfg.grid_cut_off / max(cfg.grid_size, 1)
    text += (f"\n  they cut off {cfg.grid_cut_off} of the {cfg.grid_size} workspace grid configurations "
             f"({pct:.1f} %)")
    if cfg.axis_limits_kind == "outer":
        text += ("; a position in the box the machine cannot reach at the tilt asked for is refused by the kinematics "
                 "module when LinuxCNC moves there")
    else:
        text += "; every position in the box is reachable at every A, B (--axis-limits outer admits the whole workspace)"
    return text


def register(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    from .cli import add_command

    p = add_command(sub, "linuxcnc-config", "write a LinuxCNC 2.9 configuration (simulated joints) for a calibration")
    p.add_argument("--calibration", default="", help="calibration JSON (default: the nominal machine)")
    p.add_argument("--mechanism", default="",
                   help="mechanism JSON file (default: the calibration's, or the embedded one), or a described "
                        "mechanism (.urdf path or shipped name: hexapod, ur5, 5bar_linkage) with a described calibration")
    p.add_argument("--closures", default="", help="a description's closures YAML (default: the URDF's stem beside it)")
    p.add_argument("--display", default="axis", help="[DISPLAY]DISPLAY: axis, or a program (e.g. a Python UI)")
    p.add_argument("-o", "--output", required=True, help="configuration directory to write (one INI file)")
    p.add_argument("--axis-limits", choices=AXIS_LIMITS, default=AXIS_LIMITS[0],
                   help="outer: the box of the whole workspace (default; the kinematics module refuses what is "
                        "unreachable); inner: positions reachable at every tilt (cuts off part of the workspace)")
    p.add_argument("--joint-comp", action="store_true",
                   help="write the calibration's actuator error tables as LinuxCNC joint compensation files")
    p.set_defaults(handler=_command)
