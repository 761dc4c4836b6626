"""Region growing's claims and seed cores against whole-grid computations."""

import numpy as np
import pytest
from scipy import ndimage

from preshape.segmentation import SegmentOptions
from preshape.segmentation.growing import Grower, seed_core, touching_in_boxes
from preshape.segmentation.models import Plane, fit_plane
from preshape.segmentation.view import view_data
from preshape.sensing.objects import cuboid
from preshape.sensing.striper import scan_object

_FOUR = ndimage.generate_binary_structure(2, 1)


def _claim_whole_grid(
    grower: Grower, surface: Plane, region: np.ndarray, free: np.ndarray
) -> np.ndarray:
    """The claim worked out over every free pixel of the grid at once."""
    view, options = grower.view, grower.options
    idx = np.flatnonzero(free)
    ok, _ = grower.inliers(surface, idx, view.points.reshape(-1, 3)[idx])
    idx = idx[ok]
    pts = view.points.reshape(-1, 3)[idx]
    measured = view.normals.reshape(-1, 3)[idx]
    agree = np.abs(np.einsum("ij,ij->i", surface.normals_at(pts), measured))
    fits = np.zeros(free.size, dtype=bool)
    fits[idx[agree > np.cos(options.normal_tolerance)]] = True
    lab, _ = ndimage.label(fits.reshape(free.shape), structure=_FOUR)
    keep = np.unique(lab[region & (lab > 0)])
    return np.isin(lab, keep) & (lab > 0)


@pytest.mark.parametrize("seed_side", [1, 3, 12])
def test_a_claim_from_a_small_seed_reaches_as_far_as_the_whole_grid_one(seed_side: int) -> None:
    options = SegmentOptions()
    box = cuboid((0.07, 0.05, 0.03))
    up = next(s.id for s in box.surfaces if s.params["normal"][2] > 0.5)
    view = view_data(scan_object(box, noise=1.0).views[0], options)
    grower = Grower(view, options)
    assert view.scan.labels is not None
    top = view.scan.labels[view.window] == up
    assert top.sum() > 1000
    r, c = (int(np.median(a)) for a in np.nonzero(top))
    seed = np.zeros_like(top)
    seed[r : r + seed_side, c : c + seed_side] = True
    plane = fit_plane(view.points[top])
    assert isinstance(plane, Plane)
    free = view.available
    claimed = grower.claim(plane, seed, free)
    np.testing.assert_array_equal(claimed, _claim_whole_grid(grower, plane, seed, free))
    # Far wider than the first box around the seed: the box was widened.
    rows = np.flatnonzero(claimed.any(axis=1))
    assert rows[-1] - rows[0] > seed_side + 2 * 8 + 10


def test_the_core_is_found_as_over_the_whole_grid() -> None:
    rng = np.random.default_rng(5)
    for _ in range(40):
        region = ndimage.binary_opening(rng.random((30, 40)) < 0.7)
        if rng.random() < 0.5:
            region[:, :3] = True  # touching the grid's edge
        depth = ndimage.distance_transform_edt(region)
        r, c = np.unravel_index(int(np.argmax(depth)), region.shape)
        rows, cols = np.ogrid[:30, :40]
        expected = region & ((rows - r) ** 2 + (cols - c) ** 2 <= 4.0**2)
        np.testing.assert_array_equal(seed_core(region, radius=4.0), expected)


def test_components_found_in_widening_boxes_equal_the_whole_grid_ones() -> None:
    rng = np.random.default_rng(11)
    for _ in range(30):
        candidates = rng.random((60, 80)) < rng.uniform(0.45, 0.7)
        region = np.zeros_like(candidates)
        r, c = rng.integers(0, 60), rng.integers(0, 80)
        region[r, c] = candidates[r, c] = True
        lab, _ = ndimage.label(candidates, structure=_FOUR)
        expected = lab == lab[r, c]
        found = touching_in_boxes(region, lambda b, m=candidates: m[b[0] : b[1], b[2] : b[3]])
        np.testing.assert_array_equal(found, expected)
