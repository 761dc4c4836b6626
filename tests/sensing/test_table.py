"""The support plane fitted in synthetic tabletop views, and the world frame levelled on it."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import SensingError
from preshape.sensing.table import (
    BELOW_TABLE,
    MAX_POSE_TILT,
    TableWarningKind,
    fit_support_plane,
    level,
)

BOXES = (((0.0, 0.0), (0.06, 0.04, 0.03), 20.0), ((0.09, 0.05), (0.05, 0.05, 0.08), 0.0))
CYLINDERS = (((-0.08, -0.05), 0.03, 0.1),)
HEIGHT = 0.6


def _turn(axis: tuple[float, float, float], degrees: float) -> np.ndarray:
    """(4, 4) the rotation by ``degrees`` about unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = math.radians(degrees)
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
    return T


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    """Degrees between two unit vectors."""
    return math.degrees(math.acos(float(np.clip(u @ v, -1.0, 1.0))))


@pytest.fixture(scope="module")
def scene(tabletop: Callable[..., Any], camera_pose: Callable[..., np.ndarray]) -> Any:
    """A camera 0.6 m over a table tilted 12 deg from straight down, with two boxes and a
    cylinder, the floor 0.3 m below beyond the table's edge, a wall beyond it; 1 mm noise."""
    pose = camera_pose(height=HEIGHT, tilt_deg=12.0, yaw_deg=30.0)
    return tabletop(T_world_sensor=pose, boxes=BOXES, cylinders=CYLINDERS, focal=260.0)


@pytest.fixture(scope="module")
def flat(tabletop: Callable[..., Any], camera_pose: Callable[..., np.ndarray]) -> np.ndarray:
    """(N, 3) the valid points of a view 8 deg from straight down, with two boxes."""
    pose = camera_pose(height=HEIGHT, tilt_deg=8.0)
    points = tabletop(T_world_sensor=pose, boxes=BOXES, focal=260.0).points.reshape(-1, 3)
    valid: np.ndarray = points[np.isfinite(points[:, 2])]
    return valid


def test_the_fit_finds_the_table_in_the_sensor_frame(scene: Any) -> None:
    plane = fit_support_plane(scene.points, up=(0.0, 0.0, -1.0))
    R, t = scene.T_world_sensor[:3, :3], scene.T_world_sensor[:3, 3]
    # The table z = 0 in the sensor frame: normal R^T z, through R^T (0 - t).
    normal = R.T @ [0.0, 0.0, 1.0]
    assert _angle(plane.normal, normal) < 0.05  # 1 mm noise over ~18k points 0.2 m across
    assert plane.offset == pytest.approx(float(normal @ (R.T @ -t)), abs=3e-4)
    assert plane.offset == pytest.approx(-HEIGHT, abs=3e-4)  # the camera is 0.6 m above it
    assert scene.points[scene.labels == scene.FLOOR].size > 0  # the floor was in view
    table = np.count_nonzero(scene.labels == scene.TABLE) / np.count_nonzero(scene.labels >= 0)
    # Gaussian noise of 1 mm within 4 mm: all but 6e-5 of the table, and next to nothing else.
    assert plane.inlier_fraction == pytest.approx(table, abs=0.01)
    assert plane.rms == pytest.approx(0.001, rel=0.1)


def test_the_fit_is_deterministic_and_seeded(scene: Any) -> None:
    first = fit_support_plane(scene.points, up=(0, 0, -1), seed=3)
    again = fit_support_plane(scene.points, up=(0, 0, -1), seed=3)
    assert np.array_equal(first.normal, again.normal)
    assert first.offset == again.offset


@settings(deadline=None, derandomize=True, max_examples=12)
@given(seed=st.integers(0, 2**32 - 1), order=st.integers(0, 2**32 - 1))
def test_the_fit_does_not_depend_on_the_points_order(
    flat: np.ndarray, seed: int, order: int
) -> None:
    points = flat
    reference = fit_support_plane(points, up=(0, 0, -1))
    shuffled = np.random.default_rng(order).permutation(points)
    plane = fit_support_plane(shuffled, up=(0, 0, -1), seed=seed)
    # Only the subsamples that find the plane change; the last fit is over every inlier, so
    # the plane moves by far less than its 0.005 deg and 0.01 mm of noise.
    assert _angle(plane.normal, reference.normal) < 1e-3
    assert plane.offset == pytest.approx(reference.offset, abs=1e-6)
    assert plane.inlier_fraction == pytest.approx(reference.inlier_fraction, abs=1e-3)


@settings(deadline=None, derandomize=True, max_examples=12)
@given(
    axis=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 0.1),
    degrees=st.floats(-180, 180),
    shift=st.tuples(*[st.floats(-2, 2)] * 3),
)
def test_a_rigid_motion_of_the_scene_moves_the_fit_with_it(
    flat: np.ndarray,
    axis: tuple[float, float, float],
    degrees: float,
    shift: tuple[float, float, float],
) -> None:
    motion = _turn(axis, degrees)
    motion[:3, 3] = shift
    reference = fit_support_plane(flat, up=(0, 0, -1))
    moved = flat @ motion[:3, :3].T + motion[:3, 3]
    plane = fit_support_plane(moved, up=motion[:3, :3] @ [0, 0, -1])
    expected = reference.transformed(motion)
    assert _angle(plane.normal, expected.normal) < 1e-4
    assert plane.offset == pytest.approx(expected.offset, abs=1e-6)
    assert plane.inlier_fraction == pytest.approx(reference.inlier_fraction, abs=1e-3)


def test_level_corrects_a_pose_tilted_and_offset(scene: Any) -> None:
    # The calibration is off: 4 deg about a horizontal axis and 0.16 m up, as with the
    # GQ-CNN PrimeSense scenes.
    error = _turn((1.0, 2.0, 0.0), 4.0)
    error[:3, 3] = [0.0, 0.0, 0.16]
    given_pose = error @ scene.T_world_sensor
    levelled = level(scene.points, T_world_sensor=given_pose)
    assert levelled.correction is not None
    assert levelled.correction.tilt_degrees == pytest.approx(4.0, abs=0.05)
    # The table below the camera is 0.16 m plus what the tilt moves it, about 0.6 m away.
    world = scene.world(levelled.T_world_sensor, clean=True)
    assert np.max(np.abs(world[scene.labels == scene.TABLE][:, 2])) < 1e-3
    assert levelled.plane_world.normal == pytest.approx([0, 0, 1], abs=1e-9)
    assert levelled.plane_world.offset == pytest.approx(0.0, abs=1e-9)
    # Up to a turn about z and a shift in x, y the corrected pose is the true one.
    turn = levelled.T_world_sensor[:3, :3] @ scene.T_world_sensor[:3, :3].T
    assert turn[:, 2] == pytest.approx([0, 0, 1], abs=1e-3)
    assert levelled.T_world_sensor[2, 3] == pytest.approx(HEIGHT, abs=1e-3)
    # The heading of the sensor's x axis is the given pose's.
    x_given, x_levelled = given_pose[:3, 0], levelled.T_world_sensor[:3, 0]
    assert math.atan2(x_levelled[1], x_levelled[0]) == pytest.approx(
        math.atan2(x_given[1], x_given[0]), abs=1e-9
    )
    # The correction pivots on the table below the camera: that point keeps its x, y.
    foot = levelled.plane.offset * levelled.plane.normal  # sensor frame
    T = levelled.T_world_sensor
    assert T[:3, :3] @ foot + T[:3, 3] == pytest.approx(
        np.r_[(given_pose[:3, :3] @ foot + given_pose[:3, 3])[:2], 0.0], abs=1e-9
    )
    kinds = [w.kind for w in levelled.warnings]
    assert TableWarningKind.TABLE_OFF_ZERO in kinds
    off = levelled.warnings[kinds.index(TableWarningKind.TABLE_OFF_ZERO)]
    assert off.value == pytest.approx(-levelled.correction.shift)
    assert "tilted 4.0 deg" in off.message


def test_level_keeps_a_right_pose_and_warns_of_nothing_but_the_floor(scene: Any) -> None:
    levelled = level(scene.points, T_world_sensor=scene.T_world_sensor)
    assert levelled.correction is not None
    assert levelled.correction.tilt_degrees < 0.05
    assert abs(levelled.correction.shift) < 3e-4
    assert levelled.T_world_sensor == pytest.approx(scene.T_world_sensor, abs=1e-3)
    assert [w.kind for w in levelled.warnings] == [TableWarningKind.BELOW_TABLE]


def test_points_far_below_the_table_are_counted(scene: Any) -> None:
    levelled = level(scene.points, T_world_sensor=scene.T_world_sensor)
    below = levelled.warnings[0]
    floor = np.count_nonzero(scene.labels == scene.FLOOR)  # 0.3 m down; the wall's lower part too
    wall_below = np.count_nonzero(scene.world()[..., 2] < -BELOW_TABLE) - floor
    assert below.kind is TableWarningKind.BELOW_TABLE
    assert below.count == floor + wall_below
    assert below.fraction == pytest.approx(below.count / np.count_nonzero(scene.labels >= 0))
    assert f"{below.count} points" in below.message
    assert "10 mm below" in below.message


def test_level_refuses_a_pose_off_by_more_than_the_tolerance(scene: Any) -> None:
    given_pose = _turn((0.0, 1.0, 0.0), 15.0) @ scene.T_world_sensor
    with pytest.raises(SensingError, match=r"15\.\d deg from the table's normal.*at most 10\.0"):
        level(scene.points, T_world_sensor=given_pose)
    # Within a wider stated tolerance it is corrected.
    levelled = level(scene.points, T_world_sensor=given_pose, max_pose_tilt=math.radians(20))
    assert levelled.correction is not None
    assert levelled.correction.tilt_degrees == pytest.approx(15.0, abs=0.05)
    assert math.degrees(MAX_POSE_TILT) == pytest.approx(10.0)


def test_level_builds_a_frame_without_a_pose(scene: Any) -> None:
    levelled = level(scene.points)
    assert levelled.correction is None
    T = levelled.T_world_sensor
    world = scene.world(T, clean=True)
    assert np.max(np.abs(world[scene.labels == scene.TABLE][:, 2])) < 1e-3
    # The origin is on the table below the camera, the camera 0.6 m above it.
    assert T[:3, 3] == pytest.approx([0.0, 0.0, HEIGHT], abs=1e-3)
    # World x is the sensor's x laid on the table: in the plane spanned by it and z.
    x_in_sensor = T[:3, :3].T @ [1.0, 0.0, 0.0]
    normal = levelled.plane.normal
    assert x_in_sensor @ normal == pytest.approx(0.0, abs=1e-12)
    assert x_in_sensor @ np.cross([1.0, 0.0, 0.0], normal) == pytest.approx(0.0, abs=1e-12)
    assert x_in_sensor[0] > 0.9
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    # It is the true frame turned about z and shifted in x, y.
    turn = T[:3, :3] @ scene.T_world_sensor[:3, :3].T
    assert turn[:, 2] == pytest.approx([0, 0, 1], abs=1e-3)


@pytest.mark.parametrize(
    ("points", "options", "message"),
    [
        (np.zeros((2, 3)), {}, "at least 3 valid points"),
        (np.full((5, 3), np.nan), {}, "at least 3 valid points"),
        (np.zeros((4, 2)), {}, r"shape \(N, 3\) or \(H, W, 3\)"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0], [np.inf, 0, 0]]), {}, "finite values"),
        (np.eye(3), {"up": (0, 0, 0)}, "up must be 3 finite numbers"),
        (np.eye(3), {"threshold": 0.02}, "less than below"),
        (np.eye(3), {"max_tilt": 2.0}, r"max_tilt must be in \(0, pi/2\]"),
    ],
)
def test_bad_input_is_refused(points: np.ndarray, options: dict[str, object], message: str) -> None:
    with pytest.raises(SensingError, match=message):
        fit_support_plane(points, **options)  # type: ignore[arg-type]


def test_a_view_with_no_plane_facing_up_is_refused() -> None:
    rng = np.random.default_rng(0)
    wall = np.column_stack([np.zeros(500), rng.uniform(-1, 1, (500, 2))])  # the plane x = 0
    with pytest.raises(SensingError, match="no plane within 45 deg of up"):
        fit_support_plane(wall, up=(0, 0, 1))
    with pytest.raises(SensingError, match="T_world_sensor must be"):
        level(wall, T_world_sensor=np.eye(3))
