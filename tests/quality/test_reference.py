"""The minimum-friction solver against a plain reference: bisection over feasibility
programs built and solved from scratch by :func:`scipy.optimize.linprog`, on the same
linearised cones, with no critical twists, no Dinkelbach bound and no warm starts."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import linprog

from preshape.quality import min_friction
from preshape.quality.contacts import (
    ContactWrenches,
    best_plane,
    contact_wrenches,
    reference_and_length,
    validate_contacts,
)

#: Above this the reference gives up doubling μ and calls the grasp infeasible.
LARGEST_MU = 1e4


def _feasible(wrenches: ContactWrenches, mu: float | None) -> bool:
    """Forces with normal components >= 1 and edge forces within ``mu`` that balance."""
    count, edges, dim = wrenches.tangent.shape
    balance = np.hstack([wrenches.normal.T, wrenches.tangent.reshape(count * edges, dim).T])
    friction = None
    if mu is not None:
        friction = np.hstack([-mu * np.eye(count), np.kron(np.eye(count), np.ones((1, edges)))])
    res = linprog(
        np.zeros(count * (edges + 1)),
        A_ub=friction,
        b_ub=None if friction is None else np.zeros(count),
        A_eq=balance,
        b_eq=np.zeros(dim),
        bounds=[(1.0, None)] * count + [(0.0, None)] * (count * edges),
        method="highs",
    )
    return bool(res.status == 0)


def _reference_mu(points: np.ndarray, normals: np.ndarray, *, planar: bool) -> float:
    p, n = validate_contacts(points, normals)
    ref, length = reference_and_length(p, reference=None, length=None)
    plane = best_plane(p, n)[0] if planar else None
    wrenches = contact_wrenches(
        p, n, reference=ref, length=length, cone_edges=8, plane_normal=plane
    )
    if not _feasible(wrenches, None):
        return np.inf
    high = 1.0
    while not _feasible(wrenches, high):
        high *= 4.0
        if high > LARGEST_MU:
            return np.inf
    low = 0.0
    while high - low > 1e-8 * max(1.0, high):
        mid = 0.5 * (low + high)
        if _feasible(wrenches, mid):
            high = mid
        else:
            low = mid
    return high


@pytest.mark.parametrize("planar", [True, False])
def test_solver_matches_plain_bisection(grasps: SimpleNamespace, planar: bool) -> None:
    outcomes = []
    for seed in range(14):
        points, normals = grasps.random_grasp(100 + seed, 2 + seed % 4, planar=planar)
        rotation, shift = grasps.rigid_motion(seed)
        points, normals = points @ rotation.T + shift, normals @ rotation.T
        result = min_friction(points, normals, planar=planar)
        expected = _reference_mu(points, normals, planar=planar)
        assert result.planar == planar
        if np.isfinite(expected):
            assert result.feasible
            assert result.mu == pytest.approx(expected, rel=1e-5, abs=1e-6)
        else:
            assert not result.feasible
        outcomes.append(result.feasible)
    # The sample holds both kinds of grasp, so both branches above were exercised.
    assert any(outcomes)
    assert not all(outcomes)


@pytest.mark.parametrize(
    ("seed", "count", "motion", "planar_sample"),
    [
        (1029, 3, None, False),  # a step's round-off once passed for "infeasible"
        (5419, 5, 419, False),  # bisection near the minimum, where HiGHS' warm start fails
        (5215, 5, 215, False),
        (2747, 2, 439, False),  # a twist at round-off level once gave a huge false step
        (1160, 2, None, False),  # infeasible pairs
        (881, 2, 2, True),
    ],
)
def test_solver_matches_plain_bisection_on_hard_grasps(
    grasps: SimpleNamespace, seed: int, count: int, motion: int | None, planar_sample: bool
) -> None:
    points, normals = grasps.random_grasp(seed, count, planar=planar_sample)
    if motion is not None:
        rotation, shift = grasps.rigid_motion(motion)
        points, normals = points @ rotation.T + shift, normals @ rotation.T
    result = min_friction(points, normals, planar=False)
    expected = _reference_mu(points, normals, planar=False)
    assert result.feasible == bool(np.isfinite(expected))
    if result.feasible:
        assert result.mu == pytest.approx(expected, rel=1e-5, abs=1e-6)
