"""A tabletop scene from real cameras: the world frame set on the table the views see, the
objects on it isolated, and each object planned with the rest (the other objects, walls,
grippers) as obstacles.

:func:`set_on_table` levels a scan set (its first view's table; the same correction moves
every view) and isolates the objects (one view: in its image; several: in their points);
:func:`tabletop_objects` gives each its graspable features and the obstacle points it owns;
:func:`preshape.planning.planner.plan_objects` plans each and ranks the grasps of all together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray, IntArray
from preshape.planning.result import SceneObject, Tabletop
from preshape.planning.sets import FeatureLike
from preshape.segmentation.features import Feature
from preshape.segmentation.sides import infer_sides
from preshape.sensing.isolate import Isolation, isolate_objects
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.sensing.table import level

#: How near (m) an obstacle point must lie to an object's points to be that object's.
OWNER_REACH = 0.006


@dataclass(frozen=True, eq=False)
class OnTable:
    """A scan set set on its table (:func:`set_on_table`): the levelled ``scans``, the
    ``tabletop`` record, the ``isolation`` of its objects, every view's pixels' world
    ``points`` (N, 3) m, view after view (NaN: no return), and the ``owner`` (N,) object id
    of each (-1: none)."""

    scans: ScanSet
    tabletop: Tabletop
    isolation: Isolation
    points: FloatArray
    owner: IntArray

    @property
    def labels(self) -> tuple[IntArray, ...]:
        """Per view (H, W), the object id of each pixel (-1: none)."""
        shapes = [view.shape for view in self.scans.views]
        starts = np.cumsum([0] + [h * w for h, w in shapes])
        return tuple(
            self.owner[a:b].reshape(shape)
            for a, b, shape in zip(starts, starts[1:], shapes, strict=False)
        )

    def objects_only(self) -> ScanSet:
        """The scan set with every pixel that is not an object's made a no-return: what
        segmentation reads."""
        views = tuple(
            replace(view, depth=np.where(label >= 0, view.depth, np.nan), labels=None)
            for view, label in zip(self.scans.views, self.labels, strict=True)
        )
        return replace(self.scans, views=views)


def is_tabletop(data: ScanSet | PointCloud) -> bool:
    """Whether ``data`` are views of real cameras (pinhole), to be set on their table."""
    return isinstance(data, ScanSet) and any(v.intrinsics is not None for v in data.views)


def set_on_table(scans: ScanSet, *, seed: int = 0) -> OnTable:
    """Level ``scans`` onto the table their first view sees (:func:`preshape.sensing.level`:
    a pose is corrected, and refused beyond its tolerance; an identity pose, which looks up,
    away from any table, is taken as none and the frame built) and isolate the objects on it
    (:func:`preshape.sensing.isolate_objects`, in the image of a single view)."""
    first = scans.views[0]
    given = None if np.array_equal(first.T_world_sensor, np.eye(4)) else first.T_world_sensor
    levelled = level(first.points_sensor(), T_world_sensor=given, seed=seed)
    move = levelled.T_world_sensor @ np.linalg.inv(first.T_world_sensor)
    views = tuple(replace(v, T_world_sensor=move @ v.T_world_sensor) for v in scans.views)
    levelled_scans = replace(scans, views=views)
    grids = [view.points_world() for view in views]
    points = np.concatenate([g.reshape(-1, 3) for g in grids])
    # One view is isolated in its image, several in their points.
    isolation = isolate_objects(grids[0] if len(grids) == 1 else points, levelled.plane_world)
    owner = np.full(len(points), -1, dtype=np.int64)
    for k, obj in enumerate(isolation.objects):
        owner[obj.indices] = k
    c = levelled.correction
    tabletop = Tabletop(
        tilt=None if c is None else c.tilt,
        shift=None if c is None else c.shift,
        warnings=tuple(w.message for w in levelled.warnings),
    )
    return OnTable(levelled_scans, tabletop, isolation, points, owner)


#: Least number of inferred points that make an object's unseen side a feature.
MIN_SIDE_POINTS = 30


def inferred_sides(
    on_table: OnTable, objects: Sequence[SceneObject], features: Sequence[FeatureLike]
) -> tuple[tuple[Feature, ...], tuple[SceneObject, ...]]:
    """Each object's unseen side (:func:`preshape.segmentation.sides.infer_sides`) as
    free-form features marked ``inferred``, a piece of at least :data:`MIN_SIDE_POINTS`
    points each, numbered after ``features``; and the ``objects`` with those among theirs."""
    points, owner = on_table.points, on_table.owner
    next_id = 1 + max((int(f.id) for f in features), default=-1)
    sides: list[Feature] = []
    updated = []
    by_id = {int(f.id): f for f in features}
    for obj in objects:
        ids = list(obj.features)
        surfaces = [np.asarray(by_id[i].points, dtype=float) for i in obj.features]
        seen = np.concatenate(surfaces) if surfaces else None
        for side in infer_sides(points[owner == obj.id], seen=seen):
            if len(side.points) < MIN_SIDE_POINTS:
                continue
            sides.append(
                Feature(
                    id=next_id,
                    kind="free-form",
                    params={},
                    points=side.points,
                    normals=side.normals,
                    view_ids=np.full(len(side.points), -1, dtype=np.int64),
                    boundary=np.zeros((0, 3)),
                    area=side.area,
                    residual=0.0,
                    inferred=True,
                )
            )
            ids.append(next_id)
            next_id += 1
        updated.append(replace(obj, features=tuple(ids)))
    return tuple(sides), tuple(updated)


def tabletop_objects(
    on_table: OnTable, features: Sequence[FeatureLike], obstacles: FloatArray
) -> tuple[tuple[SceneObject, ...], IntArray]:
    """The objects of ``on_table`` with the ids of their ``features`` (each feature the
    object most of its points are nearest), and the object id of each ``obstacles`` (M, 3)
    point (the nearest object point's within :data:`OWNER_REACH`, else -1)."""
    keep = on_table.owner >= 0
    points, owner = on_table.points[keep], on_table.owner[keep]
    tree = cKDTree(points)
    of_feature = {}
    for feature in features:
        _, nearest = tree.query(np.asarray(feature.points, dtype=float))
        of_feature[int(feature.id)] = int(np.bincount(owner[nearest]).argmax())
    distance, nearest = tree.query(obstacles, distance_upper_bound=OWNER_REACH)
    found = np.isfinite(distance)
    obstacle_owner = np.full(len(obstacles), -1, dtype=np.int64)
    obstacle_owner[found] = owner[nearest[found]]
    objects = tuple(
        SceneObject(
            id=k,
            features=tuple(fid for fid, o in of_feature.items() if o == k),
            lower=obj.lower,
            upper=obj.upper,
            height=obj.height,
            length=obj.length,
            width=obj.width,
        )
        for k, obj in enumerate(on_table.isolation.objects)
    )
    return objects, obstacle_owner
