"""The sides a view cannot see, inferred from an object's silhouette on the table.

A camera over a table sees the tops of the objects on it; where the top's edge falls to the
table, the object's side goes down out of sight. :func:`infer_sides` puts a vertical wall
there: below the silhouette's outline, from the lowest point seen over each cell of the
outline down to just above the table, facing out of the footprint. Where a view saw the side,
its points reach down and nothing is inferred. The wall comes in pieces, one per run of the
outline facing one way (within :data:`SECTORS` of the compass), so that a hand's digits find
opposite sides as they find opposite faces. The wall's points are marked ``inferred``: the
object may be undercut or flare below its rim, which no view shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage

from preshape.arrays import FloatArray
from preshape.errors import SegmentationError

#: Side of the footprint's cells (m): about the pixel spacing of a depth camera at 0.7 m.
CELL = 2e-3
#: Height (m) above the table where an inferred side ends: clear of the table's own points.
LOW = 3e-3
#: Vertical spacing (m) of the inferred points.
STEP = 2e-3
#: How many ways an outline may face (sectors of the compass, centred on x, y, -x, -y, ...).
SECTORS = 8


@dataclass(frozen=True, eq=False)
class InferredSide:
    """An object's unseen side: ``points`` (M, 3) m in the world (table z = 0), unit outward
    horizontal ``normals`` (M, 3), and its ``area`` (m²)."""

    points: FloatArray
    normals: FloatArray
    area: float


def infer_sides(
    points: ArrayLike,
    *,
    seen: ArrayLike | None = None,
    cell: float = CELL,
    low: float = LOW,
    step: float = STEP,
) -> list[InferredSide]:
    """The unseen side of the object whose seen ``points`` (N, 3) m stand on the table z = 0,
    in pieces: each a run of outline cells (8-connected) facing into one of :data:`SECTORS`.

    The footprint is the ``cell`` (m) squares its points fall in, closed over gaps of a cell
    and with its holes filled; its outline is the footprint's cells that touch a cell outside,
    each facing away from the footprint (the gradient of the smoothed footprint). Under each
    outline cell the side is inferred from ``low`` (m) up to the lowest of the ``seen``
    points (M, 3) m over that cell or its neighbours, one point every ``step`` (m), on the
    outline's outer edge. ``seen`` defaults to ``points``; give the points of the surfaces a
    view saw (its features) so that what no surface holds, mixed pixels falling from an edge
    to the table, does not count as a side seen.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) < 3 or not np.all(np.isfinite(p)):
        raise SegmentationError(f"sides: expected 3 or more finite points, got {len(p)}")
    if not (cell > 0 and low >= 0 and step > 0):
        raise SegmentationError(
            f"sides: expected cell and step > 0 and low >= 0 (m), got {cell}, {step}, {low}"
        )
    origin = p[:, :2].min(axis=0) - 3 * cell
    ij = np.floor((p[:, :2] - origin) / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 4)
    occupied = np.zeros(shape, dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    footprint = ndimage.binary_fill_holes(ndimage.binary_closing(occupied, iterations=1))
    outline = footprint & ~ndimage.binary_erosion(footprint)
    # The lowest point seen over each cell, spread to the cells around it that saw none.
    lowest = np.full(shape, np.inf)
    surface = p if seen is None else np.asarray(seen, dtype=float).reshape(-1, 3)
    at = np.floor((surface[:, :2] - origin) / cell).astype(np.int64)
    inside = np.all((at >= 0) & (at < shape), axis=1)
    np.minimum.at(lowest, (at[inside, 0], at[inside, 1]), surface[inside, 2])
    # A cell of the footprint no surface was seen over reaches from its top down.
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), p[:, 2])
    lowest = np.where(np.isfinite(lowest), lowest, np.where(occupied, top, np.inf))
    lowest = ndimage.grey_erosion(lowest, size=3)
    smooth = ndimage.gaussian_filter(footprint.astype(float), 1.0)
    gx, gy = np.gradient(smooth)
    rows, cols = np.nonzero(outline & np.isfinite(lowest))
    out = -np.stack([gx[rows, cols], gy[rows, cols]], axis=1)
    length = np.linalg.norm(out, axis=1)
    facing = length > 1e-9
    rows, cols, out = rows[facing], cols[facing], out[facing] / length[facing, None]
    counts = np.maximum(np.floor((lowest[rows, cols] - low) / step).astype(np.int64), 0)
    which = np.repeat(np.arange(len(rows)), counts)
    level = np.arange(len(which)) - np.repeat(np.cumsum(counts) - counts, counts)
    centre = origin + (np.stack([rows, cols], axis=1) + 0.5) * cell
    xy = centre[which] + 0.5 * cell * out[which]
    z = low + step * level
    side_points = np.column_stack([xy, z])
    normals = np.column_stack([out[which], np.zeros(len(which))])
    # Each outline cell's piece: its sector, then its run of cells in that sector.
    width = 2 * np.pi / SECTORS
    sector = np.round(np.arctan2(out[:, 1], out[:, 0]) / width).astype(np.int64) % SECTORS
    piece = np.zeros(len(rows), dtype=np.int64)
    pieces = 0
    for s in range(SECTORS):
        mine = sector == s
        grid = np.zeros(shape, dtype=bool)
        grid[rows[mine], cols[mine]] = True
        runs, count = ndimage.label(grid, structure=np.ones((3, 3)))
        piece[mine] = pieces + runs[rows[mine], cols[mine]] - 1
        pieces += count
    of_point = piece[which]
    return [
        InferredSide(side_points[k], normals[k], float(np.count_nonzero(k)) * cell * step)
        for k in (of_point == i for i in range(pieces))
        if k.any()
    ]
