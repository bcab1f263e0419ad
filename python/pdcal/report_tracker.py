"""The report's tracker sections (issue 24): the noise estimated from the campaign with the
global test, and the air at the tracker (temperature, pressure, humidity) over the campaign."""
from __future__ import annotations

import html
import json
import os
from typing import Any, Optional, Union

import numpy as np

from . import _core
from ._plots import pyplot, save

PathLike = Union[str, "os.PathLike[str]"]

TEMPERATURE_SPAN_WARNING_C = 1.0  # a temperature span above this is worth a warning (air refraction, growth)


def noise_parts(cal: Any) -> list[str]:
    """HTML: the tracker noise (estimated or fixed) against its datasheet, the repeatability and
    the global test; empty when the calibration has none (pose-level methods, older files)."""
    d = json.loads(cal.to_json())
    est, gt = d.get("noise_estimation"), d.get("global_test")
    if est is None or gt is None:
        return []
    rep = est["repeatability"]
    rows = [["radial", f"{est['radial_mm'] * 1000:.1f}", f"{est['datasheet_radial_mm'] * 1000:.1f}",
             f"{rep['radial_mm'] * 1000:.1f}"],
            ["transverse", f"{est['transverse_mm'] * 1000:.1f}", f"{est['datasheet_transverse_mm'] * 1000:.1f}",
             f"{rep['transverse_mm'] * 1000:.1f}"]]
    head = ["component", "estimated um" if est["estimated"] else "used (fixed) um", "datasheet um",
            f"repeatability um ({rep['dof']} dof)"]
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    lo, hi = gt["chi2_95"]
    parts = [f"<h2>Tracker noise at {est['distance_mm'][1] / 1000:.2f} m</h2>",
             f"<table><tr>{cells}</tr>{body}</table>",
             f"<p>Global test {'passed' if gt['passed'] else '<b>failed</b>'}: a posteriori variance factor "
             f"{gt['variance_factor']:.3f} (Omega {gt['omega']:.1f} on {gt['redundancy']:.0f} degrees of freedom, "
             f"95 % interval {lo:.1f} .. {hi:.1f}); with the datasheet's model: {gt['datasheet_variance_factor']:.3f} "
             f"({'passed' if gt['datasheet_passed'] else 'failed'}).</p>"]
    if est.get("datasheet_off"):
        parts.append("<p><b>Warning:</b> the tracker's noise differs from its datasheet by more than 1.5x.</p>")
    return parts


def environment(measurements: PathLike) -> Optional[dict[str, np.ndarray]]:
    """The measurement file's time (h) and air columns, or None when it records none."""
    t = _core.read_measurements(os.fspath(measurements))
    env = np.asarray(_core.environment(t), dtype=float)
    if env.size == 0 or not np.isfinite(env).any():
        return None
    time_s = np.asarray(_core.time_s(t), dtype=float)
    x = time_s / 3600.0 if (time_s >= 0).all() else np.arange(len(time_s), dtype=float)
    return {"time": x, "timed": np.array((time_s >= 0).all()), "temperature_c": env[:, 0], "pressure_hpa": env[:, 1],
            "humidity_pct": env[:, 2]}


def temperature_warning(env: dict[str, np.ndarray]) -> Optional[str]:
    """The warning when the temperature spans more than 1 C over the campaign, else None."""
    t = env["temperature_c"][np.isfinite(env["temperature_c"])]
    if t.size == 0:
        return None
    span = float(t.max() - t.min())
    if span <= TEMPERATURE_SPAN_WARNING_C:
        return None
    return (f"the temperature at the tracker spans {span:.2f} C over the campaign (more than "
            f"{TEMPERATURE_SPAN_WARNING_C:g} C): the machine and the air changed while it was measured")


def plot_environment(env: dict[str, np.ndarray], path: PathLike) -> str:
    """Temperature, pressure and humidity against the campaign's time."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for ax, key, label in zip(axes, ("temperature_c", "pressure_hpa", "humidity_pct"),
                              ("temperature C", "pressure hPa", "humidity %")):
        ax.plot(env["time"], env[key], ".-")
        ax.set_ylabel(label)
    axes[-1].set_xlabel("time h" if bool(env["timed"]) else "row")
    warn = temperature_warning(env)
    axes[0].set_title("The air at the tracker" + (" (temperature warning)" if warn else ""))
    fig.tight_layout()
    return save(fig, path)
