"""Synthetic tabletop depth images for the table and isolation tests: a pinhole camera over a
table (z = 0) with boxes and upright cylinders on it, a floor below and a wall beyond, ray
cast exactly with numpy."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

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
