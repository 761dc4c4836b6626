"""The support plane (the table) fitted in range data, and the world frame levelled on it.

:func:`fit_support_plane` finds the dominant plane facing ``up`` by RANSAC: hypotheses from
point triples drawn near each other in a subsample (so that all three lie on one surface
even where the table is a fifth of the view), scored on that subsample by the points within
``threshold`` of the plane less a quarter of those more than ``below`` under it (a support
has the scene on its upper side; a box's top or a tilted guess has much of it underneath);
the best few are refined by least squares over their inliers in a larger subsample until
these no longer change and compared again, and the winner is refitted to its inliers among
every point. :func:`level` turns that plane into the world frame of ``docs/design.md`` — z the
table's normal, the table z = 0 — correcting a given camera pose or building one, and
reports the correction and the :class:`TableWarning` s a user should see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray, read_only
from preshape.errors import SensingError
from preshape.sensing.scan import check_coordinates, check_transform

#: Distance (m) of a point from the plane within which it is on the table.
TABLE_THRESHOLD = 0.004
#: Depth (m) under the table beyond which a point is "far below" it: warned about, and
#: counted against a plane hypothesis.
BELOW_TABLE = 0.01
#: Largest angle (rad) between a given pose's up axis and the table's fitted normal that
#: :func:`level` corrects; beyond it the pose is refused.
MAX_POSE_TILT = math.radians(10.0)
#: Height (m) of the table in a given pose beyond which :func:`level` warns.
MAX_TABLE_SHIFT = 0.01

_SAMPLE = 2048  # points that score the hypotheses
_HYPOTHESES = 256
_NEIGHBOURS = 64  # a seed's partners are drawn from its nearest points in the subsample
_REFINEMENTS = 10
_REFINE_SAMPLE = 8192  # points of the refinements before the last
_CANDIDATES = 4  # hypotheses refined
# A point far under a plane counts against it by this much: enough that a box's top, with
# most of the scene under it, loses to the table; little enough that a table still wins
# over a floor seen beyond it unless the floor holds 4/5 of the table's points or more.
_BELOW_WEIGHT = 0.25


@dataclass(frozen=True, eq=False)
class PlaneFit:
    """A fitted plane ``{p : normal . p = offset}`` in the frame of the points it was fitted to.

    Attributes:
        normal: (3,) float, unit normal pointing up (towards the sensor's side).
        offset: the plane's signed distance from the frame's origin along ``normal`` (m).
        inlier_fraction: the fraction of the valid points within ``threshold`` of the plane.
        rms: root mean square distance of those inliers from the plane (m).
        threshold: the inlier distance used (m).
    """

    normal: FloatArray
    offset: float
    inlier_fraction: float
    rms: float
    threshold: float

    def heights(self, points: FloatArray) -> FloatArray:
        """(...) float, the signed height (m) of ``points`` (..., 3) above the plane."""
        out: FloatArray = points @ self.normal - self.offset
        return out

    def transformed(self, T: FloatArray) -> PlaneFit:
        """The same plane in another frame: ``T`` (4, 4) maps this frame's points to that one."""
        normal = T[:3, :3] @ self.normal
        return PlaneFit(
            normal=read_only(normal),
            offset=float(self.offset + normal @ T[:3, 3]),
            inlier_fraction=self.inlier_fraction,
            rms=self.rms,
            threshold=self.threshold,
        )


def _valid_points(points: ArrayLike) -> FloatArray:
    """The rows (N, 3) of ``points`` (..., 3) without a NaN (a grid's no-return pixels)."""
    array = np.asarray(points, dtype=np.float64)
    if array.ndim < 2 or array.shape[-1] != 3:
        raise SensingError(f"points must have shape (N, 3) or (H, W, 3), got {array.shape}")
    check_coordinates("points", array)  # NaN allowed, infinities refused
    flat = array.reshape(-1, 3)
    # A row with a NaN has a NaN sum (faster than any() over rows).
    valid: FloatArray = flat[~np.isnan(flat[:, 0] + flat[:, 1] + flat[:, 2])]
    if len(valid) < 3:
        raise SensingError(
            f"a support plane needs at least 3 valid points, got {len(valid)}; "
            "accepted: a cloud or grid with finite points on the table"
        )
    return valid


def _unit(vector: ArrayLike, name: str) -> FloatArray:
    """``vector`` (3,) made unit, refused (naming it ``name``) unless finite and not zero."""
    v = np.asarray(vector, dtype=np.float64)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if not (math.isfinite(norm) and norm > 0):
        raise SensingError(f"{name} must be 3 finite numbers, not all zero, got {v.tolist()}")
    out: FloatArray = v / norm
    return out


def _hypotheses(
    sample: FloatArray, up: FloatArray, max_tilt: float, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """Unit normals (K, 3), turned up, and offsets (K,) of planes through local triples of
    ``sample``, those within ``max_tilt`` of ``up``."""
    k = min(_NEIGHBOURS, len(sample) - 1)
    seeds = rng.integers(len(sample), size=_HYPOTHESES)
    _, near = cKDTree(sample).query(sample[seeds], k=k + 1)
    near = np.atleast_2d(near)
    picks = rng.integers(1, k + 1, size=(_HYPOTHESES, 2))
    first = sample[seeds]
    second = sample[near[np.arange(_HYPOTHESES), picks[:, 0]]]
    third = sample[near[np.arange(_HYPOTHESES), picks[:, 1]]]
    normals = np.cross(second - first, third - first)
    length = np.linalg.norm(normals, axis=1)
    keep = length > 1e-12
    normals = normals[keep] / length[keep, None]
    normals *= np.where(normals @ up < 0, -1.0, 1.0)[:, None]
    upright = normals @ up >= math.cos(max_tilt)
    normals = normals[upright]
    offsets: FloatArray = np.einsum("ij,ij->i", normals, first[keep][upright])
    return normals, offsets


def _least_squares(points: FloatArray, up: FloatArray) -> tuple[FloatArray, float]:
    """The plane (unit normal turned up, offset) of least squares through ``points`` (N, 3)."""
    centre = points.mean(axis=0)
    centred = points - centre
    _, vectors = np.linalg.eigh(centred.T @ centred)
    normal: FloatArray = vectors[:, 0] * (1.0 if vectors[:, 0] @ up >= 0 else -1.0)
    return normal, float(normal @ centre)


def _support_score(
    points: FloatArray, normals: FloatArray, offsets: FloatArray, threshold: float, below: float
) -> FloatArray:
    """(K,) per plane (``normals`` (K, 3), ``offsets`` (K,)): the points (N, 3) within
    ``threshold`` of it less :data:`_BELOW_WEIGHT` of those more than ``below`` under it."""
    residuals = points @ normals.T - offsets
    within = np.count_nonzero(np.abs(residuals) < threshold, axis=0)
    out: FloatArray = within - _BELOW_WEIGHT * np.count_nonzero(residuals < -below, axis=0)
    return out


def _refined(
    points: FloatArray, normal: FloatArray, offset: float, threshold: float, up: FloatArray
) -> tuple[FloatArray, float]:
    """The plane refitted to its inliers among ``points`` (N, 3) until they stay the same."""
    inliers = np.abs(points @ normal - offset) < threshold
    for _ in range(_REFINEMENTS):
        if np.count_nonzero(inliers) < 3:
            break
        normal, offset = _least_squares(points[inliers], up)
        again = np.abs(points @ normal - offset) < threshold
        if np.array_equal(again, inliers):
            break
        inliers = again
    return normal, offset


def fit_support_plane(
    points: ArrayLike,
    *,
    up: ArrayLike = (0.0, 0.0, 1.0),
    threshold: float = TABLE_THRESHOLD,
    below: float = BELOW_TABLE,
    max_tilt: float = math.radians(45.0),
    seed: int = 0,
) -> PlaneFit:
    """The support plane of ``points`` (N, 3) or (H, W, 3), m (non-finite rows ignored).

    The plane faces ``up`` (3,): world +z for world points, the sensor's side (-z of a camera
    looking at the table) for sensor points; its normal lies within ``max_tilt`` (rad) of
    ``up``. ``threshold`` (m) is the inlier distance and ``below`` (m) the depth under a plane
    at which a point counts against it. Deterministic for a given ``seed``; the order of the
    points (or the seed) moves the result only through the subsamples that find it, far less
    than the noise: the last fit is by least squares over every inlier.
    """
    return _fit(_valid_points(points), up, threshold, below, max_tilt, seed)[0]


def _fit(
    valid: FloatArray, up: ArrayLike, threshold: float, below: float, max_tilt: float, seed: int
) -> tuple[PlaneFit, FloatArray]:
    """:func:`fit_support_plane` of the valid points (N, 3), and their heights (N,) m."""
    up_unit = _unit(up, "up")
    if not (0 < threshold < below):
        raise SensingError(
            f"threshold must be positive and less than below ({below:g} m), got {threshold:g}"
        )
    if not 0 < max_tilt <= math.pi / 2:
        raise SensingError(f"max_tilt must be in (0, pi/2] rad, got {max_tilt:g}")
    rng = np.random.default_rng(seed)
    sample = valid[rng.integers(len(valid), size=_SAMPLE)] if len(valid) > _SAMPLE else valid
    normals, offsets = _hypotheses(sample, up_unit, max_tilt, rng)
    if not len(normals):
        raise SensingError(
            f"no plane within {math.degrees(max_tilt):.0f} deg of up {up_unit.round(3).tolist()} "
            "through the points; accepted: a view of a table facing the sensor"
        )
    # The best few hypotheses, each refined on a larger subsample to convergence (local
    # triples give rough normals), compete again; the winner is refitted to every point.
    larger = valid[rng.integers(len(valid), size=_REFINE_SAMPLE)]
    best = np.argsort(-_support_score(sample, normals, offsets, threshold, below))
    refined = [
        _refined(larger, normals[i], float(offsets[i]), threshold, up_unit)
        for i in best[:_CANDIDATES]
    ]
    candidates = np.array([normal for normal, _ in refined])
    scores = _support_score(
        larger, candidates, np.array([offset for _, offset in refined]), threshold, below
    )
    normal, offset = refined[int(np.argmax(scores))]
    normal, offset = _least_squares(valid[np.abs(valid @ normal - offset) < threshold], up_unit)
    distances = valid @ normal - offset
    inliers = np.abs(distances) < threshold
    count = int(np.count_nonzero(inliers))
    plane = PlaneFit(
        normal=read_only(normal),
        offset=offset,
        inlier_fraction=count / len(valid),
        rms=float(np.sqrt(np.mean(distances[inliers] ** 2))) if count else 0.0,
        threshold=threshold,
    )
    return plane, distances


@dataclass(frozen=True)
class FrameCorrection:
    """How :func:`level` moved a given pose's world frame onto the table.

    Attributes:
        tilt: the angle (rad) between the pose's up axis and the table's fitted normal.
        shift: the height (m) added below the camera: minus the table's height there in the
            given pose.
    """

    tilt: float
    shift: float

    @property
    def tilt_degrees(self) -> float:
        """``tilt`` in degrees, for reports."""
        return math.degrees(self.tilt)


class TableWarningKind(Enum):
    """What a :class:`TableWarning` is about."""

    BELOW_TABLE = "below table"
    TABLE_OFF_ZERO = "table off zero"


@dataclass(frozen=True)
class TableWarning:
    """Something about the table a user should see: its ``kind``; for ``BELOW_TABLE``,
    ``count`` points (``fraction`` of the valid ones) more than ``limit`` (m) under the
    table; for ``TABLE_OFF_ZERO``, the table at height ``value`` (m) and tilted ``tilt``
    (rad) in the given pose, more than ``limit`` from z = 0."""

    kind: TableWarningKind
    limit: float
    count: int = 0
    fraction: float = 0.0
    value: float = 0.0
    tilt: float = 0.0

    @property
    def message(self) -> str:
        """One line for the CLI."""
        if self.kind is TableWarningKind.BELOW_TABLE:
            return (
                f"{self.count} points ({self.fraction:.1%}) lie more than "
                f"{self.limit * 1e3:.0f} mm below the table (floor, or a wrong table?)"
            )
        return (
            f"the given pose puts the table at z = {self.value * 1e3:.1f} mm, tilted "
            f"{math.degrees(self.tilt):.1f} deg; the world frame was moved onto the table"
        )


@dataclass(frozen=True, eq=False)
class Levelled:
    """The world frame on the table (:func:`level`).

    Attributes:
        T_world_sensor: (4, 4) float, sensor to the levelled world: z along the table's
            normal, the table z = 0.
        plane: the table fitted in the sensor frame.
        correction: how a given pose was corrected; None when the frame was built.
        warnings: what a user should see, in the order of :class:`TableWarningKind`.
    """

    T_world_sensor: FloatArray
    plane: PlaneFit
    correction: FrameCorrection | None
    warnings: tuple[TableWarning, ...]

    @property
    def plane_world(self) -> PlaneFit:
        """The table in the levelled world frame: normal +z, offset 0 (to rounding)."""
        return self.plane.transformed(self.T_world_sensor)


def _rotation_onto_z(normal: FloatArray) -> FloatArray:
    """(3, 3) the least rotation taking unit ``normal`` to +z (Rodrigues' formula)."""
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    s, c = float(np.linalg.norm(axis)), float(normal[2])
    if s < 1e-15:
        return np.eye(3)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    out: FloatArray = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    return out


def _heading_axis(R_world_sensor: FloatArray) -> FloatArray:
    """The sensor's x axis in the world, or its y axis when x is nearer vertical."""
    axes = R_world_sensor[:, :2]
    column = int(np.argmin(np.abs(axes[2])))
    out: FloatArray = axes[:, column]
    return out


def _about_z(angle: float) -> FloatArray:
    """(3, 3) the rotation by ``angle`` (rad) about +z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _corrected(T: FloatArray, plane: PlaneFit) -> tuple[FloatArray, FrameCorrection]:
    """The given pose ``T`` (4, 4) moved onto ``plane`` (sensor frame), keeping the heading
    of the sensor's horizontal axis and the point of the table below the camera in x, y."""
    R, t = T[:3, :3], T[:3, 3]
    normal = R @ plane.normal
    foot = R @ (plane.offset * plane.normal) + t  # the table below the camera, given world
    tilt = math.acos(float(np.clip(normal[2], -1.0, 1.0)))
    turn = _rotation_onto_z(normal)
    before, after = _heading_axis(R), turn @ _heading_axis(R)
    angle = math.atan2(before[1], before[0]) - math.atan2(after[1], after[0])
    turn = _about_z(angle) @ turn
    out = np.eye(4)
    # The nearest rotation: a pose read from a file is orthonormal only to its digits.
    u, _, vt = np.linalg.svd(turn @ R)
    out[:3, :3] = u @ vt
    out[:3, 3] = turn @ (t - foot) + [foot[0], foot[1], 0.0]
    return out, FrameCorrection(tilt=tilt, shift=-float(foot[2]))


def _built(plane: PlaneFit) -> FloatArray:
    """The pose whose world has z the table's normal, x the sensor's x axis (or its y axis,
    if x is nearer the normal) laid on the table, and its origin on the table below the
    camera."""
    z = plane.normal
    axis = np.array([0.0, 1.0, 0.0]) if abs(z[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    x = axis - (axis @ z) * z
    x /= np.linalg.norm(x)
    R_sensor_world = np.column_stack([x, np.cross(z, x), z])
    out = np.eye(4)
    out[:3, :3] = R_sensor_world.T
    out[:3, 3] = -R_sensor_world.T @ (plane.offset * z)
    return out


def level(
    points_sensor: ArrayLike,
    *,
    T_world_sensor: ArrayLike | None = None,
    max_pose_tilt: float = MAX_POSE_TILT,
    max_shift: float = MAX_TABLE_SHIFT,
    below: float = BELOW_TABLE,
    threshold: float = TABLE_THRESHOLD,
    seed: int = 0,
) -> Levelled:
    """The world frame on the table seen in ``points_sensor`` (N, 3) or (H, W, 3), m, in the
    sensor frame (non-finite rows ignored).

    With ``T_world_sensor`` (4, 4), the table is sought within 45 deg of the pose's up axis;
    a pose whose up axis is more than ``max_pose_tilt`` (rad) from the fitted normal raises
    :class:`SensingError`; otherwise the pose is corrected by the least tilt that makes z the
    normal, turned back about z to keep the heading of the sensor's x axis, and shifted so
    that the table is z = 0, the point below the camera keeping its x, y. Without a pose
    (the table sought within 45 deg of the sensor's -z), the frame is built: z the normal, x
    the sensor's x axis laid on the table, the origin on the table below the camera.

    Warnings: points more than ``below`` (m) under the table; a given pose whose table is
    more than ``max_shift`` (m) from z = 0 below the camera.
    """
    valid = _valid_points(points_sensor)
    T = None if T_world_sensor is None else np.asarray(T_world_sensor, dtype=np.float64)
    if T is not None:
        check_transform("T_world_sensor", T)
    up = np.array([0.0, 0.0, -1.0]) if T is None else T[:3, :3].T @ [0.0, 0.0, 1.0]
    plane, heights = _fit(valid, up, threshold, below, math.radians(45.0), seed)
    warnings = []
    far = int(np.count_nonzero(heights < -below))
    if far:
        warnings.append(
            TableWarning(
                TableWarningKind.BELOW_TABLE, limit=below, count=far, fraction=far / len(valid)
            )
        )
    if T is None:
        return Levelled(read_only(_built(plane)), plane, None, tuple(warnings))
    corrected, correction = _corrected(T, plane)
    if correction.tilt > max_pose_tilt:
        raise SensingError(
            f"T_world_sensor: its up axis is {correction.tilt_degrees:.1f} deg from the table's "
            f"normal fitted in the data (the table {-correction.shift * 1e3:.1f} mm high below "
            f"the camera); accepted: at most {math.degrees(max_pose_tilt):.1f} deg"
        )
    if abs(correction.shift) > max_shift:
        warnings.append(
            TableWarning(
                TableWarningKind.TABLE_OFF_ZERO,
                limit=max_shift,
                value=-correction.shift,
                tilt=correction.tilt,
            )
        )
    return Levelled(read_only(corrected), plane, correction, tuple(warnings))
