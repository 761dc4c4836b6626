"""Digit trajectories (PROXIMAL, DISTAL) and the seven grasp strategies.

A trajectory flexes one driver joint from a start configuration — the proximal joint for
PROXIMAL, the second joint for DISTAL — and with it every joint coupled to that driver
(DISTAL moves γ = (2/3)β with β); the other joints keep their start values. A coupled driver
(the BarrettHand's outer link, whose TorqueSwitch lets it close alone) leaves its coupling
while it moves. The one variable is λ, the driver's flexion since the start (radians), per
digit: each digit can stop at its own contact. Each digit's travel ends at the first joint
limit one of its moving joints meets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray, read_only
from preshape.errors import HandError
from preshape.hand.kinematics import (
    Capsules,
    check_abduction,
    digit_frames,
    forward_kinematics,
    link_capsules,
)
from preshape.hand.model import Choice, Hand
from preshape.hand.rules import Preshape

# Gauss–Legendre nodes for the arc length: the tip speed is a short trigonometric sum, so
# 32 nodes integrate it to rounding error over any travel up to π.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(32)


class TrajectoryKind(Choice):
    """The two digit closure modes."""

    PROXIMAL = "proximal"
    DISTAL = "distal"

    @classmethod
    def label(cls) -> str:
        """Called a trajectory in error messages."""
        return "trajectory"

    @property
    def driver(self) -> int:
        """Index of the joint this trajectory flexes."""
        return 0 if self is TrajectoryKind.PROXIMAL else 1


@dataclass(frozen=True)
class Strategy:
    """A grasp strategy: a preshape and a digit trajectory, named as in the paper."""

    preshape: Preshape
    trajectory: TrajectoryKind

    @property
    def name(self) -> str:
        """Double-barrelled name, ``"Lateral-Distal"``."""
        return f"{self.preshape.title}-{self.trajectory.title}"


#: The seven strategies: three preshapes with either trajectory, HOOK with DISTAL only.
STRATEGIES: tuple[Strategy, ...] = tuple(
    Strategy(p, t)
    for p in Preshape
    for t in TrajectoryKind
    if not (p is Preshape.HOOK and t is TrajectoryKind.PROXIMAL)
)


def parse_strategy(name: str) -> Strategy:
    """The strategy called ``name`` (``"lateral-distal"``, any case)."""
    for strategy in STRATEGIES:
        if name.lower() == strategy.name.lower():
            return strategy
    accepted = ", ".join(s.name for s in STRATEGIES)
    raise HandError(f"strategy {name!r}: expected one of {accepted}")


@dataclass(frozen=True)
class Trajectory:
    """One digit trajectory from a start configuration; build with :func:`trajectory`.

    ``start`` : (n_digits, n_joints) radians; ``rates`` : (n_joints,) dq/dλ; ``travel`` :
    (n_digits,) radians, the largest λ of each digit before a moving joint meets its limit.
    """

    hand: Hand
    kind: TrajectoryKind
    start: FloatArray
    abduction: float
    rates: FloatArray
    travel: FloatArray

    def samples(self, count: int) -> FloatArray:
        """``count`` evenly spaced λ from 0 to each digit's travel: ``(count, n_digits)``."""
        if count < 2:
            raise HandError(f"samples: expected a count of at least 2, got {count}")
        lam: FloatArray = np.linspace(0.0, 1.0, count)[:, None] * self.travel
        return lam

    def joints(self, lam: ArrayLike) -> FloatArray:
        """Joints at λ ``(..., n_digits)`` radians → ``(..., n_digits, n_joints)`` radians."""
        value = self._check(lam)
        q: FloatArray = self.start + value[..., None] * self.rates
        return q

    def points(self, lam: ArrayLike) -> FloatArray:
        """Joint and tip positions (palm frame) at λ: ``(..., n_digits, n_joints + 1, 3)`` m."""
        value = self._check(lam)
        return forward_kinematics(self.hand, self.joints(value), self.abduction)

    def tips(self, lam: ArrayLike) -> FloatArray:
        """Tip points (palm frame) at λ ``(..., n_digits)``: ``(..., n_digits, 3)`` metres."""
        tips: FloatArray = self.points(lam)[..., -1, :]
        return tips

    def capsules(self, lam: ArrayLike) -> Capsules:
        """Link capsules at λ ``(..., n_digits)`` (palm frame)."""
        return link_capsules(self.hand, self.joints(lam), self.abduction)

    def speed(self, lam: ArrayLike) -> FloatArray:
        """Tip speed ``|d tip / dλ|`` at λ ``(..., n_digits)``: ``(..., n_digits)`` m/rad."""
        along, normal = self._velocity(lam)
        speed: FloatArray = np.hypot(along, normal)
        return speed

    def arc_length(self, lam: ArrayLike) -> FloatArray:
        """Tip path length from the start to λ ``(..., n_digits)``: ``(..., n_digits)`` metres."""
        value = self._check(lam)
        nodes = 0.5 * (_NODES + 1.0) * value[..., None]  # (..., D, K)
        speeds = self.speed(np.moveaxis(nodes, -1, 0))  # (K, ..., D)
        length: FloatArray = 0.5 * value * np.tensordot(_WEIGHTS, speeds, axes=1)
        return length

    def directions(self, lam: ArrayLike) -> FloatArray:
        """Unit tangent of each tip path at λ ``(..., n_digits)``: ``(..., n_digits, 3)``."""
        along, normal = self._velocity(lam)
        _, u = digit_frames(self.hand, self.abduction)
        tangent = along[..., None] * u + normal[..., None] * np.array([0.0, 0.0, 1.0])
        unit: FloatArray = tangent / np.linalg.norm(tangent, axis=-1, keepdims=True)
        return unit

    def _velocity(self, lam: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tip velocity along u and along the palm normal, each ``(..., n_digits)`` m/rad."""
        theta = np.cumsum(self.joints(lam), axis=-1)
        rate = np.cumsum(self.rates) * self.hand.link_lengths
        along: FloatArray = np.sum(-rate * np.sin(theta), axis=-1)
        normal: FloatArray = np.sum(rate * np.cos(theta), axis=-1)
        return along, normal

    def _check(self, lam: ArrayLike) -> FloatArray:
        value = np.asarray(lam, dtype=float)
        if value.ndim < 1 or value.shape[-1] != self.hand.n_digits:
            raise HandError(
                f"lam: expected shape (..., {self.hand.n_digits}), one value per digit, "
                f"got {value.shape}"
            )
        return value


def trajectory(
    hand: Hand, kind: TrajectoryKind | str, start: ArrayLike, *, abduction: float
) -> Trajectory:
    """The ``kind`` trajectory of every digit from ``start`` (n_digits, n_joints) radians.

    ``start`` may be one shared configuration ``(n_joints,)``; it must lie within the joint
    limits. ``abduction`` (radians) stays fixed.
    """
    mode = TrajectoryKind.parse(kind)
    q0 = np.broadcast_to(np.asarray(start, dtype=float), (hand.n_digits, hand.n_joints)).copy()
    lower, upper = hand.lower, hand.upper
    outside = (q0 < lower - 1e-12) | (q0 > upper + 1e-12) | ~np.isfinite(q0)
    if np.any(outside):
        digit, joint = np.argwhere(outside)[0]
        raise HandError(
            f"start[{digit}][{joint}] ({hand.digit_names[digit]} {hand.joint_names[joint]}): "
            f"expected radians in [{lower[joint]:.6g}, {upper[joint]:.6g}], "
            f"got {q0[digit, joint]!r}"
        )
    rates = np.zeros(hand.n_joints)
    rates[mode.driver] = 1.0
    driver_name = hand.joint_names[mode.driver]
    for i, joint in enumerate(hand.joints):
        if joint.coupling is not None and joint.coupling.driver == driver_name:
            rates[i] = joint.coupling.ratio
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(
            rates > 0, (upper - q0) / rates, np.where(rates < 0, (lower - q0) / rates, np.inf)
        )
    travel = np.min(room, axis=-1).clip(0.0, None)
    return Trajectory(
        hand,
        mode,
        read_only(q0),
        check_abduction(hand, abduction),
        read_only(rates),
        read_only(travel),
    )
