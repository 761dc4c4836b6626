"""Figures of planned grasps, like the paper's Figures 4–7.

A figure shows one grasp of a :class:`~preshape.planning.Plan` in three views:
perspective, side and top. The object is drawn as its feature points, one colour per
feature, with the features' boundary points in black, painted farthest first so that nearer
surfaces cover farther ones; the hand as circles at its joints and tips and straight lines
for its links, at the grasp joints and placed with the wrist pose; each digit's trajectory
from the expanded preshape to its contact as a dashed curve, with the expanded preshape
drawn faintly. The side and top views add each fingertip's hemisphere as a circle of its
radius, and the contacts are crosses. When the plan rejected the other trajectory, its tip
paths from the fitted preshape to the joint limits are dotted, as in the paper's Figure 7(d).

The side view looks along the horizontal axis perpendicular to the hand's thumb → fingers
axis (palm x), so that the closing digits move across it; the top view looks down the world
z axis with the same horizontal axis. Both are world coordinates turned about z, labelled in
millimetres. Geometry comes from :func:`grasp_drawing`, which is drawing-free and testable.
:func:`range_figure` draws the range data of the views, one colour per view (Figures 6(a)
and 7(a)).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray
from preshape.errors import PlanningError
from preshape.hand.kinematics import digit_frames, forward_kinematics, palm_to_world
from preshape.hand.model import Hand
from preshape.hand.rules import Preshape
from preshape.hand.trajectory import TrajectoryKind, trajectory
from preshape.planning.reasons import NoteKind
from preshape.planning.result import Grasp, Plan
from preshape.sensing.fusion import TABLE_HEIGHT
from preshape.sensing.scan import ScanSet

_ROLE_COLOURS = {"thumb": "#b2182b", "finger1": "#2166ac", "finger2": "#1b9e77"}
_FEATURE_COLOURS = ("#e6ab02", "#66a61e", "#e7298a", "#7570b3", "#a6761d", "#1f78b4")
_MAX_POINTS = 2500  # object points drawn per view: enough to read the shape, quick to render


class DrawnFeature(Protocol):
    """What a figure needs of a feature: its id and member points (N, 3) in metres; its
    ``boundary`` points (M, 3), when it has them, are drawn in black."""

    @property
    def id(self) -> int: ...

    @property
    def points(self) -> FloatArray: ...


@dataclass(frozen=True)
class GraspDrawing:
    """World-frame geometry of one grasp.

    ``grasp`` and ``expanded`` : (n_digits, n_joints + 1, 3) float, metres — each digit's
    base, further joints and tip point at the grasp and at the expanded preshape; ``paths`` :
    (samples, n_digits, 3) float, metres — the tip points along the planned trajectory from
    the expanded preshape to the grasp; ``palm`` : (n_digits, 3) float, metres — the digit
    bases at the grasp abduction; ``contacts`` and ``normals`` : (K, 3) float — contact points
    (metres) and unit outward object normals; ``roles`` : the digit index of each role;
    ``rejected`` : (samples, n_digits, 3) float, metres — when the plan rejected the other
    trajectory (``rejected_kind``), its tip paths from the fitted preshape to the joint
    limits, as the paper's Figure 7(d) shows them; else (0, n_digits, 3) and ``""``.
    """

    hand: Hand
    grasp: FloatArray
    expanded: FloatArray
    paths: FloatArray
    palm: FloatArray
    contacts: FloatArray
    normals: FloatArray
    roles: dict[str, int]
    rejected: FloatArray
    rejected_kind: str


def grasp_drawing(
    plan: Plan, *, grasp: int = 0, samples: int = 60, hand: Hand | None = None
) -> GraspDrawing:
    """The world-frame geometry of ``plan.grasps[grasp]``.

    The tip paths follow the grasp's trajectory (:func:`preshape.hand.trajectory`) from the
    ``expanded`` joints, each digit by its own travel to the ``grasp`` joints, in ``samples``
    steps. ``hand`` defaults to the plan's own.
    """
    if not 0 <= grasp < len(plan.grasps):
        raise PlanningError(f"grasp {grasp}: expected an index in [0, {len(plan.grasps)})")
    entry = plan.grasps[grasp]
    hand = plan.hand if hand is None else hand
    T = entry.wrist_pose
    final, expanded = entry.joints["grasp"], entry.joints["expanded"]
    q_grasp, abduction, q_expanded = final.joints, final.abduction, expanded.joints
    kind = entry.strategy.trajectory
    path = trajectory(hand, kind, q_expanded, abduction=abduction)
    travel = q_grasp[:, kind.driver] - q_expanded[:, kind.driver]
    tips = path.tips(np.linspace(0.0, 1.0, samples)[:, None] * travel)
    bases, _ = digit_frames(hand, abduction)
    contacts = entry.contacts
    other = next(k for k in TrajectoryKind if k is not kind)
    rejected = np.zeros((0, hand.n_digits, 3))
    note = entry.trajectories.get(other.value)
    if note is not None and note.kind is NoteKind.REJECTED:
        closing = trajectory(hand, other, entry.joints["preshape"].joints, abduction=abduction)
        rejected = palm_to_world(T, closing.tips(closing.samples(samples)))
    return GraspDrawing(
        hand=hand,
        grasp=palm_to_world(T, forward_kinematics(hand, q_grasp, abduction)),
        expanded=palm_to_world(T, forward_kinematics(hand, q_expanded, abduction)),
        paths=palm_to_world(T, tips),
        palm=palm_to_world(T, bases),
        contacts=np.array([c.point for c in contacts], dtype=float).reshape(-1, 3),
        normals=np.array([c.normal for c in contacts], dtype=float).reshape(-1, 3),
        roles=hand.role_indices,
        rejected=rejected,
        rejected_kind=other.value if len(rejected) else "",
    )


def view_axes(T_world_palm: ArrayLike) -> FloatArray:
    """The side view's horizontal axis, depth axis and up axis as rows of a (3, 3) rotation.

    The horizontal axis is the palm's x axis (thumb → fingers) laid flat on the ground; when
    that axis is vertical, world x is used.
    """
    x = np.asarray(T_world_palm, dtype=float)[:3, 0].copy()
    x[2] = 0.0
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    up = np.array([0.0, 0.0, 1.0])
    return np.array([x, np.cross(up, x), up])


def plan_figure(
    plan: Plan,
    path: str | Path,
    *,
    grasp: int | None = 0,
    features: Sequence[DrawnFeature] = (),
    title: str = "",
) -> Path:
    """Draw ``plan.grasps[grasp]`` in perspective, side and top views to a PNG.

    ``grasp=None`` draws the object alone (for a plan without grasps). ``features``: the
    plan's features with their points and boundaries (e.g. the segmentation's, as a
    :class:`~preshape.planning.Plan` holds them). ``title`` leads the figure's heading (e.g.
    the scene's name). Returns the path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drawing = None if grasp is None else grasp_drawing(plan, grasp=grasp)
    entry = None if grasp is None else plan.grasps[grasp]
    axes_rows = view_axes(np.eye(4) if entry is None else entry.wrist_pose)
    drawn = [
        (int(f.id), _thin(f.points), _thin(getattr(f, "boundary", np.zeros((0, 3)))))
        for f in features
    ]

    # A fixed layout: the constrained one would draw the figure once more to measure it.
    figure = plt.figure(figsize=(16, 6.2))
    grid = figure.add_gridspec(
        1,
        3,
        width_ratios=(1.25, 1.0, 1.0),
        left=0.02,
        right=0.99,
        bottom=0.2,
        top=0.9,
        wspace=0.18,
    )
    # Drawn in call order, not by depth, so that the hand stays on top of the object's points.
    perspective = figure.add_subplot(
        grid[0, 0], projection="3d", proj_type="persp", computed_zorder=False
    )
    side = figure.add_subplot(grid[0, 1])
    top = figure.add_subplot(grid[0, 2])
    _draw_perspective(perspective, drawing, drawn, axes_rows)
    _draw_flat(side, drawing, drawn, axes_rows, shown=(0, 2))
    _draw_flat(top, drawing, drawn, axes_rows, shown=(0, 1))
    perspective.set_title("(a) perspective", fontsize=11)
    side.set_title("(b) side view", fontsize=11)
    top.set_title("(c) top view", fontsize=11)
    across = "x (mm)" if entry is None else "thumb → fingers (mm)"
    side.set_xlabel(across)
    side.set_ylabel("height z (mm)")
    top.set_xlabel(across)
    top.set_ylabel("y (mm)" if entry is None else "across the hand (mm)")
    _legend(figure, drawing, drawn, entry)
    heading = f"{title}: " if title else ""
    caption = "no grasp found" if entry is None else grasp_caption(plan.task, entry)
    figure.suptitle(heading + caption, fontsize=12, y=0.98)
    out = Path(path)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


def grasp_caption(task: Preshape, grasp: Grasp) -> str:
    """One line on a grasp for ``task``: strategy, actual closure (mm), μ, task deviation."""
    return (
        f"{task.value.upper()} task, {grasp.strategy.name}, actual closure "
        f"{1e3 * grasp.closure.actual_total:.1f} mm, μ {format_friction(grasp)}, "
        f"deviation {format_deviation(grasp)}"
    )


def format_friction(grasp: Grasp) -> str:
    """A grasp's minimum friction coefficient to two decimals, ``n/a`` where none holds it."""
    mu = grasp.quality.min_friction
    return f"{mu:.2f}" if math.isfinite(mu) else "n/a"


def format_deviation(grasp: Grasp) -> str:
    """A grasp's task deviation in degrees, or in rad² for the MANIPULATION preshape."""
    value = grasp.task_deviation
    if grasp.strategy.preshape is Preshape.MANIPULATION:
        return f"{value:.3f} rad²"
    return f"{math.degrees(value):.1f}°"


def _thin(points: FloatArray) -> FloatArray:
    """At most ``_MAX_POINTS`` of ``points`` (N, 3), evenly strided so runs are repeatable."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    step = max(1, -(-len(p) // _MAX_POINTS))
    return p[::step]


def painted(
    drawn: list[tuple[int, FloatArray, FloatArray]], viewer: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Every feature and boundary point, farthest from a viewer in direction ``viewer`` (3,)
    first, so that nearer surfaces cover farther ones: points (N, 3), RGBA colours (N, 4) and
    marker sizes (N,)."""
    from matplotlib.colors import to_rgba

    parts = [(pts, to_rgba(_feature_colour(fid)), 2.5) for fid, pts, _ in drawn]
    parts += [(edge, to_rgba("k"), 1.2) for _, _, edge in drawn]
    if not parts:
        return np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0)
    points = np.vstack([p for p, _, _ in parts])
    colours = np.vstack([np.tile(c, (len(p), 1)) for p, c, _ in parts])
    sizes = np.concatenate([np.full(len(p), size) for p, _, size in parts])
    order = np.argsort(points @ viewer, kind="stable")
    return points[order], colours[order], sizes[order]


def _feature_colour(feature_id: int) -> str:
    return _FEATURE_COLOURS[feature_id % len(_FEATURE_COLOURS)]


def _draw_perspective(
    axes: Any,
    drawing: GraspDrawing | None,
    drawn: list[tuple[int, FloatArray, FloatArray]],
    rows: FloatArray,
) -> None:
    mm = 1e3
    # Look from where the side view looks (−depth axis), turned 30° towards the thumb and
    # raised, so that the digits' spread shows.
    azimuth = math.degrees(math.atan2(-rows[1, 1], -rows[1, 0])) - 30.0
    elevation = 22.0
    a, e = math.radians(azimuth), math.radians(elevation)
    viewer = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    points, colours, sizes = painted(drawn, viewer)
    axes.scatter(*(points.T * mm), s=sizes, c=colours, depthshade=False, linewidths=0)
    if drawing is not None:
        _draw_hand(axes, drawing, lambda p: tuple(np.asarray(p).T * mm))
    hand = np.zeros((0, 3)) if drawing is None else drawing.grasp.reshape(-1, 3)
    everything = np.vstack([*(p for _, p, _ in drawn), hand])
    if len(everything) == 0:
        everything = np.zeros((1, 3))
    lows, highs = everything.min(axis=0) * mm, everything.max(axis=0) * mm
    centre, half = 0.5 * (lows + highs), 0.5 * float(np.max(highs - lows)) + 5.0
    axes.set_xlim(centre[0] - half, centre[0] + half)
    axes.set_ylim(centre[1] - half, centre[1] + half)
    axes.set_zlim(max(0.0, centre[2] - half), max(0.0, centre[2] - half) + 2 * half)
    axes.set_box_aspect((1.0, 1.0, 1.0))
    axes.view_init(elev=elevation, azim=azimuth)
    axes.set_xlabel("x (mm)")
    axes.set_ylabel("y (mm)")
    axes.set_zlabel("z (mm)")
    axes.tick_params(labelsize=7)


def _draw_flat(
    axes: Any,
    drawing: GraspDrawing | None,
    drawn: list[tuple[int, FloatArray, FloatArray]],
    rows: FloatArray,
    *,
    shown: tuple[int, int],
) -> None:
    """A projection on two of ``rows`` (horizontal, depth, up): side (0, 2) or top (0, 1)."""
    h, v = shown
    mm = 1e3

    def project(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        q = np.asarray(p, dtype=float) @ rows.T * mm
        return q[..., h], q[..., v]

    # The side view looks along +depth (rows[1]), the top view down −z.
    points, colours, sizes = painted(drawn, -rows[1] if v == 2 else rows[2])
    if len(points):
        axes.scatter(*project(points), s=sizes, c=colours, linewidths=0)
    if drawing is not None:
        _draw_hand(axes, drawing, project)
        from matplotlib.patches import Circle

        for digit in drawing.roles.values():
            x, y = project(drawing.grasp[digit, -1])
            radius = drawing.hand.digits[digit].tip_radius * mm
            axes.add_patch(Circle((float(x), float(y)), radius, fill=False, color="0.35", lw=0.8))
    if v == 2:
        axes.axhline(0.0, color="0.4", lw=1.0)  # the ground
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True, lw=0.4, alpha=0.5)
    axes.tick_params(labelsize=8)


def _draw_hand(axes: Any, drawing: GraspDrawing, project: Callable[[FloatArray], Any]) -> None:
    """The hand at the grasp (joints as circles, links as lines), the expanded preshape
    faintly, the tip paths dashed, the palm and the contacts; ``project`` maps (..., 3)
    world points to the axes' coordinate arrays."""
    for role, digit in drawing.roles.items():
        colour = _ROLE_COLOURS[role]
        axes.plot(*project(drawing.expanded[digit]), "o-", color=colour, alpha=0.25, ms=3, lw=1)
        axes.plot(*project(drawing.paths[:, digit]), "--", color=colour, lw=1.4)
        if len(drawing.rejected):
            axes.plot(*project(drawing.rejected[:, digit]), ":", color="0.45", lw=1.2)
        axes.plot(
            *project(drawing.grasp[digit]), "o-", color=colour, lw=2.2, ms=5, mfc="white", mew=1.5
        )
    axes.plot(*project(np.vstack([drawing.palm, drawing.palm[:1]])), "-", color="0.25", lw=3)
    if len(drawing.contacts):
        axes.plot(*project(drawing.contacts), "x", color="k", ms=7, mew=2, zorder=5)


def _legend(
    figure: Any,
    drawing: GraspDrawing | None,
    drawn: list[tuple[int, FloatArray, FloatArray]],
    entry: Grasp | None,
) -> None:
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    labels: list[str] = []
    if drawing is not None and entry is not None:
        _hand_legend(handles, labels, drawing, entry)
    for fid, _, _ in drawn:
        handles.append(Line2D([], [], color=_feature_colour(fid), ls="", marker="o"))
        labels.append(f"feature {fid}")
    if handles:
        figure.legend(handles, labels, loc="lower center", ncols=min(len(labels), 5), fontsize=9)


def _hand_legend(
    handles: list[Any], labels: list[str], drawing: GraspDrawing, entry: Grasp
) -> None:
    from matplotlib.lines import Line2D

    for role in drawing.roles:
        handles.append(
            Line2D([], [], color=_ROLE_COLOURS[role], lw=2.2, marker="o", mfc="white", mew=1.5)
        )
        labels.append(f"{role} on feature {entry.digit_features[role]}")
    handles.append(Line2D([], [], color="0.3", ls="--", lw=1.4))
    labels.append(
        f"{entry.strategy.trajectory.value} trajectory from the expanded preshape (faint)"
    )
    if drawing.rejected_kind:
        handles.append(Line2D([], [], color="0.45", ls=":", lw=1.2))
        labels.append(f"{drawing.rejected_kind} trajectory (rejected) from the preshape")
    handles.append(Line2D([], [], color="k", ls="", marker="x"))
    labels.append("contacts")


_VIEW_COLOURS = ("#1f78b4", "#e31a1c", "#33a02c", "#ff7f00")


def range_figure(scans: ScanSet, path: str | Path, *, title: str = "") -> Path:
    """Draw the object's points of every view of ``scans`` (the table, z ≤ 1 mm, left out),
    one colour per view, in perspective and from the top, as the paper's Figures 6(a) and
    7(a) show the range data. Returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(11, 5.2))
    grid = figure.add_gridspec(1, 2, left=0.03, right=0.98, bottom=0.1, top=0.88, wspace=0.15)
    perspective = figure.add_subplot(grid[0, 0], projection="3d", proj_type="persp")
    top = figure.add_subplot(grid[0, 1])
    mm = 1e3
    everything = [np.zeros((1, 3))]
    for view in scans.views:
        points = view.points_world()[view.valid]
        points = _thin(points[points[:, 2] > TABLE_HEIGHT])
        everything.append(points)
        colour = _VIEW_COLOURS[view.view_id % len(_VIEW_COLOURS)]
        label = f"view {view.view_id}: {view.shape[0]}×{view.shape[1]} pixels"
        perspective.scatter(*(points.T * mm), s=1.5, color=colour, depthshade=False, label=label)
        top.scatter(points[:, 0] * mm, points[:, 1] * mm, s=1.5, color=colour, linewidths=0)
    extent = np.vstack(everything) * mm
    lows, highs = extent.min(axis=0), extent.max(axis=0)
    centre, half = 0.5 * (lows + highs), 0.5 * float(np.max(highs - lows)) + 5.0
    perspective.set_xlim(centre[0] - half, centre[0] + half)
    perspective.set_ylim(centre[1] - half, centre[1] + half)
    perspective.set_zlim(0.0, 2 * half)
    perspective.set_box_aspect((1.0, 1.0, 1.0))
    perspective.view_init(elev=30.0, azim=-60.0)
    perspective.set_xlabel("x (mm)")
    perspective.set_ylabel("y (mm)")
    perspective.set_zlabel("z (mm)")
    perspective.tick_params(labelsize=7)
    perspective.legend(loc="upper left", fontsize=9, markerscale=4)
    perspective.set_title("(a) range data, perspective", fontsize=11)
    top.set_aspect("equal", adjustable="datalim")
    top.grid(True, lw=0.4, alpha=0.5)
    top.set_xlabel("x (mm)")
    top.set_ylabel("y (mm)")
    top.set_title("(b) from above", fontsize=11)
    heading = title or scans.source or "scan"
    figure.suptitle(f"{heading}: range data from {len(scans.views)} views", fontsize=12)
    out = Path(path)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out
