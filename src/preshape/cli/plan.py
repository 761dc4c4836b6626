"""``preshape plan``: plan grasps on a scene or a file, print them, write the plan and figures.

INPUT is a built-in scene (``cuboid``, ``small-cuboid``, ``sphere``, ``complex``), a mesh, a
scan file, a depth image (its camera JSON beside it, same name) or a point cloud (``.ply``,
``.pcd``). The command
prints a table of the grasps, best first, and the failed sets with their reasons, and writes
``plan.json`` (schema ``preshape.plan/2``) and the figures (``grasp-1.png`` … for the best
grasps, or ``object.png`` when none is found) into ``--out``. With ``--json`` the plan file
is printed to stdout and nothing else is.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from preshape.cli.hand import add_hand_argument, add_wrist_error_argument
from preshape.cli.segment import add_input_arguments, input_options
from preshape.errors import PlanningError
from preshape.hand import load_hand
from preshape.planning import PLANNED_TASKS
from preshape.viz.plan import format_deviation, format_friction

if TYPE_CHECKING:
    from preshape.planning import Failure, Grasp, Plan, PlanOptions

#: Default output folder of ``preshape plan``.
DEFAULT_OUT = "plan-out"
#: Grasps drawn, best first.
FIGURES = 3


def register(subparsers: Any) -> None:
    """Add the ``plan`` subcommand."""
    from preshape.sensing.scenes import scene_names

    parser = subparsers.add_parser(
        "plan",
        help="plan grasps for a task on a scene, mesh, scan, depth image or point cloud",
        description=(
            "Plan grasps for TASK on INPUT: a built-in scene "
            f"({', '.join(scene_names())}), a mesh, a scan file (.npz), a depth image "
            "(.png/.npy with --camera, or its camera .json beside it), a scene (.json with "
            "'views', or a .conf), a range-grid PLY or a point cloud (.ply/.pcd). "
            "Prints the grasps best first and the failed sets with their reasons; writes "
            "plan.json and figures into --out."
        ),
    )
    parser.add_argument("input", metavar="INPUT", help="built-in scene name or input file")
    add_input_arguments(parser)
    parser.add_argument(
        "--task", required=True, choices=[t.value for t in PLANNED_TASKS], help="the grasp's task"
    )
    add_hand_argument(parser)
    add_wrist_error_argument(parser)
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for plan.json and the figures (default: ./{DEFAULT_OUT})",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print the plan file to stdout and nothing else (the files are still written)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``preshape plan`` and return the exit code."""
    from preshape.planning import plan_to_dict

    result = plan_input(
        args.input,
        task=args.task,
        hand=args.hand,
        wrist_error=args.wrist_error,
        read_options=input_options(args),
    )
    written = write_outputs(result, Path(args.out), title=args.input)
    if args.json:
        print(json.dumps(plan_to_dict(result), indent=2))
        return 0
    print(plan_table(result))
    for path in written:
        print(f"wrote {path}")
    return 0


def plan_input(
    text: str,
    *,
    task: str,
    hand: str,
    wrist_error: float,
    options: PlanOptions | None = None,
    read_options: Mapping[str, Any] | None = None,
) -> Plan:
    """Plan ``task`` on INPUT ``text`` (scene name or file, read with ``read_options``: the
    camera, pose, mask and up the command line gave) with hand ``hand`` (name or file)."""
    from preshape.planning import plan

    return plan(
        text,
        task=task,
        hand=load_hand(hand),
        wrist_error=wrist_error,
        options=options,
        read_options=read_options,
    )


def write_outputs(result: Plan, out: Path, *, title: str, figures: int = FIGURES) -> list[Path]:
    """Write ``result`` as ``plan.json`` and figures of its best ``figures`` grasps (or of the
    object alone when there is none) into ``out``; return the paths written."""
    from preshape.planning import write_plan
    from preshape.viz.plan import plan_figure

    make_folder(out)
    written = [out / "plan.json"]
    write_plan(written[0], result)
    features = tuple(result.features)
    shown = min(figures, len(result.grasps))
    for rank in range(shown):
        path = out / f"grasp-{rank + 1}.png"
        written.append(plan_figure(result, path, grasp=rank, features=features, title=title))
    if not shown:
        written.append(
            plan_figure(result, out / "object.png", grasp=None, features=features, title=title)
        )
    return written


def make_folder(out: Path) -> None:
    """Make the output folder ``out``; one that cannot be made is the user's ``--out``."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise PlanningError(
            f"--out {str(out)!r}: cannot make the folder ({error.strerror}); expected a "
            "writable folder"
        ) from None


def plan_table(result: Plan) -> str:
    """The grasps of a plan as a table in mm, then the failures' reasons, why no grasping set
    formed (when none did) and the time each stage took. A tabletop scene's plan says first
    how its frame was set on the table, and what of each object."""
    grasps, failures = result.grasps, result.failures
    lines = [
        f"{result.task.value.upper()} task: {len(grasps)} grasp(s), {len(failures)} failed set(s)"
    ]
    tabletop = result.input.tabletop
    if tabletop is not None:
        lines += [f"  warning: {warning}" for warning in tabletop.warnings]
    for obj in result.objects:
        size = " x ".join(f"{v * 1e3:.0f}" for v in (obj.length, obj.width, obj.height))
        taken = sum(g.object == obj.id for g in grasps)
        note = f": {obj.note}" if obj.note else ""
        lines.append(f"  object {obj.id} ({size} mm): {taken} grasp(s){note}")
    if grasps:
        lines.append(
            f"  {'#':>2}  {'strategy':<22s} {'thumb':>5s} {'finger1':>7s} {'finger2':>7s}"
            f"  {'projected':>9s} {'actual':>7s}  {'μ':>5s}  {'deviation':>11s}"
        )
        lines.append(f"  {'':>2}  {'':<22s} {'':>5s} {'':>7s} {'':>7s}  {'(mm)':>9s} {'(mm)':>7s}")
    for rank, grasp in enumerate(grasps, start=1):
        on = grasp.digit_features
        closure = grasp.closure
        lines.append(
            f"  {rank:>2}  {_name(grasp):<22s} {on['thumb']:>5d} {on['finger1']:>7d} "
            f"{on['finger2']:>7d}  {1e3 * closure.projected_total:>9.1f} "
            f"{1e3 * closure.actual_total:>7.1f}  {format_friction(grasp):>5s}  "
            f"{format_deviation(grasp):>11s}"
        )
    for failure in failures:
        lines.append(f"  failed {failure_label(failure)}: {failure.reason}")
    if result.no_sets is not None:
        lines.append(f"  {result.no_sets.sentence}")
    timings = result.timings
    if "total" in timings:
        stages = ", ".join(
            f"{stage} {1e3 * timings[stage]:.0f} ms"
            for stage in ("sensing", "segmentation", "planning")
            if stage in timings
        )
        lines.append(f"  took {1e3 * timings['total']:.0f} ms ({stages})")
    return "\n".join(lines)


def failure_label(failure: Failure) -> str:
    """A failed set of a plan as ``set thumb 0, fingers 1 + 2`` (``object 1 set …`` on an
    object of a tabletop scene)."""
    thumb, finger1, finger2 = failure.grasping_set.ids
    on = "" if failure.object is None else f"object {failure.object} "
    return f"{on}set thumb {thumb}, fingers {finger1} + {finger2}"


def _name(grasp: Grasp) -> str:
    """A grasp's strategy, after the object it takes on a tabletop scene: ``1:Lateral-Distal``."""
    name = grasp.strategy.name
    return name if grasp.object is None else f"{grasp.object}:{name}"
