"""The second compensation stage on a described mechanism (docs/mechanisms.md, "The second stage
on a description"): second-stage --mechanism M in both CLIs gives the same file, Python's
DescribedMechanism.second_stage the same numbers; a geometric machine gets no stage; bad input
exits 2 naming the file and key."""
from __future__ import annotations

import json
from pathlib import Path

import pdcal
from conftest import cli_path, run

LEGS = {
    "actuators": {
        f"leg{i + 1}_mm": {"scale_ppm": 300 - 80 * i, "amplitude": 0.012, "period": 150 + 10 * i,
                           "phase_deg": 40 * i, "backlash": 0.025}
        for i in range(6)
    }
}


def _campaign(cli: str, d: Path, nongeometric: Path | None) -> tuple[str, str]:
    meas, cal = str(d / "meas.csv"), str(d / "cal.json")
    extra = ["--nongeometric", str(nongeometric)] if nongeometric else []
    r = run([cli, "simulate", "--mechanism", "hexapod", "--n-identify", "100", "--n-verify", "0", "--repeats", "1",
             "--noise", "none" if nongeometric else "point", "--error-set", "classic", "--seed", "4", "-o", meas, *extra])
    assert r.returncode == 0, r.stderr
    r = run([cli, "identify", "--mechanism", "hexapod", "--error-set", "classic", meas, "-o", cal])
    assert r.returncode == 0, r.stderr
    return meas, cal


def test_both_clis_and_python_give_the_same_stage(tmp_path: Path) -> None:
    ng = tmp_path / "legs.json"
    ng.write_text(json.dumps(LEGS))
    texts = []
    for name in ("pdcal", "pdcal_cpp"):
        d = tmp_path / name
        d.mkdir()
        meas, cal = _campaign(cli_path(name), d, ng)
        out = str(d / "cal2.json")
        r = run([cli_path(name), "second-stage", "--mechanism", "hexapod", meas, "--calibration", cal, "-o", out])
        assert r.returncode == 0, r.stderr
        assert "<- chosen" in r.stdout and "(with its second_stage)" in r.stdout
        texts.append(Path(out).read_text())
    assert texts[0] == texts[1]
    stage = json.loads(texts[0])["second_stage"]
    assert [t["actuator"] for t in stage["tables"]] == [f"leg{i}_mm" for i in range(1, 7)]
    assert abs(stage["tables"][0]["backlash"] - 0.025) < 0.005
    w = stage["fit"]["weighted_rms_mm"]
    assert w["after_both"] < 0.3 * w["geometric"]
    m = pdcal.DescribedMechanism.from_file("hexapod")
    d = tmp_path / "pdcal"
    f = m.second_stage(str(d / "meas.csv"), str(d / "cal.json"))
    assert f["calibration"] == texts[0]
    assert f["n_configurations"] == 100 and len(f["tables"]) == 6
    assert f["rms_after_mm"] < 0.3 * f["rms_before_mm"]
    # compensation applies it: the commands differ from the geometric calibration's
    targets = tmp_path / "targets.csv"
    targets.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n10,-5,790,1,0,-1\n-20,15,810,0,2,1\n")
    outs = []
    for cal in (d / "cal.json", d / "cal2.json"):
        o = tmp_path / (cal.stem + "_cmd.csv")
        r = run([cli_path("pdcal_cpp"), "compensate", "--mechanism", "hexapod", "--calibration", str(cal), "--targets", str(targets),
                 "-o", str(o)])
        assert r.returncode == 0, r.stderr
        outs.append([float(v) for v in o.read_text().splitlines()[1].split(",")[6:]])
    assert max(abs(a - b) for a, b in zip(*outs)) > 0.005


def test_a_geometric_machine_gets_no_stage_and_bad_input_names_the_key(tmp_path: Path) -> None:
    cli = cli_path("pdcal_cpp")
    meas, cal = _campaign(cli, tmp_path, None)
    out = tmp_path / "cal2.json"
    r = run([cli, "second-stage", "--mechanism", "hexapod", meas, "--calibration", cal, "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert "no terms chosen" in r.stdout
    assert "second_stage" not in json.loads(out.read_text())
    assert json.loads(out.read_text())["errors"] == json.loads(Path(cal).read_text())["errors"]
    bad = json.loads(Path(cal).read_text())
    bad["second_stage"] = {"tables": [{"actuator": "leg1_mm", "position": [0, -1], "error": [0, 0]}]}
    badf = tmp_path / "bad.json"
    badf.write_text(json.dumps(bad))
    r = run([cli, "second-stage", "--mechanism", "hexapod", meas, "--calibration", str(badf), "-o", str(tmp_path / "x.json")])
    assert r.returncode == 2
    assert f"{badf}: key 'second_stage.tables[0].position': the nodes must be strictly increasing" in r.stderr
    assert not (tmp_path / "x.json").exists()
    ng = tmp_path / "ng.json"
    ng.write_text('{"actuators": {"leg7_mm": {"backlash": 0.01}}}')
    r = run([cli, "simulate", "--mechanism", "hexapod", "--nongeometric", str(ng), "-o", str(tmp_path / "m.csv")])
    assert r.returncode == 2
    assert f"{ng}: key 'actuators.leg7_mm': not one of hexapod's actuators" in r.stderr
