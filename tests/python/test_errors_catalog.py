"""Every entry of the errors catalog (tests/data/errors_catalog.json, rendered into
docs/errors.md) through every door: both CLIs (exit code, one line naming the problem,
nothing written, inputs unchanged), the Python API (PdcalError) and the C API."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pdcal
from conftest import ROOT, cli_path, run

sys.path.insert(0, str(Path(__file__).parent))
import errors_catalog as ec  # noqa: E402

ENTRIES = ec.entries()
IDS = [e["id"] for e in ENTRIES]


@pytest.fixture(scope="module")
def calibration(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid calibration file (the linear identification of data/tracker-sim-A)."""
    p = tmp_path_factory.mktemp("cal") / "cal.json"
    pdcal.save_calibration(pdcal.identify(str(ec.MEASUREMENTS), method="linear"), p)
    return p


def _digests(d: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.iterdir() if p.is_file()}


def _expected(entry: dict[str, Any], d: Path, prog: str, key: str = "message") -> str:
    return str(entry.get(key, entry["message"])).replace("{d}", str(d)).replace("{prog}", prog)


def test_catalog_is_large_and_doc_up_to_date() -> None:
    assert len(ENTRIES) >= 40
    assert len(set(IDS)) == len(IDS)
    r = run([sys.executable, str(ROOT / "scripts" / "render_errors_doc.py"), "--check"])
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_cli(entry: dict[str, Any], cli: str, tmp_path: Path, calibration: Path) -> None:
    args = ec.materialise(entry, tmp_path, calibration, pdcal.Mechanism().to_json())
    before = _digests(tmp_path)
    r = run([cli, *args], cwd=tmp_path)
    prog = Path(cli).name
    assert r.returncode == entry["exit"], r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"{prog}: error: "), lines[0]
    assert _expected(entry, tmp_path, prog) in lines[0]
    assert "Traceback" not in r.stderr
    assert _digests(tmp_path) == before, "an input was changed or an output written"


PY_ENTRIES = [e for e in ENTRIES if e.get("python")]


@pytest.mark.parametrize("entry", PY_ENTRIES, ids=[e["id"] for e in PY_ENTRIES])
def test_python_api(entry: dict[str, Any], tmp_path: Path, calibration: Path) -> None:
    ec.materialise(entry, tmp_path, calibration, pdcal.Mechanism().to_json())
    before = _digests(tmp_path)
    scope = {"pdcal": pdcal, "np": np, "d": str(tmp_path), "CAL": str(calibration)}
    with pytest.raises(pdcal.PdcalError) as ex:
        eval(entry["python"], scope)  # noqa: S307 - the catalog's own expressions
    assert _expected(entry, tmp_path, "pdcal", "python_message") in str(ex.value)
    assert _digests(tmp_path) == before


C_ENTRIES = [e for e in ENTRIES if e.get("c")]


def _c_create() -> str | None:
    for p in (ROOT / "build" / "cpp" / "cpp" / "c" / "pdcal_c_create", ROOT / "build" / "cpp" / "pdcal_c_create"):
        if p.exists():
            return str(p)
    return os.environ.get("PDCAL_C_CREATE")


@pytest.mark.parametrize("entry", C_ENTRIES, ids=[e["id"] for e in C_ENTRIES])
def test_c_api(entry: dict[str, Any], tmp_path: Path, calibration: Path) -> None:
    exe = _c_create()
    if not exe:
        pytest.skip("pdcal_c_create is not built (build/cpp: make test-cpp)")
    ec.materialise(entry, tmp_path, calibration, pdcal.Mechanism().to_json())
    name = "m.json" if entry["c"] == "mechanism" else "c.json"
    path = str(tmp_path / name)
    args = [path, "-"] if entry["c"] == "mechanism" else ["-", path]
    r = subprocess.run([exe, *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert _expected(entry, tmp_path, "pdcal_c_create", "c_message") in r.stderr


def test_c_api_accepts_good_files(calibration: Path, tmp_path: Path) -> None:
    exe = _c_create()
    if not exe:
        pytest.skip("pdcal_c_create is not built")
    m = tmp_path / "m.json"
    m.write_text(pdcal.Mechanism().to_json())
    r = subprocess.run([exe, str(m), str(calibration)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("exc, code, line", [
    (RuntimeError("boom"), 3, "pdcal: internal error: RuntimeError: boom"),
    (pdcal.PdcalError("x.csv:3: bad"), 2, "pdcal: error: x.csv:3: bad"),
    (OSError("disk full"), 2, "pdcal: error: disk full"),
    (MemoryError(), 2, "pdcal: error: out of memory (an input or a count too large?)"),
])
def test_python_cli_door(exc: BaseException, code: int, line: str, monkeypatch: pytest.MonkeyPatch,
                         capsys: pytest.CaptureFixture[str]) -> None:
    """The Python CLI's own subcommands: bad input exit 2, anything else exit 3, one line."""
    from pdcal import cli

    def fail(args: list[str]) -> int:
        raise exc

    monkeypatch.setattr(cli, "_run", fail)
    assert cli.main(["study"]) == code
    assert capsys.readouterr().err.strip() == line.strip()
