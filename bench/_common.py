"""Timing helpers shared by the bench scripts (run as ``python bench/NAME.py``, so this is importable)."""

from __future__ import annotations

import statistics
import time
from typing import Any, Callable


def timings(fn: Callable[[], Any], repeat: int, number: int = 1) -> list[float]:
    """Wall time per call of ``fn`` in each of ``repeat`` rounds of ``number`` calls."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return out


def best(fn: Callable[[], Any], repeat: int = 5, number: int = 1) -> float:
    """Best time per call over the rounds: the least disturbed one on a shared machine."""
    return min(timings(fn, repeat, number))


def median(fn: Callable[[], Any], repeat: int = 5, number: int = 1) -> float:
    """Median time per call over the rounds."""
    return statistics.median(timings(fn, repeat, number))
