"""PLY range grids, .conf registration and scene files of several views: the points each gives,
against the geometry they were written from."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from preshape.sensing.rangegrid import read_grid, read_range_grid
from preshape.sensing.readers import read_input


def plane_error(points: np.ndarray) -> float:
    """The largest distance in z of ``points`` (N, 3) from the fixtures' z = 0.01 + 0.1 x."""
    return float(np.abs(points[:, 2] - (0.01 + 0.1 * points[:, 0])).max())


def test_ascii_and_binary_grids_read_alike(
    grid_ply: Callable[..., Path], plane: tuple[np.ndarray, np.ndarray]
) -> None:
    points, grid = plane
    for text in (True, False):
        read_points, read_cells = read_grid(grid_ply(f"p{text}.ply", text=text))
        np.testing.assert_array_equal(read_cells, grid)
        np.testing.assert_allclose(read_points, points, atol=1e-7)


def test_the_grid_is_rendered_on_its_surface_at_its_spacing(
    grid_ply: Callable[..., Path],
) -> None:
    view = read_range_grid(grid_ply())
    # Columns 1 mm apart, rows 1.5 mm: the coarser spacing.
    assert view.pixel_size == pytest.approx(1.5e-3, rel=1e-6)
    assert view.intrinsics is None
    points = view.points_world()[view.valid]
    assert plane_error(points) < 1e-7
    # Within the grid's extent, 0-5 mm in x and 0-6 mm in y; seen from +z of the file.
    assert points[:, 0].min() >= -1e-9
    assert points[:, 0].max() <= 5e-3 + 1e-9
    assert points[:, 1].min() >= -1e-9
    assert points[:, 1].max() <= 6e-3 + 1e-9
    assert view.T_world_sensor[2, 2] == -1.0
    # Inside the boundary every pixel sees the plane but the one on the empty cell at
    # (3, 3) mm (x_S = x, y_S = -y): no triangle spans the hole.
    col, row = np.round((np.array([3e-3, -3e-3]) - view.origin) / view.pixel_size).astype(int)
    inside = np.ones(view.shape, dtype=bool)
    inside[row, col] = False
    np.testing.assert_array_equal(view.valid[1:-1, 1:-1], inside[1:-1, 1:-1])


def test_a_depth_jump_is_not_bridged(
    grid_ply: Callable[..., Path], plane: tuple[np.ndarray, np.ndarray]
) -> None:
    points, grid = plane
    points = points.copy()
    points[grid[0, 0], 2] += 0.05  # one vertex 50 mm off the plane
    view = read_range_grid(grid_ply("jump.ply", points, grid))
    assert plane_error(view.points_world()[view.valid]) < 1e-7


def test_a_pose_places_the_file_in_the_world(grid_ply: Callable[..., Path], tmp_path: Path) -> None:
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps([[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0.2], [0, 0, 0, 1]]))
    moved = read_input(grid_ply(), pose=pose).views[0].points_world()
    still = read_input(grid_ply()).views[0].points_world()
    np.testing.assert_allclose(moved, still + np.array([0.5, 0, 0.2]), atol=1e-12)


def conf_views(tmp_path: Path, grid_ply: Callable[..., Path], line: str) -> np.ndarray:
    grid_ply("a.ply")
    (tmp_path / "s.conf").write_text(f"camera 0 0 0 0 0 0 1\nbmesh a.ply 0 0 0 0 0 0 1\n{line}\n")
    scans = read_input(tmp_path / "s.conf")
    assert [v.view_id for v in scans.views] == [0, 1]
    return scans.views[1].points_world()[scans.views[1].valid]


def test_a_conf_maps_each_point_by_the_transposed_rotation(
    grid_ply: Callable[..., Path], tmp_path: Path
) -> None:
    # q = (0, 0, sin 45°, cos 45°) turns x to y; p -> R(q)^T p + t turns (x, y) to (y, -x).
    s = np.sqrt(0.5)
    points = conf_views(tmp_path, grid_ply, f"bmesh a.ply 0.1 0 0 0 0 {s} {s}")
    x_file = -points[:, 1]
    assert points[:, 0].min() > 0.1 - 1e-9  # the file's y >= 0, moved by t
    np.testing.assert_allclose(points[:, 2], 0.01 + 0.1 * x_file, atol=1e-7)


def test_up_turns_the_scene_and_rests_it_at_z_zero(
    grid_ply: Callable[..., Path], tmp_path: Path
) -> None:
    grid_ply("a.ply")
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps({"views": [{"file": "a.ply"}], "up": [0, 2, 0]}))
    (view,) = read_input(scene).views
    points = view.points_world()[view.valid]
    # +y to +z about x: (x, y, z) -> (x, -z, y), then lowered by the least y.
    assert points[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(-points[:, 1], 0.01 + 0.1 * points[:, 0], atol=1e-7)


def test_a_scene_combines_depth_images_and_grids(
    camera_files: dict[str, Path], grid_ply: Callable[..., Path], t_world_camera: np.ndarray
) -> None:
    folder = camera_files["depth"].parent
    grid_ply("a.ply")
    (folder / "scene.json").write_text(
        json.dumps(
            {
                "schema": "preshape.scene/1",
                "views": [
                    {
                        "file": "depth.npy",
                        "camera": "cam.intr",
                        "pose": "cam.tf",
                        "mask": "mask.png",
                    },
                    {"file": "a.ply", "T_world_sensor": t_world_camera.tolist()},
                    {"file": "depth.npy", "camera": "cam.yaml"},
                ],
            }
        )
    )
    scans = read_input(folder / "scene.json")
    depth, grid, unposed = scans.views
    assert [v.view_id for v in scans.views] == [0, 1, 2]
    np.testing.assert_allclose(depth.points_world()[1, 5], [0.1075, 0.0075, 0.3], atol=1e-9)
    assert not depth.valid[:, :2].any()
    assert unposed.valid[:, 2:].all()
    np.testing.assert_array_equal(unposed.T_world_sensor, np.eye(4))
    # The grid's file frame is placed by the pose: z_world = 0.8 - z_file.
    still = read_range_grid(folder / "a.ply").points_world()
    moved = grid.points_world()
    np.testing.assert_allclose(moved[..., 2], 0.8 - still[..., 2], atol=1e-12)


REAL = Path(__file__).parents[3] / "shared" / "real" / "bunny"


@pytest.mark.skipif(not REAL.is_dir(), reason="the real sensor data is not on this machine")
def test_the_bunnys_grid_keeps_its_vertices() -> None:
    points, grid = read_grid(REAL / "bun000.ply")
    assert grid.shape == (400, 512)
    assert (grid >= 0).sum() == len(points) == 40256
    view = read_range_grid(REAL / "bun000.ply")
    near, _ = cKDTree(points).query(view.points_world()[view.valid])
    # Every pixel lies within the triangles of its neighbouring vertices.
    assert np.median(near) < 0.5e-3
    assert np.percentile(near, 99) < 1.5e-3
