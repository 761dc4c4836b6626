"""The aperture plane's heights (the paper's steps 3 and 4).

3. Its heights are those at which it cuts every feature of the set, with the tips clear of
   the ground (:func:`height_range`, :func:`lowest_plane`).
4. The height chosen minimises the mean angle between the plane and the contact normals along
   each cut curve, the thumb's feature and the fingers' features weighted equally; when every
   feature is a plane, it is the middle of the range (:func:`choose_height`). Under a vertical
   wrist error the range starts, where it can, high enough that the tips, lowered by that
   error, still clear the surface below the features (:func:`support_height`: the ground, or
   the top of a base the features stand on).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray
from preshape.hand import Hand
from preshape.planning.obstacles import Obstacles
from preshape.planning.options import PlanOptions
from preshape.planning.sets import FeatureLike, cached

#: Points a cut curve needs, at each height of the set's features.
MIN_CUT_POINTS = 3


def height_range(
    features: list[FeatureLike], hand: Hand, *, options: PlanOptions, ground_z: float = 0.0
) -> tuple[float, float]:
    """Heights (m) at which the aperture plane cuts every feature with tips above the ground."""
    heights = [cached(f).by_height[0] for f in features]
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


def wrist_error_floor(
    features: list[FeatureLike],
    hand: Hand,
    obstacles: Obstacles,
    *,
    options: PlanOptions,
    wrist_error: tuple[float, float, float],
) -> float:
    """The height (m) from which step 4 prefers to choose under the ``wrist_error`` box's
    half-widths (x, y, z) m: where the tips, lowered by the box's half-height (the wrist's
    vertical error), still clear by ``ground_clearance`` the :func:`support_height` within
    their radius and the box's larger horizontal half-width (the wrist's horizontal error)
    of the ``features``; −inf with no wrist error."""
    vertical, horizontal = wrist_error[2], max(wrist_error[0], wrist_error[1])
    if not (vertical > 0 or horizontal > 0):
        return -math.inf
    tip = float(hand.tip_radii.max())
    # The tips pass beside the features within their radius and the wrist's horizontal error.
    support = support_height(features, obstacles, options=options, reach=tip + horizontal)
    return lowest_plane(hand, ground_z=support, options=options) + vertical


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
        z, total = cached(f).by_height
        begin, end = _slab_runs(z, heights, options.slab)
        counts = end - begin
        valid &= counts >= MIN_CUT_POINTS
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
    begin = np.searchsorted(z, heights - slab, side="left")
    below = (begin > 0) & (_offsets(z, heights, begin - 1) >= -slab)
    above = (begin < n) & ~(_offsets(z, heights, begin) >= -slab)
    begin = np.where(below, np.searchsorted(z, z[np.maximum(begin - 1, 0)], side="left"), begin)
    begin = np.where(above, np.searchsorted(z, z[np.minimum(begin, n - 1)], side="right"), begin)
    end = np.searchsorted(z, heights + slab, side="right")
    below = (end > 0) & (_offsets(z, heights, end - 1) > slab)
    above = (end < n) & ~(_offsets(z, heights, end) > slab)
    end = np.where(below, np.searchsorted(z, z[np.maximum(end - 1, 0)], side="left"), end)
    end = np.where(above, np.searchsorted(z, z[np.minimum(end, n - 1)], side="right"), end)
    return begin, np.maximum(end, begin)


def _offsets(z: FloatArray, heights: FloatArray, k: NDArray[np.intp]) -> FloatArray:
    """``z[k] - heights`` (H,) m, with the indices ``k`` (H,) clipped into ``z`` (N,)."""
    value: FloatArray = z[np.clip(k, 0, len(z) - 1)] - heights
    return value
