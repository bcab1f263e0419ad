"""`pdcal demo --mechanism hexapod`: the whole campaign on a description (plan, simulate, identify,
compensate on the simulated machine, report), its numbers and files."""
from __future__ import annotations

import json

from conftest import cli_path, run


def test_demo_on_the_hexapod(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "demo"
    r = run([cli_path("pdcal"), "demo", "--mechanism", "hexapod", "--out", str(out)])
    assert r.returncode == 0, r.stderr
    assert "after: bundle + compensation" in r.stdout
    for f in ("plan.csv", "plan.json", "measurements.csv", "truth.json", "calibration.json", "report.html",
              "errors.png", "compensation.png", "demo_summary.json"):
        assert (out / f).is_file(), f
    s = json.loads((out / "demo_summary.json").read_text())
    before, after = s["rows"][0][1], s["rows"][1][1]
    assert before > 0.2 and after < 0.03 * before  # the verify set on the simulated machine, mm
    assert after < 3 * s["predicted_mm"]
    cal = json.loads((out / "calibration.json").read_text())
    assert cal["mechanism"]["name"] == "hexapod" and cal["error_set"] == "classic"
    # the calibration is refused by another description, naming both
    t = tmp_path / "t.csv"
    t.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n434,109,452,0,0,-90\n")
    r = run([cli_path("pdcal_cpp"), "compensate", "--mechanism", "ur5", "--calibration", str(out / "calibration.json"),
             "--targets", str(t), "-o", str(tmp_path / "o.csv")])
    assert r.returncode == 2 and "hexapod" in r.stderr and "ur5_robot" in r.stderr, r.stderr
    assert not (tmp_path / "o.csv").exists()
