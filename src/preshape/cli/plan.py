"""``preshape plan``: plan grasps on a scene or a file, print them, write the plan and figures.

INPUT is a built-in scene (``cuboid``, ``small-cuboid``, ``sphere``, ``complex``), a mesh, a
scan file, a depth image (its camera JSON beside it, same name) or a point cloud (``.ply``,
``.pcd``). The command
prints a table of the grasps, best first, and the failed sets with their reasons, and writes
``plan.json`` (schema ``preshape.plan/1``) and the figures (``grasp-1.png`` … for the best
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
from preshape.hand import ROLES, load_hand
from preshape.planning import PLANNED_TASKS
from preshape.sensing.readers import read_input
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.viz.plan import format_deviation

if TYPE_CHECKING:
    from preshape.planning import Plan, PlanOptions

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

    options = input_options(args)
    # Read here only when options say how: a plain path keeps its own kind in the plan file.
    source = read_input(args.input, **options) if options else args.input
    result = plan_input(source, task=args.task, hand=args.hand, wrist_error=args.wrist_error)
    data = plan_to_dict(result)
    written = write_outputs(result, data, Path(args.out), title=args.input)
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(plan_table(data))
    for path in written:
        print(f"wrote {path}")
    return 0


def plan_input(
    source: str | ScanSet | PointCloud,
    *,
    task: str,
    hand: str,
    wrist_error: float,
    options: PlanOptions | None = None,
) -> Plan:
    """Plan ``task`` on INPUT ``source`` (scene name, file, or the data read from one) with hand
    ``hand`` (name or file)."""
    from preshape.planning import plan

    return plan(source, task=task, hand=load_hand(hand), wrist_error=wrist_error, options=options)


def write_outputs(
    result: Plan, data: Mapping[str, Any], out: Path, *, title: str, figures: int = FIGURES
) -> list[Path]:
    """Write ``data`` (``result``'s plan file content) as ``plan.json`` and figures of the best
    ``figures`` grasps (or of the object alone when there is none) into ``out``; return the
    paths written."""
    from preshape.planning import write_plan_data
    from preshape.viz.plan import plan_figure

    make_folder(out)
    written = [out / "plan.json"]
    write_plan_data(written[0], data)
    features = tuple(result.features)
    grasps = data["grasps"][:figures]
    for rank in range(len(grasps)):
        path = out / f"grasp-{rank + 1}.png"
        written.append(plan_figure(data, path, grasp=rank, features=features, title=title))
    if not grasps:
        written.append(
            plan_figure(data, out / "object.png", grasp=None, features=features, title=title)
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


def plan_table(data: Mapping[str, Any]) -> str:
    """The grasps of a plan dictionary as a table in mm, then the failures' reasons and the
    time each stage took."""
    grasps, failures = data["grasps"], data["failures"]
    task = str(data["task"]).upper()
    lines = [f"{task} task: {len(grasps)} grasp(s), {len(failures)} failed set(s)"]
    if grasps:
        lines.append(
            f"  {'#':>2}  {'strategy':<22s} {'thumb':>5s} {'finger1':>7s} {'finger2':>7s}"
            f"  {'projected':>9s} {'actual':>7s}  {'μ':>5s}  {'deviation':>11s}"
        )
        lines.append(f"  {'':>2}  {'':<22s} {'':>5s} {'':>7s} {'':>7s}  {'(mm)':>9s} {'(mm)':>7s}")
    for rank, grasp in enumerate(grasps, start=1):
        on = digit_features(grasp)
        closure = grasp["closure"]
        mu = grasp["quality"]["min_friction"]
        deviation = format_deviation(grasp)
        lines.append(
            f"  {rank:>2}  {grasp['strategy']:<22s} {on['thumb']:>5s} {on['finger1']:>7s} "
            f"{on['finger2']:>7s}  {1e3 * closure['projected']:>9.1f} "
            f"{1e3 * closure['actual']:>7.1f}  {'n/a' if mu is None else f'{mu:.2f}':>5s}  "
            f"{deviation:>11s}"
        )
    for failure in failures:
        lines.append(f"  failed {failure_label(failure)}: {failure['reason']}")
    timings = data.get("timings")
    if timings and "total" in timings:
        stages = ", ".join(
            f"{stage} {1e3 * timings[stage]:.0f} ms"
            for stage in ("sensing", "segmentation", "planning")
            if stage in timings
        )
        lines.append(f"  took {1e3 * timings['total']:.0f} ms ({stages})")
    return "\n".join(lines)


def digit_features(grasp: Mapping[str, Any]) -> dict[str, str]:
    """The feature id of each digit of a plan grasp, as text."""
    features = grasp["digit_features"]
    return {role: str(features[role]) for role in ROLES}


def failure_label(failure: Mapping[str, Any]) -> str:
    """A failed set of a plan as ``set thumb 0, fingers 1 + 2``."""
    on = {role: str(failure[role]) for role in ROLES}
    return f"set thumb {on['thumb']}, fingers {on['finger1']} + {on['finger2']}"
