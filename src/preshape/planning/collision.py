"""Digits against the object's points and the ground: first contacts and clearances.

Each digit moves in its own plane (through its base, spanned by its outward direction u and
the palm normal n), so a point at distance ``off`` from that plane can only touch a link of
radius ``r`` when ``|off| < r``, and then its 3-D distance to the link's axis is
``sqrt(off² + d²)`` with ``d`` the distance within the plane. The points are therefore sorted
once per wrist pose into the digits' slabs and the links are tested as 2-D segments, for every
sample of a trajectory at once, and the first contact is refined by bisection. Links are
capsules of their radius; the tip is a sphere of the tip radius about the tip point. The ground
is the plane z = 0.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from preshape.hand import Hand, Trajectory, digit_frames, forward_kinematics
from preshape.planning.sets import FeatureLike, FloatArray
from preshape.sensing.grouping import first_per_cube, least_per_key

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Feature id of a contact with the ground.
GROUND = -2
#: Feature id of a point that belongs to no graspable feature.
NO_FEATURE = -1
#: Feature id where a digit met nothing.
NOTHING = -3

_SUBSAMPLES = 16  # evaluations per refinement round of a first contact
_AXIS_STEP = 3e-3  # metres between the points of a link's axis in clearance queries
_NEAR = 3e-3  # metres: the touching point is first looked for this close to a digit
_CHUNK = 4  # trajectory samples swept at once before the groups that touched are dropped


def _rounds(bisections: int) -> int:
    """Refinement rounds of ``_SUBSAMPLES`` that resolve at least ``bisections`` halvings."""
    per_round = np.log2(_SUBSAMPLES - 1)
    return int(np.ceil(bisections / per_round))


@dataclass(frozen=True, eq=False)
class Obstacles:
    """The object as the planner's collision checks see it.

    ``points`` : (N, 3) float, metres, world; ``normals`` : (N, 3) unit outward normals;
    ``feature`` : (N,) int, the feature id of each point or ``NO_FEATURE``; ``ground_z`` the
    height (m) of the ground plane.
    """

    points: FloatArray
    normals: FloatArray
    feature: IntArray
    ground_z: float = 0.0

    @cached_property
    def tree(self) -> cKDTree:
        """A k-d tree of ``points``, built once for all the clearance queries of a plan.

        Split at sliding midpoints, the nodes not shrunk to their points: the queries read
        only nearest distances, which do not depend on how the tree is built, and a plan's
        clearance queries measured faster on this tree than on the balanced, compact one."""
        return cKDTree(self.points, balanced_tree=False, compact_nodes=False)


def obstacles_from(
    features: Sequence[FeatureLike],
    *,
    extra_points: ArrayLike | None = None,
    extra_normals: ArrayLike | None = None,
    voxel: float,
    ground_z: float = 0.0,
    adopt: float = 0.0,
) -> Obstacles:
    """Features' points (and ``extra_points`` (M, 3) m, e.g. the rest of the cloud) thinned
    to one per cube of edge ``voxel`` (m); feature points win a shared cube.

    An extra point within ``adopt`` (m) of a feature point, with its normal (when given)
    within 25 degrees of that point's, lies on the same surface — the band a fingertip-sized
    opening of the feature left out — and takes that feature's id and normal.
    """
    points = [np.asarray(f.points, dtype=float) for f in features]
    normals = [np.asarray(f.normals, dtype=float) for f in features]
    ids = [np.full(len(f.points), int(f.id), dtype=np.int64) for f in features]
    if extra_points is not None:
        extra = np.asarray(extra_points, dtype=float).reshape(-1, 3)
        points.append(extra)
        if extra_normals is None:
            normals.append(np.zeros_like(extra))
        else:
            normals.append(np.asarray(extra_normals, dtype=float).reshape(-1, 3))
        ids.append(np.full(len(extra), NO_FEATURE, dtype=np.int64))
    p, n, f = np.concatenate(points), np.concatenate(normals), np.concatenate(ids)
    first = first_per_cube(p, voxel)
    p, n, f = p[first], n[first], f[first]
    if extra_points is not None and adopt > 0:
        p, n, f = _adopt(p, n, f, adopt)
    return Obstacles(points=p, normals=n, feature=f, ground_z=ground_z)


def _adopt(
    points: FloatArray, normals: FloatArray, feature: IntArray, adopt: float
) -> tuple[FloatArray, FloatArray, IntArray]:
    labelled = feature != NO_FEATURE
    if labelled.all() or not labelled.any():
        return points, normals, feature
    loose = np.flatnonzero(~labelled)
    tree = cKDTree(points[labelled])
    distance, nearest = tree.query(points[loose], distance_upper_bound=adopt)
    found = np.isfinite(distance)
    source = np.flatnonzero(labelled)[nearest[found]]
    agree = np.einsum("ij,ij->i", normals[loose[found]], normals[source]) >= np.cos(
        np.radians(25.0)
    )
    agree |= ~np.any(normals[loose[found]], axis=1)
    taken = loose[found][agree]
    feature = feature.copy()
    normals = normals.copy()
    feature[taken] = feature[source[agree]]
    normals[taken] = normals[source[agree]]
    return points, normals, feature


@dataclass(frozen=True)
class Sweep:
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


def _slabs(
    hand: Hand,
    abduction: float,
    poses: FloatArray,
    obstacles: Obstacles,
    reach: float,
    cell: float = 2e-3,
) -> Slabs:
    bases, u = digit_frames(hand, abduction)
    v = np.stack([-u[:, 1], u[:, 0], np.zeros(len(u))], axis=-1)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    # Only points within the hand's reach of some pose matter.
    arm = float(np.max(np.linalg.norm(bases, axis=1) + hand.link_lengths.sum(axis=1)))
    arm += float(_radii(hand).max()) + reach
    centre = t.mean(axis=0)
    spread = float(np.max(np.linalg.norm(t - centre, axis=1)))
    offset = obstacles.points - centre
    x, y, z = offset[:, 0], offset[:, 1], offset[:, 2]
    near_hand = x * x + y * y + z * z <= (arm + spread) ** 2
    points = obstacles.points[near_hand]
    index = np.flatnonzero(near_hand)
    widest = np.maximum(hand.link_radii.max(axis=1), hand.tip_radii)
    if len(poses) > 1 and np.all(R[:1] == R):
        # Poses apart by a shift only (the wrist error box): a point can be in a digit's slab
        # at some pose only if it is within the slab grown by the largest shift across it at
        # the first pose. Keep those points alone for the test at every pose.
        across = np.abs((t - t[0]) @ R[0] @ v.T).max(axis=0)  # (D,)
        off_first = ((points - t[0]) @ R[0]) @ v.T - np.sum(bases * v, axis=1)  # (N, D)
        maybe = np.abs(off_first) < widest + reach + across + 1e-9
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
    flat = np.flatnonzero(np.abs(off_all) < widest + reach)
    d = flat % D
    pn = flat // D
    o = off_all.reshape(-1)[flat]
    a = planes.reshape(-1, 2 * D)[pn, D + d] - np.sum(bases * u, axis=1)[d]
    h = palm.reshape(-1, 3)[pn, 2] - bases[d, 2]
    p, n = np.divmod(pn, len(points))
    # Only points the digit can reach: within its length (plus radius) of its base.
    length = (hand.link_lengths.sum(axis=1) + widest + reach)[d]
    near = o**2 + a**2 + h**2 <= length**2
    p, n, d, o, a, h = p[near], n[near], d[near], o[near], a[near], h[near]
    group = (p * hand.n_digits + d).astype(np.int64)
    # Points that fall in one cell of the digit's plane meet the digit together: keep the one
    # nearest the plane, which the links reach first.
    # One integer key per (group, cell), ordered as the (group, a, h) triples are.
    ia = np.floor(a / cell).astype(np.int64)
    ih = np.floor(h / cell).astype(np.int64)
    if len(ia):
        ia -= ia.min()
        ih -= ih.min()
        key = (group * (int(ia.max()) + 1) + ia) * (int(ih.max()) + 1) + ih
    else:
        key = group
    keep = np.sort(least_per_key(key, np.abs(o)))
    return Slabs(group=group[keep], index=index[n[keep]], a=a[keep], h=h[keep], off=o[keep])


def point_slabs(hand: Hand, abduction: float, poses: ArrayLike, obstacles: Obstacles) -> Slabs:
    """The obstacle points near each digit's plane at each wrist pose (4, 4) of ``poses``."""
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    return _slabs(hand, abduction, T, obstacles, 0.0)


def _plane_points(hand: Hand, joints: FloatArray, lengths: FloatArray | None = None) -> FloatArray:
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


def _radii(hand: Hand) -> FloatArray:
    """Radius of each link and, last, of the tip sphere: ``(D, J + 1)`` metres."""
    radii: FloatArray = np.concatenate([hand.link_radii, hand.tip_radii[:, None]], axis=1)
    return radii


def _segments(plane: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Link axes of digit poses ``plane`` (..., J + 1, 2): start a, start h, axis a, axis h,
    each ``(..., J)`` metres."""
    a, h = plane[..., 0], plane[..., 1]
    start_a, start_h = a[..., :-1], h[..., :-1]
    return start_a, start_h, a[..., 1:] - start_a, h[..., 1:] - start_h


def _gaps(
    radii: FloatArray,
    a: FloatArray,
    h: FloatArray,
    off: FloatArray,
    axes: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tip: FloatArray,
) -> FloatArray:
    """Surface gap (m) of points to the links and the tip of one digit pose each: ``(..., J + 1)``.

    ``a``, ``h``, ``off`` (...,) the points' in-plane and off-plane coordinates; ``axes``
    the pose's link axes (:func:`_segments`, each (..., J)); ``tip`` (..., 2) its tip point;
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


def _least(gaps: FloatArray) -> FloatArray:
    """The least of the last axis (a few links and the tip): ``(..., J + 1)`` → ``(...)``,
    column by column, as numpy reduces a short axis slowly."""
    least: FloatArray = gaps[..., 0]
    for j in range(1, gaps.shape[-1]):
        least = np.minimum(least, gaps[..., j])
    return least


def _keep(slabs: Slabs, mask: BoolArray | IntArray) -> Slabs:
    return Slabs(
        group=slabs.group[mask],
        index=slabs.index[mask],
        a=slabs.a[mask],
        h=slabs.h[mask],
        off=slabs.off[mask],
    )


def _ground_gap(
    radii: FloatArray,
    poses: FloatArray,
    segments: FloatArray,
    frames: tuple[FloatArray, FloatArray],
    ground_z: float,
) -> FloatArray:
    """Gap (m) of each digit's links and tip to the ground: ``(P, ..., D)``.

    ``radii`` (D, J + 1) the links' and tips' (:func:`_radii`); ``segments`` : (P, ..., D,
    J + 1, 2) plane points per pose; ``frames`` the digits' bases and directions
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


def _box_distance(a: FloatArray, h: FloatArray, low: FloatArray, high: FloatArray) -> FloatArray:
    """Distance (m) in the digit's plane from points (a, h) to the boxes ``low``..``high``
    (..., 2) broadcast against them: 0 inside."""
    da = np.maximum(np.maximum(low[..., 0] - a, a - high[..., 0]), 0.0)
    dh = np.maximum(np.maximum(low[..., 1] - h, h - high[..., 1]), 0.0)
    distance: FloatArray = np.hypot(da, dh)
    return distance


def _in_box(a: FloatArray, h: FloatArray, low: FloatArray, high: FloatArray) -> BoolArray:
    """Whether points (a, h) lie in the boxes ``low``..``high`` (..., 2): where
    :func:`_box_distance` is 0, by comparisons alone."""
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
class _Swept:
    """The coarse sweep of :func:`_sweep`: the slab entries the digits may meet, whether
    each group (pose * D + digit) touches at each sample ``hits`` (G, K), and a lower bound
    ``least`` (K, E) of each entry's gap (m) at each sample up to its group's first touch
    (no rows when only whether a group touches was asked)."""

    slabs: Slabs
    fractions: FloatArray
    hits: BoolArray
    least: FloatArray


def _sweep(
    hand: Hand,
    trajectory: Trajectory,
    T: FloatArray,
    obstacles: Obstacles,
    *,
    samples: int,
    ground: bool,
    slabs: Slabs | None,
    frames: tuple[FloatArray, FloatArray],
    any_touch: bool = False,
) -> _Swept:
    """Sample every digit's closing at ``samples`` fractions of its travel, at each pose.

    With ``any_touch`` only whether a group touches at some sample matters, not the first:
    the samples are swept from the end of the travel, where the closed digits meet the object
    most often, and ``hits`` holds the touches found until every group had one.
    """
    P, D = len(T), hand.n_digits
    G = P * D
    if slabs is None:
        slabs = _slabs(hand, trajectory.abduction, T, obstacles, 0.0)
    fractions = np.linspace(0.0, 1.0, samples)
    plane = _plane_points(hand, trajectory.joints(fractions[:, None] * trajectory.travel))
    # Only points inside the box a digit's pose (grown by its widest radius) spans can touch
    # it: first the box of the whole sweep, then each sample's.
    radii = _radii(hand)
    grow = radii.max(axis=1)[:, None]
    low, high = plane.min(axis=2) - grow, plane.max(axis=2) + grow  # (K, D, 2)
    digits = slabs.group % D
    slabs = _keep(
        slabs, _in_box(slabs.a, slabs.h, low.min(axis=0)[digits], high.max(axis=0)[digits])
    )
    digit = slabs.group % D
    hits = np.zeros((G, samples), dtype=bool)
    if ground:
        ground_gaps = _ground_gap(
            radii, T, np.broadcast_to(plane, (P, *plane.shape)), frames, obstacles.ground_z
        )
        hits |= np.transpose(ground_gaps <= 0.0, (0, 2, 1)).reshape(G, samples)
    # The link axes (K, D, J, 4) and tip points (K, D, 2) of every sample, gathered at once
    # for the pairs tested below.
    axes = np.stack(_segments(plane), axis=-1)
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
            row, col = np.nonzero(_in_box(a, h, lo, hi))
        else:
            box = _box_distance(a, h, lo, hi)  # (k, n)
            least[ks[:, None], entries] = box
            row, col = np.nonzero(box == 0.0)
        k, e = ks[row], entries[col]
        dk = digit[e]
        pair_axes = axes[k, dk]  # (n, J, 4)
        gap = _gaps(
            radii[dk],
            slabs.a[e],
            slabs.h[e],
            slabs.off[e],
            (pair_axes[..., 0], pair_axes[..., 1], pair_axes[..., 2], pair_axes[..., 3]),
            tips[k, dk],
        )
        gap = _least(gap)
        if not any_touch:
            least[k, e] = gap
        touch = gap <= 0.0
        hits[slabs.group[e[touch]], k[touch]] = True
    return _Swept(slabs=slabs, fractions=fractions, hits=hits, least=least)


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
    frames = digit_frames(hand, trajectory.abduction)
    swept = _sweep(
        hand,
        trajectory,
        T,
        obstacles,
        samples=samples,
        ground=False,
        slabs=slabs,
        frames=frames,
        any_touch=True,
    )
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
) -> Sweep:
    # ``bisections`` = 0 gives the first touching sample, enough to know what was met.
    """Close every digit from the trajectory's start until it first touches something.

    ``poses`` : (P, 4, 4) wrist poses ``T_world_palm``. Each digit closes alone, from λ = 0
    to its travel; touching is a gap of at most 0 between a link or the tip and an object
    point, or (with ``ground``) the ground. ``slabs`` are :func:`point_slabs` of these poses,
    when already made.
    """
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    P, D = len(T), hand.n_digits
    G = P * D
    frames = digit_frames(hand, trajectory.abduction)
    swept = _sweep(
        hand, trajectory, T, obstacles, samples=samples, ground=ground, slabs=slabs, frames=frames
    )
    slabs, fractions, hits = swept.slabs, swept.fractions, swept.hits
    met: BoolArray = np.asarray(hits.any(axis=1), dtype=bool)
    first = np.argmax(hits, axis=1)
    travel = np.tile(trajectory.travel, P)
    hi = np.where(met, fractions[first] * travel, travel)
    lo = np.where(met & (first > 0), fractions[np.maximum(first - 1, 0)] * travel, hi)
    # A point of a digit moves by at most sum_j |dq_j| times its distance from joint j, so an
    # entry whose gap at ``lo`` exceeds ``rate`` (m per radian of λ) times hi − lo cannot
    # touch in [lo, hi]: refine without it. The entries touching at ``hi`` stay, so the
    # touched point is the same.
    beyond = np.cumsum(hand.link_lengths[:, ::-1], axis=1)[:, ::-1]  # (D, J)
    rate = np.tile(beyond @ np.abs(trajectory.rates), P)  # (G,)
    at_lo = swept.least[np.maximum(first - 1, 0)[slabs.group], np.arange(len(slabs.group))]
    slabs = _keep(slabs, met[slabs.group] & (at_lo <= (rate * (hi - lo))[slabs.group] + 1e-12))
    digits_of_group = np.tile(np.arange(D), P)
    lengths = hand.link_lengths[digits_of_group]
    radii = _radii(hand)

    def gaps_at(values: FloatArray, entries: Slabs) -> tuple[FloatArray, FloatArray]:
        """Per-entry link gaps (M, E, J + 1) and per-group ground gaps (M, G) at λ ``values``
        (M, G): one λ per group in each of M rows."""
        M = len(values)
        q = trajectory.start[digits_of_group] + values[..., None] * trajectory.rates  # (M, G, J)
        pts = _plane_points(hand, q, lengths)  # (M, G, J + 1, 2)
        per_pose = np.moveaxis(pts.reshape(M, P, D, *pts.shape[2:]), 1, 0)  # (P, M, D, ...)
        ground_gap = _ground_gap(radii, T, per_pose, frames, obstacles.ground_z)
        g = entries.group
        axes = np.stack(_segments(pts), axis=-1)[:, g]  # (M, E, J, 4)
        gaps = _gaps(
            radii[g % D],
            entries.a,
            entries.h,
            entries.off,
            (axes[..., 0], axes[..., 1], axes[..., 2], axes[..., 3]),
            pts[:, g, -1],
        )
        return gaps, np.moveaxis(ground_gap, 0, 1).reshape(M, G)

    # Refine each first contact on sub-grids of its bracketing interval: a few evaluations of
    # every group at once instead of one per halving, dropping after each the entries that
    # cannot touch in the narrower interval.
    refine = met & (hi > lo)
    steps = np.linspace(0.0, 1.0, _SUBSAMPLES)[:, None]
    measured: tuple[FloatArray, FloatArray] | None = None  # the gaps at hi, once measured
    for _ in range(_rounds(bisections) if refine.any() else 0):
        values = lo + steps * (hi - lo)  # (M, G)
        gaps, ground_gap = gaps_at(values, slabs)
        least = _least(gaps)  # (M, E)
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
        slabs = _keep(slabs, keep)
    if measured is None:
        link_at, ground_at = gaps_at(hi[None], slabs)
        measured = link_at[0], ground_at[0]
    link_gaps, ground_gap = measured
    gaps = _least(link_gaps)
    feature = np.full(G, NOTHING, dtype=np.int64)
    point = np.full((G, 3), np.nan)
    normal = np.full((G, 3), np.nan)
    link = np.full(G, -1, dtype=np.int64)
    # The entry of deepest penetration in each group is the touched point.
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
    return Sweep(
        lam=hi.reshape(P, D),
        feature=feature.reshape(P, D),
        point=point.reshape(P, D, 3),
        normal=normal.reshape(P, D, 3),
        link=link.reshape(P, D),
    )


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
    radii = _radii(hand)  # (D, J + 1)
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
    gap: FloatArray = np.minimum(_least(link), tip)
    return gap


def _length(v: FloatArray) -> FloatArray:
    """Euclidean length of 3-vectors ``(..., 3)`` → ``(...)``, as ``np.linalg.norm`` gives it,
    from the components (numpy reduces a short axis slowly)."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    length: FloatArray = np.sqrt(x * x + y * y + z * z)
    return length
