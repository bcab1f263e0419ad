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
from .mechanism import Mechanism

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
    def _from(d: dict[str, Any]) -> "IdentifiabilityResult":
        return IdentifiabilityResult(
            column_names=list(d["column_names"]), scaling=str(d["scaling"]), rank=int(d["rank"]),
            zero_diagonal_columns=list(d["zero_diagonal_columns"]), zero_columns=list(d["zero_columns"]),
            redundant=list(d["redundant"]), identifiable=list(d["identifiable"]),
            redundant_indices=list(d["redundant_indices"]), identifiable_indices=list(d["identifiable_indices"]),
            r_diagonal=np.asarray(d["r_diagonal"]), r_relative=np.asarray(d["r_relative"]),
            relative_tolerance=float(d["relative_tolerance"]), tolerance=float(d["tolerance"]),
            qr_smallest_kept=float(d["qr_smallest_kept"]), qr_largest_dropped=float(d["qr_largest_dropped"]),
            pivoted_rank=int(d["pivoted_rank"]), pivot_order=list(d["pivot_order"]),
            singular_values=np.asarray(d["singular_values"]), svd_rank=int(d["svd_rank"]),
            svd_tolerance=float(d["svd_tolerance"]), gap=float(d["gap"]),
            condition_number=float(d["condition_number"]), column_scales=np.asarray(d["column_scales"]),
            n_rows=int(d["n_rows"]), text=str(d["text"]), model=str(d.get("model", "")),
            method=str(d.get("method", "")), n_configurations=int(d.get("n_configurations", 0)),
            json=str(d.get("json", "")))


def analyze_identifiability(H: np.ndarray, column_names: Sequence[str], scaling: str = "none",
                            expected_sizes: Optional[Sequence[float]] = None,
                            relative_tolerance: float = 0.0) -> IdentifiabilityResult:
    """Analyses any stacked Jacobian (m x k), e.g. kinematic errors plus a tracker-pose block.

    scaling: "none" (as given), "unit" (unit column norms) or "expected" (columns times the
    expected size of their parameter: ``expected_sizes``, or 0.2 mm / 0.02 deg from error names).
    """
    arr = np.asarray(H, dtype=float)
    if arr.ndim != 2:
        raise _core.PdcalError(f"H: expected a 2-D array, got shape {arr.shape}")
    d = _core.analyze_identifiability(arr, list(column_names), scaling,
                                      [] if expected_sizes is None else [float(s) for s in expected_sizes],
                                      float(relative_tolerance))
    return IdentifiabilityResult._from(d)


def paper_reordered_names() -> list[str]:
    """The paper's column order of Section 3.2 (l4, l5 before l2, l3; l8, l9 before l6, l7):
    plain QR then leaves the redundant set b1y, b2y, l2, l3, b3y, l6, l7, ty, y0."""
    return list(_core.paper_reordered_names())


def random_grid_poses(n: int, seed: int = 1, mechanism: Optional[Mechanism] = None) -> np.ndarray:
    """n distinct configurations of the workspace grid (N x 5, mm and rad), seeded."""
    return np.asarray(_core.random_grid_poses(mechanism if mechanism is not None else Mechanism(), int(n), int(seed)))


def identifiability(model: str = "paper", n: int = 60, seed: int = 1, configurations: Optional[np.ndarray] = None,
                    order: Optional[Union[str, Sequence[str]]] = None, scaling: str = "none", method: str = "auto",
                    mechanism: Optional[Mechanism] = None, relative_tolerance: float = 0.0,
                    threads: int = 0) -> IdentifiabilityResult:
    """Identifiability of the 44 errors: J stacked over ``configurations`` (N x 5, mm and rad)
    or n configurations drawn from the grid with ``seed``. ``order``: error names to put first
    (the rest follow in the paper's order), or "paper-reordered". method: "auto" (paper's
    analytic J for the paper model, exact J for joint-axes), "paper" or "exact"."""
    mech = mechanism if mechanism is not None else Mechanism()
    if configurations is None:
        poses = random_grid_poses(n, seed, mech)
    else:
        poses = np.ascontiguousarray(np.atleast_2d(np.asarray(configurations, dtype=float)))
        if poses.ndim != 2 or poses.shape[1] != 5:
            raise _core.PdcalError(f"configurations: expected an N x 5 array, got shape {np.shape(configurations)}")
    if order is None:
        names: list[str] = []
    elif isinstance(order, str):
        names = paper_reordered_names() if order == "paper-reordered" else [
            s.strip() for s in order.split(",") if s.strip()]
    else:
        names = list(order)
    d = _core.model_identifiability(mech, poses, model, method, names, scaling, [], float(relative_tolerance),
                                    int(threads))
    return IdentifiabilityResult._from(d)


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


def validate_model(model: str = "paper", seed: int = 1, mechanism: Optional[Mechanism] = None,
                   length_mm: float = 0.2, angle_deg: float = 0.02, threads: int = 0) -> ValidationResult:
    """The paper's Section 2.4: 20 positions x Poses 1-3, errors random_errors(seed), exact
    perturbed FK against J dW. model "paper": cases "paper" (the paper's analytic J) and
    "paper-exact-J"; "joint-axes": cases "joint-axes" (its exact J) and
    "joint-axes-vs-paper-model" (the paper's analytic J)."""
    if int(seed) < 0:
        raise _core.PdcalError(f"seed: must be >= 0, got {seed}")
    d = _core.validate_model(mechanism if mechanism is not None else Mechanism(), model, int(seed),
                             float(length_mm), float(angle_deg), int(threads))
    cases = []
    for c in d["cases"]:
        cases.append(ValidationCase(
            name=str(c["name"]), description=str(c["description"]), machine=str(c["machine"]),
            linear_model=str(c["linear_model"]),
            per_pose=[PoseMaximum(**{k: p[k] for k in PoseMaximum.__dataclass_fields__}) for p in c["per_pose"]],
            columns=list(c["columns"]), table=np.asarray(c["table"]),
            max_dp_percent=float(c["max_dp_percent"]), max_dOmega_percent=float(c["max_dOmega_percent"]),
            csv=str(c["csv"])))
    return ValidationResult(model=str(d["model"]), seed=int(d["seed"]), errors=np.asarray(d["errors"]),
                            cases=cases, text=str(d["text"]), json=str(d["json"]))


# ---- plots ---------------------------------------------------------------------------------

def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_validation(result: ValidationResult, out_dir: PathLike) -> list[str]:
    """Figures like the paper's Figs. 10-12: for each case and pose, (a) the position error
    |dp| simulated (exact) and calculated (linear) per configuration with the D-value, and
    (b) the same for the orientation error |dOmega|. Returns the PNG paths written."""
    plt = _pyplot()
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
    plt = _pyplot()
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
