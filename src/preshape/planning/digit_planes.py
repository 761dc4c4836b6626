"""The digits' planes: each digit moves in its own plane (through its base, spanned by its
outward direction u and the palm normal n), so a point at distance ``off`` from that plane
can only touch a link of radius ``r`` when ``|off| < r``, and then its 3-D distance to the
link's axis is ``sqrt(off² + d²)`` with ``d`` the distance within the plane.

:func:`point_slabs` sorts the obstacle points once per wrist pose into the digits' slabs, and
the links are tested as 2-D segments in them (:func:`plane_points`, :func:`link_axes`,
:func:`plane_gaps`), for every sample of a trajectory at once. Links are capsules of their
radius; the tip is a sphere of the tip radius about the tip point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.hand import Hand, digit_frames
from preshape.planning.obstacles import Obstacles
from preshape.sensing.grouping import least_per_key

_CELL = 2e-3  # metres: of the points in one cell of a digit's plane, one is kept


@dataclass(frozen=True, eq=False)
class Slabs:
    """Obstacle points in each (pose, digit) slab: entry e is point ``index[e]`` of group
    ``group[e]`` = pose * D + digit, at in-plane (a, h) and off-plane ``off`` (metres).
    They depend on the wrist poses and the abduction only, so trajectories from one preshape
    share them (see :func:`point_slabs`)."""

    group: IntArray
    index: IntArray
    a: FloatArray
    h: FloatArray
    off: FloatArray

    def subset(self, mask: BoolArray | IntArray) -> Slabs:
        """The entries of ``mask`` (a boolean mask or indices of the entries)."""
        return Slabs(
            group=self.group[mask],
            index=self.index[mask],
            a=self.a[mask],
            h=self.h[mask],
            off=self.off[mask],
        )


def point_slabs(hand: Hand, abduction: float, poses: ArrayLike, obstacles: Obstacles) -> Slabs:
    """The obstacle points near each digit's plane at each wrist pose (4, 4) of ``poses``:
    within the widest radius of the plane and within the digit's length of its base."""
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    bases, u = digit_frames(hand, abduction)
    v = np.stack([-u[:, 1], u[:, 0], np.zeros(len(u))], axis=-1)
    R, t = T[:, :3, :3], T[:, :3, 3]
    # Only points within the hand's reach of some pose matter.
    arm = float(np.max(np.linalg.norm(bases, axis=1) + hand.link_lengths.sum(axis=1)))
    arm += float(surface_radii(hand).max())
    centre = t.mean(axis=0)
    spread = float(np.max(np.linalg.norm(t - centre, axis=1)))
    offset = obstacles.points - centre
    x, y, z = offset[:, 0], offset[:, 1], offset[:, 2]
    near_hand = x * x + y * y + z * z <= (arm + spread) ** 2
    points = obstacles.points[near_hand]
    index = np.flatnonzero(near_hand)
    widest = np.maximum(hand.link_radii.max(axis=1), hand.tip_radii)
    if len(T) > 1 and np.all(R[:1] == R):
        # Poses apart by a shift only (the wrist error box): a point can be in a digit's slab
        # at some pose only if it is within the slab grown by the largest shift across it at
        # the first pose. Keep those points alone for the test at every pose.
        across = np.abs((t - t[0]) @ R[0] @ v.T).max(axis=0)  # (D,)
        off_first = ((points - t[0]) @ R[0]) @ v.T - np.sum(bases * v, axis=1)  # (N, D)
        maybe = np.abs(off_first) < widest + across + 1e-9
        keep = maybe[:, 0]
        for digit in range(1, len(bases)):
            keep = keep | maybe[:, digit]
        points, index = points[keep], index[keep]
    palm = np.matmul(points[None] - t[:, None], R)  # (P, N, 3), palm frame
    # In each digit's plane: off-plane ``off``, along the digit ``a``, along the normal ``h``
    # (both in-plane coordinates of every point at once, as one product); the off-plane test
    # first, as it leaves few points to place in the plane.
    D = len(bases)
    planes = np.matmul(palm, np.concatenate([v, u]).T)  # (P, N, 2 D)
    off_all = planes[..., :D] - np.sum(bases * v, axis=1)  # (P, N, D)
    flat = np.flatnonzero(np.abs(off_all) < widest)
    d = flat % D
    pn = flat // D
    o = off_all.reshape(-1)[flat]
    a = planes.reshape(-1, 2 * D)[pn, D + d] - np.sum(bases * u, axis=1)[d]
    h = palm.reshape(-1, 3)[pn, 2] - bases[d, 2]
    p, n = np.divmod(pn, len(points))
    # Only points the digit can reach: within its length (plus radius) of its base.
    length = (hand.link_lengths.sum(axis=1) + widest)[d]
    near = o**2 + a**2 + h**2 <= length**2
    p, n, d, o, a, h = p[near], n[near], d[near], o[near], a[near], h[near]
    group = (p * hand.n_digits + d).astype(np.int64)
    # Points that fall in one cell of the digit's plane meet the digit together: keep the one
    # nearest the plane, which the links reach first.
    # One integer key per (group, cell), ordered as the (group, a, h) triples are.
    ia = np.floor(a / _CELL).astype(np.int64)
    ih = np.floor(h / _CELL).astype(np.int64)
    if len(ia):
        ia -= ia.min()
        ih -= ih.min()
        key = (group * (int(ia.max()) + 1) + ia) * (int(ih.max()) + 1) + ih
    else:
        key = group
    keep = np.sort(least_per_key(key, np.abs(o)))
    return Slabs(group=group[keep], index=index[n[keep]], a=a[keep], h=h[keep], off=o[keep])


def plane_points(hand: Hand, joints: FloatArray, lengths: FloatArray | None = None) -> FloatArray:
    """Joint and tip points in each digit's plane, (a, h) metres: ``(..., D, J + 1, 2)``.

    ``lengths`` (..., J) overrides the digits' link lengths (for rows of mixed digits).
    """
    theta = np.cumsum(joints, axis=-1)
    lengths = hand.link_lengths if lengths is None else lengths
    zero = np.zeros((*joints.shape[:-1], 1))
    a = np.concatenate([zero, np.cumsum(lengths * np.cos(theta), axis=-1)], axis=-1)
    h = np.concatenate([zero, np.cumsum(lengths * np.sin(theta), axis=-1)], axis=-1)
    points: FloatArray = np.stack([a, h], axis=-1)
    return points


def surface_radii(hand: Hand) -> FloatArray:
    """Radius of each link and, last, of the tip sphere: ``(D, J + 1)`` metres."""
    radii: FloatArray = np.concatenate([hand.link_radii, hand.tip_radii[:, None]], axis=1)
    return radii


def link_axes(plane: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Link axes of digit poses ``plane`` (..., J + 1, 2): start a, start h, axis a, axis h,
    each ``(..., J)`` metres."""
    a, h = plane[..., 0], plane[..., 1]
    start_a, start_h = a[..., :-1], h[..., :-1]
    return start_a, start_h, a[..., 1:] - start_a, h[..., 1:] - start_h


def plane_gaps(
    radii: FloatArray,
    a: FloatArray,
    h: FloatArray,
    off: FloatArray,
    axes: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tip: FloatArray,
) -> FloatArray:
    """Surface gap (m) of points to the links and the tip of one digit pose each: ``(..., J + 1)``.

    ``a``, ``h``, ``off`` (...,) the points' in-plane and off-plane coordinates; ``axes``
    the pose's link axes (:func:`link_axes`, each (..., J)); ``tip`` (..., 2) its tip point;
    ``radii`` (..., J + 1) its link and tip radii.
    """
    start_a, start_h, axis_a, axis_h = axes
    pa = a[..., None] - start_a
    ph = h[..., None] - start_h
    length2 = np.maximum(axis_a * axis_a + axis_h * axis_h, 1e-18)
    s = ((pa * axis_a + ph * axis_h) / length2).clip(0.0, 1.0)
    da, dh = pa - s * axis_a, ph - s * axis_h
    d2 = np.concatenate(
        [da * da + dh * dh, ((a - tip[..., 0]) ** 2 + (h - tip[..., 1]) ** 2)[..., None]],
        axis=-1,
    )
    gaps: FloatArray = np.sqrt(d2 + (off**2)[..., None]) - radii
    return gaps


def least_along_last(gaps: FloatArray) -> FloatArray:
    """The least of the last axis (a few links and the tip): ``(..., J + 1)`` → ``(...)``,
    column by column, as numpy reduces a short axis slowly."""
    least: FloatArray = gaps[..., 0]
    for j in range(1, gaps.shape[-1]):
        least = np.minimum(least, gaps[..., j])
    return least
