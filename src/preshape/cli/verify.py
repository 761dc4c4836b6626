"""``preshape verify``: execute a planned grasp in MuJoCo, at zero wrist error and under errors.

Prints the success rate and a table of trials (millimetres and degrees); with ``--json`` one
JSON object ``{"grasp", "strategy", "trials": [...], "success_rate"}`` in SI units, each trial
with ``held``, ``reason``, ``wrist_error``, ``slip``, ``rotation``, ``rise``, ``digits`` and
``gravity`` (held per direction, for trials that held the lift).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any

from preshape.cli.hand import add_wrist_error_argument
from preshape.errors import PlanningError, SimError
from preshape.planning.wrist_error import parse_wrist_error


def register(subparsers: Any) -> None:
    """Add the ``verify`` subcommand."""
    parser = subparsers.add_parser(
        "verify",
        help="execute a planned grasp in MuJoCo under sampled wrist errors",
        description="Execute a plan file's grasp in MuJoCo at zero wrist error and under "
        "--trials errors drawn uniformly in +-WRIST_ERROR.",
    )
    parser.add_argument("plan", metavar="PLAN.json", help="plan file (preshape.plan/2)")
    parser.add_argument(
        "--object",
        required=True,
        metavar="MESH|SCENE",
        help="the object's mesh file (pose from the plan's T_world_object), or a built-in scene",
    )
    parser.add_argument("--trials", type=int, default=10, metavar="K", help="sampled trials")
    add_wrist_error_argument(parser)
    parser.add_argument("--seed", type=int, default=0, help="seed of the wrist errors")
    parser.add_argument("--grasp", type=int, default=0, metavar="N", help="grasp index (0 best)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--snapshot", metavar="PNG", help="picture of the closed grasp")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``preshape verify`` and return the exit code."""
    if args.trials < 0:
        raise SimError(f"--trials: expected a count >= 0, got {args.trials}")
    parse_wrist_error(args.wrist_error, name="--wrist-error", error=SimError)
    # Headless offscreen rendering; must be chosen before MuJoCo is imported.
    os.environ.setdefault("MUJOCO_GL", "egl")

    from preshape.planning import read_plan
    from preshape.sim import grasp_from_plan, load_object, make_simulation
    from preshape.sim.snapshot import snapshot
    from preshape.sim.verification import verify

    try:
        plan = read_plan(args.plan)
    except PlanningError as error:
        raise SimError(str(error)) from None
    obj = load_object(args.object, T_world_object=plan.input.T_world_object)
    result = verify(
        plan,
        obj,
        grasp=args.grasp,
        trials=args.trials,
        wrist_error=args.wrist_error,
        seed=args.seed,
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=1))
    else:
        print(_table(result.to_dict()))
    if args.snapshot:
        hand, grasp = grasp_from_plan(plan, index=args.grasp)
        how = snapshot(make_simulation(hand, obj), grasp, args.snapshot)
        if not args.json:
            print(f"snapshot ({how}) written to {args.snapshot}")
    return 0


def _table(out: dict[str, Any]) -> str:
    lines = [
        f"grasp {out['grasp']} {out['strategy']}: success rate {out['success_rate'] * 100:.0f}% "
        f"of {max(len(out['trials']) - 1, 1)} trials",
        f"{'trial':>5s} {'error x y z (mm)':>20s} {'held':>5s} {'slip mm':>8s} {'rot °':>6s} "
        f"{'rise mm':>8s} {'gravity':>7s}  digits / reason",
    ]
    for t in out["trials"]:
        error = " ".join(f"{v * 1e3:6.1f}" for v in t["wrist_error"])
        gravity = "-" if t["gravity"] is None else f"{sum(t['gravity'].values())}/6"
        detail = t["reason"] or ", ".join(t["digits"])
        lines.append(
            f"{t['trial']:>5d} {error:>20s} {'yes' if t['held'] else 'no':>5s} "
            f"{t['slip'] * 1e3:8.1f} {math.degrees(t['rotation']):6.1f} {t['rise'] * 1e3:8.1f} "
            f"{gravity:>7s}  {detail}"
        )
    return "\n".join(lines)
