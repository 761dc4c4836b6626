"""Planning one grasping set: the task preshape fitted (:func:`fit_preshape`), its digits
kept apart, the trajectories tried on it, each grasp's contacts on the features' own points
and their quality held to the hand's friction, one trajectory chosen, and the grasp made of
the choice with its score.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from preshape.hand import ROLES, Hand, Strategy, TrajectoryKind, task_deviation
from preshape.planning.clearance import touching_point
from preshape.planning.context import PlanContext
from preshape.planning.digit_collisions import first_overlap, overlap_numbers
from preshape.planning.fitting import Fit, FitFailure, fit_preshape
from preshape.planning.options import PlanOptions
from preshape.planning.ranking import score
from preshape.planning.reasons import (
    FailureKind,
    NoGrasp,
    Number,
    Rejection,
    RejectionKind,
    TrajectoryNote,
)
from preshape.planning.result import Closure, Contact, Grasp, JointState, Leeway, Quality
from preshape.planning.sets import GraspingSet
from preshape.planning.trajectories import (
    Accepted,
    Rejected,
    choose_trajectory,
    clear_of_ground,
    try_trajectories,
)
from preshape.planning.wrist_error import NO_ERROR
from preshape.quality import epsilon, min_friction


@dataclass(frozen=True)
class SetOutcome:
    """What :func:`plan_set` gives: the grasp or why there is none (``result``), the
    aperture plane's ``height`` (m), the ``abduction`` (rad) and the largest ``ground_gap``
    (m) of the trajectories rejected for the ground alone (NaN where none was)."""

    result: Grasp | NoGrasp
    height: float
    abduction: float
    ground_gap: float = math.nan


def plan_set(
    gset: GraspingSet,
    context: PlanContext,
    *,
    within: tuple[float, float] | None = None,
    error_floor: bool = True,
    thumb_at: float | None = None,
    ground: float | None = None,
) -> SetOutcome:
    """The grasp of one set with the aperture plane ``within`` (low, high) m (None: the
    whole feasible range, where the tips clear the table under the wrist's vertical error
    if ``error_floor``), the thumb's contact ``thumb_at`` of the way along its cut curve
    (None: step 5's), with a trajectory whose expanded preshape clears the ground by
    ``ground`` (m; None: by the expansion's own ``ground_clearance``), or the reason there is
    none; the plane's height (NaN where no height cuts the set's features), the abduction
    (rad; NaN where no aperture was fitted) and, where a trajectory was rejected for
    ``ground`` alone, the largest gap (m) between such an expanded preshape and the ground
    (else NaN)."""
    fit = fit_preshape(
        gset,
        context.features,
        context.table,
        context.obstacles,
        options=context.options,
        within=within,
        wrist_error=context.wrist_error if error_floor else NO_ERROR,
        thumb_at=thumb_at,
    )
    if isinstance(fit, FitFailure):
        return SetOutcome(fit.why, math.nan if within is not None else fit.height, math.nan)
    overlap = first_overlap(context.hand, fit.joints[None], fit.abduction)
    if overlap is not None:
        numbers = overlap_numbers(context.hand, overlap) | {"height": fit.height}
        return SetOutcome(NoGrasp(FailureKind.DIGITS_MEET, numbers), fit.height, fit.abduction)
    outcomes = try_trajectories(fit, gset, context)
    ground_gap = math.nan
    if ground is not None:
        short = [
            o.ground_gap
            for o in outcomes.values()
            if isinstance(o, Accepted) and o.ground_gap < ground
        ]
        ground_gap = max(short, default=math.nan)
        outcomes = {kind: clear_of_ground(o, ground) for kind, o in outcomes.items()}
    held: dict[TrajectoryKind, tuple[tuple[Contact, ...], Quality]] = {}
    for kind, outcome in outcomes.items():
        if isinstance(outcome, Accepted):
            contacts = _contacts(gset, fit, outcome, context)
            quality = _quality(contacts, hand=context.hand)
            slip = _slips(quality, context.options)
            if slip is None:
                held[kind] = contacts, quality
            else:
                outcomes[kind] = Rejected(kind, slip, actual=outcome.actual)
    chosen, notes = choose_trajectory(outcomes)
    if chosen is None:
        rejected = {k: o.rejection for k, o in outcomes.items() if isinstance(o, Rejected)}
        why = NoGrasp(FailureKind.NO_TRAJECTORY, rejected=rejected)
        return SetOutcome(why, fit.height, fit.abduction, ground_gap)
    notes_by_name = {k.value: note for k, note in notes.items()}
    grasp = _grasp(gset, fit, chosen, notes_by_name, context, *held[chosen.kind])
    return SetOutcome(grasp, fit.height, fit.abduction, ground_gap)


def _slips(quality: Quality, options: PlanOptions) -> Rejection | None:
    """Why contacts of ``quality`` do not hold at the hand's friction: they need more in
    their plane, or (where ``options`` require it) are not in force closure at it; None when
    they hold."""
    numbers: dict[str, Number] = {"need": quality.min_friction, "friction": quality.friction}
    if quality.min_friction > quality.friction:
        return Rejection(RejectionKind.FRICTION, numbers)
    if options.require_force_closure and not quality.force_closure:
        return Rejection(RejectionKind.NO_FORCE_CLOSURE, numbers)
    return None


def _grasp(
    gset: GraspingSet,
    fit: Fit,
    chosen: Accepted,
    notes: dict[str, TrajectoryNote],
    context: PlanContext,
    contacts: tuple[Contact, ...],
    quality: Quality,
) -> Grasp:
    """The grasp of ``gset`` by ``fit`` closed along the ``chosen`` trajectory, with the
    ``notes`` on every trajectory tried and its ``contacts`` of ``quality``."""
    hand, task, options = context.hand, context.task, context.options
    points = np.array([c.point for c in contacts])
    deviation = float(np.mean(task_deviation(hand, task, chosen.grasp)))
    closure = Closure(
        projected={r: float(fit.projected[i]) for i, r in enumerate(ROLES)},
        actual={r: float(chosen.actual[i]) for i, r in enumerate(ROLES)},
        projected_total=float(np.sqrt(np.sum(fit.projected**2))),
        actual_total=chosen.actual_total,
    )
    return Grasp(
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
            wrist_error=context.wrist_error,
            travel=float(np.min(chosen.travel_left)),
        ),
        quality=quality,
        task_deviation=deviation,
        trajectories=notes,
        score=score(deviation, quality.min_friction, points, context.obstacles.own, options),
    )


def _contacts(
    gset: GraspingSet, fit: Fit, chosen: Accepted, context: PlanContext
) -> tuple[Contact, ...]:
    """Each role's contact in the ``chosen`` trajectory's grasp of ``fit``. The first contacts
    were found among the thinned points; the feature's own points give each exactly."""
    hand, features = context.hand, context.features
    contacts = []
    for i, role in enumerate(ROLES):
        feature = features[gset.ids[i]]
        point, normal, _ = touching_point(
            hand,
            chosen.grasp,
            fit.abduction,
            fit.T_world_palm,
            hand.role_indices[role],
            feature.points,
            feature.normals,
        )
        contacts.append(
            Contact(
                digit=role,
                point=point.copy(),
                normal=normal / np.linalg.norm(normal),
                feature=gset.ids[i],
                link=chosen.links[i],
            )
        )
    return tuple(contacts)


def _quality(contacts: tuple[Contact, ...], *, hand: Hand) -> Quality:
    """The stability of ``contacts``: the least friction in their plane, force closure and
    ε at the ``hand``'s friction coefficient."""
    points = np.array([c.point for c in contacts])
    normals = np.array([c.normal for c in contacts])
    friction = hand.friction
    # In the plane of the contacts, as the paper limits its stability analysis to the plane.
    least = min_friction(points, normals, planar=True, tol=1e-5)
    # ε > 0 exactly when the origin is inside the hull of the primitive wrenches, which is
    # force closure with the same cones: no linear program of its own.
    eps = epsilon(points, normals, mu=friction)
    mu = least.mu if least else math.inf
    return Quality(
        min_friction=float(mu),
        force_closure=bool(eps),
        epsilon=float(eps.epsilon),
        friction=friction,
    )
