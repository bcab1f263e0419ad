"""The `pdcal` command line.

The engine commands (ik, fk, workspace, identifiability, validate-model, plan, simulate,
identify, compensate) run pdcal_cpp's own command-line definition in-process
(``_core.run_cli``): flags, help, defaults, messages and exit codes are pdcal_cpp's. Python
adds what needs Python: the subcommands study, report and demo, and the plots of
``plan --plots DIR`` and ``validate-model --out DIR``. Exit codes: 0 ok, 2 bad input, 3 an
internal error (one line, no traceback).
"""
from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from typing import Any, Callable, Iterator, Optional, Sequence

from . import _core

PROG = "pdcal"
Handler = Callable[[argparse.Namespace], int]

# Modules that add the Python subcommands: each has register(subparsers) and uses add_command().
_AREAS: list[str] = ["pdcal.cli_campaign", "pdcal.cli_report", "pdcal.linuxcnc"]
_PYTHON_COMMANDS: dict[str, str] = {}  # name -> one-line help, listed in the top-level help


def add_command(sub: Any, name: str, help: str) -> argparse.ArgumentParser:
    """A Python subcommand (listed with the engine commands in `pdcal --help`)."""
    _PYTHON_COMMANDS[name] = help
    parser: argparse.ArgumentParser = sub.add_parser(name, help=help, description=help)
    return parser


def add_common(p: argparse.ArgumentParser) -> None:
    """--mechanism, --model and --threads as the engine commands define them."""
    for flag, help, default in _core.cli_common_options():
        if flag == "--errors":
            continue
        if default.lstrip("-").isdigit():
            p.add_argument(flag, type=int, default=int(default), help=help)
        else:
            p.add_argument(flag, default=default, help=help)


def build_parser() -> argparse.ArgumentParser:
    """The parser of the Python subcommands."""
    import importlib

    parser = argparse.ArgumentParser(prog=PROG, description="the Python subcommands of pdcal")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in _AREAS:
        importlib.import_module(name).register(sub)
    return parser


def _plan_plots(r: dict[str, Any]) -> None:
    if not r["plots"]:
        return
    if r["described"]:  # the plots draw the reference mechanism's plan: a description's has its CSV and JSON alone
        sys.stderr.write(f"{PROG}: --plots: not drawn for a described mechanism's plan (its CSV and JSON are written)\n")
        return
    from . import planning
    from .mechanism import Mechanism, reference_from_file

    p = planning.load_plan(r["plan_csv"], r["plan_json"])
    mech = reference_from_file(r["mechanism"]) if r["mechanism"] else Mechanism()
    paths = planning.plot_plan(p, r["plots"], mech)
    sys.stdout.write(f"wrote {len(paths)} plots: {', '.join(paths)}\n")


def _validation_plots(r: dict[str, Any]) -> None:
    if not r["out_dir"] or r["described"]:  # a description's validation: its CSV and JSON alone
        return
    from . import model
    from .mechanism import Mechanism, reference_from_file

    mech = reference_from_file(r["mechanism"]) if r["mechanism"] else Mechanism()
    result = model.validate_model(r["model"], r["seed"], mechanism=mech, threads=r["threads"])
    paths = model.plot_validation(result, r["out_dir"])
    sys.stdout.write(f"wrote {len(paths)} plots: {', '.join(paths)}\n")


# What Python adds after an engine command that ran with success.
_AFTER: dict[str, Callable[[dict[str, Any]], None]] = {"plan": _plan_plots, "validate-model": _validation_plots}


@contextlib.contextmanager
def _default_sigint() -> Iterator[None]:
    """Ctrl-C ends the process while the engine runs (as it ends pdcal_cpp)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _run_engine(args: list[str]) -> int:
    with _default_sigint():
        r = _core.run_cli(args, PROG, list(_PYTHON_COMMANDS.items()), True)
    code = int(r["code"])
    if code == 0 and r["command"] in _AFTER:
        _AFTER[r["command"]](r)
    return code


def _mechanism_arg(args: list[str]) -> str:
    """The value of --mechanism in args ("" when absent)."""
    for i, a in enumerate(args):
        if a == "--mechanism" and i + 1 < len(args):
            return args[i + 1]
        if a.startswith("--mechanism="):
            return a.split("=", 1)[1]
    return ""


def _run(args: list[str]) -> int:
    parser = build_parser()
    if args and args[0] == "study" and _core.is_description(_mechanism_arg(args)):
        return _run_engine(args)  # a described mechanism's study is the engine's (pdcal_cpp study)
    if args and args[0] in _PYTHON_COMMANDS:
        a = parser.parse_args(args)
        handler: Handler = a.handler
        return int(handler(a))
    return _run_engine(args)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        return _run(args)
    except SystemExit as e:  # argparse: --help (0) or a bad flag (2), its message printed
        return e.code if isinstance(e.code, int) else 2
    except (ValueError, OSError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except MemoryError:  # as the engine's std::bad_alloc: a count or an input too large
        print(f"{PROG}: error: out of memory (an input or a count too large?)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # noqa: BLE001 - one line, never a traceback
        print(f"{PROG}: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
