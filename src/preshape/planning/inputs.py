"""What planning is given, read: the task, the hand, and the sources :func:`prepare` scans,
segments and fuses once (a built-in scene, a file, a scan set, a point cloud).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from preshape.errors import PlanningError
from preshape.hand import Hand, Preshape, load_hand
from preshape.planning.options import PlanOptions
from preshape.planning.result import PlanInput, Prepared, SceneObject, ViewRecord
from preshape.planning.tabletop import (
    inferred_sides,
    is_tabletop,
    set_on_table,
    tabletop_objects,
)
from preshape.segmentation import SegmentOptions, segment
from preshape.sensing.fusion import TABLE_HEIGHT, fuse
from preshape.sensing.readers import read_input
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.sensing.scenes import scan_scene, scene_names


def parse_task(task: object) -> Preshape:
    """The preshape named ``task`` (any case); raises :class:`PlanningError` otherwise."""
    if isinstance(task, Preshape):
        return task
    for member in Preshape:
        if str(task).lower() == member.value:
            return member
    accepted = ", ".join(m.value for m in Preshape)
    raise PlanningError(f"task {task!r}: expected one of {accepted}")


def read_hand(hand: Hand | str | Path) -> Hand:
    """``hand`` itself, or the hand that name or file describes (:func:`load_hand`)."""
    if isinstance(hand, Hand):
        return hand
    return load_hand(hand)


def _above_table(cloud: PointCloud) -> PointCloud:
    """The points of ``cloud`` above :data:`TABLE_HEIGHT`."""
    keep = cloud.points[:, 2] > TABLE_HEIGHT
    return PointCloud(
        points=cloud.points[keep], normals=cloud.normals[keep], view_ids=cloud.view_ids[keep]
    )


_KINDS = {
    ".npz": "scan",
    ".png": "depth",
    ".npy": "depth",
    ".pcd": "cloud",
    ".ply": "cloud",
    ".json": "scanset",
    ".conf": "scanset",
}


def bad_source(source: object, *, more: str = "") -> PlanningError:
    """The error for a ``source`` of no type planning reads (``more`` names other types the
    caller takes)."""
    return PlanningError(
        f"source: expected a scene name, a path, a ScanSet, a PointCloud{more}, "
        f"got {type(source).__name__}"
    )


def prepare(
    source: str | Path | ScanSet | PointCloud,
    *,
    options: PlanOptions | None = None,
    segment_options: SegmentOptions | None = None,
    read_options: Mapping[str, Any] | None = None,
) -> Prepared:
    """Scan, segment and fuse ``source`` once, for :func:`plan` to plan for any task: a
    built-in scene name (:func:`scene_names`), a path (mesh, scan ``.npz``, depth image with
    its camera JSON, ``.ply``/``.pcd`` cloud; see ``preshape.sensing.readers``), a
    :class:`ScanSet` or a :class:`PointCloud`. ``read_options`` go to the file's reader
    (:func:`~preshape.sensing.readers.read_input`: ``camera``, ``pose``, ``mask``, ``up``).

    Scenes and meshes are scanned by the simulated striper's two default views; the views (or
    the cloud, resampled by segmentation onto one virtual view per view id) are segmented
    (``segment_options``), and the points above the table fused, one per voxel of
    ``options.voxel``, to serve as obstacles. An input with no graspable feature raises
    :class:`PlanningError`.
    """
    start = time.perf_counter()
    kind: str
    data: ScanSet | PointCloud
    if read_options and (not isinstance(source, str | Path) or source in scene_names()):
        what = repr(source) if isinstance(source, str) else f"a {type(source).__name__}"
        names = ", ".join(sorted(read_options))
        raise PlanningError(f"{names}: options for reading an input file, not {what}")
    if isinstance(source, ScanSet):
        data, kind = source, "scanset"
    elif isinstance(source, PointCloud):
        data, kind = source, "cloud"
    elif isinstance(source, str) and source in scene_names():
        data, kind = scan_scene(source), "scene"
    elif isinstance(source, str | Path):
        path = Path(source)
        if not path.exists():
            raise PlanningError(
                f"input {str(source)!r}: no such file, and not a built-in scene "
                f"({', '.join(scene_names())})"
            )
        data = read_input(path, **(read_options or {}))
        kind = _KINDS.get(path.suffix.lower(), "mesh")
        if isinstance(data, PointCloud):
            kind = "cloud"  # a PLY without faces
    else:
        raise bad_source(source)
    on_table = None
    opts = options or PlanOptions()
    tabletop = opts.tabletop if opts.tabletop is not None else is_tabletop(data)
    if isinstance(data, ScanSet) and tabletop:
        on_table = set_on_table(data)
        data = on_table.scans
        # Checked before segmenting: with no object there is nothing to segment.
        if not on_table.isolation.objects:
            raise PlanningError(
                f"input {data.source or kind!r}: no object stands on the table (none at least "
                f"{on_table.isolation.margin * 1e3:.0f} mm above it and over it)"
            )
    sensed = time.perf_counter()
    segmentation = segment(
        data if on_table is None else on_table.objects_only(), options=segment_options
    )
    segmented = time.perf_counter()
    if isinstance(data, PointCloud):
        name = label = str(source) if isinstance(source, str | Path) else "point cloud"
        pose, n_views = None, len(np.unique(data.view_ids))
        cloud = _above_table(data)
        n_points = len(cloud)
    else:
        name, label = data.source or str(source), data.source or kind
        pose, n_views = data.T_world_object, len(data.views)
        # The collision checks keep one point per voxel: fuse (and fit normals to) only those.
        # A real table's points scatter above it by its noise: what stands on it starts higher.
        floor = TABLE_HEIGHT if on_table is None else on_table.isolation.margin
        cloud = fuse(data, min_height=floor, voxel=opts.voxel)
        n_points = sum(
            int(np.count_nonzero(view.points_world()[..., 2] > floor)) for view in data.views
        )
    if not segmentation.features:
        raise PlanningError(f"input {label!r}: segmentation found no graspable feature")
    features = tuple(segmentation.features)
    objects: tuple[SceneObject, ...] = ()
    owner = None
    if on_table is not None:
        objects, owner = tabletop_objects(on_table, features, cloud.points)
        sides, objects = inferred_sides(on_table, objects, features)
        features += sides
    return Prepared(
        features=features,
        obstacles=cloud.points,
        obstacle_normals=cloud.normals,
        plan_input=PlanInput(
            kind=kind,
            source=name,
            T_world_object=pose,
            n_views=n_views,
            n_points=n_points,
            views=() if isinstance(data, PointCloud) else tuple(map(ViewRecord.of, data.views)),
            tabletop=None if on_table is None else on_table.tabletop,
        ),
        sensing=sensed - start,
        segmentation=segmented - sensed,
        seconds=time.perf_counter() - start,
        voxel=opts.voxel,
        scans=data if isinstance(data, ScanSet) else None,
        objects=objects,
        obstacle_owner=owner,
    )
