from __future__ import annotations

import csv
import json
import threading
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import _core, planning
from pdcal.cli import main as pdcal_main
from conftest import cli_path, run

PAPER_REDUNDANT = {"b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"}


def _ot(H: np.ndarray) -> float:
    s = np.linalg.svd(H, compute_uv=False)
    s = s[s > 1e-10 * s[0]]
    return float(s[0] / s[-1])


def _write_poses(path: Path, poses: np.ndarray) -> None:
    lines = ["x_mm,y_mm,z_mm,alpha_deg,beta_deg"]
    for r in poses:
        lines.append(",".join(repr(float(v)) for v in [r[0], r[1], r[2], np.degrees(r[3]), np.degrees(r[4])]))
    path.write_text("\n".join(lines) + "\n")


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


@lru_cache(maxsize=None)
def _plan_3000() -> planning.Plan:
    cand = _core.random_grid_poses(pdcal.Mechanism(), 3000, 21)
    return planning.plan(20, candidates=cand, show_progress=False)


def test_lazy_o1_search_matches_the_exact_search_on_real_blocks() -> None:
    """The default (lazy) O1 search against PlanOptions.exact_search on 2,000 real grid candidates."""
    cand = _core.random_grid_poses(pdcal.Mechanism(), 2000, 9)
    blocks = planning.stacked_jacobian(cand, _plan_3000().column_keys)
    o = _core.PlanOptions()
    o.n, o.index, o.method = 30, _core.ObservabilityIndex.O1, _core.PlanMethod.SFFS
    assert o.exact_search is False
    fast = _core.plan_configurations(blocks, o)
    o.exact_search = True
    exact = _core.plan_configurations(blocks, o)
    assert fast.selected == exact.selected
    assert fast.index_value == exact.index_value
    assert [c.deleted for c in fast.cycles] == [c.deleted for c in exact.cycles]
    assert fast.exact_evaluations < exact.exact_evaluations


def test_plan_index_equals_full_svd_of_the_stacked_identification_matrix() -> None:
    p = _plan_3000()
    assert len(p.column_keys) == 35
    assert set(p.redundant) == PAPER_REDUNDANT
    assert p.n == 20 and p.rank == 35 and p.n_candidates == 3000
    H = planning.stacked_jacobian(p.poses, p.column_keys)
    assert H.shape == (120, 35)
    assert p.value == pytest.approx(_ot(H), rel=1e-9)
    # selection order and run order describe the same set
    np.testing.assert_array_equal(np.sort(p.candidate), np.sort(p.selected))
    np.testing.assert_array_equal(p.candidate, p.selected[p.run_order])
    np.testing.assert_allclose(p.selection_poses()[p.run_order], p.poses)
    assert p.travel_run_order_mm <= p.travel_selection_order_mm
    # the nominal IK of the poses
    ik = pdcal.ik(p.poses)
    np.testing.assert_allclose(ik.q, p.q, atol=1e-9)
    h = p.history
    assert h[-1]["set_size"] == 20 and all(np.isfinite(c["index_after_add"]) for c in h)


def test_planned_set_beats_random_sets_on_ot() -> None:
    p = _plan_3000()
    mech = pdcal.Mechanism()
    rnd = [_ot(planning.stacked_jacobian(_core.random_grid_poses(mech, 20, s), p.column_keys)) for s in range(30, 40)]
    assert p.value * 5 < min(rnd), (p.value, min(rnd))


def test_fast_search_matches_naive_on_real_blocks() -> None:
    cand = _core.random_grid_poses(pdcal.Mechanism(), 300, 8)
    blocks = planning.stacked_jacobian(cand, _plan_3000().column_keys)
    assert blocks.flags["C_CONTIGUOUS"]
    calls: list[tuple[int, int, float, str]] = []
    ident: set[int] = set()

    def cb(cycle: int, size: int, value: float, action: str) -> None:
        calls.append((cycle, size, value, action))
        ident.add(threading.get_ident())

    o = _core.PlanOptions()
    o.n, o.index, o.method = 10, _core.ObservabilityIndex.OT, _core.PlanMethod.SFFS
    fast = _core.plan_configurations(blocks, o, progress=cb)
    naive = _core.plan_configurations(blocks, o, naive=True)
    assert fast.selected == naive.selected
    assert fast.index_value == pytest.approx(naive.index_value, rel=1e-9)
    assert fast.pruned > 0
    # progress on the calling thread, ending at the final set
    assert ident == {threading.get_ident()}
    assert calls[-1][1] == 10 and calls[-1][2] == pytest.approx(fast.index_value, rel=1e-9)
    s = _core.set_observability(blocks, fast.selected, _core.ObservabilityIndex.OT)
    assert s.rank == 35 and s.value == pytest.approx(fast.index_value, rel=1e-12)


def test_both_clis_write_the_same_plan_and_its_commands_are_the_nominal_ik(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 400, 6))
    outs = {}
    for name in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"plan_{name}.csv"
        r = run([cli_path(name), "plan", "-n", "10", "--candidates", str(cand), "-o", str(out)])
        assert r.returncode == 0, r.stderr
        outs[name] = out
    assert outs["pdcal"].read_text() == outs["pdcal_cpp"].read_text()
    cols, data = _read_csv(outs["pdcal"])
    assert cols == ["step", "selection_order", "candidate", "x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg",
                    "gamma_deg", "g1_mm", "g2_mm", "g3_mm", "g4_mm", "g5_mm"]
    assert data.shape == (10, 14)
    np.testing.assert_array_equal(data[:, 0], np.arange(1, 11))
    assert sorted(data[:, 1]) == list(range(1, 11))
    ik_out = tmp_path / "ik.csv"
    r = run([cli_path("pdcal"), "ik", "--poses", str(outs["pdcal"]), "-o", str(ik_out)])
    assert r.returncode == 0, r.stderr
    icols, idata = _read_csv(ik_out)
    g = [cols.index(f"g{i}_mm") for i in range(1, 6)]
    gi = [icols.index(f"g{i}_mm") for i in range(1, 6)]
    np.testing.assert_allclose(idata[:, gi], data[:, g], atol=1e-9)
    js = json.loads((tmp_path / "plan_pdcal.json").read_text())
    assert js["index"] == "OT" and js["n"] == 10 and js["n_candidates"] == 400
    assert js["scaling"]["kind"] == "none" and len(js["scaling"]["column_scales"]) == 35
    assert js["history"][-1]["set_size"] == 10
    assert set(js["timings"]) >= {"jacobians_s", "search_s", "total_s"}
    # the plan is a study/simulate input
    from pdcal.campaign import read_targets
    np.testing.assert_allclose(read_targets(outs["pdcal"])[:, :3], data[:, 3:6])


def test_plots(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 300, 7))
    out = tmp_path / "plan.csv"
    assert pdcal_main(["plan", "-n", "8", "--index", "o1", "--method", "greedy", "--scaling", "expected",
                       "--candidates", str(cand), "-o", str(out), "--plots", str(tmp_path / "plots")]) == 0
    for name in ("plan_history.png", "plan_configurations.png"):
        f = tmp_path / "plots" / name
        assert f.exists() and f.stat().st_size > 5000
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    js = json.loads(out.with_suffix(".json").read_text())
    assert js["index"] == "O1" and js["method"] == "Greedy" and js["scaling"]["kind"] == "expected"
    assert js["scaling"]["column_scales"]["g1_mm"] == pytest.approx(0.2)
    assert js["scaling"]["column_scales"]["phi1_deg"] == pytest.approx(np.radians(0.02))


@pytest.mark.parametrize("args,needle", [
    (["--index", "O7"], "O7"),
    (["--method", "annealing"], "annealing"),
    (["-n", "99"], "99"),
    (["--scaling", "loud"], "loud"),
])
def test_bad_input_exits_2_naming_it(tmp_path: Path, cli: str, args: list[str], needle: str) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 40, 3))
    out = tmp_path / "plan.csv"
    n = [] if "-n" in args else ["-n", "5"]
    r = run([cli, "plan"] + n + ["--candidates", str(cand), "-o", str(out)] + args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert not out.exists()


def test_malformed_candidates_exit_2(tmp_path: Path, cli: str) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,oops,0,0\n")
    r = run([cli, "plan", "-n", "1", "--candidates", str(bad), "-o", str(tmp_path / "p.csv")])
    assert r.returncode == 2 and "bad.csv" in r.stderr, r.stderr
    with pytest.raises(pdcal.PdcalError, match="larger than the number of candidates"):
        planning.plan(5, candidates=np.zeros((3, 5)) + pdcal.Mechanism().home(), show_progress=False)


def test_random_baseline_is_seeded_and_the_same_in_both_clis(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 500, 2))
    texts = []
    for name in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"r_{name}.csv"
        r = run([cli_path(name), "plan", "-n", "30", "--method", "random", "--seed", "3", "--candidates", str(cand),
                 "-o", str(out)])
        assert r.returncode == 0, r.stderr
        texts.append(out.read_text())
    assert texts[0] == texts[1]
    js = json.loads((tmp_path / "r_pdcal.json").read_text())
    assert js["method"] == "Random" and js["history"] == []
    p = planning.plan(30, candidates=cand, show_progress=False)
    assert p.value * 2.5 < js["value"]
    other = planning.plan(30, method="random", seed=4, candidates=cand, show_progress=False)
    assert sorted(other.selected) != sorted(js["selected"])
    with pytest.raises(pdcal.PdcalError, match="random"):  # a plan baseline, not a search method
        _core.PlanMethod.parse("random")


def test_study_comparison_averages_the_runs_per_arm(tmp_path: Path) -> None:
    head = "run,seed,noise,method,compensation,set,after_mean_position_mm,after_mean_orientation_deg," \
           "after_max_position_mm,after_max_orientation_deg\n"
    for arm, vals in (("a", (0.01, 0.03)), ("b", (0.02, 0.02))):
        d = tmp_path / arm
        d.mkdir()
        lines = [head]
        for i, v in enumerate(vals):
            lines.append(f"{i},{i + 1},point,linear,model,verify,{v},{2 * v},{3 * v},{4 * v}\n")
            lines.append(f"{i},{i + 1},point,linear,model,identify,9,9,9,9\n")
            lines.append(f"{i},{i + 1},point,linear,paper,verify,9,9,9,9\n")
        (d / "study_runs.csv").write_text("".join(lines))
    rows, md = planning.study_comparison({"planned": [tmp_path / "a"], "random": [tmp_path / "b"]})
    assert [(r["arm"], r["runs"]) for r in rows] == [("planned", 2), ("random", 2)]
    assert rows[0]["after_mean_position_mm"] == pytest.approx(0.02)
    assert rows[0]["after_mean_position_mm_sd"] == pytest.approx(np.std([0.01, 0.03], ddof=1))
    assert rows[1]["after_mean_orientation_deg"] == pytest.approx(0.04)
    assert "| point | linear | 0.0200 ± 0.0141 mm / 0.0400 ± 0.0283 deg | 0.0200 ± 0.0000 mm" in md
    with pytest.raises(pdcal.PdcalError):
        planning.study_comparison({"x": [tmp_path / "nonexistent"]})


def test_i_index_equals_brute_force_trace() -> None:
    rng = np.random.default_rng(3)
    blocks = np.ascontiguousarray(rng.normal(size=(6 * 50, 12)) * np.exp(rng.uniform(np.log(0.05), 0, 12)))
    F = np.zeros((12, 6))
    F[:9] = rng.normal(size=(9, 6))
    W = F @ F.T
    for s in ([0, 1, 2], [4, 8, 15, 16, 23, 42], list(range(0, 50, 5))):
        H = np.vstack([blocks[6 * c:6 * c + 6] for c in s])
        want = float(np.trace(W @ np.linalg.inv(H.T @ H)))
        assert _core.i_index(blocks, W, s) == pytest.approx(want, rel=1e-9)
    o = _core.PlanOptions()
    o.n, o.index, o.method, o.weight = 8, _core.ObservabilityIndex.I, _core.PlanMethod.Greedy, W
    fast = _core.plan_configurations(blocks, o)
    assert fast.selected == _core.plan_configurations(blocks, o, naive=True).selected
    assert fast.index_value == pytest.approx(_core.i_index(blocks, W, fast.selected), rel=1e-12)


def test_both_clis_print_the_predicted_error_and_write_it_with_the_certificate(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 400, 6))
    line = "predicted mean error after calibration: "
    got = {}
    for name in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"plan_{name}.csv"
        r = run([cli_path(name), "plan", "-n", "12", "--index", "I", "--candidates", str(cand), "-o", str(out)])
        assert r.returncode == 0, r.stderr
        text = [s for s in r.stdout.splitlines() if line in s]
        assert len(text) == 1, r.stdout
        mm, deg = text[0].split(line)[1].split(" (")[0].split(" / ")
        assert mm.endswith(" mm") and deg.endswith(" deg")
        js = json.loads(out.with_suffix(".json").read_text())
        pe = js["predicted_error"]
        assert pe["position_mm"] == pytest.approx(float(mm[:-3]), abs=6e-5)
        assert pe["orientation_deg"] == pytest.approx(float(deg[:-4]), abs=6e-5)
        assert pe["lever_mm"] == 100 and pe["repeats"] == 3 and pe["unknowns"][:1] == ["tracker_rx"]
        assert js["index"] == "I" and js["value"] > 0
        c = js["certificate"]
        assert c["criterion"] == "I" and 0 < c["efficiency_lower"] <= c["efficiency"] <= 1 + 1e-9
        assert c["best_index"] <= js["value"] * (1 + 1e-9)
        assert "I-efficiency" in r.stdout
        got[name] = out.read_text()
    assert got["pdcal"] == got["pdcal_cpp"]
    # the lever weights orientation into the index, not into the position prediction
    out = tmp_path / "lever.csv"
    r = run([cli_path("pdcal_cpp"), "plan", "-n", "12", "--index", "I", "--lever-mm", "0", "--no-certificate",
             "--candidates", str(cand), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    js = json.loads(out.with_suffix(".json").read_text())
    assert js["certificate"] is None
    assert js["value"] == pytest.approx(js["predicted_error"]["position_mm"] ** 2, rel=1e-9)


def test_target_error_picks_the_smallest_n_that_reaches_it(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 300, 8))
    out = tmp_path / "t.csv"
    r = run([cli_path("pdcal_cpp"), "plan", "--index", "I", "--method", "greedy", "--target-error", "0.006",
             "--candidates", str(cand), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    js = json.loads(out.with_suffix(".json").read_text())
    n = js["target_error"]["n"]
    assert js["n"] == n and js["predicted_error"]["position_mm"] <= 0.006
    assert 1 <= js["target_error"]["n_min"] <= n
    # the greedy set of n - 1 does not reach it
    r = run([cli_path("pdcal_cpp"), "plan", "--index", "I", "--method", "greedy", "-n", str(n - 1),
             "--no-certificate", "--candidates", str(cand), "-o", str(tmp_path / "m.csv")])
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "m.json").read_text())["predicted_error"]["position_mm"] > 0.006
    r = run([cli_path("pdcal_cpp"), "plan", "--index", "O1", "--target-error", "0.006", "--candidates", str(cand),
             "-o", str(tmp_path / "bad.csv")])
    assert r.returncode == 2 and "target-error" in r.stderr


# ---- below full rank (issue 25) ---------------------------------------------------------------

def _needed(stderr: str) -> int:
    """The n the message says is needed."""
    tail = stderr.split("at least ")[1]
    return int(tail.split(" ")[0])


@pytest.mark.parametrize("index", ["OT", "O1", "O2", "O3", "O4", "O5", "I"])
def test_every_index_below_full_rank_says_why_and_how_many(tmp_path: Path, cli: str, index: str) -> None:
    """n = 5 cannot determine the unknowns of any index: exit 2 with the equations, the
    unknowns and the n needed (nothing written); that n plans at full rank, with the
    certificate for O1 and I."""
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 300, 12))
    out = tmp_path / "plan.csv"
    r = run([cli, "plan", "-n", "5", "--index", index, "--candidates", str(cand), "-o", str(out)])
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr and "relaxation" not in r.stderr, r.stderr
    assert "n: 5 configurations give 5 x 6 = 30 equations, which determine only" in lines[0], lines[0]
    assert ("plus the 6 of the tracker pose" if index == "I" else f"(the {index} index's columns)") in lines[0]
    assert not out.exists() and not out.with_suffix(".json").exists()
    need = _needed(lines[0])
    assert 6 <= need <= 12, lines[0]
    r = run([cli, "plan", "-n", str(need), "--index", index, "--method", "greedy", "--candidates", str(cand),
             "-o", str(out)])
    assert r.returncode == 0, r.stderr
    js = json.loads(out.with_suffix(".json").read_text())
    p = len(js["predicted_error"]["unknowns"]) if index == "I" else len(js["identifiable"])
    assert js["rank"] == p and js["n"] == need
    assert js["predicted_error"]["position_mm"] > 0
    assert (js["certificate"] is not None) == (index in ("O1", "I"))
    # one fewer than needed: the greedy set is below full rank, and the search too
    r = run([cli, "plan", "-n", str(need - 1), "--index", index, "--method", "greedy", "--candidates", str(cand),
             "-o", str(out)])
    assert r.returncode == 2 and f"at least {need} configurations" in r.stderr, r.stderr


def test_below_full_rank_from_the_api_and_degenerate_candidates(tmp_path: Path) -> None:
    cand = _core.random_grid_poses(pdcal.Mechanism(), 300, 12)
    with pytest.raises(pdcal.PdcalError, match=r"n: 5 configurations give 5 x 6 = 30 equations.*at least \d+"):
        planning.plan(5, index="I", candidates=cand, show_progress=False)
    # three distinct configurations, each four times: no set of them determines the errors
    few = np.repeat(cand[:3], 4, axis=0)
    with pytest.raises(pdcal.PdcalError, match="together do not determine them"):
        planning.plan(10, index="O1", candidates=few, show_progress=False)
    with pytest.raises(pdcal.PdcalError, match="together do not determine them"):
        planning.plan(10, method="random", candidates=few, show_progress=False)


def test_target_error_never_stops_below_full_rank(tmp_path: Path, cli: str) -> None:
    """A target any full-rank design reaches: n is the first full-rank n of the search, and
    the lower bound n_min is at least the count of equations (6 per configuration)."""
    cand = tmp_path / "cand.csv"
    _write_poses(cand, _core.random_grid_poses(pdcal.Mechanism(), 300, 12))
    out = tmp_path / "t.csv"
    r = run([cli, "plan", "-n", "5", "--index", "I", "--target-error", "5", "--candidates", str(cand), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    js = json.loads(out.with_suffix(".json").read_text())
    p = len(js["predicted_error"]["unknowns"])
    assert js["rank"] == p and js["predicted_error"]["position_mm"] <= 5
    assert -(-p // 6) <= js["target_error"]["n_min"] <= js["n"]
    assert "no design of fewer than" in r.stdout
