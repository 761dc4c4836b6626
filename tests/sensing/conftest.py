"""Small camera, pose, mask and range-grid files written by the tests themselves."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import plyfile
import pytest
from PIL import Image

#: The camera of the fixtures: 8 x 6 pixels, fx = fy = 100, principal point (3.5, 2.5).
INTR = {"_fx": 100.0, "_fy": 100.0, "_cx": 3.5, "_cy": 2.5, "_width": 8, "_height": 6,
        "_skew": 0.0, "_K": 0, "_frame": "cam"}  # fmt: skip
#: Looking straight down from (0.1, 0, 0.8): x right, y and z flipped.
TF = "cam\nworld\n0.1 0 0.8\n1 0 0\n0 -1 0\n0 0 -1\n"
T_WORLD_CAMERA = np.array([[1.0, 0, 0, 0.1], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]])
CAMERA_INFO = """image_width: 8
image_height: 6
camera_name: cam
camera_matrix:
  rows: 3
  cols: 3
  data: [100.0, 0.0, 3.5, 0.0, 100.0, 2.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
"""


@pytest.fixture
def camera_files(tmp_path: Path) -> dict[str, Path]:
    """A depth .npy (6, 8, 1) of 0.5 m with one no-return pixel, its .intr, .tf, CameraInfo
    YAML and a mask that keeps columns 2 to 7."""
    depth = np.full((6, 8, 1), 0.5, dtype=np.float32)
    depth[0, 0] = 0.0
    mask = np.zeros((6, 8), dtype=np.uint8)
    mask[:, 2:] = 255
    files = {
        "depth": tmp_path / "depth.npy",
        "intr": tmp_path / "cam.intr",
        "tf": tmp_path / "cam.tf",
        "yaml": tmp_path / "cam.yaml",
        "mask": tmp_path / "mask.png",
    }
    np.save(files["depth"], depth)
    files["intr"].write_text(json.dumps(INTR))
    files["tf"].write_text(TF)
    files["yaml"].write_text(CAMERA_INFO)
    Image.fromarray(mask).save(files["mask"])
    return files


def plane_grid(rows: int = 5, cols: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of the plane z = 0.01 + 0.1 x on a grid 1 mm apart in x (columns) and 1.5 mm
    in y (rows), and the grid of their indices with cell (2, 3), at (3, 3) mm, empty."""
    r, c = np.mgrid[0:rows, 0:cols]
    seen = np.ones((rows, cols), dtype=bool)
    seen[2, 3] = False
    x, y = c[seen] * 1e-3, r[seen] * 1.5e-3
    points = np.column_stack([x, y, 0.01 + 0.1 * x])
    grid = np.full((rows, cols), -1)
    grid[seen] = np.arange(seen.sum())
    return points, grid


def write_grid_ply(path: Path, points: np.ndarray, grid: np.ndarray, *, text: bool = True) -> Path:
    """A range-grid PLY of ``points`` (N, 3) and ``grid`` (H, W) (-1: no vertex)."""
    vertex = np.array([tuple(p) for p in points], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    cells = np.empty(grid.size, dtype=[("vertex_indices", object)])
    cells["vertex_indices"] = [
        np.array([i] if i >= 0 else [], dtype=np.int32) for i in grid.ravel()
    ]
    data = plyfile.PlyData(
        [
            plyfile.PlyElement.describe(vertex, "vertex"),
            plyfile.PlyElement.describe(
                cells,
                "range_grid",
                val_types={"vertex_indices": "i4"},
                len_types={"vertex_indices": "u1"},
            ),
        ],
        text=text,
        obj_info=[f"num_cols {grid.shape[1]}", f"num_rows {grid.shape[0]}"],
    )
    data.write(str(path))
    return path


@pytest.fixture
def t_world_camera() -> np.ndarray:
    """The pose :data:`TF` holds."""
    return T_WORLD_CAMERA.copy()


@pytest.fixture
def plane() -> tuple[np.ndarray, np.ndarray]:
    """:func:`plane_grid`'s vertices and grid."""
    return plane_grid()


@pytest.fixture
def grid_ply(tmp_path: Path) -> Callable[..., Path]:
    """Writes a range-grid PLY into the test's folder and returns its path:
    ``write(name, points, grid, text=True)``, by default :func:`plane_grid`'s."""

    def write(
        name: str = "plane.ply",
        points: np.ndarray | None = None,
        grid: np.ndarray | None = None,
        *,
        text: bool = True,
    ) -> Path:
        default = plane_grid()
        return write_grid_ply(
            tmp_path / name,
            default[0] if points is None else points,
            default[1] if grid is None else grid,
            text=text,
        )

    return write
