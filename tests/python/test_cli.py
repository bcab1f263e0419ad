"""The Python `pdcal` runs pdcal_cpp's own command-line definition for the engine commands:
same options, help, defaults, messages and exit codes; Python adds study, report, demo and
the plots."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import pdcal
from pdcal import _core
from pdcal.cli import main as pdcal_main
from conftest import cli_path, run

ENGINE = ["ik", "fk", "workspace", "identifiability", "validate-model", "plan", "simulate", "identify", "compensate",
          "import-points"]
PYTHON = ["study", "report", "demo"]


def _help(name: str, command: str) -> str:
    r = run([cli_path(name), command, "--help"])
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    # The program name aside: "Usage: pdcal plan [OPTIONS]" / "Usage: pdcal_cpp plan [OPTIONS]".
    return re.sub(rf"^Usage: {name} ", "Usage: PROG ", r.stdout, flags=re.M)


@pytest.mark.parametrize("command", ENGINE)
def test_help_is_the_same_in_both_programs(command: str) -> None:
    py, cpp = _help("pdcal", command), _help("pdcal_cpp", command)
    assert py.splitlines() == cpp.splitlines()
    assert f"Usage: PROG {command} " in py
    options = [line for line in py.splitlines() if line.lstrip().startswith("-")]
    assert len(options) >= 3 and any("--mechanism" in line for line in options)


def test_top_level_help_lists_engine_and_python_commands() -> None:
    r = run([cli_path("pdcal"), "--help"])
    assert r.returncode == 0, r.stderr
    listed = {line.split()[0] for line in r.stdout.splitlines() if line.startswith("  ") and line.split()}
    assert set(ENGINE) | set(PYTHON) <= listed


def test_exit_codes_in_process() -> None:
    assert pdcal_main(["ik", "--help"]) == 0
    assert pdcal_main(["ik"]) == 2  # --poses is required
    assert pdcal_main(["plan", "--model", "nonsense", "-o", "x.csv"]) == 2
    assert pdcal_main([]) == 2
    assert pdcal_main(["study", "--help"]) == 0


@pytest.mark.parametrize("args,needle", [
    (["ik", "-o", "x.csv"], "--poses is required"),
    (["identify", "--method", "magic", "m.csv", "-o", "c.json"], "magic"),
])
def test_command_line_errors_are_one_line_exit_2(cli: str, args: list[str], needle: str) -> None:
    r = run([cli, *args])
    assert r.returncode == 2
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_plan_plots_come_after_the_engine_output(tmp_path: Path) -> None:
    poses = _core.random_grid_poses(pdcal.Mechanism(), 200, 5)
    cand = tmp_path / "cand.csv"
    rows = ["x_mm,y_mm,z_mm,alpha_deg,beta_deg"]
    rows += [",".join(repr(float(v)) for v in [*p[:3], np.degrees(p[3]), np.degrees(p[4])]) for p in poses]
    cand.write_text("\n".join(rows) + "\n")
    out = tmp_path / "plan.csv"
    r = run([cli_path("pdcal"), "plan", "-n", "8", "--method", "greedy", "--candidates", str(cand), "-o", str(out),
             "--plots", str(tmp_path / "plots")])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("plan: 8 of 200 candidates") and lines[-1].startswith("wrote 2 plots")
    assert (tmp_path / "plots" / "plan_history.png").exists()
    r = run([cli_path("pdcal_cpp"), "plan", "-n", "8", "--method", "greedy", "--candidates", str(cand), "-o",
             str(tmp_path / "p2.csv"), "--plots", str(tmp_path / "plots2")])
    assert r.returncode == 0 and "no plots drawn here" in r.stderr and not (tmp_path / "plots2").exists()
    assert (tmp_path / "p2.csv").read_text() == out.read_text()


def test_version_names_the_package_and_the_build_commit(cli: str) -> None:
    """`pdcal --version` and `pdcal_cpp --version`: the package version and the git commit the
    build was configured from, the same string in both (the module's __version__, __git_commit__)."""
    from conftest import ROOT

    pyproject = (ROOT / "pyproject.toml").read_text()
    m = re.search(r'^version = "([^"]+)"', pyproject, re.M)
    assert m, "pyproject.toml has no version"
    assert _core.__version__ == pdcal.__version__ == m.group(1)
    commit = _core.__git_commit__
    assert commit == "unknown" or re.fullmatch(r"[0-9a-f]{7,40}", commit), commit
    if (ROOT / ".git").exists():  # built in this checkout: a commit of its history
        import subprocess

        assert commit != "unknown", "a build in a git checkout names its commit"
        r = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{commit}^{{commit}}"], capture_output=True)
        assert r.returncode == 0, f"{commit} is not a commit of {ROOT}"
    prog = "pdcal" if Path(cli).name == "pdcal" else "pdcal_cpp"
    r = run([cli, "--version"])
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout == f"{prog} {m.group(1)} (git {commit})\n"
    assert "--version" in run([cli, "--help"]).stdout
