"""`pdcal identifiability` and `pdcal validate-model` (same flags and outputs as pdcal_cpp;
the Python CLI also draws the validation plots, PNG, like the paper's Figs. 10-12)."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import _core


def _seed(a: argparse.Namespace) -> int:
    if a.seed < 0:
        raise _core.PdcalError(f"seed: must be >= 0, got {a.seed}")
    return int(a.seed)


def _identifiability(a: argparse.Namespace) -> int:
    text = _core.command_identifiability(a.mechanism, a.model, a.threads, a.n, _seed(a), a.configurations,
                                         a.order, a.scaling, a.method, a.rtol, a.output)
    sys.stdout.write(text)
    return 0


def _validate_model(a: argparse.Namespace) -> int:
    text = _core.command_validate_model(a.mechanism, a.model, a.threads, _seed(a), a.out)
    sys.stdout.write(text)
    if a.out:
        from . import model
        from .mechanism import Mechanism

        mech = Mechanism.from_file(a.mechanism) if a.mechanism else Mechanism()
        result = model.validate_model(a.model, _seed(a), mechanism=mech, threads=a.threads)
        paths = model.plot_validation(result, a.out)
        sys.stdout.write(f"wrote {len(paths)} plots: {', '.join(paths)}\n")
    return 0


def register(sub: Any) -> None:
    from .cli import add_common

    p = sub.add_parser("identifiability", help="rank, redundant and identifiable errors of the stacked J (QR, SVD)")
    p.add_argument("--n", type=int, default=60, help="configurations drawn from the workspace grid")
    p.add_argument("--seed", type=int, default=1, help="seed of the drawn configurations")
    p.add_argument("--configurations", default="", help="CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg instead")
    p.add_argument("--order", default="",
                   help="column order: comma-separated error names (the rest follow), or paper-reordered")
    p.add_argument("--scaling", default="none", help="column scaling: none (mm, rad), unit (unit column norm) or expected")
    p.add_argument("--method", default="auto", help="Jacobian: auto (paper for --model paper, exact otherwise), paper, exact")
    p.add_argument("--rtol", type=float, default=0.0, help="relative tolerance of the rank decisions (0: 1e-9)")
    p.add_argument("-o", "--output", default="", help="JSON file to write")
    add_common(p, errors=False)
    p.set_defaults(handler=_identifiability)

    p = sub.add_parser("validate-model", help="linear error model vs the exact perturbed kinematics (Figs. 10-12)")
    p.add_argument("--seed", type=int, default=1, help="seed of the random errors (the paper's ranges)")
    p.add_argument("--out", default="", help="directory for validation.json, the CSV files and the PNG plots")
    add_common(p, errors=False)
    p.set_defaults(handler=_validate_model)
