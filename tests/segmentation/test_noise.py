"""Depth noise of real depth cameras: quantisation found in float images, sigma = k z²."""

import numpy as np
import pytest

from preshape.errors import SegmentationError
from preshape.segmentation import SegmentOptions, segment
from preshape.segmentation.noise import PRESETS, depth_noise, quantisation_step
from preshape.sensing.scan import Intrinsics, RangeScan

K = Intrinsics(fx=525.0, fy=525.0, cx=79.5, cy=59.5)
# A camera 0.75 m above the table looking straight down (x right, y down, z forward).
T = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.75], [0, 0, 0, 1.0]])
SCALE = 1.5e-3  # m at 1 m: sigma = SCALE * z²
STEP = 1e-3


def plane_image(*, seed: int, quantised: bool = True) -> RangeScan:
    """A float32 depth image (120 x 160) of a plane 5 cm above the table, tilted 10 degrees
    about the camera's x axis, with noise SCALE z² and depths rounded to STEP."""
    y = (np.arange(120.0)[:, None] - K.cy) / K.fy * np.ones((1, 160))
    # The plane z_c = 0.70 + tan(10 deg) y_c: depth along each ray.
    depth = 0.70 / (1.0 - np.tan(np.radians(10.0)) * y)
    rng = np.random.default_rng(seed)
    depth = depth + rng.normal(0.0, 1.0, depth.shape) * SCALE * depth**2
    if quantised:
        depth = np.round(depth / STEP) * STEP
    return RangeScan(depth=depth.astype(np.float32), T_world_sensor=T, intrinsics=K)


@pytest.mark.parametrize("seed", [0, 1])
def test_noise_of_a_quantised_float_image_is_estimated(seed: int) -> None:
    scan = plane_image(seed=seed)
    noise = depth_noise(scan)
    assert noise.model == "structured-light"
    assert noise.power == 2
    assert noise.estimated
    assert noise.step == pytest.approx(STEP, rel=1e-3)
    assert SCALE / 1.5 < noise.scale < SCALE * 1.5
    z = 0.72
    truth = np.sqrt((SCALE * z**2) ** 2 + STEP**2 / 12)
    assert truth / 1.5 < float(noise.sigma(z)) < truth * 1.5


def test_unquantised_depths_have_no_step_and_a_preset_is_raised_only_by_noisier_data() -> None:
    scan = plane_image(seed=2, quantised=False)
    assert quantisation_step(scan.depth) == 0.0
    assert SCALE / 1.5 < depth_noise(scan).scale < SCALE * 1.5
    # The time-of-flight preset (1.5 mm at any depth) is above this data's noise: kept.
    tof = depth_noise(scan, model="time-of-flight")
    assert not tof.estimated
    assert tof.scale == PRESETS["time-of-flight"].scale
    assert float(tof.sigma(0.3)) == pytest.approx(float(tof.sigma(0.9)))


def test_a_step_is_found_when_only_part_of_the_image_is_quantised() -> None:
    # Objects on their levels, a table filled in by a smooth plane off them.
    scan = plane_image(seed=3)
    depth = scan.depth.astype(np.float64)
    depth[:, 60:] = 0.7 + 1e-5 * np.arange(100)[None, :] + 3e-6 * np.arange(120)[:, None]
    assert quantisation_step(depth) == pytest.approx(STEP, rel=1e-3)


def test_the_quantised_plane_is_one_feature_not_terraces() -> None:
    scan = plane_image(seed=4)
    seg = segment(scan)
    assert len(seg.features) == 1
    labelled = np.count_nonzero(seg.labels[0] >= 0)
    assert np.count_nonzero(seg.labels[0] == 0) > 0.9 * labelled
    assert labelled > 0.8 * scan.depth.size
    assert seg.features[0].kind == "plane"


def test_the_laser_model_is_unchanged_by_the_preset_choice() -> None:
    depth = np.round(np.random.default_rng(5).normal(0.1, 1e-3, (50, 50)) / 2e-4) * 2e-4
    scan = RangeScan(depth=depth, T_world_sensor=np.eye(4), depth_step=2e-4)
    auto = depth_noise(scan)
    laser = depth_noise(scan, model="laser")
    assert auto == laser
    assert auto.model == "laser"
    with pytest.raises(SegmentationError, match="noise_model"):
        SegmentOptions(noise_model="sonar")  # type: ignore[arg-type]
