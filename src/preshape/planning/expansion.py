"""Expansion of a fitted preshape (the paper's last step): open it along a digit trajectory —
all digits alike, so that it stays a preshape — until every link clears the object by the
wrist error box's half-diagonal (the farthest the palm can be off) and the ground by
``ground_clearance``.

The openings are searched from closed to open within the joint limits, a few at a time; as the
opening changes by d, no point of a link moves more than ``speed`` * |d| (each moving joint
turns by its rate times d, and a point is at most the rest of the digit from it), so neither
gap changes more: an opening that misses a clearance by some margin rules out the openings
within margin / speed of it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from preshape.arrays import FloatArray
from preshape.hand import Hand, point_speeds
from preshape.planning.clearance import clearance_at
from preshape.planning.fitting import Fit
from preshape.planning.obstacles import Obstacles

_OPEN_SAMPLES = 12
_OPEN_REFINE = 33  # openings tried within the step before the first clear one
_OPEN_CHUNK = 4  # openings tried at once, up to the first that clears


@dataclass(frozen=True)
class Opening:
    """How far a fitted preshape opens along a trajectory: ``amount`` radians of driver,
    with the opened preshape's gaps (m) ``clearance`` to the object and ``ground_gap`` to the
    ground. ``clears`` says whether they are enough; when no opening within the joint limits
    is, it is the one that came nearest."""

    amount: float
    clearance: float
    ground_gap: float
    clears: bool


@dataclass(frozen=True, eq=False)
class _Openings:
    """The openings of one preshape, ``joints`` (D, J) radians, along ``rates`` (J,): opened
    by a (radians of driver) it is ``joints - a * rates``, and ``gaps_of`` (:func:`clearance_at`)
    measures its gaps to the object and the ground, which must reach ``need`` and
    ``ground_clearance`` (m). ``speed`` (m/rad) bounds how fast a link point moves."""

    joints: FloatArray
    rates: FloatArray
    gaps_of: Callable[[ArrayLike], tuple[FloatArray, FloatArray]]
    need: float
    ground_clearance: float
    speed: float

    def gaps(self, amount: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Gaps (m) to the object and to the ground of the openings ``amount`` (K,): (K,) each."""
        return self.gaps_of(self.joints[None] - amount[:, None, None] * self.rates)

    def clear(self, obj: FloatArray, ground: FloatArray) -> NDArray[np.bool_]:
        """Whether gaps ``obj`` and ``ground`` (K,) m are enough."""
        ok: NDArray[np.bool_] = (obj >= self.need) & (ground >= self.ground_clearance)
        return ok

    def margin(self, obj: FloatArray, ground: FloatArray) -> FloatArray:
        """The least by which gaps ``obj`` and ``ground`` (K,) m are enough (m; < 0: not)."""
        margin: FloatArray = np.minimum(obj - self.need, ground - self.ground_clearance)
        return margin


def open_preshape(
    hand: Hand,
    fit: Fit,
    rates: FloatArray,
    obstacles: Obstacles,
    *,
    need: float,
    ground_clearance: float,
) -> Opening:
    """The least opening of ``fit``'s preshape along a trajectory of ``rates`` (J,) that
    clears the ``obstacles`` by ``need`` (m) and the ground by ``ground_clearance`` (m), on a
    coarse grid up to the joint limits and then on a fine one in the step before it."""
    q0 = fit.joints
    moving = rates > 0
    open_max = float(np.min((q0[0, moving] - hand.lower[moving]) / rates[moving]))
    open_max = max(open_max, 0.0)
    openings = _Openings(
        joints=q0,
        rates=rates,
        gaps_of=clearance_at(hand, fit.abduction, fit.T_world_palm, obstacles, reach=need + 1e-3),
        need=need,
        ground_clearance=ground_clearance,
        speed=float(np.max(point_speeds(hand, rates))),
    )
    amounts = np.linspace(0.0, open_max, _OPEN_SAMPLES)
    first, obj, ground = _first_clear(openings, amounts)
    if first < 0:
        worst = int(np.nanargmax(openings.margin(obj, ground)))
        return Opening(float(amounts[worst]), float(obj[worst]), float(ground[worst]), False)
    opening, clearance, ground_gap = float(amounts[first]), float(obj[first]), float(ground[first])
    if first > 0:
        # The least opening that clears, on a fine grid of the step before the first clear one
        # (whose last opening clears).
        finer = np.linspace(amounts[first - 1], amounts[first], _OPEN_REFINE)
        k, obj_finer, ground_finer = _first_clear(openings, finer)
        if k >= 0:
            opening, clearance = float(finer[k]), float(obj_finer[k])
            ground_gap = float(ground_finer[k])
    return Opening(opening, clearance, ground_gap, True)


def _first_clear(openings: _Openings, amount: FloatArray) -> tuple[int, FloatArray, FloatArray]:
    """The index of the first opening of ``amount`` (K,) that clears (−1 if none) and the
    gaps (K,) m of the openings measured (NaN for the others). A few are tried at a time, the
    first ones not yet ruled out. When none clears, the openings that may come nearest to
    clearing are all measured."""
    obj, ground = np.full(len(amount), np.nan), np.full(len(amount), np.nan)
    open_ = np.ones(len(amount), dtype=bool)  # not yet measured nor ruled out
    bound = np.full(len(amount), np.inf)  # the most by which each could clear
    while open_.any():
        tried = np.flatnonzero(open_)[:_OPEN_CHUNK]
        obj[tried], ground[tried] = openings.gaps(amount[tried])
        open_[tried] = False
        ok = openings.clear(obj[tried], ground[tried])
        if ok.any():
            return int(tried[np.argmax(ok)]), obj, ground
        margin = openings.margin(obj[tried], ground[tried])
        step = openings.speed * np.abs(amount[:, None] - amount[tried])
        bound = np.minimum(bound, (margin + step * (1.0 + 1e-9)).min(axis=1))
        open_ &= bound >= 0.0
    best = np.nanmax(openings.margin(obj, ground))
    left = np.isnan(obj) & (bound >= best)
    if left.any():
        obj[left], ground[left] = openings.gaps(amount[left])
    return -1, obj, ground
