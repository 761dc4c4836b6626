"""Opposition from the features' distributions of horizontal normal directions."""

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from preshape.arrays import FloatArray
from preshape.planning import GraspingSet, candidate_sets
from preshape.planning.sets import (
    AZIMUTH_BINS,
    CachedFeature,
    azimuth_counts,
    cut_counts,
    opposed_counts,
)

ANGLE = math.radians(60.0)
TILT = math.radians(60.0)


@dataclass(frozen=True, eq=False)
class Patch:
    id: int
    kind: str
    points: FloatArray
    normals: FloatArray
    area: float = 1e-3

    @property
    def params(self) -> dict[str, FloatArray | float]:
        return {}


def _directions(azimuths_deg: list[float], tilt_deg: float = 0.0) -> FloatArray:
    a, t = np.radians(azimuths_deg), math.radians(tilt_deg)
    return np.stack(
        [np.cos(a) * math.cos(t), np.sin(a) * math.cos(t), np.full(len(a), math.sin(t))], 1
    )


def _bare(normals: FloatArray, points: FloatArray | None = None) -> CachedFeature:
    return CachedFeature(
        Patch(0, "points", np.zeros(normals.shape) if points is None else points, normals)
    )


def _one(azimuth: float, count: int = 3) -> NDArray[np.int64]:
    return azimuth_counts(_bare(_directions([azimuth] * count)), max_tilt=TILT)


@settings(deadline=None, derandomize=True, max_examples=40)
@given(a=st.floats(0.0, 359.0), gap=st.floats(0.0, 180.0))
def test_two_directions_oppose_when_one_is_within_the_angle_of_the_others_reverse(
    a: float, gap: float
) -> None:
    # Directions a and a + 180 - gap: the second's reverse is gap away from the first.
    bin_width = 360.0 / AZIMUTH_BINS
    opposed = bool(opposed_counts(_one(a), _one(a + 180.0 - gap), angle=ANGLE))
    if gap <= 60.0 - bin_width:
        assert opposed
    if gap >= 60.0 + bin_width:
        assert not opposed


def test_counts_keep_only_normals_near_the_horizontal_plane_and_enough_of_them() -> None:
    flat = azimuth_counts(_bare(_directions([0.0, 0.0, 90.0])), max_tilt=TILT)
    assert flat.sum() == 3
    assert flat[0] == 2
    assert flat[AZIMUTH_BINS // 4] == 1
    steep = azimuth_counts(_bare(_directions([0.0, 0.0], tilt_deg=70.0)), max_tilt=TILT)
    assert steep.sum() == 0
    # Two normals are too few to count (three make a cut curve), three count.
    assert not opposed_counts(_one(0.0, 2), _one(180.0), angle=ANGLE)
    assert opposed_counts(_one(0.0, 3), _one(180.0), angle=ANGLE)
    assert opposed_counts(_one(0.0, 1), _one(180.0, 1), angle=ANGLE, minimum=1)


def test_cut_counts_take_the_points_within_the_slab_of_each_height() -> None:
    points = np.array([[0, 0, 0.010], [0, 0, 0.011], [0, 0, 0.020], [0, 0, 0.0105]])
    normals = _directions([0.0, 180.0, 0.0, 0.0])
    normals[3] = [0.0, 0.0, 1.0]  # vertical: never on a cut
    counts = cut_counts(
        _bare(normals, points.astype(float)),
        np.array([0.010, 0.020, 0.030]),
        slab=1.5e-3,
        max_tilt=TILT,
    )
    assert counts.shape == (3, AZIMUTH_BINS)
    assert counts[0].sum() == 2
    assert counts[0, 0] == 1
    assert counts[0, AZIMUTH_BINS // 2] == 1
    assert counts[1].sum() == 1
    assert counts[1, 0] == 1
    assert counts[2].sum() == 0


def _dome(centre: FloatArray, radius: float) -> Patch:
    """A sphere's part facing -x (azimuths 120-240 degrees): a band about the equator,
    whose normals are horizontal, below a densely seen top, whose normals are steep."""
    elevations = np.r_[0:30:5, 60:89:1]
    az, el = np.meshgrid(np.radians(np.arange(120, 241, 5)), np.radians(elevations))
    n = np.stack([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)], -1).reshape(-1, 3)
    return Patch(0, "quadric", centre + radius * n, n)


def test_a_curved_feature_opposes_a_face_seen_across_it_despite_a_steep_mean_normal() -> None:
    dome = _dome(np.array([0.0, 0.0, 0.03]), 0.03)
    mean = dome.normals.mean(axis=0)
    assert math.atan2(mean[2], math.hypot(mean[0], mean[1])) > TILT  # tilted by a mean-normal test
    ys, zs = np.meshgrid(np.linspace(-0.01, 0.01, 5), np.linspace(0.02, 0.04, 5))
    face = np.stack([np.full(ys.size, 0.03), ys.ravel(), zs.ravel()], 1)
    plane = Patch(1, "plane", face, np.tile([1.0, 0.0, 0.0], (len(face), 1)))
    sets = candidate_sets([dome, plane])
    assert GraspingSet(0, 1, 1) in sets
    assert GraspingSet(1, 0, 0) in sets
    # Facing the way the dome faces (-x), the plane opposes no part of it: the nearest of
    # the dome's directions to the plane's reverse is 120 degrees off.
    same = Patch(1, "plane", face, np.tile([-1.0, 0.0, 0.0], (len(face), 1)))
    assert candidate_sets([dome, same]) == (GraspingSet(0, 0, 0),)


def test_parallel_planes_of_a_box_still_oppose_and_a_right_angle_does_not() -> None:
    grid = np.stack(np.meshgrid(np.linspace(0, 0.02, 4), np.linspace(0.01, 0.03, 4)), -1).reshape(
        -1, 2
    )
    a = Patch(0, "plane", np.c_[np.zeros(16), grid], np.tile([-1.0, 0.0, 0.0], (16, 1)))
    b = Patch(1, "plane", np.c_[np.full(16, 0.04), grid], np.tile([1.0, 0.0, 0.0], (16, 1)))
    c = Patch(
        2,
        "plane",
        np.c_[grid[:, 0], np.full(16, 0.03), grid[:, 1]],
        np.tile([0.0, 1.0, 0.0], (16, 1)),
    )
    assert set(candidate_sets([a, b, c])) == {GraspingSet(0, 1, 1), GraspingSet(1, 0, 0)}
