"""The catalog of bad inputs (tests/data/errors_catalog.json): loading it and making an
entry's files. docs/errors.md is rendered from it (scripts/render_errors_doc.py)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
CATALOG = ROOT / "tests" / "data" / "errors_catalog.json"
MEASUREMENTS = ROOT / "data" / "tracker-sim-A" / "measurements.csv"


def entries() -> list[dict[str, Any]]:
    return list(json.loads(CATALOG.read_text())["entries"])


def _edit(doc: dict[str, Any], key: str, value: Any) -> str:
    *parents, last = key.split(".")
    node = doc
    for p in parents:
        node = node[p]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return json.dumps(doc, indent=2)


def _measurements(spec: dict[str, Any]) -> str:
    lines = MEASUREMENTS.read_text().splitlines(keepends=True)
    if "head" in spec:
        lines = lines[: spec["head"]]
    if "only_set" in spec:
        lines = lines[:1] + [ln for ln in lines[1:] if ln.startswith(spec["only_set"] + ",")]
    text = "".join(lines)
    if "replace" in spec:
        old, new = spec["replace"]
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def file_text(spec: Any, calibration: Path, mechanism_json: str) -> str:
    """The text of one of an entry's files: given literally, or made from a valid file."""
    if isinstance(spec, str):
        return spec
    if "mechanism_edit" in spec:
        return _edit(json.loads(mechanism_json), *spec["mechanism_edit"])
    if "calibration_edit" in spec:
        return _edit(json.loads(calibration.read_text()), *spec["calibration_edit"])
    if spec.get("from") == "cal":
        return calibration.read_text()
    return _measurements(spec)


def materialise(entry: dict[str, Any], d: Path, calibration: Path, mechanism_json: str) -> list[str]:
    """Writes the entry's files into d; returns its command-line arguments."""
    for name, spec in entry["files"].items():
        (d / name).write_text(file_text(spec, calibration, mechanism_json), encoding="utf-8", errors="surrogateescape")
    return [a.replace("{d}", str(d)) for a in entry["args"]]
