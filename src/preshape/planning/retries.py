"""Retries of the sets that gave no grasp where steps 4 and 6 put the aperture.

Only an object no set grasps there is tried again: at the other heights of the feasible range,
then, if none grasps there either, at the middle of the range (step 4 as the paper has it)
and with other abductions, and last with the thumb's contact elsewhere on its cut curve. A
grasp found at another height or abduction must also clear the ground by ``ground_clearance``
more than the wrist error box's half-height; a set the ground rule alone failed says how near
it came.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from preshape.arrays import FloatArray
from preshape.hand import Hand
from preshape.planning.context import PlanContext
from preshape.planning.heights import height_range
from preshape.planning.one_set import SetOutcome, plan_set
from preshape.planning.options import PlanOptions
from preshape.planning.reasons import GroundNote, NoGrasp, Retried, TrajectoryNote
from preshape.planning.result import Grasp
from preshape.planning.sets import (
    FeatureLike,
    GraspingSet,
    cached,
    cut_counts,
    opposed_counts,
)


@dataclass(frozen=True)
class Retry:
    """One retry of a set: the aperture plane within half a height step of ``height`` (m),
    with ``options`` and the thumb's contact ``thumb_at`` of the way along its cut curve
    (None: step 5's)."""

    height: float
    options: PlanOptions
    thumb_at: float | None = None


@dataclass(frozen=True)
class GroundMiss:
    """A retry whose only fault was the ground: a trajectory met the set under every corner
    of the wrist error box, but its expanded preshape cleared the ground by only ``gap`` (m),
    the aperture plane at ``height`` (m)."""

    gap: float
    height: float


@dataclass(frozen=True)
class RetriesFailed:
    """A set the retries gave no grasp: why the first try gave none (``first``), and the
    retry that came nearest to clearing the ground when only the ground failed some (else
    None)."""

    first: NoGrasp
    nearest: GroundMiss | None


@dataclass(frozen=True)
class FirstGrasp:
    """What :func:`_first_grasp` found: the ``grasp`` of the first retry that grasps and that
    ``retry`` (both None where none grasps), and the ``nearest`` to clearing the ground of the
    retries only the ground failed before it (None where none was)."""

    grasp: Grasp | None
    retry: Retry | None
    nearest: GroundMiss | None


@dataclass(frozen=True, eq=False)
class FailedSet:
    """A set that gave no grasp where steps 4 and 6 put the aperture: ``why``, step
    4's ``height`` (m; NaN where no height cuts its features), step 6's ``abduction`` (rad;
    NaN where no aperture was fitted) and the ``retry_heights`` (K,) m to retry it at
    (:func:`opposed_heights`; none where ``height`` is NaN)."""

    gset: GraspingSet
    why: NoGrasp
    height: float
    abduction: float
    retry_heights: FloatArray


def retry_sets(
    sets: Sequence[GraspingSet], firsts: Sequence[SetOutcome], context: PlanContext
) -> list[Grasp | NoGrasp]:
    """Per set of ``sets``, none of whose first tries ``firsts`` grasped, a grasp the retries
    found or why there is none: the first try's reason, with a note on the retries the ground
    alone failed."""
    failed = [
        _failed_set(gset, first, context)
        for gset, first in zip(sets, firsts, strict=True)
        if isinstance(first.result, NoGrasp)
    ]
    nearest: list[GroundMiss | None] = [None] * len(failed)
    retried: list[Grasp | RetriesFailed] = []
    for heights in (True, False):
        retried = [_retry_set(f, context, heights=heights) for f in failed]
        nearest = nearer(nearest, retried)
        if any(isinstance(result, Grasp) for result in retried):
            break
    else:
        # Step 5's thumb contacts are central on the thumb's cut curve; where none of them
        # grasps anywhere, contacts from end to end are tried.
        retried = [_retry_thumb(f, context) for f in failed]
        nearest = nearer(nearest, retried)
    return [
        result
        if isinstance(result, Grasp)
        else replace(result.first, ground=_ground(near, context))
        for result, near in zip(retried, nearest, strict=True)
    ]


def nearest_first(grid: FloatArray, first: float) -> FloatArray:
    """(K,) the values of ``grid`` (K,) ordered by their distance from ``first``."""
    out: FloatArray = grid[np.argsort(np.abs(grid - first), kind="stable")]
    return out


def opposed_heights(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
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
    cuts = {
        fid: cut_counts(cached(features[fid]), grid, slab=options.slab, max_tilt=options.max_tilt)
        for fid in dict.fromkeys(gset.ids)
    }
    ok = np.ones(len(grid), dtype=bool)
    for fid in dict.fromkeys((gset.finger1, gset.finger2)):
        ok &= opposed_counts(cuts[gset.thumb], cuts[fid], angle=options.opposition_angle, minimum=1)
    good = grid[ok]
    if len(good) > options.other_heights:
        good = good[np.round(np.linspace(0, len(good) - 1, options.other_heights)).astype(int)]
    return nearest_first(good, first)


def _first_grasp(gset: GraspingSet, context: PlanContext, retries: Iterable[Retry]) -> FirstGrasp:
    """The grasp of the first of ``retries`` that grasps ``gset`` with a trajectory whose
    expanded preshape clears the ground by ``ground_clearance`` more than the box's
    half-height, with that retry. A retried height may be nearer the ground than step 4's:
    there the grasp must clear the ground even with the palm the box's half-height low, so a
    trajectory that does not is rejected, and the other one, if it passes, is chosen though
    its closure be longer (PROXIMAL opens the digits upwards where DISTAL, uncurling a
    preshape whose distal links point inwards, lowers the tips)."""
    half = 0.5 * context.options.height_step
    ground = _retry_ground_need(context)
    nearest: GroundMiss | None = None
    for retry in retries:
        planned = plan_set(
            gset,
            replace(context, options=retry.options),
            within=(retry.height - half, retry.height + half),
            thumb_at=retry.thumb_at,
            ground=ground,
        )
        if isinstance(planned.result, Grasp):
            return FirstGrasp(planned.result, retry, nearest)
        if not math.isnan(planned.ground_gap):
            nearest = _farther(nearest, GroundMiss(planned.ground_gap, planned.height))
    return FirstGrasp(None, None, nearest)


def _retry_ground_need(context: PlanContext) -> float:
    """The gap (m) a retried grasp's expanded preshape must keep to the ground: the ground
    clearance with the palm the wrist error box's half-height low."""
    return context.options.ground_clearance + context.wrist_error[2]


def _farther(one: GroundMiss | None, other: GroundMiss | None) -> GroundMiss | None:
    """Of two retries the ground alone failed (None: no such retry), the one whose expanded
    preshape came farther from the ground; ``one`` on a tie."""
    if one is None:
        return other
    return other if other is not None and other.gap > one.gap else one


def nearer(
    nearest: Sequence[GroundMiss | None], results: Sequence[Grasp | RetriesFailed]
) -> list[GroundMiss | None]:
    """Per set, the nearer to clearing the ground of ``nearest`` and the ``results``' own."""
    return [
        _farther(near, None if isinstance(result, Grasp) else result.nearest)
        for near, result in zip(nearest, results, strict=True)
    ]


def _ground(nearest: GroundMiss | None, context: PlanContext) -> GroundNote | None:
    """The failure's note on the retries the ground alone failed (None when none)."""
    if nearest is None:
        return None
    return GroundNote(nearest.gap, nearest.height, _retry_ground_need(context))


def _failed_set(gset: GraspingSet, first: SetOutcome, context: PlanContext) -> FailedSet:
    """``gset``'s ``first`` try, which gave no grasp, with the heights to retry it at."""
    assert isinstance(first.result, NoGrasp)  # a first try that gave a grasp is not retried
    retry_heights = (
        np.zeros(0)
        if math.isnan(first.height)
        else opposed_heights(
            gset,
            context.features,
            context.hand,
            first.height,
            context.obstacles.ground_z,
            context.options,
        )
    )
    return FailedSet(gset, first.result, first.height, first.abduction, retry_heights)


def _retry_set(failed: FailedSet, context: PlanContext, *, heights: bool) -> Grasp | RetriesFailed:
    """A grasp of a set that gave none where steps 4 and 6 put the aperture, or its first
    reason with the retry nearest to clearing the ground of those only the ground failed.

    Most often a corner of the wrist error box lifts a digit over a small face or shifts it
    beside one. With ``heights`` the other heights of the feasible range are tried, nearest
    first; without, step 4 as the paper has it, without the wrist's vertical error (the
    first try again when that error did not move the height), and, at the height step 4
    takes there, other abductions of the fingers (unless the options hold it). The grasp
    found records why the first was rejected. A grasp at another height or abduction must
    also clear the ground by ``ground_clearance`` more than the box's half-height; one of
    the paper's own step 4 is taken as the paper would.
    """
    gset, first = failed.gset, failed.why
    if math.isnan(failed.height):
        return RetriesFailed(first, None)
    note = Retried(failed.height, first)
    if heights:
        retries = [Retry(float(h), context.options) for h in failed.retry_heights]
    else:
        height, abduction = failed.height, failed.abduction
        if context.wrist_error[2] > 0:
            # Step 4 as the paper has it, at the middle of the range, and its abductions.
            middle = plan_set(gset, context, error_floor=False)
            if isinstance(middle.result, Grasp):
                return _noted(middle.result, note)
            if math.isnan(middle.height):
                return RetriesFailed(first, None)
            height, abduction = middle.height, middle.abduction
        retries = _abduction_retries(height, abduction, context)
    found = _first_grasp(gset, context, retries)
    if found.grasp is None:
        return RetriesFailed(first, found.nearest)
    return _noted(found.grasp, note)


def _abduction_retries(height: float, abduction: float, context: PlanContext) -> list[Retry]:
    """Retries at ``height`` (m) with the abductions, evenly spread over the hand's range, not
    within a quarter of their spacing of step 6's ``abduction`` (rad; NaN where step 6 found
    no aperture), nearest it first; none where the options hold the abduction."""
    hand, options = context.hand, context.options
    if options.fixed_abduction is not None or options.other_abductions == 0:
        return []
    grid = np.linspace(hand.abduction.lower, hand.abduction.upper, options.other_abductions)
    step = (hand.abduction.upper - hand.abduction.lower) / (4 * options.other_abductions)
    # Where step 6 found no aperture at all, from the fingers held parallel outwards.
    fitted = 0.0 if math.isnan(abduction) else abduction
    return [
        Retry(height, replace(options, fixed_abduction=float(d)))
        for d in nearest_first(grid, fitted)
        if math.isnan(abduction) or abs(d - abduction) >= step
    ]


def _retry_thumb(failed: FailedSet, context: PlanContext) -> Grasp | RetriesFailed:
    """A grasp of a set that gave none where steps 4 and 6 put the aperture, nor in
    :func:`_retry_set`'s retries, with the thumb's contact elsewhere on its cut curve; or its
    first reason with the retry nearest to clearing the ground of those only the ground
    failed.

    Step 5 takes the thumb's contact among the central points of its cut curve, yet under
    the wrist error box a contact nearer one end can be the one every corner still meets
    (where the face is taller, or a curved feature's digits land on the part seen). The
    ``other_thumb_contacts`` contacts spread from end to end are tried at step 4's height,
    then at the ``thumb_heights`` other heights nearest it; the first grasp whose expanded
    preshape also clears the ground with the palm the box's half-height low is taken, its
    note saying where the thumb was put, at what height, and what was tried before.
    """
    gset, first, height, others = failed.gset, failed.why, failed.height, failed.retry_heights
    options = context.options
    if math.isnan(height) or options.other_thumb_contacts == 0:
        return RetriesFailed(first, None)
    fractions = nearest_first(np.linspace(0.0, 1.0, options.other_thumb_contacts), 0.5)
    found = _first_grasp(
        gset,
        context,
        (
            Retry(float(h), options, float(fraction))
            for h in (height, *others[: options.thumb_heights])
            for fraction in fractions
        ),
    )
    if found.grasp is None or found.retry is None:
        return RetriesFailed(first, found.nearest)
    grasp, thumb_at = found.grasp, found.retry.thumb_at
    assert thumb_at is not None  # every retry here places the thumb
    # What _retry_set tried before: only what these options let it.
    return _noted(
        grasp,
        Retried(
            height,
            first,
            thumb_at=thumb_at,
            plane=grasp.aperture_plane_z,
            other_heights=len(others),
            vertical=context.wrist_error[2] > 0,
            abductions=options.fixed_abduction is None and options.other_abductions > 0,
        ),
    )


def _noted(grasp: Grasp, retried: Retried) -> Grasp:
    """``grasp`` with how it was ``retried`` added to its chosen trajectory's note."""
    kind = grasp.strategy.trajectory.value
    chosen = grasp.trajectories[kind]
    assert isinstance(chosen, TrajectoryNote)  # the planner's own grasp, not one read back
    note = replace(chosen, retried=retried)
    return replace(grasp, trajectories={**grasp.trajectories, kind: note})
