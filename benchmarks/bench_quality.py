"""Grasp quality: one minimum-friction solve and one Ferrari-Canny ε, for 3 and 5 contacts.

Contacts lie around a 4 cm circle with normals tilted from the radial direction, in a
plane (the hand's three digits) and in 3-D; fixed seed. ε is always of the 6-D wrench space
(the planner's call), volume included; "planar grasp" names the contacts only. Each line
is the median wall time; the ``[cpu]`` line below it the median CPU time of the process
over the same runs, which other work on a shared machine inflates less. Run with
``OMP_NUM_THREADS=1``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from preshape.quality import epsilon, min_friction
from timing import report

REPEAT = 200


def grasp(count: int, *, planar: bool, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """``count`` contacts (metres) and outward normals around a 4 cm circle."""
    rng = np.random.default_rng(seed)
    angles = 2 * np.pi * np.arange(count) / count + rng.normal(scale=0.2, size=count)
    radial = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(count)])
    if not planar:
        radial[:, 2] = rng.normal(scale=0.5, size=count)
    normals = radial + rng.normal(scale=0.3, size=(count, 3)) * ([1, 1, 0] if planar else 1)
    return 0.04 * radial, normals


def timed(label: str, fn: Callable[[], object]) -> None:
    """Report the median wall and CPU seconds of ``fn()`` over :data:`REPEAT` runs."""
    for _ in range(5):
        fn()
    wall, cpu = [], []
    for _ in range(REPEAT):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    report(label, statistics.median(wall))
    report(f"{label} [cpu]", statistics.median(cpu))


def main() -> None:
    for count in (3, 5):
        for planar in (True, False):
            points, normals = grasp(count, planar=planar)
            kind = "planar grasp" if planar else "3-D grasp"
            result = min_friction(points, normals)
            timed(
                f"min_friction, {count} contacts, {kind} (mu = {result.mu:.3f})",
                lambda p=points, n=normals: min_friction(p, n),
            )
            quality = epsilon(points, normals, mu=0.8)
            timed(
                f"epsilon L1 at mu 0.8, {count} contacts, {kind} (eps = {quality.epsilon:.3f})",
                lambda p=points, n=normals: epsilon(p, n, mu=0.8),
            )


if __name__ == "__main__":
    main()
