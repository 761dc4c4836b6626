"""The sides a view cannot see: walls inferred under a silhouette's outline, facing out."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import SegmentationError
from preshape.segmentation.sides import CELL, LOW, STEP, infer_sides


def _top(size: tuple[float, float], height: float, *, spacing: float = 1e-3) -> np.ndarray:
    """The top face of a box of footprint ``size`` (m) centred at the origin, ``height`` up."""
    x = np.arange(-size[0] / 2, size[0] / 2 + 1e-9, spacing)
    y = np.arange(-size[1] / 2, size[1] / 2 + 1e-9, spacing)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, height)])


def test_a_box_seen_from_above_gets_four_walls_down_to_the_table() -> None:
    sides = infer_sides(_top((0.06, 0.04), 0.03))
    points = np.concatenate([s.points for s in sides])
    normals = np.concatenate([s.normals for s in sides])
    assert np.allclose(normals[:, 2], 0.0)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert points[:, 2].min() == pytest.approx(LOW)
    assert points[:, 2].max() <= 0.03
    assert points[:, 2].max() >= 0.03 - 2 * STEP  # up to the rim, within a step
    # Each wall stands at its face, within a cell, facing out of the box.
    for axis, half in ((0, 0.03), (1, 0.02)):
        for sign in (1.0, -1.0):
            facing = normals[:, axis] * sign > 0.9
            assert facing.sum() > 50
            assert np.abs(points[facing, axis] - sign * half).max() <= 1.5 * CELL
    # The four faces are four pieces, opposite pairs facing opposite ways.
    main = [s for s in sides if len(s.points) > 100]
    directions = sorted(tuple(np.round(s.normals.mean(axis=0)[:2]).astype(int)) for s in main)
    assert directions == [(-1, 0), (0, -1), (0, 1), (1, 0)]
    # Their area is the box's sides' to within a cell of the perimeter.
    area = sum(s.area for s in sides)
    assert area == pytest.approx(2 * (0.06 + 0.04) * (0.03 - LOW), rel=0.15)


def test_a_side_the_view_saw_is_not_inferred() -> None:
    top = _top((0.06, 0.04), 0.03)
    z = np.arange(0.0, 0.03, 1e-3)
    y = np.arange(-0.02, 0.02 + 1e-9, 1e-3)
    gy, gz = np.meshgrid(y, z, indexing="ij")
    face = np.column_stack([np.full(gy.size, 0.03), gy.ravel(), gz.ravel()])  # the +x face
    sides = infer_sides(np.concatenate([top, face]))
    normals = np.concatenate([s.normals for s in sides])
    assert not np.any(normals[:, 0] > 0.9)  # nothing under the +x edge: it was seen
    assert np.sum(normals[:, 0] < -0.9) > 50  # the -x face still is inferred


def test_points_of_no_surface_do_not_count_as_a_side_seen() -> None:
    """Mixed pixels falling from the +x edge to the table: points of the object, but of no
    surface seen; the side behind them is inferred all the same."""
    top = _top((0.06, 0.04), 0.03)
    z = np.arange(0.0, 0.03, 1e-3)
    y = np.arange(-0.02, 0.02 + 1e-9, 1e-3)
    gy, gz = np.meshgrid(y, z, indexing="ij")
    veil = np.column_stack([np.full(gy.size, 0.03), gy.ravel(), gz.ravel()])
    sides = infer_sides(np.concatenate([top, veil]), seen=top)
    normals = np.concatenate([s.normals for s in sides])
    assert np.sum(normals[:, 0] > 0.9) > 50


@settings(max_examples=20, deadline=None)
@given(st.floats(0.0, 2 * np.pi), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))
def test_the_walls_move_with_the_object(turn: float, dx: float, dy: float) -> None:
    top = _top((0.05, 0.03), 0.02)
    c, s = np.cos(turn), np.sin(turn)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = top @ R.T + [dx, dy, 0.0]
    points = np.concatenate([p.points for p in infer_sides(moved)])
    normals = np.concatenate([p.normals for p in infer_sides(moved)])
    local = (points - [dx, dy, 0.0]) @ R  # back in the box's frame
    # Every inferred point lies on the box's outline, to within the cells' rounding.
    outside = np.maximum(np.abs(local[:, 0]) - 0.025, np.abs(local[:, 1]) - 0.015)
    assert np.abs(outside).max() <= 2 * CELL
    # And faces out: away from the box's centre.
    assert np.all(np.einsum("ij,ij->i", normals[:, :2], local[:, :2] @ R[:2, :2].T) > 0)


def test_too_few_points_are_refused() -> None:
    with pytest.raises(SegmentationError, match="expected 3 or more finite points, got 2"):
        infer_sides(np.zeros((2, 3)))
    with pytest.raises(SegmentationError, match="cell and step > 0"):
        infer_sides(_top((0.02, 0.02), 0.01), cell=0.0)
