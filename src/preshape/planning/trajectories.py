"""Choice of digit trajectory (the paper's last two steps): each trajectory (PROXIMAL, DISTAL)
tried on a fitted preshape, and the choice between them.

For each trajectory the fitted preshape is expanded along it (:mod:`~preshape.planning.expansion`);
from there each digit closes alone until it first touches something. The trajectory is kept
only if at the planned wrist pose each digit meets its own feature first, and at every sampled
wrist error (the corners of the error box) each digit still meets the object before a moving
joint reaches its limit. Of the kept ones the one of least actual closure distance (the root
sum of squares of the tips' path lengths from the expanded preshape to contact) is chosen; the
other's record says why it was not.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from preshape.arrays import FloatArray
from preshape.hand import ROLES, Trajectory, TrajectoryKind, trajectory
from preshape.planning.clearance import touching_point
from preshape.planning.context import PlanContext
from preshape.planning.digit_collisions import closure_overlap, overlap_numbers
from preshape.planning.digit_planes import Slabs, point_slabs
from preshape.planning.expansion import Opening, open_preshape
from preshape.planning.first_contacts import FirstContacts, first_contacts, meets_object
from preshape.planning.fitting import Fit
from preshape.planning.obstacles import GROUND, NO_FEATURE, NOTHING
from preshape.planning.reasons import (
    NoteKind,
    Number,
    Rejection,
    RejectionKind,
    TrajectoryNote,
)
from preshape.planning.sets import GraspingSet
from preshape.planning.wrist_error import box_corners, error_poses


@dataclass(frozen=True, eq=False)
class Accepted:
    """A trajectory tried on a fitted preshape that passed.

    ``opening`` radians of driver the preshape was opened by; ``clearance`` (m) of the
    expanded preshape from the object and ``ground_gap`` (m) from the ground; ``actual`` (3,)
    metres, each digit's tip path from the expanded preshape to contact (thumb, finger 1,
    finger 2); ``expanded`` and ``grasp`` joints (n_digits, n_joints) radians; ``contacts``,
    ``normals`` (3, 3) and ``links`` (3,) per role at the planned pose; ``travel_left`` (3,)
    radians of driver travel left at contact.
    """

    kind: TrajectoryKind
    opening: float
    clearance: float
    ground_gap: float
    actual: FloatArray
    expanded: FloatArray
    grasp: FloatArray
    contacts: FloatArray
    normals: FloatArray
    links: tuple[int, ...]
    travel_left: FloatArray

    @property
    def actual_total(self) -> float:
        """The root sum of squares (m) of ``actual``."""
        return _total(self.actual)


@dataclass(frozen=True, eq=False)
class Rejected:
    """A trajectory tried on a fitted preshape that was rejected, and why (``rejection``),
    with its ``actual`` closure (3,) m where known (NaN otherwise). ``pending``, for one
    rejected before it closed, measures its ``actual`` closure when asked (:meth:`measured`):
    only another trajectory's note tells it."""

    kind: TrajectoryKind
    rejection: Rejection
    actual: FloatArray = field(default_factory=lambda: np.full(3, np.nan))
    pending: Callable[[], FloatArray] | None = None

    @property
    def actual_total(self) -> float:
        """The root sum of squares (m) of ``actual``, NaN unless all known."""
        return _total(self.actual)

    def measured(self) -> Rejected:
        """This rejection with its actual closure measured (itself when it was)."""
        if self.pending is None:
            return self
        return replace(self, actual=self.pending(), pending=None)


TrajectoryOutcome = Accepted | Rejected


def _total(actual: FloatArray) -> float:
    """Root sum of squares (m) of per-role closures ``actual`` (3,), NaN unless all known."""
    return float(np.sqrt(np.sum(actual**2))) if np.all(np.isfinite(actual)) else math.nan


@dataclass(frozen=True, eq=False)
class FitTrial:
    """What every trajectory tried on the feasible ``fit`` of ``gset`` shares: the
    ``context``, and the :func:`point_slabs` of the fit's planned wrist pose and of its erred
    poses (the corners of the wrist error box, :func:`error_poses`), each made when first
    asked: the planned pose's are needed only by a trajectory that opens clear of the object,
    the erred poses' only by one that also meets its features at the planned pose."""

    gset: GraspingSet
    fit: Fit
    context: PlanContext

    @property
    def pose(self) -> FloatArray:
        """The fit's wrist pose ``T_world_palm`` (4, 4)."""
        return self.fit.T_world_palm

    @cached_property
    def wrist_error(self) -> FloatArray:
        """The wrist error box's half-widths (3,) m, palm frame."""
        return np.array(self.context.wrist_error)

    @cached_property
    def planned(self) -> Slabs:
        """The slabs of the planned pose."""
        return point_slabs(self.context.hand, self.fit.abduction, self.pose, self.context.obstacles)

    @cached_property
    def erred_poses(self) -> FloatArray:
        """The wrist pose moved to each corner of the wrist error box: (8, 4, 4)."""
        return error_poses(self.pose, self.wrist_error)

    @cached_property
    def erred(self) -> Slabs:
        """The slabs of the erred poses."""
        return point_slabs(
            self.context.hand, self.fit.abduction, self.erred_poses, self.context.obstacles
        )


def try_trajectories(
    fit: Fit, gset: GraspingSet, context: PlanContext
) -> dict[TrajectoryKind, TrajectoryOutcome]:
    """Every trajectory tried on ``fit``, the feasible fit of ``gset``
    (:func:`try_trajectory`)."""
    trial = FitTrial(gset, fit, context)
    return {kind: try_trajectory(kind, trial) for kind in TrajectoryKind}


def try_trajectory(kind: TrajectoryKind, trial: FitTrial) -> TrajectoryOutcome:
    """Expand the ``trial``'s fitted preshape along ``kind`` and close it at the planned and
    erred poses."""
    fit, hand, options = trial.fit, trial.context.hand, trial.context.options
    if options.trajectory is not None and kind.value != options.trajectory:
        return Rejected(kind, Rejection(RejectionKind.NOT_TRIED, {"fixed": options.trajectory}))
    rates = trajectory(hand, kind, fit.joints, abduction=fit.abduction).rates
    opening = open_preshape(
        hand,
        fit,
        rates,
        trial.context.obstacles,
        need=_need(trial),
        ground_clearance=options.ground_clearance,
    )
    if not opening.clears:
        return _unopened(kind, rates, opening, trial)
    expanded = fit.joints - opening.amount * rates
    closing = trajectory(hand, kind, expanded, abduction=fit.abduction)
    nominal, per_role = _close_at_plan(closing, trial)
    miss = _planned_miss(closing, nominal, trial)
    if miss is not None:
        return Rejected(kind, miss)
    meet = _digits_meet(closing, nominal, trial)
    if meet is not None:
        return Rejected(kind, meet, actual=per_role)
    miss = _erred_miss(closing, trial)
    if miss is not None:
        return Rejected(kind, miss, actual=per_role)
    roles = [hand.role_indices[r] for r in ROLES]
    lam = nominal.lam[0]
    return Accepted(
        kind=kind,
        opening=opening.amount,
        clearance=opening.clearance,
        ground_gap=opening.ground_gap,
        actual=per_role,
        expanded=expanded,
        grasp=closing.joints(lam),
        contacts=nominal.point[0, roles],
        normals=nominal.normal[0, roles],
        links=tuple(int(v) for v in nominal.link[0, roles]),
        travel_left=closing.travel[roles] - lam[roles],
    )


def _need(trial: FitTrial) -> float:
    """The gap (m) the expanded preshape must keep to the object: the palm may be off by any
    corner of the wrist error box, so its half-diagonal."""
    return float(np.linalg.norm(trial.wrist_error))


def _close_at_plan(path: Trajectory, trial: FitTrial) -> tuple[FirstContacts, FloatArray]:
    """First contacts of ``path`` at the fit's planned pose, and each role's tip travel (3,)
    m to them (thumb, finger 1, finger 2)."""
    context = trial.context
    reach = first_contacts(
        context.hand,
        path,
        trial.pose[None],
        context.obstacles,
        samples=context.options.trajectory_samples,
        bisections=context.options.bisections,
        slabs=trial.planned,
    )
    travel = path.arc_length(reach.lam[0])
    return reach, np.array([travel[context.hand.role_indices[r]] for r in ROLES])


def _unopened(
    kind: TrajectoryKind, rates: FloatArray, opening: Opening, trial: FitTrial
) -> Rejected:
    """The rejection of ``kind`` whose preshape, opened along ``rates`` as far as the joints
    go, comes no nearer to clearing than ``opening``: what stops it opening, and (asked only
    by the note of another, chosen trajectory) how far it would close from there."""
    hand, options = trial.context.hand, trial.context.options
    q0 = trial.fit.joints
    moving = rates > 0
    j = int(np.flatnonzero(moving)[np.argmin(q0[0, moving] - hand.lower[moving])])
    numbers: dict[str, Number] = {
        "joint": hand.joint_names[j],
        "angle": float(q0[0, j]),
        "limit": float(hand.lower[j]),
        "clearance": opening.clearance,
        "ground_gap": opening.ground_gap,
        "need": _need(trial),
        "ground": options.ground_clearance,
    }
    return Rejected(
        kind,
        Rejection(RejectionKind.NO_OPENING, numbers),
        pending=functools.partial(_closure_from, kind, q0 - opening.amount * rates, trial),
    )


def _closure_from(kind: TrajectoryKind, start: FloatArray, trial: FitTrial) -> FloatArray:
    """Each role's tip travel (3,) m along ``kind`` from the joints ``start`` (D, J) radians
    to its first contact at the fit's planned pose; NaN where a digit meets nothing or the
    ground."""
    path = trajectory(trial.context.hand, kind, start, abduction=trial.fit.abduction)
    reach, actual = _close_at_plan(path, trial)
    return np.full(3, np.nan) if np.any(np.isin(reach.feature[0], (NOTHING, GROUND))) else actual


def _planned_miss(closing: Trajectory, nominal: FirstContacts, trial: FitTrial) -> Rejection | None:
    """How a role's digit closing along ``closing`` at the planned pose misses its feature of
    the set (first contacts ``nominal``); None when none does."""
    context = trial.context
    hand, roles = context.hand, context.hand.role_indices
    for role, fid in zip(ROLES, trial.gset.ids, strict=True):
        miss = _miss(nominal, 0, roles[role], fid, role)
        if miss is not None and int(nominal.feature[0, roles[role]]) not in (NOTHING, GROUND):
            # Touching something else of the object first still grasps the feature if the
            # digit touches that too, within the contact tolerance (an edge beside a face).
            own = context.features[fid]
            _, _, gap = touching_point(
                hand,
                closing.joints(nominal.lam[0]),
                trial.fit.abduction,
                trial.pose,
                roles[role],
                own.points,
                own.normals,
            )
            if gap <= context.options.contact_tolerance:
                miss = None
        if miss is not None:
            return miss
    return None


def _digits_meet(closing: Trajectory, nominal: FirstContacts, trial: FitTrial) -> Rejection | None:
    """How two digits pass into each other closing together along ``closing`` from the
    expanded preshape to their first contacts ``nominal`` at the planned pose, sampled as
    the contacts are sought; None when they keep apart."""
    hand = trial.context.hand
    met = closure_overlap(
        hand,
        closing.start,
        closing.rates,
        nominal.lam[0],
        trial.fit.abduction,
        samples=trial.context.options.trajectory_samples,
    )
    if met is None:
        return None
    overlap, at = met
    return Rejection(RejectionKind.DIGITS_MEET, overlap_numbers(hand, overlap) | {"at": at})


def _erred_miss(closing: Trajectory, trial: FitTrial) -> Rejection | None:
    """Why ``closing`` fails under wrist error, where at some corner of the box a digit
    closes to its joint limit without meeting the object; None when every digit meets it at
    every corner. (The paper: the trajectory must "intersect the object over the error range
    of wrist positions", wherever on it.)"""
    context = trial.context
    hand = context.hand
    erred = meets_object(
        hand,
        closing,
        trial.erred_poses,
        context.obstacles,
        samples=max(context.options.trajectory_samples // 2, 4),
        slabs=trial.erred,
    )
    for p, offset in enumerate(box_corners(trial.wrist_error)):
        for role in ROLES:
            if not erred[p, hand.role_indices[role]]:
                x, y, z = (float(v) for v in offset)
                joint, limit = _limit(closing)
                numbers: dict[str, Number] = {
                    "x": x,
                    "y": y,
                    "z": z,
                    "role": role,
                    "joint": joint,
                    "limit": limit,
                }
                return Rejection(RejectionKind.ERRED_MISS, numbers)
    return None


def _miss(
    contacts: FirstContacts, pose: int, digit: int, wanted: int, role: str
) -> Rejection | None:
    """What ``digit`` (of ``role``) meets at ``pose`` of ``contacts`` instead of feature
    ``wanted``, or None when it meets that feature."""
    met = int(contacts.feature[pose, digit])
    if met == wanted:
        return None
    kind = {
        NOTHING: RejectionKind.PLANNED_NOTHING,
        GROUND: RejectionKind.PLANNED_GROUND,
        NO_FEATURE: RejectionKind.PLANNED_UNGRASPABLE,
    }.get(met, RejectionKind.PLANNED_OTHER)
    return Rejection(kind, {"role": role, "wanted": wanted, "met": met})


def _limit(closing: Trajectory) -> tuple[str, float]:
    """The moving joint that ends the travel of ``closing``, and its limit (rad)."""
    hand, rates, start = closing.hand, closing.rates, closing.start
    moving = np.flatnonzero(rates != 0)
    room = np.where(
        rates[moving] > 0,
        (hand.upper[moving] - start[0, moving]) / rates[moving],
        (hand.lower[moving] - start[0, moving]) / rates[moving],
    )
    j = int(moving[np.argmin(room)])
    limit = hand.upper[j] if rates[j] > 0 else hand.lower[j]
    return hand.joint_names[j], float(limit)


def choose_trajectory(
    outcomes: dict[TrajectoryKind, TrajectoryOutcome],
) -> tuple[Accepted | None, dict[TrajectoryKind, TrajectoryNote]]:
    """The accepted outcome of least actual closure, and a note on each trajectory."""
    accepted = [o for o in outcomes.values() if isinstance(o, Accepted)]
    chosen = min(accepted, key=lambda o: o.actual_total) if accepted else None
    if chosen is not None:
        outcomes = {
            kind: o.measured() if isinstance(o, Rejected) else o for kind, o in outcomes.items()
        }
    mine = None if chosen is None else (chosen.kind, chosen.actual_total)
    notes: dict[TrajectoryKind, TrajectoryNote] = {}
    for kind, o in outcomes.items():
        if o is chosen:
            against = tuple(
                (p.kind, p.actual_total)
                for p in outcomes.values()
                if p is not o and math.isfinite(p.actual_total)
            )
            notes[kind] = TrajectoryNote(NoteKind.CHOSEN, o.actual_total, against=against)
        elif isinstance(o, Accepted):
            notes[kind] = TrajectoryNote(NoteKind.NOT_CHOSEN, o.actual_total, chosen=mine)
        else:
            notes[kind] = TrajectoryNote(
                NoteKind.REJECTED, o.actual_total, chosen=mine, rejection=o.rejection
            )
    return chosen, notes


def clear_of_ground(outcome: TrajectoryOutcome, ground: float) -> TrajectoryOutcome:
    """``outcome``, or its rejection where its expanded preshape's gap to the ground is less
    than ``ground`` (m)."""
    if isinstance(outcome, Rejected) or outcome.ground_gap >= ground:
        return outcome
    numbers: dict[str, Number] = {"ground_gap": outcome.ground_gap, "ground": ground}
    return Rejected(outcome.kind, Rejection(RejectionKind.GROUND, numbers), actual=outcome.actual)
