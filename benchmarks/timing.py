"""Shared timing helpers for the benchmark scripts: medians of repeated runs, wall clock or CPU."""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable, Sequence


def one_core() -> None:
    """Pin the process to one core and keep the BLAS pools to one thread; call it before
    numpy loads, whose pools read the environment once."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def _medians(
    fn: Callable[[], object],
    clocks: Sequence[Callable[[], float]],
    *,
    repeat: int,
    warmup: int,
) -> list[float]:
    """Per clock, the median time of ``fn()`` over ``repeat`` runs after ``warmup`` runs;
    every clock reads the same runs."""
    for _ in range(warmup):
        fn()
    times: list[list[float]] = [[] for _ in clocks]
    for _ in range(repeat):
        starts = [clock() for clock in clocks]
        fn()
        for kept, clock, start in zip(times, clocks, starts, strict=True):
            kept.append(clock() - start)
    return [statistics.median(kept) for kept in times]


def median_seconds(fn: Callable[[], object], *, repeat: int = 20, warmup: int = 2) -> float:
    """Median wall-clock time of ``fn()`` in seconds over ``repeat`` runs, after ``warmup`` runs."""
    return _medians(fn, (time.perf_counter,), repeat=repeat, warmup=warmup)[0]


def median_wall_and_cpu(
    fn: Callable[[], object], *, repeat: int = 20, warmup: int = 1
) -> tuple[float, float]:
    """Median wall-clock and CPU times (s) of the same ``repeat`` runs of ``fn()``, after
    ``warmup`` runs; the CPU time (``time.process_time``), unlike wall time, is not inflated
    by other work on a shared machine."""
    wall, cpu = _medians(fn, (time.perf_counter, time.process_time), repeat=repeat, warmup=warmup)
    return wall, cpu


def report(label: str, seconds: float) -> None:
    """Print one benchmark line: the label and the median in milliseconds."""
    print(f"{label:<60s} median {seconds * 1e3:10.3f} ms")
