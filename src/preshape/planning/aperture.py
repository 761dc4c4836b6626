"""The aperture at one height of the aperture plane (the paper's steps 5 and 6), searched
over the features' cut curves.

5. The thumb closes along the inward normal of its cut curve at its contact: the palm's +x
   axis is the reverse of the outward normal there.
6. The aperture — palm position along the thumb's closure, common tip offset r and abduction
   δ — minimises the projected closure distance, the sum over the digits of the squared
   distance, within the aperture plane, from the tip to where its closure line meets its
   feature (the fingertip's centre stops one tip radius off the surface). Abductions that
   reach a distance within ``tie_distance`` of the best are told apart by the sum of the
   squared angles between each projected closure and its contact's inward normal.

All positions of the search are tried at once on grids (thumb contact candidates x
abductions x palm positions), then refined on a finer grid about the best.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from preshape.arrays import FloatArray
from preshape.hand import ROLES, Hand, digit_frames
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import PreshapeTable
from preshape.planning.sets import FeatureLike, GraspingSet, cached

_MAX_CUT_POINTS = 40


@dataclass(frozen=True, eq=False)
class CutCurve:
    """A feature's cut curve: offset tip-centre points ``centres`` (M, 2) m, ``surface``
    points (M, 3) m, unit horizontal outward ``normals`` (M, 2), and the lateral distance
    ``width`` (m) within which a closure line meets it (at least half the spacing of its
    points)."""

    centres: FloatArray
    surface: FloatArray
    normals: FloatArray
    width: float


def cut_curves(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
    hand: Hand,
    height: float,
    options: PlanOptions,
) -> tuple[CutCurve, CutCurve, CutCurve]:
    """The cut curves of the thumb's, finger 1's and finger 2's features of ``gset`` by the
    aperture plane at ``height`` (m), the tip centres one tip radius off the surface."""
    roles = hand.role_indices
    radius = [hand.digits[roles[k]].tip_radius for k in ROLES]
    # A feature that serves two digits of equal tip radius (both fingers on one, or a curved
    # feature against itself) is cut once.
    made: dict[tuple[int, float], CutCurve] = {}
    for fid, tip in zip(gset.ids, radius, strict=True):
        if (fid, tip) not in made:
            made[fid, tip] = _cut_curve(features[fid], height, tip, options)
    thumb, finger1, finger2 = (made[key] for key in zip(gset.ids, radius, strict=True))
    return thumb, finger1, finger2


def _cut_curve(
    feature: FeatureLike, height: float, tip_radius: float, options: PlanOptions
) -> CutCurve:
    """The cut curve of ``feature`` at ``height`` (m): its points within ``options.slab`` of
    the plane whose normals lie within ``options.max_tilt`` of it, ordered along the curve
    and thinned to at most ``_MAX_CUT_POINTS``."""
    data = cached(feature)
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
    return CutCurve(centres=centres, surface=p, normals=horizontal, width=width)


@dataclass(frozen=True, eq=False)
class Aperture:
    """Step 6's aperture: the thumb's contact ``thumb`` (an index into its cut curve), the
    fingers' ``abduction`` (rad), the thumb contact's distance ``position`` (m) from the thumb
    base along the palm's +x, the common radial tip offset ``radial_offset`` (m), each
    digit's closure distance ``closure`` (3,) m from that offset to its contact, and the
    contacts ``contacts`` (3,), indices into the cut curves (thumb, finger 1, finger 2)."""

    thumb: int
    abduction: float
    position: float
    radial_offset: float
    closure: FloatArray
    contacts: NDArray[np.int64]


def fit_aperture(
    cuts: tuple[CutCurve, CutCurve, CutCurve],
    table: PreshapeTable,
    *,
    options: PlanOptions,
    thumb_at: float | None = None,
) -> Aperture | None:
    """Steps 5 and 6 on the ``cuts`` of the thumb's and the fingers' features, with the
    radial offsets ``table``'s hand reaches: the aperture of least projected closure
    distance, or None where no aperture puts every digit's closure line on its feature.
    ``thumb_at`` puts the thumb's contact that fraction (0 to 1) of the way along its cut
    curve instead of among its central points."""
    hand = table.hand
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
        return None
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
        return None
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
    return Aperture(
        thumb=int(candidates[c]),
        abduction=delta,
        position=s_value,
        radial_offset=float(result.r[at]),
        closure=result.t[at],
        contacts=result.index[at],
    )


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
    cuts: tuple[CutCurve, CutCurve, CutCurve],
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
    cuts: tuple[CutCurve, CutCurve, CutCurve],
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
    cuts: tuple[CutCurve, CutCurve, CutCurve],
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
    cuts: tuple[CutCurve, CutCurve, CutCurve],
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


def _thumb_candidates(n: int, *, options: PlanOptions, thumb_at: float | None) -> NDArray[np.int64]:
    """Indices into a thumb cut curve of ``n`` ordered points to try as the thumb's contact:
    ``options.thumb_candidates`` spread over its central 80 % (step 5), or the one point
    ``thumb_at`` (fraction, 0 to 1) of the way along it."""
    if thumb_at is not None:
        return np.array([round(thumb_at * (n - 1))], dtype=np.int64)
    k = min(options.thumb_candidates, n)
    return np.unique(np.round(np.linspace(0.1, 0.9, k) * (n - 1)).astype(np.int64))
