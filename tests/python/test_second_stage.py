"""Non-geometric errors and the second stage from Python and both CLIs (issue 12): the effects
file's errors, the simulation's approach directions, the fit, the report, the LinuxCNC joint
compensation files and the study."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import _core, campaign, linuxcnc, report, second_stage
from conftest import ROOT, cli_path, run


@pytest.fixture(scope="module")
def staged(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A campaign of the preset machine on a maximin plan, its geometric calibration and the
    second stage (pdcal_cpp)."""
    d = tmp_path_factory.mktemp("staged")
    cpp = cli_path("pdcal_cpp")
    for cmd in (["plan", "--method", "maximin", "-n", "60", "--both-directions", "-o", str(d / "plan.csv")],
                ["simulate", "--identify", str(d / "plan.csv"), "--n-verify", "10", "--seed", "3", "--nongeometric",
                 "paper-experiment", "-o", str(d / "m.csv"), "--truth", str(d / "truth.json")],
                ["identify", str(d / "m.csv"), "-o", str(d / "cal1.json")],
                ["second-stage", str(d / "m.csv"), "--calibration", str(d / "cal1.json"), "-o", str(d / "cal2.json")]):
        r = run([cpp] + cmd)
        assert r.returncode == 0, r.stderr
    return {"dir": d, "plan": d / "plan.csv", "meas": d / "m.csv", "cal1": d / "cal1.json", "cal2": d / "cal2.json",
            "truth": d / "truth.json"}


def test_nongeometric_files_and_presets(tmp_path: Path) -> None:
    assert "paper-experiment" in second_stage.PRESETS
    p = second_stage.nongeometric("paper-experiment")
    assert set(p.effects) == set(second_stage.EFFECTS)
    shipped = json.loads((ROOT / "data" / "nongeometric" / "paper-experiment.json").read_text())
    assert shipped == json.loads(_core.nongeometric_preset_json("paper-experiment"))
    bad = tmp_path / "ng.json"
    bad.write_text(json.dumps({"format": "pdcal-nongeometric", "version": 1, "thermal": {"rise": 2}}))
    with pytest.raises(pdcal.PdcalError, match=r"ng\.json: key 'thermal\.rise': unknown key"):
        second_stage.nongeometric(bad)
    assert second_stage.nongeometric(None).effects == []
    assert p.only("backlash").effects == ["backlash"]
    with pytest.raises(pdcal.PdcalError, match="not an effect"):
        _core.NonGeometric().only("gravity")


def test_simulate_with_effects_records_the_approach() -> None:
    plan = second_stage.space_filling_plan(20)
    a = campaign.simulate(plan.poses, n_verify=4, seed=2, nongeometric="paper-experiment",
                          identify_approach=plan.approach)
    b = campaign.simulate(plan.poses, n_verify=4, seed=2, nongeometric="paper-experiment",
                          identify_approach=plan.approach)
    g = campaign.simulate(plan.poses, n_verify=4, seed=2)
    assert a.measurements_csv == b.measurements_csv  # deterministic for a seed
    assert "approach_g1" in a.measurements_csv and "approach_g1" not in g.measurements_csv
    ap = np.asarray(a.core.approach)
    np.testing.assert_array_equal(ap[:40:2], 1)
    np.testing.assert_array_equal(ap[1:40:2], -1)
    scale = second_stage.nongeometric("paper-experiment").geometric_error_scale
    np.testing.assert_allclose(a.errors, pdcal.random_errors(2) * scale)
    assert np.all(np.diff(a.core.time_s) >= 0)
    # one clock: the preset's 1.5 min per configuration is the campaign's unless it sets its own
    np.testing.assert_allclose(a.core.time_s, 90.0 * np.arange(len(a.core.time_s)))
    assert "time_s" in a.measurements_csv.splitlines()[0] and "time_s" not in g.measurements_csv.splitlines()[0]
    own = campaign.simulate(plan.poses, n_verify=4, seed=2, nongeometric="paper-experiment",
                            identify_approach=plan.approach, seconds_per_config=300)
    np.testing.assert_allclose(own.core.time_s, 300.0 * np.arange(len(own.core.time_s)))
    assert np.abs(own.tool - a.tool).max() > 1e-6  # the rails grew faster
    # every effect moves the tool, by less than a millimetre
    d = np.linalg.norm(a.tool[:, :3] - campaign.simulate(plan.poses, n_verify=4, seed=2, errors=a.errors).tool[:, :3],
                       axis=1)
    assert 1e-3 < d.mean() < 1.0


def test_fit_report_and_compensation(staged: dict[str, Path], tmp_path: Path) -> None:
    f = second_stage.fit(staged["cal1"], staged["meas"])
    assert not f.stage.empty()
    assert f.rms_after < 0.7 * f.rms_before
    chosen = [c for c in f.candidates if c.chosen]
    assert {c.form for c in chosen} == {"tables", "field"}
    cal2 = pdcal.load_calibration(staged["cal2"])
    assert json.loads(staged["cal2"].read_text())["version"] == 2
    assert not cal2.native.second_stage.empty()
    # the Python API applies it as the engine does
    T = np.array([[0.0, 550.0, 560.0, 0.01, -0.02], [40.0, 600.0, 520.0, -0.03, 0.02]])
    q1 = campaign.compensate(T, staged["cal1"]).q
    q2 = campaign.compensate(T, staged["cal2"]).q
    assert 1e-4 < np.abs(q1 - q2).max() < 2.0
    html = report.build_report(staged["cal2"], tmp_path / "rep").read_text()
    assert "Second stage: cross-validation" in html
    assert (tmp_path / "rep" / "second_stage_field.png").exists() or (tmp_path / "rep" / "second_stage_tables.png").exists()
    html1 = report.build_report(staged["cal1"], tmp_path / "rep1").read_text()
    assert "Second stage" not in html1


def test_linuxcnc_joint_comp_files(staged: dict[str, Path], tmp_path: Path) -> None:
    stage = _core.read_calibration(str(staged["cal2"])).second_stage
    if not stage.has_tables():
        pytest.skip("the fitted stage of this campaign has no tables")
    cfg = linuxcnc.write_config(tmp_path / "lcnc", staged["cal2"], joint_comp=True)
    ini = cfg.ini.read_text()
    assert "tables=0" in ini and "COMP_FILE = g1.comp" in ini and "COMP_FILE_TYPE = 1" in ini
    for j in range(5):
        rows = [list(map(float, line.split())) for line in (tmp_path / "lcnc" / f"g{j + 1}.comp").read_text().splitlines()
                if not line.startswith("#")]
        assert len(rows) >= 2
        for q, fwd, rev in rows:
            assert rev - fwd == pytest.approx(stage.tables[j].backlash_mm, abs=1e-12)
            assert (fwd + rev) / 2 == pytest.approx(stage.tables[j].error(q, 0), abs=1e-12)
    with pytest.raises(pdcal.PdcalError, match="has no actuator error tables"):
        linuxcnc.write_config(tmp_path / "lcnc1", staged["cal1"], joint_comp=True)


def test_second_stage_command_in_both_clis(staged: dict[str, Path], tmp_path: Path) -> None:
    for exe in ("pdcal", "pdcal_cpp"):
        out = tmp_path / f"{exe}.json"
        r = run([cli_path(exe), "second-stage", str(staged["meas"]), "--calibration", str(staged["cal1"]), "-o", str(out)])
        assert r.returncode == 0, r.stderr
        assert "<- chosen" in r.stdout
        assert out.read_text() == staged["cal2"].read_text()
        r = run([cli_path(exe), "second-stage", str(staged["meas"]), "--calibration", str(tmp_path / "none.json"),
                 "-o", str(out)])
        assert r.returncode == 2 and "none.json" in r.stderr


def test_study_geometric_machine_changes_nothing_and_backlash_is_taken() -> None:
    r = second_stage.study(2, cases=["geometric", "backlash"], n_configs=40, n_verify=10, show_progress=False)
    geo, bl = r.summary
    assert geo["case"] == "geometric" and geo["stage_empty_runs"] >= 1
    assert geo["both_position_mm"] == pytest.approx(geo["geometric_position_mm"], abs=0.002)
    assert bl["tables_position_mm"] < 0.5 * bl["geometric_baseline_position_mm"]
    table = second_stage.format_table(r.summary)
    assert table.count("\n") == 4 and "| backlash |" in table


def test_study_cli(tmp_path: Path) -> None:
    r = run([cli_path("pdcal"), "study", "--second-stage", "--runs", "1", "--cases", "geometric,gravity", "--n-configs",
             "30", "--n-verify", "5", "--out", str(tmp_path / "st")])
    assert r.returncode == 0, r.stderr
    assert "| gravity |" in r.stdout
    s = json.loads((tmp_path / "st" / "second_stage_summary.json").read_text())
    assert [c["case"] for c in s["summary"]] == ["geometric", "gravity"]
    r = run([cli_path("pdcal"), "study", "--second-stage", "--runs", "1", "--cases", "wind"])
    assert r.returncode == 2 and "wind" in r.stderr


def test_preset_resembles_the_paper_and_both_stages_take_two_thirds() -> None:
    """The preset as tuned (docs/nongeometric.md; 20 seeds in the README): over seeds 1..3 the
    geometric calibration leaves about the paper's 0.263 mm / 0.176 deg, and both stages at most
    a third of it, in position and in orientation."""
    r = second_stage.study(3, cases=["all"], show_progress=False)
    (s,) = r.summary
    assert s["runs"] == 3 and s["failed_runs"] == 0
    assert 0.2 < s["geometric_baseline_position_mm"] < 0.35
    assert 0.12 < s["geometric_baseline_orientation_deg"] < 0.22
    assert 2.0 < s["before_position_mm"] < 3.5 and 0.7 < s["before_orientation_deg"] < 1.5
    assert s["both_position_mm"] < s["geometric_baseline_position_mm"] / 3
    assert s["both_orientation_deg"] < s["geometric_baseline_orientation_deg"] / 3
