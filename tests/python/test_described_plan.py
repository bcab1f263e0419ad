"""`plan --mechanism M` on a described mechanism (docs/mechanisms.md, "Planning a description"):
both CLIs write the same plan, the Python API's numbers are the CLI's, the plan is runnable (IK of
each row's pose gives its actuators) and bad input exits 2 naming the problem."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from conftest import cli_path, run

# A quick plan: the five-bar's 25 grid configurations, a small workspace sample for the weight.
QUICK = ["-n", "8", "--index", "I", "--workspace-n", "50"]


def _hexapod_candidates(tmp_path: Path, every: int = 25) -> tuple[Path, np.ndarray]:
    """Every k-th configuration of the hexapod's grid as a candidates CSV (degrees), and in radians."""
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    grid = hexapod.workspace_grid()[::every]
    deg = grid.copy()
    deg[:, 3:] = np.degrees(deg[:, 3:])
    path = tmp_path / "candidates.csv"
    rows = [",".join(hexapod.pose_columns)] + [",".join(f"{v:.12g}" for v in r) for r in deg]
    path.write_text("\n".join(rows) + "\n")
    return path, grid


def test_both_clis_write_the_same_plan_and_the_api_gives_its_numbers(tmp_path: Path) -> None:
    out = {}
    for name in ("pdcal", "pdcal_cpp"):
        r = run([cli_path(name), "plan", "--mechanism", "5bar_linkage", *QUICK, "-o", str(tmp_path / f"{name}.csv")])
        assert r.returncode == 0, r.stderr
        assert "8 of 25 candidates (workspace grid), SFFS on I" in r.stdout
        out[name] = (tmp_path / f"{name}.csv").read_text()
    assert out["pdcal"] == out["pdcal_cpp"]
    header = out["pdcal"].splitlines()[0].split(",")
    five = pdcal.DescribedMechanism.from_file("5bar_linkage")
    assert header == ["step", "selection_order", "candidate", "y_mm", "z_mm", *five.actuator_columns]
    summary = json.loads((tmp_path / "pdcal_cpp.json").read_text())
    api = five.plan(n=8, index="I", workspace_n=50)
    assert api.csv == out["pdcal"]
    assert api.result.index_value == summary["value"]
    assert api.result.selected == summary["selected"]
    assert api.predicted_position_mm == summary["predicted_error"]["position_mm"]
    assert 1e-4 < api.predicted_position_mm < 0.1
    assert summary["identifiable"] == api.error_names and len(api.error_names) == 9
    assert summary["certificate"]["efficiency"] <= 1.0 + 1e-9


def test_hexapod_plan_is_runnable_and_beats_random(tmp_path: Path) -> None:
    cand, grid = _hexapod_candidates(tmp_path)
    hexapod = pdcal.DescribedMechanism.from_file("hexapod")
    r = run([cli_path("pdcal"), "plan", "--mechanism", "hexapod", "--error-set", "classic", "-n", "10", "--index", "OT",
             "--candidates", str(cand), "-o", str(tmp_path / "plan.csv")])
    assert r.returncode == 0, r.stderr
    plan = np.genfromtxt(tmp_path / "plan.csv", delimiter=",", names=True)
    poses = np.column_stack([plan[c] for c in hexapod.pose_columns])
    poses[:, 3:] = np.radians(poses[:, 3:])
    _, legs, _, ok = hexapod.ik(poses)
    assert all(ok)
    np.testing.assert_allclose(np.column_stack([plan[c] for c in hexapod.actuator_columns]), legs, rtol=0, atol=1e-6)
    chosen = json.loads((tmp_path / "plan.json").read_text())
    assert chosen["rank"] == 36 and chosen["n_candidates"] == len(grid)
    for seed in (1, 2, 3):
        baseline = hexapod.plan(n=10, index="OT", method="random", seed=seed, error_set="classic", candidates=grid,
                                workspace_n=50)
        assert baseline.method == "Random"
        assert chosen["value"] < 0.8 * baseline.result.index_value


def test_bad_input_exits_2_naming_it(cli: str, tmp_path: Path) -> None:
    cand, _ = _hexapod_candidates(tmp_path, every=700)
    lines = cand.read_text().splitlines()
    fields = lines[2].split(",")
    fields[2] = "5000"  # z: legs of 4 m, beyond their limits
    lines[2] = ",".join(fields)
    cand.write_text("\n".join(lines) + "\n")
    cases = [
        (["--mechanism", "5bar_linkage", "-n", "30"], "n = 30 is larger than the number of candidates (25"),
        (["--mechanism", "hexapod", "-n", "2", "--candidates", str(cand)], f"{cand}: row 2: leg1_mm = "),
        (["--mechanism", "5bar_linkage", "-n", "4", "--jacobian", "paper"], "--jacobian paper: the reference"),
        (["--mechanism", "hexapod", "-n", "4", "--error-set", "nonsense"], "nonsense"),
    ]
    for args, message in cases:
        out = tmp_path / "bad.csv"
        r = run([cli, "plan", *args, "-o", str(out)])
        assert r.returncode == 2, (args, r.stderr)
        assert message in r.stderr, r.stderr
        assert not out.exists()


def test_plots_are_skipped_for_a_description(tmp_path: Path) -> None:
    r = run([cli_path("pdcal"), "plan", "--mechanism", "5bar_linkage", *QUICK, "-o", str(tmp_path / "p.csv"),
             "--plots", str(tmp_path / "plots")])
    assert r.returncode == 0, r.stderr
    assert "not drawn for a described mechanism's plan" in r.stderr
    assert (tmp_path / "p.csv").exists() and not (tmp_path / "plots").exists()


def test_planning_plan_points_a_description_to_its_own_plan() -> None:
    five = pdcal.DescribedMechanism.from_file("5bar_linkage")
    with pytest.raises(pdcal.PdcalError, match="is a described mechanism: plan it with DescribedMechanism.plan"):
        pdcal.planning.plan(8, mechanism=five)  # type: ignore[arg-type]
    with pytest.raises(pdcal.PdcalError, match=r"n = 30 is larger than the number of candidates \(25"):
        five.plan(n=30)
    with pytest.raises(pdcal.PdcalError, match="index: unknown observability index 'O9'"):
        five.plan(n=8, index="O9")
