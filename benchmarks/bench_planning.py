"""Planning benchmarks, on one core.

1. Planning every candidate set of one object's features for one task (target ≤ 50 ms).
2. Two 100 x 100 striper views to ranked grasps: segmentation and planning (target ≤ 100 ms).
   Both give the median wall time and, on a line marked ``[cpu]``, the median CPU time of the
   process (``time.process_time``), which other work on a shared machine does not inflate;
   for 1 the wall time is the plan's planning stage and the CPU line (``[cpu, prepared]``)
   the whole plan of an input segmented once.
3. How planning time grows with the number of features (standing prisms of 3 to 10 sides).
4. The fraction of the YCB objects (``shared/objects/ycb/manifest.json`` beside the
   repository, or ``--ycb DIR``) for which a grasp is found, per task; skipped when absent.

Run ``python3 benchmarks/bench_planning.py [--ycb DIR] [--ycb-limit N]``.
"""

from __future__ import annotations

from timing import median_wall_and_cpu, one_core, report

one_core()  # before numpy loads

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

import trimesh  # noqa: E402

import preshape  # noqa: E402
from preshape.errors import PreshapeError  # noqa: E402
from preshape.hand import load_hand  # noqa: E402
from preshape.planning import Plan, Prepared, prepare  # noqa: E402
from preshape.sensing.objects import cuboid  # noqa: E402
from preshape.sensing.readers import read_input  # noqa: E402
from preshape.sensing.scan import ScanSet  # noqa: E402
from preshape.sensing.scenes import scan_scene, scene_names  # noqa: E402
from preshape.sensing.striper import scan_mesh, scan_object  # noqa: E402
from preshape.sim.objects import read_manifest  # noqa: E402

TASKS = ("precision", "lateral", "manipulation")
WRIST_ERROR = 0.01
# With the default two 45-degree views and 5 mm margins this cuboid gives 100 x 100 grids.
VIEW_CUBOID = (0.066, 0.089, 0.06)
HAND = load_hand("paper")


def default_ycb() -> Path | None:
    """The first ``shared/objects/ycb`` folder beside the repository or one of its parents."""
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "shared" / "objects" / "ycb"
        if (candidate / "manifest.json").is_file():
            return candidate
    return None


def _plan(source: Prepared | ScanSet, task: str) -> Plan:
    return preshape.plan(source, task=task, hand=HAND, wrist_error=WRIST_ERROR)


def planning_stage(
    source: Prepared | ScanSet, task: str, *, repeat: int
) -> tuple[Plan, float, float]:
    """One plan of ``source``, and over the same ``repeat`` runs after it the medians
    (seconds) of its planning stage's time (every candidate set of the segmented features, as
    :func:`preshape.plan` runs it) and of the whole plan's CPU time."""
    first = _plan(source, task)  # also warms up
    stage, cpu = [], []
    for _ in range(repeat):
        start = time.process_time()
        run = _plan(source, task)
        cpu.append(time.process_time() - start)
        stage.append(run.timings["planning"])
    return first, statistics.median(stage), statistics.median(cpu)


def bench_sets() -> None:
    for name in scene_names():
        ready = prepare(scan_scene(name))
        for task in TASKS:
            plan, seconds, cpu = planning_stage(ready, task, repeat=7)
            sets = len(plan.grasps) + len(plan.failures)
            label = f"plan all {sets} sets of {name} ({len(plan.features)} features), {task}"
            report(label, seconds)
            # The whole plan of the prepared scene, in CPU time: other work on a shared
            # machine does not inflate it.
            report(f"{label} [cpu, prepared]", cpu)


def bench_views() -> None:
    scans = scan_object(cuboid(VIEW_CUBOID, name="view-cuboid"))
    shapes = " and ".join(f"{h}x{w}" for h, w in (v.shape for v in scans.views))
    for task in TASKS:
        wall, cpu = median_wall_and_cpu(partial(_plan, scans, task), repeat=7, warmup=1)
        label = f"views {shapes} -> ranked grasps, {task}"
        report(label, wall)
        report(f"{label} [cpu]", cpu)


def bench_growth() -> None:
    print("\nplanning time against the number of features (standing n-sided prisms, 64 mm across,")
    print("40 mm tall, two default views; MANIPULATION)")
    print(
        f"  {'object':<10s} {'features':>8s} {'sets':>5s} {'grasps':>6s} {'median ms':>10s}"
        f" {'ms per set':>10s}"
    )
    rows = []
    for sides in (3, 4, 5, 6, 8, 10):
        prism = trimesh.creation.cylinder(radius=0.032, height=0.04, sections=sides)
        prism.apply_translation([0.0, 0.0, 0.02])
        scans = scan_mesh(prism, source=f"{sides}-prism")
        plan, seconds, _ = planning_stage(scans, "manipulation", repeat=5)
        sets = len(plan.grasps) + len(plan.failures)
        rows.append((len(plan.features), f"{sides}-prism", sets, len(plan.grasps), seconds))
    for n, name, sets, grasps, seconds in sorted(rows, key=lambda r: (r[0], r[2])):
        per_set = f"{seconds * 1e3 / sets:10.1f}" if sets else f"{'-':>10s}"
        print(f"  {name:<10s} {n:>8d} {sets:>5d} {grasps:>6d} {seconds * 1e3:>10.1f} {per_set}")


def bench_ycb(folder: Path | None, limit: int | None) -> None:
    entries = None if folder is None else read_manifest(folder)
    if entries is None:
        print("\nYCB objects: skipped (no shared/objects/ycb/manifest.json; pass --ycb DIR)")
        return
    entries = entries[:limit]
    found = dict.fromkeys(TASKS, 0)
    start = time.perf_counter()
    print(f"\nYCB objects in {folder}: {len(entries)}, paper hand, ±10 mm wrist error")
    for entry in entries:
        marks = []
        scans = read_input(entry.mesh, source=entry.name)  # scanned once
        for task in TASKS:
            try:
                plan = preshape.plan(scans, task=task, hand=HAND, wrist_error=WRIST_ERROR)
            except PreshapeError as error:  # e.g. wider than the hand spans
                marks = [f"none: {error}"]
                break
            found[task] += bool(plan.grasps)
            marks.append(f"{task} {len(plan.grasps)}")
        print(f"  {entry.name:<28s} " + ", ".join(marks))
    print(f"  {len(entries)} objects in {time.perf_counter() - start:.0f} s")
    for task in TASKS:
        share = found[task] / len(entries) if entries else float("nan")
        print(f"  grasp found, {task:<12s}: {found[task]:>3d} / {len(entries)} = {share:.0%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ycb", type=Path, default=default_ycb(), help="YCB folder")
    parser.add_argument("--ycb-limit", type=int, default=None, help="first N YCB objects only")
    args = parser.parse_args()
    bench_sets()
    bench_views()
    bench_growth()
    bench_ycb(args.ycb, args.ycb_limit)


if __name__ == "__main__":
    main()
