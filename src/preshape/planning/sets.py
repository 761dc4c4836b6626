"""Candidate grasping sets: a thumb feature and the finger feature(s) in opposition to it.

A set has 2 features (both fingers on one) or 3 (one per finger), and a curved feature
(sphere, cylinder, quadric) may oppose itself: its two sides serve as the thumb's and the
fingers' features. With the aperture plane parallel to the ground (the paper's step 2) only
the horizontal part of a normal matters, and only where the normal lies within ``max_tilt``
of the horizontal plane, as only there a cut point is a contact candidate. Two features are
in opposition when some of the thumb feature's such normals are within ``opposition_angle``
of the reverse of some of the finger feature's: the test reads the features' distributions
of normal directions (histograms of azimuth), not one mean normal, so that a curved surface
(a can, a lemon's side) opposes what faces any part of it. For planes, whose normals are all
one, it is the test of their normals.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from preshape.arrays import FloatArray
from preshape.errors import PlanningError
from preshape.planning.options import PlanOptions
from preshape.planning.reasons import NoSetKind, NoSets, Number

#: The digits' roles in a grasping set, in the order of :attr:`GraspingSet.ids`.
#: Feature kinds that may oppose themselves.
CURVED_KINDS = ("sphere", "cylinder", "quadric", "free-form")
#: Azimuth bins of the normal direction histograms (5 degrees each).
AZIMUTH_BINS = 72
#: Normals needed in a bin for it to count (as a cut curve needs 3 points).
MIN_BIN_POINTS = 3


class FeatureLike(Protocol):
    """What the planner reads of a graspable feature (see ``preshape.segmentation.Feature``).

    ``points`` : (N, 3) float, metres, world frame; ``normals`` : (N, 3) float, unit outward
    normals at the points; ``area`` in m².
    """

    @property
    def id(self) -> int: ...

    @property
    def kind(self) -> str: ...

    @property
    def params(self) -> Mapping[str, FloatArray | float]: ...

    @property
    def points(self) -> FloatArray: ...

    @property
    def normals(self) -> FloatArray: ...

    @property
    def area(self) -> float: ...


@dataclass(frozen=True, eq=False)
class CachedFeature:
    """A feature with the arrays the planner derives from its points and normals, each
    computed on first use and then kept: the planner reads them for every set, height and
    retry of a plan. It is a :class:`FeatureLike` itself."""

    feature: FeatureLike

    @property
    def id(self) -> int:
        return self.feature.id

    @property
    def kind(self) -> str:
        return self.feature.kind

    @property
    def params(self) -> Mapping[str, FloatArray | float]:
        return self.feature.params

    @property
    def area(self) -> float:
        return self.feature.area

    @cached_property
    def points(self) -> FloatArray:
        """(N, 3) float, metres."""
        return np.asarray(self.feature.points, dtype=float)

    @cached_property
    def normals(self) -> FloatArray:
        """(N, 3) float, unit outward normals."""
        return np.asarray(self.feature.normals, dtype=float)

    @cached_property
    def flat(self) -> FloatArray:
        """(N,) the length of each normal's horizontal part."""
        flat: FloatArray = np.hypot(self.normals[:, 0], self.normals[:, 1])
        return flat

    @cached_property
    def tilt(self) -> FloatArray:
        """(N,) rad, the angle of each normal out of the horizontal plane, from its
        horizontal and vertical parts."""
        tilt: FloatArray = np.arctan2(np.abs(self.normals[:, 2]), self.flat)
        return tilt

    @cached_property
    def azimuth_bins(self) -> NDArray[np.int64]:
        """(N,) int, the azimuth bin of each normal (:data:`AZIMUTH_BINS`)."""
        n = self.normals
        azimuth = np.mod(np.arctan2(n[:, 1], n[:, 0]), 2 * math.pi)
        bins: NDArray[np.int64] = np.minimum(
            (azimuth * AZIMUTH_BINS / (2 * math.pi)).astype(np.int64), AZIMUTH_BINS - 1
        )
        return bins

    @cached_property
    def by_height(self) -> tuple[FloatArray, FloatArray]:
        """The points' heights (N,) m in increasing order, and the running sums (N + 1,)
        of the normals' tilts (rad, from the vertical part alone) in that order."""
        z = self.points[:, 2]
        tilt = np.abs(np.arcsin(np.clip(self.normals[:, 2], -1.0, 1.0)))
        order = np.argsort(z)
        return z[order], np.concatenate([[0.0], np.cumsum(tilt[order])])


def cached(feature: FeatureLike) -> CachedFeature:
    """``feature`` as a :class:`CachedFeature` (itself when it is one)."""
    return feature if isinstance(feature, CachedFeature) else CachedFeature(feature)


@dataclass(frozen=True)
class GraspingSet:
    """Feature ids of the thumb, finger 1 and finger 2 (the same id for both fingers on one)."""

    thumb: int
    finger1: int
    finger2: int

    @property
    def ids(self) -> tuple[int, int, int]:
        """``(thumb, finger1, finger2)``."""
        return self.thumb, self.finger1, self.finger2

    @property
    def label(self) -> str:
        """Human-readable form, ``"thumb 0, fingers 1+1"``."""
        return f"thumb {self.thumb}, fingers {self.finger1}+{self.finger2}"


def check_features(features: Sequence[FeatureLike]) -> None:
    """Raise :class:`PlanningError` for features the planner cannot use."""
    if not features:
        raise PlanningError("features: expected at least one graspable feature, got none")
    seen: set[int] = set()
    for i, f in enumerate(features):
        points = np.asarray(f.points, dtype=float)
        normals = np.asarray(f.normals, dtype=float)
        if points.ndim != 2 or points.shape[1:] != (3,) or len(points) == 0:
            raise PlanningError(
                f"features[{i}].points: expected shape (N, 3) with N >= 1, got {points.shape}"
            )
        if normals.shape != points.shape:
            raise PlanningError(
                f"features[{i}].normals: expected the points' shape {points.shape}, "
                f"got {normals.shape}"
            )
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
            raise PlanningError(
                f"features[{i}] (id {f.id}): points and normals must be finite, found NaN or inf"
            )
        if f.id in seen:
            raise PlanningError(f"features[{i}].id: {f.id} is used twice; ids must be unique")
        seen.add(int(f.id))


def horizontal_normal(feature: FeatureLike) -> tuple[FloatArray, float]:
    """The feature's mean outward normal in the ground plane, unit ``(2,)``, and its tilt (rad).

    The tilt is the angle of the mean normal out of the horizontal plane (π/2 when vertical).
    """
    mean = np.asarray(feature.normals, dtype=float).mean(axis=0)
    length = float(np.linalg.norm(mean))
    if length < 1e-9:
        return np.zeros(2), math.pi / 2
    mean = mean / length
    flat = float(np.hypot(mean[0], mean[1]))
    tilt = math.atan2(abs(float(mean[2])), flat)
    direction = mean[:2] / flat if flat > 1e-9 else np.zeros(2)
    return direction, tilt


def azimuth_counts(feature: CachedFeature, *, max_tilt: float) -> NDArray[np.int64]:
    """(B,) int, how many of the feature's unit normals lie within ``max_tilt`` (rad) of the
    horizontal plane, per azimuth bin of :data:`AZIMUTH_BINS` (bin k starts at 2πk / B)."""
    bins = feature.azimuth_bins[feature.tilt <= max_tilt]
    counts: NDArray[np.int64] = np.bincount(bins, minlength=AZIMUTH_BINS).astype(np.int64)
    return counts


def cut_counts(
    feature: CachedFeature, heights: FloatArray, *, slab: float, max_tilt: float
) -> NDArray[np.int64]:
    """(H, B) int, per height of ``heights`` (H,) m the azimuth histogram of the normals of
    the feature's cut curve there.

    A point is on the cut at height h when it lies within ``slab`` (m) of it and its normal
    within ``max_tilt`` (rad) of the horizontal plane, as the fitting's cut curves take them.
    """
    bins = feature.azimuth_bins
    z = feature.points[:, 2]
    steep = feature.tilt <= max_tilt
    on = (np.abs(z[None, :] - np.asarray(heights, dtype=float)[:, None]) <= slab) & steep
    rows, cols = np.nonzero(on)
    counts = np.zeros((len(heights), AZIMUTH_BINS), dtype=np.int64)
    np.add.at(counts, (rows, bins[cols]), 1)
    return counts


def _opposition_gaps() -> FloatArray:
    """(B, B) rad: the angle between azimuth bin i's direction and the reverse of bin j's."""
    centres = (np.arange(AZIMUTH_BINS) + 0.5) * 2 * math.pi / AZIMUTH_BINS
    gap: FloatArray = np.abs(np.angle(np.exp(1j * (centres[:, None] - centres[None, :] - math.pi))))
    return gap


def opposed_counts(
    thumb: NDArray[np.int64],
    finger: NDArray[np.int64],
    *,
    angle: float,
    minimum: int = MIN_BIN_POINTS,
) -> NDArray[np.bool_]:
    """(...,) bool: whether histograms ``thumb`` and ``finger`` (..., B) hold directions
    within ``angle`` (rad) of each other's reverse, in bins of at least ``minimum``."""
    within = (_opposition_gaps() <= angle + 1e-9).astype(np.int64)
    t = (thumb >= minimum).astype(np.int64)
    f = (finger >= minimum).astype(np.int64)
    out: NDArray[np.bool_] = np.einsum("...i,ij,...j->...", t, within, f) > 0
    return out


def candidate_sets(
    features: Sequence[FeatureLike], *, options: PlanOptions | None = None
) -> tuple[GraspingSet, ...]:
    """Every grasping set of ``features`` whose thumb and finger features are in opposition.

    Order: self-opposing curved features, then two-feature sets, then three-feature sets, each
    by feature id. In a three-feature set finger 1 (+y of the palm, docs/design.md) is the feature
    on the left of the thumb's closure, seen from above the palm.
    """
    opts = options or PlanOptions()
    check_features(features)
    info = {int(f.id): horizontal_normal(f) for f in features}
    centroid = {int(f.id): np.asarray(f.points, dtype=float).mean(axis=0) for f in features}
    counts = {int(f.id): azimuth_counts(cached(f), max_tilt=opts.max_tilt) for f in features}
    usable = [fid for fid, c in counts.items() if np.any(c >= MIN_BIN_POINTS)]
    curved = [int(f.id) for f in features if f.kind in CURVED_KINDS]

    # Every thumb feature against every finger feature at once: (F, F).
    histograms = np.array([counts[fid] for fid in sorted(usable)], dtype=np.int64).reshape(
        len(usable), AZIMUTH_BINS
    )
    opposed = opposed_counts(
        histograms[:, None, :], histograms[None, :, :], angle=opts.opposition_angle
    )
    index = {fid: i for i, fid in enumerate(sorted(usable))}

    sets = [GraspingSet(f, f, f) for f in sorted(curved)]
    pairs = [
        (t, f)
        for t in sorted(usable)
        for f in sorted(usable)
        if t != f and opposed[index[t], index[f]]
    ]
    sets += [GraspingSet(t, f, f) for t, f in pairs]
    for t in sorted(usable):
        partners = sorted(f for tt, f in pairs if tt == t)
        # The palm's +y is z_P x x_P with z_P down and x_P along the thumb's push (−n_thumb).
        push = -info[t][0]
        left = np.array([push[1], -push[0]])
        for i, a in enumerate(partners):
            for b in partners[i + 1 :]:
                ya = float((centroid[a] - centroid[t])[:2] @ left)
                yb = float((centroid[b] - centroid[t])[:2] @ left)
                first, second = (a, b) if ya >= yb else (b, a)
                sets.append(GraspingSet(t, first, second))
    return tuple(sets)


def no_set_reason(features: Sequence[FeatureLike], *, options: PlanOptions | None = None) -> NoSets:
    """Why ``features``, of which :func:`candidate_sets` formed no set, form none: none
    faces sideways (no azimuth bin holds :data:`MIN_BIN_POINTS` normals within ``max_tilt``
    of the horizontal; with the least tilt of any normal), only one does (and it is a plane),
    or no two of those that do are opposed within ``opposition_angle`` (with the nearest
    two and their angle from opposed, rad)."""
    opts = options or PlanOptions()
    ready = [cached(f) for f in features]
    counts = np.array(
        [azimuth_counts(f, max_tilt=opts.max_tilt) for f in ready], dtype=np.int64
    ).reshape(len(ready), AZIMUTH_BINS)
    active = counts >= MIN_BIN_POINTS  # (F, B)
    sideways = np.flatnonzero(active.any(axis=1))
    numbers: dict[str, Number] = {
        "features": len(ready),
        "points": MIN_BIN_POINTS,
        "max_tilt": opts.max_tilt,
        "bin": 2 * math.pi / AZIMUTH_BINS,
    }
    if not len(sideways):
        least = min((float(f.tilt.min()) for f in ready if len(f.tilt)), default=math.pi / 2)
        return NoSets(NoSetKind.NONE_SIDEWAYS, numbers | {"least_tilt": least})
    if len(sideways) == 1:
        return NoSets(NoSetKind.ONE_SIDEWAYS, numbers | {"feature": int(ready[sideways[0]].id)})
    # Per feature and bin, the least angle from opposed to any of the feature's bins; then
    # per pair of features, the least over the first's bins.
    on = active[sideways]
    gap = _opposition_gaps()
    nearest = np.where(on[:, None, :], gap[None], np.inf).min(axis=2)  # (S, B)
    pair = np.where(on[:, None, :], nearest[None, :, :], np.inf).min(axis=2)  # (S, S)
    np.fill_diagonal(pair, np.inf)
    a, b = np.unravel_index(int(np.argmin(pair)), pair.shape)
    return NoSets(
        NoSetKind.NOT_OPPOSED,
        numbers
        | {
            "sideways": len(sideways),
            "angle": opts.opposition_angle,
            "first": int(ready[sideways[a]].id),
            "second": int(ready[sideways[b]].id),
            "least": float(pair[a, b]),
        },
    )
