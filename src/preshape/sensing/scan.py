"""Range data values passed from sensing to segmentation.

A :class:`RangeScan` is one view: a grid of depths measured along the sensor's +z axis.
The sensor frame S has its rays along +z_S. For an orthographic sensor (the paper's laser
striper) pixel (row r, column c) looks along +z_S from ``(x, y) = origin + (c, r) * pixel_size``;
for a pinhole camera it looks through ``((c - cx) / fx, (r - cy) / fy, 1)``. A :class:`ScanSet`
is the views of one scene, with the pose the object was scanned in. A :class:`PointCloud` is
the fused world points with outward normals and per-point view ids that segmentation takes.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.errors import PreshapeError, SensingError

#: Label of a pixel or point with no known surface (no return, or real data).
NO_LABEL = -1
#: Label of a pixel or point on the ground plane z = 0 (the table) in simulated scans.
GROUND_LABEL = -2


#: Largest coordinate (m) of a point, a vertex, a depth or a sensor's position: a range
#: sensor for grasping measures metres, and coordinates far beyond overflow its arithmetic.
MAX_COORDINATE = 1e3


def check_coordinates(name: str, values: ArrayLike) -> None:
    """Refuse ``values`` (m) unless each is finite (NaN allowed: no return) and within
    ±:data:`MAX_COORDINATE`."""
    array = np.asarray(values, dtype=np.float64)
    if np.any(np.isinf(array)) or np.any(np.abs(array) > MAX_COORDINATE):
        worst = float(np.nanmax(np.abs(array)))
        raise SensingError(
            f"{name} reach {worst:.6g} m; accepted: finite values within ±{MAX_COORDINATE:g} m"
        )


#: Largest range grid the package makes (a simulated view, a point cloud's virtual view).
MAX_GRID_PIXELS = 4_000_000


def grid_shape(
    span: ArrayLike,
    pixel: float,
    *,
    what: str,
    error: type[PreshapeError] = SensingError,
    hint: str = "",
) -> tuple[int, int]:
    """(H, W) of a grid of spacing ``pixel`` (m) over ``span`` (x, y extents, m): each
    ``floor(extent / pixel) + 1``. One larger than :data:`MAX_GRID_PIXELS` (or not finite, as
    coordinates of 1e20 m give) raises ``error``; ``what`` names the grid, ``hint`` the cure."""
    cells = np.floor(np.asarray(span, dtype=np.float64)[::-1] / pixel) + 1.0
    if not np.all(np.isfinite(cells)) or float(np.prod(cells)) > MAX_GRID_PIXELS:
        raise error(
            f"{what} would need {cells[0]:.6g} x {cells[1]:.6g} pixels at {pixel:g} m; "
            f"accepted: at most {MAX_GRID_PIXELS}{hint}"
        )
    return int(cells[0]), int(cells[1])


def check_transform(name: str, T: FloatArray, *, tolerance: float = 1e-6) -> None:
    """Refuse ``T`` unless it is a finite 4x4 rigid transform: a proper rotation (orthonormal
    within ``tolerance``, determinant +1, not a mirror) and the last row 0 0 0 1."""
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise SensingError(f"{name} must be a finite 4x4 matrix, got shape {T.shape}")
    check_coordinates(f"{name}'s translation", T[:3, 3])
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=tolerance) or not np.allclose(
        T[3], [0.0, 0.0, 0.0, 1.0]
    ):
        raise SensingError(
            f"{name} must be a rigid transform (orthonormal rotation, last row 0 0 0 1)"
        )
    if np.linalg.det(R) < 0:
        raise SensingError(f"{name} must be a proper rotation (determinant +1), not a mirror")


#: Bound (pixels) of a pinhole camera's focal lengths and principal point.
MAX_INTRINSIC = 1e6


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels: focal lengths ``fx, fy`` in [1, :data:`MAX_INTRINSIC`]
    and principal point ``cx, cy`` within ±:data:`MAX_INTRINSIC` (any real camera's are)."""

    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise SensingError(f"intrinsics {name} must be a number, got {value!r}")
            low = 1.0 if name in ("fx", "fy") else -MAX_INTRINSIC
            if not low <= float(value) <= MAX_INTRINSIC:
                raise SensingError(
                    f"intrinsics {name} must be a number of pixels in [{low:g}, "
                    f"{MAX_INTRINSIC:g}], got {value!r}"
                )


@dataclass(frozen=True, eq=False)
class RangeScan:
    """One range view.

    Attributes:
        depth: (H, W) float, metres along +z_S; NaN where the sensor got no return.
        T_world_sensor: (4, 4) float, sensor frame to world.
        pixel_size: spacing of an orthographic grid in x_S and y_S (m); ignored for pinhole.
        depth_step: depth quantisation step (m); 0 for unquantised depths.
        view_id: index of this view within its scan set.
        intrinsics: pinhole intrinsics, or None for an orthographic sensor.
        origin: (2,) float, x_S and y_S of pixel (0, 0) of an orthographic grid (m).
        labels: (H, W) int, true surface id per pixel when known (simulated data):
            ``NO_LABEL`` (-1) where invalid, ``GROUND_LABEL`` (-2) on the table.
        depth_min: depth of quantisation level 0 (m), so that the level of a pixel is
            ``(depth - depth_min) / depth_step``; 0 for unquantised depths.
    """

    depth: FloatArray
    T_world_sensor: FloatArray
    pixel_size: float = 1e-3
    depth_step: float = 0.0
    view_id: int = 0
    intrinsics: Intrinsics | None = None
    origin: FloatArray = field(default_factory=lambda: np.zeros(2))
    labels: IntArray | None = None
    depth_min: float = 0.0

    def __post_init__(self) -> None:
        depth = np.asarray(self.depth, dtype=np.float64)
        if depth.ndim != 2 or min(depth.shape) < 1:
            raise SensingError(f"depth must be a 2-D (H, W) grid, got shape {depth.shape}")
        if np.any(np.isinf(depth)):
            raise SensingError("depth holds infinite values; use NaN for pixels with no return")
        check_coordinates("depths", depth)
        T = np.asarray(self.T_world_sensor, dtype=np.float64)
        check_transform("T_world_sensor", T)
        if self.intrinsics is None and not 0 < self.pixel_size < math.inf:
            raise SensingError(f"pixel_size must be a positive number, got {self.pixel_size}")
        if not 0 <= self.depth_step < math.inf:
            raise SensingError(f"depth_step must be zero or positive, got {self.depth_step}")
        if not np.isfinite(self.depth_min):
            raise SensingError(f"depth_min must be finite, got {self.depth_min}")
        check_coordinates(
            "pixel_size, depth_step and depth_min",
            [self.pixel_size, self.depth_step, self.depth_min],
        )
        origin = np.asarray(self.origin, dtype=np.float64)
        if origin.shape != (2,) or not np.all(np.isfinite(origin)):
            raise SensingError(f"origin must be 2 finite numbers, got {origin.tolist()}")
        check_coordinates("origin", origin)
        h, w = depth.shape
        if self.intrinsics is None:
            corners = origin + np.array([w - 1, h - 1]) * self.pixel_size
        else:
            # The rays' widest spread in x and y at the farthest depth.
            k = self.intrinsics
            far = float(np.nanmax(np.abs(depth))) if np.isfinite(depth).any() else 0.0
            corners = far * np.array(
                [max(k.cx, w - 1 - k.cx) / k.fx, max(k.cy, h - 1 - k.cy) / k.fy]
            )
        check_coordinates("the grid's x and y", corners)
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "T_world_sensor", T)
        object.__setattr__(self, "origin", origin)
        if self.labels is not None:
            labels = np.asarray(self.labels, dtype=np.int64)
            if labels.shape != depth.shape:
                raise SensingError(
                    f"labels must have the depth grid's shape {depth.shape}, got {labels.shape}"
                )
            object.__setattr__(self, "labels", labels)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the grid."""
        h, w = self.depth.shape
        return int(h), int(w)

    @property
    def valid(self) -> BoolArray:
        """(H, W) bool, True where the sensor got a return."""
        return np.isfinite(self.depth)

    def points_sensor(self) -> FloatArray:
        """(H, W, 3) float, every pixel's point in the sensor frame (NaN where invalid)."""
        h, w = self.shape
        rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
        if self.intrinsics is None:
            x = self.origin[0] + cols * self.pixel_size
            y = self.origin[1] + rows * self.pixel_size
        else:
            k = self.intrinsics
            x = (cols - k.cx) / k.fx * self.depth
            y = (rows - k.cy) / k.fy * self.depth
        x = np.where(self.valid, x, np.nan)
        y = np.where(self.valid, y, np.nan)
        return np.stack([x, y, self.depth], axis=-1)

    def points_world(self) -> FloatArray:
        """(H, W, 3) float, every pixel's point in the world frame (NaN where invalid)."""
        p = self.points_sensor()
        R = self.T_world_sensor[:3, :3]
        t = self.T_world_sensor[:3, 3]
        out: FloatArray = p @ R.T + t
        return out


@dataclass(frozen=True, eq=False)
class ScanSet:
    """The views of one scene.

    Attributes:
        views: the range views, ``views[i].view_id == i``.
        T_world_object: (4, 4) float, the pose the object was scanned in (object to world),
            or None when the input was not a mesh.
        source: a short human-readable description of where the data came from.
    """

    views: tuple[RangeScan, ...]
    T_world_object: FloatArray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if not self.views:
            raise SensingError("a scan set needs at least one view, got none")
        for i, view in enumerate(self.views):
            if view.view_id != i:
                raise SensingError(
                    f"view {i} has view_id {view.view_id}; ids must be 0..N-1 in order"
                )
        if self.T_world_object is not None:
            T = np.asarray(self.T_world_object, dtype=np.float64)
            check_transform("T_world_object", T)
            object.__setattr__(self, "T_world_object", T)


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Fused world points with outward normals, the input of segmentation.

    Attributes:
        points: (N, 3) float, world frame (m).
        normals: (N, 3) float, unit outward surface normals (pointing towards the sensor side).
        view_ids: (N,) int, the view each point came from.
        labels: (N,) int, true surface id per point (-1: none), when known.
        pixels: (N, 2) int, (row, column) of each point in its view's grid, for organised input;
            None for an unorganised cloud.
    """

    points: FloatArray
    normals: FloatArray
    view_ids: IntArray
    labels: IntArray | None = None
    pixels: IntArray | None = None

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=np.float64)
        normals = np.asarray(self.normals, dtype=np.float64)
        view_ids = np.asarray(self.view_ids, dtype=np.int64)
        n = len(points)
        if points.ndim != 2 or points.shape[1] != 3:
            raise SensingError(f"points must have shape (N, 3), got {points.shape}")
        if normals.shape != points.shape:
            raise SensingError(
                f"normals must have the points' shape {points.shape}, got {normals.shape}"
            )
        if view_ids.shape != (n,):
            raise SensingError(f"view_ids must have shape ({n},), got {view_ids.shape}")
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
            raise SensingError("points and normals must be finite (drop invalid pixels first)")
        check_coordinates("points", points)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "normals", normals)
        object.__setattr__(self, "view_ids", view_ids)
        for name, shape in (("labels", (n,)), ("pixels", (n, 2))):
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(value, dtype=np.int64)
                if arr.shape != shape:
                    raise SensingError(f"{name} must have shape {shape}, got {arr.shape}")
                object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.points)
