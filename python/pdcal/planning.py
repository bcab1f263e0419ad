"""Measurement planning (paper Section 4) on the real mechanism (mm, rad).

``plan`` chooses n configurations of the candidate set (default: the workspace grid,
304,920) by Sequential Forward Floating Search (or greedy / exchange) on an observability
index of the identification Jacobian restricted to the identifiable errors, and returns them
in the order to run them (a nearest-neighbour tour in actuator space from the home pose).
The engine does the work (``_core.plan``); this module orchestrates, shows progress and
plots: the index per cycle (like the paper's Fig. 14) and the chosen positions and
orientations (Fig. 15).
"""
from __future__ import annotations

import json

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core, progress
from ._convert import Choice, choice, options, rows
from ._files import write_text
from .mechanism import DescribedMechanism, Mechanism
from ._plots import pyplot, save

PathLike = Union[str, "os.PathLike[str]"]

#: Names of the choices, in the engine's order (method "random": the seeded baseline, not a search).
INDICES = tuple(str(v) for v in _core.ObservabilityIndex.__members__.values())
METHODS = tuple(str(v).lower() for v in _core.PlanMethod.__members__.values()) + ("random",)
SCALINGS = tuple(str(v) for v in _core.PlanScaling.__members__.values())


@dataclass
class Plan:
    """A plan: the chosen configurations in run order, and how they were chosen."""

    index: str  # OT, O1..O5, I
    value: float  # the index of the chosen set (on the scaled Jacobian the search used)
    value_unscaled: float  # the same on the unscaled Jacobian (mm, rad)
    rank: int
    method: str  # SFFS, Greedy, Exchange
    model: str
    jacobian: str  # paper | exact
    scaling: str  # none | rms | expected
    column_keys: list[str]  # identifiable errors ("g1_mm", ...)
    column_scales: np.ndarray
    redundant: list[str]
    candidates: str  # "workspace grid" or the file
    n_candidates: int
    selected: np.ndarray  # candidate indices in order of selection
    run_order: np.ndarray  # positions in `selected`, in the order to run
    candidate: np.ndarray  # candidate index of each run-order row
    poses: np.ndarray  # (n, 5) x, y, z, alpha, beta in run order (mm, rad)
    gamma: np.ndarray  # (n,) parasitic rotation (rad)
    q: np.ndarray  # (n, 5) nominal actuator commands g1..g5 (mm)
    history: list[dict[str, Any]]  # per cycle: cycle, set_size, index_after_add, index_best_delete, deleted
    exact_evaluations: int
    pruned: int
    travel_run_order_mm: float
    travel_selection_order_mm: float
    timings: dict[str, float]
    csv: str
    json: str
    text: str
    # predicted mean error after calibration: position_mm, orientation_deg, lever_mm, repeats, ...
    predicted: dict[str, Any] = field(default_factory=dict)
    certificate: Optional[dict[str, Any]] = None  # O1, I: the relaxation's efficiency and bound
    target_error: Optional[dict[str, Any]] = None  # target_mm, n, n_min
    files: list[str] = field(default_factory=list)

    @staticmethod
    def from_run(r: _core.PlanRun, text: Optional[str] = None) -> "Plan":
        """The engine's PlanRun (``text``: the terminal summary, default the run's)."""
        ik = np.asarray(r.ik, dtype=float).reshape(-1, 6)
        return Plan(index=r.index, value=r.result.index_value, value_unscaled=r.index_value_unscaled,
                    rank=r.result.rank, method=r.method, model=r.model, jacobian=r.jacobian, scaling=r.scaling,
                    column_keys=list(r.column_keys), column_scales=np.asarray(r.column_scales, dtype=float),
                    redundant=list(r.redundant), candidates=r.candidates_source, n_candidates=r.n_candidates,
                    selected=np.asarray(r.result.selected, dtype=int), run_order=np.asarray(r.run_order, dtype=int),
                    candidate=np.asarray(r.candidate, dtype=int), poses=np.asarray(r.poses, dtype=float).reshape(-1, 5),
                    gamma=ik[:, 0].copy(), q=ik[:, 1:].copy(), history=[_cycle(c) for c in r.result.cycles],
                    exact_evaluations=r.result.exact_evaluations, pruned=r.result.pruned,
                    travel_run_order_mm=r.travel_run_order_mm, travel_selection_order_mm=r.travel_selection_order_mm,
                    timings=dict(r.timings), csv=r.csv, json=r.json, text=r.text if text is None else text,
                    **_design_fields(json.loads(r.json)))

    @property
    def n(self) -> int:
        return int(self.poses.shape[0])

    def selection_poses(self) -> np.ndarray:
        """The poses in order of selection (n, 5)."""
        out = np.empty_like(self.poses)
        out[self.run_order] = self.poses
        return out

    def write(self, csv_path: PathLike, json_path: Optional[PathLike] = None) -> list[str]:
        """PLAN.csv (and the summary JSON, default: next to it with .json), each written whole."""
        csv_path = Path(csv_path)
        json_path = Path(json_path) if json_path is not None else csv_path.with_suffix(".json")
        for p, text in ((csv_path, self.csv), (json_path, self.json)):
            write_text(p, text)
        return [str(csv_path), str(json_path)]


def _design_fields(d: dict[str, Any]) -> dict[str, Any]:
    """The predicted error, certificate and target of a plan summary JSON."""
    return {"predicted": dict(d.get("predicted_error") or {}), "certificate": d.get("certificate"),
            "target_error": d.get("target_error")}


def _cycle(c: _core.PlanCycle) -> dict[str, Any]:
    """A search cycle as the plan summary JSON has it."""
    return {k: getattr(c, k) for k in ("cycle", "set_size", "index_after_add", "index_best_delete", "deleted")}


def _progress_callbacks(n: int, index: str, show: bool) -> tuple[Any, Optional[Callable[..., None]],
                                                                  Optional[Callable[..., None]]]:
    bar = progress.bar(n, "plan", unit="cfg")
    if not (show and progress.enabled()):
        return bar, None, None
    label = index.upper()

    def on_progress(cycle: int, set_size: int, value: float, action: str) -> None:
        bar.n = set_size
        bar.set_postfix_str(f"cycle {cycle} {action} {label}={value:.5g}", refresh=False)
        bar.refresh()

    def on_stage(stage: str, detail: str) -> None:
        bar.set_description_str(f"plan: {stage}")
        bar.set_postfix_str(detail, refresh=False)
        bar.refresh()

    return bar, on_progress, on_stage


def _read_candidates(path: PathLike) -> np.ndarray:
    from .campaign import read_targets

    return read_targets(path)


def plan_setup(n: Optional[int] = None, *, index: Optional[Choice] = None, method: Optional[Choice] = None,
               model: Optional[Choice] = None, scaling: Optional[Choice] = None, jacobian: Optional[str] = None,
               threads: Optional[int] = None, seed: Optional[int] = None, lever_mm: Optional[float] = None,
               repeats: Optional[int] = None, target_error_mm: Optional[float] = None,
               certificate: Optional[bool] = None) -> _core.PlanSetup:
    """The engine's PlanSetup; arguments left None keep the engine's defaults (30
    configurations, OT, SFFS, the paper model, no scaling, the auto Jacobian, all cores, the
    I index's 100 mm lever and 3 repeats, the certificate). method "random": the seeded baseline."""
    random = method is not None and not isinstance(method, _core.PlanMethod) and str(method).lower() == "random"
    s = options(_core.PlanSetup(), n=n, index=index, method=None if random else method, model=model,
                scaling=scaling, jacobian=jacobian, threads=threads, seed=seed, random=random or None,
                target_error_mm=target_error_mm, certificate=certificate)
    s.design = options(s.design, lever_mm=lever_mm, repeats=repeats)
    return s


def plan(n: Optional[int] = None, *, index: Optional[Choice] = None, method: Optional[Choice] = None,
         candidates: Optional[Union[np.ndarray, PathLike]] = None, model: Optional[Choice] = None,
         scaling: Optional[Choice] = None, jacobian: Optional[str] = None, mechanism: Optional[Mechanism] = None,
         threads: Optional[int] = None, seed: Optional[int] = None, show_progress: bool = True,
         lever_mm: Optional[float] = None, repeats: Optional[int] = None, target_error_mm: Optional[float] = None,
         certificate: Optional[bool] = None, drift_check_every: int = 0) -> Plan:
    """Chooses n configurations of `candidates` (N x 5, mm and rad, or a CSV with
    x_mm..beta_deg; None: the mechanism's workspace grid). method: sffs, greedy, exchange, or
    random (n candidates drawn with `seed`: the baseline). drift_check_every K > 0: the plan's
    CSV gets the home pose (drift_check 1) every K configurations, first and last, as
    ``pdcal plan --drift-check-every``. See :func:`plan_setup`."""
    if drift_check_every < 0:
        raise _core.PdcalError(f"drift_check_every: must be >= 0, got {drift_check_every}")
    if isinstance(mechanism, DescribedMechanism):
        raise _core.PdcalError(f"mechanism: {mechanism.name} is a described mechanism: plan it with "
                               f"DescribedMechanism.plan(n, index=..., ...) (docs/mechanisms.md)")
    mech = mechanism if mechanism is not None else Mechanism()
    s = plan_setup(n, index=index, method=method, model=model, scaling=scaling, jacobian=jacobian, threads=threads,
                   seed=seed, lever_mm=lever_mm, repeats=repeats, target_error_mm=target_error_mm,
                   certificate=certificate)
    cand: Optional[np.ndarray] = None
    if candidates is not None:
        if isinstance(candidates, (str, os.PathLike)):
            s.candidates_source = str(candidates)
            cand = _read_candidates(candidates)
        else:
            s.candidates_source = "candidates"
            cand = rows(candidates, "candidates")
    bar, on_progress, on_stage = _progress_callbacks(s.n, str(s.index), show_progress)
    try:
        r = _core.plan(mech, cand, s, on_progress, on_stage)
    finally:
        bar.close()
    p = Plan.from_run(r)
    if drift_check_every > 0:
        p.csv = _core.plan_with_drift_checks(p.csv, mech, drift_check_every)
    return p


def stacked_jacobian(poses: np.ndarray, columns: Optional[list[str]] = None, *, model: Choice = "paper",
                     mechanism: Optional[Mechanism] = None, jacobian: str = "auto", threads: int = 0) -> np.ndarray:
    """The stacked (6N x k) identification Jacobian of poses (N x 5) at the nominal machine,
    on the errors named by `columns` (keys or bare names; None: all 44)."""
    mech = mechanism if mechanism is not None else Mechanism()
    m = choice(_core.StructuralModel, model)
    if jacobian == "auto":
        jac = _core.JacobianMethod.Paper if m == _core.StructuralModel.Paper else _core.JacobianMethod.Exact
    else:
        jac = choice(_core.JacobianMethod, jacobian)
    cols: list[int] = []
    if columns is not None:
        names = list(_core.error_names())
        for c in columns:
            bare = c.rsplit("_", 1)[0] if c.endswith(("_mm", "_deg")) else c
            if bare not in names:
                raise _core.PdcalError(f"columns: unknown error '{c}'")
            cols.append(names.index(bare))
    return np.asarray(_core.identification_jacobians(mech, rows(poses, "poses"), m, jac, cols, threads))


# ---- what planning buys: study runs, planned against random ----------------------------------

def _read_runs(paths: list[PathLike]) -> list[dict[str, Any]]:
    import csv

    rows: list[dict[str, Any]] = []
    for p in paths:
        f = Path(p)
        if f.is_dir():
            f = f / "study_runs.csv"
        if not f.is_file():
            raise _core.PdcalError(f"{f}: no such study runs file (pdcal study --out DIR writes DIR/study_runs.csv)")
        with open(f, newline="") as fh:
            rows.extend(csv.DictReader(fh))
    if not rows:
        raise _core.PdcalError(f"no study runs in {', '.join(str(p) for p in paths)}")
    return rows


def study_comparison(arms: dict[str, list[PathLike]], *, set_name: str = "verify",
                     compensation: str = "model") -> tuple[list[dict[str, Any]], str]:
    """Mean (and standard deviation over the runs) of the after-calibration errors on a set,
    per arm (e.g. {"planned": [dir], "random": [dir1, dir2, ...]}), noise and identification
    method, from the ``study_runs.csv`` of ``pdcal study --out DIR`` runs. Returns the rows and
    a Markdown table."""
    keys = ("after_mean_position_mm", "after_mean_orientation_deg", "after_max_position_mm",
            "after_max_orientation_deg")
    data = {arm: _read_runs(paths) for arm, paths in arms.items()}
    combos: list[tuple[str, str]] = []
    for rows in data.values():
        for r in rows:
            c = (r["noise"], r["method"])
            if c not in combos:
                combos.append(c)
    out: list[dict[str, Any]] = []
    for noise, method in combos:
        for arm, rows in data.items():
            sel = [r for r in rows if r["noise"] == noise and r["method"] == method and r["set"] == set_name
                   and r["compensation"] == compensation]
            if not sel:
                continue
            row: dict[str, Any] = {"noise": noise, "method": method, "arm": arm, "runs": len(sel)}
            for k in keys:
                v = np.array([float(r[k]) for r in sel])
                row[k] = float(v.mean())
                row[k + "_sd"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
            out.append(row)
    # Markdown: one row per (noise, method), one column per arm: "position mm / orientation deg".
    arm_names = list(arms)
    lines = ["| noise | identification | " + " | ".join(arm_names) + " |",
             "|---|---|" + "---|" * len(arm_names)]
    for noise, method in combos:
        cells = []
        for arm in arm_names:
            found = [x for x in out if x["noise"] == noise and x["method"] == method and x["arm"] == arm]
            if not found:
                cells.append("-")
                continue
            hit = found[0]
            cells.append(f"{hit['after_mean_position_mm']:.4f} ± {hit['after_mean_position_mm_sd']:.4f} mm / "
                         f"{hit['after_mean_orientation_deg']:.4f} ± {hit['after_mean_orientation_deg_sd']:.4f} deg")
        lines.append(f"| {noise} | {method} | " + " | ".join(cells) + " |")
    return out, "\n".join(lines) + "\n"


# ---- plots -------------------------------------------------------------------------------


def _history_bound(p: Plan) -> Optional[np.ndarray]:
    """Per cycle, the relaxation's bound on the index of any set of that cycle's size: I at
    least bound_per_n / m, O1 at most sqrt(m) bound_per_n; None without a certificate."""
    c = p.certificate
    if not c or c.get("bound_per_n") is None:
        return None
    m = np.array([h["set_size"] for h in p.history], dtype=float)
    b = float(c["bound_per_n"])
    return b / m if p.index == "I" else np.sqrt(m) * b


def plot_history(p: Plan, path: PathLike) -> str:
    """The index per cycle (the paper's Fig. 14): O(Q_k) after each cycle's addition and
    O(Q_k \\ X-) of the best deletion tried; deletions marked."""
    plt = pyplot()
    cyc = np.array([h["cycle"] for h in p.history], dtype=float)
    add = np.array([np.nan if h["index_after_add"] is None else h["index_after_add"] for h in p.history], dtype=float)
    dele = np.array([np.nan if h["index_best_delete"] is None else h["index_best_delete"] for h in p.history],
                    dtype=float)
    deleted = np.array([bool(h["deleted"]) for h in p.history])
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(cyc, add, "o-", ms=3, label=f"{p.index}(Q_k) after the addition")
    ok = np.isfinite(dele)
    if ok.any():
        ax.plot(cyc[ok], dele[ok], "s--", ms=3, label=f"{p.index}(Q_k \\ X-), best deletion")
    if deleted.any():
        ax.plot(cyc[deleted], dele[deleted], "rx", ms=8, label="deletion made")
    bound = _history_bound(p)
    if bound is not None:
        ax.plot(cyc, bound, ":", color="k", lw=1.2,
                label="best possible design of that size (relaxation: " + ("lower" if p.index == "I" else "upper")
                + " bound)")
    vals = np.concatenate([add[np.isfinite(add)], dele[np.isfinite(dele)]])
    if vals.size and np.all(vals > 0) and vals.max() / vals.min() > 20:
        ax.set_yscale("log")
    ax.set_xlabel("cycle")
    ax.set_ylabel(f"{p.index} ({'minimised' if p.index in ('OT', 'I') else 'maximised'})")
    ax.set_title(f"{p.method} on {p.index}: {p.n} of {p.n_candidates} configurations, final {p.value:.4g}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path, 120)


def plot_configurations(p: Plan, path: PathLike, mechanism: Optional[Mechanism] = None) -> str:
    """The chosen configurations (the paper's Fig. 15): positions in the workspace box (3D,
    numbered in run order) and the alpha-beta orientations."""
    plt = pyplot()
    mech = mechanism if mechanism is not None else Mechanism()
    grid = np.asarray(_core.workspace_grid(mech))
    lo, hi = grid.min(axis=0), grid.max(axis=0)
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    x, y, z = p.poses[:, 0], p.poses[:, 1], p.poses[:, 2]
    ax.scatter(x, y, z, c=np.arange(p.n), cmap="viridis", s=25, depthshade=False)
    ax.plot(x, y, z, "-", color="0.6", lw=0.6)
    for i in range(p.n):
        ax.text(x[i], y[i], z[i], str(i + 1), fontsize=6)
    # The workspace box.
    cx, cy, cz = (lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])
    for a in cx:
        for b in cy:
            ax.plot([a, a], [b, b], cz, color="0.8", lw=0.7)
    for a in cx:
        for c in cz:
            ax.plot([a, a], cy, [c, c], color="0.8", lw=0.7)
    for b in cy:
        for c in cz:
            ax.plot(cx, [b, b], [c, c], color="0.8", lw=0.7)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title("positions (run order)")
    ax2 = fig.add_subplot(1, 2, 2)
    ad, bd = np.degrees(p.poses[:, 3]), np.degrees(p.poses[:, 4])
    ax2.add_patch(plt.Rectangle((np.degrees(lo[3]), np.degrees(lo[4])), np.degrees(hi[3] - lo[3]),
                                np.degrees(hi[4] - lo[4]), fill=False, ec="0.7"))
    # Several configurations may share an orientation: jitter-free, sized by multiplicity.
    pts, counts = np.unique(np.round(np.c_[ad, bd], 6), axis=0, return_counts=True)
    ax2.scatter(pts[:, 0], pts[:, 1], s=25 * counts, alpha=0.7)
    for (a_, b_), c in zip(pts, counts):
        if c > 1:
            ax2.annotate(str(c), (a_, b_), fontsize=7, ha="center", va="center")
    pad = 0.5
    ax2.set_xlim(np.degrees(lo[3]) - pad, np.degrees(hi[3]) + pad)
    ax2.set_ylim(np.degrees(lo[4]) - pad, np.degrees(hi[4]) + pad)
    ax2.set_xlabel("alpha (deg)")
    ax2.set_ylabel("beta (deg)")
    ax2.set_aspect("equal")
    ax2.set_title("orientations (marker size: configurations)")
    ax2.grid(True, alpha=0.3)
    return save(fig, path, 120)


def plot_plan(p: Plan, out_dir: PathLike, mechanism: Optional[Mechanism] = None) -> list[str]:
    """Both plots as PNG into out_dir (created): plan_history.png, plan_configurations.png."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return [plot_history(p, d / "plan_history.png"), plot_configurations(p, d / "plan_configurations.png", mechanism)]


__all__ = ["INDICES", "METHODS", "SCALINGS", "Plan", "plan", "plan_setup", "plot_configurations", "plot_history", "plot_plan",
           "stacked_jacobian", "study_comparison"]


def load_plan(csv_path: PathLike, json_path: Optional[PathLike] = None) -> Plan:
    """A plan written by ``pdcal plan`` (PLAN.csv and its summary JSON, default next to it)."""
    csv_path = Path(csv_path)
    json_path = Path(json_path) if json_path is not None else csv_path.with_suffix(".json")
    try:
        d = json.loads(json_path.read_text())
    except (OSError, ValueError) as e:
        raise _core.PdcalError(f"{json_path}: cannot read the plan summary: {e}") from None
    for key in ("index", "value", "method", "history", "selected", "run_order", "n_candidates"):
        if key not in d:
            raise _core.PdcalError(f"{json_path}: missing key '{key}' (not a plan summary of pdcal plan)")
    from .campaign import read_targets

    poses = read_targets(csv_path)
    sc = d.get("scaling", {})
    return Plan(index=str(d["index"]), value=float(d["value"]), value_unscaled=float(d.get("value_unscaled", d["value"])),
                rank=int(d.get("rank", 0)), method=str(d["method"]), model=str(d.get("model", "paper")),
                jacobian=str(d.get("jacobian", "")), scaling=str(sc.get("kind", "none")),
                column_keys=list(sc.get("column_scales", {}).keys()),
                column_scales=np.asarray(list(sc.get("column_scales", {}).values()), dtype=float),
                redundant=list(d.get("redundant", [])), candidates=str(d.get("candidates", "")),
                n_candidates=int(d["n_candidates"]), selected=np.asarray(d["selected"], dtype=int),
                run_order=np.asarray(d["run_order"], dtype=int),
                candidate=np.asarray(d["selected"], dtype=int)[np.asarray(d["run_order"], dtype=int)],
                poses=poses, gamma=np.zeros(len(poses)), q=np.zeros((len(poses), 5)),
                history=[dict(h) for h in d["history"]], exact_evaluations=int(d.get("exact_evaluations", 0)),
                pruned=int(d.get("pruned", 0)), travel_run_order_mm=float(d.get("travel_run_order_mm", 0)),
                travel_selection_order_mm=float(d.get("travel_selection_order_mm", 0)),
                timings={k: float(v) for k, v in dict(d.get("timings", {})).items()}, csv=csv_path.read_text(),
                json=json_path.read_text(), text="", **_design_fields(d))
