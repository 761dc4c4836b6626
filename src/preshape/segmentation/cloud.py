"""Unorganised point clouds resampled onto virtual orthographic range views.

A point cloud from a range sensor is 2.5-D per view: each of its views is seen from one side.
For every view id, the points are projected along the view's mean inward normal (the direction
it was seen from; the table's points left out) onto a grid whose spacing is the view's typical
nearest-neighbour distance (found with a k-d tree), keeping the point nearest the virtual
sensor in each cell, its depth moved to the cell's centre along its tangent plane. The grid
pipeline then segments these views; their noise is estimated from the data.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray, IntArray
from preshape.errors import SegmentationError
from preshape.sensing.fusion import TABLE_HEIGHT
from preshape.sensing.scan import (
    PointCloud,
    RangeScan,
    ScanSet,
    grid_shape,
)

# Tangent planes steeper than this normal component along the ray are clamped.
_MIN_NZ = 0.2
# Cells this many nearest-neighbour distances wide leave few holes in an even sampling.
_CELL = 1.5


def _frame(direction: FloatArray) -> FloatArray:
    """(3, 3) rotation whose third column is the unit ``direction``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, direction)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(direction, x), direction])


def _fill_pinholes(depth: FloatArray) -> FloatArray:
    """``depth`` (H, W) with each empty cell between two filled ones (above and below, or left
    and right) set to their mean: resampling a regular scan grid at another spacing leaves rows
    of single-cell holes, which would cut surfaces apart."""
    padded = np.pad(depth, 1, constant_values=np.nan)
    out = depth.copy()
    for a, b in (
        (padded[:-2, 1:-1], padded[2:, 1:-1]),
        (padded[1:-1, :-2], padded[1:-1, 2:]),
    ):
        hole = np.isnan(out) & np.isfinite(a) & np.isfinite(b)
        out[hole] = (a[hole] + b[hole]) / 2
    return out


def cloud_views(cloud: PointCloud, *, spacing: float | None = None) -> ScanSet:
    """Virtual orthographic views of ``cloud``, one per view id, in id order.

    Args:
        cloud: world points with outward normals and view ids.
        spacing: grid spacing (m); default 1.5 times the median nearest-neighbour distance
            within each view.
    """
    if len(cloud) < 10:
        raise SegmentationError(f"a point cloud needs at least 10 points, got {len(cloud)}")
    if spacing is not None and not spacing > 0:
        raise SegmentationError(f"the grid spacing must be positive, got {spacing}")
    views = []
    for i, vid in enumerate(np.unique(cloud.view_ids)):
        keep = cloud.view_ids == vid
        pts = cloud.points[keep]
        cell_size = spacing
        if cell_size is None:
            dist, _ = cKDTree(pts).query(pts, k=2)
            cell_size = _CELL * float(np.median(dist[:, 1]))
        # The table, when scanned, would tilt the direction towards straight down.
        off_table = pts[:, 2] > TABLE_HEIGHT
        normals = cloud.normals[keep][off_table] if off_table.sum() >= 10 else cloud.normals[keep]
        mean = -normals.mean(axis=0)
        norm = float(np.linalg.norm(mean))
        # Normals that cancel out give no viewing direction: look down.
        ray = mean / norm if norm > 0.3 else np.array([0.0, 0.0, -1.0])
        R = _frame(ray)
        local = (pts - pts.mean(axis=0)) @ R
        if not 0 < cell_size < np.inf:
            raise SegmentationError(
                f"the points of view {vid} lie on each other (median nearest-neighbour "
                "distance 0): give a grid spacing"
            )
        origin_s = local.min(axis=0)
        h, w = grid_shape(
            local[:, :2].max(axis=0) - origin_s[:2],
            cell_size,
            what=f"view {vid} of the point cloud",
            error=SegmentationError,
            hint=": give a larger grid spacing",
        )
        cols = np.floor((local[:, 0] - origin_s[0]) / cell_size).astype(np.int64)
        rows = np.floor((local[:, 1] - origin_s[1]) / cell_size).astype(np.int64)
        cell = rows * w + cols
        # Nearest the virtual sensor first, then the first point of each cell.
        order = np.lexsort((local[:, 2], cell))
        first = order[np.unique(cell[order], return_index=True)[1]]
        # Move each kept point's depth to its cell's centre along its tangent plane, so that
        # the grid does not add the slope times the point's offset in the cell as noise.
        n_s = cloud.normals[keep][first] @ R
        nz = np.where(np.abs(n_s[:, 2]) < _MIN_NZ, -_MIN_NZ, n_s[:, 2])
        dx = origin_s[0] + (cols[first] + 0.5) * cell_size - local[first, 0]
        dy = origin_s[1] + (rows[first] + 0.5) * cell_size - local[first, 1]
        z = local[first, 2] - (n_s[:, 0] * dx + n_s[:, 1] * dy) / nz
        depth = np.full(h * w, np.nan)
        depth[cell[first]] = z - origin_s[2] + cell_size
        depth = _fill_pinholes(depth.reshape(h, w)).ravel()
        T = np.eye(4)
        T[:3, :3] = R
        # Sensor origin: the grid's corner, one cell in front of the nearest point.
        T[:3, 3] = pts.mean(axis=0) + R @ np.array([0.0, 0.0, origin_s[2] - cell_size])
        labels: IntArray | None = None
        if cloud.labels is not None:
            flat_labels = np.full(h * w, -1, dtype=np.int64)
            flat_labels[cell[first]] = cloud.labels[keep][first]
            labels = flat_labels.reshape(h, w)
        views.append(
            RangeScan(
                depth=depth.reshape(h, w),
                T_world_sensor=T,
                pixel_size=cell_size,
                view_id=i,
                origin=np.array([origin_s[0] + cell_size / 2, origin_s[1] + cell_size / 2]),
                labels=labels,
            )
        )
    return ScanSet(views=tuple(views), source="point cloud")
