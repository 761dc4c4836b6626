"""Objects isolated on a table in synthetic depth images and clouds."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import SensingError
from preshape.sensing.isolate import MIN_AREA, footprint_area, isolate_objects
from preshape.sensing.table import PlaneFit

#: The table z = 0 of the rendered scenes, with their 1 mm noise.
TABLE = PlaneFit(
    normal=np.array([0.0, 0.0, 1.0]), offset=0.0, inlier_fraction=0.5, rms=0.001, threshold=0.004
)
# Two boxes and an upright cylinder 3 cm or more apart on a table 0.3 m x 0.24 m, with the
# floor around it and a wall 1 cm beyond its +x edge.
APART = {
    "boxes": (((-0.06, 0.03), (0.06, 0.04, 0.03), 20.0), ((0.07, 0.04), (0.05, 0.05, 0.08), 0.0)),
    "cylinders": (((0.0, -0.06), 0.03, 0.1),),
    "table": (0.15, 0.12),
}


@pytest.fixture(scope="module")
def render(
    tabletop: Callable[..., Any], camera_pose: Callable[..., np.ndarray]
) -> Callable[..., Any]:
    """The scene seen from 0.6 m straight above the table's centre, 2.9 mm pixels."""
    pose = camera_pose(height=0.6)
    return lambda **scene: tabletop(T_world_sensor=pose, **{"focal": 200.0, **scene})


@pytest.fixture(scope="module")
def apart(render: Callable[..., Any]) -> Any:
    return render(**APART)


def _label(scene: Any, mask: np.ndarray) -> int:
    """The scene's label of most of ``mask``'s pixels."""
    return int(np.bincount(scene.labels[mask] + 1).argmax()) - 1


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / np.count_nonzero(a | b))


def test_objects_apart_are_found_whole(apart: Any) -> None:
    world = apart.world()
    isolation = isolate_objects(world, TABLE)
    assert isolation.margin == pytest.approx(0.005)  # 3 sigma is 3 mm, less than 5 mm
    assert len(isolation.objects) == 3
    labels = {_label(apart, o.mask) for o in isolation.objects}
    assert labels == {apart.FIRST_OBJECT + k for k in range(3)}
    high = TABLE.heights(world) > isolation.margin
    for o in isolation.objects:
        # Every pixel of the object higher than the margin, sides too, and nothing else.
        truth = (apart.labels == _label(apart, o.mask)) & high
        assert _iou(o.mask, truth) == 1.0
        assert np.array_equal(np.flatnonzero(o.mask), o.indices)
    # Largest footprint first: the cylinder (28 cm^2), the 50 mm box, the 60 x 40 mm box.
    cylinder, square, box = isolation.objects
    assert [o.area for o in isolation.objects] == sorted(o.area for o in isolation.objects)[::-1]
    # Counted in squares of 1.5 pixels (4.4 mm): the outline adds up to half a square.
    assert box.area == pytest.approx(0.06 * 0.04, rel=0.35)
    assert cylinder.area == pytest.approx(np.pi * 0.03**2, rel=0.35)
    # Sizes seen from above: the top's extents, a little more where a side is seen.
    assert box.size == pytest.approx((0.06, 0.04, 0.03), abs=0.004)
    assert square.size == pytest.approx((0.05, 0.05, 0.08), abs=0.006)
    # The highest of hundreds of points with 1 mm of noise: 3 to 4 sigma over the top.
    assert cylinder.height == pytest.approx(0.1, abs=0.005)
    assert box.lower[2] > isolation.margin
    assert box.upper[2] == pytest.approx(0.03, abs=0.005)


def test_the_wall_and_floor_beyond_the_table_are_not_objects(apart: Any) -> None:
    isolation = isolate_objects(apart.world(), TABLE)
    wall = np.flatnonzero(
        (apart.labels == apart.WALL).ravel() & (apart.world()[..., 2] > 0.01).ravel()
    )
    assert len(wall) > 100  # the wall is seen above the table's level
    assert np.isin(wall, isolation.above).all()
    owned = np.concatenate([o.indices for o in isolation.objects])
    assert not np.isin(wall, owned).any()
    floor = np.flatnonzero(apart.labels.ravel() == apart.FLOOR)
    assert not np.isin(floor, isolation.above).any()


def test_each_objects_obstacles_are_the_rest_above_the_table(apart: Any) -> None:
    isolation = isolate_objects(apart.world(), TABLE)
    first, second, third = (o.indices for o in isolation.objects)
    others = isolation.obstacles(0)
    assert not np.isin(first, others).any()
    assert np.isin(np.concatenate([second, third]), others).all()
    assert np.array_equal(np.setdiff1d(isolation.above, first), others)
    only = isolation.obstacles(0, objects_only=True)
    assert np.array_equal(only, np.sort(np.concatenate([second, third])))
    with pytest.raises(SensingError, match="object 3 does not exist; accepted: 0 to 2"):
        isolation.obstacles(3)


@pytest.mark.parametrize(("apart_by", "count"), [(0.001, 1), (0.012, 2)])
def test_objects_nearer_than_the_gap_are_one(
    render: Callable[..., Any], apart_by: float, count: int
) -> None:
    # 1.5 mm pixels: the tops' nearest points are the gap and at most two pixels apart.
    boxes = (
        ((-0.03, 0.0), (0.04, 0.04, 0.02), 0.0),
        ((0.01 + apart_by, 0.0), (0.04, 0.04, 0.02), 0.0),
    )
    scene = render(boxes=boxes, table=(0.2, 0.16), focal=400.0)
    isolation = isolate_objects(scene.world(), TABLE)
    assert len(isolation.objects) == count
    assert {_label(scene, o.mask) for o in isolation.objects} <= {3, 4}


def test_what_is_too_small_to_grasp_is_no_object(render: Callable[..., Any]) -> None:
    boxes = (((0.0, 0.0), (0.012, 0.012, 0.02), 0.0), ((0.06, 0.0), (0.03, 0.03, 0.02), 0.0))
    scene = render(boxes=boxes, table=(0.2, 0.16))
    isolation = isolate_objects(scene.world(), TABLE)
    assert [_label(scene, o.mask) for o in isolation.objects] == [4]
    small = np.flatnonzero(scene.labels.ravel() == 3)
    assert np.isin(
        small[TABLE.heights(scene.world().reshape(-1, 3)[small]) > 0.005], isolation.above
    ).all()
    # 12 mm x 12 mm is 1.4 cm^2, under the least footprint; 30 mm x 30 mm is 9 cm^2, over it.
    assert footprint_area(scene.world()[scene.labels == 3], TABLE) < MIN_AREA
    assert isolation.objects[0].area > MIN_AREA


def test_an_object_cut_by_the_images_edge_is_dropped_from_a_grid_not_a_cloud(
    render: Callable[..., Any],
) -> None:
    boxes = (((-0.22, 0.0), (0.06, 0.04, 0.03), 0.0), ((0.05, 0.0), (0.04, 0.04, 0.03), 0.0))
    scene = render(boxes=boxes, table=(0.3, 0.25))
    world = scene.world()
    assert (scene.labels[:, 0] == 3).any()  # the first box reaches the image's edge
    assert [_label(scene, o.mask) for o in isolate_objects(world, TABLE).objects] == [4]
    cloud = isolate_objects(world.reshape(-1, 3), TABLE)
    assert len(cloud.objects) == 2
    assert all(o.mask is None for o in cloud.objects)


def test_a_veil_of_steep_mixed_pixels_is_no_object() -> None:
    # A 2 mm grid of the table with a floating ramp at 84 deg (depth smeared across an
    # edge) and a flat-topped box, both 16 x 16 pixels.
    rows, cols = np.mgrid[0:60, 0:80].astype(float)
    z = np.zeros_like(rows)
    ramp = (rows >= 20) & (rows < 36) & (cols >= 10) & (cols < 26)
    z[ramp] = 0.01 + (cols[ramp] - 10) * 0.02
    box = (rows >= 20) & (rows < 36) & (cols >= 50) & (cols < 66)
    z[box] = 0.03
    grid = np.stack([cols * 0.002, rows * 0.002, z], axis=-1)
    isolation = isolate_objects(grid, TABLE)
    assert len(isolation.objects) == 1
    assert np.array_equal(isolation.objects[0].mask, box)
    assert np.isin(np.flatnonzero(ramp), isolation.above).all()


def test_a_clouds_objects_are_parts_of_the_grids(
    render: Callable[..., Any],
) -> None:
    # No wall: in a cloud, with no image to part the table's inliers into regions, a wall's
    # foot at the table's level would widen the table's extent.
    world = render(**APART, wall=False).world()
    grid = isolate_objects(world, TABLE)
    cloud = isolate_objects(world.reshape(-1, 3), TABLE)
    assert len(grid.objects) == 3
    # Each of the cloud's objects is part of one of the grid's; the cloud's strips of a side
    # seen edge-on, which a grid joins to the object they border in the image, stay apart
    # (or, too small, are dropped).
    home = [
        [k for k, g in enumerate(grid.objects) if np.isin(c.indices, g.indices).all()]
        for c in cloud.objects
    ]
    assert all(len(h) == 1 for h in home)
    for k, g in enumerate(grid.objects):
        mine = [c.indices for c, h in zip(cloud.objects, home, strict=True) if h == [k]]
        assert len(np.concatenate(mine)) >= 0.85 * len(g.indices)


@settings(deadline=None, derandomize=True, max_examples=8)
@given(
    axis=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 0.1),
    angle=st.floats(-np.pi, np.pi),
    shift=st.tuples(*[st.floats(-2, 2)] * 3),
)
def test_a_grids_objects_do_not_depend_on_its_frame(
    apart: Any, axis: tuple[float, float, float], angle: float, shift: tuple[float, float, float]
) -> None:
    k = np.asarray(axis) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    motion = np.eye(4)
    motion[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    motion[:3, 3] = shift
    world = apart.world()
    reference = isolate_objects(world, TABLE)
    moved = isolate_objects(world @ motion[:3, :3].T + motion[:3, 3], TABLE.transformed(motion))
    # The same points; only the order by area may differ, the areas counted in squares of
    # the table's own axes, which move with the frame: at 4.4 mm squares, by up to half a
    # square along the outline, 15 % of these footprints.
    same = {tuple(o.indices): o for o in moved.objects}
    assert set(same) == {tuple(r.indices) for r in reference.objects}
    for r in reference.objects:
        assert same[tuple(r.indices)].height == pytest.approx(r.height, abs=1e-9)
        assert same[tuple(r.indices)].area == pytest.approx(r.area, rel=0.25)


@settings(deadline=None, derandomize=True, max_examples=5)
@given(order=st.integers(0, 2**32 - 1))
def test_a_clouds_objects_do_not_depend_on_its_order(apart: Any, order: int) -> None:
    points = apart.world().reshape(-1, 3)
    reference = isolate_objects(points, TABLE)
    shuffle = np.random.default_rng(order).permutation(len(points))
    shuffled = isolate_objects(points[shuffle], TABLE)
    assert sorted(tuple(np.sort(shuffle[o.indices])) for o in shuffled.objects) == sorted(
        tuple(o.indices) for o in reference.objects
    )


@pytest.mark.parametrize(
    ("points", "options", "message"),
    [
        (np.zeros((4, 2)), {}, r"shape \(N, 3\) or \(H, W, 3\)"),
        (np.zeros((2, 2, 2, 3)), {}, r"shape \(N, 3\) or \(H, W, 3\)"),
        (np.zeros((4, 3)), {"gap": 0.0}, "gap must be a positive number below 1"),
        (np.zeros((4, 3)), {"min_area": -1.0}, "min_area must be"),
        (np.zeros((4, 3)), {"noise_sigmas": -1.0}, "noise_sigmas must be in"),
        (np.full((4, 3), np.inf), {}, "finite values"),
        (np.ones((4, 3)), {}, "no point lies on the table plane"),
    ],
)
def test_bad_input_is_refused(points: np.ndarray, options: dict[str, float], message: str) -> None:
    with pytest.raises(SensingError, match=message):
        isolate_objects(points, TABLE, **options)
