"""``preshape bench``: scan, plan and verify a set of objects, with the ablations, and report.

Results go to ``OUT/results.jsonl`` one object per line as each finishes, so a run that was
interrupted resumes where it stopped; the report is ``OUT/report.md``, ``OUT/report.json``
and four PNG plots.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from preshape.cli.hand import add_wrist_error_argument
from preshape.errors import SimError
from preshape.planning.wrist_error import parse_wrist_error


def register(subparsers: Any) -> None:
    """Add the ``bench`` subcommand."""
    parser = subparsers.add_parser(
        "bench",
        help="benchmark the planner in simulation, with ablations",
        description="For each object: scan with two views, plan every task, and execute the "
        "grasps (and the no-expansion, PROXIMAL-always, DISTAL-always and naive ablations) at "
        "zero wrist error and under --trials sampled errors.",
    )
    parser.add_argument(
        "--objects",
        default="builtin",
        metavar="builtin|DIR",
        help="'builtin' (procedural set and the paper's scenes) or a folder of meshes with an "
        "optional manifest.json",
    )
    parser.add_argument(
        "--names", nargs="+", default=(), metavar="NAME", help="only these objects of the folder"
    )
    parser.add_argument(
        "--tasks",
        nargs="+",
        default=["precision", "lateral", "manipulation"],
        metavar="TASK",
        help="tasks planned per object",
    )
    parser.add_argument(
        "--trials", type=int, default=10, metavar="K", help="sampled wrist errors per grasp"
    )
    add_wrist_error_argument(parser)
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="processes")
    parser.add_argument("--out", default="bench-out", metavar="DIR", help="results folder")
    parser.add_argument("--seed", type=int, default=0, help="seed of the wrist errors")
    parser.add_argument(
        "--limit",
        type=int,
        default=None,
        metavar="N",
        help="stop after N more objects (resume later with the same options)",
    )
    parser.set_defaults(func=run)


def _bar(done: int, total: int, name: str) -> None:
    filled = round(30 * done / max(total, 1))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} {name[:40]:<40s}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Run ``preshape bench`` and return the exit code."""
    from dataclasses import asdict

    from preshape.bench import (
        BenchConfig,
        builtin_objects,
        folder_objects,
        run_benchmark,
        write_report,
    )
    from preshape.bench.report import percent
    from preshape.planning.inputs import parse_task

    if args.trials < 0:
        raise SimError(f"--trials: expected a count >= 0, got {args.trials}")
    parse_wrist_error(args.wrist_error, name="--wrist-error", error=SimError)
    if args.limit is not None and args.limit < 0:
        raise SimError(f"--limit: expected a count >= 0, got {args.limit}")
    for task in args.tasks:
        parse_task(task)
    os.environ.setdefault("MUJOCO_GL", "egl")
    objects = (
        builtin_objects(seed=args.seed)
        if args.objects == "builtin"
        else folder_objects(args.objects, names=tuple(args.names))
    )
    config = BenchConfig(
        tasks=tuple(args.tasks), trials=args.trials, wrist_error=args.wrist_error, seed=args.seed
    )
    records = run_benchmark(
        objects, config, args.out, jobs=args.jobs, limit=args.limit, progress=_bar
    )
    summary = write_report(records, asdict(config), args.out)
    for name, v in summary["variants"].items():
        print(
            f"{name:<13s} planned {v['planned']}/{v['attempts']}  "
            f"zero error {percent(v['zero_error'])}  under error {percent(v['sampled'])}  "
            f"gravity under error {percent(v['gravity_sampled'])}"
        )
    print(f"{len(records)}/{len(objects)} objects; report in {args.out}/report.md")
    return 0
