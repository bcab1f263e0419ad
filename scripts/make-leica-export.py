#!/usr/bin/env python3
"""Writes a campaign's points as Leica's tracker software exports them (docs/tracker-import.md).

From a measurement CSV (data/tracker-sim-B/measurements.csv) this writes, next to it:
- plan.csv: the run plan of its identify and drift rows in measurement order (drift_check 1: the
  reference), the plan the campaign was measured on;
- leica-export.csv: its points as Leica's CSV export writes them: Latin-1 header with the units
  in brackets after two spaces, no point names, rows in measurement order (plan row, repeat,
  reflector), one row flagged Delete (a bad shot measured again), U(95), an environment station (temperature rising 1.3 C over the campaign,
  pressure, humidity), time stamps with a leading quote, OTG Applied and Delete; a point not
  observed is a row with X, Y, Z empty. The coordinates are the measurement file's text, so the
  import gives the same numbers: `pdcal import-points leica-export.csv --plan plan.csv` and
  `identify` give the campaign's calibration.

Usage: scripts/make-leica-export.py data/tracker-sim-B
"""
import csv
import datetime
import sys
from pathlib import Path

HEADER = ("X  [mm],Y  [mm],Z  [mm],U(95)  [mm],U(95) X  [mm],U(95) Y  [mm],U(95) Z  [mm],Tilt  [deg],Q0 ,Q1 ,Q2 ,Q3 ,"
          "Image RMS  [\u00b5m],Target,Temperature  [\u00b0C],Pressure  [mBar],Humidity  [%],Time Stamp,OTG Applied,Delete")
START = datetime.datetime(2022, 10, 11, 15, 6, 48, 43000)
SECONDS_PER_POINT = 2.0  # the reflectors of one repeat are measured one after the other


def main(folder: Path) -> None:
    rows = list(csv.DictReader(open(folder / "measurements.csv", newline="")))
    run = [r for r in rows if r["set"] in ("identify", "drift")]
    plan_cols = ["x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "g1_mm", "g2_mm", "g3_mm", "g4_mm", "g5_mm"]
    seen, plan = set(), []
    for r in run:
        key = (r["set"], r["config"])
        if key not in seen:
            seen.add(key)
            plan.append(r)
    with open(folder / "plan.csv", "w", newline="") as f:
        f.write(",".join(plan_cols + ["drift_check"]) + "\n")
        for r in plan:
            f.write(",".join([r[c] for c in plan_cols] + ["1" if r["set"] == "drift" else "0"]) + "\n")
    t_end = max(float(r["time_s"]) for r in run) + 3 * SECONDS_PER_POINT
    lines = [HEADER]
    n = 0
    for r in run:  # plan order: the file's rows are in run order, repeat-minor
        for k in range(3):
            t = float(r["time_s"]) + k * SECONDS_PER_POINT
            stamp = START + datetime.timedelta(seconds=t)
            temp = 20.3 + 1.3 * t / t_end
            xyz = [r[f"m{k + 1}{a}_mm"] for a in "xyz"]
            u = ["0.0241", "0.0139", "0.0139", "0.0139"] if xyz[0] else ["", "", "", ""]
            n += 1
            if n == 10 and xyz[0]:  # the operator deleted a bad shot (beam broken) and measured the point again
                bad = [f"{float(xyz[0]) + 0.8:.6f}"] + xyz[1:]
                lines.append(",".join(bad + ["0.2113", "0.1220", "0.1220", "0.1220", "0.1", "1.0", "0.0", "0.0", "0.0",
                                             "9.7", "RRR 1.5in", f"{temp:.2f}", "1013.2", "45.0",
                                             "'" + (stamp - datetime.timedelta(seconds=1)).strftime("%d.%m.%Y %H:%M:%S.")
                                             + f"{stamp.microsecond // 1000:03d}", "TRUE", "TRUE"]))
            lines.append(",".join(xyz + u + ["0.1", "1.0", "0.0", "0.0", "0.0", "1.3", "RRR 1.5in",
                                             f"{temp:.2f}", "1013.2", "45.0",
                                             "'" + stamp.strftime("%d.%m.%Y %H:%M:%S.") + f"{stamp.microsecond // 1000:03d}",
                                             "TRUE", "FALSE"]))
    (folder / "leica-export.csv").write_bytes(("\r\n".join(lines) + "\r\n").encode("latin-1"))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "data/tracker-sim-B"))
