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
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from preshape.arrays import FloatArray
from preshape.hand import ROLES, Trajectory, TrajectoryKind, trajectory
from preshape.planning.clearance import touching_point
from preshape.planning.context import PlanContext
from preshape.planning.digit_planes import Slabs, point_slabs
from preshape.planning.expansion import Opening, open_preshape
from preshape.planning.first_contacts import FirstContacts, first_contacts, meets_object
from preshape.planning.fitting import Fit
from preshape.planning.obstacles import GROUND, NO_FEATURE, NOTHING
from preshape.planning.sets import GraspingSet
from preshape.planning.wrist_error import box_corners, error_poses


@dataclass(frozen=True, eq=False)
class TrajectoryOutcome:
    """One trajectory tried on a fitted preshape.

    ``opening`` radians of driver the preshape was opened by; ``clearance`` (m) of the
    expanded preshape from the object and ``ground_gap`` (m) from the ground (NaN for a
    rejection); ``actual`` (3,) metres, each digit's tip path from the expanded preshape to
    contact (thumb, finger 1, finger 2; NaN where it met nothing of its own), ``actual_total``
    their root sum of squares; ``expanded`` and ``grasp`` joints
    (n_digits, n_joints) radians; ``contacts``, ``normals`` (3, 3) and ``links`` (3,) per role
    at the planned pose; ``travel_left`` (3,) radians of driver travel left at contact.
    ``pending``, for a trajectory rejected before it closed, measures its ``actual`` closure
    when asked (:meth:`measured`): only another trajectory's note tells it.
    """

    kind: TrajectoryKind
    accepted: bool
    reason: str
    opening: float
    clearance: float
    ground_gap: float
    actual: FloatArray
    actual_total: float
    expanded: FloatArray | None
    grasp: FloatArray | None
    contacts: FloatArray | None
    normals: FloatArray | None
    links: tuple[int, ...]
    travel_left: FloatArray | None
    pending: Callable[[], FloatArray] | None = None

    @classmethod
    def rejection(
        cls,
        kind: TrajectoryKind,
        reason: str,
        *,
        actual: FloatArray | None = None,
        pending: Callable[[], FloatArray] | None = None,
    ) -> TrajectoryOutcome:
        """A rejected ``kind`` for ``reason``, with its ``actual`` closure (3,) m when known
        (NaN otherwise) or the function that measures it."""
        actual = np.full(3, np.nan) if actual is None else actual
        return cls(
            kind=kind,
            accepted=False,
            reason=reason,
            opening=math.nan,
            clearance=math.nan,
            ground_gap=math.nan,
            actual=actual,
            actual_total=_total(actual),
            expanded=None,
            grasp=None,
            contacts=None,
            normals=None,
            links=(),
            travel_left=None,
            pending=pending,
        )

    def measured(self) -> TrajectoryOutcome:
        """This outcome with its actual closure measured (itself when it was)."""
        if self.pending is None:
            return self
        actual = self.pending()
        return replace(self, actual=actual, actual_total=_total(actual), pending=None)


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
        assert self.fit.T_world_palm is not None  # a feasible fit has its pose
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
        return TrajectoryOutcome.rejection(
            kind, f"not tried: the trajectory is fixed to {options.trajectory}"
        )
    assert fit.joints is not None  # a feasible fit has its joints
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
        return TrajectoryOutcome.rejection(kind, f"at the planned wrist pose the {miss}")
    miss = _erred_miss(closing, trial)
    if miss is not None:
        return TrajectoryOutcome.rejection(kind, miss, actual=per_role)
    roles = [hand.role_indices[r] for r in ROLES]
    lam = nominal.lam[0]
    return TrajectoryOutcome(
        kind=kind,
        accepted=True,
        reason="",
        opening=opening.amount,
        clearance=opening.clearance,
        ground_gap=opening.ground_gap,
        actual=per_role,
        actual_total=_total(per_role),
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
) -> TrajectoryOutcome:
    """The rejection of ``kind`` whose preshape, opened along ``rates`` as far as the joints
    go, comes no nearer to clearing than ``opening``: what stops it opening, and (asked only
    by the note of another, chosen trajectory) how far it would close from there."""
    assert trial.fit.joints is not None
    hand, options = trial.context.hand, trial.context.options
    q0 = trial.fit.joints
    moving = rates > 0
    j = int(np.flatnonzero(moving)[np.argmin(q0[0, moving] - hand.lower[moving])])
    return TrajectoryOutcome.rejection(
        kind,
        f"its {hand.joint_names[j]} joint is at {math.degrees(q0[0, j]):.0f} deg in the "
        f"preshape, near its limit ({math.degrees(hand.lower[j]):.0f} deg): opening along it "
        f"leaves at most {opening.clearance * 1e3:.1f} mm to the object and "
        f"{opening.ground_gap * 1e3:.1f} mm to the ground, where the wrist error needs "
        f"{_need(trial) * 1e3:.1f} mm and the ground {options.ground_clearance * 1e3:.1f} mm",
        pending=functools.partial(_closure_from, kind, q0 - opening.amount * rates, trial),
    )


def _closure_from(kind: TrajectoryKind, start: FloatArray, trial: FitTrial) -> FloatArray:
    """Each role's tip travel (3,) m along ``kind`` from the joints ``start`` (D, J) radians
    to its first contact at the fit's planned pose; NaN where a digit meets nothing or the
    ground."""
    path = trajectory(trial.context.hand, kind, start, abduction=trial.fit.abduction)
    reach, actual = _close_at_plan(path, trial)
    return np.full(3, np.nan) if np.any(np.isin(reach.feature[0], (NOTHING, GROUND))) else actual


def _planned_miss(closing: Trajectory, nominal: FirstContacts, trial: FitTrial) -> str | None:
    """How a role's digit closing along ``closing`` at the planned pose misses its feature of
    the set (first contacts ``nominal``), as "{role} {what it does}"; None when none does."""
    context = trial.context
    hand, roles = context.hand, context.hand.role_indices
    for role, fid in zip(ROLES, trial.gset.ids, strict=True):
        miss = _miss(nominal, 0, roles[role], fid)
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
            return f"{role} {miss}"
    return None


def _erred_miss(closing: Trajectory, trial: FitTrial) -> str | None:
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
                shown = ", ".join(f"{v * 1e3:+.0f}" for v in offset)
                return (
                    f"under a wrist error of ({shown}) mm (palm x, y, z) the {role} reaches its "
                    f"{_limit_name(closing)} without meeting the object"
                )
    return None


def _miss(contacts: FirstContacts, pose: int, digit: int, wanted: int) -> str | None:
    """What ``digit`` meets at ``pose`` of ``contacts`` instead of feature ``wanted``, or None
    when it meets that feature."""
    met = int(contacts.feature[pose, digit])
    if met == wanted:
        return None
    if met == NOTHING:
        return f"closes to its joint limit without meeting feature {wanted}"
    if met == GROUND:
        return f"meets the ground before feature {wanted}"
    if met == NO_FEATURE:
        return f"meets an ungraspable part of the object before feature {wanted}"
    return f"meets feature {met} before its own feature {wanted}"


def _limit_name(closing: Trajectory) -> str:
    """The moving joint that ends the travel of ``closing``, with its limit in degrees."""
    hand, rates, start = closing.hand, closing.rates, closing.start
    moving = np.flatnonzero(rates != 0)
    room = np.where(
        rates[moving] > 0,
        (hand.upper[moving] - start[0, moving]) / rates[moving],
        (hand.lower[moving] - start[0, moving]) / rates[moving],
    )
    j = int(moving[np.argmin(room)])
    limit = hand.upper[j] if rates[j] > 0 else hand.lower[j]
    return f"{hand.joint_names[j]} joint limit ({math.degrees(limit):.0f} deg)"


def choose_trajectory(
    outcomes: dict[TrajectoryKind, TrajectoryOutcome],
) -> tuple[TrajectoryOutcome | None, dict[TrajectoryKind, str]]:
    """The accepted outcome of least actual closure, and a note on each trajectory."""
    accepted = [o for o in outcomes.values() if o.accepted]
    chosen = min(accepted, key=lambda o: o.actual_total) if accepted else None
    if chosen is not None:
        outcomes = {kind: o.measured() for kind, o in outcomes.items()}
    notes: dict[TrajectoryKind, str] = {}
    for kind, o in outcomes.items():
        closure = (
            f"actual closure {o.actual_total * 1e3:.1f} mm" if math.isfinite(o.actual_total) else ""
        )
        if o is chosen:
            others = [
                f"{p.kind.value} {p.actual_total * 1e3:.1f} mm"
                for p in outcomes.values()
                if p is not o and math.isfinite(p.actual_total)
            ]
            against = f" (against {', '.join(others)})" if others else ""
            notes[kind] = f"chosen: {closure}{against}"
        elif o.accepted and chosen is not None:
            notes[kind] = (
                f"not chosen: {closure}, more than {chosen.kind.value}'s "
                f"{chosen.actual_total * 1e3:.1f} mm"
            )
        else:
            smaller = ""
            if chosen is not None and math.isfinite(o.actual_total):
                relation = "smaller" if o.actual_total < chosen.actual_total else "larger"
                smaller = (
                    f"{closure}, {relation} than {chosen.kind.value}'s "
                    f"{chosen.actual_total * 1e3:.1f} mm, but "
                )
            notes[kind] = f"rejected: {smaller}{o.reason}"
    return chosen, notes


def clear_of_ground(outcome: TrajectoryOutcome, ground: float) -> TrajectoryOutcome:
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
