"""Outward surface normals of range data.

Organised data (:func:`grid_normals` over a whole view, :func:`pixel_normals` at given
pixels): at each pixel, the plane through the valid neighbours in a ``window`` x ``window``
patch (principal axis of least spread, in closed form), skipping
neighbours across a depth jump steeper than ``max_slope`` so that an object's edge does not
blend with the table behind it; each normal is turned to the sensor side: against the view
direction of an orthographic sensor, towards the centre of a pinhole camera.

Unorganised points (:func:`estimate_normals`): the same plane fit over each point's ``k``
nearest neighbours (a KD-tree), turned towards a viewpoint when one is known, else up (+z),
with near-horizontal normals turned away from the cloud's vertical centre line.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.errors import SensingError
from preshape.sensing.scan import RangeScan

#: Default steepest depth change between neighbours of one surface: tan(80 degrees) per pixel.
DEFAULT_MAX_SLOPE = float(np.tan(np.radians(80.0)))


def grid_normals(
    view: RangeScan, *, window: int = 5, max_slope: float = DEFAULT_MAX_SLOPE
) -> FloatArray:
    """(H, W, 3) float: unit world normals of ``view`` pointing to the sensor side, NaN where
    the pixel is invalid. See :func:`pixel_normals` for ``window`` and ``max_slope``."""
    rows, cols = np.nonzero(view.valid)
    normals = np.full((*view.shape, 3), np.nan)
    normals[rows, cols] = pixel_normals(view, rows, cols, window=window, max_slope=max_slope)
    return normals


def pixel_normals(
    view: RangeScan,
    rows: IntArray,
    cols: IntArray,
    *,
    window: int = 5,
    max_slope: float = DEFAULT_MAX_SLOPE,
    points: FloatArray | None = None,
) -> FloatArray:
    """(N, 3) float: unit world normals, towards the sensor side, at the valid pixels
    (``rows``, ``cols``) (N,) int of ``view``. The work grows with N, not with the grid.

    Args:
        window: odd side (pixels) of the neighbourhood a plane is fitted to, at least 3.
        max_slope: neighbours whose depth differs from the centre's by more than
            ``max_slope`` times their distance in the grid (in metres at that depth) are
            taken to be on another surface.
        points: (H, W, 3) float, ``view.points_world()`` when the caller has it already.

    A pixel with fewer than three non-collinear neighbours gets the direction to the sensor.
    """
    if window < 3 or window % 2 == 0:
        raise SensingError(f"window must be an odd number of pixels, at least 3, got {window}")
    if not max_slope > 0:
        raise SensingError(f"max_slope must be positive, got {max_slope}")
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    depth = view.depth
    centre_depth = depth[rows, cols]
    if not np.all(np.isfinite(centre_depth)):
        raise SensingError("pixel_normals takes valid pixels only; some given are invalid")
    grid = view.points_world() if points is None else points
    centre = grid[rows, cols]
    r = window // 2
    # Each pixel's window is a gather at fixed offsets into the padded, flattened grid.
    width = view.shape[1] + 2 * r
    di, dj = np.mgrid[-r : r + 1, -r : r + 1].reshape(2, -1)
    index = ((rows + r) * width + cols + r)[:, None] + (di * width + dj)[None, :]
    padded_depth = np.pad(depth, r, constant_values=np.nan).ravel()
    if view.intrinsics is None:
        footprint = np.full(len(rows), view.pixel_size)
    else:
        footprint = centre_depth * 2.0 / (view.intrinsics.fx + view.intrinsics.fy)
    reach = max_slope * footprint[:, None] * np.maximum(np.abs(di), np.abs(dj))[None, :]
    # Invalid neighbours have NaN depth, which fails the test.
    with np.errstate(invalid="ignore"):
        same = np.abs(np.take(padded_depth, index) - centre_depth[:, None]) <= reach
    count = np.count_nonzero(same, axis=1)
    # (N, K) offsets from the centre of the neighbours on its surface, per coordinate.
    near = [
        np.where(same, np.take(np.pad(grid[..., a], r).ravel(), index) - centre[:, a, None], 0.0)
        for a in range(3)
    ]
    n = np.maximum(count, 1.0)
    mean = [u.sum(axis=1) / n for u in near]
    moments = [
        np.einsum("nk,nk->n", near[a], near[b]) / n - mean[a] * mean[b]
        for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    ]
    fitted, planar = least_spread_axes(*moments)
    towards = _towards_sensor(view, centre)
    normals = np.where((planar & (count >= 3))[:, None], fitted, towards)
    flip = np.einsum("ij,ij->i", normals, towards) < 0
    normals[flip] *= -1
    out: FloatArray = normals
    return out


def _towards_sensor(view: RangeScan, points: FloatArray) -> FloatArray:
    """(N, 3) unit directions from each of ``points`` (N, 3) m to the sensor."""
    R, t = view.T_world_sensor[:3, :3], view.T_world_sensor[:3, 3]
    if view.intrinsics is None:
        return np.broadcast_to(-R[:, 2], points.shape).copy()
    to_camera = t - points
    out: FloatArray = to_camera / np.linalg.norm(to_camera, axis=-1, keepdims=True)
    return out


def least_spread_axes(
    xx: FloatArray, xy: FloatArray, xz: FloatArray, yy: FloatArray, yz: FloatArray, zz: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """(N, 3) unit axes of least spread of the symmetric covariances with entries ``xx`` ..
    ``zz`` (N,) each, and (N,) bool, whether each is well defined (the two larger spreads
    are not both near zero).

    In closed form, several times faster than a batched ``eigh`` of 3 x 3 matrices: the
    smallest eigenvalue by the trigonometric solution of the characteristic cubic, the axis
    as the longest cross product of two rows of ``cov - lambda_min I``.
    """
    m = (xx + yy + zz) / 3.0
    a, b, c = xx - m, yy - m, zz - m
    p = np.sqrt((a * a + b * b + c * c + 2.0 * (xy * xy + xz * xz + yz * yz)) / 6.0)
    half_det = (a * (b * c - yz * yz) - xy * (xy * c - yz * xz) + xz * (xy * yz - b * xz)) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(p > 0, half_det / p**3, 0.0)
    phi = np.arccos(np.clip(ratio, -1.0, 1.0)) / 3.0
    largest = m + 2.0 * p * np.cos(phi)
    smallest = m + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    middle = 3.0 * m - largest - smallest
    r0 = np.stack([xx - smallest, xy, xz])
    r1 = np.stack([xy, yy - smallest, yz])
    r2 = np.stack([xz, yz, zz - smallest])
    crosses = np.stack([_cross(r0, r1), _cross(r0, r2), _cross(r1, r2)])  # (3 pairs, 3, N)
    lengths = np.einsum("cin,cin->cn", crosses, crosses)
    best = np.argmax(lengths, axis=0)
    every = np.arange(len(m))
    axes = crosses[best, :, every]
    length = np.sqrt(lengths[best, every])
    planar: BoolArray = (middle > 1e-6 * largest) & (length > 0)
    out: FloatArray = axes / np.where(length > 0, length, 1.0)[:, None]
    return out, planar


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    """(3, N) cross products of the columns of ``u`` and ``v`` (3, N)."""
    return np.stack(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def _viewpoint(viewpoint: ArrayLike) -> FloatArray:
    """A viewpoint given by the caller as 3 finite coordinates (m)."""
    try:
        point = np.asarray(viewpoint, dtype=np.float64)
    except (TypeError, ValueError):
        point = np.empty(0)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise SensingError(f"viewpoint must be 3 finite coordinates (m), got {viewpoint!r}")
    return point


def estimate_normals(
    points: ArrayLike, *, k: int = 16, viewpoint: ArrayLike | None = None
) -> FloatArray:
    """(N, 3) float unit normals of ``points`` (N, 3) m by PCA over ``k`` nearest neighbours.

    Normals point towards ``viewpoint`` (3,) m when given; otherwise up (+z), except those
    within 10 degrees of horizontal, which point away from the vertical line through the
    cloud's centroid. Points whose neighbours are collinear get +z.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise SensingError(f"normals need at least 3 points of shape (N, 3), got {p.shape}")
    if k < 3:
        raise SensingError(f"k must be at least 3 neighbours, got {k}")
    _, index = cKDTree(p).query(p, k=min(k, len(p)))
    near = p[index] - p[index].mean(axis=1, keepdims=True)
    x, y, z = np.moveaxis(near, -1, 0)
    pairs = ((x, x), (x, y), (x, z), (y, y), (y, z), (z, z))
    fitted, planar = least_spread_axes(
        *(np.einsum("nk,nk->n", u, v) / near.shape[1] for u, v in pairs)
    )
    normals = np.where(planar[:, None], fitted, (0.0, 0.0, 1.0))
    if viewpoint is not None:
        towards = _viewpoint(viewpoint) - p
    else:
        outward = p - p.mean(axis=0)
        outward[:, 2] = 0.0
        steep = np.abs(normals[:, 2]) < np.sin(np.radians(10.0))
        towards = np.where(steep[:, None], outward, (0.0, 0.0, 1.0))
    flip = np.einsum("ij,ij->i", normals, towards) < 0
    normals[flip] *= -1
    out: FloatArray = normals
    return out
