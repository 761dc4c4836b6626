"""The task preshapes' rules (Wren & Fisher, "Generation of the Grasp Strategy"), in one place.

Each preshape is a choice among the configurations in which all digits flex in parallel with
the same joint values q. Every preshape keeps the distal link from pointing away from the
centre — θ_last = Σ q at least :data:`MIN_LAST_LINK_ANGLE` — and, among those, prefers the
configuration nearest its ideal, which :data:`PRESHAPE_RULES` states for each preshape: an
angle steered to a target, or every joint steered to the centre of its range.

The hand's solver (:mod:`preshape.hand.preshape`), the check that a hand file can take a
preshape at all (:mod:`preshape.hand.io`) and the planner's preshape table all read the bound
and the targets here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from preshape.arrays import FloatArray
from preshape.errors import HandError
from preshape.hand.model import Choice, Hand


class Preshape(Choice):
    """The four task-specific preshapes."""

    PRECISION = "precision"
    LATERAL = "lateral"
    MANIPULATION = "manipulation"
    HOOK = "hook"

    @classmethod
    def label(cls) -> str:
        """Preshapes are asked for as tasks."""
        return "task"


#: Radians: the least θ_last = Σ q of every preshape, the distal link perpendicular to the palm.
MIN_LAST_LINK_ANGLE = 0.5 * math.pi


@dataclass(frozen=True)
class PreshapeRule:
    """What one preshape's rule steers, and to what.

    ``steers`` is ``"last link"`` (θ_last = Σ q, the distal link's angle to the palm plane),
    ``"hook line"`` (the angle to the palm plane of each digit's line from its middle joint,
    the second, to its tip; averaged over the digits) or ``"joint centres"`` (every joint
    towards the centre of its range, :attr:`Hand.centres`). ``target`` is the angle wanted in
    radians, None for ``"joint centres"``.
    """

    steers: Literal["last link", "hook line", "joint centres"]
    target: float | None


#: Each preshape's rule; its deviation (:func:`task_deviation`) is 0 at the target.
PRESHAPE_RULES: Mapping[Preshape, PreshapeRule] = MappingProxyType(
    {
        # The distal link at 45 degrees to the palm: contact at the tips.
        Preshape.PRECISION: PreshapeRule("last link", 0.75 * math.pi),
        # The distal link perpendicular to the palm: contact on its inside.
        Preshape.LATERAL: PreshapeRule("last link", 0.5 * math.pi),
        Preshape.MANIPULATION: PreshapeRule("joint centres", None),
        # The middle-joint-to-tip line perpendicular to the palm.
        Preshape.HOOK: PreshapeRule("hook line", 0.5 * math.pi),
    }
)


def last_link_angle(joints: ArrayLike) -> FloatArray:
    """θ_last = Σ q: the distal link's angle to the palm plane; ``(..., n_joints)`` → ``(...)``."""
    theta: FloatArray = np.sum(np.asarray(joints, dtype=float), axis=-1)
    return theta


def task_deviation(hand: Hand, task: Preshape | str, joints: ArrayLike) -> FloatArray:
    """The preshape rule's value for shared joint values ``(..., n_joints)`` → ``(...)``.

    Radians for the angle rules (PRECISION, LATERAL, HOOK), radians² summed over the joints
    for MANIPULATION; 0 is the ideal.
    """
    preshape = Preshape.parse(task)
    q = np.asarray(joints, dtype=float)
    if PRESHAPE_RULES[preshape].steers == "joint centres":
        deviation: FloatArray = np.sum((q - hand.centres) ** 2, axis=-1)
        return deviation
    return np.abs(signed_deviation(hand, preshape, q))


def signed_deviation(hand: Hand, task: Preshape, q: FloatArray) -> FloatArray:
    """An angle rule's residual (radians), the steered angle less its target, 0 at the ideal;
    shared joints ``(..., n_joints)`` → ``(...)``. MANIPULATION, steering no angle, has none."""
    rule = PRESHAPE_RULES[task]
    if rule.target is None:
        raise HandError(f"task {task.value!r}: its rule steers no angle, so has no residual")
    if rule.steers == "last link":
        return last_link_angle(q) - rule.target
    theta = np.cumsum(q, axis=-1)[..., None, 1:]  # (..., 1, n_joints - 1)
    lengths = hand.link_lengths[:, 1:]  # (n_digits, n_joints - 1)
    along = np.sum(lengths * np.cos(theta), axis=-1)
    normal = np.sum(lengths * np.sin(theta), axis=-1)
    off = np.arctan2(normal, along) - rule.target
    wrapped: FloatArray = np.mean((off + math.pi) % (2.0 * math.pi) - math.pi, axis=-1)
    return wrapped


def preshape_constraints(hand: Hand, q: FloatArray) -> FloatArray:
    """Inequalities ``(..., m)`` of shared joints ``(..., n_joints)``, all ≥ 0 when feasible:
    θ_last at least :data:`MIN_LAST_LINK_ANGLE`, then the coupled joints' limits."""
    coupled = [i for i, j in enumerate(hand.joints) if j.coupling is not None]
    parts = [last_link_angle(q)[..., None] - MIN_LAST_LINK_ANGLE]
    if coupled:
        parts += [q[..., coupled] - hand.lower[coupled], hand.upper[coupled] - q[..., coupled]]
    inequalities: FloatArray = np.concatenate(parts, axis=-1)
    return inequalities


def preshape_feasible(hand: Hand, q: FloatArray, *, tol: float) -> NDArray[np.bool_]:
    """Whether shared joints ``(..., n_joints)`` are a configuration some preshape may take:
    every joint within its limits and :func:`preshape_constraints` met, each within ``tol``
    radians; ``(...)`` bool."""
    inside = np.all((q >= hand.lower - tol) & (q <= hand.upper + tol), axis=-1)
    feasible: NDArray[np.bool_] = inside & np.all(preshape_constraints(hand, q) >= -tol, axis=-1)
    return feasible
