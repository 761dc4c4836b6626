"""Simulated execution: the time of one trial, and held / success rate on the paper's scenes.

For every scene and planned task: the best grasp at zero wrist error (held or not, the gravity
test) and its success rate under 10 wrist errors drawn in the +-10 mm box (seed 0).

Run as ``python3 benchmarks/bench_sim.py`` (single core: set OMP_NUM_THREADS=1).
"""

from __future__ import annotations

from functools import partial

from preshape.planning import plan
from preshape.sensing.scenes import scene_names
from preshape.sim import grasp_from_plan, load_object, make_simulation, run_trial
from preshape.sim.verification import verify
from timing import median_wall_and_cpu, report

TASKS = ("precision", "lateral", "manipulation")


def main() -> None:
    rows = []
    for scene in scene_names():
        obj = load_object(scene)
        for task in TASKS:
            planned = plan(scene, task=task)
            if not planned.grasps:
                rows.append(f"{scene:<13s} {task:<13s} no grasp planned")
                continue
            hand, grasp = grasp_from_plan(planned)
            sim = make_simulation(hand, obj)
            if scene == "cuboid":
                for gravity in (False, True):
                    fn = partial(run_trial, sim, grasp, gravity=gravity)
                    label = f"run_trial {scene} {task} ({'with' if gravity else 'no'} gravity test)"
                    wall, cpu = median_wall_and_cpu(fn, repeat=5, warmup=2)
                    report(label, wall)
                    report(f"{label} [cpu]", cpu)
            result = verify(planned, obj, trials=10, wrist_error=0.01, seed=0)
            zero = result.trials[0]
            gravity = "-" if zero.gravity is None else f"{sum(zero.gravity)}/6"
            failures = sorted({t.reason.split(":")[0] for t in result.trials[1:] if not t.held})
            rows.append(
                f"{scene:<13s} {task:<13s} {result.strategy:<22s} "
                f"zero error {'held' if zero.held else 'NOT held':<8s} gravity {gravity:<4s} "
                f"+-10 mm {result.success_rate * 100:5.1f}%  {'; '.join(failures)}"
            )
    print("\n".join(rows))


if __name__ == "__main__":
    main()
