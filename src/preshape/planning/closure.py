"""Choice of digit trajectory and expansion of the preshape (the paper's last two steps).

For each trajectory (PROXIMAL, DISTAL) the fitted preshape is opened along it — all digits
alike, so that it stays a preshape — until every link clears the object by the wrist error
box's half-diagonal (the farthest the palm can be off) and the ground by ``ground_clearance``;
from there each digit closes alone until it first touches
something. The trajectory is kept only if at the planned wrist pose each digit meets its own
feature first, and at every sampled wrist error (the corners of the error box) each digit
still meets the object before a moving joint reaches its limit. Of the kept ones the one of
least actual closure distance (the
root sum of squares of the tips' path lengths from the expanded preshape to contact) is chosen;
the other's record says why it was not.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from preshape.hand import Hand, Trajectory, TrajectoryKind, trajectory
from preshape.planning.collision import (
    GROUND,
    NO_FEATURE,
    NOTHING,
    Obstacles,
    Slabs,
    Sweep,
    clearance_at,
    first_contacts,
    meets_object,
    touching_point,
)
from preshape.planning.fitting import Fit
from preshape.planning.options import PlanOptions
from preshape.planning.sets import FeatureLike, FloatArray, GraspingSet

ROLES = ("thumb", "finger1", "finger2")
_OPEN_SAMPLES = 12
_OPEN_REFINE = 33  # openings tried within the step before the first clear one
_OPEN_CHUNK = 4  # openings tried at once, up to the first that clears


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


def box_offsets(wrist_error: FloatArray) -> FloatArray:
    """The centre and the 8 corners of the wrist error box ``±wrist_error`` (3,) m: (9, 3),
    in the palm frame."""
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return np.concatenate([np.zeros((1, 3)), corners * wrist_error])


def error_poses(T: FloatArray, wrist_error: FloatArray) -> FloatArray:
    """The wrist pose ``T`` (4, 4) moved to each corner of the error box: (8, 4, 4).

    The box is in the palm frame — x along the thumb's closure, y across it, z along the palm
    normal — so that its meaning does not depend on how the object lies.
    """
    offsets = box_offsets(wrist_error)[1:]
    poses = np.repeat(T[None], len(offsets), axis=0)
    poses[:, :3, 3] += offsets @ T[:3, :3].T
    return poses


def _miss(sweep: Sweep, pose: int, digit: int, wanted: int) -> str | None:
    met = int(sweep.feature[pose, digit])
    if met == wanted:
        return None
    if met == NOTHING:
        return f"closes to its joint limit without meeting feature {wanted}"
    if met == GROUND:
        return f"meets the ground before feature {wanted}"
    if met == NO_FEATURE:
        return f"meets an ungraspable part of the object before feature {wanted}"
    return f"meets feature {met} before its own feature {wanted}"


def _limit_name(hand: Hand, kind: TrajectoryKind, start: FloatArray) -> str:
    """The moving joint that ends the closing travel, with its limit in degrees."""
    traj = trajectory(hand, kind, start, abduction=0.0)
    moving = np.flatnonzero(traj.rates != 0)
    room = np.where(
        traj.rates[moving] > 0,
        (hand.upper[moving] - start[0, moving]) / traj.rates[moving],
        (hand.lower[moving] - start[0, moving]) / traj.rates[moving],
    )
    j = int(moving[np.argmin(room)])
    limit = hand.upper[j] if traj.rates[j] > 0 else hand.lower[j]
    return f"{hand.joint_names[j]} joint limit ({math.degrees(limit):.0f} deg)"


def try_trajectory(
    kind: TrajectoryKind,
    fit: Fit,
    gset: GraspingSet,
    hand: Hand,
    obstacles: Obstacles,
    wrist_error: FloatArray,
    features: Mapping[int, FeatureLike],
    *,
    options: PlanOptions,
    slabs: tuple[Callable[[], Slabs], Callable[[], Slabs]] | None = None,
) -> TrajectoryOutcome:
    """Expand ``fit``'s preshape along ``kind`` and close it at the planned and erred poses.

    ``slabs`` are functions giving the :func:`point_slabs` of the planned pose and of the
    erred poses (:func:`error_poses`), shared by the trajectories tried on one fit: the
    planned pose's are needed only by a trajectory that closes, the erred poses' only by one
    that meets its features at the planned pose.
    """
    assert fit.joints is not None  # a feasible fit has its joints and pose
    assert fit.T_world_palm is not None
    nan3 = np.full(3, np.nan)
    q0, delta, T = fit.joints, fit.abduction, fit.T_world_palm
    rates = trajectory(hand, kind, q0, abduction=delta).rates
    moving = rates > 0
    open_max = float(np.min((q0[0, moving] - hand.lower[moving]) / rates[moving]))
    open_max = max(open_max, 0.0)
    # The palm may be off by any corner of the box, so clear by its half-diagonal.
    need = float(np.linalg.norm(wrist_error))

    gaps_of = clearance_at(hand, delta, T, obstacles, reach=need + 1e-3)

    def gaps(amount: FloatArray) -> tuple[FloatArray, FloatArray]:
        return gaps_of(q0[None] - amount[:, None, None] * rates)

    def clear(obj: FloatArray, ground: FloatArray) -> NDArray[np.bool_]:
        ok: NDArray[np.bool_] = (obj >= need) & (ground >= options.ground_clearance)
        return ok

    # As the opening changes by d, no point of a link moves more than ``speed`` * |d| (each
    # moving joint turns by its rate times d, and a point is at most the rest of the digit
    # from it), so neither gap changes more: an opening that misses a clearance by some margin
    # rules out the openings within margin / speed of it.
    beyond = np.cumsum(hand.link_lengths[:, ::-1], axis=1)[:, ::-1]  # (D, J)
    speed = float(np.max(beyond @ np.abs(rates)))

    def first_clear(amount: FloatArray) -> tuple[int, FloatArray, FloatArray]:
        """The index of the first opening of ``amount`` that clears (−1 if none) and the
        gaps of the openings measured (NaN for the others). A few are tried at a time, the
        first ones not yet ruled out. When none clears, the openings that may come nearest
        to clearing are all measured."""
        obj, ground = np.full(len(amount), np.nan), np.full(len(amount), np.nan)
        open_ = np.ones(len(amount), dtype=bool)  # not yet measured nor ruled out
        bound = np.full(len(amount), np.inf)  # the most by which each could clear
        while open_.any():
            tried = np.flatnonzero(open_)[:_OPEN_CHUNK]
            obj[tried], ground[tried] = gaps(amount[tried])
            open_[tried] = False
            ok = clear(obj[tried], ground[tried])
            if ok.any():
                return int(tried[np.argmax(ok)]), obj, ground
            margin = np.minimum(obj[tried] - need, ground[tried] - options.ground_clearance)
            step = speed * np.abs(amount[:, None] - amount[tried])
            bound = np.minimum(bound, (margin + step * (1.0 + 1e-9)).min(axis=1))
            open_ &= bound >= 0.0
        best = np.nanmax(np.minimum(obj - need, ground - options.ground_clearance))
        left = np.isnan(obj) & (bound >= best)
        if left.any():
            obj[left], ground[left] = gaps(amount[left])
        return -1, obj, ground

    roles = hand.role_indices

    def close_at_plan(path: Trajectory) -> tuple[Sweep, FloatArray]:
        """First contacts of ``path`` at the planned pose, and each role's tip travel to them."""
        reach = first_contacts(
            hand,
            path,
            T[None],
            obstacles,
            samples=options.trajectory_samples,
            bisections=options.bisections,
            slabs=None if slabs is None else slabs[0](),
        )
        travel = path.arc_length(reach.lam[0])
        return reach, np.array([travel[roles[r]] for r in ROLES])

    if options.trajectory is not None and kind.value != options.trajectory:
        return TrajectoryOutcome.rejection(
            kind, f"not tried: the trajectory is fixed to {options.trajectory}"
        )

    amounts = np.linspace(0.0, open_max, _OPEN_SAMPLES)
    first, obj, ground = first_clear(amounts)
    if first < 0:
        # Opened as far as the joints go, how far would it close (asked only by the note of
        # another, chosen trajectory), and what stops it opening?
        worst = int(np.nanargmax(np.minimum(obj - need, ground - options.ground_clearance)))
        widest = q0 - amounts[worst] * rates

        def closure_when_widest() -> FloatArray:
            reach, actual = close_at_plan(trajectory(hand, kind, widest, abduction=delta))
            return nan3 if np.any(np.isin(reach.feature[0], (NOTHING, GROUND))) else actual

        j = int(np.flatnonzero(moving)[np.argmin(q0[0, moving] - hand.lower[moving])])
        return TrajectoryOutcome.rejection(
            kind,
            f"its {hand.joint_names[j]} joint is at {math.degrees(q0[0, j]):.0f} deg in the "
            f"preshape, near its limit ({math.degrees(hand.lower[j]):.0f} deg): opening along it "
            f"leaves at most {obj[worst] * 1e3:.1f} mm to the object and "
            f"{ground[worst] * 1e3:.1f} mm to the ground, where the wrist error needs "
            f"{need * 1e3:.1f} mm and the ground {options.ground_clearance * 1e3:.1f} mm",
            pending=closure_when_widest,
        )
    opening, clearance, ground_gap = float(amounts[first]), float(obj[first]), float(ground[first])
    if first > 0:
        # The least opening that clears, on a fine grid of the step before the first clear one
        # (whose last opening clears).
        finer = np.linspace(amounts[first - 1], amounts[first], _OPEN_REFINE)
        k, obj_finer, ground_finer = first_clear(finer)
        if k >= 0:
            opening, clearance = float(finer[k]), float(obj_finer[k])
            ground_gap = float(ground_finer[k])
    expanded = q0 - opening * rates
    closing = trajectory(hand, kind, expanded, abduction=delta)
    poses = error_poses(T, wrist_error)
    nominal, per_role = close_at_plan(closing)
    lam = nominal.lam[0]
    for role, fid in zip(ROLES, gset.ids, strict=True):
        miss = _miss(nominal, 0, roles[role], fid)
        if miss is not None and int(nominal.feature[0, roles[role]]) not in (NOTHING, GROUND):
            # Touching something else of the object first still grasps the feature if the
            # digit touches that too, within the contact tolerance (an edge beside a face).
            own = features[fid]
            _, _, gap = touching_point(
                hand,
                closing.joints(lam),
                delta,
                T,
                roles[role],
                own.points,
                own.normals,
            )
            if gap <= options.contact_tolerance:
                miss = None
        if miss is not None:
            return TrajectoryOutcome.rejection(kind, f"at the planned wrist pose the {role} {miss}")
    # Under wrist error a trajectory must still meet the object (the paper: "intersect the
    # object over the error range of wrist positions"), wherever on it.
    erred = meets_object(
        hand,
        closing,
        poses,
        obstacles,
        samples=max(options.trajectory_samples // 2, 4),
        slabs=None if slabs is None else slabs[1](),
    )
    for p, offset in enumerate(box_offsets(wrist_error)[1:]):
        for role in ROLES:
            if not erred[p, roles[role]]:
                shown = ", ".join(f"{v * 1e3:+.0f}" for v in offset)
                return TrajectoryOutcome.rejection(
                    kind,
                    f"under a wrist error of ({shown}) mm (palm x, y, z) the {role} reaches its "
                    f"{_limit_name(hand, kind, expanded)} without meeting the object",
                    actual=per_role,
                )
    grasp = closing.joints(lam)
    order = [roles[r] for r in ROLES]
    return TrajectoryOutcome(
        kind=kind,
        accepted=True,
        reason="",
        opening=opening,
        clearance=clearance,
        ground_gap=ground_gap,
        actual=per_role,
        actual_total=_total(per_role),
        expanded=expanded,
        grasp=grasp,
        contacts=nominal.point[0, order],
        normals=nominal.normal[0, order],
        links=tuple(int(v) for v in nominal.link[0, order]),
        travel_left=closing.travel[order] - lam[order],
    )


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
