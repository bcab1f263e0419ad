"""Subcommands of the campaign: simulate, compensate (same flags as pdcal_cpp) and study."""
from __future__ import annotations

import argparse
import sys

from . import _core


def _simulate(a: argparse.Namespace) -> int:
    text = _core.command_simulate(a.mechanism, a.errors, a.model, a.threads, a.identify, a.verify, a.n_identify,
                                  a.n_verify, a.seed, a.tracker_pose, a.noise, a.repeats, a.point_sigma_a_mm,
                                  a.point_sigma_b_mm_per_m, a.pose_sigma_mm, a.pose_sigma_deg, a.output, a.truth)
    sys.stdout.write(text)
    return 0


def _compensate(a: argparse.Namespace) -> int:
    _core.command_compensate(a.mechanism, a.calibration, a.targets, a.output, a.method)
    return 0


def _study(a: argparse.Namespace) -> int:
    from . import campaign
    from .mechanism import Mechanism

    mech = Mechanism.from_file(a.mechanism) if a.mechanism else None
    res = campaign.study(a.runs, seed=a.seed, n_identify=a.n_identify, n_verify=a.n_verify, plan=a.plan or None,
                         methods=a.methods, noises=a.noises, repeats=a.repeats, model=a.model, mechanism=mech,
                         out=a.out or None, plots=not a.no_plots, threads=a.threads)
    sys.stdout.write(campaign.format_summary(res.summary))
    for f in res.files:
        sys.stdout.write(f"wrote {f}\n")
    return 0


def _csv_list(choices: tuple[str, ...]):  # type: ignore[no-untyped-def]
    def parse(s: str) -> list[str]:
        items = [x.strip() for x in s.split(",") if x.strip()]
        bad = [x for x in items if x not in choices]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list of {', '.join(choices)}, got '{s}'")
        return items

    return parse


def _seed(s: str) -> int:
    v = int(s)
    if v < 0 or v > 0xFFFFFFFF:
        raise argparse.ArgumentTypeError(f"must be in 0..{0xFFFFFFFF}, got {v}")
    return v


def register(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    from .cli import add_common
    from .campaign import METHODS, NOISES

    p = sub.add_parser("simulate", help="virtual prototype: simulated laser-tracker measurements and the truth")
    p.add_argument("-o", "--output", required=True, help="measurement CSV to write")
    p.add_argument("--truth", default="", help="truth JSON to write (errors, tracker pose, true and target tool poses)")
    p.add_argument("--seed", type=_seed, default=1,
                   help="seed of the random errors (without --errors), configurations and noise")
    p.add_argument("--identify", default="", help="identification targets CSV (x_mm..beta_deg, e.g. a plan)")
    p.add_argument("--verify", default="", help="verification targets CSV (x_mm..beta_deg)")
    p.add_argument("--n-identify", type=int, default=30, help="random identification configurations from the grid")
    p.add_argument("--n-verify", type=int, default=20, help="random verification configurations from the grid")
    p.add_argument("--tracker-pose", default="",
                   help="tracker frame in the base frame: x_mm,y_mm,z_mm,a_deg,b_deg,c_deg (default: about 3 m away)")
    p.add_argument("--noise", default="point", choices=["none", "pose", "point"],
                   help="none, pose (the paper's) or point (tracker)")
    p.add_argument("--repeats", type=int, default=3, help="measurements per configuration")
    p.add_argument("--point-sigma-a-mm", type=float, default=0.015, help="point noise: constant part (mm)")
    p.add_argument("--point-sigma-b-mm-per-m", type=float, default=0.0005, help="point noise: part per metre of distance")
    p.add_argument("--pose-sigma-mm", type=float, default=0.020, help="pose noise: sigma of each position coordinate (mm)")
    p.add_argument("--pose-sigma-deg", type=float, default=0.02, help="pose noise: sigma of each Euler angle (deg)")
    add_common(p)
    p.set_defaults(handler=_simulate)

    p = sub.add_parser("compensate", help="actuator commands for tool targets with a calibration")
    p.add_argument("--calibration", required=True, help="calibration JSON")
    p.add_argument("--targets", required=True, help="CSV with tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg")
    p.add_argument("-o", "--output", required=True, help="output CSV ('-' for stdout)")
    p.add_argument("--method", default="model", choices=["model", "paper"],
                   help="model (exact IK of the identified machine) or paper (Q_a = Q_n - dQ'_n)")
    p.add_argument("--mechanism", default="", help="mechanism JSON file (default: the calibration's)")
    p.set_defaults(handler=_compensate)

    p = sub.add_parser("study", help="the paper's Section 5.1 simulation study, Monte Carlo over seeds")
    p.add_argument("--runs", type=int, default=2, help="Monte Carlo runs (seeds seed, seed+1, ...)")
    p.add_argument("--seed", type=_seed, default=1, help="first seed")
    p.add_argument("--plan", default="", help="identification configurations from a plan CSV (x_mm..beta_deg)")
    p.add_argument("--n-identify", type=int, default=30, help="random identification configurations (without --plan)")
    p.add_argument("--n-verify", type=int, default=20, help="random verification configurations")
    p.add_argument("--methods", type=_csv_list(METHODS), default=list(METHODS),
                   help="identification methods, comma-separated (default: all)")
    p.add_argument("--noises", type=_csv_list(NOISES), default=list(NOISES),
                   help="noise kinds, comma-separated (default: none,pose,point)")
    p.add_argument("--repeats", type=int, default=3, help="measurements per configuration")
    p.add_argument("--out", default="", help="directory for the summary (CSV, JSON) and the plots")
    p.add_argument("--no-plots", action="store_true", help="write no plots")
    add_common(p, errors=False)
    p.set_defaults(handler=_study)
