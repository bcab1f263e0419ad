"""The type stub of pdcal._core (python/pdcal/_core.pyi, checked by mypy) must be the generator's
output for the built module, word for word: no hand edits."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

from pdcal import _core

ROOT = Path(__file__).resolve().parents[2]
STUB = ROOT / "python" / "pdcal" / "_core.pyi"
GENERATOR = ROOT / "scripts" / "gen-stubs.sh"
REGENERATE = "rebuild (make setup), then regenerate the stub: bash scripts/gen-stubs.sh"


def test_stub_is_the_generators_output_for_the_built_module(tmp_path: Path) -> None:
    out = tmp_path / "_core.pyi"
    env = dict(os.environ, PYTHON=sys.executable)  # the interpreter (and so the module) under test
    r = subprocess.run(["bash", str(GENERATOR), str(out)], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, f"{GENERATOR.name} failed: {r.stdout}{r.stderr}"
    generated, committed = out.read_text(), STUB.read_text()
    if generated != committed:
        import difflib

        diff = "".join(list(difflib.unified_diff(committed.splitlines(True), generated.splitlines(True),
                                                 "committed", "generated"))[:40])
        raise AssertionError(f"python/pdcal/_core.pyi is not the stub of the built module; {REGENERATE}\n{diff}")


def test_stub_lists_every_public_name() -> None:
    tree = ast.parse(STUB.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    runtime = {n for n in dir(_core) if not n.startswith("_")}
    missing = sorted(runtime - names)
    assert not missing, f"{REGENERATE}: missing {missing}"
    stale = sorted(n for n in names - runtime if not n.startswith("_"))
    assert not stale, f"the stub names what the module lacks: {stale}"
    assert "__git_commit__" in names and "__version__" in names
