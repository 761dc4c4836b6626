"""One range view prepared for segmentation: world points, smoothed normals, noise, masks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.errors import SegmentationError
from preshape.segmentation.curvature import (
    Curvature,
    curvature,
    first_derivative_gain,
    hk_types,
    smooth,
)
from preshape.segmentation.noise import (
    MAD_TO_SIGMA,
    MIN_SIGMA,
    DepthNoise,
    depth_noise,
    middles,
    second_differences,
)
from preshape.segmentation.options import SegmentOptions
from preshape.sensing.scan import RangeScan

#: The most smoothing (pixels) the noise of a view can call for.
MAX_SMOOTHING = 6.0


@dataclass(frozen=True, eq=False)
class ViewData:
    """A view ready for region growing, cropped to the window of its surface pixels.

    Attributes:
        scan: the range view.
        window: (rows, columns) slices of the scan's grid that the arrays below cover.
        points: (H, W, 3) float, world points (m); NaN where invalid.
        normals: (H, W, 3) float, smoothed unit normals in the world frame, towards the sensor.
        toward: (H, W, 3) float, unit direction from each point towards the sensor (world).
        surface: (H, W) bool, valid pixels off the table.
        available: (H, W) bool, surface pixels not next to a depth discontinuity: those
            regions grow over.
        curvature: the view's H and K.
        types: (H, W) int, Besl's HK surface types of the available pixels (0 elsewhere).
        noise: the view's noise model along its rays.
        sigma: depth noise standard deviation (m) at the view's median depth.
        ray_sigma: (H, W) float, the depth noise standard deviation (m) of each pixel along
            its ray, at its depth.
        point_sigma: (H, W) float, the noise standard deviation (m) of each point across the
            surface (see ``SegmentOptions.noise_model``).
        spacing: grid spacing on the surface at the view's depth (m).
        pixel_area: (H, W) float, area (m²) of each pixel's footprint on a surface facing the
            sensor (divide by ``|normal . toward|`` for a tilted one).
    """

    scan: RangeScan
    window: tuple[slice, slice]
    points: FloatArray
    normals: FloatArray
    toward: FloatArray
    surface: BoolArray
    available: BoolArray
    curvature: Curvature
    types: IntArray
    noise: DepthNoise
    sigma: float
    ray_sigma: FloatArray
    point_sigma: FloatArray
    spacing: float
    pixel_area: FloatArray


def view_noise(scan: RangeScan, options: SegmentOptions) -> DepthNoise:
    """The noise along the rays of ``scan`` under ``options``' noise model (see
    :func:`~preshape.segmentation.noise.depth_noise`)."""
    return depth_noise(
        scan,
        model=options.noise_model,
        noise_levels=options.noise_levels,
        depth_sigma=options.depth_sigma,
    )


def depth_sigma(scan: RangeScan, options: SegmentOptions) -> float:
    """The depth noise standard deviation (m) of ``scan`` under ``options``' noise model, at
    the view's median depth (see :func:`view_noise`)."""
    return float(view_noise(scan, options).sigma(np.median(scan.depth[scan.valid])))


#: Fewest rows and columns of a view that segmentation takes.
MIN_GRID = 3


def smoothing_for(relative_noise: float, options: SegmentOptions) -> float:
    """Smoothing sigma (pixels): ``options.smoothing``, raised in half pixels (up to
    :data:`MAX_SMOOTHING`) until the noise of the measured normals, ``relative_noise`` (depth
    noise over grid spacing) times the slope filter's noise gain, is within
    ``options.max_normal_noise`` rad. A depth camera whose noise exceeds its pixel spacing
    needs it; the striper does not."""
    sigma = options.smoothing
    while sigma < MAX_SMOOTHING and relative_noise * first_derivative_gain(sigma) > (
        options.max_normal_noise
    ):
        sigma += 0.5
    return sigma


def view_data(scan: RangeScan, options: SegmentOptions) -> ViewData:
    """Points, normals, curvature and masks of one view (orthographic or pinhole grid)."""
    valid = scan.valid
    if not valid.any():
        raise SegmentationError(f"view {scan.view_id} holds no valid depth")
    if min(scan.shape) < MIN_GRID:
        raise SegmentationError(
            f"view {scan.view_id} is a grid of {scan.shape[0]} x {scan.shape[1]} pixels; "
            f"accepted: at least {MIN_GRID} x {MIN_GRID} (a surface needs neighbours all round)"
        )
    h, w = scan.shape
    depth = scan.depth
    noise = view_noise(scan, options)
    median_depth = float(np.median(depth[valid]))
    sigma = float(noise.sigma(median_depth))
    ray_sigma = noise.sigma(np.where(valid, depth, median_depth))
    if scan.intrinsics is None:
        spacing = scan.pixel_size
        pixel_area = np.full((h, w), spacing * spacing)
    else:
        k = scan.intrinsics
        spacing = median_depth / np.sqrt(k.fx * k.fy)
        rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
        cos_ray = 1.0 / np.sqrt(1.0 + ((cols - k.cx) / k.fx) ** 2 + ((rows - k.cy) / k.fy) ** 2)
        pixel_area = np.where(valid, depth, median_depth) ** 2 * cos_ray / (k.fx * k.fy)
    smoothing = smoothing_for(sigma / spacing, options)
    curv = curvature(depth, valid, pixel_size=spacing, smoothing=smoothing, depth_sigma=sigma)

    R = scan.T_world_sensor[:3, :3]
    t = scan.T_world_sensor[:3, 3]
    raw = scan.points_sensor()
    if scan.intrinsics is None:
        # The grid's x and y are exact, also where the depth is missing.
        dz_dc = np.gradient(curv.smoothed, axis=1)
        dz_dr = np.gradient(curv.smoothed, axis=0)
        n_s = np.stack([-dz_dc * spacing, -dz_dr * spacing, np.full((h, w), spacing**2)], axis=-1)
    else:
        smoothed = np.stack(
            [
                smooth(raw[..., 0], valid, sigma=smoothing),
                smooth(raw[..., 1], valid, sigma=smoothing),
                curv.smoothed,
            ],
            axis=-1,
        )
        n_s = np.cross(np.gradient(smoothed, axis=1), np.gradient(smoothed, axis=0))
    if scan.intrinsics is None:
        toward_s = np.broadcast_to(np.array([0.0, 0.0, -1.0]), raw.shape)
    else:
        finite = np.where(np.isfinite(raw), raw, 1.0)
        toward_s = -finite / np.linalg.norm(finite, axis=-1, keepdims=True)
    # Towards the sensor: against the pixel's own ray. A pinhole grid's rays spread from
    # the optical axis, and far off it a steep face can be turned to the camera and still
    # have a normal with a component along the axis, away from the camera.
    n_s *= np.where(np.sum(n_s * toward_s, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    norm = np.linalg.norm(n_s, axis=-1, keepdims=True)
    n_s = n_s / np.where(norm > 0, norm, 1.0)
    toward = toward_s @ R.T
    points = raw @ R.T + t
    normals = n_s @ R.T

    surface = valid & np.all(np.isfinite(normals), axis=-1)
    if options.drop_ground:
        surface &= ~(points[..., 2] < options.ground_sigmas * sigma)
    available = surface & ~_next_to_step(
        np.where(valid, depth, np.inf), floor=options.jump_sigmas * sigma, ratio=options.jump_ratio
    )
    types = hk_types(curv, available, sigmas=options.hk_sigmas)
    point_sigma = _point_sigma(depth, valid, normals, toward, ray_sigma, options)
    # Growing works on the smallest window holding every surface pixel: the table and the
    # empty margin around an object would only slow it down.
    rows_any, cols_any = np.flatnonzero(surface.any(axis=1)), np.flatnonzero(surface.any(axis=0))
    if len(rows_any) == 0:
        window = (slice(0, 0), slice(0, 0))
    else:
        window = (
            slice(int(rows_any[0]), int(rows_any[-1]) + 1),
            slice(int(cols_any[0]), int(cols_any[-1]) + 1),
        )

    # Contiguous copies of the arrays that growing reshapes to flat pixel lists many times
    # over (a reshaped slice would be copied every time).
    def flat(a: FloatArray) -> FloatArray:
        out: FloatArray = np.ascontiguousarray(a[window])
        return out

    return ViewData(
        scan=scan,
        window=window,
        points=flat(points),
        normals=flat(normals),
        toward=flat(toward),
        available=available[window],
        surface=surface[window],
        curvature=Curvature(
            mean=curv.mean[window],
            gaussian=curv.gaussian[window],
            smoothed=curv.smoothed[window],
            sigma_second=curv.sigma_second,
        ),
        types=types[window],
        noise=noise,
        sigma=sigma,
        ray_sigma=flat(ray_sigma),
        point_sigma=flat(point_sigma),
        spacing=spacing,
        pixel_area=pixel_area[window],
    )


def _point_sigma(
    depth: FloatArray,
    valid: BoolArray,
    normals: FloatArray,
    toward: FloatArray,
    ray_sigma: FloatArray,
    options: SegmentOptions,
) -> FloatArray:
    """(H, W) float, each point's noise standard deviation (m) across the surface.

    A sensor's noise lies along the rays and moves a point off the surface by its component
    along the normal: ``ray_sigma * |normal . toward|``. ``"surface"`` noise is the same across
    every surface; it is estimated robustly from the second differences of depth, each scaled
    back across the surface by its pixel's cosine.
    """
    cos = np.abs(np.einsum("...i,...i->...", normals, toward))
    if options.noise_model != "surface":
        out: FloatArray = ray_sigma * cos
        return out
    with np.errstate(invalid="ignore"):
        values = second_differences(depth) * middles(cos)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return ray_sigma.copy()
    across = float(np.median(np.abs(values - np.median(values))) * MAD_TO_SIGMA)
    return np.full(depth.shape, max(across, MIN_SIGMA))


def bounding_box(mask: BoolArray, *, margin: int = 0) -> tuple[int, int, int, int] | None:
    """Rows ``[0]:[1]`` and columns ``[2]:[3]`` of the smallest box around the pixels of
    ``mask`` (H, W), widened by ``margin`` pixels within the grid; None when it has none."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    h, w = mask.shape
    return (
        max(int(rows[0]) - margin, 0),
        min(int(rows[-1]) + 1 + margin, h),
        max(int(cols[0]) - margin, 0),
        min(int(cols[-1]) + 1 + margin, w),
    )


def rms_limit(sigmas: FloatArray, fit_sigmas: float) -> float:
    """Largest RMS residual (m) of a fit to points of noise ``sigmas`` (N,) m."""
    return float(fit_sigmas * np.sqrt(np.mean(sigmas * sigmas)))


def _next_to_step(filled: FloatArray, *, floor: float, ratio: float) -> BoolArray:
    """(H, W) bool, pixels on either side of a depth discontinuity.

    A step between 4-neighbours is a discontinuity when it exceeds ``floor`` and ``ratio``
    times both steps next to it along the same line: a steep surface has large but even
    steps, an occluding edge a lone spike. ``filled`` (H, W) holds inf at invalid pixels.
    """
    out = np.zeros(filled.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        for axis in (0, 1):
            step = np.abs(np.diff(filled, axis=axis))
            step = np.where(np.isfinite(step), step, 0.0)
            pad = [(0, 0), (0, 0)]
            pad[axis] = (1, 1)
            padded = np.pad(step, pad)
            n = step.shape[axis]
            before = np.take(padded, np.arange(0, n), axis=axis)
            after = np.take(padded, np.arange(2, n + 2), axis=axis)
            big = (step > floor) & (step > ratio * np.maximum(before, after))
            if axis == 0:
                out[1:] |= big
                out[:-1] |= big
            else:
                out[:, 1:] |= big
                out[:, :-1] |= big
    return out
