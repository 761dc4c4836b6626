"""Figures of a hand: the four task preshapes (paper Fig. 2) and the two trajectories (Fig. 3).

Every panel is a side view in the palm frame: x from the thumb (left) to the fingers (right)
and, downwards, the depth below the palm (palm-frame z), as the hand approaches an object
from above. Labels are in millimetres and degrees.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from preshape.arrays import FloatArray
from preshape.hand import Preshape
from preshape.hand.kinematics import digit_frames, forward_kinematics
from preshape.hand.model import Hand
from preshape.hand.preshape import PreshapeSolution, aperture_range, solve_preshape
from preshape.hand.trajectory import TrajectoryKind, trajectory

_DIGIT_COLOURS = ("#b2182b", "#2166ac", "#67a9cf")  # thumb, finger 1, finger 2
_STAGES = 5  # digit drawings along each trajectory


def hand_figure(
    hand: Hand, path: str | Path, *, aperture: float | None = None, abduction: float = 0.0
) -> Path:
    """Draw the hand's four preshapes and its PROXIMAL / DISTAL trajectories to a PNG.

    ``aperture`` (size, metres) defaults to the middle of the reachable range at
    ``abduction`` (radians); the trajectories start from the MANIPULATION preshape.
    Returns the path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if aperture is None:
        reach = aperture_range(hand, Preshape.MANIPULATION, abduction=abduction)
        aperture = 0.5 * (reach.minimum + reach.maximum)
    solutions = [solve_preshape(hand, p, aperture=aperture, abduction=abduction) for p in Preshape]

    figure = plt.figure(figsize=(14, 8.4), layout="constrained")
    grid = figure.add_gridspec(2, 4, height_ratios=(1.0, 1.1))
    figure.suptitle(
        f"Hand {hand.name!r}: task preshapes at aperture {aperture * 1e3:.0f} mm, "
        f"abduction {math.degrees(abduction):.0f}° (side view)",
        fontsize=13,
    )
    top = [figure.add_subplot(grid[0, i]) for i in range(4)]
    for axes, solution in zip(top, solutions, strict=True):
        _preshape_panel(axes, hand, solution)
    bottom = [figure.add_subplot(grid[1, 0:2]), figure.add_subplot(grid[1, 2:4])]
    start = solutions[list(Preshape).index(Preshape.MANIPULATION)]
    for axes, kind in zip(bottom, TrajectoryKind, strict=True):
        _trajectory_panel(axes, hand, kind, start)
    _share_limits(top)
    _share_limits(bottom)
    names = [
        role if hand.digits[i].name == role else f"{role} ({hand.digits[i].name})"
        for role, i in hand.role_indices.items()
    ]
    handles = [Line2D([], [], color=colour, lw=2.5, marker="o") for colour in _DIGIT_COLOURS]
    figure.legend(handles, names, loc="outside lower center", ncols=3, frameon=False)
    out = Path(path)
    figure.savefig(out, dpi=110)
    plt.close(figure)
    return out


def _preshape_panel(axes: Any, hand: Hand, solution: PreshapeSolution) -> None:
    title = solution.task.value.upper()
    if not solution.feasible:
        axes.set_title(f"{title}\nnot reachable", fontsize=11)
        axes.text(
            0.5,
            0.5,
            solution.reason,
            wrap=True,
            ha="center",
            va="center",
            fontsize=8,
            transform=axes.transAxes,
        )
        _palm(axes, hand, solution.abduction)
        _style(axes)
        return
    points = forward_kinematics(hand, solution.joints, solution.abduction)
    _digits(axes, hand, points, alpha=1.0)
    _palm(axes, hand, solution.abduction)
    q = np.degrees(solution.joints[0])
    angles = ", ".join(f"{symbol} {v:.0f}°" for symbol, v in zip("αβγ", q, strict=False))
    unit = " rad²" if solution.task is Preshape.MANIPULATION else "°"
    deviation = (
        solution.deviation
        if solution.task is Preshape.MANIPULATION
        else math.degrees(solution.deviation)
    )
    axes.set_title(
        f"{title}\n{angles}\ndepth {solution.depth * 1e3:.0f} mm, deviation {deviation:.2f}{unit}",
        fontsize=10,
    )
    _style(axes)


def _trajectory_panel(axes: Any, hand: Hand, kind: TrajectoryKind, start: PreshapeSolution) -> None:
    if not start.feasible:
        axes.set_title(f"{kind.value.upper()} trajectory: no start preshape", fontsize=11)
        _style(axes)
        return
    path = trajectory(hand, kind, start.joints, abduction=start.abduction)
    lam = path.samples(_STAGES)
    points = path.points(lam)
    for stage in range(_STAGES):
        _digits(axes, hand, points[stage], alpha=1.0 - 0.7 * stage / (_STAGES - 1))
    fine = path.tips(path.samples(200))  # the preshape is drawn darkest, the limit palest
    for digit in range(hand.n_digits):
        axes.plot(
            fine[:, digit, 0] * 1e3,
            fine[:, digit, 2] * 1e3,
            ":",
            lw=1.6,
            color=_DIGIT_COLOURS[digit],
        )
    _palm(axes, hand, start.abduction)
    moved = hand.joint_names[kind.driver]
    length = path.arc_length(path.travel[None, :])[0]
    axes.set_title(
        f"{kind.value.upper()} trajectory from the MANIPULATION preshape: {moved} joint flexes "
        f"{math.degrees(float(path.travel[0])):.0f}° to its limit\n"
        f"tip path (dotted) {length[0] * 1e3:.0f} mm long",
        fontsize=10,
    )
    _style(axes)


def _digits(axes: Any, hand: Hand, points: FloatArray, *, alpha: float) -> None:
    """Draw each digit of one configuration: ``points`` (n_digits, n_joints + 1, 3)."""
    from matplotlib.patches import Circle

    order = [hand.finger_indices[1], hand.finger_indices[0], hand.thumb_index]
    for digit in order:
        colour = _DIGIT_COLOURS[[hand.thumb_index, *hand.finger_indices].index(digit)]
        x, z = points[digit, :, 0] * 1e3, points[digit, :, 2] * 1e3
        width = 2.0 * hand.link_radii[digit].mean() * 1e3
        axes.plot(
            x, z, "-", color=colour, lw=width * 0.6, alpha=0.35 * alpha, solid_capstyle="round"
        )
        axes.plot(x, z, "o-", color=colour, lw=1.8, ms=4, alpha=alpha)
        radius = hand.digits[digit].tip_radius * 1e3
        axes.add_patch(Circle((x[-1], z[-1]), radius, fill=False, color=colour, alpha=alpha))


def _palm(axes: Any, hand: Hand, abduction: float) -> None:
    """The palm as a bar across the digit bases and abduction pivots."""
    bases, _ = digit_frames(hand, abduction)
    xs = [*(bases[:, 0] * 1e3), *(d.pivot[0] * 1e3 for d in hand.digits)]
    axes.plot([min(xs), max(xs)], [0.0, 0.0], "-", color="0.3", lw=6, solid_capstyle="butt")


def _style(axes: Any) -> None:
    axes.set_aspect("equal", adjustable="box")
    axes.set_xlabel("x (mm), thumb → fingers")
    axes.set_ylabel("depth below palm (mm)")
    axes.grid(True, lw=0.4, alpha=0.5)


def _share_limits(panels: list[Any]) -> None:
    lows = np.array([[a.get_xlim()[0], a.get_ylim()[0]] for a in panels]).min(axis=0)
    highs = np.array([[a.get_xlim()[1], a.get_ylim()[1]] for a in panels]).max(axis=0)
    for a in panels:
        a.set_xlim(lows[0] - 5, highs[0] + 5)
        a.set_ylim(highs[1] + 5, lows[1] - 5)  # depth grows downwards
