from __future__ import annotations

import html
import json
import os
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pdcal
from pdcal import measurement, report
from pdcal.demo import run_demo
from conftest import DATA, cli_path, run

@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # The campaign's tracker is isotropic (15 um): the default estimate says the datasheet is off.
    with pytest.warns(RuntimeWarning, match="differs from its datasheet by more than 1.5x"):
        cal = pdcal.identify(DATA / "measurements.csv", method="bundle")
    p = tmp_path_factory.mktemp("cal") / "cal.json"
    pdcal.save_calibration(cal, p)
    return p

def test_measurement_api() -> None:
    m = measurement.read_measurements(DATA / "measurements.csv")
    assert m.target.shape == (150, 5) and m.points.shape == (150, 9)
    assert m.set.count("identify") == 90
    layout = pdcal.Mechanism().reflectors
    T = measurement.tool_pose_from_reflectors(layout.T.reshape(9))
    np.testing.assert_allclose(T, np.eye(4), atol=1e-12)
    groups = measurement.average_repeats(DATA / "measurements.csv")
    assert len(groups) == 50 and all(g.n_repeats == 3 for g in groups)
    assert max(g.spread_mm for g in groups) < 0.1
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(10, 3)) * 100
    a = np.radians(20)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    reg = measurement.register_points(pts, pts @ R.T + [1, 2, 3])
    np.testing.assert_allclose(reg.T[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(reg.T[:3, 3], [1, 2, 3], atol=1e-10)
    assert reg.rms_mm < 1e-10
    with pytest.raises(ValueError, match="collinear"):
        measurement.register_points(np.outer(np.arange(5.0), [1, 1, 1]), np.outer(np.arange(5.0), [1, 1, 1]))
    with pytest.raises(ValueError, match="nope.csv"):
        measurement.read_measurements("nope.csv")

def test_report_from_calibration(calibration_file: Path, tmp_path: Path) -> None:
    out = report.build_report(calibration_file, tmp_path / "rep", truth=DATA / "truth.json",
                              measurements=DATA / "measurements.csv")
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>")
    images = re.findall(r'src="data:image/png;base64,', text)
    assert len(images) >= 5  # errors, identified errors, residuals, correlation, spectrum
    for name in ("errors_model.png", "identified_errors.png", "residuals.png", "singular_values.png"):
        assert (tmp_path / "rep" / name).stat().st_size > 10000
    cal = pdcal.load_calibration(calibration_file)
    verify_before = np.mean(cal.before.select("verify").position_mm)
    assert f"{verify_before:.4f}" in text
    assert "b1y" in text and "truth" in text

def test_report_cli_python(calibration_file: Path, tmp_path: Path) -> None:
    r = run([cli_path("pdcal"), "report", str(calibration_file), "-o", str(tmp_path / "r")])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "report.html").exists()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "pdcal-calibration", "version": 1}))
    r = run([cli_path("pdcal"), "report", str(bad), "-o", str(tmp_path / "r2")])
    assert r.returncode == 2 and "bad.json" in r.stderr
    assert not (tmp_path / "r2" / "report.html").exists()

def test_demo_small(tmp_path: Path) -> None:
    s = run_demo(tmp_path / "demo", candidates=2000, seed=3)
    rows = {(r[0], r[1]): r[2:] for r in s["rows"]}
    before = rows[("before calibration", "verify")]
    after = rows[("after: bundle + model compensation", "verify")]
    assert before[0] > 0.1  # mm: the machine is off before calibration
    assert after[0] < 0.03 and after[2] < 0.02  # mm, deg (alpha/beta)
    assert after[0] < before[0] / 10
    for f in ("plan.csv", "measurements.csv", "truth.json", "calibration.json", "report.html", "plan_history.png"):
        assert (tmp_path / "demo" / f).exists(), f
    # deterministic for a seed
    s2 = run_demo(tmp_path / "demo2", candidates=2000, seed=3)
    assert s2["rows"] == s["rows"]


def test_report_cli_with_plan(tmp_path: Path) -> None:
    run_demo(tmp_path / "demo", candidates=1000, seed=5)
    d = tmp_path / "demo"
    r = run([cli_path("pdcal"), "report", str(d / "calibration.json"), "--plan", str(d / "plan.csv"),
             "--measurements", str(d / "measurements.csv"), "--truth", str(d / "truth.json"), "-o", str(tmp_path / "r")])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "plan_configurations.png").stat().st_size > 10000
    assert "Fig. 14" in (tmp_path / "r" / "report.html").read_text()
    (d / "plan.json").write_text("{}")
    r = run([cli_path("pdcal"), "report", str(d / "calibration.json"), "--plan", str(d / "plan.csv"), "-o",
             str(tmp_path / "r3")])
    assert r.returncode == 2 and "missing key 'index'" in r.stderr


# ---- the first screen: the summary, in a browser (issue 25) ----------------------------------

def _chromium() -> str:
    import shutil

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "chromium is not installed (scripts/setup.sh installs the Debian package)"
    return exe


def _browser(args: list[str], page: Path, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    """Headless Chromium on a local page (as root it needs --no-sandbox; its own profile)."""
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--user-data-dir={tmp_path / 'chromium-profile'}", "--window-size=1280,900", *args, page.as_uri()]
    env = dict(os.environ, HOME=str(tmp_path))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env)


PROBE = """<script>
const s = document.getElementById("summary").getBoundingClientRect();
const h1 = document.querySelector("h1");
document.body.setAttribute("data-probe", JSON.stringify({top: s.top, bottom: s.bottom, height: window.innerHeight,
  after_title: h1.nextElementSibling.id, first: document.body.firstElementChild.tagName}));
</script>"""


def test_report_opens_with_the_summary_in_a_browser(calibration_file: Path, tmp_path: Path) -> None:
    """Rendered by headless Chromium at 1280 x 900: the summary comes right after the title and
    fits the first screen; it holds the verification set's mean and max errors before and after,
    the predicted accuracy, the points used and rejected and the tracker's noise."""
    out = report.build_report(calibration_file, tmp_path / "rep", measurements=DATA / "measurements.csv")
    cal = pdcal.load_calibration(calibration_file)
    probe = out.with_name("probe.html")
    probe.write_text(out.read_text().replace("</body>", PROBE + "</body>"))
    r = _browser(["--dump-dom"], probe, tmp_path)
    assert r.returncode == 0 and "data-probe" in r.stdout, r.stderr[-2000:]
    got = json.loads(html.unescape(re.search(r'data-probe="([^"]*)"', r.stdout).group(1)))
    assert got["first"] == "H1" and got["after_title"] == "summary", got
    assert 0 < got["top"] < got["bottom"] <= got["height"], got
    # the summary's numbers, as the calibration has them
    section = r.stdout.split('<section id="summary">')[1].split("</section>")[0]
    b, a = cal.stats("before", "verify"), cal.stats("after", "verify")
    pred = cal.predicted_mean.stats("verify")
    for v in (b["mean_position_mm"], a["mean_position_mm"], b["max_position_mm"], a["max_position_mm"],
              pred["mean_position_mm"]):
        assert f"{v:.4f}" in section, v
    for v in (b["mean_alpha_beta_deg"], a["mean_alpha_beta_deg"], pred["mean_alpha_beta_deg"]):
        assert f"{v:.5f}" in section, v
    ob = cal.observations
    assert f"{ob.points_observed - len(cal.outliers)} reflector points used of {ob.points_expected}" in section
    assert f"{len(cal.outliers)} rejected as gross outliers" in section
    assert f"{1000 * cal.rms_point_residual_mm:.1f} um per coordinate" in section
    # and a screenshot of the first screen (looked at by hand; here: drawn, not blank)
    shot = tmp_path / "first-screen.png"
    r = _browser([f"--screenshot={shot}"], out, tmp_path)
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    img = __import__("matplotlib.image", fromlist=["imread"]).imread(shot)
    assert img.shape[:2] == (900, 1280) and float(img[..., :3].std()) > 0.05


def test_report_summary_after_compensation_and_the_fixed_errors_marked(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The demo's report: the summary's after is the measured after compensation; the fixed
    errors of the identified-errors plot carry markers and labels of where their values come from."""
    figs = []
    real_save = report.save

    def keep(fig: Any, path: Any, *a: Any) -> str:
        if Path(path).name == "identified_errors.png":
            figs.append({"legend": [t.get_text() for ax in fig.axes if ax.get_legend()
                                    for t in ax.get_legend().get_texts()],
                         "markers": sorted({ln.get_marker() for ax in fig.axes for ln in ax.get_lines()
                                            if ln.get_label() in report.FIXED_LABELS})})
        return real_save(fig, path, *a)

    monkeypatch.setattr(report, "save", keep)
    run_demo(tmp_path / "demo", candidates=1000, seed=5)
    text = (tmp_path / "demo" / "report.html").read_text()
    section = text.split('<section id="summary">')[1].split("</section>")[0]
    assert "after compensation (measured on the machine)" in section
    cal = pdcal.load_calibration(tmp_path / "demo" / "calibration.json")
    src = cal.fixed_source
    assert {"registration", "nominal"} <= set(src.values())
    assert len(figs) == 1
    for how in set(src.values()):
        assert report.FIXED_SOURCES[how][2] in figs[0]["legend"], (how, figs[0]["legend"])
    assert len(figs[0]["markers"]) == len(set(src.values()))  # one marker per source
    assert "identified (2 sigma)" in figs[0]["legend"]
    assert "fixed: from the registration" in text
