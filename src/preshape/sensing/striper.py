"""A simulated laser striper: orthographic range views of a mesh resting on the ground.

Each view casts one ray per pixel along +z of the sensor frame S (trimesh's ray casting, Embree
when installed) and keeps the first hit. As in a triangulation sensor, a hit is measured only if
the laser reaches it too: the laser sits on the +x_S side of the camera, its light travelling
along ``(-sin b, 0, cos b)`` in S for a baseline angle ``b``, and a second ray from every hit
towards the laser tells whether the spot is lit (laser shadow) while the first ray tells whether
the camera sees it (camera occlusion). Depths are quantised to ``levels`` levels spread over the
object's depth range in that view (the depths of its vertices along z_S), with optional Gaussian
noise measured in levels.

The table: the ground plane z = 0 is opaque and, with ``ground=True`` (the default), part of the
scan as a real striper sees it, but only where its depth falls inside the object's depth range
(the sensor's range window); those pixels carry the label ``GROUND_LABEL`` so that segmentation
can drop them. The ground also blocks laser light from below.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.errors import SensingError
from preshape.sensing.objects import ProceduralObject
from preshape.sensing.resting import place_on_ground
from preshape.sensing.scan import (
    GROUND_LABEL,
    NO_LABEL,
    RangeScan,
    ScanSet,
    check_transform,
    grid_shape,
)

#: Default baseline angle between the camera rays and the laser light (rad): 30 degrees.
DEFAULT_BASELINE = float(np.radians(30.0))
# Shadow rays start this far (m) off the surface so they do not hit the triangle they leave.
_SHADOW_OFFSET = 1e-6


def view_poses(
    centre: ArrayLike,
    *,
    count: int = 2,
    elevation: float = np.pi / 4,
    distance: float = 0.5,
) -> tuple[FloatArray, ...]:
    """Sensor poses ``T_world_sensor`` (4, 4) looking down at ``elevation`` (rad) at ``centre``
    (3,) m from ``distance`` m away, spread evenly in azimuth: with two, from opposite sides.

    View k looks along ``(cos e cos a, cos e sin a, -sin e)`` with azimuth ``a = 2 pi k / count``
    (view 0 from the -x side); x_S is horizontal, y_S = z_S x x_S.
    """
    if count < 1:
        raise SensingError(f"the number of views must be at least 1, got {count}")
    if not 0 < elevation <= np.pi / 2:
        raise SensingError(f"elevation must be in (0, pi/2] rad (looking down), got {elevation}")
    c = np.asarray(centre, dtype=np.float64)
    poses = []
    for k in range(count):
        a = 2 * np.pi * k / count
        z = np.array(
            [np.cos(elevation) * np.cos(a), np.cos(elevation) * np.sin(a), -np.sin(elevation)]
        )
        x = np.array([-np.sin(a), np.cos(a), 0.0])
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = c - distance * z
        poses.append(T)
    return tuple(poses)


def scan_object(obj: ProceduralObject, **options: Any) -> ScanSet:
    """:func:`scan_mesh` of a procedural object with its face labels (same keyword options)."""
    return scan_mesh(obj.mesh, face_labels=obj.face_labels, source=obj.name, **options)


def scan_mesh(
    mesh: trimesh.Trimesh,
    *,
    views: Sequence[ArrayLike] | None = None,
    n_views: int = 2,
    pixel: float = 1e-3,
    levels: int | None = 256,
    noise: float = 0.0,
    seed: int = 0,
    baseline: float = DEFAULT_BASELINE,
    face_labels: ArrayLike | None = None,
    ground: bool = True,
    margin: float = 5e-3,
    source: str = "",
) -> ScanSet:
    """Range views of ``mesh`` (metres) as the simulated striper takes them.

    Args:
        mesh: any triangle mesh; put on the ground first (see :func:`place_on_ground`).
        views: sensor poses ``T_world_sensor`` (4, 4), each looking down; default
            :func:`view_poses` at the object's centre (views at 45 degrees).
        n_views: how many default views (ignored when ``views`` is given).
        pixel: grid spacing in x_S and y_S (m).
        levels: depth levels over the object's depth range, or None for exact depths.
        noise: standard deviation of Gaussian depth noise, in levels.
        seed: seed of the noise.
        baseline: angle between camera rays and laser light (rad), in [0, pi/2).
        face_labels: (F,) int, true surface id per face; gives each view's ``labels``.
        ground: whether the table z = 0 is scanned (labelled ``GROUND_LABEL``).
        margin: extra border (m) around the object's outline in every view.
        source: description stored in the scan set.

    Returns:
        A :class:`ScanSet` with one :class:`RangeScan` per view and ``T_world_object``.
    """
    if not (np.isfinite(pixel) and pixel > 0):
        raise SensingError(f"pixel must be a positive size in metres, got {pixel}")
    if levels is not None and levels < 2:
        raise SensingError(f"levels must be at least 2 (or None for exact depths), got {levels}")
    if not (np.isfinite(noise) and noise >= 0):
        raise SensingError(f"noise must be zero or a positive number of levels, got {noise}")
    if noise > 0 and levels is None:
        raise SensingError("noise is measured in depth levels; give levels as well")
    if not 0 <= baseline < np.pi / 2:
        raise SensingError(f"baseline must be an angle in [0, pi/2) rad, got {baseline}")
    if not (np.isfinite(margin) and margin >= 0):
        raise SensingError(f"margin must be zero or positive (m), got {margin}")
    labels_of_face = None
    if face_labels is not None:
        labels_of_face = np.asarray(face_labels, dtype=np.int64)
        if labels_of_face.shape != (len(mesh.faces),):
            raise SensingError(
                f"face_labels must have one label per face ({len(mesh.faces)},), "
                f"got {labels_of_face.shape}"
            )
    world, T_world_object = place_on_ground(mesh)
    poses = (
        view_poses(world.bounds.mean(axis=0), count=n_views)
        if views is None
        else tuple(np.asarray(T, dtype=np.float64) for T in views)
    )
    rng = np.random.default_rng(seed)
    sensor = _Sensor(pixel, levels, noise, baseline, ground, margin)
    scans = tuple(
        _scan_view(world, T, view_id=k, sensor=sensor, rng=rng, labels_of_face=labels_of_face)
        for k, T in enumerate(poses)
    )
    return ScanSet(scans, T_world_object=T_world_object, source=source)


@dataclass(frozen=True)
class _Sensor:
    """The striper's validated settings (see :func:`scan_mesh`)."""

    pixel: float
    levels: int | None
    noise: float
    baseline: float
    ground: bool
    margin: float


def _scan_view(
    mesh: trimesh.Trimesh,
    T: FloatArray,
    *,
    view_id: int,
    sensor: _Sensor,
    rng: np.random.Generator,
    labels_of_face: IntArray | None,
) -> RangeScan:
    check_transform(f"view {view_id} pose", T)
    pixel, levels, ground, margin = sensor.pixel, sensor.levels, sensor.ground, sensor.margin
    R, t = T[:3, :3], T[:3, 3]
    direction = R[:, 2]
    if ground and direction[2] >= 0:
        raise SensingError(
            f"view {view_id} looks along {np.round(direction, 3).tolist()}; with the ground "
            "scanned, every view must look down (negative world z component)"
        )
    local = (mesh.vertices - t) @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    # Half a pixel off the outline, so that rays do not graze the object's extreme edges exactly.
    origin = lo[:2] - margin - pixel / 2
    h, w = grid_shape(
        hi[:2] - origin + margin,
        pixel,
        what=f"view {view_id}",
        hint=" (are the pixel size and the mesh in metres?)",
    )
    depth_min, depth_max = float(lo[2]), float(hi[2])
    start = depth_min - max(margin, pixel)

    rows, cols = np.mgrid[0:h, 0:w]
    xs = origin[0] + cols.ravel() * pixel
    ys = origin[1] + rows.ravel() * pixel
    ray_origins = np.column_stack([xs, ys, np.full(xs.shape, start)]) @ R.T + t
    ray_dirs = np.broadcast_to(direction, ray_origins.shape)

    tri = np.asarray(mesh.ray.intersects_first(ray_origins, ray_dirs), dtype=np.int64)
    on_mesh = tri >= 0
    # Exact distance to the hit triangle's plane in float64 (Embree works in float32).
    normals = np.zeros_like(ray_origins)
    normals[on_mesh] = mesh.face_normals[tri[on_mesh]]
    corner = mesh.triangles[tri[on_mesh], 0]
    dist = np.full(len(tri), np.nan)
    dist[on_mesh] = np.einsum("ij,ij->i", corner - ray_origins[on_mesh], normals[on_mesh]) / (
        normals[on_mesh] @ direction
    )
    on_ground = np.zeros_like(on_mesh)
    if ground:
        to_ground = -ray_origins[:, 2] / direction[2]
        depth_ground = start + to_ground
        tol = 1e-9
        on_ground = ~on_mesh & (depth_ground >= depth_min - tol) & (depth_ground <= depth_max + tol)
        dist[on_ground] = to_ground[on_ground]
        normals[on_ground] = (0.0, 0.0, 1.0)
    hit = on_mesh | on_ground

    towards_laser = R @ np.array([np.sin(sensor.baseline), 0.0, -np.cos(sensor.baseline)])
    points = ray_origins + dist[:, None] * direction
    lit = _laser_reaches(mesh, points, normals, hit, towards_laser, ground=ground)

    depth = start + dist
    step = 0.0
    if levels is not None:
        step = (depth_max - depth_min) / (levels - 1)
        if step <= 0:
            raise SensingError(f"view {view_id}: the mesh has no depth extent along the view")
        level = (depth - depth_min) / step
        if sensor.noise > 0:
            level = level + rng.normal(scale=sensor.noise, size=level.shape)
        level = np.clip(np.rint(np.nan_to_num(level)), 0, levels - 1)
        depth = depth_min + level * step
    depth = np.where(lit, depth, np.nan)

    labels = None
    if labels_of_face is not None:
        flat = np.full(len(tri), NO_LABEL, dtype=np.int64)
        flat[on_mesh & lit] = labels_of_face[tri[on_mesh & lit]]
        flat[on_ground & lit] = GROUND_LABEL
        labels = flat.reshape(h, w)
    return RangeScan(
        depth=depth.reshape(h, w),
        T_world_sensor=T,
        pixel_size=pixel,
        depth_step=step,
        view_id=view_id,
        origin=origin,
        labels=labels,
        depth_min=depth_min if levels is not None else 0.0,
    )


def _laser_reaches(
    mesh: trimesh.Trimesh,
    points: FloatArray,
    normals: FloatArray,
    hit: BoolArray,
    towards_laser: FloatArray,
    *,
    ground: bool,
) -> BoolArray:
    """(N,) bool: which hit ``points`` (N, 3) with surface ``normals`` (N, 3) the laser lights:
    facing it (else self-shadowed) and with nothing between them and it (else cast shadow)."""
    # Surfaces facing away from the laser are dark without casting a ray (it would cross them).
    lit = hit & (normals @ towards_laser > 0)
    if ground and towards_laser[2] < 0:
        lit[:] = False  # the laser shines from below the table
    candidates = np.flatnonzero(lit)
    shadow_origins = points[candidates] + _SHADOW_OFFSET * (normals[candidates] + towards_laser)
    blocked = mesh.ray.intersects_any(  # type: ignore[no-untyped-call]
        shadow_origins, np.broadcast_to(towards_laser, shadow_origins.shape)
    )
    lit[candidates[np.asarray(blocked, dtype=bool)]] = False
    return lit
