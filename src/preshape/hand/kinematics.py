"""Forward kinematics of every digit, vectorised over many configurations.

A configuration is a joint array ``joints : (..., n_digits, n_joints) float, radians`` and an
abduction ``abduction : (...) float, radians`` (broadcast against the joints' leading axes).
Digit k, turned by its abduction, has base b_k and outward direction u_k; with the link
angles θ_i = q_0 + ... + q_i, link i points along cos θ_i · u_k + sin θ_i · n (n = +z of the
palm frame). Joint positions run from the base to the tip point (the centre of the
fingertip hemisphere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray, read_only
from preshape.errors import HandError
from preshape.hand.model import Hand


@dataclass(frozen=True)
class Capsules:
    """Link capsules of many configurations.

    ``start``, ``end`` : (..., n_digits, n_joints, 3) float, metres — segment endpoints;
    ``radius`` : (n_digits, n_joints) float, metres; ``tip_radius`` : (n_digits,) float,
    metres — the fingertip hemisphere centred on the last ``end``.
    """

    start: FloatArray
    end: FloatArray
    radius: FloatArray
    tip_radius: FloatArray


def apply_coupling(hand: Hand, joints: ArrayLike) -> FloatArray:
    """Return ``joints`` (..., n_joints) with every coupled joint set from its driver."""
    q = np.array(joints, dtype=float)
    names = hand.joint_names
    for i, joint in enumerate(hand.joints):
        if joint.coupling is not None:
            driver = names.index(joint.coupling.driver)
            q[..., i] = joint.coupling.ratio * q[..., driver] + joint.coupling.offset
    return q


def joints_from_free(hand: Hand, free: ArrayLike) -> FloatArray:
    """Full joint values ``(..., n_joints)`` from the free ones ``(..., n_free)`` (radians)."""
    values = np.asarray(free, dtype=float)
    q = np.zeros((*values.shape[:-1], hand.n_joints))
    q[..., list(hand.free_joints)] = values
    return apply_coupling(hand, q)


def check_abduction(hand: Hand, abduction: object) -> float:
    """``abduction`` as a float, checked against the hand's abduction limits (radians)."""
    if isinstance(abduction, bool) or not isinstance(abduction, int | float):
        raise HandError(f"abduction: expected a number of radians, got {abduction!r}")
    low, high = hand.abduction.lower, hand.abduction.upper
    if not low <= abduction <= high:
        raise HandError(
            f"abduction: expected radians in [{low:.6g}, {high:.6g}] "
            f"({math.degrees(low):.1f} to {math.degrees(high):.1f} deg) for hand "
            f"{hand.name!r}, got {abduction!r}"
        )
    return float(abduction)


def digit_frames(hand: Hand, abduction: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Bases and outward directions of the digits turned by ``abduction`` (...) radians.

    Returns ``bases, directions`` : (..., n_digits, 3) float (metres; unit vectors), read-only
    for one abduction.
    """
    delta = np.asarray(abduction, dtype=float)
    if delta.ndim == 0:
        return frames_at(hand, float(delta))
    return _frames(hand, delta)


# A plan asks for the frames of a few abductions many times over.
@lru_cache(maxsize=64)
def frames_at(hand: Hand, abduction: float) -> tuple[FloatArray, FloatArray]:
    """:func:`digit_frames` of one abduction (rad), read-only, kept for the next call."""
    bases, u = _frames(hand, np.asarray(abduction))
    return read_only(bases), read_only(u)


def _frames(hand: Hand, abduction: FloatArray) -> tuple[FloatArray, FloatArray]:
    delta = abduction[..., None]
    signs = hand.abduction_signs  # each +1, -1 or 0, so cos(s δ) and sin(s δ) follow from δ's
    cos = np.where(signs != 0.0, np.cos(delta), 1.0)[..., None]  # (..., D, 1)
    sin = (signs * np.sin(delta))[..., None]
    # Rows: each digit's pivot, then the arm from pivot to base and the direction, which
    # turn together: v is (D, 2, 3).
    geometry = hand.digit_geometry
    pivots, v = geometry[:, 0], geometry[:, 1:]
    turned = np.empty((*cos.shape[:-1], 2, 3))
    turned[..., 0] = cos * v[:, :, 0] - sin * v[:, :, 1]
    turned[..., 1] = sin * v[:, :, 0] + cos * v[:, :, 1]
    turned[..., 2] = v[:, :, 2]
    return pivots + turned[..., 0, :], turned[..., 1, :]


def forward_kinematics(hand: Hand, joints: ArrayLike, abduction: ArrayLike) -> FloatArray:
    """Joint and tip positions in the palm frame.

    ``joints`` : (..., n_digits, n_joints) radians; ``abduction`` : (...) radians.
    Returns ``(..., n_digits, n_joints + 1, 3)`` float, metres: the base, each further joint,
    and the tip point last.
    """
    q = _check_joints(hand, joints)
    delta = np.asarray(abduction, dtype=float)
    # One abduction for all configurations: one set of frames, broadcast below.
    bases, u = digit_frames(
        hand, delta if delta.ndim == 0 else np.broadcast_to(delta, q.shape[:-2])
    )
    theta = np.cumsum(q, axis=-1)
    lengths = hand.link_lengths
    zero = np.zeros((*q.shape[:-1], 1))
    radial = np.concatenate([zero, np.cumsum(lengths * np.cos(theta), axis=-1)], axis=-1)
    normal = np.concatenate([zero, np.cumsum(lengths * np.sin(theta), axis=-1)], axis=-1)
    x = bases[..., 0, None] + radial * u[..., 0, None]
    y = bases[..., 1, None] + radial * u[..., 1, None]
    z = bases[..., 2, None] + normal  # u lies in the palm plane
    points: FloatArray = np.stack([x, y, z], axis=-1)
    return points


def link_capsules(hand: Hand, joints: ArrayLike, abduction: ArrayLike) -> Capsules:
    """The link capsules of configurations shaped as for :func:`forward_kinematics`."""
    points = forward_kinematics(hand, joints, abduction)
    return Capsules(
        start=points[..., :-1, :],
        end=points[..., 1:, :],
        radius=hand.link_radii,
        tip_radius=hand.tip_radii,
    )


def point_speeds(hand: Hand, rates: ArrayLike) -> FloatArray:
    """(D,) m per radian: how fast any point of each digit can move as a trajectory with joint
    ``rates`` (n_joints,) rad/rad advances. Joint j turns every point beyond it about itself, so
    a point moves by at most sum_j |rate_j| times the digit's length beyond joint j."""
    beyond = np.cumsum(hand.link_lengths[:, ::-1], axis=1)[:, ::-1]  # (D, J)
    speeds: FloatArray = beyond @ np.abs(np.asarray(rates, dtype=np.float64))
    return speeds


def point_radii(hand: Hand) -> FloatArray:
    """``(n_digits, n_joints + 1)`` m, how far the hand's surface reaches about each point of
    :func:`forward_kinematics`: a joint's link's radius, and at the tip the larger of the
    last link's and the tip sphere's (a capsule's lowest point is at one of its ends)."""
    tips = hand.tip_radii[:, None]
    radii: FloatArray = np.concatenate(
        [hand.link_radii, np.maximum(hand.link_radii[:, -1:], tips)], axis=1
    )
    return radii


def palm_to_world(T_world_palm: ArrayLike, points: ArrayLike) -> FloatArray:
    """Map palm-frame points ``(..., 3)`` to the world with a rigid ``T_world_palm``.

    ``T_world_palm`` is ``(4, 4)``, or ``(K, ..., 4, 4)`` whose leading axes match the
    points' leading axes (one pose per configuration).
    """
    T = np.asarray(T_world_palm, dtype=float)
    p = np.asarray(points, dtype=float)
    if T.ndim < 2 or T.shape[-2:] != (4, 4) or p.shape[-1:] != (3,):
        raise HandError(
            f"palm_to_world: expected T_world_palm shaped (..., 4, 4) and points (..., 3), "
            f"got {T.shape} and {p.shape}"
        )
    extra = p.ndim - 1 - (T.ndim - 2)
    if extra < 0 or not np.allclose(T[..., 3, :], [0.0, 0.0, 0.0, 1.0]):
        raise HandError(
            "palm_to_world: expected homogeneous transforms with last row [0, 0, 0, 1] and "
            f"no more leading axes than the points, got {T.shape} for points {p.shape}"
        )
    T = T.reshape(T.shape[:-2] + (1,) * extra + (4, 4))
    world: FloatArray = np.einsum("...ij,...j->...i", T[..., :3, :3], p) + T[..., :3, 3]
    return world


def aperture_size(hand: Hand, tips: ArrayLike) -> FloatArray:
    """Distance from the thumb tip to the midpoint of the finger tips.

    ``tips`` : (..., n_digits, 3) metres. Returns ``(...)`` metres.
    """
    t = np.asarray(tips, dtype=float)
    f1, f2 = hand.finger_indices
    middle = 0.5 * (t[..., f1, :] + t[..., f2, :])
    size: FloatArray = np.linalg.norm(middle - t[..., hand.thumb_index, :], axis=-1)
    return size


def radial_offsets(hand: Hand, joints: ArrayLike) -> FloatArray:
    """Each digit's tip offset from its base along its outward direction.

    ``joints`` : (..., n_digits, n_joints) radians. Returns ``(..., n_digits)`` metres;
    negative when the tip lies inward of the base.
    """
    q = _check_joints(hand, joints)
    offsets: FloatArray = np.sum(hand.link_lengths * np.cos(np.cumsum(q, axis=-1)), axis=-1)
    return offsets


def _check_joints(hand: Hand, joints: ArrayLike) -> FloatArray:
    q = np.asarray(joints, dtype=float)
    if q.ndim < 2 or q.shape[-2:] != (hand.n_digits, hand.n_joints):
        raise HandError(
            f"joints: expected shape (..., {hand.n_digits}, {hand.n_joints}) for hand "
            f"{hand.name!r} (digits {list(hand.digit_names)}, joints {list(hand.joint_names)}), "
            f"got {q.shape}"
        )
    return q
