"""Smoothing, derivatives, mean and Gaussian curvature, and Besl's HK surface types.

A view's depth grid is read as the height ``h = -depth`` above a plane perpendicular to the
sensor's rays, so that a surface bulging towards the sensor (a sphere seen from outside) is a
*peak*: ``H < 0, K > 0`` (Besl & Jain's convention). The zero thresholds of H and K follow
from the depth noise: the smoothing and difference filters' white-noise gains turn a depth
standard deviation into a standard deviation of the second derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from preshape.arrays import BoolArray, FloatArray, IntArray

#: Besl's surface types, coded 1..8 (0: no type, an invalid pixel).
SURFACE_TYPES: dict[int, str] = {
    1: "peak",
    2: "ridge",
    3: "saddle ridge",
    4: "flat",
    5: "minimal",
    6: "pit",
    7: "valley",
    8: "saddle valley",
}

#: The code of the flat type.
FLAT = 4

_FIRST = np.array([-0.5, 0.0, 0.5])
_SECOND = np.array([1.0, -2.0, 1.0])


@dataclass(frozen=True, eq=False)
class Curvature:
    """Curvature of one view's depth grid.

    Attributes:
        mean: (H, W) float, mean curvature H (1/m); negative where convex towards the sensor.
        gaussian: (H, W) float, Gaussian curvature K (1/m²).
        smoothed: (H, W) float, smoothed depth (m); NaN where no valid pixel is near.
        sigma_second: standard deviation of a second derivative of depth due to noise (1/m).
    """

    mean: FloatArray
    gaussian: FloatArray
    smoothed: FloatArray
    sigma_second: float


def smooth(values: FloatArray, valid: BoolArray, *, sigma: float) -> FloatArray:
    """Gaussian smoothing of ``values`` (H, W) that ignores invalid pixels.

    Normalised convolution: the smoothed values over the smoothed mask, so that holes and the
    grid's edge do not pull the result towards zero. ``sigma`` in pixels; NaN where no valid
    pixel lies within the kernel. Within the kernel's reach (3 sigma) of a hole a sloped surface
    is bent slightly, as the window's weight shifts away from the hole.
    """
    filled = np.where(valid, values, 0.0)
    num = ndimage.gaussian_filter(filled, sigma, mode="constant", truncate=3.0)
    den = ndimage.gaussian_filter(valid.astype(np.float64), sigma, mode="constant", truncate=3.0)
    out: FloatArray = np.where(den > 1e-3, num / np.where(den > 1e-3, den, 1.0), np.nan)
    return out


def _derivatives(z: FloatArray, spacing: float) -> tuple[FloatArray, ...]:
    """First and second central differences of ``z`` (H, W) along columns (x) and rows (y)."""

    def d(arr: FloatArray, kernel: FloatArray, axis: int) -> FloatArray:
        out: FloatArray = ndimage.correlate1d(arr, kernel, axis=axis, mode="nearest")
        return out

    zx = d(z, _FIRST, 1) / spacing
    zy = d(z, _FIRST, 0) / spacing
    zxx = d(z, _SECOND, 1) / spacing**2
    zyy = d(z, _SECOND, 0) / spacing**2
    zxy = d(d(z, _FIRST, 1), _FIRST, 0) / spacing**2
    return zx, zy, zxx, zyy, zxy


def _gain(sigma: float, difference: FloatArray) -> float:
    # The smoothing kernel is separable, g(row) g(column), and the difference acts along the
    # columns: the 2-D kernel's L2 norm is the product of the two 1-D kernels' norms.
    half = int(np.ceil(3.0 * sigma)) + 2
    delta = np.zeros(2 * half + 1)
    delta[half] = 1.0
    g = ndimage.gaussian_filter1d(delta, sigma, mode="constant", truncate=3.0)
    dg = ndimage.correlate1d(g, difference, mode="constant")
    return float(np.sqrt(np.sum(g**2) * np.sum(dg**2)))


def second_derivative_gain(sigma: float) -> float:
    """White-noise gain of Gaussian smoothing (``sigma`` pixels) then a second difference.

    The standard deviation of the filtered output per unit standard deviation of independent
    input noise: the L2 norm of the combined kernel, on a unit pixel grid.
    """
    return _gain(sigma, _SECOND)


def first_derivative_gain(sigma: float) -> float:
    """White-noise gain of Gaussian smoothing (``sigma`` pixels) then a central difference."""
    return _gain(sigma, _FIRST)


def curvature(
    depth: FloatArray,
    valid: BoolArray,
    *,
    pixel_size: float,
    smoothing: float,
    depth_sigma: float,
) -> Curvature:
    """Mean and Gaussian curvature of a depth grid.

    Args:
        depth: (H, W) float, depth along the sensor's rays (m).
        valid: (H, W) bool, pixels with a measured depth.
        pixel_size: grid spacing (m).
        smoothing: Gaussian smoothing sigma (pixels) applied before differencing.
        depth_sigma: standard deviation of the depth noise (m), for :attr:`Curvature.sigma_second`.
    """
    z = smooth(depth, valid, sigma=smoothing)
    h = -np.where(np.isfinite(z), z, 0.0)
    hx, hy, hxx, hyy, hxy = _derivatives(h, pixel_size)
    g = 1.0 + hx * hx + hy * hy
    mean = ((1.0 + hy * hy) * hxx - 2.0 * hx * hy * hxy + (1.0 + hx * hx) * hyy) / (2.0 * g**1.5)
    gaussian = (hxx * hyy - hxy * hxy) / (g * g)
    sigma_second = depth_sigma * second_derivative_gain(smoothing) / pixel_size**2
    return Curvature(mean=mean, gaussian=gaussian, smoothed=z, sigma_second=sigma_second)


def surface_types(
    mean: FloatArray, gaussian: FloatArray, *, h_zero: float, k_zero: FloatArray | float
) -> IntArray:
    """Besl's eight HK sign types, coded as in :data:`SURFACE_TYPES`.

    Args:
        mean: (H, W) float, mean curvature (1/m), negative for peaks.
        gaussian: (H, W) float, Gaussian curvature (1/m²).
        h_zero: |H| below this is zero (1/m).
        k_zero: |K| below this is zero (1/m²); a scalar or a per-pixel (H, W) array.
    Returns:
        (H, W) int, 1..8; H = 0 with K > 0 (impossible on a smooth surface) counts as flat.
    """
    hs = np.where(mean < -h_zero, 0, np.where(mean > h_zero, 2, 1))
    ks = np.where(gaussian > k_zero, 0, np.where(gaussian < -k_zero, 2, 1))
    # Rows: K > 0, K = 0, K < 0; columns: H < 0, H = 0, H > 0.
    table = np.array([[1, 4, 6], [2, 4, 7], [3, 5, 8]])
    out: IntArray = table[ks, hs].astype(np.int64)
    return out


def hk_types(curv: Curvature, valid: BoolArray, *, sigmas: float) -> IntArray:
    """HK types of a view with zero thresholds ``sigmas`` noise standard deviations wide.

    The zero band of H is ``sigmas * s / sqrt(2)``, with ``s`` the noise of a second
    derivative; that of K, whose noise grows with the other principal curvature, is
    ``sigmas * s * (2 |H| + sigmas * s)`` per pixel. Invalid pixels get type 0.
    """
    s = sigmas * curv.sigma_second
    k_zero = s * (2.0 * np.abs(curv.mean) + s)
    types = surface_types(curv.mean, curv.gaussian, h_zero=s / np.sqrt(2.0), k_zero=k_zero)
    out: IntArray = np.where(valid, types, 0)
    return out
