"""The report's opening summary: the result a machine builder came for, on one screen.

The verification set's mean and max position and commanded-orientation (alpha, beta) errors
before and after, the predicted accuracy beside the measured one, how many points were used
and rejected, and the noise the tracker showed. Every number comes from the calibration (and
the errors measured after compensation, when the report has them); this module only formats.
"""
from __future__ import annotations

import html
import json
from typing import Any, Optional, Sequence

import numpy as np

from . import _core
from .identification import Calibration, PoseErrors


def table(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    """An HTML table (cells escaped)."""
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    attr = f' class="{cls}"' if cls else ""
    return f"<table{attr}><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def summary_set(cal: Calibration) -> str:
    """The set the summary is on: the verification set, else (none measured) the identification set."""
    return "verify" if cal.before.mask("verify").any() else "identify"


def _fmt(v: Optional[float], digits: int) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _predicted(cal: Calibration, set_name: str) -> tuple[Optional[float], Optional[float]]:
    """The predicted mean position (mm) and alpha/beta (deg) error, None without a covariance."""
    if not cal.native.covariance_available or not cal.predicted_mean.mask(set_name).any():
        return None, None
    s = cal.predicted_mean.stats(set_name)
    return s["mean_position_mm"], s["mean_alpha_beta_deg"]


def tracker_noise(cal: Calibration) -> tuple[float, Optional[float], str]:
    """(rms reflector residual after identification per coordinate (mm), the noise model's sigma
    per coordinate at the tracker's distance from the base origin (mm; None without a model),
    the model's description)."""
    text = cal.native.noise_model_json
    if not text:
        return cal.rms_point_residual_mm, None, ""
    d = json.loads(text)
    n = _core.TrackerNoise()
    n.kind = _core.NoiseModelKind.Isotropic if d.get("kind") == "isotropic" else _core.NoiseModelKind.Anisotropic
    for k, v in d.items():
        if k != "kind":
            setattr(n, k, float(v))
    distance = float(np.linalg.norm(np.linalg.inv(cal.tracker_to_base)[:3, 3]))
    um = lambda v: f"{1000 * float(v):.3g} um"  # noqa: E731
    per_m = lambda v: f"{1000 * float(v):.3g} um/m"  # noqa: E731
    if d.get("kind") == "isotropic":
        desc = f"{um(d['a_mm'])} + {per_m(d['b_mm_per_m'])}"
    else:
        desc = (f"transverse {um(d['transverse_a_mm'])} + {per_m(d['transverse_b_mm_per_m'])}, "
                f"radial {um(d['radial_a_mm'])} + {per_m(d['radial_b_mm_per_m'])}")
    desc += f", at {distance / 1000:.2f} m"
    return cal.rms_point_residual_mm, float(n.sigma(distance)), desc


def _points_text(cal: Calibration) -> str:
    ob = cal.observations
    n_id = int(cal.before.mask("identify").sum())
    n_out = len(cal.outliers)
    used = ob.points_observed - n_out
    parts = [f"identified from {n_id} configurations: {used} reflector points used of {ob.points_expected} "
             f"measured ({ob.points_expected - ob.points_observed} not observed, {n_out} rejected as gross outliers)"]
    if cal.native.n_rejected:
        parts.append(f"{cal.native.n_rejected} repeats left out by the reflector triangle check")
    n_ver = int(cal.before.mask("verify").sum())
    parts.append(f"{n_ver} verification configurations, measured and not used to identify")
    return "; ".join(parts)


def _plan_text(plan: Any) -> str:
    """The plan's own prediction (workspace RMS), when the report has the plan."""
    pos = (plan.predicted or {}).get("position_mm") if plan is not None else None
    if pos is None or not np.isfinite(pos):
        return ""
    return (f" The plan predicted {pos:.4f} mm RMS position error over the whole workspace "
            f"({len(plan.poses)} configurations, index {html.escape(plan.index)}).")


def summary_parts(cal: Calibration, compensated: Optional[PoseErrors] = None,
                  compensated_before: Optional[PoseErrors] = None, plan: Any = None) -> list[str]:
    """HTML of the summary section (a <section id="summary">, first in the report)."""
    set_name = summary_set(cal)
    before = compensated_before if compensated is not None and compensated_before is not None else cal.before
    after = compensated if compensated is not None else cal.after
    measured = compensated is not None
    before_label = "before calibration" + (" (measured on the machine)" if measured else " (measured vs target)")
    after_label = ("after compensation (measured on the machine)" if measured
                   else "after: the identified model against the measurements")
    b, a = before.stats(set_name), after.stats(set_name)
    pp, pab = _predicted(cal, set_name)
    rows = [["mean position error |dp| mm", _fmt(b["mean_position_mm"], 4), _fmt(a["mean_position_mm"], 4), _fmt(pp, 4)],
            ["max position error |dp| mm", _fmt(b["max_position_mm"], 4), _fmt(a["max_position_mm"], 4), ""],
            ["mean orientation error (alpha, beta: commanded) deg", _fmt(b["mean_alpha_beta_deg"], 5),
             _fmt(a["mean_alpha_beta_deg"], 5), _fmt(pab, 5)],
            ["max orientation error (alpha, beta: commanded) deg", _fmt(b["max_alpha_beta_deg"], 5),
             _fmt(a["max_alpha_beta_deg"], 5), ""]]
    where = ("the verification set (configurations measured and not used to identify)" if set_name == "verify"
             else "the identification set (no verification set was measured)")
    rms, sigma, desc = tracker_noise(cal)
    noise = (f"Tracker noise shown by the data: rms reflector residual after identification {1000 * rms:.1f} um per "
             f"coordinate")
    noise += (f"; the noise model assumed {1000 * sigma:.1f} um per coordinate ({html.escape(desc)})." if sigma is not None
              else ".")
    return [
        '<section id="summary">',
        "<h2>Summary</h2>",
        f"<p>Errors on {where}, with the accuracy the calibration's covariance predicts beside the measured "
        "(the prediction is the model's uncertainty alone; the measured errors also hold the tracker's noise on "
        f"the verification points).{_plan_text(plan)}</p>",
        table(["", before_label, after_label, "predicted after"], rows, "summary"),
        f"<p>Points: {html.escape(_points_text(cal))}.</p>",
        f"<p>{noise}</p>",
        "</section>",
    ]
