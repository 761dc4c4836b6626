"""Options of the segmentation, with the noise model its thresholds are tied to."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from preshape.errors import SegmentationError
from preshape.segmentation.noise import NOISE_MODELS, NoiseModel

#: A ``crease_angle`` (rad) for real free-form objects: every crease of the procedural set and
#: the paper's scenes between a curved surface and another is 25 degrees or more.
FREE_FORM_ANGLE = float(np.radians(20.0))


@dataclass(frozen=True)
class SegmentOptions:
    """Options of :func:`preshape.segmentation.segment`.

    Thresholds are multiples of the depth noise ``sigma`` (m) of each pixel, which follows the
    view's ``noise_model``: ``depth_sigma`` when given; for the laser striper
    ``depth_step * sqrt(1/12 + noise_levels²)`` (quantisation plus Gaussian noise of
    ``noise_levels`` steps), else (unquantised depths, or data clearly noisier than that) a
    robust estimate from the second differences of the depth grid; for a depth camera
    ``sqrt((scale * z**power)² + step²/12)`` at the pixel's depth ``z``, measured on the data or
    preset; see :func:`~preshape.segmentation.noise.depth_noise`.

    Attributes:
        smoothing: Gaussian smoothing sigma (pixels) before derivatives and normals; raised
            for a view whose measured normals would otherwise be noisier than
            ``max_normal_noise``.
        max_normal_noise: largest standard deviation (rad) of the measured normals.
        noise_levels: Gaussian depth noise assumed, in depth steps.
        depth_sigma: depth noise standard deviation (m), overriding the noise model.
        noise_model: the sensor's noise. ``"laser"`` (the striper: quantised levels),
            ``"structured-light"`` (noise growing with depth squared) and
            ``"time-of-flight"`` (noise the same at every depth) lie along the sensor's rays,
            so a surface seen obliquely is measured more precisely across itself; the depth
            cameras' are preset (:data:`~preshape.segmentation.noise.PRESETS`) unless the data
            is clearly noisier. ``"auto"`` (the default) takes ``"laser"`` for an orthographic
            view and, for a pinhole depth image, structured light measured on the data.
            ``"surface"``: the noise is the same across every surface (views resampled from an
            unorganised point cloud, which :func:`~preshape.segmentation.segment` selects).
        hk_sigmas: half-width of the zero band of H and K, in noise standard deviations.
        inlier_sigmas: a point joins a surface within this many ``sigma`` of it.
        fit_sigmas: a model fits a region when its RMS residual is at most this many ``sigma``.
        cross_view_slack: curved patches that only different views saw merge when their
            union's RMS residual is within this multiple of the ``fit_sigmas`` limit.
        normal_tolerance: a point joins a surface while its measured normal is within this
            angle (rad) of the surface's.
        upgrade_ratio: a higher-order model replaces a lower one when its RMS residual on the
            region is below this fraction of the lower one's.
        jump_sigmas, jump_ratio: a depth step between neighbouring pixels larger than
            ``jump_sigmas * sigma`` and ``jump_ratio`` times the steps beside it on the same
            line is a discontinuity that no region grows across.
        min_seed: fewest pixels of a seed region.
        min_patch: fewest pixels of a patch kept in the label images.
        min_steep_patch: fewest pixels of a plane found among the pixels growing left, which
            must fit it within the noise that the plane's own tilt to the rays implies (faces
            seen nearly edge-on).
        min_radius: spheres and cylinders of smaller radius (m) are not fitted: a seed on the
            rounded band of a crease would otherwise claim both faces.
        fingertip_radius: radius (m) of the fingertip; a surface of less area than its disk is
            not graspable.
        contact_fraction: radius of the disk of the erosion/dilation that keeps graspable
            features, as a fraction of ``fingertip_radius``: the contact patch of a soft
            (rubber-coated) hemispherical tip is smaller than the tip, so a face narrower than
            the tip's diameter (the side of a 2 cm thick sponge or padlock) still holds it.
        crease_angle: adjacent surfaces, not both planes, whose fitted models' normals agree
            within this angle (rad) where they meet, with no depth discontinuity between them,
            merge into one ``"free-form"`` surface (see
            :mod:`~preshape.segmentation.freeform`); 0: none. ``FREE_FORM_ANGLE`` (20 degrees)
            suits real free-form objects (the bunny's scans), but also makes free-form
            surfaces of the curved scraps that growing leaves on a polyhedron's creases in
            the simulated striper's scans. None (the default): ``FREE_FORM_ANGLE`` for
            unquantised views (real scans and cameras, clouds), 0 for views quantised into
            levels as the striper's are.
        drop_ground: drop points within ``ground_sigmas * sigma`` of the table z = 0.
        ground_sigmas: see ``drop_ground``.
    """

    smoothing: float = 1.0
    max_normal_noise: float = float(np.radians(3.0))
    noise_levels: float = 1.0
    depth_sigma: float | None = None
    noise_model: NoiseModel = "auto"
    hk_sigmas: float = 2.0
    inlier_sigmas: float = 3.0
    fit_sigmas: float = 1.5
    cross_view_slack: float = 1.5
    normal_tolerance: float = float(np.radians(25.0))
    upgrade_ratio: float = 0.8
    jump_sigmas: float = 6.0
    jump_ratio: float = 2.0
    min_seed: int = 10
    min_patch: int = 30
    min_steep_patch: int = 12
    min_radius: float = 0.008
    fingertip_radius: float = 0.008
    contact_fraction: float = 0.5
    crease_angle: float | None = None
    drop_ground: bool = True
    ground_sigmas: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            skipped = f.name in ("drop_ground", "depth_sigma", "noise_model")
            if skipped or value is None or isinstance(value, bool):
                continue
            if not (np.isfinite(value) and value >= 0):
                raise SegmentationError(
                    f"option {f.name} must be a finite non-negative number, got {value!r}"
                )
        if self.depth_sigma is not None and not (
            np.isfinite(self.depth_sigma) and self.depth_sigma > 0
        ):
            raise SegmentationError(
                f"option depth_sigma must be a positive number of metres or None, "
                f"got {self.depth_sigma!r}"
            )
        if self.noise_model not in NOISE_MODELS:
            raise SegmentationError(
                f"option noise_model must be one of {', '.join(map(repr, NOISE_MODELS))}, "
                f"got {self.noise_model!r}"
            )
        if self.smoothing <= 0:
            raise SegmentationError(f"option smoothing must be positive, got {self.smoothing}")
        if not 0 < self.normal_tolerance < np.pi / 2:
            raise SegmentationError(
                f"option normal_tolerance must be in (0, pi/2) rad, got {self.normal_tolerance}"
            )
        if self.crease_angle is not None and not 0 <= self.crease_angle < np.pi / 2:
            raise SegmentationError(
                f"option crease_angle must be in [0, pi/2) rad, got {self.crease_angle}"
            )
        if not 0 < self.contact_fraction <= 1:
            raise SegmentationError(
                f"option contact_fraction must be in (0, 1], got {self.contact_fraction}"
            )
        if self.min_seed < 1:
            raise SegmentationError(f"option min_seed must be at least 1, got {self.min_seed}")
