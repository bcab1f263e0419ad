"""`pdcal demo` (the main job) and `pdcal report` (a report for any calibration)."""
from __future__ import annotations

import argparse
import sys


def _demo(a: argparse.Namespace) -> int:
    from .demo import format_table, run_demo

    if a.mechanism:
        from .demo_described import format_described_table, run_described_demo

        if a.candidates or a.noise != "point":
            raise ValueError("demo --mechanism: --candidates and --noise are the reference mechanism's demo")
        d = run_described_demo(a.out, a.mechanism, seed=a.seed, n=a.n, n_verify=a.n_verify, index=a.index,
                               error_set=a.error_set or None, threads=a.threads)
        sys.stdout.write(format_described_table(d["rows"]))
        sys.stdout.write(f"\nreport: {d['report']}  ({d['seconds']:.0f} s)\n")
        return 0

    s = run_demo(a.out, seed=a.seed, n=a.n, n_verify=a.n_verify, noise=a.noise,
                 candidates=a.candidates if a.candidates > 0 else None, index=a.index, threads=a.threads)
    sys.stdout.write(format_table(s["rows"]))
    sys.stdout.write(f"\nreport: {s['report']}  ({s['seconds']:.0f} s)\n")
    return 0


def _report(a: argparse.Namespace) -> int:
    from .report import build_report
    from .report_described import build_described_report, is_described_calibration

    if is_described_calibration(a.calibration):
        if a.measurements or a.plan or a.map:
            raise ValueError(f"{a.calibration}: a described mechanism's report takes --truth and --title; "
                             "--measurements, --plan and --map are the reference mechanism's")
        sys.stdout.write(f"report: {build_described_report(a.calibration, a.out, truth=a.truth or None, title=a.title)}\n")
        return 0

    p = build_report(a.calibration, a.out, truth=a.truth or None, measurements=a.measurements or None,
                     plan=a.plan or None, title=a.title, map_calibration=a.map or None)
    sys.stdout.write(f"report: {p}\n")
    return 0


def register(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    from .cli import add_command

    p = add_command(sub, "demo", "the main job: plan, simulate, identify, compensate and verify; write a report")
    p.add_argument("--out", default="out/demo", help="report folder (default out/demo)")
    p.add_argument("--seed", type=int, default=7, help="seed of the machine's errors, the verification set and the noise")
    p.add_argument("-n", type=int, default=30, help="identification configurations to plan")
    p.add_argument("--n-verify", type=int, default=20, help="verification configurations (random from the grid)")
    p.add_argument("--noise", default="point", choices=["none", "pose", "point"], help="measurement noise model")
    p.add_argument("--candidates", type=int, default=0,
                   help="plan over this many random grid configurations (0: the whole 304,920 grid)")
    p.add_argument("--index", default="I", choices=["OT", "O1", "O2", "O3", "O4", "O5", "I"],
                   help="index of the planning (default I, the predicted mean error after calibration; OT is the paper's)")
    p.add_argument("--threads", type=int, default=0, help="threads (0: all cores)")
    p.add_argument("--mechanism", default="",
                   help="a described mechanism (a shipped name such as hexapod, or FILE.urdf): its whole campaign "
                        "instead of the reference mechanism's")
    p.add_argument("--error-set", default="",
                   help="with --mechanism: the errors drawn and identified (default: classic when the description has it)")
    p.set_defaults(handler=_demo)

    p = add_command(sub, "report", "an HTML report (with PNG plots) for a calibration file")
    p.add_argument("calibration", help="calibration JSON (from pdcal identify; a described mechanism's too)")
    p.add_argument("-o", "--out", required=True, help="report folder")
    p.add_argument("--measurements", default="", help="the measurement CSV (adds the singular-value spectrum)")
    p.add_argument("--truth", default="", help="a truth JSON (simulations: identified errors against the truth)")
    p.add_argument("--plan", default="", help="the PLAN.csv of pdcal plan, its JSON next to it (adds the planning plots)")
    p.add_argument("--title", default="pdcal calibration report")
    p.add_argument("--map", default="",
                   help="the same data identified with --prior (a MAP calibration JSON), shown beside the plain one")
    p.set_defaults(handler=_report)
