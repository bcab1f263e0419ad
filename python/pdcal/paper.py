"""The paper's published figures (Section 5): mean position (mm) / orientation (deg) errors."""
from __future__ import annotations

PAPER: dict[str, dict[str, tuple[float, float]]] = {
    "simulation, noise-free": {"before": (0.515, 0.249), "after": (0.004, 0.001)},
    "simulation, with noise": {"after": (0.015, 0.019)},
    "experiment": {"before": (2.778, 1.115), "after": (0.263, 0.176)},
}
