"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from collections.abc import Callable

__all__ = ["median_ms", "rss_mb"]


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs, in milliseconds, after ``warmup`` untimed runs
    (first runs allocate buffers and pick kernels)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def rss_mb() -> float:
    """Resident memory of this process, MB (Linux ``/proc/self/status``; NaN elsewhere)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")
