"""Progress bars (tqdm) that stay quiet when output is not a terminal."""
from __future__ import annotations

import sys
from typing import Any, Callable, Optional

from tqdm import tqdm


def enabled() -> bool:
    return sys.stderr.isatty()


def bar(total: float, desc: str, unit: str = "it") -> Any:
    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled(), leave=False, file=sys.stderr)


def fraction_callback(desc: str) -> tuple[Any, Callable[[float], None]]:
    """A bar over [0, 1] and the callback that moves it."""
    b = bar(1.0, desc)

    def cb(f: float) -> None:
        b.n = round(f, 4)
        b.refresh()

    return b, cb


def maybe(cb: Optional[Callable[..., None]]) -> Optional[Callable[..., None]]:
    return cb if enabled() else None
