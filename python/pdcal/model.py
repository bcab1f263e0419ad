"""The error model's identifiability analysis and its validation (paper Sections 2.4 and 3.2).

Python twins of ``pdcal identifiability`` and ``pdcal validate-model``: the engine computes
every number; this module wraps the results in dataclasses and draws the plots (PNG,
matplotlib with the Agg backend). Units: mm and rad (tables from the engine are in file
units: mm, degrees, percent, said in the column names).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import _core
from ._convert import Choice, options, rows
from .mechanism import Mechanism
from ._plots import pyplot

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class IdentifiabilityResult:
    """Plain QR (the paper's method, in the column order used), pivoted QR and SVD of a
    stacked identification Jacobian. Column numbers in ``zero_diagonal_columns`` are 1-based
    in the order used; ``*_indices`` are 0-based."""

    column_names: list[str]
    scaling: str
    rank: int
    zero_diagonal_columns: list[int]
    zero_columns: list[int]
    redundant: list[str]
    identifiable: list[str]
    redundant_indices: list[int]
    identifiable_indices: list[int]
    r_diagonal: np.ndarray
    r_relative: np.ndarray
    relative_tolerance: float
    tolerance: float
    qr_smallest_kept: float
    qr_largest_dropped: float
    pivoted_rank: int
    pivot_order: list[int]
    singular_values: np.ndarray
    svd_rank: int
    svd_tolerance: float
    gap: float
    condition_number: float
    column_scales: np.ndarray
    n_rows: int
    text: str
    model: str = ""
    method: str = ""
    n_configurations: int = 0
    json: str = ""

    @staticmethod
    def _from(r: _core.IdentifiabilityResult,
              m: Optional[_core.ModelIdentifiability] = None) -> "IdentifiabilityResult":
        return IdentifiabilityResult(
            column_names=list(r.column_names), scaling=r.scaling, rank=r.rank,
            zero_diagonal_columns=list(r.zero_diagonal_columns), zero_columns=list(r.zero_columns),
            redundant=list(r.redundant), identifiable=list(r.identifiable),
            redundant_indices=list(r.redundant_indices), identifiable_indices=list(r.identifiable_indices),
            r_diagonal=np.asarray(r.r_diagonal), r_relative=np.asarray(r.r_relative),
            relative_tolerance=r.relative_tolerance, tolerance=r.tolerance, qr_smallest_kept=r.qr_smallest_kept,
            qr_largest_dropped=r.qr_largest_dropped, pivoted_rank=r.pivoted_rank, pivot_order=list(r.pivot_order),
            singular_values=np.asarray(r.singular_values), svd_rank=r.svd_rank, svd_tolerance=r.svd_tolerance,
            gap=r.gap, condition_number=r.condition_number, column_scales=np.asarray(r.column_scales),
            n_rows=r.n_rows, text=r.text, model="" if m is None else m.model, method="" if m is None else m.method,
            n_configurations=0 if m is None else m.n_configurations, json="" if m is None else m.json)


def analyze_identifiability(H: np.ndarray, column_names: Sequence[str], scaling: Optional[Choice] = None,
                            expected_sizes: Optional[Sequence[float]] = None,
                            relative_tolerance: Optional[float] = None) -> IdentifiabilityResult:
    """Analyses any stacked Jacobian (m x k), e.g. kinematic errors plus a tracker-pose block.

    scaling: "none" (as given; the default), "unit" (unit column norms) or "expected" (columns
    times the expected size of their parameter: ``expected_sizes``, or 0.2 mm / 0.02 deg from
    error names). Arguments left None keep the engine's defaults (IdentifiabilityOptions).
    """
    arr = np.asarray(H, dtype=float)
    if arr.ndim != 2:
        raise _core.PdcalError(f"H: expected a 2-D array, got shape {arr.shape}")
    o = _analysis_options(scaling, expected_sizes, relative_tolerance)
    return IdentifiabilityResult._from(_core.analyze_identifiability(arr, list(column_names), o))


def _analysis_options(scaling: Optional[Choice], expected_sizes: Optional[Sequence[float]],
                      relative_tolerance: Optional[float]) -> _core.IdentifiabilityOptions:
    sizes = None if expected_sizes is None else [float(s) for s in expected_sizes]
    return options(_core.IdentifiabilityOptions(), scaling=scaling, expected_sizes=sizes,
                   relative_tolerance=relative_tolerance)


def paper_reordered_names() -> list[str]:
    """The paper's column order of Section 3.2 (l4, l5 before l2, l3; l8, l9 before l6, l7):
    plain QR then leaves the redundant set b1y, b2y, l2, l3, b3y, l6, l7, ty, y0."""
    return list(_core.paper_reordered_names())


def random_grid_poses(n: int, seed: int = 1, mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """n distinct configurations of the workspace grid (N x 5, mm and rad), seeded."""
    return np.asarray(_core.random_grid_poses(mechanism if mechanism is not None else Mechanism(), int(n), int(seed)))


def identifiability(model: Optional[Choice] = None, n: int = 60, seed: int = 1,
                    configurations: Optional[np.ndarray] = None, order: Optional[Union[str, Sequence[str]]] = None,
                    scaling: Optional[Choice] = None, method: Optional[str] = None,
                    mechanism: Optional[Mechanism] = None, relative_tolerance: Optional[float] = None,
                    threads: Optional[int] = None) -> IdentifiabilityResult:
    """Identifiability of the 44 errors: J stacked over ``configurations`` (N x 5, mm and rad)
    or n configurations drawn from the grid with ``seed``. ``order``: error names to put first
    (the rest follow in the paper's order), or "paper-reordered". method: "auto" (paper's
    analytic J for the paper model, exact J for joint-axes), "paper" or "exact". Arguments
    left None keep the engine's defaults (ModelIdentifiabilityOptions: paper model, auto)."""
    mech = mechanism if mechanism is not None else Mechanism()
    poses = random_grid_poses(n, seed, mech) if configurations is None else rows(configurations, "configurations")
    if order is None:
        names: Optional[list[str]] = None
    elif isinstance(order, str):
        names = paper_reordered_names() if order == "paper-reordered" else [
            s.strip() for s in order.split(",") if s.strip()]
    else:
        names = list(order)
    o = options(_core.ModelIdentifiabilityOptions(), model=model, method=method, order=names, threads=threads)
    o.analysis = _analysis_options(scaling, None, relative_tolerance)
    r = _core.model_identifiability(mech, poses, o)
    return IdentifiabilityResult._from(r.result, r)


@dataclass(frozen=True)
class PoseMaximum:
    pose: int
    alpha: float  # rad
    beta: float  # rad
    dp_deviation: float  # mm: max | |dp|_exact - |dp|_linear |
    dp_percent: float
    dOmega_deviation: float  # rad
    dOmega_percent: float
    dp_vector_deviation: float  # mm: max |dp_exact - dp_linear|
    dOmega_vector_deviation: float  # rad


@dataclass(frozen=True)
class ValidationCase:
    """One comparison: an exact machine against one linear model, per configuration
    (``table``, file units, columns in ``columns``) and per pose (maxima)."""

    name: str
    description: str
    machine: str
    linear_model: str
    per_pose: list[PoseMaximum]
    columns: list[str]
    table: np.ndarray
    max_dp_percent: float
    max_dOmega_percent: float
    csv: str = field(repr=False, default="")

    def column(self, name: str) -> np.ndarray:
        try:
            return self.table[:, self.columns.index(name)]
        except ValueError:
            raise _core.PdcalError(f"validation table: no column '{name}'") from None


@dataclass(frozen=True)
class ValidationResult:
    model: str
    seed: int
    errors: np.ndarray  # the 44 errors used (mm, rad)
    cases: list[ValidationCase]
    text: str
    json: str = field(repr=False, default="")

    def case(self, name: str) -> ValidationCase:
        for c in self.cases:
            if c.name == name:
                return c
        raise _core.PdcalError(f"validation: no case '{name}' (have {', '.join(c.name for c in self.cases)})")


def validate_model(model: Optional[Choice] = None, seed: Optional[int] = None, mechanism: Optional[Mechanism] = None,
                   length_mm: Optional[float] = None, angle_deg: Optional[float] = None,
                   threads: Optional[int] = None) -> ValidationResult:
    """The paper's Section 2.4: 20 positions x Poses 1-3, errors random_errors(seed), exact
    perturbed FK against J dW. model "paper": cases "paper" (the paper's analytic J) and
    "paper-exact-J"; "joint-axes": cases "joint-axes" (its exact J) and
    "joint-axes-vs-paper-model" (the paper's analytic J). Arguments left None keep the
    engine's defaults (ValidationOptions: paper model, seed 1, 0.2 mm, 0.02 deg)."""
    if seed is not None and int(seed) < 0:
        raise _core.PdcalError(f"seed: must be >= 0, got {seed}")
    o = options(_core.ValidationOptions(), model=model, seed=seed, length_mm=length_mm, angle_deg=angle_deg,
                threads=threads)
    r = _core.validate_model(mechanism if mechanism is not None else Mechanism(), o)
    cases = [ValidationCase(
        name=c.name, description=c.description, machine=c.machine, linear_model=c.linear_model,
        per_pose=[PoseMaximum(**{k: getattr(p, k) for k in PoseMaximum.__dataclass_fields__}) for p in c.per_pose],
        columns=list(c.columns), table=np.asarray(c.table), max_dp_percent=c.max_dp_percent,
        max_dOmega_percent=c.max_dOmega_percent, csv=c.csv) for c in r.cases]
    return ValidationResult(model=r.model, seed=r.seed, errors=np.asarray(r.errors), cases=cases, text=r.text,
                            json=r.json)


# ---- plots ---------------------------------------------------------------------------------


def plot_validation(result: ValidationResult, out_dir: PathLike) -> list[str]:
    """Figures like the paper's Figs. 10-12: for each case and pose, (a) the position error
    |dp| simulated (exact) and calculated (linear) per configuration with the D-value, and
    (b) the same for the orientation error |dOmega|. Returns the PNG paths written."""
    plt = pyplot()
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for c in result.cases:
        pose_col = c.column("pose")
        for p in c.per_pose:
            sel = pose_col == p.pose
            idx = c.column("position")[sel]
            fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
            for ax, (q, unit, label) in zip(axes, [("dp", "mm", "position error |dp|"),
                                                   ("dOmega", "deg", "orientation error |dΩ|")]):
                ex = c.column(f"{q}_exact_{unit}")[sel]
                li = c.column(f"{q}_linear_{unit}")[sel]
                dv = c.column(f"{q}_deviation_{unit}")[sel]
                pc = c.column(f"{q}_deviation_percent")[sel]
                ax.plot(idx, ex, "o-", label="simulated (exact FK)")
                ax.plot(idx, li, "s--", mfc="none", label="calculated (J dW)")
                ax.set_xlabel("configuration")
                ax.set_ylabel(f"{label} ({unit})")
                ax.set_xticks(idx)
                ax2 = ax.twinx()
                ax2.bar(idx, dv, width=0.4, alpha=0.3, color="tab:red", label="D-value")
                ax.set_zorder(ax2.get_zorder() + 1)  # the curves above the bars
                ax.patch.set_visible(False)
                ax2.set_ylabel(f"D-value ({unit})")
                ax.set_title(f"({'ab'[0 if q == 'dp' else 1]}) {label}: max D {dv.max():.2e} {unit} "
                             f"({pc.max():.2f} %)", fontsize=9)
                h1, l1 = ax.get_legend_handles_labels()
                h2, l2 = ax2.get_legend_handles_labels()
                ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="best", framealpha=0.8)
            fig.suptitle(f"Pose {p.pose} (alpha = {np.degrees(p.alpha):.0f}°, beta = {np.degrees(p.beta):.0f}°): "
                         f"{c.description}", fontsize=10)
            fig.tight_layout()
            path = os.path.join(os.fspath(out_dir), f"validation_{c.name}_pose{p.pose}.png")
            fig.savefig(path, dpi=110)
            plt.close(fig)
            paths.append(path)
    return paths


def plot_singular_values(result: IdentifiabilityResult, path: PathLike) -> str:
    """The singular-value spectrum with the tolerance and the rank decision (PNG)."""
    plt = pyplot()
    s = np.maximum(result.singular_values, np.finfo(float).tiny)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(np.arange(1, len(s) + 1), s, "o-")
    ax.axhline(result.svd_tolerance, color="tab:red", ls="--", label=f"tolerance {result.svd_tolerance:.2e}")
    ax.axvline(result.svd_rank + 0.5, color="gray", ls=":", label=f"rank {result.svd_rank}, gap {result.gap:.1e}")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value")
    ax.set_title(f"{result.model or 'H'}: scaling {result.scaling}", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.fspath(path), dpi=110)
    plt.close(fig)
    return os.fspath(path)
