"""The planner: graspable features (or any input) in, ranked grasps and failures out.

:func:`plan_features` runs the paper's algorithm on features: candidate grasping sets, each
planned (:func:`~preshape.planning.one_set.plan_set`), the sets of an object no set grasps
retried (:mod:`~preshape.planning.retries`), and the grasps ranked
(:mod:`~preshape.planning.ranking`). :func:`plan` first makes the features from a built-in
scene, a file, a scan set, a point cloud or a list of features (:func:`prepare`: simulated
scans for meshes and scenes, then segmentation), and keeps the rest of the scanned points as
obstacles.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, FloatArray
from preshape.errors import PlanningError, TooLowError, TooWideError
from preshape.hand import Hand, Preshape, aperture_size, forward_kinematics
from preshape.planning.context import PlanContext
from preshape.planning.heights import lowest_plane
from preshape.planning.inputs import bad_source, parse_task, prepare, read_hand
from preshape.planning.obstacles import Obstacles, obstacles_from
from preshape.planning.one_set import plan_set
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import preshape_table
from preshape.planning.ranking import ranked
from preshape.planning.reasons import FailureKind, NoGrasp
from preshape.planning.result import Failure, Grasp, Plan, PlanInput, Prepared, SceneObject
from preshape.planning.retries import retry_sets
from preshape.planning.sets import (
    CachedFeature,
    FeatureLike,
    candidate_sets,
    check_features,
    no_set_reason,
)
from preshape.planning.wrist_error import parse_wrist_error
from preshape.segmentation import SegmentOptions
from preshape.sensing.scan import PointCloud, ScanSet

#: Tasks the planner fits (the paper's algorithm); HOOK is reported as not planned.
PLANNED_TASKS = (Preshape.PRECISION, Preshape.LATERAL, Preshape.MANIPULATION)


def _narrowest_width(points: FloatArray) -> float:
    """Least width (m) of the points' outline seen from above (rotating calipers)."""
    from scipy.spatial import ConvexHull, QhullError

    xy = points[:, :2]
    try:
        hull = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):
        return 0.0
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    extent = hull @ normals.T
    return float(np.min(extent.max(axis=0) - extent.min(axis=0)))


@functools.lru_cache(maxsize=8)
def hand_span(hand: Hand) -> float:
    """The widest object (m) the hand's preshapes can open around: the largest distance
    between the thumb's and the fingers' tip surfaces at zero abduction."""
    table = preshape_table(hand, Preshape.MANIPULATION, grid=41)
    q = np.broadcast_to(table.joints(table.maximum), (hand.n_digits, hand.n_joints))
    tips = forward_kinematics(hand, q, min(max(0.0, hand.abduction.lower), hand.abduction.upper))
    radius = float(hand.tip_radii.max())
    return float(aperture_size(hand, tips[:, -1, :])) - 2.0 * radius


def plan_features(
    features: Sequence[FeatureLike],
    *,
    hand: Hand | str | Path = "paper",
    task: Preshape | str,
    wrist_error: float | ArrayLike = 0.01,
    ground_z: float = 0.0,
    options: PlanOptions | None = None,
    obstacles: ArrayLike | None = None,
    obstacle_normals: ArrayLike | None = None,
    neighbours: ArrayLike | None = None,
) -> Plan:
    """Plan grasps of one object, given as graspable ``features`` in the world frame.

    ``task`` names the preshape; ``wrist_error`` is the half-width (m) of the wrist error box,
    one value or (x, y, z); ``ground_z`` the table's height (m); ``obstacles`` (M, 3) m are
    further object points the hand must not hit (the rest of a scan), ``obstacle_normals``
    (M, 3) their outward normals; ``neighbours`` (K, 3) m are the points of other things
    near it (other objects, walls) that the hand must not hit either, but that are not the
    object's: its size is its own. Unknown tasks and NaN features raise
    :class:`PlanningError`; objects wider than the hand spans its subclass
    :class:`TooWideError`, and objects wholly below the lowest aperture plane the tips can
    take (:func:`lowest_plane`) :class:`TooLowError`. The plan's input is ``"features"``.
    """
    start = time.perf_counter()
    preshape = parse_task(task)
    the_hand = read_hand(hand)
    error = parse_wrist_error(wrist_error)
    opts = options or PlanOptions()
    check_features(features)
    if not math.isfinite(ground_z):
        raise PlanningError(f"ground_z: expected a finite height in metres, got {ground_z!r}")
    scene = obstacles_from(
        features,
        extra_points=obstacles,
        extra_normals=obstacle_normals,
        voxel=opts.voxel,
        ground_z=float(ground_z),
        adopt=opts.adopt,
    )
    _check_size(features, obstacles, scene, the_hand, options=opts)
    if neighbours is not None:
        scene = scene.with_others(neighbours, voxel=opts.voxel)
    by_id: dict[int, FeatureLike] = {int(f.id): CachedFeature(f) for f in features}
    sets = candidate_sets(list(by_id.values()), options=opts)
    grasps: list[Grasp] = []
    failures: list[Failure] = []
    if preshape not in PLANNED_TASKS:
        failures = [Failure(s, NoGrasp(FailureKind.NOT_PLANNED)) for s in sets]
    else:
        table = preshape_table(the_hand, preshape, grid=101)
        context = PlanContext(by_id, table, scene, error, opts)
        firsts = [plan_set(gset, context) for gset in sets]
        results: list[Grasp | NoGrasp] = [first.result for first in firsts]
        if not any(isinstance(result, Grasp) for result in results):
            results = retry_sets(sets, firsts, context)
        for gset, result in zip(sets, results, strict=True):
            if isinstance(result, Grasp):
                grasps.append(result)
            else:
                failures.append(Failure(gset, result))
    elapsed = time.perf_counter() - start
    return Plan(
        input=PlanInput(kind="features", source=f"{len(features)} features"),
        hand=the_hand,
        task=preshape,
        wrist_error=error,
        features=tuple(features),
        timings={"planning": elapsed, "total": elapsed},
        grasps=tuple(ranked(grasps, the_hand, error_z=error[2], ground_z=ground_z)),
        failures=tuple(failures),
        no_sets=None if sets else no_set_reason(list(by_id.values()), options=opts),
    )


def _check_size(
    features: Sequence[FeatureLike],
    obstacles: ArrayLike | None,
    scene: Obstacles,
    hand: Hand,
    *,
    options: PlanOptions,
) -> None:
    """Raise :class:`TooWideError` for an object (the ``scene``'s points) wider at its
    narrowest than the ``hand`` spans, :class:`TooLowError` for one whose top (of every point
    given, ``features``' and ``obstacles``' (M, 3) m) is lower than the lowest aperture plane
    the tips can take, less the slab of its cut."""
    width, span = _narrowest_width(scene.points), hand_span(hand)
    if width > span:
        raise TooWideError(
            f"the object is {width * 1e3:.0f} mm across at its narrowest, wider than the "
            f"{span * 1e3:.0f} mm hand {hand.name!r} can span; accepted: objects up to "
            f"{span * 1e3:.0f} mm"
        )
    # The object's top from every point given: voxel thinning may drop the highest.
    given = [np.asarray(f.points, dtype=np.float64)[:, 2] for f in features]
    if obstacles is not None:
        given.append(np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)[:, 2])
    top = float(np.max(np.concatenate(given), initial=-np.inf))
    ground_z = scene.ground_z
    lowest = lowest_plane(hand, ground_z=ground_z, options=options)
    if top < lowest - options.slab:
        raise TooLowError(
            f"the object is {(top - ground_z) * 1e3:.1f} mm tall, lower than the "
            f"{(lowest - ground_z) * 1e3:.1f} mm aperture plane the tips of hand "
            f"{hand.name!r} can take at the lowest (tip radius and ground clearance), "
            f"less the {options.slab * 1e3:.1f} mm slab of its cut; accepted: objects at least "
            f"{(lowest - options.slab - ground_z) * 1e3:.1f} mm tall"
        )


def plan(
    source: str | Path | ScanSet | PointCloud | Prepared | Sequence[FeatureLike],
    *,
    task: Preshape | str,
    hand: Hand | str | Path = "paper",
    wrist_error: float | ArrayLike = 0.01,
    options: PlanOptions | None = None,
    segment_options: SegmentOptions | None = None,
    read_options: Mapping[str, Any] | None = None,
) -> Plan:
    """Plan grasps from ``source``: anything :func:`prepare` takes (with its
    ``segment_options`` and ``read_options``), an input it prepared (planned as it is: those
    options do not apply, and ``options.voxel`` must be the one it was prepared with), or a
    list of features.

    The graspable features are planned with :func:`plan_features`, the rest of the points
    above the table serving as obstacles. Timings are recorded per stage (those of a prepared
    input are its own, once).
    """
    start = time.perf_counter()
    preshape = parse_task(task)
    if isinstance(source, Prepared):
        voxel = (options or PlanOptions()).voxel
        if voxel != source.voxel:
            raise PlanningError(
                f"options.voxel {voxel * 1e3:g} mm: the input was prepared with a "
                f"{source.voxel * 1e3:g} mm voxel; prepare it with these options"
            )
        ready, before = source, source.seconds
    elif isinstance(source, str | Path | ScanSet | PointCloud):
        ready = prepare(
            source, options=options, segment_options=segment_options, read_options=read_options
        )
        before = 0.0
    elif isinstance(source, list | tuple):
        return plan_features(
            source, hand=hand, task=preshape, wrist_error=wrist_error, options=options
        )
    else:
        raise bad_source(source, more=", a prepared input or a list of features")
    if ready.objects:
        result = plan_objects(
            ready,
            hand=read_hand(hand),
            task=preshape,
            wrist_error=parse_wrist_error(wrist_error),
            options=options or PlanOptions(),
        )
    else:
        result = plan_features(
            ready.features,
            hand=hand,
            task=preshape,
            wrist_error=wrist_error,
            options=options,
            obstacles=ready.obstacles,
            obstacle_normals=ready.obstacle_normals,
        )
    return replace(
        result,
        input=ready.plan_input,
        timings={
            "sensing": ready.sensing,
            "segmentation": ready.segmentation,
            "planning": result.timings["planning"],
            "total": before + time.perf_counter() - start,
        },
    )


def plan_objects(
    ready: Prepared,
    *,
    hand: Hand,
    task: Preshape,
    wrist_error: tuple[float, float, float],
    options: PlanOptions,
) -> Plan:
    """Plan every object of a tabletop scene prepared (``ready.objects``) with its own
    features and points, every other point above the table its neighbours', and rank the
    grasps of all together; an object too wide or too low for the hand, or with no feature,
    is not planned and its note says why."""
    grasps: list[Grasp] = []
    failures: list[Failure] = []
    objects: list[SceneObject] = []
    planning = 0.0
    assert ready.obstacle_owner is not None  # a tabletop scene prepared has its owners
    for obj in ready.objects:
        features = [f for f in ready.features if int(f.id) in obj.features]
        own: BoolArray = ready.obstacle_owner == obj.id
        if not features:
            objects.append(replace(obj, note="segmentation found no graspable feature"))
            continue
        try:
            result = plan_features(
                features,
                hand=hand,
                task=task,
                wrist_error=wrist_error,
                options=options,
                obstacles=ready.obstacles[own],
                obstacle_normals=ready.obstacle_normals[own],
                neighbours=ready.obstacles[~own],
            )
        except (TooWideError, TooLowError) as error:
            objects.append(replace(obj, note=str(error)))
            continue
        planning += result.timings["planning"]
        grasps += [replace(g, object=obj.id) for g in result.grasps]
        failures += [replace(f, object=obj.id) for f in result.failures]
        note = "" if result.no_sets is None else result.no_sets.sentence
        objects.append(replace(obj, note=note))
    return Plan(
        input=ready.plan_input,
        hand=hand,
        task=task,
        wrist_error=wrist_error,
        features=ready.features,
        timings={"planning": planning},
        grasps=tuple(ranked(grasps, hand, error_z=wrist_error[2], ground_z=0.0)),
        failures=tuple(failures),
        objects=tuple(objects),
    )
