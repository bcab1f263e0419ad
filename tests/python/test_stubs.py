"""The type stub of pdcal._core (python/pdcal/_core.pyi, checked by mypy) must describe the module."""
from __future__ import annotations

import ast
from pathlib import Path

from pdcal import _core

STUB = Path(__file__).resolve().parents[2] / "python" / "pdcal" / "_core.pyi"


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
    assert not missing, f"regenerate the stub (scripts/gen-stubs.sh): missing {missing}"
    stale = sorted(n for n in names - runtime if not n.startswith("_"))
    assert not stale, f"the stub names what the module lacks: {stale}"
