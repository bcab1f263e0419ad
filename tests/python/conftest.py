from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Sequence

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "tracker-sim-A"
BIN = Path(sys.executable).parent


def cli_path(name: str) -> str:
    if name == "pdcal_cpp" and os.environ.get("PDCAL_CPP"):  # another build's, e.g. the sanitized one
        return os.environ["PDCAL_CPP"]
    p = BIN / name
    if p.exists():
        return str(p)
    found = shutil.which(name)
    assert found, f"{name} is not installed next to {sys.executable}"
    return found


def run(cmd: Sequence[str], cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(list(cmd), capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


@pytest.fixture(params=["pdcal", "pdcal_cpp"])
def cli(request: pytest.FixtureRequest) -> str:
    """Each CLI test runs against both CLIs."""
    return cli_path(str(request.param))
