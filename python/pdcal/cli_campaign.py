"""`pdcal study`: the paper's simulation study (simulate and compensate are engine commands, cli.py)."""
from __future__ import annotations

import argparse
import sys


def _study(a: argparse.Namespace) -> int:
    from . import campaign
    from .mechanism import reference_from_file

    mech = reference_from_file(a.mechanism) if a.mechanism else None
    if a.second_stage or a.nongeometric:
        from . import second_stage

        r = second_stage.study(a.runs, seed=a.seed, nongeometric_spec=a.nongeometric or "paper-experiment",
                               cases=a.cases.split(",") if a.cases else None, n_configs=a.n_configs,
                               n_baseline=a.n_identify, n_verify=a.n_verify, mechanism=mech,
                               out=a.out or None, threads=a.threads)
        sys.stdout.write(second_stage.format_table(r.summary))
        for f in r.files:
            sys.stdout.write(f"wrote {f}\n")
        return 0
    res = campaign.study(a.runs, seed=a.seed, n_identify=a.n_identify, n_verify=a.n_verify, plan=a.plan or None,
                         methods=a.methods, noises=a.noises, repeats=a.repeats, model=a.model, mechanism=mech,
                         out=a.out or None, plots=not a.no_plots, threads=a.threads, fit=a.fit,
                         truth_model=a.truth_model or None)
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
    from .cli import add_command, add_common
    from .campaign import METHODS, NOISES

    p = add_command(sub, "study", "the paper's Section 5.1 simulation study, Monte Carlo over seeds")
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
    p.add_argument("--fit", choices=("auto", "physical", "paper"), default=None,
                   help="parameter set of linear and bundle (default auto: physical for bundle, paper for "
                   "linear; paper = the paper's 35)")
    p.add_argument("--truth-model", choices=("paper", "joint-axes"), default="",
                   help="structural model of the simulated machine (default: --model)")
    p.add_argument("--second-stage", action="store_true",
                   help="the second-stage study (docs/nongeometric.md): per non-geometric effect, geometric calibration "
                        "on --n-identify random configurations and on a space-filling plan, and the second stage")
    p.add_argument("--nongeometric", default="",
                   help="with --second-stage: a pdcal-nongeometric file or preset (default: paper-experiment)")
    p.add_argument("--cases", default="",
                   help="with --second-stage: geometric, the file's effects (gravity, lead_screw, backlash, thermal, "
                        "quantisation) and all, comma-separated (default: every one)")
    p.add_argument("--n-configs", type=int, default=100,
                   help="with --second-stage: configurations of the space-filling plan (each measured from both sides)")
    add_common(p)
    p.set_defaults(handler=_study)
