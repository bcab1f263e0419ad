"""A LinuxCNC 2.9 configuration for a described mechanism (``pdcal linuxcnc-config --mechanism M``
with a description: a .urdf path or a shipped name; docs/linuxcnc.md, docs/mechanisms.md).

The kinematics module ``pdcalkins`` is loaded with ``urdf=`` (the description's URDF, copied into
the configuration with its closures YAML beside it) and ``calibration=`` (a described
calibration, copied too; none: the nominal machine). World coordinates: the description's
commanded coordinates, x y z alpha beta gamma mapped to X Y Z A B C (mm, degrees), the tool pose in
the description's base frame; joints 0..n-1: its actuators in name_mot's order (mm, or degrees
for a revolute joint: TYPE = ANGULAR).

- Axis limits: the box of the description's workspace grid (pdcal.workspace).
- Joint limits: the actuator limits; an actuator without limits gets the range of its readings
  over the grid, widened by a tenth on each side.
- Homing at the home configuration without switches: HOME = HOME_OFFSET = the compensated
  readings of the home pose (the nominal machine's commanded coordinates at home).
- The same HAL as the reference machine's configuration (simulated joints, no display-dependent
  HAL), so it also runs headless.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from . import _core
from ._files import write_text
from .linuxcnc import (ANGULAR_ACCELERATION, ANGULAR_VELOCITY, HAL_NAME, INI_NAME, JOINT_ACCELERATION,
                       JOINT_VELOCITY, LINEAR_ACCELERATION, LINEAR_VELOCITY, TOUR_NAME, _check_output_dir,
                       _check_path, _fmt, _hal_text, module_warning)

PathLike = Union[str, "os.PathLike[str]"]
#: LinuxCNC's axis of each commanded coordinate x y z alpha beta gamma.
AXIS_LETTERS = "XYZABC"
_COORDINATES = ("x", "y", "z", "alpha", "beta", "gamma")

#: Fractions of the axis box the tour goes through after home (one column per axis, the first k).
_TOUR_FRACTIONS = np.array([
    [0.2, 0.25, 0.3, 0.2, 0.75, 0.5],
    [0.8, 0.7, 0.75, 0.8, 0.2, 0.3],
    [0.2, 0.7, 0.6, 0.3, 0.4, 0.7],
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
])


@dataclass(frozen=True)
class DescribedLinuxcncConfig:
    directory: Path
    ini: Path
    files: list[Path]
    axes: str                 # LinuxCNC's axes, one letter per commanded coordinate ("XYZABC")
    axis_limits: np.ndarray   # (k, 2): mm, deg
    joint_limits: np.ndarray  # (n, 2): mm or deg
    joint_angular: list[bool]
    home_world: np.ndarray    # (k,): mm, deg
    home_joints: np.ndarray   # (n,): mm or deg
    tour: np.ndarray          # the tour's targets (mm, deg)
    module_warning: Optional[str] = None


def axes_of(mech: "_core.DescribedMechanism") -> str:
    """LinuxCNC's axis letters of the description's commanded coordinates."""
    return "".join(AXIS_LETTERS[_COORDINATES.index(c)] for c in mech.commanded)


def _angular_axes(mech: "_core.DescribedMechanism") -> np.ndarray:
    return np.array([_COORDINATES.index(c) >= 3 for c in mech.commanded])


def to_world(mech: "_core.DescribedMechanism", x: np.ndarray) -> np.ndarray:
    """Commanded coordinates (N x k: mm, rad) -> world units (mm, deg)."""
    w = np.array(x, dtype=float).reshape(-1, len(mech.commanded)).copy()
    w[:, _angular_axes(mech)] = np.degrees(w[:, _angular_axes(mech)])
    return w


def to_engine(mech: "_core.DescribedMechanism", world: np.ndarray) -> np.ndarray:
    """World units (N x k: mm, deg) -> commanded coordinates (mm, rad)."""
    x = np.array(world, dtype=float).reshape(-1, len(mech.commanded)).copy()
    x[:, _angular_axes(mech)] = np.radians(x[:, _angular_axes(mech)])
    return x


def joints_to_readings(mech: "_core.DescribedMechanism", joints: np.ndarray) -> np.ndarray:
    """LinuxCNC joints (N x n: mm or deg) -> actuator readings (mm, rad)."""
    a = np.array(joints, dtype=float).reshape(-1, len(mech.actuator_columns)).copy()
    ang = np.array(mech.actuator_is_angular, dtype=bool)
    a[:, ang] = np.radians(a[:, ang])
    return a


def readings_to_joints(mech: "_core.DescribedMechanism", a: np.ndarray) -> np.ndarray:
    """Actuator readings (N x n: mm, rad) -> LinuxCNC joints (mm or deg)."""
    j = np.array(a, dtype=float).reshape(-1, len(mech.actuator_columns)).copy()
    ang = np.array(mech.actuator_is_angular, dtype=bool)
    j[:, ang] = np.degrees(j[:, ang])
    return j


def _joint_limits(mech: "_core.DescribedMechanism", grid: np.ndarray) -> np.ndarray:
    lim = np.asarray(mech.actuator_limits, dtype=float).copy()
    free = (lim[:, 0] == 0) & (lim[:, 1] == 0)
    if free.any():
        _, a, _, ok = mech.ik(grid)
        a = np.asarray(a)[np.asarray(ok, dtype=bool)]
        lo, hi = a.min(axis=0), a.max(axis=0)
        lim[free, 0] = (lo - 0.1 * (hi - lo))[free]
        lim[free, 1] = (hi + 0.1 * (hi - lo))[free]
    return readings_to_joints(mech, lim.T).T


def _ini_text(mech: "_core.DescribedMechanism", *, display: str, kinematics: str, lim: np.ndarray, jlim: np.ndarray,
              home_world: np.ndarray, home_joints: np.ndarray, description: str) -> str:
    axes = axes_of(mech)
    ang = list(mech.actuator_is_angular)
    lines = [
        f"# LinuxCNC 2.9 configuration written by `pdcal linuxcnc-config` ({description}).",
        "# Simulated joints: each joint's motor command is looped back to its feedback (pdcal.hal).",
        f"# World {' '.join(axes)}: the commanded coordinates of {mech.name} (tool pose in its base frame; mm, degrees);",
        f"# joints 0..{len(ang) - 1}: its actuators {', '.join(c.rsplit('_', 1)[0] for c in mech.actuator_columns)}.",
        "[EMC]", "VERSION = 1.1", f"MACHINE = pdcal {mech.name}", "DEBUG = 0", "",
        "[DISPLAY]", f"DISPLAY = {display}", "POSITION_OFFSET = RELATIVE", "POSITION_FEEDBACK = ACTUAL",
        "CYCLE_TIME = 0.100", "PROGRAM_PREFIX = .", f"OPEN_FILE = ./{TOUR_NAME}",
        f"MAX_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY)}", f"MAX_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY)}", "",
        "[TASK]", "TASK = milltask", "CYCLE_TIME = 0.001", "",
        "[RS274NGC]", "PARAMETER_FILE = pdcal.var", "RS274NGC_STARTUP_CODE = G21 G17 G40 G49 G54 G80 G90 G94", "",
        "[EMCMOT]", "EMCMOT = motmod", "COMM_TIMEOUT = 4.0", "SERVO_PERIOD = 1000000", "",
        "[EMCIO]", "EMCIO = io", "CYCLE_TIME = 0.100", "TOOL_TABLE = tool.tbl", "",
        "[HAL]", f"HALFILE = {HAL_NAME}", "",
        "[KINS]", f"KINEMATICS = {kinematics}", f"JOINTS = {len(ang)}", "",
        "[TRAJ]", f"COORDINATES = {' '.join(axes)}", "LINEAR_UNITS = mm", "ANGULAR_UNITS = degree",
        f"DEFAULT_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY / 2)}", f"MAX_LINEAR_VELOCITY = {_fmt(LINEAR_VELOCITY)}",
        f"DEFAULT_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY / 2)}", f"MAX_ANGULAR_VELOCITY = {_fmt(ANGULAR_VELOCITY)}",
        f"MAX_LINEAR_ACCELERATION = {_fmt(LINEAR_ACCELERATION)}", "NO_FORCE_HOMING = 0", "",
    ]
    for i, ax in enumerate(axes):
        lin = ax in "XYZ"
        lines += [f"[AXIS_{ax}]", f"MIN_LIMIT = {_fmt(float(lim[i, 0]))}", f"MAX_LIMIT = {_fmt(float(lim[i, 1]))}",
                  f"MAX_VELOCITY = {_fmt(LINEAR_VELOCITY if lin else ANGULAR_VELOCITY)}",
                  f"MAX_ACCELERATION = {_fmt(LINEAR_ACCELERATION if lin else ANGULAR_ACCELERATION)}", ""]
    for j, col in enumerate(mech.actuator_columns):
        h = repr(float(home_joints[j]))
        lines += [f"[JOINT_{j}]", f"# actuator {col}", f"TYPE = {'ANGULAR' if ang[j] else 'LINEAR'}",
                  f"MIN_LIMIT = {_fmt(float(jlim[j, 0]))}", f"MAX_LIMIT = {_fmt(float(jlim[j, 1]))}",
                  f"MAX_VELOCITY = {_fmt(JOINT_VELOCITY)}", f"MAX_ACCELERATION = {_fmt(JOINT_ACCELERATION)}",
                  "FERROR = 1.0", "MIN_FERROR = 0.5", "BACKLASH = 0",
                  f"HOME = {h}", f"HOME_OFFSET = {h}", "HOME_SEARCH_VEL = 0", "HOME_LATCH_VEL = 0",
                  "HOME_USE_INDEX = NO", "HOME_IGNORE_LIMITS = NO", "HOME_SEQUENCE = 0", ""]
    return "\n".join(lines)


def tour_program(axes: str, targets: np.ndarray, feed_mm_min: float = 2400.0) -> str:
    """G-code through the targets (mm, deg), one G1 a target."""
    lines = ["(pdcal: a tour through the workspace; world = the commanded coordinates, tool pose in the base frame)",
             "G21 G90 G94 G17 G40 G49 G80", f"F{_fmt(feed_mm_min)}"]
    for t in targets:
        lines.append("G1 " + " ".join(f"{ax}{_fmt(float(v))}" for ax, v in zip(axes, t)))
    lines.append("M2")
    return "\n".join(lines) + "\n"


def write_described_config(out: PathLike, mechanism: "_core.DescribedMechanism",
                           calibration: Optional[PathLike] = None, display: str = "axis") -> DescribedLinuxcncConfig:
    """Writes a ready LinuxCNC configuration of a described mechanism into ``out`` (see the
    module's docstring). Everything is computed and checked (the calibration made for this
    description; the home pose and the tour compensated) before the first file is written;
    errors raise PdcalError naming the file, pose or row."""
    mech = mechanism
    if len(mech.actuator_columns) > 9:
        raise _core.PdcalError(f"{mech.urdf_path}: {len(mech.actuator_columns)} actuators: LinuxCNC's kinematics take "
                               "at most 9 joints")
    d = Path(out).resolve()
    _check_output_dir(d)
    cal = os.fspath(calibration) if calibration else ""
    axes = axes_of(mech)
    grid = np.asarray(mech.workspace_grid())
    gw = to_world(mech, grid)
    lim = np.column_stack([np.floor(gw.min(axis=0) * 1e6 + 1e-3) / 1e6, np.ceil(gw.max(axis=0) * 1e6 - 1e-3) / 1e6])
    jlim = _joint_limits(mech, grid)
    home_world = np.round(to_world(mech, np.asarray(mech.home_commanded))[0], 9) + 0.0
    tour = np.vstack([home_world, lim[:, 0] + (lim[:, 1] - lim[:, 0]) * _TOUR_FRACTIONS[:, :len(axes)], home_world])

    def joints(world: np.ndarray, what: str) -> np.ndarray:
        try:
            return readings_to_joints(mech, mech.compensate(to_engine(mech, world), cal))
        except ValueError as e:
            raise _core.PdcalError(f"{what}: {e}") from None

    home_joints = joints(home_world, "the home pose")[0]
    joints(tour, "the workspace tour")

    urdf, yaml = Path(mech.urdf_path), Path(mech.closures_path)
    files: dict[str, str] = {urdf.name: urdf.read_text(), urdf.with_suffix(".yaml").name: yaml.read_text()}
    for name in files:
        _check_path(d / name, "description file")
    kin = f"pdcalkins urdf={d / urdf.name}"
    desc = f"{mech.name}, the nominal machine"
    if cal:
        files["calibration.json"] = Path(cal).read_text()
        kin += f" calibration={d / 'calibration.json'}"
        desc = f"{mech.name}, calibration {Path(cal).name}"
    files[INI_NAME] = _ini_text(mech, display=display, kinematics=kin, lim=lim, jlim=jlim, home_world=home_world,
                                home_joints=home_joints, description=desc)
    files[HAL_NAME] = _hal_text(len(mech.actuator_columns))
    files["tool.tbl"] = "T1 P1 D0 Z0 ;pdcal: no tool offsets (the tool frame is the description's)\n"
    files[TOUR_NAME] = tour_program(axes, tour)

    d.mkdir(parents=True, exist_ok=True)
    written = []
    for fname, text in files.items():
        write_text(d / fname, text)
        written.append(d / fname)
    if not cal and (d / "calibration.json").exists():
        (d / "calibration.json").unlink()  # left from an earlier configuration in the same directory
    return DescribedLinuxcncConfig(directory=d, ini=d / INI_NAME, files=written, axes=axes, axis_limits=lim,
                                   joint_limits=jlim, joint_angular=list(mech.actuator_is_angular),
                                   home_world=home_world, home_joints=home_joints, tour=tour,
                                   module_warning=module_warning())
