"""Task-specific preshape fitting: the paper's steps 2-7 for one grasping set.

2. The aperture plane, in which the tips lie, is parallel to the ground; the palm faces down.
3. and 4. Its height (:mod:`~preshape.planning.heights`).
5. and 6. The thumb's contact and the aperture at that height
   (:mod:`~preshape.planning.aperture`).
7. The task preshape at the aperture's tip offset gives the joints; their tips' depth below
   the palm fixes the wrist height. Where the palm would then meet the object, the aperture
   plane rises and steps 4-7 are taken again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import PlanningError
from preshape.hand import ROLES, digit_frames, forward_kinematics
from preshape.planning.aperture import Aperture, CutCurve, cut_curves, fit_aperture
from preshape.planning.clearance import palm_gap
from preshape.planning.heights import (
    MIN_CUT_POINTS,
    choose_height,
    height_range,
    wrist_error_floor,
)
from preshape.planning.obstacles import Obstacles
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import PreshapeTable, radial_offset
from preshape.planning.reasons import FailureKind, NoGrasp, Number
from preshape.planning.sets import FeatureLike, GraspingSet
from preshape.planning.wrist_error import NO_ERROR

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class Fit:
    """A fitted task preshape and wrist pose for one grasping set.

    ``T_world_palm`` (4, 4); ``joints`` (n_digits, n_joints) radians, all digits alike;
    ``abduction`` radians; ``height`` the aperture plane's z (m); ``radial_offset`` (m);
    ``projected`` (3,) metres, the projected closure distance of thumb, finger 1, finger 2;
    ``contacts`` (3, 3) metres, where their closure lines meet their features (the surface
    points); ``angles`` (3,) radians between each projected closure and its contact's
    inward normal.
    """

    height: float
    radial_offset: float
    abduction: float
    T_world_palm: FloatArray
    joints: FloatArray
    projected: FloatArray
    contacts: FloatArray
    angles: FloatArray


@dataclass(frozen=True)
class FitFailure:
    """Why a grasping set cannot be fitted (``why``); falsy. ``height`` is the aperture
    plane's z (m) step 4 chose first (NaN when it chose none)."""

    why: NoGrasp
    height: float = math.nan

    def __bool__(self) -> bool:
        return False

    @property
    def reason(self) -> str:
        """The reason as a sentence."""
        return self.why.sentence


def fit_preshape(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
    table: PreshapeTable,
    obstacles: Obstacles,
    *,
    options: PlanOptions,
    within: tuple[float, float] | None = None,
    wrist_error: tuple[float, float, float] = NO_ERROR,
    thumb_at: float | None = None,
) -> Fit | FitFailure:
    """Steps 2-7 for ``gset``: the aperture plane, wrist pose and preshape joints of
    ``table``'s task and hand.

    ``within`` (low, high) m, when given, narrows the heights step 4 chooses from to that
    interval of the feasible range (the planner's other heights when the first one fails).
    Otherwise step 4 keeps, where the range allows, to heights at which the tips clear what
    lies below the features under the ``wrist_error`` box's half-widths (x, y, z) m
    (:func:`wrist_error_floor`): lower down a low palm lands them on the table or the base.
    ``thumb_at``, when given, puts the thumb's contact at that fraction (0 to 1) of the way
    along its cut curve instead of step 5's choice among the central cut points (the
    planner's other thumb contacts when no set grasps otherwise); steps 6 and 7 follow.
    """
    hand = table.hand
    if thumb_at is not None and not 0.0 <= thumb_at <= 1.0:
        raise PlanningError(f"thumb_at {thumb_at!r}: expected a fraction from 0 to 1")
    members = [features[i] for i in dict.fromkeys(gset.ids)]
    low, high = height_range(members, hand, options=options, ground_z=obstacles.ground_z)
    names = ", ".join(str(i) for i in dict.fromkeys(gset.ids))
    if low > high:
        return FitFailure(
            NoGrasp(FailureKind.NO_PLANE, {"features": names, "high": high, "low": low})
        )
    above = -math.inf
    if within is not None:
        low, high = max(low, within[0]), min(high, within[1])
    else:
        above = wrist_error_floor(
            members, hand, obstacles, options=options, wrist_error=wrist_error
        )
    floor, first = low, math.nan
    for _ in range(3):
        height = choose_height(members, 0, floor, high, options=options, above=above)
        if height is None:
            numbers: dict[str, Number] = {
                "low": floor,
                "high": high,
                "features": names,
                "points": MIN_CUT_POINTS,
            }
            return FitFailure(NoGrasp(FailureKind.NO_CUT_HEIGHT, numbers), height=first)
        if math.isnan(first):
            first = height
        fit = _fit_at(gset, features, table, height, options=options, thumb_at=thumb_at)
        if isinstance(fit, FitFailure):
            return replace(fit, height=first)
        gap = palm_gap(hand, fit.abduction, fit.T_world_palm, obstacles)
        need = float(hand.link_radii.max()) + options.palm_clearance
        if gap >= need:
            return fit
        floor = height + (need - gap) + 1e-4
        if floor > high:
            # The tips' depth below the palm.
            depth = float(fit.T_world_palm[2, 3] - fit.height)
            numbers = {"depth": depth, "rise": need - gap, "height": height}
            return FitFailure(NoGrasp(FailureKind.PALM_BLOCKED, numbers), height=first)
    return FitFailure(NoGrasp(FailureKind.PALM_EVERY_HEIGHT), height=first)


def _fit_at(
    gset: GraspingSet,
    features: Mapping[int, FeatureLike],
    table: PreshapeTable,
    height: float,
    *,
    options: PlanOptions,
    thumb_at: float | None = None,
) -> Fit | FitFailure:
    """Steps 5-7 for ``gset`` with the aperture plane at ``height`` (m)."""
    hand = table.hand
    cuts = cut_curves(gset, features, hand, height, options)
    for role, cut, fid in zip(ROLES, cuts, gset.ids, strict=True):
        if len(cut.centres) < MIN_CUT_POINTS:
            numbers: dict[str, Number] = {
                "height": height,
                "feature": fid,
                "role": role,
                "points": MIN_CUT_POINTS,
            }
            return FitFailure(NoGrasp(FailureKind.FEW_CUT_POINTS, numbers))
    aperture = fit_aperture(cuts, table, options=options, thumb_at=thumb_at)
    if aperture is None:
        return FitFailure(_no_meeting(gset, height, options))
    return _placed(cuts, aperture, table, height)


def _placed(
    cuts: tuple[CutCurve, CutCurve, CutCurve],
    aperture: Aperture,
    table: PreshapeTable,
    height: float,
) -> Fit:
    """Step 7: the preshape joints of ``aperture``'s tip offset and the wrist pose that puts
    its tips in the aperture plane at ``height`` (m), the thumb's on its contact of
    ``cuts``."""
    hand = table.hand
    delta, s_value = aperture.abduction, aperture.position
    thumb_cut = cuts[0]
    t = aperture.closure
    joints1 = table.joints(aperture.radial_offset)
    r = float(radial_offset(hand, joints1))
    joints = np.broadcast_to(joints1, (hand.n_digits, hand.n_joints)).copy()
    tips = forward_kinematics(hand, joints, delta)[:, -1, :]
    depth = float(tips[:, 2].mean())
    candidate = aperture.thumb
    x2 = -thumb_cut.normals[candidate]
    y2 = np.array([x2[1], -x2[0]])
    bases, u = digit_frames(hand, delta)
    b_t = bases[hand.thumb_index]
    origin = thumb_cut.centres[candidate] - (b_t[0] + s_value) * x2 - b_t[1] * y2
    T = np.eye(4)
    T[:3, 0] = [x2[0], x2[1], 0.0]
    T[:3, 1] = [y2[0], y2[1], 0.0]
    T[:3, 2] = _DOWN
    T[:3, 3] = [origin[0], origin[1], height + depth]
    index = aperture.contacts
    contacts = np.stack([cuts[i].surface[index[i]] for i in range(3)])
    projected = t + r
    cosines = [1.0]
    for slot, digit in ((1, hand.finger_indices[0]), (2, hand.finger_indices[1])):
        w = -(u[digit, 0] * x2 + u[digit, 1] * y2)
        cosines.append(float(-cuts[slot].normals[index[slot]] @ w))
    angles = np.arccos(np.array(cosines).clip(-1.0, 1.0))
    return Fit(
        height=height,
        radial_offset=r,
        abduction=delta,
        T_world_palm=T,
        joints=joints,
        projected=projected,
        contacts=contacts,
        angles=angles,
    )


def _no_meeting(gset: GraspingSet, height: float, options: PlanOptions) -> NoGrasp:
    """Why no aperture of ``gset`` at ``height`` (m) puts the fingers on their features."""
    numbers: dict[str, Number] = {
        "height": height,
        "finger1": gset.finger1,
        "finger2": gset.finger2,
    }
    if options.fixed_abduction is None:
        return NoGrasp(FailureKind.NO_APERTURE, numbers)
    return NoGrasp(FailureKind.NO_APERTURE_HELD, {**numbers, "abduction": options.fixed_abduction})
