"""First contacts: every digit closing alone along a trajectory, at one wrist pose or many,
until it first touches an object point or the ground.

Each digit's closing is sampled at once for every pose (in the digits' planes, see
:mod:`preshape.planning.digit_planes`), and the first touching sample is refined on sub-grids
of its interval. The ground is the plane ``z = Obstacles.ground_z``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.hand import Hand, Trajectory, digit_frames, point_speeds
from preshape.planning.digit_planes import (
    Slabs,
    least_along_last,
    link_axes,
    plane_gaps,
    plane_points,
    point_slabs,
    surface_radii,
)
from preshape.planning.obstacles import GROUND, NOTHING, Obstacles

_SUBSAMPLES = 16  # evaluations per refinement round of a first contact
_CHUNK = 4  # trajectory samples swept at once before the groups that touched are dropped


def _rounds(bisections: int) -> int:
    """Refinement rounds of ``_SUBSAMPLES`` that resolve at least ``bisections`` halvings."""
    per_round = np.log2(_SUBSAMPLES - 1)
    return int(np.ceil(bisections / per_round))


@dataclass(frozen=True)
class FirstContacts:
    """First contacts of every digit closing along a trajectory, for P wrist poses.

    ``lam`` : (P, D) radians of driver flexion at contact (the travel when nothing was met);
    ``feature`` : (P, D) int, the feature met, ``GROUND``, ``NO_FEATURE`` or ``NOTHING``;
    ``point`` : (P, D, 3) metres, world, the object point touched (NaN for the ground or
    nothing); ``normal`` : (P, D, 3) its outward normal; ``link`` : (P, D) int, the link that
    touched (``n_joints`` for the fingertip sphere, −1 for none).
    """

    lam: FloatArray
    feature: IntArray
    point: FloatArray
    normal: FloatArray
    link: IntArray


def _ground_gap(
    radii: FloatArray,
    poses: FloatArray,
    segments: FloatArray,
    frames: tuple[FloatArray, FloatArray],
    ground_z: float,
) -> FloatArray:
    """Gap (m) of each digit's links and tip to the ground: ``(P, ..., D)``.

    ``radii`` (D, J + 1) the links' and tips' (:func:`surface_radii`); ``segments`` :
    (P, ..., D, J + 1, 2) plane points per pose; ``frames`` the digits' bases and directions
    (:func:`digit_frames`).
    """
    bases, u = frames
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    up = R[:, 2, :]  # world z of each palm axis, (P, 3)
    extra = (1,) * (segments.ndim - 4)
    base_z = (t[:, 2, None] - ground_z + up @ bases.T).reshape(len(poses), *extra, -1, 1)
    along = (up @ u.T).reshape(len(poses), *extra, -1, 1)
    normal = up[:, 2].reshape(len(poses), *extra, 1, 1)
    z = base_z + segments[..., 0] * along + segments[..., 1] * normal  # (P, ..., D, J + 1)
    link = np.minimum(z[..., :-1], z[..., 1:]) - radii[:, :-1]
    tip = z[..., -1] - radii[:, -1]
    gap: FloatArray = np.minimum(link.min(axis=-1), tip)
    return gap


def box_distance(a: FloatArray, h: FloatArray, low: FloatArray, high: FloatArray) -> FloatArray:
    """Distance (m) in the digit's plane from points (a, h) to the boxes ``low``..``high``
    (..., 2) broadcast against them: 0 inside."""
    da = np.maximum(np.maximum(low[..., 0] - a, a - high[..., 0]), 0.0)
    dh = np.maximum(np.maximum(low[..., 1] - h, h - high[..., 1]), 0.0)
    distance: FloatArray = np.hypot(da, dh)
    return distance


def in_box(a: FloatArray, h: FloatArray, low: FloatArray, high: FloatArray) -> BoolArray:
    """Whether points (a, h) lie in the boxes ``low``..``high`` (..., 2): where
    :func:`box_distance` is 0, by comparisons alone."""
    inside: BoolArray = (
        (a >= low[..., 0]) & (a <= high[..., 0]) & (h >= low[..., 1]) & (h <= high[..., 1])
    )
    return inside


def _group_any(values: BoolArray, group: IntArray, count: int) -> BoolArray:
    """Whether any entry of each group is True: values ``(E, M)`` → ``(count, M)``."""
    out = np.zeros((count, values.shape[1]), dtype=bool)
    entry, column = np.nonzero(values)
    out[group[entry], column] = True
    return out


@dataclass(frozen=True, eq=False)
class _CoarseSweep:
    """The coarse sweep of :func:`_sweep`: the slab entries the digits may meet, whether
    each group (pose * D + digit) touches at each sample ``hits`` (G, K), and a lower bound
    ``least`` (K, E) of each entry's gap (m) at each sample up to its group's first touch
    (no rows when only whether a group touches was asked)."""

    slabs: Slabs
    fractions: FloatArray
    hits: BoolArray
    least: FloatArray


@dataclass(frozen=True, eq=False)
class _Closing:
    """A ``trajectory`` closing every digit at each wrist pose of ``poses`` (P, 4, 4) among
    ``obstacles``; its groups are the (pose, digit) pairs, group = pose * D + digit."""

    hand: Hand
    trajectory: Trajectory
    poses: FloatArray
    obstacles: Obstacles

    @property
    def frames(self) -> tuple[FloatArray, FloatArray]:
        """The digits' bases and outward directions (:func:`digit_frames`)."""
        return digit_frames(self.hand, self.trajectory.abduction)

    @cached_property
    def rate(self) -> FloatArray:
        """(G,) m per radian of λ: how far at most a point of each digit of each pose moves
        as λ changes by one radian (:func:`~preshape.hand.point_speeds`)."""
        rate: FloatArray = np.tile(point_speeds(self.hand, self.trajectory.rates), len(self.poses))
        return rate

    def gaps_at(self, values: FloatArray, entries: Slabs) -> tuple[FloatArray, FloatArray]:
        """Per-entry link gaps (M, E, J + 1) and per-group ground gaps (M, G) at λ ``values``
        (M, G): one λ per group in each of M rows."""
        hand, trajectory = self.hand, self.trajectory
        P, D = len(self.poses), hand.n_digits
        M = len(values)
        digits_of_group = np.tile(np.arange(D), P)
        radii = surface_radii(hand)
        q = trajectory.start[digits_of_group] + values[..., None] * trajectory.rates  # (M, G, J)
        pts = plane_points(hand, q, hand.link_lengths[digits_of_group])  # (M, G, J + 1, 2)
        per_pose = np.moveaxis(pts.reshape(M, P, D, *pts.shape[2:]), 1, 0)  # (P, M, D, ...)
        ground_gap = _ground_gap(radii, self.poses, per_pose, self.frames, self.obstacles.ground_z)
        g = entries.group
        axes = np.stack(link_axes(pts), axis=-1)[:, g]  # (M, E, J, 4)
        gaps = plane_gaps(
            radii[g % D],
            entries.a,
            entries.h,
            entries.off,
            (axes[..., 0], axes[..., 1], axes[..., 2], axes[..., 3]),
            pts[:, g, -1],
        )
        return gaps, np.moveaxis(ground_gap, 0, 1).reshape(M, P * D)


def _sweep(
    closing: _Closing,
    *,
    samples: int,
    ground: bool,
    slabs: Slabs | None,
    any_touch: bool = False,
) -> _CoarseSweep:
    """Sample every digit's closing at ``samples`` fractions of its travel, at each pose.

    With ``any_touch`` only whether a group touches at some sample matters, not the first:
    the samples are swept from the end of the travel, where the closed digits meet the object
    most often, and ``hits`` holds the touches found until every group had one.
    """
    hand, trajectory, T = closing.hand, closing.trajectory, closing.poses
    obstacles = closing.obstacles
    P, D = len(T), hand.n_digits
    G = P * D
    if slabs is None:
        slabs = point_slabs(hand, trajectory.abduction, T, obstacles)
    fractions = np.linspace(0.0, 1.0, samples)
    plane = plane_points(hand, trajectory.joints(fractions[:, None] * trajectory.travel))
    # Only points inside the box a digit's pose (grown by its widest radius) spans can touch
    # it: first the box of the whole sweep, then each sample's.
    radii = surface_radii(hand)
    grow = radii.max(axis=1)[:, None]
    low, high = plane.min(axis=2) - grow, plane.max(axis=2) + grow  # (K, D, 2)
    digits = slabs.group % D
    slabs = slabs.subset(
        in_box(slabs.a, slabs.h, low.min(axis=0)[digits], high.max(axis=0)[digits])
    )
    digit = slabs.group % D
    hits = np.zeros((G, samples), dtype=bool)
    if ground:
        ground_gaps = _ground_gap(
            radii, T, np.broadcast_to(plane, (P, *plane.shape)), closing.frames, obstacles.ground_z
        )
        hits |= np.transpose(ground_gaps <= 0.0, (0, 2, 1)).reshape(G, samples)
    # The link axes (K, D, J, 4) and tip points (K, D, 2) of every sample, gathered at once
    # for the pairs tested below.
    axes = np.stack(link_axes(plane), axis=-1)
    tips = plane[:, :, -1]
    # Only a group's first touch matters: sweep the samples in chunks and drop the entries of
    # groups that have touched; within a chunk, test only the (sample, entry) pairs inside
    # that sample's box, whose distance bounds the gap of the others from below (kept for
    # the refinement of first contacts; whether a group touches needs no bound).
    least = np.full((0 if any_touch else samples, len(digit)), np.inf)
    pending = np.ones(len(digit), dtype=bool)
    begins = range(0, samples, _CHUNK)
    for begin in reversed(begins) if any_touch else begins:
        touched: BoolArray = np.any(hits if any_touch else hits[:, :begin], axis=1)
        pending &= ~touched[slabs.group]
        if not pending.any():
            break
        ks = np.arange(begin, min(begin + _CHUNK, samples))
        entries = np.flatnonzero(pending)
        d = digit[entries]
        lo, hi = low[ks][:, d], high[ks][:, d]  # (k, n, 2)
        a, h = slabs.a[entries], slabs.h[entries]
        if any_touch:
            row, col = np.nonzero(in_box(a, h, lo, hi))
        else:
            box = box_distance(a, h, lo, hi)  # (k, n)
            least[ks[:, None], entries] = box
            row, col = np.nonzero(box == 0.0)
        k, e = ks[row], entries[col]
        dk = digit[e]
        pair_axes = axes[k, dk]  # (n, J, 4)
        gap = plane_gaps(
            radii[dk],
            slabs.a[e],
            slabs.h[e],
            slabs.off[e],
            (pair_axes[..., 0], pair_axes[..., 1], pair_axes[..., 2], pair_axes[..., 3]),
            tips[k, dk],
        )
        gap = least_along_last(gap)
        if not any_touch:
            least[k, e] = gap
        touch = gap <= 0.0
        hits[slabs.group[e[touch]], k[touch]] = True
    return _CoarseSweep(slabs=slabs, fractions=fractions, hits=hits, least=least)


def meets_object(
    hand: Hand,
    trajectory: Trajectory,
    poses: ArrayLike,
    obstacles: Obstacles,
    *,
    samples: int,
    slabs: Slabs | None = None,
) -> BoolArray:
    """Whether each digit, closing alone along ``trajectory`` at each wrist pose of ``poses``
    (P, 4, 4), touches an object point at one of ``samples`` λ from 0 to its travel (the
    ground ignored): ``(P, D)``. It is :func:`first_contacts` without the refinement, for
    when only whether the object is met matters."""
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    closing = _Closing(hand, trajectory, T, obstacles)
    swept = _sweep(closing, samples=samples, ground=False, slabs=slabs, any_touch=True)
    met: BoolArray = swept.hits.any(axis=1).reshape(len(T), hand.n_digits)
    return met


def first_contacts(
    hand: Hand,
    trajectory: Trajectory,
    poses: ArrayLike,
    obstacles: Obstacles,
    *,
    samples: int,
    bisections: int,
    ground: bool = True,
    slabs: Slabs | None = None,
) -> FirstContacts:
    # ``bisections`` = 0 gives the first touching sample, enough to know what was met.
    """Close every digit from the trajectory's start until it first touches something.

    ``poses`` : (P, 4, 4) wrist poses ``T_world_palm``. Each digit closes alone, from λ = 0
    to its travel; touching is a gap of at most 0 between a link or the tip and an object
    point, or (with ``ground``) the ground. ``slabs`` are :func:`point_slabs` of these poses,
    when already made.
    """
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    P = len(T)
    closing = _Closing(hand, trajectory, T, obstacles)
    swept = _sweep(closing, samples=samples, ground=ground, slabs=slabs)
    slabs, fractions, hits = swept.slabs, swept.fractions, swept.hits
    met: BoolArray = np.asarray(hits.any(axis=1), dtype=bool)
    first = np.argmax(hits, axis=1)
    travel = np.tile(trajectory.travel, P)
    hi = np.where(met, fractions[first] * travel, travel)
    lo = np.where(met & (first > 0), fractions[np.maximum(first - 1, 0)] * travel, hi)
    # An entry whose gap at ``lo`` exceeds the group's rate times hi − lo cannot touch in
    # [lo, hi]: refine without it. The entries touching at ``hi`` stay, so the touched point
    # is the same.
    rate = closing.rate
    at_lo = swept.least[np.maximum(first - 1, 0)[slabs.group], np.arange(len(slabs.group))]
    slabs = slabs.subset(met[slabs.group] & (at_lo <= (rate * (hi - lo))[slabs.group] + 1e-12))
    hi, slabs, measured = _refine(
        closing, slabs, lo, hi, met & (hi > lo), bisections=bisections, ground=ground
    )
    return _touched(closing, slabs, hi, met, measured, ground=ground)


def _refine(
    closing: _Closing,
    slabs: Slabs,
    lo: FloatArray,
    hi: FloatArray,
    refine: BoolArray,
    *,
    bisections: int,
    ground: bool,
) -> tuple[FloatArray, Slabs, tuple[FloatArray, FloatArray]]:
    """Refine the first contacts of the groups ``refine`` (G,) within their intervals
    ``lo``..``hi`` (G,) radians of λ: the new ``hi``, the entries of ``slabs`` that may still
    touch, and the link gaps (E, J + 1) of those entries and the ground gaps (G,) at ``hi``.

    Each interval is evaluated on sub-grids, a few evaluations of every group at once instead
    of one per halving, dropping after each the entries that cannot touch in the narrower
    interval.
    """
    G = len(hi)
    rate = closing.rate
    steps = np.linspace(0.0, 1.0, _SUBSAMPLES)[:, None]
    measured: tuple[FloatArray, FloatArray] | None = None  # the gaps at hi, once measured
    for _ in range(_rounds(bisections) if refine.any() else 0):
        values = lo + steps * (hi - lo)  # (M, G)
        gaps, ground_gap = closing.gaps_at(values, slabs)
        least = least_along_last(gaps)  # (M, E)
        inside = _group_any((least <= 0.0).T, slabs.group, G)
        inside = inside | (ground_gap.T <= 0.0) if ground else inside  # (G, M)
        inside[:, -1] = True
        k = np.argmax(inside, axis=1)
        new_hi = values[k, np.arange(G)]
        new_lo = values[np.maximum(k - 1, 0), np.arange(G)]
        hi = np.where(refine, new_hi, hi)
        lo = np.where(refine, np.where(k > 0, new_lo, new_hi), lo)
        entries = np.arange(len(slabs.group))
        at_lo = least[np.maximum(k - 1, 0)[slabs.group], entries]
        keep = at_lo <= (rate * (hi - lo))[slabs.group] + 1e-12
        # Each group's new hi is one of the values just measured (its old one where it was
        # not refined, as then all its values are that one).
        measured = gaps[k[slabs.group], entries][keep], ground_gap[k, np.arange(G)]
        slabs = slabs.subset(keep)
    if measured is None:
        link_at, ground_at = closing.gaps_at(hi[None], slabs)
        measured = link_at[0], ground_at[0]
    return hi, slabs, measured


def _touched(
    closing: _Closing,
    slabs: Slabs,
    hi: FloatArray,
    met: BoolArray,
    measured: tuple[FloatArray, FloatArray],
    *,
    ground: bool,
) -> FirstContacts:
    """The first contacts at λ ``hi`` (G,) of the groups that ``met`` (G,) something, from
    the link gaps (E, J + 1) of the ``slabs`` entries and the ground gaps (G,) ``measured``
    there: the entry of deepest penetration in each group is the touched point, else (with
    ``ground``) the ground where it is touched."""
    hand, obstacles = closing.hand, closing.obstacles
    P, D = len(closing.poses), hand.n_digits
    G = P * D
    link_gaps, ground_gap = measured
    gaps = least_along_last(link_gaps)
    feature = np.full(G, NOTHING, dtype=np.int64)
    point = np.full((G, 3), np.nan)
    normal = np.full((G, 3), np.nan)
    link = np.full(G, -1, dtype=np.int64)
    order = np.lexsort((gaps, slabs.group))
    firsts = np.ones(len(order), dtype=bool)
    firsts[1:] = slabs.group[order][1:] != slabs.group[order][:-1]
    best = order[firsts]
    touched: BoolArray = (gaps[best] <= 0.0) & met[slabs.group[best]]
    best = best[touched]
    groups = slabs.group[best]
    feature[groups] = obstacles.feature[slabs.index[best]]
    point[groups] = obstacles.points[slabs.index[best]]
    normal[groups] = obstacles.normals[slabs.index[best]]
    link[groups] = np.argmin(link_gaps[best], axis=-1)
    on_ground = met & (feature == NOTHING) & (ground_gap <= 0.0) & ground
    feature[on_ground] = GROUND
    link[on_ground] = hand.n_joints
    return FirstContacts(
        lam=hi.reshape(P, D),
        feature=feature.reshape(P, D),
        point=point.reshape(P, D, 3),
        normal=normal.reshape(P, D, 3),
        link=link.reshape(P, D),
    )
