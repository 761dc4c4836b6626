"""Ranking of the grasps of all sets by task-specificity (closeness of the grasp to the ideal
preshape) and stability (the minimum friction coefficient), with the grasp's offset from the
object's centre, and the grasps that keep clear of the table under the wrist's vertical error
first.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from preshape.arrays import FloatArray
from preshape.hand import Hand, forward_kinematics, point_radii
from preshape.planning.options import PlanOptions
from preshape.planning.result import Grasp


def ranked(grasps: Iterable[Grasp], hand: Hand, *, error_z: float, ground_z: float) -> list[Grasp]:
    """``grasps`` best first: those whose digits keep clear of the table (at ``ground_z`` m)
    under the wrist's vertical error ``error_z`` (m) first, each group by score."""
    return sorted(grasps, key=lambda g: (ground_shortfall(g, hand, error_z, ground_z) > 0, g.score))


def score(
    deviation: float, mu: float, contacts: FloatArray, points: FloatArray, options: PlanOptions
) -> float:
    """A grasp's score (lower is better): its task ``deviation`` (rad, or rad² for
    MANIPULATION) over ``options.deviation_scale``, plus its minimum friction coefficient
    ``mu`` (capped at 10⁶), plus the :func:`centre_offset` of its ``contacts`` (3, 3) m from
    the object's ``points`` (N, 3) m over ``options.centre_scale``."""
    return (
        deviation / options.deviation_scale
        + min(mu, 1e6)
        + centre_offset(contacts, points) / options.centre_scale
    )


def centre_offset(contacts: FloatArray, points: FloatArray) -> float:
    """Horizontal distance (m) from the centroid of the ``points`` (N, 3) m seen of the
    object to the grasp axis, the segment from the thumb's contact ``contacts[0]`` to the
    mean of the fingers' ``contacts[1:]`` (3, 3) m, the scanned points' centroid standing in
    for the centre of mass. Beside the segment it is the lever arm of the weight about the
    axis the grasp turns on most easily (the thumb and the fingers hold it there by the
    friction of their tips alone); beyond an end of it, as when a thin wall is pinched far
    from the middle of a bowl, the weight turns the object about the pinch, which holds it
    by the friction of contacts only the wall's thickness apart."""
    thumb = contacts[0, :2]
    axis = np.mean(contacts[1:, :2], axis=0) - thumb
    offset = np.mean(points[:, :2], axis=0) - thumb
    length2 = float(axis @ axis)
    along = float(np.clip(offset @ axis / length2, 0.0, 1.0)) if length2 > 0.0 else 0.0
    return float(np.linalg.norm(offset - along * axis))


def ground_shortfall(
    grasp: Grasp, hand: Hand, error_z: float, ground_z: float, *, samples: int = 16
) -> float:
    """How far (m) a vertical wrist error of ``error_z`` m could carry a digit into the ground
    on its way from the expanded preshape to the grasp; 0 when there is room for it.

    A grasp low on a short face sweeps its tips into the table when the wrist is low: the
    digits stall on the table or start inside it, and the object stays behind.
    """
    start = grasp.joints["expanded"].joints
    end = grasp.joints["grasp"].joints
    t = np.linspace(0.0, 1.0, samples)[:, None, None]
    points = forward_kinematics(hand, start + t * (end - start), grasp.joints["grasp"].abduction)
    world_z = points @ grasp.wrist_pose[2, :3] + grasp.wrist_pose[2, 3]  # (S, D, J + 1)
    clearance = float(np.min(world_z - point_radii(hand))) - ground_z
    return max(0.0, error_z - clearance)
