"""Where the time of planning one set goes, and what it depends on, on one core.

1. The steps of planning one set, on the paper's scenes with each task: fitting the
   preshape; the trajectories tried (opening clear of the object, closing at the planned
   pose, the wrist error check at the corners of the box); choosing one (with the closure
   of a trajectory that could not open, for its note); the contacts on the features' own
   points; quality. Milliseconds per set from cProfile's cumulative times, averaged over the
   sets, with the profiler's own cost in them, so they add up to more than the plain medians
   of ``bench_planning.py``. Sub-steps (indented) are counted in their step and wherever
   else they are called.
2. How planning time depends on how many object points the collision checks see
   (``PlanOptions.voxel``): the cuboid, LATERAL.
3. How the cost of sweeping the digits for first contacts grows with the number of wrist
   poses swept at once (:func:`~preshape.planning.first_contacts.first_contacts` on P poses, the
   P = 1 pose of the cuboid's best LATERAL grasp shifted within the wrist error box): the
   share of it that does not grow with P is what batching the sets would save.

Run ``python3 benchmarks/bench_plan_steps.py``.
"""

from __future__ import annotations

from timing import median_wall_and_cpu, one_core, report

one_core()  # before numpy loads

import cProfile  # noqa: E402
import pstats  # noqa: E402
from collections.abc import Callable  # noqa: E402
from types import CodeType  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

import preshape  # noqa: E402
from preshape.hand import load_hand, trajectory  # noqa: E402
from preshape.planning import (  # noqa: E402
    PlanOptions,
    Prepared,
    clearance,
    digit_planes,
    first_contacts,
    fitting,
    prepare,
    trajectories,
)
from preshape.planning import planner as planner_module  # noqa: E402
from preshape.planning.obstacles import obstacles_from  # noqa: E402
from preshape.quality import epsilon, min_friction  # noqa: E402
from preshape.sensing.scenes import scan_scene, scene_names  # noqa: E402

TASKS = ("precision", "lateral", "manipulation")
HAND = load_hand("paper")
RUNS = 10


def _inner(fn: Callable[..., Any], name: str) -> CodeType:
    """The code of the function ``name`` defined in ``fn``'s body."""
    return next(
        const
        for const in fn.__code__.co_consts
        if isinstance(const, CodeType) and const.co_name == name
    )


#: (label, depth, code): the steps of one set, sub-steps at depth 1. The clearance is the
#: function that ``clearance_at`` makes, called for every opening tried.
STEPS: tuple[tuple[str, int, CodeType], ...] = (
    ("fit the preshape", 0, fitting.fit_preshape.__code__),
    ("try a trajectory", 0, trajectories.try_trajectory.__code__),
    ("object points in the digits' planes", 1, digit_planes.point_slabs.__code__),
    ("clearance of the opened digits", 1, _inner(clearance.clearance_at, "gaps")),
    ("first contacts", 1, first_contacts.first_contacts.__code__),
    ("wrist error check", 1, first_contacts.meets_object.__code__),
    ("choose a trajectory", 0, trajectories.choose_trajectory.__code__),
    ("contacts on the features' points", 0, clearance.touching_point.__code__),
    ("minimum friction", 0, min_friction.__code__),
    ("epsilon and force closure", 0, epsilon.__code__),
)


def _cumulative(stats: pstats.Stats, code: CodeType) -> float:
    """Seconds spent in the function of ``code`` and what it called, over the profiled runs."""
    key = (code.co_filename, code.co_firstlineno, code.co_name)
    row = stats.stats.get(key)  # type: ignore[attr-defined]
    return 0.0 if row is None else float(row[3])


def bench_steps() -> None:
    print("per set, profiled (ms per set and share of planning)")
    for scene in scene_names():
        ready = prepare(scan_scene(scene))
        for task in TASKS:
            plan = preshape.plan(ready, task=task, hand=HAND)
            sets = len(plan.grasps) + len(plan.failures)
            if not sets:
                continue
            profile = cProfile.Profile()
            profile.enable()
            for _ in range(RUNS):
                preshape.plan(ready, task=task, hand=HAND)
            profile.disable()
            stats = pstats.Stats(profile)
            total = _cumulative(stats, planner_module.plan.__code__) / (RUNS * sets)
            print(f"  {scene}, {task}: {sets} sets, {total * 1e3:.1f} ms per set")
            for label, depth, code in STEPS:
                spent = _cumulative(stats, code) / (RUNS * sets)
                indent = "    " * (depth + 1)
                print(
                    f"  {indent}{label:<{40 - 4 * depth}s} {spent * 1e3:6.2f} ms"
                    f" {100 * spent / total:5.1f} %"
                )


def bench_voxels() -> None:
    print("\nplanning time against the collision checks' points (cuboid, LATERAL)")
    scans = scan_scene("cuboid")
    for voxel in (0.003, 0.0045, 0.006):
        options = PlanOptions(voxel=voxel)
        ready = prepare(scans, options=options)
        wall, cpu = median_wall_and_cpu(
            lambda r=ready, o=options: preshape.plan(r, task="lateral", hand=HAND, options=o),
            repeat=11,
        )
        label = f"voxel {voxel * 1e3:.1f} mm, {len(ready.obstacles)} points"
        report(label, wall)
        report(f"{label} [cpu]", cpu)


def _sweep_inputs() -> tuple[Any, Any, Any, PlanOptions]:
    """The expanded preshape's trajectory, wrist pose and collision points of the cuboid's
    best LATERAL grasp."""
    options = PlanOptions()
    ready: Prepared = prepare(scan_scene("cuboid"))
    best = preshape.plan(ready, task="lateral", hand=HAND).best
    assert best is not None
    expanded = best.joints["expanded"]
    path = trajectory(HAND, best.strategy.trajectory, expanded.joints, abduction=expanded.abduction)
    obstacles = obstacles_from(
        ready.features,
        extra_points=ready.obstacles,
        extra_normals=ready.obstacle_normals,
        voxel=options.voxel,
        adopt=options.adopt,
    )
    return path, best.wrist_pose, obstacles, options


def bench_batching() -> None:
    print("\nfirst contacts against the number of wrist poses swept at once (cuboid, LATERAL)")
    path, pose, obstacles, options = _sweep_inputs()
    rng = np.random.default_rng(0)
    for count in (1, 2, 4, 8, 16):
        poses = np.repeat(pose[None], count, axis=0)
        poses[1:, :3, 3] += rng.uniform(-0.01, 0.01, size=(count - 1, 3))

        def sweep(p: np.ndarray = poses) -> object:
            slabs = digit_planes.point_slabs(HAND, path.abduction, p, obstacles)
            return first_contacts.first_contacts(
                HAND,
                path,
                p,
                obstacles,
                samples=options.trajectory_samples,
                bisections=options.bisections,
                slabs=slabs,
            )

        wall, cpu = median_wall_and_cpu(sweep, repeat=21)
        report(f"{count:2d} poses", wall)
        report(f"{count:2d} poses, per pose [cpu]", cpu / count)


def main() -> None:
    bench_steps()
    bench_voxels()
    bench_batching()


if __name__ == "__main__":
    main()
