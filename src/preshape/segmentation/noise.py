"""The depth noise of a range view: sensor presets and estimates from the data.

A view's noise along its rays is ``sigma(z) = sqrt((scale * z**power)² + step² / 12)``: Gaussian
noise that grows as ``z**power`` with the depth ``z`` (m), plus the quantisation of depths to
levels ``step`` (m) apart. The laser striper's depths are quantised to levels of its depth range
and its noise is counted in levels (``power`` 0); a structured-light camera triangulates from
a disparity, so its error grows with depth squared (``power`` 2); a time-of-flight camera's
barely grows with depth over a tabletop's range (``power`` 0). See :data:`PRESETS` for the
numbers and where they come from, and docs/algorithm.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage

from preshape.arrays import BoolArray, FloatArray
from preshape.errors import SegmentationError
from preshape.sensing.scan import RangeScan

#: The noise models of :class:`~preshape.segmentation.options.SegmentOptions`.
NoiseModel = Literal["auto", "laser", "structured-light", "time-of-flight", "surface"]
NOISE_MODELS: tuple[NoiseModel, ...] = (
    "auto",
    "laser",
    "structured-light",
    "time-of-flight",
    "surface",
)

#: A data estimate of the depth noise this many times the modelled one replaces it.
NOISIER = 1.5

#: The least depth noise (m) a view is given: no sensor measures more finely.
MIN_SIGMA = 1e-6

#: Median absolute deviation of second differences (kernel 1, -2, 1) to the standard deviation
#: of the white noise they come from (their variance is 6 sigma²).
MAD_TO_SIGMA = 1.4826 / np.sqrt(6.0)
# Neighbouring depths this far apart (m) or more are too small to be a quantisation step
# (float32 depths of a metre are exact to 0.06 µm), or too large (a depth discontinuity).
_MIN_STEP, _MAX_STEP = 2e-5, 1e-2
# Steps are histogrammed in bins this wide (m) to find the most common one.
_STEP_BIN = 1e-5
# A depth on a level lies within this fraction of a step of it.
_ON_LEVEL = 0.01
# Depths are quantised when at least this fraction of them lie on levels beyond the fraction
# that falls there by chance (2 * _ON_LEVEL).
_MIN_ON_LEVELS = 0.02
# Histogram peaks tried as the quantisation step.
_CANDIDATES = 5
# Fewest pixels a step or an estimate is taken from.
_MIN_PIXELS = 100
# Second differences beyond this many RMS values are edges and creases, not noise; the
# clipping is repeated until it settles.
_CLIP = 4.0
_CLIP_ROUNDS = 20


@dataclass(frozen=True)
class Preset:
    """A sensor family's Gaussian depth noise ``scale * z**power`` (m at depth ``z`` m)."""

    power: int
    scale: float


#: The presets of the depth cameras (the laser's noise is counted in its depth levels, see
#: ``SegmentOptions.noise_levels``).
#:
#: - ``structured-light``: 1.5e-3 z² (1.5 mm at 1 m, 0.7 mm at 0.7 m). Kinect v1 / PrimeSense:
#:   the random error grows with depth squared, to about 4 cm at 5 m (Khoshelham and Oude
#:   Elberink 2012, Sensors 12(2):1437: 1.6e-3 z²); Nguyen, Izadi and Lovell (3DIMPVT 2012)
#:   fit 1.2 mm + 1.9e-3 (z - 0.4)², 1.9 mm at 1 m.
#: - ``time-of-flight``: 1.5 mm at any depth. Kinect v2: the axial noise is a few millimetres
#:   at most and grows far less with depth than a structured-light camera's (Fankhauser et
#:   al. 2015, ICAR; Rauscher, Dube and Zell 2014; Corti et al. 2016, RAS: from 1.5 mm).
PRESETS: dict[str, Preset] = {
    "structured-light": Preset(power=2, scale=1.5e-3),
    "time-of-flight": Preset(power=0, scale=1.5e-3),
}


@dataclass(frozen=True)
class DepthNoise:
    """A view's noise along its rays, ``sigma(z) = sqrt((scale * z**power)² + step²/12)``.

    Attributes:
        model: the model it follows: ``"laser"``, ``"structured-light"``,
            ``"time-of-flight"`` or ``"surface"``.
        scale: the Gaussian noise's coefficient (m at 1 m depth).
        power: how the Gaussian noise grows with depth.
        step: the depth quantisation step (m); 0 for unquantised depths.
        estimated: whether ``scale`` was measured on the data rather than preset.
    """

    model: str
    scale: float
    power: int
    step: float
    estimated: bool

    def sigma(self, depth: FloatArray | float) -> FloatArray:
        """The noise standard deviation (m) at ``depth`` (any shape, m)."""
        z = np.asarray(depth, dtype=np.float64)
        gaussian = self.scale * z**self.power
        out: FloatArray = np.maximum(np.sqrt(gaussian**2 + self.step**2 / 12.0), MIN_SIGMA)
        return out


def resolved_model(scan: RangeScan, model: NoiseModel) -> str:
    """``model``, or for ``"auto"`` the one the view's sensor calls for: ``"laser"`` for an
    orthographic grid (the striper's), ``"structured-light"`` for a pinhole depth image."""
    if model != "auto":
        return model
    return "laser" if scan.intrinsics is None else "structured-light"


def depth_noise(
    scan: RangeScan,
    *,
    model: NoiseModel = "auto",
    noise_levels: float = 1.0,
    depth_sigma: float | None = None,
) -> DepthNoise:
    """The noise along the rays of ``scan`` under ``model`` (see
    :class:`~preshape.segmentation.options.SegmentOptions` for the options).

    - ``depth_sigma`` (m), when given, is the noise at every depth.
    - ``"laser"`` and ``"surface"``: the quantisation model ``depth_step * sqrt(1/12 +
      noise_levels²)``, unless a robust estimate from the data (the median absolute deviation
      of the second differences of depth) is more than :data:`NOISIER` times larger, or the
      depths are not quantised: then the estimate. So a sensor noisier than assumed still
      gets thresholds that fit it, while the estimate's own small bias (it reads quantised
      data some 15 % high) does not loosen those of one as assumed.
    - ``"auto"`` on a pinhole view: structured light, its ``scale`` measured on the data by
      :func:`estimate_scale` (the preset's when too few pixels tell).
    - ``"structured-light"``, ``"time-of-flight"``: the preset of :data:`PRESETS`, unless the
      data's estimate is more than :data:`NOISIER` times larger.

    The quantisation step is the scan's ``depth_step`` (a 16-bit PNG's unit) or, for float
    depths, the one :func:`quantisation_step` finds.
    """
    name = resolved_model(scan, model)
    if depth_sigma is not None:
        return DepthNoise(name, depth_sigma, 0, 0.0, estimated=False)
    if name in ("laser", "surface"):
        return _level_noise(scan, name, noise_levels)
    preset = PRESETS[name]
    step = scan.depth_step or quantisation_step(scan.depth)
    measured = estimate_scale(scan.depth, scan.valid, power=preset.power, step=step)
    if model == "auto" and measured is not None:
        return DepthNoise(name, measured, preset.power, step, estimated=True)
    if measured is not None and measured > NOISIER * preset.scale:
        return DepthNoise(name, measured, preset.power, step, estimated=True)
    return DepthNoise(name, preset.scale, preset.power, step, estimated=False)


def _level_noise(scan: RangeScan, name: str, noise_levels: float) -> DepthNoise:
    """The laser striper's noise: ``noise_levels`` quantisation levels, or the data's estimate
    when that is clearly larger (see :func:`depth_noise`)."""
    diffs = second_differences(scan.depth)
    diffs = diffs[np.isfinite(diffs)]
    step = scan.depth_step
    modelled = DepthNoise(name, step * noise_levels, 0, step, estimated=False)
    if len(diffs) == 0:
        if step > 0:
            return modelled
        raise SegmentationError(
            f"view {scan.view_id} is too small to estimate its depth noise; pass depth_sigma"
        )
    estimate = float(np.median(np.abs(diffs - np.median(diffs))) * MAD_TO_SIGMA)
    if step > 0 and estimate <= NOISIER * float(modelled.sigma(1.0)):
        return modelled
    return DepthNoise(name, max(estimate, MIN_SIGMA), 0, 0.0, estimated=True)


def second_differences(values: FloatArray) -> FloatArray:
    """The second differences (kernel 1, -2, 1) of ``values`` (H, W) along its rows, then
    along its columns, flat: ``H (W - 2) + (H - 2) W`` values (NaN where one is missing)."""
    v = values
    with np.errstate(invalid="ignore"):
        rows = v[:, :-2] - 2 * v[:, 1:-1] + v[:, 2:]
        cols = v[:-2] - 2 * v[1:-1] + v[2:]
    return np.concatenate([rows.ravel(), cols.ravel()])


def middles(values: FloatArray) -> FloatArray:
    """The middle values (H, W) of the triples of :func:`second_differences`, in its order."""
    return np.concatenate([values[:, 1:-1].ravel(), values[1:-1].ravel()])


def quantisation_step(depth: FloatArray) -> float:
    """The step (m) between the levels that the depths (H, W) of a float image lie on, or 0
    when they lie on none.

    The candidates are the five sharpest peaks of the histogram of depth differences between
    row neighbours (10 µm bins from 20 µm to 10 mm; a bin's count above the median of the
    eleven around it): quantised depths differ by whole steps, a surface's slope and noise
    spread smoothly. The depths are quantised to the candidate that the most of them lie
    within 1 % of a step of a level of (see :func:`on_levels`), if that is at least 2 % more
    of them than chance would put there. Some depths may lie
    off the levels (a table filled in by a plane, as in the GQ-CNN images): the test asks only
    for enough on them.
    """
    with np.errstate(invalid="ignore"):
        steps = np.abs(np.diff(depth, axis=1)).ravel()
    steps = steps[(steps > _MIN_STEP) & (steps < _MAX_STEP)]
    if len(steps) < _MIN_PIXELS:
        return 0.0
    bins = np.rint(steps / _STEP_BIN).astype(np.int64)
    counts = np.bincount(bins).astype(np.float64)
    peaks = np.argsort(counts - ndimage.median_filter(counts, size=11, mode="constant"))
    z = depth[np.isfinite(depth)]
    best, most = 0.0, _MIN_ON_LEVELS
    for peak in peaks[::-1][:_CANDIDATES]:
        if counts[peak] < _MIN_PIXELS:
            continue
        step = float(np.median(steps[bins == peak]))
        on = on_levels(z, step)
        excess = (on.mean() - 2 * _ON_LEVEL) / (1 - 2 * _ON_LEVEL)
        if excess >= most and on.sum() >= _MIN_PIXELS:
            best, most = step, excess
    return best


def on_levels(depth: FloatArray, step: float) -> BoolArray:
    """Which ``depth`` values (any shape, m; NaN: none) lie within 1 % of ``step`` of the
    levels ``offset + n * step``, the offset where most finite depths' phases fall (the
    mode of their histogram in 1 % bins, refined to their mean there): depths off the levels
    need not spread evenly."""
    turns = depth / step
    phase = np.mod(turns[np.isfinite(turns)], 1.0)
    bins = round(1 / _ON_LEVEL)
    counts = np.bincount(np.minimum((phase * bins).astype(np.int64), bins - 1), minlength=bins)
    mode = (int(np.argmax(counts)) + 0.5) / bins
    # Refined to the mean phase of the depths near the mode (a level may straddle two bins).
    near = phase[np.abs(np.mod(phase - mode + 0.5, 1.0) - 0.5) < 2 * _ON_LEVEL]
    offset = float(np.angle(np.mean(np.exp(2j * np.pi * near))) / (2 * np.pi))
    with np.errstate(invalid="ignore"):
        off = turns - offset
        out: BoolArray = np.abs(off - np.rint(off)) < _ON_LEVEL
    return out


def estimate_scale(depth: FloatArray, valid: BoolArray, *, power: int, step: float) -> float | None:
    """The coefficient ``scale`` (m at 1 m) of the Gaussian noise ``scale * z**power`` of the
    depths (H, W) m, ``valid`` (H, W), quantised to ``step`` (m, 0: not); None when fewer
    than 100 pixels tell.

    Second differences of neighbouring depths along rows and columns cancel a surface's
    slope; those beyond four times their RMS (edges, creases) are clipped away, repeatedly.
    Each remaining one has the expected square ``6 (scale² z^(2 power) + step²/12)`` at its
    middle depth ``z``, which the moment estimate solves for ``scale`` (0 when quantisation
    alone explains the differences). For quantised depths only pixels on the levels count:
    the others were filled in after the sensor (a fitted table) and carry none of its noise.
    """
    z = np.where(valid, depth, np.nan)
    if step > 0:
        z = np.where(on_levels(z, step), z, np.nan)
    second, middle = second_differences(z), middles(z)
    keep = np.isfinite(second)
    second, middle = second[keep], middle[keep]
    for _ in range(_CLIP_ROUNDS):
        if len(second) < _MIN_PIXELS:
            return None
        inside = np.abs(second) <= _CLIP * np.sqrt(np.mean(second**2))
        if inside.all():
            break
        second, middle = second[inside], middle[inside]
    gaussian = max(float(np.mean(second**2)) / 6.0 - step**2 / 12.0, 0.0)
    return float(np.sqrt(gaussian / np.mean(middle ** (2 * power))))
