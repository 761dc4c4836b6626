"""Small camera, pose, mask and range-grid files written by the tests themselves, and synthetic
tabletop depth images for the table and isolation tests: a pinhole camera over a table (z = 0)
with boxes and upright cylinders on it, a floor below and a wall beyond, ray cast exactly with
numpy."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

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


NOTHING, TABLE, FLOOR, WALL = -1, 0, 1, 2


@dataclass(frozen=True)
class Scene:
    """A rendered view: ``points`` (H, W, 3) sensor frame with depth noise (NaN: no return),
    ``clean`` without it, ``labels`` (H, W), the true ``T_world_sensor`` (the table z = 0).
    Labels: ``NOTHING``, ``TABLE``, ``FLOOR``, ``WALL``, then object k (boxes first, then
    cylinders) ``FIRST_OBJECT + k``."""

    NOTHING: ClassVar[int] = NOTHING
    TABLE: ClassVar[int] = TABLE
    FLOOR: ClassVar[int] = FLOOR
    WALL: ClassVar[int] = WALL
    FIRST_OBJECT: ClassVar[int] = 3

    points: np.ndarray
    clean: np.ndarray
    labels: np.ndarray
    T_world_sensor: np.ndarray

    def world(self, T: np.ndarray | None = None, *, clean: bool = False) -> np.ndarray:
        """(H, W, 3) the points in the world of ``T`` (default: the true pose)."""
        T = self.T_world_sensor if T is None else T
        p = self.clean if clean else self.points
        return p @ T[:3, :3].T + T[:3, 3]


def look_down(*, height: float, tilt_deg: float = 0.0, yaw_deg: float = 0.0) -> np.ndarray:
    """A camera pose ``height`` above the origin looking down, its optical axis tilted by
    ``tilt_deg`` about the camera's x axis, turned ``yaw_deg`` about world z."""
    down = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # camera x = world x, z = -z
    t = np.radians(tilt_deg)
    tilt = np.array([[1.0, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    y = np.radians(yaw_deg)
    yaw = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = yaw @ down @ tilt
    T[:3, 3] = yaw @ [0.0, 0.0, height]
    return T


def _slab(o: np.ndarray, d: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Ray parameters (P,) of the first hit on the box [low, high] (inf: none)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (low - o) / d, (high - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((near <= far) & (near > 0), near, np.inf)


def render(
    *,
    T_world_sensor: np.ndarray,
    boxes: Sequence[tuple[tuple[float, float], tuple[float, float, float], float]] = (),
    cylinders: Sequence[tuple[tuple[float, float], float, float]] = (),
    table: tuple[float, float] = (0.25, 0.2),
    wall: bool = True,
    floor: bool = True,
    noise: float = 0.001,
    shape: tuple[int, int] = (120, 160),
    focal: float = 150.0,
    seed: int = 0,
) -> Scene:
    """Ray cast the scene: the table |x| <= table[0], |y| <= table[1] at z = 0; ``boxes``
    ((x, y) centre, (lx, ly, lz) size, yaw deg) and upright ``cylinders`` ((x, y) centre,
    radius, height) standing on it; the floor z = -0.3; a wall x = table[0] + 0.01 from the
    floor to z = 0.15. Depth noise: Gaussian, ``noise`` m."""
    h, w = shape
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    rays = np.stack(
        [(cols - (w - 1) / 2) / focal, (rows - (h - 1) / 2) / focal, np.ones_like(rows)], -1
    )
    R, o = T_world_sensor[:3, :3], T_world_sensor[:3, 3]
    d = rays.reshape(-1, 3) @ R.T  # t along d is the depth
    hits = []
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / d[:, 2]
        p = o + t[:, None] * d
        inside = (np.abs(p[:, 0]) <= table[0]) & (np.abs(p[:, 1]) <= table[1])
        hits.append(np.where((t > 0) & inside, t, np.inf))
        t = (-0.3 - o[2]) / d[:, 2]
        hits.append(np.where((t > 0) & floor, t, np.inf))
        x = table[0] + 0.01
        t = (x - o[0]) / d[:, 0]
        p = o + t[:, None] * d
        on = (np.abs(p[:, 1]) <= table[1]) & (p[:, 2] >= -0.3) & (p[:, 2] <= 0.15)
        hits.append(np.where((t > 0) & on & wall, t, np.inf))
    for (cx, cy), (lx, ly, lz), yaw in boxes:
        a = np.radians(yaw)
        turn = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        local_o, local_d = turn @ (o - [cx, cy, 0.0]), d @ turn.T
        half = np.array([lx / 2, ly / 2])
        hits.append(_slab(local_o, local_d, np.r_[-half, 0.0], np.r_[half, lz]))
    for (cx, cy), radius, height in cylinders:
        q, e = o[:2] - [cx, cy], d[:, :2]
        a, b, c = np.sum(e * e, 1), 2 * e @ q, q @ q - radius**2
        with np.errstate(invalid="ignore", divide="ignore"):
            side = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
            z = o[2] + side * d[:, 2]
            side = np.where((side > 0) & (z >= 0) & (z <= height), side, np.inf)
            cap = (height - o[2]) / d[:, 2]
            p = o[:2] + cap[:, None] * e - [cx, cy]
            cap = np.where((cap > 0) & (np.sum(p * p, 1) <= radius**2), cap, np.inf)
        hits.append(np.minimum(np.nan_to_num(side, nan=np.inf), cap))
    all_hits = np.stack(hits, axis=1)
    depth = all_hits.min(axis=1)
    labels = np.where(np.isfinite(depth), np.argmin(all_hits, axis=1), NOTHING)
    depth = np.where(np.isfinite(depth), depth, np.nan).reshape(h, w)
    noisy = depth + np.random.default_rng(seed).normal(0.0, noise, depth.shape)
    clean = rays * depth[..., None]
    return Scene(rays * noisy[..., None], clean, labels.reshape(h, w), T_world_sensor)


@pytest.fixture(scope="session")
def tabletop() -> Callable[..., Scene]:
    """:func:`render`."""
    return render


@pytest.fixture(scope="session")
def camera_pose() -> Callable[..., np.ndarray]:
    """:func:`look_down`."""
    return look_down
