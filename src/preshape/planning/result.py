"""The planner's values: grasps, failures and the plan of one object for one task."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from preshape.arrays import FloatArray, IntArray
from preshape.hand import ROLES, Hand, Preshape, Strategy
from preshape.planning.reasons import FailureKind, NoGrasp, NoSets, Note, RecordedReason
from preshape.planning.sets import FeatureLike, GraspingSet
from preshape.sensing.scan import Intrinsics, RangeScan, ScanSet


@dataclass(frozen=True, eq=False)
class JointState:
    """A hand configuration: ``joints`` (n_digits, n_joints) radians in the hand's digit order
    and the fingers' ``abduction`` (radians)."""

    joints: FloatArray
    abduction: float


@dataclass(frozen=True, eq=False)
class Contact:
    """Where a digit touches the object: ``point`` (3,) m and outward unit ``normal`` (3,),
    world frame, on feature ``feature``; ``link`` is the index of the touching link
    (``n_joints`` for the fingertip sphere)."""

    digit: str
    point: FloatArray
    normal: FloatArray
    feature: int
    link: int


@dataclass(frozen=True)
class Closure:
    """Closure distances (m) per role (``thumb``, ``finger1``, ``finger2``): ``projected``, in
    the aperture plane from the fitted preshape's tips to where their closure lines meet the
    features, and ``actual``, the tips' path lengths along the chosen trajectory from the
    expanded preshape to contact. ``projected_total`` and ``actual_total`` are the root sums
    of squares."""

    projected: Mapping[str, float]
    actual: Mapping[str, float]
    projected_total: float
    actual_total: float


@dataclass(frozen=True)
class Leeway:
    """Margins of a grasp: ``clearance`` (m) of the expanded preshape from the object, the
    ``wrist_error`` (m, the box half-widths) every trajectory check passed under, and
    ``travel`` (rad), the least driver travel a digit has left beyond its contact."""

    clearance: float
    wrist_error: tuple[float, float, float]
    travel: float


@dataclass(frozen=True)
class Quality:
    """Stability of the contacts: ``min_friction`` (the least friction coefficient for
    equilibrium in the best-fit plane of the contacts, as the paper analyses it; ``inf`` when
    none), ``force_closure`` (3-D, at ``friction``) and the Ferrari–Canny ``epsilon`` (L1, 3-D,
    at ``friction``)."""

    min_friction: float
    force_closure: bool
    epsilon: float
    friction: float


@dataclass(frozen=True, eq=False)
class Grasp:
    """One planned grasp (every field of the plan file's grasp entries).

    ``wrist_pose`` is ``T_world_palm`` (4, 4); ``joints`` has ``preshape``, ``expanded`` and
    ``grasp`` states; ``trajectories`` notes, for each trajectory tried, whether it was
    chosen, not chosen or rejected, and why; ``task_deviation`` is the task preshape rule's
    value at the grasp configuration (radians, or radians² for MANIPULATION), averaged over
    the digits; ``score`` ranks grasps (lower is better); ``object`` is the id of the object
    of a tabletop scene it takes (:class:`SceneObject`), None where the input was one object.
    """

    strategy: Strategy
    grasping_set: GraspingSet
    wrist_pose: FloatArray
    aperture_plane_z: float
    joints: Mapping[str, JointState]
    contacts: tuple[Contact, ...]
    closure: Closure
    leeway: Leeway
    quality: Quality
    task_deviation: float
    trajectories: Mapping[str, Note]
    score: float
    object: int | None = None

    @property
    def digit_features(self) -> dict[str, int]:
        """The feature id of each role."""
        return dict(zip(ROLES, self.grasping_set.ids, strict=True))


@dataclass(frozen=True)
class Failure:
    """A grasping set that gave no grasp, and why (``why``; a plan file read back keeps the
    sentence only); the ``object`` of a tabletop scene it was on, as for a grasp."""

    grasping_set: GraspingSet
    why: NoGrasp | RecordedReason
    object: int | None = None

    @property
    def kind(self) -> FailureKind | None:
        """The kind of reason (None for a plan file read back)."""
        return self.why.kind

    @property
    def reason(self) -> str:
        """The reason as a sentence."""
        return self.why.sentence


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One object of a tabletop scene, isolated on the table
    (:func:`preshape.sensing.isolate_objects`): its ``id``, the ids of its graspable
    ``features``, its bounding box ``lower``..``upper`` (3,) m in the world, its ``height``
    above the table and its footprint's ``length`` >= ``width`` (m); ``note`` says why it was
    not planned, or gave no grasping set (empty otherwise)."""

    id: int
    features: tuple[int, ...]
    lower: FloatArray
    upper: FloatArray
    height: float
    length: float
    width: float
    note: str = ""


@dataclass(frozen=True)
class Tabletop:
    """How a tabletop scene's world frame was set on its table: the ``tilt`` (rad) and the
    ``shift`` (m) by which a given pose was corrected (None when the frame was built from
    the data, with no pose given), and the ``warnings`` a user should read."""

    tilt: float | None
    shift: float | None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class ViewRecord:
    """One range view planned on, enough to project a world point into its image: the pose
    ``T_world_sensor`` (4, 4) as used (after any correction of the frame), the grid
    ``shape`` (H, W), and the projection: pinhole ``intrinsics``, or for an orthographic grid
    its ``pixel_size`` (m) and ``origin`` (2,) m, the sensor-frame x, y of pixel (0, 0)."""

    T_world_sensor: FloatArray
    shape: tuple[int, int]
    intrinsics: Intrinsics | None = None
    pixel_size: float | None = None
    origin: FloatArray | None = None

    @classmethod
    def of(cls, view: RangeScan) -> ViewRecord:
        """The record of ``view``."""
        pinhole = view.intrinsics is not None
        return cls(
            T_world_sensor=view.T_world_sensor,
            shape=view.shape,
            intrinsics=view.intrinsics,
            pixel_size=None if pinhole else view.pixel_size,
            origin=None if pinhole else view.origin,
        )

    def pixels(self, points: FloatArray) -> FloatArray:
        """(N, 2) float, the (row, column) at which world ``points`` (N, 3) m fall in the
        view's grid, and their depth along the sensor's z: (N, 3) as (row, column, depth)."""
        T = np.linalg.inv(self.T_world_sensor)
        p = np.asarray(points, dtype=float) @ T[:3, :3].T + T[:3, 3]
        if self.intrinsics is not None:
            k = self.intrinsics
            col, row = k.fx * p[:, 0] / p[:, 2] + k.cx, k.fy * p[:, 1] / p[:, 2] + k.cy
        else:
            # An orthographic record has both (the plan file's validation sees to it).
            assert self.pixel_size is not None
            assert self.origin is not None
            col = (p[:, 0] - self.origin[0]) / self.pixel_size
            row = (p[:, 1] - self.origin[1]) / self.pixel_size
        out: FloatArray = np.stack([row, col, p[:, 2]], axis=1)
        return out


@dataclass(frozen=True, eq=False)
class PlanInput:
    """What was planned on: ``kind`` (``scene``, ``mesh``, ``scan``, ``depth``, ``cloud``,
    ``scanset`` or ``features``), a ``source`` description, the pose ``T_world_object``
    (4, 4) a mesh was scanned in (None otherwise), ``n_views``/``n_points`` of the data, and
    the range ``views`` (none for a point cloud or features); for a tabletop scene, how its
    frame was set on the table (``tabletop``)."""

    kind: str
    source: str
    T_world_object: FloatArray | None = None
    n_views: int = 0
    n_points: int = 0
    views: tuple[ViewRecord, ...] = ()
    tabletop: Tabletop | None = None


@dataclass(frozen=True, eq=False)
class Prepared:
    """An input made ready for planning (:func:`preshape.planning.prepare`): its graspable
    ``features``, the fused points above the table ``obstacles`` (M, 3) m with their outward
    ``obstacle_normals`` (M, 3), what was planned on (``plan_input``), the seconds its
    ``sensing`` and ``segmentation`` took and all of preparing it took (``seconds``, fusion
    included), the fusion's ``voxel`` (m), and the range ``scans`` segmented (None for a
    point cloud). Planning it for several tasks or options (:func:`preshape.planning.plan`)
    scans, segments and fuses once. A tabletop scene has its ``objects``, and
    ``obstacle_owner`` (M,) the object id of each obstacle point (-1: none, a wall, say)."""

    features: tuple[FeatureLike, ...]
    obstacles: FloatArray
    obstacle_normals: FloatArray
    plan_input: PlanInput
    sensing: float
    segmentation: float
    seconds: float
    voxel: float
    scans: ScanSet | None
    objects: tuple[SceneObject, ...] = ()
    obstacle_owner: IntArray | None = None


@dataclass(frozen=True, eq=False)
class Plan:
    """The grasps planned for one object and task; falsy when there is none.

    ``grasps`` best first; ``failures`` the sets that gave none, with reasons; ``timings``
    seconds per stage (``sensing``, ``segmentation``, ``planning``, ``total``);
    ``wrist_error`` (3,) metres, the half-widths of the wrist error box; ``no_sets`` why
    the features formed no grasping set (None where they formed one); ``objects`` the
    objects of a tabletop scene, each grasp and failure naming its own.
    """

    input: PlanInput
    hand: Hand
    task: Preshape
    wrist_error: tuple[float, float, float]
    features: tuple[FeatureLike, ...]
    timings: Mapping[str, float]
    grasps: tuple[Grasp, ...]
    failures: tuple[Failure, ...]
    no_sets: NoSets | None = None
    objects: tuple[SceneObject, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.grasps)

    @property
    def best(self) -> Grasp | None:
        """The best grasp, or None."""
        return self.grasps[0] if self.grasps else None

    @property
    def reason(self) -> str:
        """Why there is no grasp (empty when there is one)."""
        if self.grasps:
            return ""
        if self.no_sets is not None:
            return self.no_sets.sentence
        return "; ".join(f"{f.grasping_set.label}: {f.reason}" for f in self.failures)
