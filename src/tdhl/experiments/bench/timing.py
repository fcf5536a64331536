"""The timing helper every bench of ``tdhl bench`` shares."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def median_us(fn: Callable[[], Any], n: int, warmup: bool = False) -> float:
    """Median wall time of ``n`` calls of ``fn`` (µs); ``warmup`` makes one untimed call first."""
    if warmup:
        fn()
    samples = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        fn()
        samples.append((time.perf_counter_ns() - t0) / 1000.0)
    return float(statistics.median(samples))
