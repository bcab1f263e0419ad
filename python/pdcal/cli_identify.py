"""`pdcal identify`: measurements -> calibration file, with a before/after summary."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import _core


def _identify(a: argparse.Namespace) -> int:
    text = _core.command_identify(a.mechanism, a.model, a.threads, a.measurements, a.method, a.robust,
                                  a.robust_scale, a.drop_bad_triangles, a.triangle_tolerance_mm, a.noise_a_mm,
                                  a.noise_b_mm_per_m, a.max_iterations, a.output)
    sys.stdout.write(text)
    return 0


def register(sub: Any) -> None:
    from .cli import add_common

    p = sub.add_parser("identify", help="identify the geometric errors from laser-tracker measurements")
    p.add_argument("measurements", help="measurement CSV")
    p.add_argument("-o", "--output", required=True, help="calibration JSON to write")
    p.add_argument("--method", default="bundle", choices=["paper-linear", "linear", "bundle"],
                   help="paper-linear, linear or bundle")
    p.add_argument("--robust", default="none", choices=["none", "huber", "cauchy"],
                   help="robust loss of the bundle: none, huber or cauchy")
    p.add_argument("--robust-scale", type=float, default=3.0, help="robust loss scale, in sigmas")
    p.add_argument("--drop-bad-triangles", action="store_true",
                   help="leave out repeats failing the triangle check")
    p.add_argument("--triangle-tolerance-mm", type=float, default=0.5,
                   help="reflector triangle side tolerance (mm)")
    p.add_argument("--noise-a-mm", type=float, default=0.015, help="tracker noise: constant part (mm)")
    p.add_argument("--noise-b-mm-per-m", type=float, default=0.0005,
                   help="tracker noise: part per metre of distance")
    p.add_argument("--max-iterations", type=int, default=50, help="iterations of the solver")
    add_common(p, errors=False)
    p.set_defaults(handler=_identify)
