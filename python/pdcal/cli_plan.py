"""`pdcal plan`: choose the measurement configurations (same flags and outputs as
`pdcal_cpp plan`; the Python CLI also draws the plots with --plots DIR)."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import _core


def _seed(v: str) -> int:
    s = int(v)
    if s < 0 or s >= 2**32:
        raise argparse.ArgumentTypeError(f"seed: must be in [0, 2^32), got {v}")
    return s


def _plan(a: argparse.Namespace) -> int:
    from . import planning

    p, _ = planning.run_command(output=a.output, n=a.n, index=a.index, method=a.method,
                                 candidates=a.candidates, model=a.model, scaling=a.scaling, jacobian=a.jacobian,
                                 mechanism=a.mechanism, threads=a.threads, summary=a.summary, seed=a.seed)
    out = sys.stderr if a.output == "-" else sys.stdout
    out.write(p.text)  # ends with "wrote PLAN.csv and PLAN.json"
    if a.plots:
        mech = _core.Mechanism.from_file(a.mechanism) if a.mechanism else _core.Mechanism()
        paths = planning.plot_plan(p, a.plots, mech)
        out.write(f"wrote {len(paths)} plots: {', '.join(paths)}\n")
    return 0


def register(sub: Any) -> None:
    from .cli import add_common

    p = sub.add_parser("plan", help="choose the measurement configurations (SFFS on an observability index)")
    p.add_argument("-n", type=int, default=30, help="configurations to choose")
    p.add_argument("--index", default="OT", help="observability index: OT (minimised), O1..O5 (maximised)")
    p.add_argument("--method", default="sffs", help="search: sffs, greedy or exchange; random: the seeded baseline")
    p.add_argument("--seed", type=_seed, default=1, help="seed of --method random")
    p.add_argument("--candidates", default="",
                   help="CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg (default: the workspace grid)")
    p.add_argument("--scaling", default="none",
                   help="column scaling: none (mm, rad), rms (1/RMS per configuration) or expected (0.2 mm, 0.02 deg)")
    p.add_argument("--jacobian", default="auto", help="auto (paper for --model paper, exact otherwise), paper or exact")
    p.add_argument("--summary", default="", help="summary JSON (default: the output with .json)")
    p.add_argument("--plots", default="", help="directory for the PNG plots (index per cycle, chosen configurations)")
    p.add_argument("-o", "--output", required=True, help="plan CSV to write")
    add_common(p, errors=False)
    p.set_defaults(handler=_plan)
