"""Digit against digit: whether two digits of the hand overlap, in many configurations at once.

Each digit is its link capsules and its fingertip sphere (a capsule of no length about the
tip point); two parts touch where the closest distance of their axes is no more than the sum
of their radii. The planner asks it of the preshape, of the expanded preshape and along the
closure to the grasp (:func:`closure_overlap`), as the digits close together: every moving
joint at the same speed, each digit stopping at its own contact (as the simulator drives
them).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray
from preshape.hand import Hand, forward_kinematics
from preshape.planning.reasons import Number

#: Metres: parts that come this close to overlapping, or overlap by less, touch without
#: passing into each other (digits lying side by side, to within rounding).
TOUCH = 1e-6

_TINY = 1e-18  # m²: a segment shorter than a nanometre is its point


def segment_distances(p0: ArrayLike, p1: ArrayLike, q0: ArrayLike, q1: ArrayLike) -> FloatArray:
    """Closest distance (m) between the segments ``p0``–``p1`` and ``q0``–``q1``.

    Each argument is ``(..., 3)`` metres, broadcast against the others; returns ``(...)``.
    A segment of no length is its point; parallel segments are handled (Ericson, *Real-Time
    Collision Detection*, 5.1.9: the closest point of one line clamped to its segment, that
    of the other to it, and back).
    """
    p, q = np.asarray(p0, dtype=float), np.asarray(q0, dtype=float)
    d1, d2 = np.asarray(p1, dtype=float) - p, np.asarray(q1, dtype=float) - q
    r = p - q
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    b = np.einsum("...i,...i->...", d1, d2)
    c = np.einsum("...i,...i->...", d1, r)
    f = np.einsum("...i,...i->...", d2, r)
    point_p, point_q = a <= _TINY, e <= _TINY
    safe_a, safe_e = np.where(point_p, 1.0, a), np.where(point_q, 1.0, e)
    denom = a * e - b * b
    # Lines not parallel (the sine of their angle above 1e-6): the closest point of the
    # first; parallel ones may take any, here its start.
    crossing = denom > 1e-12 * a * e
    s = np.where(crossing, np.clip((b * f - c * e) / np.where(crossing, denom, 1.0), 0.0, 1.0), 0.0)
    s = np.where(point_q, np.clip(-c / safe_a, 0.0, 1.0), s)
    t = np.where(point_q, 0.0, (b * s + f) / safe_e)
    # Where the second segment's closest point falls off its ends, clamp it and take the
    # first's closest point to that end.
    s = np.where(
        t < 0.0,
        np.clip(-c / safe_a, 0.0, 1.0),
        np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s),
    )
    t = np.clip(t, 0.0, 1.0)
    s = np.where(point_p, 0.0, s)
    t = np.where(point_p, np.where(point_q, 0.0, np.clip(f / safe_e, 0.0, 1.0)), t)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    distance: FloatArray = np.sqrt(np.einsum("...i,...i->...", gap, gap))
    return distance


@lru_cache(maxsize=8)
def digit_pairs(hand: Hand) -> tuple[tuple[int, int], ...]:
    """Every two digits of ``hand`` (indices, the first lower): ``((0, 1), (0, 2), (1, 2))``."""
    return tuple(combinations(range(hand.n_digits), 2))


def part_radii(hand: Hand) -> FloatArray:
    """``(n_digits, n_joints + 1)`` m: each digit's link radii, then its tip sphere's."""
    radii: FloatArray = np.concatenate([hand.link_radii, hand.tip_radii[:, None]], axis=1)
    return radii


def digit_gaps(hand: Hand, joints: ArrayLike, abduction: float) -> FloatArray:
    """Gaps (m, negative where they overlap) between the parts of every two digits.

    ``joints`` : (..., n_digits, n_joints) radians at one ``abduction`` (rad). Part ``k`` of
    a digit is its link ``k`` (``k`` < n_joints) or its tip sphere (``k`` = n_joints).
    Returns ``(..., n_pairs, n_joints + 1, n_joints + 1)``: pair ``p`` of :func:`digit_pairs`,
    a part of its first digit, a part of its second.
    """
    points = forward_kinematics(hand, joints, abduction)  # (..., D, J + 1, 3)
    # The tip sphere is the segment from the tip point to itself.
    start = np.concatenate([points[..., :-1, :], points[..., -1:, :]], axis=-2)
    end = np.concatenate([points[..., 1:, :], points[..., -1:, :]], axis=-2)  # (..., D, E, 3)
    first, second = (np.array(side) for side in zip(*digit_pairs(hand), strict=True))
    radii = part_radii(hand)
    distance = segment_distances(
        start[..., first, :, None, :],
        end[..., first, :, None, :],
        start[..., second, None, :, :],
        end[..., second, None, :, :],
    )
    gaps: FloatArray = distance - radii[first, :, None] - radii[second, None, :]
    return gaps


@dataclass(frozen=True)
class Overlap:
    """Two digits passing into each other: in configuration ``sample`` of those asked, the
    part ``first_part`` of digit ``first`` and the part ``second_part`` of digit ``second``
    (digit indices; a part is a link index, or n_joints for the tip) overlap by ``depth``
    (m, > 0), the deepest of that configuration."""

    sample: int
    first: int
    second: int
    first_part: int
    second_part: int
    depth: float


def first_overlap(
    hand: Hand, joints: ArrayLike, abduction: float, *, tolerance: float = TOUCH
) -> Overlap | None:
    """The first of the configurations ``joints`` (S, n_digits, n_joints) radians (at
    ``abduction`` rad) in which two digits overlap by more than ``tolerance`` (m), or None."""
    q = np.asarray(joints, dtype=float)
    gaps = digit_gaps(hand, q, abduction).reshape(len(q), -1)
    least = gaps.min(axis=1)
    meeting = np.flatnonzero(least < -tolerance)
    if not len(meeting):
        return None
    sample = int(meeting[0])
    pair, a, b = np.unravel_index(
        int(np.argmin(gaps[sample])), (len(digit_pairs(hand)), hand.n_joints + 1, hand.n_joints + 1)
    )
    first, second = digit_pairs(hand)[int(pair)]
    return Overlap(sample, first, second, int(a), int(b), float(-least[sample]))


def closure_overlap(
    hand: Hand,
    start: ArrayLike,
    rates: ArrayLike,
    lam: ArrayLike,
    abduction: float,
    *,
    samples: int,
) -> tuple[Overlap, float] | None:
    """Whether the digits pass into each other closing from ``start`` (n_digits, n_joints)
    radians along joint ``rates`` (n_joints,), each up to its own contact at ``lam``
    (n_digits,) radians of driver: all move together, each stopping at its own ``lam``.

    ``samples`` (>= 2) evenly spaced from the start (the expanded preshape) to the last
    digit's contact (the grasp) are tested. Returns the first overlap and how far along
    (0 the start, 1 the grasp), or None.
    """
    stops = np.asarray(lam, dtype=float)
    along = np.linspace(0.0, 1.0, samples)
    flex = np.minimum(along[:, None] * float(stops.max(initial=0.0)), stops)  # (S, D)
    q = np.asarray(start, dtype=float) + flex[..., None] * np.asarray(rates, dtype=float)
    overlap = first_overlap(hand, q, abduction)
    return None if overlap is None else (overlap, float(along[overlap.sample]))


def overlap_numbers(hand: Hand, overlap: Overlap) -> dict[str, Number]:
    """The numbers of a reason that two digits meet: the roles (``first``, ``second``), the
    parts (``first_part``, ``second_part``: "proximal link" … or "tip") and the ``overlap``
    (m)."""
    role_of = {index: role for role, index in hand.role_indices.items()}

    def part(k: int) -> str:
        return "tip" if k == hand.n_joints else f"{hand.joint_names[k]} link"

    return {
        "first": role_of[overlap.first],
        "first_part": part(overlap.first_part),
        "second": role_of[overlap.second],
        "second_part": part(overlap.second_part),
        "overlap": overlap.depth,
    }
