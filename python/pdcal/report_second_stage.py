"""The second stage in the calibration report: its actuator error tables, its residual field
and the cross-validation that chose them (docs/nongeometric.md)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ._plots import pyplot, save


def _stage(cal: Any) -> Any:
    native = getattr(cal, "native", cal)
    return native.second_stage


def plot_tables(stage: Any, q_lo: Any, q_hi: Any, path: Path) -> str:
    """Each actuator's error against its position, approached from below and from above."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 5, figsize=(15, 3.2), sharey=True)
    for j, ax in enumerate(axes):
        t = stage.tables[j]
        q = np.linspace(float(q_lo[j]), float(q_hi[j]), 200)
        ax.plot(q, [1000 * t.error(v, 1) for v in q], label="from below")
        ax.plot(q, [1000 * t.error(v, -1) for v in q], label="from above")
        if len(t.position_mm):
            ax.plot(t.position_mm, [1000 * v for v in t.error_mm], "k.", label="nodes (mean)")
        ax.set_title(f"g{j + 1}: lost motion {1000 * t.backlash_mm:.1f} um")
        ax.set_xlabel("command (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("actuator error (um)")
    axes[0].legend(fontsize=8)
    return save(fig, path)


def plot_field(stage: Any, path: Path) -> str:
    """The residual field's position part |r| over x-y at the centre's z, alpha, beta, and
    along each coordinate through the centre."""
    f = stage.field
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.2))
    c, s = np.asarray(f.center), np.asarray(f.scale)
    xs = np.linspace(c[0] - s[0], c[0] + s[0], 41)
    ys = np.linspace(c[1] - s[1], c[1] + s[1], 41)
    X, Y = np.meshgrid(xs, ys)
    T = np.tile(c, (X.size, 1))
    T[:, 0], T[:, 1] = X.ravel(), Y.ravel()
    R = np.asarray(f.residual(T))
    im = a1.contourf(X, Y, 1000 * np.linalg.norm(R[:, :3], axis=1).reshape(X.shape), 20)
    fig.colorbar(im, ax=a1, label="|position residual| (um)")
    a1.set_xlabel("tool x (mm)")
    a1.set_ylabel("tool y (mm)")
    a1.set_title(f"residual field, degree {f.degree}: z, alpha, beta at the centre")
    u = np.linspace(-1, 1, 81)
    for k, name in enumerate(["x", "y", "z", "alpha", "beta"]):
        T = np.tile(c, (u.size, 1))
        T[:, k] = c[k] + u * s[k]
        a2.plot(u, 1000 * np.linalg.norm(np.asarray(f.residual(T))[:, :3], axis=1), label=name)
    a2.set_xlabel("coordinate through the centre, scaled to [-1, 1]")
    a2.set_ylabel("|position residual| (um)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    return save(fig, path)


def figures(cal: Any, q_lo: Any, q_hi: Any, out: Path) -> list[tuple[str, str]]:
    """The stage's figures (path, caption); none for a geometric calibration."""
    st = _stage(cal)
    figs: list[tuple[str, str]] = []
    if st.has_tables():
        figs.append((plot_tables(st, q_lo, q_hi, out / "second_stage_tables.png"),
                     "Second stage: the actuator error tables (the compensation commands q - e(q))"))
    if st.field.degree >= 0:
        figs.append((plot_field(st, out / "second_stage_field.png"),
                     "Second stage: the residual field of the tool pose (the compensation aims at T - r(T))"))
    return figs


def tables(cal: Any) -> list[tuple[str, list[str], list[list[str]]]]:
    """The stage's tables for the report: the cross-validation and the actuator tables."""
    st = _stage(cal)
    if st.empty() and not st.fit_json:
        return []
    out: list[tuple[str, list[str], list[list[str]]]] = []
    fit = json.loads(st.fit_json) if st.fit_json else {}
    if fit:
        rows = [[c["form"], str(c["size"]), "yes" if c["backlash"] else "", str(c["parameters"]),
                 f"{c['cv_rms_mm']:.4f}", f"{c['cv_se_mm']:.4f}", "chosen" if c["chosen"] else ""]
                for c in fit.get("candidates", [])]
        w = fit.get("weighted_rms_mm", {})
        out.append((f"Second stage: cross-validation on {fit.get('n_configurations')} configurations "
                    f"(weighted RMS: geometric {w.get('geometric', 0):.4f} mm, after the stage {w.get('after_both', 0):.4f} mm "
                    "in sample)",
                    ["form", "size (nodes / degree)", "backlash", "parameters", "CV rms mm", "CV se mm", ""], rows))
    trows = []
    for j, t in enumerate(st.tables):
        for q, e in zip(t.position_mm, t.error_mm):
            trows.append([f"g{j + 1}", f"{q:.3f}", f"{1000 * e:+.2f}", f"{1000 * t.backlash_mm:.2f}"])
        if not len(t.position_mm) and t.backlash_mm:
            trows.append([f"g{j + 1}", "(all)", "+0.00", f"{1000 * t.backlash_mm:.2f}"])
    if trows:
        out.append(("Second stage: actuator error tables", ["actuator", "node mm", "error um", "lost motion um"], trows))
    return out
