"""The timing helpers of the benchmark cases: best-of timing and the machine's load."""

from __future__ import annotations

import os
import timeit
from collections.abc import Callable
from typing import Any

__all__ = ["best_time", "load_average"]


def best_time(fn: Callable[[], Any], number: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of one call over ``number`` calls, s."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def load_average() -> list[float]:
    """The machine's load averages (1, 5, 15 min), rounded to 0.01; empty where the OS
    has none."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []
