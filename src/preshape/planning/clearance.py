"""Clearances of the digits and the palm from the object and the ground, and the point of a
feature nearest a digit's surface.

Links are capsules of their radius; the tip is a sphere of the tip radius about the tip
point; the palm is the triangle of the digit bases grown by the widest link radius.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray
from preshape.hand import Hand, digit_frames, forward_kinematics
from preshape.planning.digit_planes import least_along_last, surface_radii
from preshape.planning.obstacles import Obstacles

_AXIS_STEP = 3e-3  # metres between the points of a link's axis in clearance queries
_NEAR = 3e-3  # metres: the touching point is first looked for this close to a digit


def clearance_at(
    hand: Hand, abduction: float, pose: ArrayLike, obstacles: Obstacles, *, reach: float
) -> Callable[[ArrayLike], tuple[FloatArray, FloatArray]]:
    """The least gaps (m) of the digits to the object and to the ground at one wrist ``pose``.

    Returns a function of joints ``(S, D, J)`` radians giving both gaps, ``(S,)`` each. The
    object gap is measured from points every ``_AXIS_STEP`` along each link's axis to the
    nearest object point (a KD-tree query), less the link's radius: it overstates the gap to
    a point at distance d by at most step² / (8 d). Gaps above ``reach`` are reported as
    ``reach``.
    """
    T = np.asarray(pose, dtype=float)
    tree = obstacles.tree
    count = int(np.ceil(float(hand.link_lengths.max()) / _AXIS_STEP)) + 1
    s = np.linspace(0.0, 1.0, count)[:, None]
    radii = surface_radii(hand)  # (D, J + 1)
    bound = reach + float(radii.max())

    def gaps(joints: ArrayLike) -> tuple[FloatArray, FloatArray]:
        chain = forward_kinematics(hand, np.asarray(joints, dtype=float), abduction)
        world = chain @ T[:3, :3].T + T[:3, 3]  # (S, D, J + 1, 3)
        S = len(world)
        start, end = world[:, :, :-1], world[:, :, 1:]  # (S, D, J, 3)
        # A link that a trajectory does not move (DISTAL's proximal one) is the same in every
        # configuration: query it once.
        still = np.all((start == start[:1]) & (end == end[:1]), axis=(0, 3))  # (D, J)
        moving = np.nonzero(~still)
        fixed = np.nonzero(still)
        axis_moving = start[:, *moving, None] + s * (
            end[:, *moving, None] - start[:, *moving, None]
        )
        axis_fixed = start[0, *fixed, None] + s * (end[0, *fixed, None] - start[0, *fixed, None])
        tips = world[:, :, -1]  # (S, D, 3)
        queries = np.concatenate(
            [axis_moving.reshape(-1, 3), axis_fixed.reshape(-1, 3), tips.reshape(-1, 3)]
        )
        distance, _ = tree.query(queries, distance_upper_bound=bound)
        split = [axis_moving.size // 3, axis_moving.size // 3 + axis_fixed.size // 3]
        at_moving, at_fixed, at_tips = np.split(distance, split)
        link_moving = at_moving.reshape(axis_moving.shape[:-1]) - radii[:, :-1][*moving, None]
        link_fixed = at_fixed.reshape(axis_fixed.shape[:-1]) - radii[:, :-1][*fixed, None]
        tip_gap = at_tips.reshape(S, -1) - radii[:, -1]
        obj = np.minimum(
            np.minimum(
                link_moving.reshape(S, -1).min(axis=1, initial=np.inf),
                link_fixed.min(initial=np.inf),
            ),
            tip_gap.min(axis=1),
        )
        z = world[..., 2] - obstacles.ground_z
        ground = np.minimum(
            (np.minimum(z[..., :-1], z[..., 1:]) - radii[:, :-1]).min(axis=(1, 2)),
            (z[..., -1] - radii[:, -1]).min(axis=1),
        )
        return np.minimum(obj, reach), ground

    return gaps


def palm_gap(hand: Hand, abduction: float, pose: ArrayLike, obstacles: Obstacles) -> float:
    """Least palm-frame height (m) of the object points over the palm, ``inf`` if none.

    The palm is the triangle of the digit bases grown by the widest link radius; a point is
    over it when its projection on the palm plane falls inside. The palm side of a link's
    capsule reaches one radius above the plane, so a gap below that radius is a collision.
    """
    T = np.asarray(pose, dtype=float)
    bases, _ = digit_frames(hand, abduction)
    local = (obstacles.points - T[:3, 3]) @ T[:3, :3]
    corners = bases[:, :2]
    # Only points whose projection lies within the palm's circumcircle (about the corners'
    # mean) grown by the widest radius can be over it.
    centre = corners.mean(axis=0)
    radius = float(np.max(np.linalg.norm(corners - centre, axis=1))) + float(hand.link_radii.max())
    dx, dy = local[:, 0] - centre[0], local[:, 1] - centre[1]
    local = local[dx**2 + dy**2 <= (radius * (1 + 1e-9)) ** 2]
    xy = local[:, :2]
    inside = np.ones(len(xy), dtype=bool)
    nearest = np.full(len(xy), np.inf)
    for i in range(len(corners)):
        a, b = corners[i], corners[(i + 1) % len(corners)]
        edge = b - a
        outward = np.array([edge[1], -edge[0]])
        if float((centre - a) @ outward) > 0:
            outward = -outward
        inside &= (xy - a) @ outward <= 0.0
        s = ((xy - a) @ edge / max(float(edge @ edge), 1e-18)).clip(0.0, 1.0)
        rel = xy - (a + s[:, None] * edge)
        # Row norms from the components: the same numbers as np.linalg.norm, cheaper here.
        nearest = np.minimum(nearest, np.sqrt(rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1]))
    over = inside | (nearest <= float(hand.link_radii.max()))
    if not over.any():
        return float("inf")
    return float(local[over, 2].min())


def touching_point(
    hand: Hand,
    joints: ArrayLike,
    abduction: float,
    pose: ArrayLike,
    digit: int,
    points: ArrayLike,
    normals: ArrayLike,
) -> tuple[FloatArray, FloatArray, float]:
    """The point of ``points`` (N, 3) m nearest the surface of ``digit`` in configuration
    ``joints`` (D, J) at wrist ``pose``; returns it, its normal and its gap (m, negative
    inside the digit)."""
    T = np.asarray(pose, dtype=float)
    chain = forward_kinematics(hand, np.asarray(joints, dtype=float), abduction)[digit]
    world = chain @ T[:3, :3].T + T[:3, 3]  # (J + 1, 3)
    p = np.asarray(points, dtype=float)
    # A point outside the digit's box grown by its radius and _NEAR is more than _NEAR from
    # its surface: when a point inside is within _NEAR, the outside ones need no test.
    grow = float(max(hand.link_radii[digit].max(), hand.digits[digit].tip_radius)) + _NEAR
    low, high = world.min(axis=0) - grow, world.max(axis=0) + grow
    box = np.ones(len(p), dtype=bool)
    for i in range(3):  # per column: numpy reduces a short axis slowly
        box &= (p[:, i] >= low[i]) & (p[:, i] <= high[i])
    inside = np.flatnonzero(box)
    gap = _surface_gaps(hand, world, digit, p[inside])
    if not len(inside) or float(gap.min()) > _NEAR:
        inside, gap = np.arange(len(p)), _surface_gaps(hand, world, digit, p)
    best = int(inside[np.argmin(gap)])
    return p[best], np.asarray(normals, dtype=float)[best], float(gap.min())


def _surface_gaps(hand: Hand, world: FloatArray, digit: int, p: FloatArray) -> FloatArray:
    """Gap (m) of each point ``p`` (N, 3) to the surface of ``digit``, whose joint and tip
    points are ``world`` (J + 1, 3): ``(N,)``."""
    start, axis = world[:-1], world[1:] - world[:-1]
    rel = p[:, None, :] - start[None]
    s = (np.einsum("njk,jk->nj", rel, axis) / np.einsum("jk,jk->j", axis, axis)).clip(0.0, 1.0)
    link = _length(rel - s[..., None] * axis) - hand.link_radii[digit]
    tip = _length(p - world[-1]) - hand.digits[digit].tip_radius
    gap: FloatArray = np.minimum(least_along_last(link), tip)
    return gap


def _length(v: FloatArray) -> FloatArray:
    """Euclidean length of 3-vectors ``(..., 3)`` → ``(...)``, as ``np.linalg.norm`` gives it,
    from the components (numpy reduces a short axis slowly)."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    length: FloatArray = np.sqrt(x * x + y * y + z * z)
    return length
