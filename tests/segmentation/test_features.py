"""The features stage's grid shortcuts against the plain nearest-point formulations."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from preshape.arrays import BoolArray, FloatArray
from preshape.segmentation import SegmentOptions
from preshape.segmentation.features import (
    fingertip_opening,
    overlapping,
    pixels,
    region_boundary,
)
from preshape.segmentation.view import ViewData, view_data
from preshape.sensing.objects import sphere
from preshape.sensing.scan import Intrinsics
from preshape.sensing.striper import scan_object

_FOUR = ndimage.generate_binary_structure(2, 1)


def plain_opening(points: FloatArray, mask: BoolArray, radius: float) -> BoolArray:
    """The opening with two KD trees over every pixel of the region."""
    boundary = mask & ~ndimage.binary_erosion(mask, structure=_FOUR, border_value=0)
    inside = points[mask]
    dist, _ = cKDTree(points[boundary]).query(inside, distance_upper_bound=radius)
    core = ~np.isfinite(dist)
    out = np.zeros_like(mask)
    if not core.any():
        return out
    near, _ = cKDTree(inside[core]).query(inside[~core], distance_upper_bound=radius)
    covered = core.copy()
    covered[~core] = np.isfinite(near)
    out[mask] = covered
    return out


def grid_points(
    rng: np.random.Generator, shape: tuple[int, int], spacing: float, *, flat: bool
) -> FloatArray:
    """(H, W, 3) world points of an orthographic view at a random pose: a tilted, bumpy
    surface, or (``flat``) one facing the sensor at a single depth."""
    h, w = shape
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    if flat:
        depth = np.full(shape, 0.4)
    else:
        slope = rng.uniform(-2.0, 2.0, size=2)
        bump = ndimage.gaussian_filter(rng.normal(size=shape), 4.0) * 20 * spacing
        depth = 0.4 + spacing * (slope[0] * cols + slope[1] * rows) + bump
    sensor = np.stack([0.01 + cols * spacing, -0.02 + rows * spacing, depth], axis=-1)
    R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
    out: FloatArray = sensor @ R.T + rng.uniform(-0.5, 0.5, size=3)
    return out


def blob_mask(rng: np.random.Generator, shape: tuple[int, int], smoothing: float) -> BoolArray:
    """(H, W) bool, random regions: fragments, holes and thin parts."""
    field = ndimage.gaussian_filter(rng.normal(size=shape), smoothing)
    out: BoolArray = field > np.quantile(field, rng.uniform(0.3, 0.7))
    return out


@pytest.mark.parametrize("seed", range(12))
def test_the_opening_equals_the_plain_one_on_random_regions(seed: int) -> None:
    rng = np.random.default_rng(seed)
    spacing = 1e-3
    shape = (int(rng.integers(20, 60)), int(rng.integers(20, 60)))
    points = grid_points(rng, shape, spacing, flat=seed % 3 == 0)
    mask = blob_mask(rng, shape, smoothing=float(rng.uniform(1.5, 5.0)))
    # Whole multiples of the spacing put pairs of a flat view at the radius itself.
    radius = float(rng.choice([2, 3, 5, 7.5])) * spacing
    expected = plain_opening(points, mask, radius)
    assert np.array_equal(fingertip_opening(points, mask, radius=radius), expected)
    found = fingertip_opening(points, mask, radius=radius, spacing=spacing)
    assert np.array_equal(found, expected)
    assert not (found & ~mask).any()


def test_the_opening_of_a_disk_keeps_it_and_cuts_a_thin_strip() -> None:
    rng = np.random.default_rng(5)
    spacing = 1e-3
    points = grid_points(rng, (41, 41), spacing, flat=True)
    rows, cols = np.mgrid[0:41, 0:41]
    disk = (rows - 20) ** 2 + (cols - 20) ** 2 <= 15**2
    strip = np.zeros((41, 41), dtype=bool)
    strip[5:9, 2:39] = True
    # A fingertip of 4 mm fits in the 31 mm disk and covers all of it but the rim: a rim
    # pixel is 4 mm or more from the core, whose pixels are at least 4 mm from the rim. The
    # 4 mm wide strip has no core.
    disk_opened = fingertip_opening(points, disk, radius=4e-3, spacing=spacing)
    inner = (rows - 20) ** 2 + (cols - 20) ** 2 <= 13.5**2
    assert not (inner & ~disk_opened).any()
    assert not (disk_opened & ~(disk & ~region_boundary(disk))).any()
    assert not fingertip_opening(points, strip, radius=4e-3, spacing=spacing).any()
    assert not fingertip_opening(points, np.zeros_like(disk), radius=4e-3, spacing=spacing).any()


@cache
def sphere_views() -> tuple[ViewData, ViewData]:
    scans = scan_object(sphere(0.03), noise=1.0, seed=2)
    first, second = (view_data(s, SegmentOptions()) for s in scans.views)
    return first, second


def plain_overlap(points: FloatArray, regions_points: FloatArray, radius: float) -> BoolArray:
    d, _ = cKDTree(regions_points).query(points)
    out: BoolArray = d <= radius
    return out


@pytest.mark.parametrize("pixels_radius", [0.5, 1.5, 3.0])
def test_the_overlap_of_two_views_equals_the_nearest_point_one(pixels_radius: float) -> None:
    first, second = sphere_views()
    radius = pixels_radius * second.spacing
    points = pixels(second.points, second.surface)
    regions = {0: first}
    found = overlapping(points, [(0, first.surface)], regions, radius=radius)
    expected = plain_overlap(points, pixels(first.points, first.surface), radius)
    assert np.array_equal(found, expected)
    # Both views see the sphere's top, neither its sides the other one sees.
    assert 0.1 < found.mean() < 0.9


def test_points_at_the_radius_itself_are_settled_as_by_the_query() -> None:
    first, _ = sphere_views()
    radius = 1.5 * first.spacing
    region = first.surface & blob_mask(np.random.default_rng(3), first.surface.shape, 3.0)
    # Shifted along the grid's rows by the radius: every distance is the radius or more.
    along_rows = first.scan.T_world_sensor[:3, 0]
    points = pixels(first.points, region) + radius * along_rows
    expected = plain_overlap(points, pixels(first.points, region), radius)
    assert np.array_equal(overlapping(points, [(0, region)], {0: first}, radius=radius), expected)


def test_a_pinhole_view_is_left_to_the_nearest_point_query() -> None:
    first, second = sphere_views()
    pinhole = replace(first, scan=replace(first.scan, intrinsics=Intrinsics(500, 500, 50, 50)))
    radius = 1.5 * second.spacing
    points = pixels(second.points, second.surface)
    found = overlapping(points, [(0, first.surface)], {0: pinhole}, radius=radius)
    expected = plain_overlap(points, pixels(first.points, first.surface), radius)
    assert np.array_equal(found, expected)


@pytest.mark.parametrize("shape", [(1, 7), (2, 2), (9, 13)])
def test_the_boundary_and_the_pixels_match_boolean_morphology_and_indexing(
    shape: tuple[int, int],
) -> None:
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    mask = rng.random(shape) < 0.7
    eroded = ndimage.binary_erosion(mask, structure=_FOUR, border_value=0)
    assert np.array_equal(region_boundary(mask), mask & ~eroded)
    values = rng.normal(size=(*shape, 3))
    assert np.array_equal(pixels(values, mask), values[mask])
    assert np.array_equal(pixels(values[..., 0].copy(), mask), values[..., 0][mask])
