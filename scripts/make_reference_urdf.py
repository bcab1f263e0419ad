#!/usr/bin/env python3
"""Writes data/mechanisms/reference/reference.urdf and reference.yaml: the built-in reference
mechanism PUU-2PR(RPRR)S (docs/reference-mechanism.md, cpp/model/mechanism.cpp) as a description,
in its joint-axes structural model (docs/reference-description.md).

The root `base` is the measured base {O1'}; `model_frame` (fixed, identity) carries the model frame
{O1}, so that its generic origin errors are the base errors x0..c0. Per rail i: `rail{i}` (fixed,
Rz(phi_i) at O1), the slider `g{i}` (prismatic along the rail's x: B_i - b_i = g_i w_i), then the
joint at B_i, its origin b_i = [0, 0, h]. Limb 1 (PUU): u1_x (about w1 at B1), u1_y (about the rail
frame's y), the rod l1 to u1_c (about the same y, at C1), u1_d (about the platform's y axis); the
platform hangs from it (`platform_joint`, origin -c1) and carries the tool (`tool_joint`, t) and
the anchors c2, c3. Limbs 2 and 3 (PR(RPRR)S): r{i} (about w_i at B_i), the link B-E-D, d{i} at D
(about w_i), the link D-C with F at l4 beyond D (`f{i}`) and C at l3 (`c{i}tip`), e{i} at E (about
w_i) and the actuated prismatic g4 / g5 along E->F; 3d closures at F and at C (a spherical joint on
the platform). Actuators g1..g5 are the built-in's commands (mm in files: g1_mm..g5_mm)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from make_hexapod_urdf import f, joint as hexapod_joint  # scripts/ is on sys.path when run

# Nominal numbers (mm, rad), as Nominal in cpp/include/pdcal/mechanism.hpp.
D, H = 150.0, 100.0
PHI = [math.radians(90), math.radians(45), math.radians(135)]
L = [0, 600, 242, 245, 100, 200, 242, 245, 100, 200]
T = np.array([0.0, 0.0, 80.0])
R_REFL = 80.0
Q_LO, Q_HI = [0, 280, 280, 140, 140], [460, 640, 640, 300, 300]
HOME_POSE = np.array([0.0, 550.0, 500.0])  # alpha = beta = gamma = 0 at home


def c_plat(i: int) -> np.ndarray:
    return [np.array([0, 2 * D / 3, 0]), np.array([D, -D / 3, 0]), np.array([-D, -D / 3, 0])][i]


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def w(i: int) -> np.ndarray:
    return np.array([math.cos(PHI[i]), math.sin(PHI[i]), 0.0])


def ang_x(v: np.ndarray) -> float:
    """The rotation a about x with Rx(a) e_z along v (v in the y-z plane)."""
    return math.atan2(-v[1], v[2])


def u_x(a: float) -> np.ndarray:
    return np.array([0.0, -math.sin(a), math.cos(a)])


def home_joints() -> dict[str, float]:
    """The built-in's IK at home (gamma = 0) and every joint of the description there (mm, rad)."""
    b = np.array([0, 0, H])
    C = [HOME_POSE + c_plat(i) for i in range(3)]
    v = C[0] - b
    wv = w(0) @ v
    g1 = wv - math.sqrt(wv * wv - v @ v + L[1] ** 2)
    rod = rz(-PHI[0]) @ (C[0] - (g1 * w(0) + b))
    th = math.atan2(rod[0], rod[2])
    j = {"g1": g1, "u1_x": 0.0, "u1_y": th, "u1_c": -th, "u1_d": 0.0}
    for i, (la, lb, lc, ld) in ((1, L[2:6]), (2, L[6:10])):
        gi = w(i) @ (C[i] - b)
        Bi = gi * w(i) + b
        vr = rz(-PHI[i]) @ (C[i] - Bi)  # (0, y, z) in the rail frame
        Lc = float(np.linalg.norm(vr))
        s = la + ld
        g = math.sqrt(lc * lc + ld * ld - (Lc * Lc - s * s - lb * lb) * lc * ld / (s * lb))
        edf = math.acos((lc * lc + ld * ld - g * g) / (2 * lc * ld))
        best = None
        for sign in (1, -1):  # the knee D away from the platform's centre
            dk = sign * edf
            r = ang_x(vr) - ang_x(s * np.array([0, 0, 1.0]) + lb * u_x(dk))
            Dk = Bi + rz(PHI[i]) @ (s * u_x(r))
            if best is None or np.hypot(Dk[0], Dk[1]) > best[0]:
                best = (np.hypot(Dk[0], Dk[1]), r, dk)
        _, r, dk = best
        E = la * u_x(r)
        F = s * u_x(r) - lc * u_x(r + dk)
        assert abs(np.linalg.norm(F - E) - g) < 1e-9
        n = i + 1
        j.update({f"g{n}": gi, f"r{n}": r, f"d{n}": dk, f"e{n}": ang_x(F - E) - r, f"g{n + 2}": g})
    return j


def joint(name, kind, parent, child, xyz=(0, 0, 0), r=(0, 0, 0), axis=None, limit=None) -> str:
    """make_hexapod_urdf's joint, lengths given in mm."""
    lim = None if limit is None else (limit[0] / 1000, limit[1] / 1000)
    return hexapod_joint(name, kind, parent, child, [x / 1000 for x in xyz], r, axis, lim)


def rail(i: int) -> list[str]:
    n = i + 1
    return [f'  <link name="rail{n}"/>\n  <link name="slider{n}"/>\n',
            joint(f"rail{n}", "fixed", "model", f"rail{n}", r=(0, 0, PHI[i])),
            joint(f"g{n}", "prismatic", f"rail{n}", f"slider{n}", axis="1 0 0", limit=(Q_LO[i], Q_HI[i]))]


def limb1() -> list[str]:
    out = rail(0)
    for ln in ("u1_cross", "rod1", "u1_cross2", "u1_end", "platform", "tool", "platform_anchor2", "platform_anchor3"):
        out.append(f'  <link name="{ln}"/>\n')
    out += [joint("u1_x", "continuous", "slider1", "u1_cross", (0, 0, H), axis="1 0 0"),
            joint("u1_y", "continuous", "u1_cross", "rod1", axis="0 1 0"),
            joint("u1_c", "continuous", "rod1", "u1_cross2", (0, 0, L[1]), axis="0 1 0"),
            joint("u1_d", "continuous", "u1_cross2", "u1_end", axis="1 0 0"),
            joint("platform_joint", "fixed", "u1_end", "platform", -(rz(-PHI[0]) @ c_plat(0)), (0, 0, -PHI[0])),
            joint("tool_joint", "fixed", "platform", "tool", T),
            joint("anchor2", "fixed", "platform", "platform_anchor2", c_plat(1)),
            joint("anchor3", "fixed", "platform", "platform_anchor3", c_plat(2))]
    return out


def limb(i: int) -> list[str]:
    n, la, lb, lc, ld = i + 1, *L[4 * i - 2:4 * i + 2]
    a = n + 2  # the sub-loop actuator g4 / g5
    out = rail(i)
    for ln in (f"link{n}_bd", f"link{n}_dc", f"limb{n}_f_anchor", f"limb{n}_c", f"link{n}_e", f"limb{n}_f"):
        out.append(f'  <link name="{ln}"/>\n')
    out += [joint(f"r{n}", "continuous", f"slider{n}", f"link{n}_bd", (0, 0, H), axis="1 0 0"),
            joint(f"d{n}", "continuous", f"link{n}_bd", f"link{n}_dc", (0, 0, la + ld), axis="1 0 0"),
            joint(f"c{n}tip", "fixed", f"link{n}_dc", f"limb{n}_c", (0, 0, lb)),
            joint(f"f{n}", "fixed", f"link{n}_dc", f"limb{n}_f_anchor", (0, 0, -lc)),
            joint(f"e{n}", "continuous", f"link{n}_bd", f"link{n}_e", (0, 0, la), axis="1 0 0"),
            joint(f"g{a}", "prismatic", f"link{n}_e", f"limb{n}_f", axis="0 0 1", limit=(Q_LO[a - 1], Q_HI[a - 1]))]
    return out


YAML_HEAD = """\
# The built-in reference mechanism PUU-2PR(RPRR)S as a description (reference.urdf), in its
# joint-axes structural model. Written by scripts/make_reference_urdf.py from the nominal numbers of
# docs/reference-mechanism.md; docs/reference-description.md gives the layout and how the 44
# errors of the built-in are generic errors of these joints. SI units (m, rad).
# Limbs 2 and 3: the sub-loop closes at F (3d: a planar loop, one of its rows is idle) and C
# closes on the platform (3d: the spherical joint).
closed_loop: [['limb2_f', 'limb2_f_anchor'], ['limb2_c', 'platform_anchor2'],
              ['limb3_f', 'limb3_f_anchor'], ['limb3_c', 'platform_anchor3']]
type: ['3d', '3d', '3d', '3d']
name_mot: ['g1', 'g2', 'g3', 'g4', 'g5']
pdcal:
  tool_frame: tool
  commanded: [x, y, z, alpha, beta]
  # M1..M3 in the tool frame {{O3}} (m)
  reflectors: [[0.0, 0.08, 0.0], [{s}, -0.04, 0.0], [-{s}, -0.04, 0.0]]
  # the built-in's grid is of {{O2}}; the tool {{O3}} is 80 mm above it (z shifted by t)
  workspace:
    x: [-0.1, 0.1, 15]
    y: [0.45, 0.65, 14]
    z: [0.5, 0.66, 12]
    alpha: [-0.08726646259971647, 0.08726646259971647, 11]
    beta: [-0.08726646259971647, 0.08726646259971647, 11]
  actuator_limits: {{g1: [0.0, 0.46], g2: [0.28, 0.64], g3: [0.28, 0.64], g4: [0.14, 0.3], g5: [0.14, 0.3]}}
  # the built-in's home pose x = 0, y = 550, z = 500 mm, alpha = beta = 0 (its IK), assembled
  home: {{{home}}}
  # The joints whose origin errors are the built-in's 44 (docs/reference-description.md).
  error_sets:
    reference44: [g1.offset, g2.offset, g3.offset, g4.offset, g5.offset,
                  platform_joint.translation, anchor2.translation, anchor3.translation,
                  u1_x.translation, r2.translation, r3.translation, rail1.drz_deg, rail2.drz_deg, rail3.drz_deg,
                  u1_c.dz_mm, e2.dz_mm, d2.dz_mm, c2tip.dz_mm, f2.dz_mm, e3.dz_mm, d3.dz_mm, c3tip.dz_mm, f3.dz_mm,
                  tool_joint.translation, model_frame.origin]
"""


def main() -> None:
    out = ['<?xml version="1.0"?>\n<!-- written by scripts/make_reference_urdf.py -->\n<robot name="reference">\n',
           '  <link name="base"/>\n  <link name="model"/>\n', joint("model_frame", "fixed", "base", "model")]
    out += limb1() + limb(1) + limb(2)
    out.append("</robot>\n")
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent.parent / "data/mechanisms/reference"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "reference.urdf").write_text("".join(out))
    j = home_joints()
    home = ", ".join(f"{k}: {f(v / 1000 if k.startswith('g') else v)}" for k, v in j.items())
    s = f(R_REFL * math.sqrt(3) / 2 / 1000)
    (folder / "reference.yaml").write_text(YAML_HEAD.format(s=s, home=home))
    print(folder, "home actuators (mm):", [round(float(j[f"g{k}"]), 6) for k in range(1, 6)])


if __name__ == "__main__":
    main()
