"""Surface features in the world frame; the fingertip erosion/dilation that keeps graspable ones.

A merged group of patches is refitted as one surface (the lowest-order model within the RMS
limit, so that the final kind is the classification: plane, sphere, cylinder, else general
quadric). Its graspable part is the opening of each view's region by the disk of a soft
fingertip's contact patch (a fraction of the tip's radius), measured in 3-D on the surface: the
points at least that radius from the region's boundary (erosion), and every point within it of
those (dilation). Regions too small or too fragmented for it have no such points and are not
graspable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.segmentation.growing import Patch
from preshape.segmentation.models import ORDER, FitFailure, Kind, Surface, fit, rms
from preshape.segmentation.view import ViewData, bounding_box, rms_limit

_MAX_FIT_POINTS = 2000
# A pixel seen nearly edge-on would claim an unbounded area; cap the foreshortening.
_MIN_COS = 0.1
# Points of a later view within this many grid spacings of an earlier view's are counted once.
_OVERLAP_PIXELS = 1.5
# Slack (m) on the grid's distance bounds, far above the rounding of world points.
_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class Feature:
    """A surface feature in the world frame.

    Attributes:
        id: the feature's id, also its value in the label images.
        kind: "plane", "sphere", "cylinder" or "quadric".
        params: plane ``normal`` (3,) outward, ``offset`` (``normal . x = offset``) and
            ``point`` (3,); sphere ``centre`` (3,) and ``radius``; cylinder ``point`` (3,) on
            the axis, unit ``axis`` (3,) and ``radius``; quadric ``coefficients`` (10,),
            ``centre`` (3,) and ``scale`` (see :class:`~preshape.segmentation.models.Quadric`).
            Metres.
        points: (N, 3) float, member points (m).
        normals: (N, 3) float, unit outward normals of the fitted surface at the points.
        view_ids: (N,) int, the view each point came from.
        boundary: (M, 3) float, points on the region's boundary in its views (m).
        area: surface area (m²), counting the views' overlap once.
        residual: RMS distance of the points to the fitted surface (m).
        inferred: True for a surface no view saw, inferred from what they did
            (:mod:`preshape.segmentation.sides`).
    """

    id: int
    kind: Kind
    params: dict[str, FloatArray | float]
    points: FloatArray
    normals: FloatArray
    view_ids: IntArray
    boundary: FloatArray
    area: float
    residual: float
    inferred: bool = False

    @property
    def centroid(self) -> FloatArray:
        """(3,) float, mean of the points (m)."""
        c: FloatArray = self.points.mean(axis=0)
        return c

    @property
    def normal(self) -> FloatArray:
        """(3,) float, unit mean outward normal."""
        n = self.normals.mean(axis=0)
        out: FloatArray = n / max(float(np.linalg.norm(n)), 1e-12)
        return out


@dataclass(frozen=True, eq=False)
class Group:
    """A surface found in one or more views: its patches' masks per view and its model."""

    masks: dict[int, BoolArray]
    surface: Surface


def region_boundary(mask: BoolArray) -> BoolArray:
    """(H, W) bool, the pixels of ``mask`` (H, W) with a 4-neighbour outside it or the grid."""
    # The 4-neighbour erosion by shifted slices: a fraction of binary_erosion's time.
    inner = np.zeros_like(mask)
    inner[1:-1, 1:-1] = (
        mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    )
    out: BoolArray = mask & ~inner
    return out


def pixels(values: FloatArray, mask: BoolArray) -> FloatArray:
    """``values[mask]`` for ``values`` (H, W, ...) and ``mask`` (H, W): the mask's pixels in
    row-major order, gathered by index, several times faster than by the boolean mask (for a
    C-contiguous ``values``; another is copied first)."""
    out: FloatArray = np.take(
        values.reshape(mask.size, *values.shape[2:]), np.flatnonzero(mask), axis=0
    )
    return out


def refit_group(patches: list[Patch], views: dict[int, ViewData], *, fit_sigmas: float) -> Group:
    """One model for the union of ``patches``: the lowest order within the RMS limit."""
    masks: dict[int, BoolArray] = {}
    for p in patches:
        masks[p.view_id] = masks.get(p.view_id, np.zeros_like(p.mask)) | p.mask
    pts = np.concatenate([pixels(views[v].points, m) for v, m in masks.items()])
    nrm = np.concatenate([pixels(views[v].normals, m) for v, m in masks.items()])
    step = -(-len(pts) // _MAX_FIT_POINTS)
    sample, sample_n = pts[::step], nrm[::step]
    sig = np.concatenate([pixels(views[v].point_sigma, m) for v, m in masks.items()])
    limit = rms_limit(sig, fit_sigmas)
    best: tuple[Surface, float] | None = None
    largest = max(patches, key=lambda p: int(p.mask.sum()))
    highest = max(ORDER.index(p.surface.kind) for p in patches)
    for kind in ORDER[: highest + 1]:
        surface = fit(kind, sample, sample_n, initial=largest.surface)
        if isinstance(surface, FitFailure):
            continue
        residual = rms(surface, sample)
        if best is None or residual < best[1]:
            best = (surface, residual)
        if residual <= limit:
            break
    # The grown models themselves always fit; failing all else keep the largest patch's.
    return Group(masks=masks, surface=best[0] if best else largest.surface)


def fingertip_opening(
    points: FloatArray, mask: BoolArray, *, radius: float, spacing: float | None = None
) -> BoolArray:
    """Opening of the region ``mask`` (H, W) of a view by a disk of ``radius`` (m) in 3-D.

    A pixel is core (eroded) when no boundary point is within ``radius`` of its point, and
    covered when it is core or a core point is within ``radius`` of it.

    Args:
        points: (H, W, 3) float, the view's world points (m).
        mask: (H, W) bool, the region.
        radius: the fingertip's radius (m).
        spacing: the grid spacing (m) of an orthographic view, or None. Two points of such a
            view are then at least ``spacing`` times their pixels' distance apart in 3-D (their
            depths only add to it), so only the pixels near the region's edge, and the core
            pixels near the non-core ones, take part in the nearest-point queries. A pinhole
            view's grid gives no such bound: pass None and every pixel takes part.
    Returns:
        (H, W) bool, the region's pixels that a fingertip disk lying inside it can cover.
    """
    out = np.zeros_like(mask)
    bounds = bounding_box(mask)
    if bounds is None:
        return out
    box = (slice(bounds[0], bounds[1]), slice(bounds[2], bounds[3]))
    region, pts = mask[box], np.ascontiguousarray(points[box])
    # Erosion: the pixels with a boundary point within the radius are not core.
    edge = _within(pts, region, region_boundary(region), radius=radius, spacing=spacing)
    core = region & ~edge
    if not core.any():
        return out
    # Dilation: a non-core pixel is covered when a core point is within the radius.
    out[box] = core | _within(pts, edge, core, radius=radius, spacing=spacing)
    return out


def _within(
    points: FloatArray,
    which: BoolArray,
    targets: BoolArray,
    *,
    radius: float,
    spacing: float | None,
) -> BoolArray:
    """(H, W) bool, the ``which`` pixels whose point has a point of the ``targets`` pixels
    nearer than ``radius`` (m); ``points`` (H, W, 3) and ``spacing`` as for
    :func:`fingertip_opening`."""
    out = np.zeros_like(which)
    unsure = which
    if spacing is not None:
        # On the grid: the 3-D distance to the nearest target pixel of the grid bounds the
        # nearest one from above, the grid distance times the spacing from below. Only
        # the pixels between the bounds, or within the slack of the radius, are queried.
        grid, (rows, cols) = ndimage.distance_transform_edt(~targets, return_indices=True)
        band = which & (grid * spacing < radius + _SLACK)
        nearest = pixels(rows, band) * which.shape[1] + pixels(cols, band)
        diff = np.take(points.reshape(-1, 3), nearest, axis=0) - pixels(points, band)
        out[band] = np.sqrt(np.einsum("ij,ij->i", diff, diff)) < radius - _SLACK
        unsure = band & ~out
        if not unsure.any():
            return out
        # Only targets within the radius on the grid can be within it in 3-D.
        reach = int(np.ceil((radius + _SLACK) / spacing))
        targets = targets & ndimage.maximum_filter(unsure, size=2 * reach + 1)
    if targets.any():
        dist, _ = cKDTree(pixels(points, targets)).query(
            pixels(points, unsure), distance_upper_bound=radius
        )
        out[unsure] = np.isfinite(dist)
    return out


def oriented_normals(
    surface: Surface, points: FloatArray, toward: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The surface's unit normals (N, 3) at ``points`` (N, 3), towards the sensor, and the
    cosines (N,) between them and ``toward`` (N, 3), the unit directions to the sensor."""
    n = surface.normals_at(points)
    sign = np.sign(np.einsum("ij,ij->i", n, toward))
    out: FloatArray = n * np.where(sign == 0, 1.0, sign)[:, None]
    cos: FloatArray = np.abs(np.einsum("ij,ij->i", out, toward))
    return out, cos


def overlapping(
    points: FloatArray,
    regions: list[tuple[int, BoolArray]],
    views: dict[int, ViewData],
    *,
    radius: float,
) -> BoolArray:
    """(N,) bool, the ``points`` (N, 3) within ``radius`` (m) of a point of ``regions``.

    Args:
        points: (N, 3) float, world points (m).
        regions: (view id, (H, W) bool mask) pairs, regions of ``views``.
        radius: the distance (m); a point at exactly that distance overlaps.
    """
    # Settled on each orthographic view's grid; distances within the slack of the radius,
    # and pinhole views, are left to a nearest-point query.
    near = np.zeros(len(points), dtype=bool)
    unsure = np.zeros(len(points), dtype=bool)
    for v, mask in regions:
        if views[v].scan.intrinsics is not None:
            unsure[:] = True
            break
        view_near, view_unsure = _grid_overlap(points, views[v], mask, radius=radius)
        near |= view_near
        unsure |= view_unsure
    unsure &= ~near
    if unsure.any():
        regions_points = np.concatenate([pixels(views[v].points, m) for v, m in regions])
        d, _ = cKDTree(regions_points).query(points[unsure])
        near[unsure] = d <= radius
    return near


def _grid_overlap(
    points: FloatArray, view: ViewData, mask: BoolArray, *, radius: float
) -> tuple[BoolArray, BoolArray]:
    """(N,) bool twice: the ``points`` (N, 3) surely within ``radius`` (m) of a pixel of
    ``mask`` in the orthographic ``view``, and those within the slack of the radius.

    Only the pixels around a point's projection onto the grid can be within the radius: the
    3-D distance is never shorter than the projected one (see :func:`fingertip_opening`).
    """
    R, t = view.scan.T_world_sensor[:3, :3], view.scan.T_world_sensor[:3, 3]
    # In the sensor frame pixel (r, c) is at origin + spacing * (c, r) and at its depth.
    sensor = (points - t) @ R
    start = view.scan.origin + view.spacing * np.array([view.window[1].start, view.window[0].start])
    grid = (sensor[:, :2] - start) / view.spacing
    steps = np.arange(int(np.floor(2 * radius / view.spacing)) + 2)
    # The mask's depths, infinite off it and on a margin that out-of-grid pixels clip to.
    pad = len(steps)
    depth = np.pad(
        np.where(mask, view.scan.depth[view.window], np.inf), pad, constant_values=np.inf
    )

    def closest(which: IntArray, first: IntArray, steps: IntArray) -> FloatArray:
        """Distances (m) from the points ``which`` to the nearest pixel of the mask in the
        square of ``steps`` from pixel ``first`` (column, row) on."""
        cols = np.clip(first[:, 0, None] + steps + pad, 0, depth.shape[1] - 1)
        rows = np.clip(first[:, 1, None] + steps + pad, 0, depth.shape[0] - 1)
        g = grid[which]
        across = ((g[:, 0, None] - (cols - pad)) * view.spacing) ** 2
        along = ((g[:, 1, None] - (rows - pad)) * view.spacing) ** 2
        dz = depth[rows[:, :, None], cols[:, None, :]] - sensor[which, 2, None, None]
        out: FloatArray = np.sqrt(
            (along[:, :, None] + across[:, None, :] + dz * dz).min(axis=(1, 2))
        )
        return out

    # Most points overlap at the pixel they fall on; the others search the square.
    every = np.arange(len(points))
    near = closest(every, np.rint(grid).astype(np.int64), steps[:1]) < radius - _SLACK
    rest = every[~near]
    d = closest(rest, np.floor(grid[rest] - radius / view.spacing).astype(np.int64), steps)
    near[rest] = d < radius - _SLACK
    unsure = np.zeros_like(near)
    unsure[rest] = np.abs(d - radius) <= _SLACK
    return near, unsure


def build_feature(
    feature_id: int, group: Group, views: dict[int, ViewData], masks: dict[int, BoolArray]
) -> Feature:
    """The feature of ``group`` restricted to ``masks`` (view id -> (H, W) bool)."""
    points, normals, view_ids, boundary = [], [], [], []
    area = 0.0
    counted: list[tuple[int, BoolArray]] = []
    for v, mask in masks.items():
        if not mask.any():
            continue
        view = views[v]
        p = pixels(view.points, mask)
        n, cos = oriented_normals(group.surface, p, pixels(view.toward, mask))
        pixel_area = pixels(view.pixel_area, mask) / np.maximum(cos, _MIN_COS)
        if counted:
            pixel_area = pixel_area[
                ~overlapping(p, counted, views, radius=_OVERLAP_PIXELS * view.spacing)
            ]
        area += float(pixel_area.sum())
        counted.append((v, mask))
        points.append(p)
        normals.append(n)
        view_ids.append(np.full(len(p), v, dtype=np.int64))
        boundary.append(pixels(view.points, region_boundary(mask)))
    pts = np.concatenate(points)
    nrm = np.concatenate(normals)
    params = dict(group.surface.params())
    if group.surface.kind == "plane":
        # Report the plane with its outward normal.
        sign = 1.0 if float(nrm.mean(axis=0) @ params["normal"]) >= 0 else -1.0
        params["normal"] = sign * np.asarray(params["normal"])
        params["offset"] = sign * float(params["offset"])
    return Feature(
        id=feature_id,
        kind=group.surface.kind,
        params=params,
        points=pts,
        normals=nrm,
        view_ids=np.concatenate(view_ids),
        boundary=np.concatenate(boundary),
        area=area,
        residual=rms(group.surface, pts),
    )
