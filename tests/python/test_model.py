"""Identifiability and validation of the error model (pdcal.model and its CLIs)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import model
from conftest import cli_path, run

PAPER_ZERO = [6, 15, 20, 21, 28, 33, 34, 37, 40]
PAPER_REDUNDANT = ["b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"]


def test_paper_model_rank_35_and_zero_diagonals() -> None:
    r = model.identifiability("paper", n=60, seed=1)
    assert r.model == "paper" and r.method == "paper" and r.n_configurations == 60
    assert r.rank == 35
    assert r.zero_diagonal_columns == PAPER_ZERO
    assert r.redundant == ["b1y", "b2y", "l4", "l5", "b3y", "l8", "l9", "ty", "y0"]
    assert r.zero_columns == []
    assert len(r.identifiable) == 35
    assert r.relative_tolerance == 1e-9
    assert r.tolerance == pytest.approx(1e-9 * r.r_diagonal.max(), rel=1e-12)
    assert r.qr_smallest_kept > 1e-5 and r.qr_largest_dropped < 1e-12


def test_paper_reordering() -> None:
    r = model.identifiability("paper", order="paper-reordered")
    assert r.redundant == PAPER_REDUNDANT
    assert r.column_names == model.paper_reordered_names()
    # The same from a list of names given first.
    r2 = model.identifiability("paper", order=["l4", "l5", "l8", "l9"])
    assert r2.redundant == PAPER_REDUNDANT
    # Redundant ones moved to the end: the last nine columns.
    rest = [n for n in pdcal.ERROR_NAMES if n not in PAPER_REDUNDANT]
    r3 = model.identifiability("paper", order=rest + PAPER_REDUNDANT)
    assert r3.zero_diagonal_columns == list(range(36, 45))


@pytest.mark.parametrize("scaling", ["none", "unit", "expected"])
def test_pivoted_qr_and_svd_agree(scaling: str) -> None:
    r = model.identifiability("paper", scaling=scaling)
    assert r.rank == r.pivoted_rank == r.svd_rank == 35
    s = r.singular_values
    assert len(s) == 44 and np.all(np.diff(s) <= 0)
    assert r.gap == pytest.approx(s[34] / s[35], rel=1e-9)
    assert r.gap > 1e8


def test_scaling_options() -> None:
    none = model.identifiability("paper", scaling="none")
    unit = model.identifiability("paper", scaling="unit")
    exp = model.identifiability("paper", scaling="expected")
    assert none.redundant == unit.redundant == exp.redundant
    assert np.sum(unit.singular_values ** 2) == pytest.approx(44.0, rel=1e-12)
    assert exp.column_scales[0] == pytest.approx(0.2)  # g1: 0.2 mm
    assert exp.column_scales[8] == pytest.approx(np.radians(0.02))  # phi1: 0.02 deg
    assert np.all(none.column_scales == 1.0)
    assert none.condition_number > 100 * unit.condition_number
    # A weak column in mixed units: dropped by the relative SVD tolerance, kept after unit scaling.
    H = np.zeros((4, 2))
    H[0, 0], H[1, 1] = 1e6, 1e-6
    assert model.analyze_identifiability(H, ["big", "small"]).svd_rank == 1
    assert model.analyze_identifiability(H, ["big", "small"], scaling="unit").svd_rank == 2
    with pytest.raises(pdcal.PdcalError, match="'big'"):
        model.analyze_identifiability(H, ["big", "small"], scaling="expected")


def test_joint_axes_model() -> None:
    r = model.identifiability("joint-axes")
    assert r.method == "exact"
    assert r.rank == r.pivoted_rank == r.svd_rank == 30
    assert r.redundant == ["b1y", "b2y", "l4", "l5", "b3y", "l8", "l9", "tx", "ty", "tz", "x0", "y0", "z0", "c0"]


def test_generic_stack_with_a_frame_block() -> None:
    P = model.random_grid_poses(30, seed=4)
    J = pdcal._core.identification_jacobians(pdcal.Mechanism(), P, pdcal._core.StructuralModel.Paper,
                                               pdcal._core.JacobianMethod.Paper)
    H = np.hstack([J, J[:, 38:44]])
    names = pdcal.ERROR_NAMES + ["tr_x", "tr_y", "tr_z", "tr_a", "tr_b", "tr_c"]
    r = model.analyze_identifiability(H, names)
    assert r.rank == 35 and len(r.redundant) == 15 and r.redundant[-6:] == names[-6:]


def test_validation_paper_model() -> None:
    v = model.validate_model("paper", seed=1)
    paper, exact = v.case("paper"), v.case("paper-exact-J")
    assert paper.table.shape == (60, len(paper.columns))
    assert [p.pose for p in paper.per_pose] == [1, 2, 3]
    assert paper.max_dp_percent < 0.6
    assert paper.per_pose[0].dOmega_percent < 0.6
    assert exact.max_dp_percent < 0.6 and exact.max_dOmega_percent < 0.6
    assert paper.max_dp_percent == pytest.approx(paper.column("dp_deviation_percent").max(), rel=1e-12)
    assert np.array_equal(v.errors, pdcal.random_errors(1))


def test_validation_joint_axes() -> None:
    v = model.validate_model("joint-axes", seed=1)
    own, pap = v.case("joint-axes"), v.case("joint-axes-vs-paper-model")
    assert own.max_dp_percent < 0.6 and own.max_dOmega_percent < 0.6
    assert pap.max_dOmega_percent > 2 * own.max_dOmega_percent
    with pytest.raises(pdcal.PdcalError, match="no case"):
        v.case("nope")


def test_plots(tmp_path: Path) -> None:
    v = model.validate_model("paper", seed=1)
    paths = model.plot_validation(v, tmp_path)
    assert len(paths) == 6
    for p in paths:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = model.identifiability("paper")
    p = model.plot_singular_values(r, tmp_path / "sv.png")
    assert Path(p).stat().st_size > 1000


def test_cli_json_same_for_both(tmp_path: Path) -> None:
    texts = []
    for name in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"{name}.json"
        r = run([cli_path(name), "identifiability", "--model", "paper", "--n", "60", "--seed", "1",
                 "--order", "paper-reordered", "-o", str(out)])
        assert r.returncode == 0, r.stderr
        assert "zero diagonals at columns: 6 15 20 21 28 33 34 37 40" in r.stdout
        texts.append(out.read_text())
    assert texts[0] == texts[1]
    j = json.loads(texts[0])
    for k in ("model", "rank", "n_configurations", "zero_diagonal_columns", "redundant", "identifiable",
              "singular_values", "tolerance"):
        assert k in j
    assert j["rank"] == 35 and j["redundant"] == PAPER_REDUNDANT and j["n_configurations"] == 60
    assert j["zero_diagonal_columns"] == PAPER_ZERO
    assert texts[0] == model.identifiability("paper", order="paper-reordered").json


def test_cli_configurations_file(cli: str, tmp_path: Path) -> None:
    P = model.random_grid_poses(12, seed=5)
    csv = tmp_path / "c.csv"
    csv.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n" + "".join(
        f"{float(a)!r},{float(b)!r},{float(c)!r},{float(np.degrees(d))!r},{float(np.degrees(e))!r}\n"
        for a, b, c, d, e in P))
    out = tmp_path / "o.json"
    r = run([cli, "identifiability", "--configurations", str(csv), "--model", "joint-axes", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert j["n_configurations"] == 12 and j["rank"] == 30 and j["model"] == "joint-axes"


@pytest.mark.parametrize("args,fragment", [
    (["--order", "b1y,bogus"], "unknown column name 'bogus'"),
    (["--scaling", "weird"], "weird"),
    (["--n", "0"], "n:"),
])
def test_cli_bad_input(cli: str, tmp_path: Path, args: list[str], fragment: str) -> None:
    out = tmp_path / "o.json"
    r = run([cli, "identifiability", *args, "-o", str(out)])
    assert r.returncode == 2
    assert fragment in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("content,fragment", [
    ("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,oops,0,0\n", ":3: column z_mm"),
    ("x_mm,y_mm,z_mm,alpha_deg\n0,550,500,0\n", "beta_deg"),
])
def test_cli_malformed_configurations(cli: str, tmp_path: Path, content: str, fragment: str) -> None:
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    r = run([cli, "identifiability", "--configurations", str(csv)])
    assert r.returncode == 2
    assert fragment in r.stderr and "bad.csv" in r.stderr
    assert csv.read_text() == content


def test_cli_validate_model(cli: str, tmp_path: Path) -> None:
    out = tmp_path / "vm"
    r = run([cli, "validate-model", "--model", "paper", "--seed", "1", "--out", str(out)])
    assert r.returncode == 0, r.stderr
    assert "max deviation 0.586 % (position)" in r.stdout
    j = json.loads((out / "validation.json").read_text())
    assert [c["name"] for c in j["cases"]] == ["paper", "paper-exact-J"]
    assert (out / "validation_paper.csv").exists()
    if cli.endswith("pdcal"):
        assert (out / "validation_paper_pose2.png").exists()


def test_mixed_units_with_few_configurations() -> None:
    none = model.identifiability("paper", n=8, seed=1, scaling="none")
    unit = model.identifiability("paper", n=8, seed=1, scaling="unit")
    assert none.rank == 35 and none.svd_rank == 34 and none.pivoted_rank == 34
    assert unit.rank == unit.svd_rank == unit.pivoted_rank == 35
