"""Sensing benchmarks: the simulated striper on one 100 x 100 view, and fusion of views.

Each fusion line gives the median wall time and, below it, the median CPU time of the process
(``time.process_time``), which other work on a shared machine does not inflate.

Run as ``python3 benchmarks/bench_sensing.py`` (single core: set OMP_NUM_THREADS=1).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from preshape.planning.options import PlanOptions
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import cuboid, procedural_set, sphere
from preshape.sensing.scan import ScanSet
from preshape.sensing.scenes import scan_scene
from preshape.sensing.striper import scan_mesh, scan_object
from timing import median_seconds, median_wall_and_cpu, report

# Looking straight down from 0.5 m; with no margin a 99 mm footprint gives a 100 x 100 grid.
DOWN = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.5], [0, 0, 0, 1]])


def _both(label: str, fn: Callable[[], object], *, repeat: int = 20) -> None:
    wall, cpu = median_wall_and_cpu(fn, repeat=repeat, warmup=2)
    report(label, wall)
    print(f"    CPU median {cpu * 1e3:.3f} ms")


def main() -> None:
    for obj in (sphere(0.0495), cuboid((0.099, 0.099, 0.04))):
        options = {"views": [DOWN], "noise": 1.0, "margin": 0.0, "face_labels": obj.face_labels}
        view = scan_mesh(obj.mesh, **options).views[0]  # type: ignore[arg-type]
        assert view.shape == (100, 100), view.shape
        label = f"striper, one 100x100 view, {obj.name} ({len(obj.mesh.faces)} faces)"
        report(label, median_seconds(lambda o=obj, k=options: scan_mesh(o.mesh, **k)))
        single = ScanSet((view,))
        _both("fuse one 100x100 view (points, normals)", lambda s=single: fuse(s))
    objects = procedural_set()
    scans = [scan_object(obj, noise=1.0) for obj in objects]
    pixels = sum(v.shape[0] * v.shape[1] for s in scans for v in s.views)
    report(
        f"striper, two default views of {len(objects)} procedural objects ({pixels} px)",
        median_seconds(lambda: [scan_object(obj, noise=1.0) for obj in objects], repeat=5),
    )
    _both(
        f"fuse the two views of {len(objects)} procedural objects",
        lambda: [fuse(s) for s in scans],
        repeat=5,
    )
    # The planner's call: points above the table, one per collision voxel.
    voxel = PlanOptions().voxel
    for scene in ("cuboid", "sphere", "complex"):
        views = scan_scene(scene)
        _both(
            f"fuse {scene} scene above the table, {voxel * 1e3:.0f} mm voxels",
            lambda v=views: fuse(v, min_height=1e-3, voxel=voxel),
        )


if __name__ == "__main__":
    main()
