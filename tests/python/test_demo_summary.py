"""Behaviour stays: the demo with the same seed writes the same numbers.

`run_demo` goes through the whole campaign (plan by SFFS, simulate, identify with all three
methods, compensate, verify, report); its summary numbers are compared with the ones saved in
data/demo_summary.json: the mean errors before and after per method and set, the plan (index
value, rank, the configurations chosen, the identifiable errors) and the bundle calibration
(rank, identified set, the 44 errors). Integers and names must be equal, numbers equal to
1e-9 relative.

The `small` case (planning over 2,000 seeded grid configurations) runs in the suite; the
`full` case is `pdcal demo` itself (the whole 304,920-configuration grid, minutes on a shared
machine) and runs when PDCAL_TEST_FULL_DEMO=1. After an intended change of the numbers:
`python tests/python/test_demo_summary.py --write [small|full]`.
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import pytest

SAVED = Path(__file__).resolve().parent / "data" / "demo_summary.json"
# The demo's options for each case (`pdcal demo` defaults; `small` plans over fewer candidates).
CASES: dict[str, dict[str, Any]] = {
    "small": {"seed": 7, "n": 30, "n_verify": 20, "noise": "point", "candidates": 2000, "index": "I"},
    "full": {"seed": 7, "n": 30, "n_verify": 20, "noise": "point", "candidates": None, "index": "I"},
}
RTOL = 1e-9
ATOL = 1e-12  # for numbers that are zero up to rounding


def summarise(out: Path) -> dict[str, Any]:
    """The numbers of a demo's output folder that must not change."""
    demo = json.loads((out / "demo_summary.json").read_text())
    plan = json.loads((out / "plan.json").read_text())
    cal = json.loads((out / "calibration.json").read_text())
    return {
        "rows": [{"stage": r[0], "set": r[1], "position_mm": r[2], "orientation_deg": r[3],
                  "alpha_beta_deg": r[4]} for r in demo["rows"]],
        "plan": {k: plan[k] for k in ("index", "value_unscaled", "rank", "n_candidates", "selected",
                                      "identifiable", "redundant")},
        "calibration": {
            "method": cal["method"],
            "rank": cal["residuals"]["rank"],
            "identified": sorted(k for k, v in cal["identified"].items() if v),
            "errors": cal["errors"],
            "solver_iterations": cal["solver"]["iterations"],
            "rms_point_residual_mm": cal["residuals"]["rms_point_residual_mm"],
        },
    }


def run_case(name: str, out: Path) -> dict[str, Any]:
    os.environ.setdefault("MPLBACKEND", "Agg")
    from pdcal.demo import run_demo

    run_demo(out, **CASES[name])
    return summarise(out)


def compare(got: Any, want: Any, where: str = "summary") -> list[str]:
    """Differences between two summaries: exact for names, flags and integers, RTOL for floats."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or sorted(got) != sorted(want):
            return [f"{where}: keys {sorted(got) if isinstance(got, dict) else got!r} != {sorted(want)}"]
        return [d for k in want for d in compare(got[k], want[k], f"{where}.{k}")]
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{where}: {got!r} != {want!r}"]
        return [d for i, (g, w) in enumerate(zip(got, want)) for d in compare(g, w, f"{where}[{i}]")]
    if isinstance(want, float) and isinstance(got, (int, float)) and not isinstance(got, bool):
        if math.isclose(got, want, rel_tol=RTOL, abs_tol=ATOL):
            return []
        return [f"{where}: {got!r} != {want!r} (relative {abs(got - want) / max(abs(want), 1e-300):.2e})"]
    return [] if type(got) is type(want) and got == want else [f"{where}: {got!r} != {want!r}"]


def check(name: str, tmp_path: Path) -> None:
    want = json.loads(SAVED.read_text())[name]
    got = run_case(name, tmp_path / "demo")
    diffs = compare(got, want["summary"])
    assert not diffs, f"the demo ({name}) wrote other numbers:\n" + "\n".join(diffs[:20])


def test_demo_small_writes_the_saved_numbers(tmp_path: Path) -> None:
    check("small", tmp_path)


@pytest.mark.skipif(os.environ.get("PDCAL_TEST_FULL_DEMO") != "1",
                    reason="the full demo plans over 304,920 configurations; set PDCAL_TEST_FULL_DEMO=1")
def test_demo_full_writes_the_saved_numbers(tmp_path: Path) -> None:
    check("full", tmp_path)


def test_compare_sees_a_change() -> None:
    want = json.loads(SAVED.read_text())["small"]["summary"]
    assert compare(want, want) == []
    changed = json.loads(json.dumps(want))
    changed["rows"][1]["position_mm"] *= 1 + 1e-7
    changed["calibration"]["identified"] = changed["calibration"]["identified"][1:]
    assert len(compare(changed, want)) == 2


def write(names: list[str], out_root: Path) -> None:
    saved = json.loads(SAVED.read_text()) if SAVED.exists() else {}
    for name in names:
        saved[name] = {"options": CASES[name], "summary": run_case(name, out_root / name)}
    SAVED.parent.mkdir(parents=True, exist_ok=True)
    SAVED.write_text(json.dumps(saved, indent=1) + "\n")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] != "--write":
        sys.exit("usage: test_demo_summary.py --write [small|full ...]")
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        write(sys.argv[2:] or ["small"], Path(d))
