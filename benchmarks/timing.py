"""Shared timing helpers for the benchmark scripts: medians of repeated runs, wall clock or CPU."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def _median(
    fn: Callable[[], object], clock: Callable[[], float], *, repeat: int, warmup: int
) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        start = clock()
        fn()
        times.append(clock() - start)
    return statistics.median(times)


def median_seconds(fn: Callable[[], object], *, repeat: int = 20, warmup: int = 2) -> float:
    """Median wall-clock time of ``fn()`` in seconds over ``repeat`` runs, after ``warmup`` runs."""
    return _median(fn, time.perf_counter, repeat=repeat, warmup=warmup)


def median_cpu_seconds(fn: Callable[[], object], *, repeat: int = 20) -> float:
    """Median CPU time of this process (``time.process_time``) in seconds over ``repeat`` runs
    of ``fn()``: unlike wall time, not inflated by other work on a shared machine."""
    return _median(fn, time.process_time, repeat=repeat, warmup=0)


def report(label: str, seconds: float) -> None:
    """Print one benchmark line: the label and the median in milliseconds."""
    print(f"{label:<60s} median {seconds * 1e3:10.3f} ms")
