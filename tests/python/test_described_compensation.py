"""Compensation of a described mechanism (pdcal/described_compensation.hpp): ``compensate
--mechanism M --calibration CAL.json`` in both CLIs, DescribedMechanism.compensate in Python,
the same numbers; the compensated readings bring the true machine (the description with the
calibration's errors) to the targets, the nominal ones miss by the errors' size; a calibration
of another description and an unreachable row are errors naming them."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import pdcal
from pdcal import _core

from conftest import run


def classic_errors(mech: pdcal.DescribedMechanism, seed: int) -> np.ndarray:
    """The classic set's errors (joint centres, leg offsets: all mm) uniform in +-0.2 mm."""
    names = mech.error_names("full")
    e = np.zeros(len(names))
    chosen = [names.index(n) for n in mech.error_names("classic")]
    e[chosen] = np.random.default_rng(seed).uniform(-0.2, 0.2, len(chosen))
    return e


def write_calibration(mech: pdcal.DescribedMechanism, errors: np.ndarray, path: Path, error_set: str) -> Path:
    path.write_text(_core.described_calibration_json(mech, errors, error_set))
    return path


def _targets(mech: pdcal.DescribedMechanism, n: int) -> np.ndarray:
    grid = np.asarray(mech.workspace_grid())
    return grid[np.linspace(0, len(grid) - 1, n).astype(int)]


def test_python_compensate_reaches_the_targets_on_the_true_machine(tmp_path: Path) -> None:
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    e = classic_errors(hexapod, 3)
    cal = write_calibration(hexapod, e, tmp_path / "cal.json", "classic")
    T = _targets(hexapod, 40)
    a = hexapod.compensate(T, str(cal))
    np.testing.assert_array_equal(a, hexapod.compensate(T, errors=e))
    truth = hexapod.with_errors(e)
    reached, _, _, ok = truth.fk(a)
    assert all(ok)
    assert float(np.max(np.abs(reached[:, :3] - T[:, :3]))) < 1e-8
    assert float(np.max(np.abs(reached[:, 3:] - T[:, 3:]))) < 1e-10
    nominal = hexapod.compensate(T)
    missed, _, _, ok = truth.fk(nominal)
    miss = np.linalg.norm(missed[:, :3] - T[:, :3], axis=1)
    assert all(ok) and 0.05 < float(miss.mean()) < 1.0, miss.mean()
    # the identified machine's FK of the readings gives the targets back
    back, ok = hexapod.compensated_fk(a, str(cal))
    assert all(ok) and float(np.max(np.abs(back - T))) < 1e-9


def test_cli_compensate_a_description(cli: str, tmp_path: Path) -> None:
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    e = classic_errors(hexapod, 4)
    cal = write_calibration(hexapod, e, tmp_path / "cal.json", "classic")
    T = _targets(hexapod, 6)
    world = T.copy()
    world[:, 3:] = np.degrees(world[:, 3:])
    targets = tmp_path / "T.csv"
    targets.write_text("id," + ",".join(hexapod.pose_columns) + "\n" +
                       "".join(f"{i}," + ",".join(repr(float(v)) for v in row) + "\n" for i, row in enumerate(world)))
    out = tmp_path / "out.csv"
    r = run([cli, "compensate", "--mechanism", "hexapod", "--calibration", str(cal), "--targets", str(targets),
             "-o", str(out)])
    assert r.returncode == 0, r.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["id", *hexapod.pose_columns, *hexapod.actuator_columns]
    got = np.genfromtxt(out, delimiter=",", names=True)
    api = hexapod.compensate(T, str(cal))
    for k, col in enumerate(hexapod.actuator_columns):
        np.testing.assert_allclose(got[col.replace(".", "")], api[:, k], rtol=0, atol=1e-9)

    # a calibration of the hexapod given with the UR5: an error naming both; nothing written
    out.unlink()
    r = run([cli, "compensate", "--mechanism", "ur5", "--calibration", str(cal), "--targets", str(targets),
             "-o", str(out)])
    assert r.returncode == 2 and "hexapod" in r.stderr and "ur5" in r.stderr and str(cal) in r.stderr, r.stderr
    assert not out.exists()
    # an unreachable row: the file and the row
    bad = tmp_path / "bad.csv"
    lines = targets.read_text().splitlines()
    cells = lines[2].split(",")
    cells[3] = "5000"
    bad.write_text("\n".join([lines[0], lines[1], ",".join(cells)]) + "\n")
    r = run([cli, "compensate", "--mechanism", "hexapod", "--calibration", str(cal), "--targets", str(bad),
             "-o", str(out)])
    assert r.returncode == 2 and f"{bad}: row 2" in r.stderr, r.stderr
    assert not out.exists()
    # a described calibration without its description
    r = run([cli, "compensate", "--calibration", str(cal), "--targets", str(targets), "-o", str(out)])
    assert r.returncode == 2 and "a calibration of a described mechanism" in r.stderr, r.stderr
