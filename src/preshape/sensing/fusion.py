"""Fusion of range views into one world point cloud with outward normals and view ids."""

from __future__ import annotations

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import SensingError
from preshape.sensing.grouping import first_per_cube
from preshape.sensing.normals import DEFAULT_MAX_SLOPE, pixel_normals
from preshape.sensing.scan import PointCloud, ScanSet

#: World height (m) at or below which range points are the table's.
TABLE_HEIGHT = 1e-3


def fuse(
    scanset: ScanSet,
    *,
    window: int = 5,
    max_slope: float = DEFAULT_MAX_SLOPE,
    min_height: float | None = None,
    voxel: float | None = None,
) -> PointCloud:
    """The valid pixels of every view as one world :class:`PointCloud`.

    Points keep their view id, their (row, column) in that view and, when every view has
    them, their true labels. ``window`` and ``max_slope`` are passed to
    :func:`~preshape.sensing.normals.pixel_normals`, which fits each normal over the full
    grid. ``min_height`` (m), when given, drops points at or below that world z, for example
    ``1e-3`` to remove the table. ``voxel`` (m), when given, keeps only the first point (in
    view, then row-major pixel order) in each cube ``floor(p / voxel)`` of the world grid, and
    estimates normals for those alone.
    """
    if voxel is not None and not (np.isfinite(voxel) and voxel > 0):
        raise SensingError(f"voxel must be a positive number of metres or None, got {voxel!r}")
    points, view_ids, pixels = [], [], []
    grids: dict[int, FloatArray] = {}
    for view in scanset.views:
        grid = grids[view.view_id] = view.points_world()
        keep = view.valid
        if min_height is not None:
            keep = keep & (grid[..., 2] > min_height)
        rows, cols = np.nonzero(keep)
        points.append(grid[rows, cols])
        view_ids.append(np.full(len(rows), view.view_id, dtype=np.int64))
        pixels.append(np.column_stack([rows, cols]).astype(np.int64))
    p, v, px = np.concatenate(points), np.concatenate(view_ids), np.concatenate(pixels)
    if voxel is not None and len(p):
        first = first_per_cube(p, voxel)
        p, v, px = p[first], v[first], px[first]
    normals = np.empty_like(p)
    labels = np.empty(len(p), dtype=np.int64)
    for view in scanset.views:
        mine = np.flatnonzero(v == view.view_id)
        rows, cols = px[mine].T
        normals[mine] = pixel_normals(
            view, rows, cols, window=window, max_slope=max_slope, points=grids[view.view_id]
        )
        if view.labels is not None:
            labels[mine] = view.labels[rows, cols]
    labelled = all(view.labels is not None for view in scanset.views)
    return PointCloud(
        points=p, normals=normals, view_ids=v, labels=labels if labelled else None, pixels=px
    )
