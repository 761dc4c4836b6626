"""Cached features: the arrays the planner keeps per feature, and results that do not depend
on whether a feature comes cached."""

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.hand import Preshape, load_hand
from preshape.planning import PlanOptions, candidate_sets
from preshape.planning.fitting import FitFailure, fit_preshape
from preshape.planning.heights import choose_height, height_range
from preshape.planning.obstacles import obstacles_from
from preshape.planning.preshapes import preshape_table
from preshape.planning.sets import (
    AZIMUTH_BINS,
    CachedFeature,
    azimuth_counts,
    cached,
    cut_counts,
)
from preshape.sensing.scenes import scene_object

PAPER = load_hand("paper")
OPTIONS = PlanOptions()
Exact = Callable[..., list[Any]]


class _Bare:
    """Points and normals as a feature."""

    def __init__(self, points: np.ndarray, normals: np.ndarray) -> None:
        self.id = 3
        self.kind = "plane"
        self.params: dict[str, float] = {}
        self.area = 1e-3
        self.points = points
        self.normals = normals


@settings(deadline=None, derandomize=True, max_examples=25)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 400))
def test_cached_arrays_are_the_direct_formulas(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    points = rng.uniform(0.0, 0.05, size=(n, 3))
    feature = CachedFeature(_Bare(points, normals))
    flat = np.hypot(normals[:, 0], normals[:, 1])
    assert np.array_equal(feature.flat, flat)
    # The tilt out of the horizontal plane: 90 degrees less the angle to the vertical.
    np.testing.assert_allclose(
        feature.tilt, 0.5 * math.pi - np.arccos(np.abs(normals[:, 2])), atol=1e-7
    )
    azimuth = np.degrees(np.arctan2(normals[:, 1], normals[:, 0])) % 360.0
    bins = feature.azimuth_bins
    width = 360.0 / AZIMUTH_BINS
    inside = (azimuth >= bins * width - 1e-9) & (azimuth < (bins + 1) * width + 1e-9)
    assert inside.all()
    z, total = feature.by_height
    assert np.array_equal(z, np.sort(points[:, 2]))
    tilts = np.abs(np.arcsin(normals[:, 2]))
    np.testing.assert_allclose(total[-1], tilts.sum(), rtol=1e-12)
    np.testing.assert_allclose(np.diff(total), tilts[np.argsort(points[:, 2])], atol=1e-12)
    # The histograms through the cached arrays equal those counted point by point.
    steep = np.arccos(np.abs(normals[:, 2])) >= 0.5 * math.pi - 0.8
    heights = np.array([0.01, 0.025, 0.04])
    expected = np.zeros((len(heights), AZIMUTH_BINS), dtype=np.int64)
    for row, h in enumerate(heights):
        for i in np.flatnonzero(steep & (np.abs(points[:, 2] - h) <= 2e-3)):
            expected[row, bins[i]] += 1
    assert np.array_equal(cut_counts(feature, heights, slab=2e-3, max_tilt=0.8), expected)
    counts = azimuth_counts(feature, max_tilt=0.8)
    assert np.array_equal(counts, np.bincount(bins[steep], minlength=AZIMUTH_BINS))
    assert counts.sum() == np.count_nonzero(steep)


def test_a_cached_feature_reads_its_feature_and_is_cached_once() -> None:
    bare = _Bare(np.zeros((2, 3)), np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    feature = cached(bare)
    assert cached(feature) is feature
    assert (feature.id, feature.kind, feature.area) == (3, "plane", 1e-3)
    assert feature.flat is feature.flat  # computed once


@pytest.mark.parametrize("task", [Preshape.LATERAL, Preshape.MANIPULATION])
def test_sets_heights_and_fits_are_the_same_for_cached_features(
    exact: Exact, task: Preshape
) -> None:
    features = exact(scene_object("cuboid"))
    ready = [CachedFeature(f) for f in features]
    sets = candidate_sets(features)
    assert sets
    assert candidate_sets(ready) == sets
    table = preshape_table(PAPER, task, grid=41)
    scene = obstacles_from(features, voxel=OPTIONS.voxel)
    raw_by_id = {f.id: f for f in features}
    ready_by_id = {f.id: f for f in ready}
    for gset in sets:
        members = [raw_by_id[i] for i in dict.fromkeys(gset.ids)]
        low, high = height_range(members, PAPER, options=OPTIONS)
        assert height_range([cached(f) for f in members], PAPER, options=OPTIONS) == (low, high)
        assert choose_height(members, 0, low, high, options=OPTIONS) == choose_height(
            [cached(f) for f in members], 0, low, high, options=OPTIONS
        )
        fits = [
            fit_preshape(gset, by_id, table, scene, options=OPTIONS)
            for by_id in (raw_by_id, ready_by_id)
        ]
        assert type(fits[0]) is type(fits[1])
        if isinstance(fits[0], FitFailure):
            assert fits[0].why == fits[1].why
            assert np.array_equal(fits[0].height, fits[1].height, equal_nan=True)
            continue
        for name in ("height", "radial_offset", "abduction"):
            assert getattr(fits[0], name) == getattr(fits[1], name)
        for name in ("T_world_palm", "joints", "projected", "contacts", "angles"):
            assert np.array_equal(getattr(fits[0], name), getattr(fits[1], name))


def test_the_hands_derived_arrays_are_kept_and_read_only() -> None:
    hand = load_hand("paper")
    assert hand.link_lengths is hand.link_lengths
    for array in (hand.lower, hand.upper, hand.link_lengths, hand.link_radii, hand.tip_radii):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    pivots, arms, directions = np.moveaxis(hand.digit_geometry, 1, 0)
    for digit, pivot, arm, direction in zip(hand.digits, pivots, arms, directions, strict=True):
        assert np.array_equal(pivot, digit.pivot)
        np.testing.assert_allclose(pivot + arm, digit.base, atol=1e-15)
        assert np.array_equal(direction, digit.direction)
