"""Planner core timings on the paper's scenes: all sets of one object for one task (from
features), and the whole way from the two simulated views to ranked grasps; then how the time
of planning all sets grows with the number of features, on random convex polyhedra of more
and more faces (fixed seeds).

The two-view lines are preceded by the time of ``prepare()`` alone (fusion and
segmentation), with the views' sizes in pixels. Each line gives the median wall time and,
beside it, the median CPU time of the process (``time.process_time``), which other work on a
shared machine does not inflate.

Run as ``python3 benchmarks/bench_planner_core.py`` (single core: set OMP_NUM_THREADS=1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from preshape.planning import FeatureLike, candidate_sets, plan, plan_features, prepare
from preshape.segmentation import segment
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import random_convex
from preshape.sensing.scan import PointCloud
from preshape.sensing.scenes import scan_scene, scene_names
from preshape.sensing.striper import scan_object
from timing import median_wall_and_cpu, report

_REPEAT = 7
#: Half-spaces of the random convex polyhedra of the growth series, and their seed.
_PLANES = (8, 10, 12, 14, 16, 18, 20, 24)
_SEED = 1


def _core(features: Sequence[FeatureLike], cloud: PointCloud, task: str) -> Callable[[], object]:
    return lambda: plan_features(
        features, task=task, obstacles=cloud.points, obstacle_normals=cloud.normals
    )


def _both(label: str, fn: Callable[[], object]) -> None:
    wall, cpu = median_wall_and_cpu(fn, repeat=_REPEAT, warmup=2)
    report(label, wall)
    report(f"{label} [cpu]", cpu)


def growth(*, repeat: int = 3) -> None:
    """Planning all sets for LATERAL on polyhedra of more faces: features, sets and medians,
    fewest features first; per set the CPU time divided by the sets."""
    print("growth with the number of features (random convex polyhedra, lateral):")
    rows = []
    for planes in _PLANES:
        scans = scan_object(random_convex(_SEED, size=0.07, planes=planes))
        features = segment(scans).features
        sets = len(candidate_sets(features)) if features else 0
        if not sets:
            continue
        cloud = fuse(scans, min_height=1e-3)
        fn = _core(features, cloud, "lateral")
        wall, cpu = median_wall_and_cpu(fn, repeat=repeat, warmup=1)
        rows.append((len(features), sets, wall, cpu))
    for count, sets, wall, cpu in sorted(rows):
        print(
            f"  {count:2d} features {sets:3d} sets: median {wall * 1e3:8.1f} ms wall "
            f"{cpu * 1e3:8.1f} ms cpu, {cpu / sets * 1e3:5.1f} ms cpu per set"
        )


def main() -> None:
    for scene in scene_names():
        scans = scan_scene(scene)
        features = segment(scans).features
        cloud = fuse(scans, min_height=1e-3)
        for task in ("precision", "lateral", "manipulation"):
            _both(
                f"plan_features {scene} {task} ({len(features)} features)",
                _core(features, cloud, task),
            )
        # The two-view path is prepare() (fuse and segment) then planning: its time grows
        # with the views' pixels, given beside it.
        pixels = " + ".join(f"{v.shape[0]}x{v.shape[1]}" for v in scans.views)
        _both(f"prepare {scene}: two views ({pixels} px)", lambda scans=scans: prepare(scans))
        _both(
            f"plan {scene} lateral: two views to ranked grasps",
            lambda scans=scans: plan(scans, task="lateral"),
        )
    growth()


if __name__ == "__main__":
    main()
