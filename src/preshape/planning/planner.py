"""The planner: graspable features (or any input) in, ranked grasps and failures out.

:func:`plan_features` runs the paper's algorithm on features: candidate grasping sets, task
preshape fitting, trajectory choice with the wrist error box, expansion, contacts, quality and
ranking. :func:`plan` first makes the features from a built-in scene, a file, a scan set, a
point cloud or a list of features (simulated scans for meshes and scenes, then segmentation),
and keeps the rest of the scanned points as obstacles.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from preshape.errors import PlanningError, TooLowError, TooWideError
from preshape.hand import (
    Hand,
    Preshape,
    Strategy,
    TrajectoryKind,
    aperture_size,
    forward_kinematics,
    load_hand,
    point_radii,
    task_deviation,
)
from preshape.planning.closure import (
    ROLES,
    TrajectoryOutcome,
    choose_trajectory,
    error_poses,
    try_trajectory,
)
from preshape.planning.collision import (
    Obstacles,
    obstacles_from,
    point_slabs,
    touching_point,
)
from preshape.planning.fitting import fit_preshape, height_range, lowest_plane
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import PreshapeTable, preshape_table
from preshape.planning.result import (
    Closure,
    Contact,
    Failure,
    Grasp,
    JointState,
    Leeway,
    Plan,
    PlanInput,
    Prepared,
    Quality,
)
from preshape.planning.sets import (
    FeatureLike,
    FloatArray,
    GraspingSet,
    PreparedFeature,
    candidate_sets,
    check_features,
    cut_counts,
    opposed_counts,
    prepared,
)
from preshape.quality import epsilon, min_friction
from preshape.segmentation import SegmentOptions, segment
from preshape.sensing.fusion import TABLE_HEIGHT, fuse
from preshape.sensing.readers import read_input
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.sensing.scenes import scan_scene, scene_names

#: Tasks the planner fits (the paper's algorithm); HOOK is reported as not planned.
PLANNED_TASKS = (Preshape.PRECISION, Preshape.LATERAL, Preshape.MANIPULATION)
HOOK_REASON = (
    "the HOOK strategy is not planned: the paper's algorithm fits PRECISION, LATERAL and "
    "MANIPULATION only"
)


def parse_task(task: object) -> Preshape:
    """The preshape named ``task`` (any case); raises :class:`PlanningError` otherwise."""
    if isinstance(task, Preshape):
        return task
    for member in Preshape:
        if str(task).lower() == member.value:
            return member
    accepted = ", ".join(m.value for m in Preshape)
    raise PlanningError(f"task {task!r}: expected one of {accepted}")


def parse_wrist_error(value: object) -> tuple[float, float, float]:
    """A wrist error box: one half-width for x, y and z or three (m), each finite and ≥ 0."""
    try:
        array = np.broadcast_to(np.asarray(value, dtype=float), (3,))
    except (TypeError, ValueError):
        raise PlanningError(
            f"wrist_error: expected metres, one number or three (x, y, z), got {value!r}"
        ) from None
    if not np.all(np.isfinite(array)) or np.any(array < 0) or np.any(array > 0.1):
        raise PlanningError(
            f"wrist_error: expected half-widths in [0, 0.1] m, got {array.tolist()}"
        )
    x, y, z = (float(v) for v in array)
    return x, y, z


def _hand(hand: Hand | str | Path) -> Hand:
    if isinstance(hand, Hand):
        return hand
    return load_hand(hand)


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


class _Context(NamedTuple):
    """What planning one set takes besides the set: the features by id, the hand, the task,
    its preshape table, the obstacles, the wrist error box (m) and the options."""

    features: dict[int, FeatureLike]
    hand: Hand
    task: Preshape
    table: PreshapeTable
    scene: Obstacles
    error: tuple[float, float, float]
    options: PlanOptions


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
    plan_input: PlanInput | None = None,
) -> Plan:
    """Plan grasps of one object, given as graspable ``features`` in the world frame.

    ``task`` names the preshape; ``wrist_error`` is the half-width (m) of the wrist error box,
    one value or (x, y, z); ``ground_z`` the table's height (m); ``obstacles`` (M, 3) m are
    further object points the hand must not hit (the rest of a scan), ``obstacle_normals``
    (M, 3) their outward normals. Unknown tasks and NaN features raise
    :class:`PlanningError`; objects wider than the hand spans its subclass
    :class:`TooWideError`, and objects wholly below the lowest aperture plane the tips can
    take (:func:`lowest_plane`) :class:`TooLowError`.
    """
    start = time.perf_counter()
    preshape = parse_task(task)
    the_hand = _hand(hand)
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
    width, span = _narrowest_width(scene.points), hand_span(the_hand)
    if width > span:
        raise TooWideError(
            f"the object is {width * 1e3:.0f} mm across at its narrowest, wider than the "
            f"{span * 1e3:.0f} mm hand {the_hand.name!r} can span; accepted: objects up to "
            f"{span * 1e3:.0f} mm"
        )
    # The object's top from every point given: voxel thinning may drop the highest.
    given = [np.asarray(f.points, dtype=np.float64)[:, 2] for f in features]
    if obstacles is not None:
        given.append(np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)[:, 2])
    top = float(np.max(np.concatenate(given), initial=-np.inf))
    lowest = lowest_plane(the_hand, ground_z=ground_z, options=opts)
    if top < lowest - opts.slab:
        raise TooLowError(
            f"the object is {(top - ground_z) * 1e3:.1f} mm tall, lower than the "
            f"{(lowest - ground_z) * 1e3:.1f} mm aperture plane the tips of hand "
            f"{the_hand.name!r} can take at the lowest (tip radius and ground clearance), "
            f"less the {opts.slab * 1e3:.1f} mm slab of its cut; accepted: objects at least "
            f"{(lowest - opts.slab - ground_z) * 1e3:.1f} mm tall"
        )
    by_id: dict[int, FeatureLike] = {int(f.id): PreparedFeature(f) for f in features}
    sets = candidate_sets(list(by_id.values()), options=opts)
    grasps: list[Grasp] = []
    failures: list[Failure] = []
    if preshape not in PLANNED_TASKS:
        failures = [Failure(s, HOOK_REASON) for s in sets]
    else:
        table = preshape_table(the_hand, preshape, grid=101)
        context = _Context(by_id, the_hand, preshape, table, scene, error, opts)
        firsts = [_plan_at(gset, context) for gset in sets]
        results: list[Grasp | str] = [first.result for first in firsts]
        # Only an object no set grasps where steps 4 and 6 put the aperture is tried again:
        # at other heights, then, if none grasps there either, at the middle of the range
        # and with other abductions.
        if not any(isinstance(result, Grasp) for result in results):
            failed = [
                _failed(gset, first.result, first, context)
                for gset, first in zip(sets, firsts, strict=True)
                if isinstance(first.result, str)
            ]
            nearest: list[_Ground | None] = [None] * len(failed)
            retried: list[Grasp | _Unplanned] = []
            for heights in (True, False):
                retried = [_retry_set(f, context, heights=heights) for f in failed]
                nearest = _nearer(nearest, retried)
                if any(isinstance(result, Grasp) for result in retried):
                    break
            else:
                # Step 5's thumb contacts are central on the thumb's cut curve; where none
                # of them grasps anywhere, contacts from end to end are tried.
                retried = [_retry_thumb(f, context) for f in failed]
                nearest = _nearer(nearest, retried)
            results = [
                result if isinstance(result, Grasp) else result.reason + _ground_note(near, context)
                for result, near in zip(retried, nearest, strict=True)
            ]
        for gset, result in zip(sets, results, strict=True):
            if isinstance(result, Grasp):
                grasps.append(result)
            else:
                failures.append(Failure(gset, result))
    # Grasps whose digits keep clear of the table under the wrist's vertical error first,
    # each group by score.
    grasps.sort(key=lambda g: (_ground_shortfall(g, the_hand, error[2], ground_z) > 0, g.score))
    elapsed = time.perf_counter() - start
    return Plan(
        input=plan_input or PlanInput(kind="features", source=f"{len(features)} features"),
        hand=the_hand,
        task=preshape,
        wrist_error=error,
        features=tuple(features),
        timings={"planning": elapsed, "total": elapsed},
        grasps=tuple(grasps),
        failures=tuple(failures),
    )


def nearest_first(grid: FloatArray, first: float) -> FloatArray:
    """(K,) the values of ``grid`` (K,) ordered by their distance from ``first``."""
    out: FloatArray = grid[np.argsort(np.abs(grid - first), kind="stable")]
    return out


def opposed_heights(
    gset: GraspingSet,
    features: dict[int, FeatureLike],
    hand: Hand,
    first: float,
    ground_z: float,
    options: PlanOptions,
) -> FloatArray:
    """(K,) m, the heights to try after ``first`` (m) failed: up to ``other_heights`` of the
    feasible range, evenly spread over those whose cut curves hold opposed normals (the
    thumb's against each finger's), nearest to ``first`` first, none within a height step
    of it."""
    members = [features[i] for i in dict.fromkeys(gset.ids)]
    low, high = height_range(members, hand, options=options, ground_z=ground_z)
    if options.other_heights == 0 or low > high:
        return np.zeros(0)
    grid = np.arange(low, high + 1e-9, options.height_step)
    grid = grid[np.abs(grid - first) >= options.height_step]

    def cut(fid: int) -> NDArray[np.int64]:
        return cut_counts(
            prepared(features[fid]), grid, slab=options.slab, max_tilt=options.max_tilt
        )

    thumb = cut(gset.thumb)
    ok = np.ones(len(grid), dtype=bool)
    for fid in dict.fromkeys((gset.finger1, gset.finger2)):
        ok &= opposed_counts(thumb, cut(fid), angle=options.opposition_angle, minimum=1)
    good = grid[ok]
    if len(good) > options.other_heights:
        good = good[np.round(np.linspace(0, len(good) - 1, options.other_heights)).astype(int)]
    return nearest_first(good, first)


class _Try(NamedTuple):
    """One retry of a set: the aperture plane within half a height step of ``height`` (m),
    with ``options`` and the thumb's contact ``thumb_at`` (None: step 5's)."""

    height: float
    options: PlanOptions
    thumb_at: float | None = None


class _Ground(NamedTuple):
    """A retry whose only fault was the ground: a trajectory met the set under every corner
    of the wrist error box, but its expanded preshape cleared the ground by only ``gap`` (m),
    the aperture plane at ``height`` (m)."""

    gap: float
    height: float


class _Unplanned(NamedTuple):
    """A set the retries gave no grasp: the first try's ``reason``, and the retry that came
    nearest to clearing the ground when only the ground failed some (else None)."""

    reason: str
    nearest: _Ground | None


class _Found(NamedTuple):
    """What :func:`_first_grasp` found: the grasp with its try (None where none grasps),
    and the retry nearest to clearing the ground among those only the ground failed."""

    grasp: tuple[Grasp, _Try] | None
    nearest: _Ground | None


def _first_grasp(gset: GraspingSet, context: _Context, tries: Iterable[_Try]) -> _Found:
    """The grasp of the first of ``tries`` that grasps ``gset`` with a trajectory whose
    expanded preshape clears the ground by ``ground_clearance`` more than the box's
    half-height, with that try. A retried height may be nearer the ground than step 4's:
    there the grasp must clear the ground even with the palm the box's half-height low, so a
    trajectory that does not is rejected, and the other one, if it passes, is chosen though
    its closure be longer (PROXIMAL opens the digits upwards where DISTAL, uncurling a
    preshape whose distal links point inwards, lowers the tips)."""
    half = 0.5 * context.options.height_step
    ground = _retry_ground_need(context)
    nearest: _Ground | None = None
    for attempt in tries:
        planned = _plan_at(
            gset,
            context._replace(options=attempt.options),
            within=(attempt.height - half, attempt.height + half),
            thumb_at=attempt.thumb_at,
            ground=ground,
        )
        if isinstance(planned.result, Grasp):
            return _Found((planned.result, attempt), nearest)
        if not math.isnan(planned.ground_gap):
            nearest = _farther(nearest, _Ground(planned.ground_gap, planned.height))
    return _Found(None, nearest)


def _retry_ground_need(context: _Context) -> float:
    """The gap (m) a retried grasp's expanded preshape must keep to the ground: the ground
    clearance with the palm the wrist error box's half-height low."""
    return context.options.ground_clearance + context.error[2]


def _farther(one: _Ground | None, other: _Ground | None) -> _Ground | None:
    """Of two retries the ground alone failed (None: no such retry), the one whose expanded
    preshape came farther from the ground; ``one`` on a tie."""
    if one is None:
        return other
    return other if other is not None and other.gap > one.gap else one


def _nearer(
    nearest: Sequence[_Ground | None], results: Sequence[Grasp | _Unplanned]
) -> list[_Ground | None]:
    """Per set, the nearer to clearing the ground of ``nearest`` and the ``results``' own."""
    return [
        _farther(near, None if isinstance(result, Grasp) else result.nearest)
        for near, result in zip(nearest, results, strict=True)
    ]


def _ground_note(nearest: _Ground | None, context: _Context) -> str:
    """The failure's note on the retries the ground alone failed ("" when none)."""
    if nearest is None:
        return ""
    need = _retry_ground_need(context)
    return (
        f"; of the retries, those that met the set under every corner of the "
        f"wrist error box opened into an expanded preshape at most {nearest.gap * 1e3:.1f} mm "
        f"above the ground (the aperture plane at {nearest.height * 1e3:.1f} mm), where it "
        f"needs {need * 1e3:.1f} mm with the palm the box's half-height low"
    )


class _Failed(NamedTuple):
    """A set that gave no grasp where steps 4 and 6 put the aperture: the ``reason``, step
    4's ``height`` (m; NaN where no height cuts its features), step 6's ``abduction`` (rad;
    NaN where no aperture was fitted) and the ``others`` (K,) m heights to retry
    (:func:`opposed_heights`; none where ``height`` is NaN)."""

    gset: GraspingSet
    reason: str
    height: float
    abduction: float
    others: FloatArray


def _failed(gset: GraspingSet, reason: str, first: _Planned, context: _Context) -> _Failed:
    """``gset``'s first try, which failed for ``reason``, with the heights to retry it at."""
    others = (
        np.zeros(0)
        if math.isnan(first.height)
        else opposed_heights(
            gset,
            context.features,
            context.hand,
            first.height,
            context.scene.ground_z,
            context.options,
        )
    )
    return _Failed(gset, reason, first.height, first.abduction, others)


def _retry_set(failed: _Failed, context: _Context, *, heights: bool) -> Grasp | _Unplanned:
    """A grasp of a set that gave none where steps 4 and 6 put the aperture, or its first
    reason with the try nearest to clearing the ground of those only the ground failed.

    Most often a corner of the wrist error box lifts a digit over a small face or shifts it
    beside one. With ``heights`` the other heights of the feasible range are tried, nearest
    first; without, step 4 as the paper has it, without the wrist's vertical error (the
    first try again when that error did not move the height), and, at the height step 4
    takes there, other abductions of the fingers (unless the options hold it). The grasp
    found records why the first was rejected. A grasp at another height or abduction must
    also clear the ground by ``ground_clearance`` more than the box's half-height; one of
    the paper's own step 4 is taken as the paper would.
    """
    gset, first, height, abduction, others = failed
    if math.isnan(height):
        return _Unplanned(first, None)
    hand, error, options = context.hand, context.error, context.options
    note = (
        f"; step 4's aperture plane at {height * 1e3:.1f} mm with step 6's abduction "
        f"gave no grasp ({first})"
    )
    tries: list[_Try] = []
    if heights:
        tries = [_Try(float(h), options) for h in others]
    elif error[2] > 0:
        # Step 4 as the paper has it, at the middle of the range, and its abductions.
        middle = _plan_at(gset, context, lift=False)
        if isinstance(middle.result, Grasp):
            return _noted(middle.result, note)
        if math.isnan(middle.height):
            return _Unplanned(first, None)
        height, abduction = middle.height, middle.abduction
    if not heights and options.fixed_abduction is None and options.other_abductions > 0:
        grid = np.linspace(hand.abduction.lower, hand.abduction.upper, options.other_abductions)
        step = (hand.abduction.upper - hand.abduction.lower) / (4 * options.other_abductions)
        # Where step 6 found no aperture at all, from the fingers held parallel outwards.
        fitted = 0.0 if math.isnan(abduction) else abduction
        tries += [
            _Try(height, replace(options, fixed_abduction=float(d)))
            for d in nearest_first(grid, fitted)
            if math.isnan(abduction) or abs(d - abduction) >= step
        ]
    found = _first_grasp(gset, context, tries)
    if found.grasp is None:
        return _Unplanned(first, found.nearest)
    return _noted(found.grasp[0], note)


def _retry_thumb(failed: _Failed, context: _Context) -> Grasp | _Unplanned:
    """A grasp of a set that gave none where steps 4 and 6 put the aperture, nor in
    :func:`_retry_set`'s tries, with the thumb's contact elsewhere on its cut curve; or its
    first reason with the try nearest to clearing the ground of those only the ground failed.

    Step 5 takes the thumb's contact among the central points of its cut curve, yet under
    the wrist error box a contact nearer one end can be the one every corner still meets
    (where the face is taller, or a curved feature's digits land on the part seen). The
    ``other_thumb_contacts`` contacts spread from end to end are tried at step 4's height,
    then at the ``thumb_heights`` other heights nearest it; the first grasp whose expanded
    preshape also clears the ground with the palm the box's half-height low is taken, its
    note saying where the thumb was put, at what height, and what was tried before.
    """
    gset, first, height, _, others = failed
    error, options = context.error, context.options
    if math.isnan(height) or options.other_thumb_contacts == 0:
        return _Unplanned(first, None)
    fractions = nearest_first(np.linspace(0.0, 1.0, options.other_thumb_contacts), 0.5)
    found = _first_grasp(
        gset,
        context,
        (
            _Try(float(h), options, float(fraction))
            for h in (height, *others[: options.thumb_heights])
            for fraction in fractions
        ),
    )
    if found.grasp is None:
        return _Unplanned(first, found.nearest)
    grasp, attempt = found.grasp
    assert attempt.thumb_at is not None  # every try here places the thumb
    # What _retry_set tried before: only what these options let it.
    tried = [f"{len(others)} other heights"] if len(others) else []
    if error[2] > 0:
        tried.append("step 4 without the wrist's vertical error")
    if options.fixed_abduction is None and options.other_abductions > 0:
        tried.append("other abductions")
    before = "".join(f", {t}" for t in tried)
    return _noted(
        grasp,
        f"; the thumb's contact {attempt.thumb_at:.0%} of the way along its cut curve, the "
        f"aperture plane at {grasp.aperture_plane_z * 1e3:.1f} mm: step 5's contacts gave no "
        f"grasp at step 4's aperture plane at {height * 1e3:.1f} mm{before} ({first})",
    )


def _noted(grasp: Grasp, note: str) -> Grasp:
    """``grasp`` with ``note`` added to its chosen trajectory's record."""
    kind = grasp.strategy.trajectory.value
    return replace(
        grasp, trajectories={**grasp.trajectories, kind: grasp.trajectories[kind] + note}
    )


def _clear_of_ground(outcome: TrajectoryOutcome, ground: float) -> TrajectoryOutcome:
    """``outcome``, or its rejection where its expanded preshape's gap to the ground is less
    than ``ground`` (m)."""
    if not outcome.accepted or outcome.ground_gap >= ground:
        return outcome
    return TrajectoryOutcome.rejection(
        outcome.kind,
        f"its expanded preshape clears the ground by {outcome.ground_gap * 1e3:.1f} mm, less "
        f"than the {ground * 1e3:.1f} mm it needs with the palm the wrist error box's "
        "half-height low",
        actual=outcome.actual,
    )


class _Planned(NamedTuple):
    """What :func:`_plan_at` gives: the grasp or the reason there is none, the aperture
    plane's height (m), the abduction (rad) and the largest ground gap (m) of the
    trajectories rejected for the ground alone (NaN where none was)."""

    result: Grasp | str
    height: float
    abduction: float
    ground_gap: float = math.nan


def _plan_at(
    gset: GraspingSet,
    context: _Context,
    *,
    within: tuple[float, float] | None = None,
    lift: bool = True,
    thumb_at: float | None = None,
    ground: float | None = None,
) -> _Planned:
    """The grasp of one set with the aperture plane ``within`` (low, high) m (None: the
    whole feasible range, where the tips clear the table under the wrist's vertical error
    if ``lift``), the thumb's contact ``thumb_at`` of the way along its cut curve (None:
    step 5's), with a trajectory whose expanded preshape clears the ground by ``ground`` (m;
    None: by the expansion's own ``ground_clearance``), or the reason there is none; the
    plane's height (NaN where no height cuts the set's features), the abduction (rad; NaN
    where no aperture was fitted) and, where a trajectory was rejected for ``ground`` alone,
    the largest gap (m) between such an expanded preshape and the ground (else NaN)."""
    features, hand, task, table, scene, error, options = context
    fit = fit_preshape(
        gset,
        features,
        hand,
        table,
        scene,
        options=options,
        within=within,
        lift=error[2] if lift else 0.0,
        sweep=max(error[0], error[1]) if lift else 0.0,
        thumb_at=thumb_at,
    )
    if not fit:
        return _Planned(fit.reason, math.nan if within is not None else fit.height, math.nan)
    assert fit.joints is not None  # a feasible fit has every array
    assert fit.T_world_palm is not None
    assert fit.projected is not None
    box = np.array(error)
    T = fit.T_world_palm
    # Made when first asked: a trajectory that cannot open clear of the object never closes.
    slabs = (
        functools.cache(lambda: point_slabs(hand, fit.abduction, T, scene)),
        functools.cache(lambda: point_slabs(hand, fit.abduction, error_poses(T, box), scene)),
    )
    outcomes = {
        kind: try_trajectory(
            kind, fit, gset, hand, scene, box, features, options=options, slabs=slabs
        )
        for kind in TrajectoryKind
    }
    ground_gap = math.nan
    if ground is not None:
        short = [o.ground_gap for o in outcomes.values() if o.ground_gap < ground]
        ground_gap = max(short, default=math.nan)
        outcomes = {kind: _clear_of_ground(o, ground) for kind, o in outcomes.items()}
    chosen, notes = choose_trajectory(outcomes)
    if chosen is None:
        reason = "; ".join(f"{k.value.upper()}: {o.reason}" for k, o in outcomes.items())
        return _Planned(reason, fit.height, fit.abduction, ground_gap)
    assert chosen.grasp is not None
    assert chosen.expanded is not None
    assert chosen.contacts is not None
    assert chosen.normals is not None
    assert chosen.travel_left is not None
    # The sweep found each contact among the thinned points; the feature's own points give
    # it exactly.
    touched = [
        touching_point(
            hand,
            chosen.grasp,
            fit.abduction,
            fit.T_world_palm,
            hand.role_indices[role],
            features[gset.ids[i]].points,
            features[gset.ids[i]].normals,
        )
        for i, role in enumerate(ROLES)
    ]
    contacts = tuple(
        Contact(
            digit=role,
            point=touched[i][0].copy(),
            normal=touched[i][1] / np.linalg.norm(touched[i][1]),
            feature=gset.ids[i],
            link=chosen.links[i],
        )
        for i, role in enumerate(ROLES)
    )
    points = np.array([c.point for c in contacts])
    normals = np.array([c.normal for c in contacts])
    # In the plane of the contacts, as the paper limits its stability analysis to the plane.
    friction = min_friction(points, normals, planar=True, tol=1e-5)
    # ε > 0 exactly when the origin is inside the hull of the primitive wrenches, which is
    # force closure with the same cones: no linear program of its own.
    eps = epsilon(points, normals, mu=options.friction)
    deviation = float(np.mean(task_deviation(hand, task, chosen.grasp)))
    mu = friction.mu if friction else math.inf
    quality = Quality(
        min_friction=float(mu),
        force_closure=bool(eps),
        epsilon=float(eps.epsilon),
        friction=options.friction,
    )
    closure = Closure(
        projected={r: float(fit.projected[i]) for i, r in enumerate(ROLES)},
        actual={r: float(chosen.actual[i]) for i, r in enumerate(ROLES)},
        projected_total=float(np.sqrt(np.sum(fit.projected**2))),
        actual_total=chosen.actual_total,
    )
    grasp = Grasp(
        strategy=Strategy(task, chosen.kind),
        grasping_set=gset,
        wrist_pose=fit.T_world_palm,
        aperture_plane_z=fit.height,
        joints={
            "preshape": JointState(fit.joints, fit.abduction),
            "expanded": JointState(chosen.expanded, fit.abduction),
            "grasp": JointState(chosen.grasp, fit.abduction),
        },
        contacts=contacts,
        closure=closure,
        leeway=Leeway(
            clearance=chosen.clearance,
            wrist_error=error,
            travel=float(np.min(chosen.travel_left)),
        ),
        quality=quality,
        task_deviation=deviation,
        trajectories={k.value: note for k, note in notes.items()},
        score=deviation / options.deviation_scale
        + min(mu, 1e6)
        + centre_offset(points, scene.points) / options.centre_scale,
    )
    return _Planned(grasp, fit.height, fit.abduction, ground_gap)


def centre_offset(contacts: FloatArray, points: FloatArray) -> float:
    """Horizontal distance (m) from the centroid of the ``points`` (N, 3) m seen of the
    object to the grasp axis, the segment from the thumb's contact ``contacts[0]`` to the
    mean of the fingers' ``contacts[1:]`` (3, 3) m, the scanned points' centroid standing in
    for the centre of mass. Beside the segment it is the lever arm of the weight about the
    axis the grasp turns on most easily (the thumb and the fingers hold it there by the
    friction of their tips alone); beyond an end of it, as when a thin wall is pinched far
    from the middle of a bowl, the weight turns the object about the pinch, which holds it
    by the friction of contacts only the wall's thickness apart."""
    thumb = contacts[0, :2]
    axis = np.mean(contacts[1:, :2], axis=0) - thumb
    offset = np.mean(points[:, :2], axis=0) - thumb
    length2 = float(axis @ axis)
    along = float(np.clip(offset @ axis / length2, 0.0, 1.0)) if length2 > 0.0 else 0.0
    return float(np.linalg.norm(offset - along * axis))


def _ground_shortfall(
    grasp: Grasp, hand: Hand, error_z: float, ground_z: float, *, samples: int = 16
) -> float:
    """How far (m) a vertical wrist error of ``error_z`` m could carry a digit into the ground
    on its way from the expanded preshape to the grasp; 0 when there is room for it.

    A grasp low on a short face sweeps its tips into the table when the wrist is low: the
    digits stall on the table or start inside it, and the object stays behind.
    """
    start = grasp.joints["expanded"].joints
    end = grasp.joints["grasp"].joints
    t = np.linspace(0.0, 1.0, samples)[:, None, None]
    points = forward_kinematics(hand, start + t * (end - start), grasp.joints["grasp"].abduction)
    world_z = points @ grasp.wrist_pose[2, :3] + grasp.wrist_pose[2, 3]  # (S, D, J + 1)
    clearance = float(np.min(world_z - point_radii(hand))) - ground_z
    return max(0.0, error_z - clearance)


def _above_table(cloud: PointCloud) -> PointCloud:
    """The points of ``cloud`` above :data:`TABLE_HEIGHT`."""
    keep = cloud.points[:, 2] > TABLE_HEIGHT
    return PointCloud(
        points=cloud.points[keep], normals=cloud.normals[keep], view_ids=cloud.view_ids[keep]
    )


_KINDS = {".npz": "scan", ".png": "depth", ".npy": "depth", ".pcd": "cloud", ".ply": "cloud"}


def _bad_source(source: object, *, more: str = "") -> PlanningError:
    return PlanningError(
        f"source: expected a scene name, a path, a ScanSet, a PointCloud{more}, "
        f"got {type(source).__name__}"
    )


def prepare(
    source: str | Path | ScanSet | PointCloud,
    *,
    options: PlanOptions | None = None,
    segment_options: SegmentOptions | None = None,
) -> Prepared:
    """Scan, segment and fuse ``source`` once, for :func:`plan` to plan for any task: a
    built-in scene name (:func:`scene_names`), a path (mesh, scan ``.npz``, depth image with
    its camera JSON, ``.ply``/``.pcd`` cloud; see ``preshape.sensing.readers``), a
    :class:`ScanSet` or a :class:`PointCloud`.

    Scenes and meshes are scanned by the simulated striper's two default views; the views (or
    the cloud, resampled by segmentation onto one virtual view per view id) are segmented
    (``segment_options``), and the points above the table fused, one per voxel of
    ``options.voxel``, to serve as obstacles. An input with no graspable feature raises
    :class:`PlanningError`.
    """
    start = time.perf_counter()
    voxel = (options or PlanOptions()).voxel
    kind: str
    data: ScanSet | PointCloud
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
        data = read_input(path)
        kind = _KINDS.get(path.suffix.lower(), "mesh")
        if isinstance(data, PointCloud):
            kind = "cloud"  # a PLY without faces
    else:
        raise _bad_source(source)
    sensed = time.perf_counter()
    segmentation = segment(data, options=segment_options)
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
        cloud = fuse(data, min_height=TABLE_HEIGHT, voxel=voxel)
        n_points = sum(
            int(np.count_nonzero(view.points_world()[..., 2] > TABLE_HEIGHT)) for view in data.views
        )
    if not segmentation.features:
        raise PlanningError(f"input {label!r}: segmentation found no graspable feature")
    return Prepared(
        features=tuple(segmentation.features),
        obstacles=cloud.points,
        obstacle_normals=cloud.normals,
        plan_input=PlanInput(
            kind=kind, source=name, T_world_object=pose, n_views=n_views, n_points=n_points
        ),
        sensing=sensed - start,
        segmentation=segmented - sensed,
        seconds=time.perf_counter() - start,
        voxel=voxel,
        scans=data if isinstance(data, ScanSet) else None,
    )


def plan(
    source: str | Path | ScanSet | PointCloud | Prepared | Sequence[FeatureLike],
    *,
    task: Preshape | str,
    hand: Hand | str | Path = "paper",
    wrist_error: float | ArrayLike = 0.01,
    options: PlanOptions | None = None,
    segment_options: SegmentOptions | None = None,
) -> Plan:
    """Plan grasps from ``source``: anything :func:`prepare` takes, an input it prepared
    (planned as it is: ``segment_options`` do not apply, and ``options.voxel`` must be the
    one it was prepared with), or a list of features.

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
        ready, before = prepare(source, options=options, segment_options=segment_options), 0.0
    elif isinstance(source, list | tuple):
        return plan_features(
            source, hand=hand, task=preshape, wrist_error=wrist_error, options=options
        )
    else:
        raise _bad_source(source, more=", a prepared input or a list of features")
    result = plan_features(
        ready.features,
        hand=hand,
        task=preshape,
        wrist_error=wrist_error,
        options=options,
        obstacles=ready.obstacles,
        obstacle_normals=ready.obstacle_normals,
        plan_input=ready.plan_input,
    )
    return replace(
        result,
        timings={
            "sensing": ready.sensing,
            "segmentation": ready.segmentation,
            "planning": result.timings["planning"],
            "total": before + time.perf_counter() - start,
        },
    )
