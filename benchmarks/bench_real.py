"""Real depth images to ranked grasps: the GQ-CNN clutter images in ``../shared/real``.

For each PrimeSense and PhoXi image, read with its ``.intr`` and ``.tf`` as they are, set on
its table and split into objects, planned for each task with a blind ±10 mm wrist error and
with a vertical error of ±2 mm (the touch-down protocol's, #19): how many objects, how many of
them get a grasp, how many grasps are in force closure at the hand's friction, how many
contacts lie on inferred sides, and the time to prepare (read, level, isolate, segment, fuse)
and to plan. Skips when the data is absent.

Run as ``python3 benchmarks/bench_real.py`` (one core: set OMP_NUM_THREADS=1).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from preshape.errors import PreshapeError
from preshape.planning import PLANNED_TASKS, plan, prepare

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real" / "gqcnn"
CAMERAS = {"primesense": "primesense/primesense.tf", "phoxi": "phoxi/phoxi_to_world.tf"}
ERRORS = {"blind": 0.01, "z 2 mm": (0.01, 0.01, 0.002)}


def main() -> None:
    if not REAL.is_dir():
        print(f"skipped: {REAL} is absent")
        return
    print(
        f"{'image':<14s} {'objects':>7s} {'prep s':>6s}  "
        + "  ".join(f"{task.value[:5]}:{name:<7s}" for task in PLANNED_TASKS for name in ERRORS)
    )
    prepared, planned = [], []
    for camera, pose in CAMERAS.items():
        for i in range(5):
            depth = REAL / "clutter" / camera / f"depth_{i}.npy"
            options = {
                "camera": REAL / "calib" / camera / f"{camera}.intr",
                "pose": REAL / "calib" / pose,
            }
            start = time.perf_counter()
            try:
                ready = prepare(depth, read_options={k: str(v) for k, v in options.items()})
            except PreshapeError as error:
                print(f"{camera} {i:<5d} refused: {error}")
                continue
            prepared.append(time.perf_counter() - start)
            cells = []
            for task in PLANNED_TASKS:
                for error in ERRORS.values():
                    start = time.perf_counter()
                    result = plan(ready, task=task, wrist_error=error)
                    planned.append(time.perf_counter() - start)
                    grasped = len({g.object for g in result.grasps})
                    closed = sum(g.quality.force_closure for g in result.grasps)
                    cells.append(f"{grasped}/{len(ready.objects)} {closed:>3d}fc")
            print(
                f"{camera} {i:<8d} {len(ready.objects):>7d} {prepared[-1]:6.2f}  "
                + "  ".join(f"{cell:<13s}" for cell in cells)
            )
    medians = statistics.median(prepared), statistics.median(planned)
    print(
        "cells: objects grasped / objects, and grasps in force closure; "
        f"median prepare {medians[0]:.2f} s, plan {medians[1]:.2f} s"
    )


if __name__ == "__main__":
    main()
