"""The house rules of docs/architecture.md: the layering of the engine's folders, checked on every
include, and the size limits (no source file over 800 lines, no function over 80) in cpp/,
bindings/ and python/."""
from __future__ import annotations

import csv
import importlib.util
import io
import subprocess
import sys
from pathlib import Path


ROOT = Path(__file__).resolve().parents[2]
MAX_FILE_LINES = 800
MAX_FUNCTION_LINES = 80
# Generated from the built module by scripts/gen-stubs.sh (tests/python/test_stubs.py), not written.
GENERATED = {"python/pdcal/_core.pyi"}
# The debts of the house issue (docs/architecture.md): none left since the planning split (issue
# 21). A test fails on any violation, and on an entry here that no longer occurs, so that a debt
# taken on must be named here and the list only shrinks.
KNOWN_UPWARD: set[tuple[str, str]] = set()
KNOWN_LONG_FILES: set[str] = set()
KNOWN_LONG_FUNCTIONS: set[tuple[str, str]] = set()


def _ratchet(found: dict, known: set, what: str) -> None:  # type: ignore[type-arg]
    """`found` maps each violation's key to its message: fails on a key not in `known`, and on a
    key of `known` that no longer occurs."""
    new = [found[k] for k in sorted(found) if k not in known]
    paid = sorted(known - set(found))
    assert not new, f"{what}:\n" + "\n".join(new)
    assert not paid, f"paid off, remove from the known list of tests/python/test_layering.py: {paid}"


def _checker():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("check_layering", ROOT / "scripts" / "check_layering.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_layering"] = module
    spec.loader.exec_module(module)
    return module


def test_the_doc_gives_every_folder_its_rank_in_the_order_of_the_issue() -> None:
    ranks, _ = _checker().read_layers()
    order = ["core", "model", "calib", "plan", "comp", "sim", "app", "c", "bindings"]
    assert sorted(ranks, key=lambda f: (ranks[f], order.index(f))) == order
    assert ranks["core"] < ranks["model"] < ranks["calib"] <= ranks["plan"] == ranks["comp"] < ranks["sim"]
    assert ranks["sim"] < ranks["app"] == ranks["c"] < ranks["bindings"]


def test_no_include_runs_upward() -> None:
    check = _checker()
    ranks, headers = check.read_layers()
    violations, problems = check.check(ranks, headers)
    assert not problems, "\n".join(problems)
    _ratchet({(v.path, v.include): str(v) for v in violations}, KNOWN_UPWARD, "includes that run upward")


def test_an_upward_include_is_reported_with_its_file_and_line(tmp_path: Path) -> None:
    check = _checker()
    ranks, headers = check.read_layers()
    (tmp_path / "cpp" / "include" / "pdcal").mkdir(parents=True)
    (tmp_path / "cpp" / "core").mkdir()
    (tmp_path / "cpp" / "include" / "pdcal" / "mechanism.hpp").write_text("#pragma once\n")
    (tmp_path / "cpp" / "core" / "grid.hpp").write_text(
        '#pragma once\n#include <vector>\n#include "pdcal/mechanism.hpp"\n')
    only = {"mechanism.hpp": headers["mechanism.hpp"]}
    violations, problems = check.check(ranks, only, root=tmp_path)
    assert not problems
    assert [str(v) for v in violations] == [
        'cpp/core/grid.hpp:3: core includes model ("pdcal/mechanism.hpp"), against the layering '
        "of docs/architecture.md"]
    # a public header left out of the doc's table is a problem of its own
    (tmp_path / "cpp" / "include" / "pdcal" / "new_thing.hpp").write_text("#pragma once\n")
    _, problems = check.check(ranks, only, root=tmp_path)
    assert problems == ["cpp/include/pdcal/new_thing.hpp: not in the table 'Public headers' of "
                        "docs/architecture.md", "cpp/include/pdcal/new_thing.hpp: its folder ? has no "
                        "rank in docs/architecture.md"]


def _source_files() -> list[Path]:
    files = []
    for folder in ("cpp", "bindings", "python"):
        for path in sorted((ROOT / folder).rglob("*")):
            rel = path.relative_to(ROOT).as_posix()
            if path.is_file() and path.suffix in (".cpp", ".hpp", ".c", ".h", ".py", ".pyi") \
                    and rel not in GENERATED:
                files.append(path)
    return files


def test_no_source_file_is_over_800_lines() -> None:
    long = {p.relative_to(ROOT).as_posix(): f"{p.relative_to(ROOT)}: {n} lines" for p in _source_files()
            if (n := len(p.read_text(encoding="utf-8", errors="replace").splitlines())) > MAX_FILE_LINES}
    _ratchet(long, KNOWN_LONG_FILES, f"files over {MAX_FILE_LINES} lines")


def test_no_function_is_over_80_lines() -> None:
    files = [str(p.relative_to(ROOT)) for p in _source_files() if p.suffix != ".pyi"]
    out = subprocess.run([sys.executable, "-m", "lizard", "--csv", *files], cwd=ROOT,
                         capture_output=True, text=True, check=False).stdout
    long = {}
    for row in csv.reader(io.StringIO(out)):
        # NLOC, CCN, tokens, parameters, length, location, file, name, long name, start, end
        start, end = int(row[-2]), int(row[-1])
        if end - start + 1 > MAX_FUNCTION_LINES:
            long[(row[6], row[7])] = f"{row[6]}:{start}: {row[7]} is {end - start + 1} lines"
    assert len(out.splitlines()) > 500, "lizard measured too few functions: " + out[:300]
    _ratchet(long, KNOWN_LONG_FUNCTIONS, f"functions over {MAX_FUNCTION_LINES} lines")
