#!/usr/bin/env python3
"""Writes data/mechanisms/hexapod/hexapod.urdf: a 6-UPS Gough-Stewart platform.

Base joints on a circle of radius 0.5 m at 120 k +- 12 degrees, platform joints on a circle of
0.3 m at 60 + 120 k -+ 12 degrees, the platform 0.7 m above the base at home. Leg k: a
universal joint at the base (u{k}_x then u{k}_y, the leg's z axis pointing at its platform joint
at home), the actuated prismatic joint leg{k} (its length less the home length), the tip link
leg{k}_tip. The platform hangs from leg 1's tip by a spherical joint written as three revolutes
(s1_x, s1_y, s1_z); legs 2..6 close on the platform's anchors platform_anchor{k} with 3d closures
(hexapod.yaml). The URDF's zero configuration is the assembled home pose."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

RB, RP, H, HALF = 0.5, 0.3, 0.7, math.radians(12)


def points() -> tuple[list[np.ndarray], list[np.ndarray]]:
    base, plat = [], []
    for k in range(3):
        for s in (-1, 1):
            a = math.radians(120 * k) + s * HALF
            base.append(np.array([RB * math.cos(a), RB * math.sin(a), 0.0]))
            b = math.radians(120 * k) + s * (math.radians(60) - HALF)
            plat.append(np.array([RP * math.cos(b), RP * math.sin(b), 0.0]))
    return base, plat


def rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = math.asin(-R[2, 0])
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def leg_frame(d: np.ndarray) -> np.ndarray:
    z = d / np.linalg.norm(d)
    x = np.cross([0.0, 0.0, 1.0], z)
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0, 0])
    return np.column_stack([x, np.cross(z, x), z])


def f(v: float) -> str:
    return repr(float(v))


def joint(name: str, kind: str, parent: str, child: str, xyz, r, axis=None, limit=None) -> str:
    s = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{" ".join(f(v) for v in xyz)}" rpy="{" ".join(f(v) for v in r)}"/>\n'
    if axis:
        s += f'    <axis xyz="{axis}"/>\n'
    if limit:
        s += f'    <limit lower="{limit[0]}" upper="{limit[1]}" effort="1000" velocity="1"/>\n'
    return s + "  </joint>\n"


def main() -> None:
    base, plat = points()
    out = ['<?xml version="1.0"?>\n<!-- written by scripts/make_hexapod_urdf.py -->\n<robot name="hexapod">\n',
           '  <link name="base"/>\n']
    lengths = []
    home = [p + np.array([0, 0, H]) for p in plat]
    R1 = None
    for k in range(6):
        n = k + 1
        d = home[k] - base[k]
        L = float(np.linalg.norm(d))
        lengths.append(L)
        R = leg_frame(d)
        if k == 0:
            R1 = R
        for ln in (f"u{n}_cross", f"leg{n}_body", f"leg{n}_tip"):
            out.append(f'  <link name="{ln}"/>\n')
        out.append(joint(f"u{n}_x", "revolute", "base", f"u{n}_cross", base[k], rpy(R), "1 0 0", (-1, 1)))
        out.append(joint(f"u{n}_y", "revolute", f"u{n}_cross", f"leg{n}_body", (0, 0, 0), (0, 0, 0), "0 1 0", (-1, 1)))
        out.append(joint(f"leg{n}", "prismatic", f"leg{n}_body", f"leg{n}_tip", (0, 0, L), (0, 0, 0), "0 0 1", (-0.15, 0.15)))
    for ln in ("s1_a", "s1_b", "s1_c", "platform", "tool"):
        out.append(f'  <link name="{ln}"/>\n')
    out.append(joint("s1_x", "revolute", "leg1_tip", "s1_a", (0, 0, 0), rpy(R1.T), "1 0 0", (-1.2, 1.2)))
    out.append(joint("s1_y", "revolute", "s1_a", "s1_b", (0, 0, 0), (0, 0, 0), "0 1 0", (-1.2, 1.2)))
    out.append(joint("s1_z", "revolute", "s1_b", "s1_c", (0, 0, 0), (0, 0, 0), "0 0 1", (-1.2, 1.2)))
    out.append(joint("platform_joint", "fixed", "s1_c", "platform", -plat[0], (0, 0, 0)))
    out.append(joint("tool_joint", "fixed", "platform", "tool", (0, 0, 0.1), (0, 0, 0)))
    for k in range(1, 6):
        out.append(f'  <link name="platform_anchor{k + 1}"/>\n')
        out.append(joint(f"anchor{k + 1}", "fixed", "platform", f"platform_anchor{k + 1}", plat[k], (0, 0, 0)))
    out.append("</robot>\n")
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent.parent / "data/mechanisms/hexapod/hexapod.urdf"
    path.write_text("".join(out))
    print(path, "home leg lengths (m):", [round(v, 6) for v in lengths])


if __name__ == "__main__":
    main()
