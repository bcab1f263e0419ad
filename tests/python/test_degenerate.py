"""Degenerate campaigns, each with a clear answer: the same configuration everywhere,
collinear configurations, two configurations, coincident or collinear reflectors, a set that
loses identifiability, and a solve that does not converge (written, flagged, warned)."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import campaign
from conftest import DATA, cli_path, run

CPP = cli_path("pdcal_cpp")
DEG = np.pi / 180


def _campaign(poses: np.ndarray) -> campaign.SimulationResult:
    return campaign.simulate(poses, n_verify=3, seed=2, noise="point")


def _identify_fails(poses: np.ndarray, match: str) -> None:
    sim = _campaign(poses)
    for method in ("paper-linear", "linear", "bundle"):
        with pytest.raises(pdcal.PdcalError, match=match):
            pdcal.identify(sim, method=method)


def test_all_configurations_the_same() -> None:
    _identify_fails(np.tile([0.0, 550, 500, 0, 0], (30, 1)), "the base points coincide")


def test_collinear_configurations() -> None:
    X = np.zeros((30, 5))
    X[:, 0] = np.linspace(-45, 45, 30)
    X[:, 1:3] = [550, 500]
    _identify_fails(X, "collinear")


def test_two_configurations() -> None:
    _identify_fails(np.array([[0.0, 550, 500, 0, 0], [50, 560, 520, 3 * DEG, 2 * DEG]]),
                    "at least 3 non-collinear points are needed, got 2")


def test_campaign_that_loses_identifiability() -> None:
    """Planar, level configurations and five configurations: the rank and the errors lost."""
    xs, ys = np.meshgrid(np.arange(6) * 15.0 - 45, 540 + np.arange(3) * 10.0)
    plane = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 500.0), np.zeros((xs.size, 2))])
    _identify_fails(plane, r"rank-deficient identification: the 18 identification configurations give rank \d+ "
                           r"where the model has \d+ .* do not determine .*l1")
    five = np.array([[0, 550, 500, 0, 0], [50, 560, 520, 3, 2], [-40, 545, 560, -2, 4], [20, 530, 480, 5, -3],
                     [-10, 570, 540, -4, -4]], dtype=float)
    five[:, 3:] *= DEG
    _identify_fails(five, "rank-deficient identification: the 5 identification configurations give rank")


@pytest.mark.parametrize("layout, match", [
    ([[0, 0, 0], [50, 0, 0], [100, 0, 0]], "the three reflectors are collinear"),
    ([[0, 0, 0], [0, 0, 0], [100, 0, 0]], "reflectors 1 and 2 coincide"),
])
def test_degenerate_reflectors(layout: list[list[float]], match: str, tmp_path: Path) -> None:
    m = json.loads(pdcal.Mechanism().to_json())
    m["tool"]["reflectors_mm"] = layout
    p = tmp_path / "m.json"
    p.write_text(json.dumps(m))
    with pytest.raises(pdcal.PdcalError, match=match):
        pdcal.Mechanism.from_file(str(p))
    r = run([CPP, "identify", str(DATA / "measurements.csv"), "--mechanism", str(p), "-o", str(tmp_path / "c.json")])
    assert r.returncode == 2 and match in r.stderr
    assert not (tmp_path / "c.json").exists()


def test_coincident_measured_reflectors(tmp_path: Path) -> None:
    """A tracker record with two reflectors at one point fails the triangle check, naming the row."""
    lines = (DATA / "measurements.csv").read_text().splitlines()
    head = lines[0].split(",")
    i1, i2 = head.index("m1x_mm"), head.index("m2x_mm")
    out = [lines[0]]
    for ln in lines[1:]:
        c = ln.split(",")
        c[i2:i2 + 3] = c[i1:i1 + 3]
        out.append(",".join(c))
    p = tmp_path / "m.csv"
    p.write_text("\n".join(out) + "\n")
    with pytest.raises(pdcal.PdcalError, match=r"m.csv:2: reflector triangle of identify config 0 repeat 0 deviates"):
        pdcal.identify(str(p), method="linear")
    # the bundle keeps a bad repeat for its outlier rejection; a configuration with no good one is named
    with pytest.raises(pdcal.PdcalError, match=r"m.csv: identify config 0: every repeat failed the reflector "
                                               r"triangle check .* lines 2, 3, 4"):
        pdcal.identify(str(p))


@pytest.mark.parametrize("method", ["linear", "bundle"])
def test_solve_that_does_not_converge(method: str, tmp_path: Path) -> None:
    """Written with solver.converged = false, and said: a warning line (CLI), a RuntimeWarning (Python)."""
    out = tmp_path / "cal.json"
    # sim-A's tracker is isotropic: with its true noise model the one warning is the one under test.
    r = run([CPP, "identify", str(DATA / "measurements.csv"), "--method", method, "--max-iterations", "1",
             "--noise-model", "isotropic", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warn) == 1 and "did not converge" in warn[0] and "--max-iterations" in warn[0]
    assert json.loads(out.read_text())["solver"]["converged"] is False
    with pytest.warns(RuntimeWarning, match="did not converge"):
        cal = pdcal.identify(str(DATA / "measurements.csv"), method=method, max_iterations=1, noise_model="isotropic")
    assert not cal.native.summary.converged


def test_converged_solve_is_silent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pdcal.identify(str(DATA / "measurements.csv"), method="bundle", noise_model="isotropic")


@pytest.mark.parametrize("method", ["paper-linear", "linear", "bundle"])
def test_calibration_without_covariance(method: str, tmp_path: Path) -> None:
    """A calibration without a covariance is still written: covariance null, null sigmas of the
    identified errors, a warning line (both CLIs) or a RuntimeWarning (Python); it compensates."""
    for cli in (CPP, cli_path("pdcal")):
        out = tmp_path / f"cal-{Path(cli).name}.json"
        r = run([cli, "identify", str(DATA / "measurements.csv"), "--method", method, "--no-covariance",
                 "--noise-model", "isotropic", "-o", str(out)])
        assert r.returncode == 0, r.stderr
        warn = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
        assert len(warn) == 1 and "covariance null" in warn[0] and str(out) in warn[0], r.stderr
        text = out.read_text()
        assert "NaN" not in text
        j = json.loads(text)
        assert j["covariance"] is None and "predicted_sd" not in j["residuals"]
        assert all(j["stddev"][k] is None for k, v in j["identified"].items() if v)
        cal = pdcal.load_calibration(out)
        assert not cal.native.covariance_available
        mech = pdcal.Mechanism()
        home = np.asarray(pdcal._core.nominal_tool_targets(mech, pdcal._core.StructuralModel.Paper,
                                                           np.asarray([mech.home()])))[:, :5]
        q = campaign.compensate(home, out).q
        assert np.all(np.isfinite(q))
    with pytest.warns(RuntimeWarning, match="covariance null"):
        cal = pdcal.identify(str(DATA / "measurements.csv"), method=method, compute_covariance=False,
                             noise_model="isotropic")
    assert not cal.native.covariance_available and np.all(np.isnan(np.asarray(cal.stddev)[cal.native.identified_indices]))
