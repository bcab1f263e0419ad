"""The `pdcal` command line. Same flags and formats as `pdcal_cpp`; both call the engine."""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Callable, Optional, Sequence

from . import _core, progress

Handler = Callable[[argparse.Namespace], int]
_COMMANDS: dict[str, Handler] = {}


def add_common(p: argparse.ArgumentParser, errors: bool = True) -> None:
    p.add_argument("--mechanism", default="", help="mechanism JSON file (default: the embedded reference mechanism)")
    if errors:
        p.add_argument("--errors", default="", help='geometric errors JSON file ({"errors": {"g1_mm": ...}})')
    p.add_argument("--model", default="paper", choices=["paper", "joint-axes"],
                   help="structural model of the PUU limb")
    p.add_argument("--threads", type=int, default=0, help="threads for batch work (0: all cores)")


def _ik(a: argparse.Namespace) -> int:
    _core.command_ik(a.mechanism, a.errors, a.model, a.threads, a.poses, a.output)
    return 0


def _fk(a: argparse.Namespace) -> int:
    _core.command_fk(a.mechanism, a.errors, a.model, a.threads, a.actuators, a.output)
    return 0


def _workspace(a: argparse.Namespace) -> int:
    bar, cb = progress.fraction_callback("workspace")
    try:
        text = _core.command_workspace(a.mechanism, a.model, a.threads, a.output or "", progress.maybe(cb))
    finally:
        bar.close()
    sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pdcal", description="Kinematic calibration of the 5-DOF PUU-2PR(RPRR)S parallel mechanism")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("ik", help="inverse kinematics: poses -> gamma and actuator commands")
    p.add_argument("--poses", required=True, help="CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg")
    p.add_argument("-o", "--output", required=True, help="output CSV ('-' for stdout)")
    add_common(p)
    p.set_defaults(handler=_ik)

    p = sub.add_parser("fk", help="forward kinematics: actuator commands -> pose and tool pose")
    p.add_argument("--actuators", required=True, help="CSV with g1_mm..g5_mm")
    p.add_argument("-o", "--output", required=True, help="output CSV ('-' for stdout)")
    add_common(p)
    p.set_defaults(handler=_fk)

    p = sub.add_parser("workspace", help="check the candidate grid: reachability, limits, conditioning")
    p.add_argument("-o", "--output", default="", help="write the grid with its checks to this CSV")
    add_common(p, errors=False)
    p.set_defaults(handler=_workspace)

    for name in _AREAS:
        importlib.import_module(name).register(sub)
    return parser


# Modules that add subcommands: each has register(subparsers) and uses add_common().
_AREAS: list[str] = ["pdcal.cli_campaign", "pdcal.cli_identify", "pdcal.cli_model", "pdcal.cli_report", "pdcal.cli_plan",
                    "pdcal.linuxcnc"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (ValueError, OSError) as e:
        print(f"pdcal: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
