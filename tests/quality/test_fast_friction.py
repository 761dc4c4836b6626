"""The 3-D minimum-friction fast path: the starting bound from the flat that two or three
contact forces lie in, and forces read off the duals of the last twist program."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.quality import min_friction
from preshape.quality.contacts import contact_wrenches, reference_and_length, validate_contacts
from preshape.quality.spatial import flat_forces_bound, relaxed_lower_bound


def _spatial_wrenches(points: np.ndarray, normals: np.ndarray):  # type: ignore[no-untyped-def]
    p, n = validate_contacts(points, normals)
    ref, length = reference_and_length(p, reference=None, length=None)
    return contact_wrenches(p, n, reference=ref, length=length, cone_edges=8, plane_normal=None)


@pytest.mark.parametrize("degrees", [0.0, 20.0, 50.0])
def test_bound_of_a_tilted_pair_is_tan_theta(grasps: SimpleNamespace, degrees: float) -> None:
    points, normals = grasps.tilted_pair(np.deg2rad(degrees))
    assert flat_forces_bound(points, -normals) == pytest.approx(np.tan(np.deg2rad(degrees)))


def test_bound_of_three_contacts_is_the_steepest_push_out_of_their_plane() -> None:
    """Contacts in the xy plane whose pushes rise 10°, 25° and 5° out of it."""
    angles = np.deg2rad([0.0, 120.0, 240.0])
    rise = np.deg2rad([10.0, 25.0, 5.0])
    points = 0.04 * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    inward = np.column_stack(
        [-np.cos(rise) * np.cos(angles), -np.cos(rise) * np.sin(angles), np.sin(rise)]
    )
    assert flat_forces_bound(points, inward) == pytest.approx(np.tan(np.deg2rad(25.0)))
    # Moved and turned, the plane moves with the points.
    turn = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    moved = flat_forces_bound(points @ turn.T + 0.3, inward @ turn.T)
    assert moved == pytest.approx(np.tan(np.deg2rad(25.0)))


def test_bound_is_zero_where_no_flat_is_fixed(grasps: SimpleNamespace) -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.03, 0.0, 0.0]])
    inward = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0]])
    assert flat_forces_bound(points, inward) == 0.0
    four, normals = grasps.random_grasp(4, 4)
    assert flat_forces_bound(four, -normals / np.linalg.norm(normals, axis=1)[:, None]) == 0.0


def test_pair_pushing_one_way_along_its_line_is_infeasible() -> None:
    points = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]])
    normals = np.array([[-0.9, 0.3, 0.1], [-0.8, -0.2, 0.4]])  # both push towards +x
    unit = normals / np.linalg.norm(normals, axis=1)[:, None]
    assert flat_forces_bound(points, -unit) == np.inf
    result = min_friction(points, normals, planar=False)
    assert not result
    assert result.mu == np.inf


@settings(deadline=None, derandomize=True, max_examples=30)
@given(seed=st.integers(0, 10_000), count=st.integers(2, 3))
def test_bound_is_below_the_minimum(grasps: SimpleNamespace, seed: int, count: int) -> None:
    points, normals = grasps.random_grasp(seed, count)
    result = min_friction(points, normals, planar=False, external_wrench=np.zeros(6))
    unit = normals / np.linalg.norm(normals, axis=1)[:, None]
    assert flat_forces_bound(points, -unit) <= result.mu + 1e-9


def test_duals_of_the_last_twist_program_are_balanced_forces() -> None:
    """Three contacts at 120° whose normals leave their plane: the bound comes with forces
    that balance, push at least 1 N and keep within the bound plus the tolerance."""
    rng = np.random.default_rng(5)
    angles = np.deg2rad([0.0, 120.0, 240.0]) + rng.normal(scale=0.2, size=3)
    radial = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    points, normals = 0.04 * radial, radial + rng.normal(scale=0.3, size=(3, 3))
    wrenches = _spatial_wrenches(points, normals)
    lower, forces = relaxed_lower_bound(wrenches, start=0.0, tol=1e-6)
    assert forces is not None
    normal, tangential = forces
    balance = wrenches.normal.T @ normal + np.einsum("nk,nkd->d", tangential, wrenches.tangent)
    assert np.abs(balance).max() <= 1e-9
    assert normal.min() == pytest.approx(1.0)
    assert np.all(tangential >= 0.0)
    assert np.max(tangential.sum(axis=1) / normal) <= lower + 2e-6 * max(1.0, lower)
    plain = min_friction(points, normals, external_wrench=np.zeros(6), tol=1e-9)
    assert lower - 1e-6 <= plain.mu <= lower + 2e-6 * max(1.0, lower)


def test_fast_path_agrees_with_a_fine_bisection_on_200_grasps(grasps: SimpleNamespace) -> None:
    """The answer is a lower bound within ``tol · max(1, μ)`` of the least friction, here
    found by bisection to 1e-9 (a zero external wrench takes that path). Both hold up to
    what the linear programs' feasibility tolerance (1e-7 on every force) lets their
    solutions gain, a few 1e-7 in μ."""
    tol = 1e-6
    feasible = 0
    for seed in range(200):
        points, normals = grasps.random_grasp(20_000 + seed, 2 + seed % 4)
        rotation, shift = grasps.rigid_motion(seed)
        points, normals = points @ rotation.T + shift, normals @ rotation.T
        fast = min_friction(points, normals, planar=False, tol=tol)
        fine = min_friction(points, normals, planar=False, external_wrench=np.zeros(6), tol=1e-9)
        assert fast.feasible == fine.feasible
        if fast.feasible:
            feasible += 1
            slack = 1e-6 * max(1.0, fine.mu)
            assert fast.mu - slack <= fine.mu <= fast.mu + tol * max(1.0, fast.mu) + slack
    assert 150 <= feasible < 200
