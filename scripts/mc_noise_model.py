"""Monte Carlo of the tracker noise model's weighting (README, docs/measurements.md).

Simulated campaigns with anisotropic point noise (the default tracker specification: transverse
15 um + 6 um/m, radial 5 um + 0.5 um/m), 30 random identification and 20 verification
configurations, seeds 1..N; each is identified by the bundle weighted by the anisotropic model
and by the isotropic one (15 um + 0.5 um/m), compensated, and commanded on the true machine:
the verification error is the mean |dp| (mm) and |dOmega| (deg) of the verify set.

    .venv/bin/python scripts/mc_noise_model.py [--runs 20] [--outliers K --missing-fraction F]
"""
from __future__ import annotations

import argparse
import statistics

from pdcal import _core
from pdcal.campaign import random_configurations, simulate
from pdcal.identification import identify_options
from pdcal.mechanism import Mechanism


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--outliers", type=int, default=0)
    ap.add_argument("--missing-fraction", type=float, default=0.0)
    a = ap.parse_args()
    mech = Mechanism()
    res: dict[str, list[tuple[float, float]]] = {"anisotropic": [], "isotropic": []}
    for s in range(1, a.runs + 1):
        cfg = random_configurations(50, s, mech)
        sim = simulate(cfg[:30], cfg[30:], errors=_core.random_errors(s), seed=s, noise="point",
                       noise_model="anisotropic", outliers=a.outliers, missing_fraction=a.missing_fraction,
                       mechanism=mech)
        for weighting in res:
            d = _core.study_case(mech, sim.core, identify_options(method="bundle", noise_model=weighting))
            st = _core.error_stats(d.after_model, "verify")
            res[weighting].append((st.mean_position_mm, st.mean_orientation_deg))
    print(f"| weighting | mean |dp| um | sd over seeds | mean |dOmega| mdeg | wins (|dp|) |")
    print("|---|---|---|---|---|")
    wins = sum(x[0] < y[0] for x, y in zip(res["anisotropic"], res["isotropic"]))
    for w, v in res.items():
        dp = [x[0] * 1000 for x in v]
        do = [x[1] * 1000 for x in v]
        n_w = wins if w == "anisotropic" else a.runs - wins
        print(f"| {w} | {statistics.mean(dp):.2f} | {statistics.stdev(dp):.2f} | {statistics.mean(do):.2f} | "
              f"{n_w} of {a.runs} |")


if __name__ == "__main__":
    main()
