"""Fusion of views: world points, outward normals, view ids, pixel indices and labels."""

import numpy as np
import pytest
from scipy import ndimage

from preshape.errors import SensingError
from preshape.sensing.fusion import fuse
from preshape.sensing.normals import grid_normals, least_spread_axes, pixel_normals
from preshape.sensing.objects import cuboid, sphere
from preshape.sensing.scan import GROUND_LABEL, Intrinsics, RangeScan, ScanSet
from preshape.sensing.striper import scan_object

_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))

DOWN = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.5], [0, 0, 0, 1]])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)))


def _interior(labels: np.ndarray, label: int, radius: int = 2) -> np.ndarray:
    """Pixels whose whole (2 radius + 1) square neighbourhood carries ``label``."""
    size = 2 * radius + 1
    return ndimage.minimum_filter((labels == label).astype(int), size=size, mode="constant") > 0


def test_fused_points_keep_view_pixel_and_label() -> None:
    scans = scan_object(cuboid((0.06, 0.04, 0.03)), noise=1.0)
    cloud = fuse(scans)
    assert len(cloud) == sum(int(v.valid.sum()) for v in scans.views)
    assert cloud.pixels is not None
    assert cloud.labels is not None
    for view in scans.views:
        mine = cloud.view_ids == view.view_id
        rows, cols = cloud.pixels[mine].T
        np.testing.assert_array_equal(cloud.points[mine], view.points_world()[rows, cols])
        assert view.labels is not None
        np.testing.assert_array_equal(cloud.labels[mine], view.labels[rows, cols])
        assert int(mine.sum()) == int(view.valid.sum())
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-12)


def test_normals_point_to_the_sensor_side() -> None:
    scans = scan_object(sphere(0.03), noise=1.0)
    cloud = fuse(scans)
    for view in scans.views:
        mine = cloud.view_ids == view.view_id
        assert np.all(cloud.normals[mine] @ view.T_world_sensor[:3, 2] < 0)


def test_plane_normals_are_exact_without_quantisation_and_close_with_it() -> None:
    box = cuboid((0.06, 0.04, 0.03))
    top = next(s.id for s in box.surfaces if s.params["normal"][2] > 0.5)
    front = next(s.id for s in box.surfaces if s.params["normal"][0] < -0.5)
    for levels, limit in ((None, 1e-4), (256, 1.0)):
        view = scan_object(box, levels=levels).views[0]
        normals = grid_normals(view)
        assert view.labels is not None
        for surface_id in (top, front):
            inside = _interior(view.labels, surface_id)
            assert inside.sum() > 100
            truth = box.surfaces[surface_id].normals(np.zeros((int(inside.sum()), 3)))
            assert _angle_deg(normals[inside], truth).max() < limit


def test_depth_jump_keeps_edge_normals_off_the_table() -> None:
    box = cuboid((0.05, 0.03, 0.03))
    view = scan_object(box, views=[DOWN], levels=None, baseline=0.0).views[0]
    assert view.labels is not None
    top = view.labels == 3
    up = np.tile([0.0, 0.0, 1.0], (int(top.sum()), 1))
    guarded = grid_normals(view)[top]
    assert _angle_deg(guarded, up).max() < 1e-4
    # Without the guard the rim of the top blends with the table 30 mm below.
    blended = grid_normals(view, max_slope=1e3)[top]
    assert _angle_deg(blended, up).max() > 10


def test_sphere_normals_follow_the_true_surface() -> None:
    ball = sphere(0.03)
    view = scan_object(ball, noise=1.0).views[1]
    assert view.labels is not None
    inside = _interior(view.labels, 0)
    normals = grid_normals(view)[inside]
    truth = ball.surfaces[0].normals(view.points_world()[inside])
    errors = _angle_deg(normals, truth)
    assert np.median(errors) < 3.0
    assert np.percentile(errors, 95) < 8.0


def test_pinhole_normals_of_a_tilted_plane_face_the_camera() -> None:
    k = Intrinsics(300.0, 300.0, 31.5, 23.5)
    rows, cols = np.mgrid[0:48, 0:64]
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones(rows.shape)], axis=-1)
    n_camera = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
    depth = -0.4 / (rays @ n_camera)  # plane n . X = -0.4 in the camera frame
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (0.1, 0.0, 0.6)
    view = RangeScan(depth=depth, T_world_sensor=T, intrinsics=k)
    normals = grid_normals(view).reshape(-1, 3)
    expected = np.tile(T[:3, :3] @ n_camera, (len(normals), 1))
    assert _angle_deg(normals, expected).max() < 1e-4
    cloud = fuse(ScanSet((view,)))
    assert cloud.labels is None
    to_camera = T[:3, 3] - cloud.points
    assert np.all(np.einsum("ij,ij->i", cloud.normals, to_camera) > 0)


def test_min_height_drops_the_table() -> None:
    scans = scan_object(cuboid((0.06, 0.04, 0.03)))
    everything = fuse(scans)
    assert everything.labels is not None
    assert np.any(everything.labels == GROUND_LABEL)
    cloud = fuse(scans, min_height=1e-3)
    assert cloud.labels is not None
    assert not np.any(cloud.labels == GROUND_LABEL)
    assert cloud.points[:, 2].min() > 1e-3
    assert len(cloud) < len(everything)


def test_isolated_pixel_gets_the_direction_to_the_sensor() -> None:
    depth = np.full((5, 5), np.nan)
    depth[2, 2] = 0.4
    view = RangeScan(depth=depth, T_world_sensor=DOWN)
    normals = grid_normals(view)
    np.testing.assert_allclose(normals[2, 2], [0.0, 0.0, 1.0])
    assert np.isnan(normals[0, 0]).all()


@pytest.mark.parametrize(("window", "message"), [(4, "odd"), (1, "at least 3")])
def test_bad_window_raises(window: int, message: str) -> None:
    view = RangeScan(depth=np.ones((3, 3)), T_world_sensor=DOWN)
    with pytest.raises(SensingError, match=message):
        grid_normals(view, window=window)


def test_closed_form_axes_agree_with_eigh() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 3, 3))
    cov = a @ np.swapaxes(a, 1, 2)
    # Nearly planar spreads too: one tiny direction, as a plane patch with noise gives.
    rot = np.linalg.qr(rng.normal(size=(500, 3, 3)))[0]
    spreads = rng.uniform(1e-7, 4e-6, size=(500, 3)) * (1.0, 1.0, 1e-4)
    flat_cov = np.einsum("nij,nj,nkj->nik", rot, spreads, rot)
    for c in (cov, flat_cov):
        axes, planar = least_spread_axes(*(c[:, i, j] for i, j in _PAIRS))
        smallest = np.linalg.eigh(c)[1][:, :, 0]
        assert planar.all()
        np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", axes, smallest)), 1.0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)


def test_closed_form_axes_flag_collinear_and_empty_spreads() -> None:
    line = np.outer([1.0, 2.0, -1.0], [1.0, 2.0, -1.0])
    cov = np.stack([line, np.zeros((3, 3)), np.diag([4.0, 1.0, 0.0])])
    axes, planar = least_spread_axes(*(cov[:, i, j] for i, j in _PAIRS))
    np.testing.assert_array_equal(planar, [False, False, True])
    np.testing.assert_allclose(np.abs(axes[2]), [0.0, 0.0, 1.0], atol=1e-12)


def test_pixel_normals_do_not_depend_on_which_pixels_are_asked_for() -> None:
    view = scan_object(sphere(0.03), noise=1.0).views[0]
    every = grid_normals(view)
    rows, cols = np.nonzero(view.valid)
    some = slice(None, None, 7)
    np.testing.assert_array_equal(
        pixel_normals(view, rows[some], cols[some]), every[rows[some], cols[some]]
    )
    r, c = np.argwhere(~view.valid)[0]
    with pytest.raises(SensingError, match="valid pixels only"):
        pixel_normals(view, np.array([r]), np.array([c]))


def test_voxel_keeps_the_first_point_of_each_cube_with_its_full_grid_normal() -> None:
    scans = scan_object(cuboid((0.06, 0.04, 0.03)), noise=1.0)
    whole = fuse(scans, min_height=1e-3)
    voxel = 3e-3
    thin = fuse(scans, min_height=1e-3, voxel=voxel)
    assert whole.pixels is not None
    assert thin.pixels is not None
    cells = [tuple(c) for c in np.floor(whole.points / voxel).astype(int)]
    first: dict[tuple[int, ...], int] = {}
    for i, cell in enumerate(cells):
        first.setdefault(cell, i)
    expected = np.array(sorted(first.values()))
    assert 0 < len(thin) == len(expected) < len(whole) / 4
    np.testing.assert_array_equal(thin.points, whole.points[expected])
    np.testing.assert_array_equal(thin.pixels, whole.pixels[expected])
    np.testing.assert_array_equal(thin.view_ids, whole.view_ids[expected])
    np.testing.assert_array_equal(thin.normals, whole.normals[expected])
    with pytest.raises(SensingError, match="voxel"):
        fuse(scans, voxel=0.0)
