"""The report of a described mechanism's calibration (a pdcal-described-calibration file): one
self-contained HTML file (PNG plots embedded) plus the PNGs.

    pdcal.report_described.build_described_report("cal.json", "report/", truth="truth.json")

Every number comes from the calibration file, the truth file or the caller (the demo's compensation
check); this module only plots and formats.
"""
from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from ._files import write_text
from ._plots import pyplot, save

PathLike = Union[str, "os.PathLike[str]"]

_STATS = ("identify_before", "identify_after", "verify_before", "verify_after")


def is_described_calibration(path: PathLike) -> bool:
    """True when the file is a described mechanism's calibration (its format)."""
    try:
        head = Path(path).read_text(encoding="utf-8")[:200]
    except (OSError, UnicodeDecodeError):
        return False
    return '"pdcal-described-calibration"' in head


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def _img(path: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<p><img alt="{html.escape(Path(path).name)}" src="data:image/png;base64,{data}"></p>'


def _error_plot(cal: dict[str, Any], truth: Optional[dict[str, float]], out: Path) -> str:
    names = list(cal["identified"])
    val = np.array([cal["errors"][n] for n in names])
    sd = np.array([(cal["stddev"] or {}).get(n, 0.0) or 0.0 for n in names])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.18 * len(names)), 3.6))
    x = np.arange(len(names))
    ax.errorbar(x, val, yerr=1.96 * sd, fmt="o", ms=3, label="identified (95 %)")
    if truth is not None:
        ax.plot(x, [truth.get(n, 0.0) for n in names], "x", label="truth")
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=90, fontsize=6)
    ax.set_ylabel("mm or deg")
    ax.legend(fontsize=7)
    return save(fig, out / "errors.png")


def _compensation_plot(before: np.ndarray, after: np.ndarray, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    x = np.arange(len(before))
    ax.bar(x - 0.2, before, 0.4, label="nominal commands")
    ax.bar(x + 0.2, after, 0.4, label="compensated")
    ax.set_xlabel("verify configuration")
    ax.set_ylabel("|dp| mm (on the machine)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    return save(fig, out / "compensation.png")


def build_described_report(calibration: PathLike, out_dir: PathLike, *, truth: Optional[PathLike] = None,
                           title: str = "pdcal calibration report", extra_tables: Sequence[tuple[str, list[str], list[list[Any]]]] = (),
                           compensation: Optional[dict[str, np.ndarray]] = None, notes: Sequence[str] = ()) -> Path:
    """Writes out_dir/report.html and its PNGs; returns the HTML path. compensation: the demo's
    per-configuration position errors on the machine, {"before": ..., "after": ...} (mm)."""
    cal = json.loads(Path(calibration).read_text(encoding="utf-8"))
    truth_errors = json.loads(Path(truth).read_text(encoding="utf-8"))["errors"] if truth else None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = cal["mechanism"]
    parts = [f"<h1>{html.escape(title)}</h1>",
             f"<p>Mechanism <b>{html.escape(m['name'])}</b> (URDF sha256 {m['urdf_sha256'][:16]}..., YAML sha256 "
             f"{m['yaml_sha256'][:16]}...); error set {html.escape(cal['error_set'])}; {len(cal['identified'])} errors "
             f"identified; {cal['residuals']['points']} points, RMS residual {cal['residuals']['rms_point_mm']:.4f} mm, "
             f"{cal['residuals']['rejected_points']} rejected as outliers.</p>"]
    parts += [f"<p>{html.escape(n)}</p>" for n in notes]
    v = cal["verification"]
    rows = [[k.replace("_", " "), v[k]["n"], f"{v[k]['mean_position_mm']:.4f}", f"{v[k]['max_position_mm']:.4f}",
             f"{v[k]['mean_orientation_deg']:.5f}"] for k in _STATS if v[k]["n"] > 0]
    parts.append("<h2>Measured against the model</h2>")
    parts.append(_table(["set", "configurations", "mean |dp| mm", "max |dp| mm", "mean |dOmega| deg"], rows))
    parts.append(f"<p>The covariance predicts a mean position error of {v['predicted_verify_position_mm']:.4f} mm on the "
                 "verify set (the identified model's, in the calibration's base frame).</p>")
    for caption, head, trows in extra_tables:
        parts += [f"<h2>{html.escape(caption)}</h2>", _table(head, trows)]
    figs = [_error_plot(cal, truth_errors, out)]
    if compensation is not None:
        figs.append(_compensation_plot(np.asarray(compensation["before"]), np.asarray(compensation["after"]), out))
    parts.append("<h2>Identified errors</h2>")
    erows = [[n, f"{cal['errors'][n]:.5f}", f"{(cal['stddev'] or {}).get(n, float('nan')):.5f}"]
             + ([f"{truth_errors.get(n, 0.0):.5f}"] if truth_errors else []) for n in cal["identified"]]
    parts.append(_table(["error", "value", "sigma"] + (["truth"] if truth_errors else []), erows))
    parts += [_img(f) for f in figs]
    for w in cal.get("warnings", []):
        parts.append(f"<p><b>warning:</b> {html.escape(w)}</p>")
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>" + html.escape(title) + "</title><style>"
            "body{font-family:sans-serif;max-width:60em;margin:auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}</style></head><body>" + "".join(parts)
            + "</body></html>\n")
    target = out / "report.html"
    write_text(target, page)
    return target
