"""The built-in reference mechanism as a description (data/mechanisms/reference, written by
scripts/make_reference_urdf.py; docs/reference-description.md): `fk --mechanism reference` on the
built-in IK's actuators gives the built-in FK's tool pose (joint-axes model), and `ik --mechanism
reference` gives back the actuators, in both CLIs."""
from __future__ import annotations

import numpy as np

import pdcal

# x y z alpha beta of {O2} (mm, rad): home, a grid corner and the reference's second check pose
POSES = np.array([[0.0, 550.0, 500.0, 0.0, 0.0], [-100.0, 450.0, 420.0, np.radians(5), np.radians(-5)],
                  [60.0, 480.0, 450.0, np.radians(3), np.radians(-4)], [100.0, 650.0, 580.0, np.radians(-5), np.radians(5)]])


def test_cli_fk_ik_of_the_reference_description(cli: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from conftest import run

    q = pdcal.ik(POSES, model="joint-axes").q
    builtin = pdcal.fk(q, model="joint-axes", starts=np.column_stack([POSES, pdcal.ik(POSES, model="joint-axes").gamma]))
    acts = tmp_path / "acts.csv"
    acts.write_text("g1_mm,g2_mm,g3_mm,g4_mm,g5_mm\n" + "".join(",".join(repr(float(v)) for v in row) + "\n" for row in q))
    r = run([cli, "fk", "--mechanism", "reference", "--actuators", str(acts), "-o", str(tmp_path / "tool.csv")])
    assert r.returncode == 0, r.stderr
    tool = np.genfromtxt(tmp_path / "tool.csv", delimiter=",", names=True)
    for k, name in enumerate(["x_mm", "y_mm", "z_mm"]):
        np.testing.assert_allclose(tool[name], builtin.tool[:, k], rtol=0, atol=1e-9)
    for k, name in enumerate(["alpha_deg", "beta_deg"]):
        np.testing.assert_allclose(np.radians(tool[name]), builtin.tool[:, 3 + k], rtol=0, atol=1e-9)
    # and back: the description's IK of those tool poses is the built-in's actuators
    r = run([cli, "ik", "--mechanism", "reference", "--poses", str(tmp_path / "tool.csv"), "-o", str(tmp_path / "q.csv")])
    assert r.returncode == 0, r.stderr
    back = np.genfromtxt(tmp_path / "q.csv", delimiter=",", names=True)
    for k in range(5):
        np.testing.assert_allclose(back[f"g{k + 1}_mm"], q[:, k], rtol=0, atol=1e-8)
