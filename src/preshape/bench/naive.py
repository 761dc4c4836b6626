"""The naive baseline grasp: no features, no preshape fitting, no trajectory choice."""

from __future__ import annotations

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import SimError
from preshape.hand import (
    Hand,
    Preshape,
    TrajectoryKind,
    digit_frames,
    forward_kinematics,
    point_radii,
)
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import preshape_table
from preshape.sim import PlannedGrasp


def _sweep_depth(hand: Hand, q: FloatArray, delta: float, *, samples: int = 64) -> float:
    """The deepest point (palm-frame z, m, radii included) of any digit as the PROXIMAL
    closure flexes α from ``q`` (n_digits, n_joints) until the digit's tip crosses the palm's
    centre line."""
    alphas = np.linspace(q[0, 0], hand.joints[0].upper, samples)
    path = np.broadcast_to(q, (samples, *q.shape)).copy()
    path[..., 0] = alphas[:, None]
    points = forward_kinematics(hand, path, delta)  # (S, D, J + 1, 3)
    _, u = digit_frames(hand, delta)
    outside = np.einsum("sdk,dk->sd", points[..., -1, :2], u[:, :2]) > 0.0
    depth = points[..., 2] + point_radii(hand)
    return float(np.max(np.where(outside[..., None], depth, -np.inf)))


def naive_grasp(
    hand: Hand, points: FloatArray, *, ground_clearance: float = PlanOptions.ground_clearance
) -> PlannedGrasp:
    """The baseline for object ``points`` (N, 3) m (the scan, without the table): the palm
    facing down above the points' centroid, thumb-to-finger axis along their narrowest
    horizontal principal direction, the widest MANIPULATION preshape at zero abduction
    (clamped to the hand's limits), and the palm at the height where the tips reach the
    object's mid-height, or higher where the digits would otherwise touch the ground
    (by ``ground_clearance`` m, the planner's default) before their tips cross the palm's
    centre line; all digits close PROXIMAL."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3:
        raise SimError(f"naive grasp: expected (N, 3) object points, N >= 3, got {pts.shape}")
    table = preshape_table(hand, Preshape.MANIPULATION, grid=41)
    q = np.array(np.broadcast_to(table.joints(table.maximum), (hand.n_digits, hand.n_joints)))
    delta = min(max(0.0, hand.abduction.lower), hand.abduction.upper)
    tips = forward_kinematics(hand, q, delta)[:, -1, :]
    centre = pts.mean(axis=0)
    xy = pts[:, :2] - centre[:2]
    # Eigenvectors in ascending order of variance: the first is the narrow direction.
    _, vectors = np.linalg.eigh(xy.T @ xy)
    x_axis = np.array([vectors[0, 0], vectors[1, 0], 0.0])
    z_axis = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x_axis, np.cross(z_axis, x_axis), z_axis
    mid = 0.5 * float(pts[:, 2].max())
    height = max(mid + float(np.mean(tips[:, 2])), _sweep_depth(hand, q, delta) + ground_clearance)
    T[:3, 3] = (centre[0], centre[1], height)
    return PlannedGrasp(
        strategy="naive",
        trajectory=TrajectoryKind.PROXIMAL,
        T_world_palm=T,
        joints=q,
        abduction=delta,
    )
