"""Matplotlib without a screen, and the one way a figure is saved."""
from __future__ import annotations

import os
from typing import Any, Union

PathLike = Union[str, "os.PathLike[str]"]


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: PathLike, dpi: int = 110) -> str:
    """Lays the figure out, writes it to ``path``, closes it and returns the path."""
    fig.tight_layout()
    fig.savefig(os.fspath(path), dpi=dpi)
    pyplot().close(fig)
    return os.fspath(path)
