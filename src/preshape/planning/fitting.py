"""Task-specific preshape fitting: the paper's steps 2-7 for one grasping set.

2. The aperture plane, in which the tips lie, is parallel to the ground; the palm faces down.
3. Its heights are those at which it cuts every feature of the set, with the tips clear of
   the ground.
4. The height chosen minimises the mean angle between the plane and the contact normals along
   each cut curve, the thumb's feature and the fingers' features weighted equally; when every
   feature is a plane, it is the middle of the range. Under a vertical wrist error the range
   starts, where it can, high enough that the tips, lowered by that error, still clear the
   surface below the features (the ground, or the top of a base the features stand on).
5. The thumb closes along the inward normal of its cut curve at its contact: the palm's +x
   axis is the reverse of the outward normal there.
6. The aperture — palm position along the thumb's closure, common tip offset r and abduction
   δ — minimises the projected closure distance, the sum over the digits of the squared
   distance, within the aperture plane, from the tip to where its closure line meets its
   feature (the fingertip's centre stops one tip radius off the surface). Abductions that
   reach a distance within ``tie_distance`` of the best are told apart by the sum of the
   squared angles between each projected closure and its contact's inward normal.
7. The task preshape at that tip offset gives the joints; their tips' depth below the palm
   fixes the wrist height.

All positions of the search are tried at once on grids (thumb contact candidates x
abductions x palm positions), then refined on a finer grid about the best.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from preshape.errors import PlanningError
from preshape.hand import Hand, digit_frames, forward_kinematics
from preshape.planning.collision import Obstacles, palm_gap
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import PreshapeTable, radial_offset
from preshape.planning.sets import FeatureLike, FloatArray, GraspingSet, prepared

_MIN_CUT_POINTS = 3
_MAX_CUT_POINTS = 40
_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class Fit:
    """A fitted task preshape and wrist pose for one grasping set, or why there is none.

    ``T_world_palm`` (4, 4); ``joints`` (n_digits, n_joints) radians, all digits alike;
    ``abduction`` radians; ``height`` the aperture plane's z (m); ``radial_offset`` (m);
    ``projected`` (3,) metres, the projected closure distance of thumb, finger 1, finger 2;
    ``contacts`` (3, 3) metres, where their closure lines meet their features (the surface
    points); ``angles`` (3,) radians between each projected closure and its contact's
    inward normal. Falsy with NaN arrays and a ``reason`` when the set cannot be fitted; such
    a fit's ``height`` is the one step 4 chose first (NaN when it chose none).
    """

    feasible: bool
    reason: str
    height: float = math.nan
    radial_offset: float = math.nan
    abduction: float = math.nan
    T_world_palm: FloatArray | None = None
    joints: FloatArray | None = None
    projected: FloatArray | None = None
    contacts: FloatArray | None = None
    angles: FloatArray | None = None

    def __bool__(self) -> bool:
        return self.feasible


@dataclass(frozen=True, eq=False)
class _Cut:
    """A feature's cut curve: offset tip-centre points (M, 2), surface points (M, 3), unit
    horizontal outward normals (M, 2), and the lateral distance (m) within which a closure
    line meets it (at least half the spacing of its points)."""

    centres: FloatArray
    surface: FloatArray
    normals: FloatArray
    width: float


def height_range(
    features: list[FeatureLike], hand: Hand, *, options: PlanOptions, ground_z: float = 0.0
) -> tuple[float, float]:
    """Heights (m) at which the aperture plane cuts every feature with tips above the ground."""
    heights = [prepared(f).by_height[0] for f in features]
    lows = [float(z[0]) for z in heights]
    highs = [float(z[-1]) for z in heights]
    return max([*lows, lowest_plane(hand, ground_z=ground_z, options=options)]), min(highs)


def lowest_plane(hand: Hand, *, ground_z: float, options: PlanOptions) -> float:
    """Height (m) of the lowest aperture plane the tips can take: every strategy holds them
    in it, their centres a tip radius and ``options.ground_clearance`` above the ground."""
    return ground_z + float(hand.tip_radii.max()) + options.ground_clearance


def support_height(
    features: list[FeatureLike], obstacles: Obstacles, *, options: PlanOptions, reach: float
) -> float:
    """Height (m) of what the tips would land on below ``features``: the highest obstacle
    point under their lowest point whose outward normal faces up, tilted out of the
    horizontal by more than a contact's ``options.max_tilt`` (the top of a base a post
    stands on), and that lies within ``reach`` (m) of the features seen from above (the
    band the tips sweep beside them), else the ground. Up-facing parts elsewhere on the
    object (a handle's top beside a jaw) are not under the tips."""
    lowest = min(float(np.min(np.asarray(f.points)[:, 2])) for f in features)
    facing_up = obstacles.normals[:, 2] > math.sin(options.max_tilt)
    below = np.flatnonzero(facing_up & (obstacles.points[:, 2] < lowest))
    if len(below):
        footprint = cKDTree(np.vstack([np.asarray(f.points)[:, :2] for f in features]))
        near = np.isfinite(
            footprint.query(obstacles.points[below, :2], distance_upper_bound=reach)[0]
        )
        below = below[near]
    return max(obstacles.ground_z, float(np.max(obstacles.points[below, 2], initial=-np.inf)))


def choose_height(
    features: list[FeatureLike],
    thumb: int,
    low: float,
    high: float,
    *,
    options: PlanOptions,
    above: float = -math.inf,
) -> float | None:
    """Step 4: the aperture plane height in ``[low, high]``, or None if no height cuts all.

    ``features[thumb]`` is the thumb's feature; the others are the fingers' (each once).
    Heights from ``above`` (m; ``high`` if it is higher) up are chosen from when one of
    them cuts every feature, and the middle of the range rises to it (the planar sets'
    height, and the one among equally good heights).
    """
    count = max(math.floor((high - low) / options.height_step) + 1, 1)
    heights = np.linspace(low, high, count) if count > 1 else np.array([0.5 * (low + high)])
    costs = np.zeros((len(features), len(heights)))
    valid = np.ones(len(heights), dtype=bool)
    for i, f in enumerate(features):
        # The points within the slab of a height are a run of the points sorted by height:
        # count and sum them by the run's ends.
        z, total = prepared(f).by_height
        begin, end = _slab_runs(z, heights, options.slab)
        counts = end - begin
        valid &= counts >= _MIN_CUT_POINTS
        costs[i] = (total[end] - total[begin]) / np.maximum(counts, 1)
    if not valid.any():
        return None
    floor = max(low, min(above, high))
    preferred = valid & (heights >= floor - 1e-9)
    if preferred.any():
        valid = preferred
    else:
        floor = low
    middle = max(0.5 * (low + high), floor)
    if all(f.kind == "plane" for f in features):
        score = np.zeros(len(heights))
    else:
        fingers = [i for i in range(len(features)) if i != thumb]
        finger_cost = costs[fingers].mean(axis=0) if fingers else costs[thumb]
        score = costs[thumb] + finger_cost
    score = np.where(valid, score, np.inf)
    # Heights within a hundredth of a degree of the best are one: take the most central.
    ties = score <= score.min() + 1e-4
    return float(heights[np.flatnonzero(ties)[np.argmin(np.abs(heights[ties] - middle))]])


def _slab_runs(
    z: FloatArray, heights: FloatArray, slab: float
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """For each height, the run ``begin:end`` of the sorted ``z`` (N,) with
    ``|z - height| <= slab``, the test evaluated as written (the run's ends found by bisection
    are moved over a group of equal ``z`` where rounding puts it on the other side)."""
    n = len(z)

    def at(k: NDArray[np.intp]) -> FloatArray:
        value: FloatArray = z[np.clip(k, 0, n - 1)] - heights
        return value

    begin = np.searchsorted(z, heights - slab, side="left")
    below = (begin > 0) & (at(begin - 1) >= -slab)
    above = (begin < n) & ~(at(begin) >= -slab)
    begin = np.where(below, np.searchsorted(z, z[np.maximum(begin - 1, 0)], side="left"), begin)
    begin = np.where(above, np.searchsorted(z, z[np.minimum(begin, n - 1)], side="right"), begin)
    end = np.searchsorted(z, heights + slab, side="right")
    below = (end > 0) & (at(end - 1) > slab)
    above = (end < n) & ~(at(end) > slab)
    end = np.where(below, np.searchsorted(z, z[np.maximum(end - 1, 0)], side="left"), end)
    end = np.where(above, np.searchsorted(z, z[np.minimum(end, n - 1)], side="right"), end)
    return begin, np.maximum(end, begin)


def _cut(feature: FeatureLike, height: float, tip_radius: float, options: PlanOptions) -> _Cut:
    data = prepared(feature)
    points, normals = data.points, data.normals
    keep = np.abs(points[:, 2] - height) <= options.slab
    keep &= data.tilt <= options.max_tilt
    p, n, flat = points[keep], normals[keep], data.flat[keep]
    horizontal = n[:, :2] / np.maximum(flat, 1e-12)[:, None]
    if len(p) > 1:
        mean = horizontal.mean(axis=0)
        tangent = np.array([-mean[1], mean[0]])
        order = np.argsort(
            p[:, :2] @ tangent + 1e-3 * np.arctan2(horizontal[:, 1], horizontal[:, 0])
        )
        if np.linalg.norm(mean) < 0.3:  # a closed curve (a sphere's circle): order by angle
            order = np.argsort(np.arctan2(horizontal[:, 1], horizontal[:, 0]))
        step = max(1, -(-len(order) // _MAX_CUT_POINTS))
        order = order[::step]
        p, n, horizontal = p[order], n[order], horizontal[order]
    centres = (p + tip_radius * n)[:, :2]
    spacing = (
        float(np.median(np.linalg.norm(np.diff(centres, axis=0), axis=1))) if len(p) > 1 else 0.0
    )
    width = max(options.hit_width, 0.6 * spacing)
    return _Cut(centres=centres, surface=p, normals=horizontal, width=width)


def fit_preshape(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
    hand: Hand,
    table: PreshapeTable,
    obstacles: Obstacles,
    *,
    options: PlanOptions,
    within: tuple[float, float] | None = None,
    lift: float = 0.0,
    sweep: float = 0.0,
    thumb_at: float | None = None,
) -> Fit:
    """Steps 2-7 for ``gset``: the aperture plane, wrist pose and preshape joints.

    ``within`` (low, high) m, when given, narrows the heights step 4 chooses from to that
    interval of the feasible range (the planner's other heights when the first one fails).
    Otherwise step 4 keeps, where the range allows, to heights at which the tips, ``lift``
    (m, the wrist's vertical error) lower, clear by ``ground_clearance`` the
    :func:`support_height` within their radius and ``sweep`` (m, the wrist's horizontal
    error) of the features: lower down a low palm lands them on the table or the
    base.
    ``thumb_at``, when given, puts the thumb's contact at that fraction (0 to 1) of the way
    along its cut curve instead of step 5's choice among the central cut points (the
    planner's other thumb contacts when no set grasps otherwise); steps 6 and 7 follow.
    """
    if thumb_at is not None and not 0.0 <= thumb_at <= 1.0:
        raise PlanningError(f"thumb_at {thumb_at!r}: expected a fraction from 0 to 1")
    members = [features[i] for i in dict.fromkeys(gset.ids)]
    low, high = height_range(members, hand, options=options, ground_z=obstacles.ground_z)
    names = ", ".join(str(i) for i in dict.fromkeys(gset.ids))
    if low > high:
        return Fit(
            False,
            f"no horizontal plane cuts features {names} with the tips above the ground "
            f"(their common heights end at {high * 1e3:.1f} mm, the tips need "
            f"{low * 1e3:.1f} mm)",
        )
    above = -math.inf
    if within is not None:
        low, high = max(low, within[0]), min(high, within[1])
    elif lift > 0 or sweep > 0:
        tip = float(hand.tip_radii.max())
        # The tips pass beside the features within their radius and the wrist's horizontal
        # error.
        support = support_height(members, obstacles, options=options, reach=tip + sweep)
        above = lowest_plane(hand, ground_z=support, options=options) + lift
    floor, first = low, math.nan
    for _ in range(3):
        height = choose_height(members, 0, floor, high, options=options, above=above)
        if height is None:
            return Fit(
                False,
                f"no height between {floor * 1e3:.1f} and {high * 1e3:.1f} mm cuts every "
                f"feature of {names} in {_MIN_CUT_POINTS} or more points",
                height=first,
            )
        if math.isnan(first):
            first = height
        fit = _fit_at(gset, features, hand, table, height, options=options, thumb_at=thumb_at)
        if not fit:
            return replace(fit, height=first)
        assert fit.T_world_palm is not None  # a feasible fit carries its pose
        gap = palm_gap(hand, fit.abduction, fit.T_world_palm, obstacles)
        need = float(hand.link_radii.max()) + options.palm_clearance
        if gap >= need:
            return fit
        floor = height + (need - gap) + 1e-4
        if floor > high:
            return Fit(
                False,
                f"the palm would meet the object: the preshape's tips reach only "
                f"{_depth(fit) * 1e3:.1f} mm below the palm, and the aperture plane cannot "
                f"rise the {(need - gap) * 1e3:.1f} mm more it needs above "
                f"{height * 1e3:.1f} mm",
                height=first,
            )
    return Fit(False, "the palm meets the object at every height tried", height=first)


def _depth(fit: Fit) -> float:
    assert fit.T_world_palm is not None
    return float(fit.T_world_palm[2, 3] - fit.height)


@dataclass(frozen=True, eq=False)
class _Lines:
    """The closure lines of every (thumb candidate, abduction), for searches over palm
    positions: the thumb contacts ``point`` (C, 2) and palm axes ``x_axis``, ``y_axis``
    (C, 2); the thumb base ``b_t`` (A, 3); and per finger slot (1, 2) its digit's base
    ``B`` (A, 2), closing direction ``w`` and its normal (C, A, 2), and the cut points'
    distances along and across the closure direction, ``along`` and ``across`` (C, A, Q),
    with whether each cut normal faces the digit, ``facing`` (C, A, 1, Q)."""

    candidates: NDArray[np.int64]
    point: FloatArray
    x_axis: FloatArray
    y_axis: FloatArray
    b_t: FloatArray
    fingers: tuple[
        tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray], ...
    ]


def _lines(
    cuts: tuple[_Cut, _Cut, _Cut],
    hand: Hand,
    candidates: NDArray[np.int64],
    abductions: FloatArray,
) -> _Lines:
    """The closure lines of thumb contacts ``candidates`` (C,) (indices into the thumb cut)
    at ``abductions`` (A,) radians."""
    thumb_cut = cuts[0]
    ti, (f1, f2) = hand.thumb_index, hand.finger_indices
    point = thumb_cut.centres[candidates]  # (C, 2)
    x_axis = -thumb_cut.normals[candidates]  # (C, 2)
    y_axis = np.stack([x_axis[:, 1], -x_axis[:, 0]], axis=-1)
    bases, u = digit_frames(hand, abductions)  # (A, D, 3)
    fingers = []
    for slot, digit in ((1, f1), (2, f2)):
        cut = cuts[slot]
        B, U = bases[:, digit, :2], u[:, digit, :2]  # (A, 2)
        w = -(U[None, :, 0:1] * x_axis[:, None, :] + U[None, :, 1:2] * y_axis[:, None, :])
        normal = np.stack([w[..., 1], -w[..., 0]], axis=-1)  # (C, A, 2)
        along = np.einsum("qi,cai->caq", cut.centres, w)
        across = np.einsum("qi,cai->caq", cut.centres, normal)
        facing = (np.einsum("qi,cai->caq", cut.normals, w) < -0.1)[:, :, None, :]
        fingers.append((B, w, normal, along, across, facing))
    return _Lines(candidates, point, x_axis, y_axis, bases[:, ti], tuple(fingers))


@dataclass(frozen=True, eq=False)
class _Search:
    """What :func:`_search` found over (C, A, S): ``distance`` (root sum of squares, inf when
    infeasible), the radial offset ``r``, and the per-digit closure distances ``t``
    (C, A, S, 3) and contact indices ``index`` (C, A, S, 3)."""

    distance: FloatArray
    r: FloatArray
    t: FloatArray
    index: NDArray[np.int64]


def _search(
    cuts: tuple[_Cut, _Cut, _Cut],
    lines: _Lines,
    table: PreshapeTable,
    positions: FloatArray,
    hit_width: float,
) -> _Search:
    """Evaluate every (thumb candidate, abduction, position) of ``lines`` at once.

    ``positions`` (C, A, S) (or broadcastable) metres, the thumb contact's distance from the
    thumb base along +x.
    :func:`_angles` gives the angles of the entries that need them.
    """
    candidates, point, x_axis, y_axis, b_t = (
        lines.candidates,
        lines.point,
        lines.x_axis,
        lines.y_axis,
        lines.b_t,
    )
    s = np.broadcast_to(positions, (len(candidates), len(b_t), positions.shape[-1]))
    origin = (
        point[:, None, None, :]
        - (b_t[None, :, None, 0] + s)[..., None] * x_axis[:, None, None, :]
        - b_t[None, :, None, 1, None] * y_axis[:, None, None, :]
    )  # (C, A, S, 2)
    shape = s.shape
    t = np.full((*shape, 3), np.inf)
    index = np.zeros((*shape, 3), dtype=np.int64)
    t[..., 0] = s
    index[..., 0] = candidates[:, None, None]
    for slot, (B, w, normal, cut_along, cut_across, facing) in enumerate(lines.fingers, 1):
        cut = cuts[slot]
        base = (
            origin
            + B[None, :, None, 0:1] * x_axis[:, None, None, :]
            + B[None, :, None, 1:2] * y_axis[:, None, None, :]
        )  # (C, A, S, 2)
        # Distances along and across each closure line (C, A, S, Q), from the cut points' and
        # the digit bases' projections taken apart, so that no (C, A, S, Q, 2) array is made.
        along = cut_along[:, :, None, :] - np.einsum("casi,cai->cas", base, w)[..., None]
        lateral = np.abs(
            cut_across[:, :, None, :] - np.einsum("casi,cai->cas", base, normal)[..., None]
        )
        hit = (lateral <= max(hit_width, cut.width)) & facing
        along = np.where(hit, along, np.inf)
        best = np.argmin(along, axis=-1)
        t[..., slot] = np.take_along_axis(along, best[..., None], axis=-1)[..., 0]
        index[..., slot] = best
    r = np.maximum(-t.min(axis=-1), table.minimum)
    d = t + r[..., None]
    ok = np.all(np.isfinite(t), axis=-1) & (r <= table.maximum)
    distance = np.where(ok, np.sqrt(np.sum(np.where(np.isfinite(d), d, 0.0) ** 2, axis=-1)), np.inf)
    return _Search(distance, r, t, index)


def _angles(
    cuts: tuple[_Cut, _Cut, _Cut],
    lines: _Lines,
    result: _Search,
    where: NDArray[np.bool_],
) -> FloatArray:
    """Root sum of squares (rad) of the fingers' angles between closure and contact normal,
    at the entries ``where`` (C, A, S) of a :func:`_search` ``result``; inf elsewhere. Only
    the entries a tie is broken among need them."""
    c, a, _ = np.nonzero(where)
    angle2 = np.zeros(len(c))
    for slot, (_, w, *_rest) in enumerate(lines.fingers, 1):
        best = result.index[..., slot][where]
        cos = -np.einsum("ei,ei->e", cuts[slot].normals[best], w[c, a])
        angle2 += np.arccos(cos.clip(-1.0, 1.0)) ** 2
    angle = np.full(where.shape, np.inf)
    angle[where] = np.sqrt(angle2)
    return angle


def _best(
    cuts: tuple[_Cut, _Cut, _Cut],
    lines: _Lines,
    result: _Search,
    centre_cost: FloatArray,
    options: PlanOptions,
) -> tuple[int, ...] | None:
    distance = result.distance
    if not np.isfinite(distance).any():
        return None
    near = distance <= distance.min() + options.tie_distance
    angle = _angles(cuts, lines, result, near)
    near &= angle <= angle.min() + options.tie_angle
    cost = np.where(near, centre_cost + 1e-3 * distance, np.inf)
    flat = int(np.argmin(cost))
    return tuple(int(i) for i in np.unravel_index(flat, distance.shape))


def _fit_at(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
    hand: Hand,
    table: PreshapeTable,
    height: float,
    *,
    options: PlanOptions,
    thumb_at: float | None = None,
) -> Fit:
    roles = hand.role_indices
    radius = [hand.digits[roles[k]].tip_radius for k in ("thumb", "finger1", "finger2")]
    # A feature that serves two digits of equal tip radius (both fingers on one, or a curved
    # feature against itself) is cut once.
    made: dict[tuple[int, float], _Cut] = {}
    for fid, tip in zip(gset.ids, radius, strict=True):
        if (fid, tip) not in made:
            made[fid, tip] = _cut(features[fid], height, tip, options)
    thumb, finger1, finger2 = (made[key] for key in zip(gset.ids, radius, strict=True))
    cuts = (thumb, finger1, finger2)
    for role, cut, fid in zip(("thumb", "finger1", "finger2"), cuts, gset.ids, strict=True):
        if len(cut.centres) < _MIN_CUT_POINTS:
            return Fit(
                False,
                f"the aperture plane at {height * 1e3:.1f} mm cuts feature {fid} ({role}) in "
                f"fewer than {_MIN_CUT_POINTS} points with normals near the plane",
            )
    thumb_cut = cuts[0]
    candidates = _thumb_candidates(len(thumb_cut.centres), options=options, thumb_at=thumb_at)
    if options.fixed_abduction is not None:
        abductions = np.array([options.fixed_abduction])
    else:
        abductions = np.linspace(
            hand.abduction.lower, hand.abduction.upper, options.abduction_steps
        )
    # First estimate of the thumb contact's distance from its base: halfway across.
    bases, _ = digit_frames(hand, 0.0)
    spread = float(
        np.linalg.norm(bases[hand.finger_indices, :2].mean(axis=0) - bases[hand.thumb_index, :2])
    )
    finger_centre = 0.5 * (cuts[1].centres.mean(axis=0) + cuts[2].centres.mean(axis=0))
    width = np.sum(
        (finger_centre - thumb_cut.centres[candidates]) * -thumb_cut.normals[candidates], axis=1
    )
    s0 = 0.5 * (spread - width)
    span = np.linspace(-options.position_range, options.position_range, options.position_steps)
    positions = s0[:, None] + span[None, :]
    # Thumb contacts nearer the middle of the thumb's cut curve are preferred among ties.
    centre = thumb_cut.centres.mean(axis=0)
    offcentre = np.linalg.norm(thumb_cut.centres[candidates] - centre, axis=1)
    lines = _lines(cuts, hand, candidates, abductions)
    coarse = _search(cuts, lines, table, positions[:, None, :], options.hit_width)
    if not np.isfinite(coarse.distance).any():
        return Fit(False, _no_meeting_reason(gset, height, options))
    # Refine the position of every (candidate, abduction) about its coarse best.
    ds = span[1] - span[0] if len(span) > 1 else options.position_range
    best_s = np.take_along_axis(
        np.broadcast_to(positions[:, None, :], coarse.distance.shape),
        np.argmin(coarse.distance, axis=-1)[..., None],
        axis=-1,
    )
    fine_positions = best_s + np.linspace(-ds, ds, 13)
    fine = _search(cuts, lines, table, fine_positions, options.hit_width)
    pick = _best(
        cuts, lines, fine, offcentre[:, None, None] * np.ones(fine.distance.shape), options
    )
    if pick is None:
        return Fit(False, _no_meeting_reason(gset, height, options))
    c, a, s_index = pick
    result, at = fine, pick
    delta, s_value = float(abductions[a]), float(fine_positions[c, a, s_index])
    if len(abductions) > 1:
        # Refine the abduction between its coarse neighbours, the position with it.
        step = float(abductions[1] - abductions[0])
        finer = np.clip(
            delta + np.linspace(-step, step, 11), hand.abduction.lower, hand.abduction.upper
        )
        around = s_value + np.linspace(-ds, ds, 13)
        finer_lines = _lines(cuts, hand, candidates[c : c + 1], finer)
        last = _search(cuts, finer_lines, table, around[None, None, :], options.hit_width)
        pick = _best(cuts, finer_lines, last, np.zeros(last.distance.shape), options)
        if pick is not None and last.distance[pick] <= fine.distance[at] + options.tie_distance:
            result, at = last, pick
            delta, s_value = float(finer[pick[1]]), float(around[pick[2]])
    r = float(result.r[at])
    t = result.t[at]
    joints1 = table.joints(r)
    r = float(radial_offset(hand, joints1))
    joints = np.broadcast_to(joints1, (hand.n_digits, hand.n_joints)).copy()
    tips = forward_kinematics(hand, joints, delta)[:, -1, :]
    depth = float(tips[:, 2].mean())
    candidate = int(candidates[c])
    x2 = -thumb_cut.normals[candidate]
    y2 = np.array([x2[1], -x2[0]])
    bases, u = digit_frames(hand, delta)
    b_t = bases[hand.thumb_index]
    origin = thumb_cut.centres[candidate] - (b_t[0] + s_value) * x2 - b_t[1] * y2
    T = np.eye(4)
    T[:3, 0] = [x2[0], x2[1], 0.0]
    T[:3, 1] = [y2[0], y2[1], 0.0]
    T[:3, 2] = _DOWN
    T[:3, 3] = [origin[0], origin[1], height + depth]
    index = result.index[at]
    contacts = np.stack([cuts[i].surface[index[i]] for i in range(3)])
    projected = t + r
    cosines = [1.0]
    for slot, digit in ((1, hand.finger_indices[0]), (2, hand.finger_indices[1])):
        w = -(u[digit, 0] * x2 + u[digit, 1] * y2)
        cosines.append(float(-cuts[slot].normals[index[slot]] @ w))
    angles = np.arccos(np.array(cosines).clip(-1.0, 1.0))
    return Fit(
        True,
        "",
        height=height,
        radial_offset=r,
        abduction=delta,
        T_world_palm=T,
        joints=joints,
        projected=projected,
        contacts=contacts,
        angles=angles,
    )


def _thumb_candidates(n: int, *, options: PlanOptions, thumb_at: float | None) -> NDArray[np.int64]:
    """Indices into a thumb cut curve of ``n`` ordered points to try as the thumb's contact:
    ``options.thumb_candidates`` spread over its central 80 % (step 5), or the one point
    ``thumb_at`` (fraction, 0 to 1) of the way along it."""
    if thumb_at is not None:
        return np.array([round(thumb_at * (n - 1))], dtype=np.int64)
    k = min(options.thumb_candidates, n)
    return np.unique(np.round(np.linspace(0.1, 0.9, k) * (n - 1)).astype(np.int64))


def _no_meeting_reason(gset: GraspingSet, height: float, options: PlanOptions) -> str:
    held = (
        f" with the abduction held at {math.degrees(options.fixed_abduction):.1f} deg"
        if options.fixed_abduction is not None
        else ""
    )
    return (
        f"at the aperture plane height {height * 1e3:.1f} mm no palm position and tip offset"
        f"{held} puts the fingers' closure lines on features {gset.finger1} and "
        f"{gset.finger2} within the hand's reach"
    )
