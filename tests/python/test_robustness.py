"""Files and runs that can be trusted: inputs are never modified, an output is whole or
absent even when the process is killed while writing it, two writers of the same output
never leave a mixture, outputs are byte-identical across runs and thread counts (but for
the keys that record how long a run took), and Python threads calling the engine at the
same time get the serial answers."""
from __future__ import annotations

import hashlib
import json
import signal
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pdcal
from pdcal import _files, campaign
from conftest import DATA, cli_path, run

CPP = cli_path("pdcal_cpp")

# Keys that record how a run went rather than what it found (docs: README "Determinism").
RUN_KEYS = {"time_s", "timings", "threads"}


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _run_key(k: str) -> bool:
    return k in RUN_KEYS or k.endswith("time_s")


def _csv_without_run_columns(p: Path) -> list[list[str]]:
    rows = [ln.split(",") for ln in p.read_text().splitlines()]
    keep = [i for i, name in enumerate(rows[0]) if not _run_key(name)]
    return [[r[i] for i in keep] for r in rows]


def _strip(doc: Any) -> Any:
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if not _run_key(k)}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def _same_json(a: Path, b: Path) -> None:
    assert _strip(json.loads(a.read_text())) == _strip(json.loads(b.read_text()))


def _poses_csv(path: Path, X: np.ndarray) -> None:
    deg = np.column_stack([X[:, :3], np.degrees(X[:, 3:5])])
    path.write_text("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n" + "".join(",".join(f"{v:.6f}" for v in r) + "\n" for r in deg))


# ---- inputs are never modified ---------------------------------------------------------

def test_inputs_unchanged(tmp_path: Path) -> None:
    meas = tmp_path / "meas.csv"
    meas.write_bytes((DATA / "measurements.csv").read_bytes())
    mech = tmp_path / "mech.json"
    mech.write_text(pdcal.Mechanism().to_json())
    cand = tmp_path / "cand.csv"
    _poses_csv(cand, pdcal.workspace_grid()[::3000])
    targets = tmp_path / "t.csv"
    targets.write_text("tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,0,0\n")
    inputs = [meas, mech, cand, targets]
    before = [_sha(p) for p in inputs]
    d = str(tmp_path)
    for args in (["identify", str(meas), "--mechanism", str(mech), "-o", d + "/cal.json"],
                 ["plan", "-n", "8", "--method", "greedy", "--candidates", str(cand), "--mechanism", str(mech), "-o", d + "/p.csv"],
                 ["ik", "--poses", str(cand), "--mechanism", str(mech), "-o", d + "/q.csv"],
                 ["simulate", "--identify", str(cand), "--n-verify", "2", "--mechanism", str(mech), "-o", d + "/m2.csv"],
                 ["compensate", "--calibration", d + "/cal.json", "--targets", str(targets), "-o", d + "/c.csv"]):
        r = run([CPP, *args])
        assert r.returncode == 0, r.stderr
    assert [_sha(p) for p in inputs] == before


# ---- whole or absent -------------------------------------------------------------------

@pytest.fixture(scope="module")
def full_workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("ws") / "full.csv"
    r = run([CPP, "workspace", "--threads", "1", "-o", str(p)])
    assert r.returncode == 0, r.stderr
    return p


@pytest.mark.parametrize("delay", [0.05, 0.2, 0.5, 1.0, 2.0])
def test_killed_writer_leaves_whole_or_absent(delay: float, tmp_path: Path, full_workspace: Path) -> None:
    out = tmp_path / "big.csv"
    p = subprocess.Popen([CPP, "workspace", "--threads", "1", "-o", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()
    if out.exists():
        assert _sha(out) == _sha(full_workspace)


def test_two_writers_never_mix(tmp_path: Path) -> None:
    grid = pdcal.workspace_grid()
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    _poses_csv(a, grid[::4])
    _poses_csv(b, grid[1::4])
    ref = {}
    for src in (a, b):
        r = run([CPP, "ik", "--poses", str(src), "--threads", "1", "-o", str(tmp_path / f"ref_{src.stem}.csv")])
        assert r.returncode == 0, r.stderr
        ref[_sha(tmp_path / f"ref_{src.stem}.csv")] = src.name
    out = tmp_path / "same.csv"
    for _ in range(3):
        procs = [subprocess.Popen([CPP, "ik", "--poses", str(src), "--threads", "1", "-o", str(out)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for src in (a, b)]
        for p in procs:
            assert p.wait() == 0
        assert _sha(out) in ref
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_python_writers_never_mix(tmp_path: Path) -> None:
    out = tmp_path / "x.txt"
    texts = [str(i) * 2_000_000 for i in range(4)]
    with ThreadPoolExecutor(4) as ex:
        list(ex.map(lambda t: _files.write_text(out, t), texts * 2))
    assert out.read_text() in texts
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


# ---- determinism -----------------------------------------------------------------------

def _twice(tmp_path: Path, make: Any) -> list[Path]:
    """Runs make(dir, threads) for threads 1, 2 and 2 again; returns the three directories."""
    dirs = []
    for i, threads in enumerate((1, 2, 2)):
        d = tmp_path / f"run{i}"
        d.mkdir()
        make(d, threads)
        dirs.append(d)
    return dirs


def _cpp(*args: str) -> None:
    r = run([CPP, *args])
    assert r.returncode == 0, r.stderr


def test_deterministic_plan(tmp_path: Path) -> None:
    cand = tmp_path / "cand.csv"
    _poses_csv(cand, pdcal.workspace_grid()[::600])
    dirs = _twice(tmp_path, lambda d, t: _cpp("plan", "-n", "8", "--index", "O1", "--candidates", str(cand),
                                             "--threads", str(t), "-o", str(d / "plan.csv")))
    for d in dirs[1:]:
        assert (d / "plan.csv").read_bytes() == (dirs[0] / "plan.csv").read_bytes()
        _same_json(d / "plan.json", dirs[0] / "plan.json")


@pytest.mark.parametrize("method", ["linear", "bundle"])
def test_deterministic_identify(method: str, tmp_path: Path) -> None:
    dirs = _twice(tmp_path, lambda d, t: _cpp("identify", str(DATA / "measurements.csv"), "--method", method,
                                             "--threads", str(t), "-o", str(d / "cal.json")))
    for d in dirs[1:]:
        _same_json(d / "cal.json", dirs[0] / "cal.json")


def test_deterministic_simulate(tmp_path: Path) -> None:
    dirs = _twice(tmp_path, lambda d, t: _cpp("simulate", "--n-identify", "12", "--n-verify", "4", "--seed", "9",
                                             "--threads", str(t), "-o", str(d / "m.csv"), "--truth", str(d / "t.json")))
    for d in dirs[1:]:
        assert (d / "m.csv").read_bytes() == (dirs[0] / "m.csv").read_bytes()
        assert (d / "t.json").read_bytes() == (dirs[0] / "t.json").read_bytes()


def test_deterministic_study(tmp_path: Path) -> None:
    pd = cli_path("pdcal")

    def make(d: Path, t: int) -> None:
        r = run([pd, "study", "--runs", "1", "--n-identify", "12", "--n-verify", "4", "--methods", "linear",
                 "--noises", "point", "--no-plots", "--threads", str(t), "--out", str(d)])
        assert r.returncode == 0, r.stderr

    dirs = _twice(tmp_path, make)
    for d in dirs[1:]:
        for f in sorted(dirs[0].iterdir()):
            if f.suffix == ".json":
                _same_json(d / f.name, f)
            elif f.suffix == ".csv":
                assert _csv_without_run_columns(d / f.name) == _csv_without_run_columns(f), f.name
            else:
                assert (d / f.name).read_bytes() == f.read_bytes(), f.name


# ---- Python threads --------------------------------------------------------------------

def test_python_threads_match_serial() -> None:
    grid = pdcal.workspace_grid()
    jobs = [(grid[i::97][:400], pdcal.random_errors(i + 1)) for i in range(6)]

    def work(job: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X, e = job
        r = pdcal.ik(X, errors=e, threads=1)
        f = pdcal.fk(r.q, errors=e, threads=1)
        c = campaign.compensate(pdcal.tool_pose(np.column_stack([X, r.gamma]))[:, :5], errors=e)
        return r.q, f.X, c.q

    serial = [work(j) for j in jobs]
    with ThreadPoolExecutor(4) as ex:
        parallel = list(ex.map(work, jobs * 2))
    for got, want in zip(parallel, serial * 2):
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


def test_python_threads_identify_match_serial() -> None:
    serial = pdcal.identify(str(DATA / "measurements.csv"), method="linear").errors
    with ThreadPoolExecutor(3) as ex:
        results = list(ex.map(lambda _: pdcal.identify(str(DATA / "measurements.csv"), method="linear").errors, range(3)))
    for r in results:
        np.testing.assert_array_equal(r, serial)


def test_gil_released() -> None:
    """Another Python thread runs while the engine works (the GIL is released)."""
    grid = pdcal.workspace_grid()
    ticks = []
    stop = threading.Event()

    def ticker() -> None:
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        pdcal.ik(grid, threads=1)
        pdcal.ik(grid, threads=1)
    finally:
        stop.set()
        t.join()
    assert len(ticks) > 5
