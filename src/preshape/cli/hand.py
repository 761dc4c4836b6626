"""``preshape hand``: describe a hand, fit a task preshape, draw the preshapes.

Without ``--json`` it prints a summary in millimetres and degrees; with ``--json`` one JSON
object: ``hand`` (every description field, SI) and, with ``--task``, ``preshape``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from preshape.errors import HandError
from preshape.hand import (
    BUILTIN_HANDS,
    Hand,
    Preshape,
    PreshapeSolution,
    aperture_range,
    hand_to_dict,
    load_hand,
    solve_preshape,
)
from preshape.planning.wrist_error import MAX_WRIST_ERROR


def add_hand_argument(parser: argparse.ArgumentParser) -> None:
    """Add the ``--hand NAME|FILE`` option that every command taking a hand shares."""
    parser.add_argument(
        "--hand",
        default="paper",
        metavar="NAME|FILE",
        help=f"built-in hand ({', '.join(BUILTIN_HANDS)}) or a .toml/.json file (default: paper)",
    )


def add_wrist_error_argument(parser: argparse.ArgumentParser) -> None:
    """Add the ``--wrist-error METRES`` option of the commands that plan or execute grasps."""
    parser.add_argument(
        "--wrist-error",
        type=float,
        default=0.01,
        metavar="METRES",
        help="wrist positioning error: half-width of the error box in x, y and z of the palm "
        f"frame, at most {MAX_WRIST_ERROR} (default 0.01)",
    )


def register(subparsers: Any) -> None:
    """Add the ``hand`` subcommand."""
    parser = subparsers.add_parser(
        "hand",
        help="describe a hand, fit a task preshape to an aperture, draw its preshapes",
        description="Describe a hand; with --task and --aperture, fit that preshape.",
    )
    add_hand_argument(parser)
    parser.add_argument(
        "--task", choices=[p.value for p in Preshape], help="preshape to fit to --aperture"
    )
    parser.add_argument(
        "--aperture",
        type=float,
        metavar="METRES",
        help="aperture size: thumb tip to the midpoint of the finger tips, metres",
    )
    parser.add_argument(
        "--abduction",
        type=float,
        metavar="RAD",
        help="finger abduction in radians (default: 0, or the nearest limit of the hand)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--figure", metavar="PNG", help="draw the preshapes and trajectories")
    parser.add_argument(
        "--mjcf", metavar="OUT.xml", help="write the hand's MuJoCo model (MJCF) to OUT.xml"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``preshape hand`` and return the exit code."""
    hand = load_hand(args.hand)
    if (args.task is None) != (args.aperture is None):
        raise HandError("--task and --aperture: expected both or neither")
    low, high = hand.abduction.lower, hand.abduction.upper
    abduction = min(max(0.0, low), high) if args.abduction is None else args.abduction
    solution = None
    if args.task is not None:
        solution = solve_preshape(hand, args.task, aperture=args.aperture, abduction=abduction)
    if args.json:
        out: dict[str, Any] = {"hand": hand_to_dict(hand)}
        if solution is not None:
            out["preshape"] = preshape_to_dict(hand, solution)
        print(json.dumps(out, indent=2))
    else:
        print(_summary(hand, solution, abduction))
    if args.figure:
        from preshape.viz.hand import hand_figure

        aperture = solution.aperture if solution is not None and solution.feasible else None
        hand_figure(hand, args.figure, aperture=aperture, abduction=abduction)
        if not args.json:
            print(f"figure written to {args.figure}")
    if args.mjcf:
        _write_mjcf(hand, args.mjcf)
        if not args.json:
            print(f"MuJoCo model written to {args.mjcf}")
    return 0


def _write_mjcf(hand: Hand, path: str) -> None:
    from preshape.sim.model import model_xml

    try:
        with open(path, "w", encoding="utf-8") as out:
            out.write(model_xml(hand))
    except OSError as error:
        raise HandError(f"--mjcf {path!r}: cannot be written: {error.strerror}") from None


def preshape_to_dict(hand: Hand, solution: PreshapeSolution) -> dict[str, Any]:
    """The ``preshape`` JSON object: joints and tips by digit role, SI units."""
    roles = hand.role_indices

    def by_role(array: np.ndarray) -> dict[str, list[float] | None]:
        if not solution.feasible:
            return {role: None for role in roles}
        return {role: [float(v) for v in array[i]] for role, i in roles.items()}

    def number(value: float) -> float | None:
        return value if math.isfinite(value) else None

    return {
        "task": solution.task.value,
        "aperture": number(solution.aperture),
        "radial_offset": number(solution.radial_offset),
        "joints": by_role(solution.joints) | {"abduction": solution.abduction},
        "tips_palm": by_role(solution.tips_palm),
        "depth": number(solution.depth),
        "deviation": number(solution.deviation),
        "feasible": solution.feasible,
        "reason": solution.reason,
    }


def _summary(hand: Hand, solution: PreshapeSolution | None, abduction: float) -> str:
    lines = [f"hand {hand.name}: {hand.description}"]
    lines.append(
        f"  abduction {math.degrees(hand.abduction.lower):.0f}° to "
        f"{math.degrees(hand.abduction.upper):.0f}°, "
        + ", ".join(f"{n} {'+' if s > 0 else '-'}δ" for n, s in hand.abduction.signs)
    )
    for joint in hand.joints:
        text = f"  joint {joint.name:<9s} {math.degrees(joint.lower):6.1f}° to "
        text += f"{math.degrees(joint.upper):6.1f}°"
        if joint.coupling is not None:
            c = joint.coupling
            text += f"  = {c.ratio:.4g} × {c.driver} + {math.degrees(c.offset):.1f}°"
        lines.append(text)
    for role, i in hand.role_indices.items():
        d = hand.digits[i]
        links = ", ".join(f"{link.length * 1e3:.1f}" for link in d.links)
        lines.append(
            f"  {role:<8s} {d.name:<8s} base ({', '.join(f'{v * 1e3:.1f}' for v in d.base)}) mm"
            f"  links {links} mm  tip radius {d.tip_radius * 1e3:.1f} mm"
        )
    lines.append(f"aperture sizes reachable at abduction {math.degrees(abduction):.1f}°:")
    for preshape in Preshape:
        reach = aperture_range(hand, preshape, abduction=abduction)
        ideal = (
            "never ideal"
            if reach.ideal_minimum is None or reach.ideal_maximum is None
            else f"ideal {reach.ideal_minimum * 1e3:.1f} to {reach.ideal_maximum * 1e3:.1f} mm"
        )
        lines.append(
            f"  {preshape.value:<12s} {reach.minimum * 1e3:6.1f} to "
            f"{reach.maximum * 1e3:6.1f} mm, {ideal}"
        )
    if solution is not None:
        lines.append(
            f"{solution.task.value} preshape at aperture {solution.aperture * 1e3:.1f} mm:"
        )
        if not solution.feasible:
            lines.append(f"  not feasible: {solution.reason}")
        else:
            q = ", ".join(
                f"{n} {math.degrees(v):.1f}°"
                for n, v in zip(hand.joint_names, solution.joints[0], strict=True)
            )
            lines.append(f"  joints {q}, abduction {math.degrees(solution.abduction):.1f}°")
            lines.append(
                f"  tip depth below the palm {solution.depth * 1e3:.1f} mm, "
                f"radial tip offset {solution.radial_offset * 1e3:.1f} mm"
            )
            for role, i in hand.role_indices.items():
                tip = ", ".join(f"{v * 1e3:.1f}" for v in solution.tips_palm[i])
                lines.append(f"  {role:<8s} tip ({tip}) mm")
    return "\n".join(lines)
