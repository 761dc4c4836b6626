"""Balanced forces in friction wedges without a linear program, and the three-contact
plane bound of the 3-D minimum friction that they certify."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.quality import min_friction
from preshape.quality.balance import balancing_weights
from preshape.quality.contacts import (
    ContactWrenches,
    best_plane,
    contact_wrenches,
    reference_and_length,
    validate_contacts,
)
from preshape.quality.spatial import flat_forces_bound, plane_forces


def _wrenches(points: np.ndarray, normals: np.ndarray, *, planar: bool) -> ContactWrenches:
    p, n = validate_contacts(points, normals)
    ref, length = reference_and_length(p, reference=None, length=None)
    plane = best_plane(p, n)[0] if planar else None
    return contact_wrenches(p, n, reference=ref, length=length, cone_edges=8, plane_normal=plane)


def _wedges(wrenches: ContactWrenches, mu: float) -> np.ndarray:
    return wrenches.normal[:, None, :] + mu * wrenches.tangent


def test_tripod_balances_with_equal_pushes(grasps: SimpleNamespace) -> None:
    wedges = _wedges(_wrenches(*grasps.tripod(), planar=True), 0.3)
    weights = balancing_weights(wedges, residual=1e-9)
    assert weights is not None
    assert np.all(weights >= 0.0)
    assert np.abs(np.einsum("nk,nkd->d", weights, wedges)).max() <= 1e-12
    # Moments about the centre leave only the pushes, which balance only when equal.
    assert weights.sum(axis=1) == pytest.approx(np.ones(3), rel=1e-12)


@pytest.mark.parametrize("degrees", [10.0, 30.0, 50.0])
def test_tilted_pair_balances_just_above_tan_theta(grasps: SimpleNamespace, degrees: float) -> None:
    wrenches = _wrenches(*grasps.tilted_pair(np.deg2rad(degrees)), planar=True)
    critical = np.tan(np.deg2rad(degrees))
    assert balancing_weights(_wedges(wrenches, critical * (1 - 1e-6)), residual=1e-9) is None
    weights = balancing_weights(_wedges(wrenches, critical * (1 + 1e-6)), residual=1e-9)
    assert weights is not None
    assert weights.sum(axis=1).min() == pytest.approx(1.0)


def test_pushes_one_way_do_not_balance() -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, 0.03, 0.0]])
    normals = np.tile([-1.0, -0.2, 0.0], (3, 1))  # every push towards +x
    wedges = _wedges(_wrenches(points, normals, planar=True), 0.5)
    assert balancing_weights(wedges, residual=1e-9) is None


@settings(deadline=None, derandomize=True, max_examples=25)
@given(seed=st.integers(0, 10_000), count=st.integers(2, 5))
def test_balance_exists_exactly_above_the_minimum(
    grasps: SimpleNamespace, seed: int, count: int
) -> None:
    points, normals = grasps.random_grasp(seed, count, planar=True)
    fine = min_friction(points, normals, planar=True, external_wrench=np.zeros(6), tol=1e-9)
    wrenches = _wrenches(points, normals, planar=True)
    if not fine.feasible:
        assert balancing_weights(_wedges(wrenches, 10.0), residual=1e-9) is None
        return
    above = balancing_weights(_wedges(wrenches, fine.mu * 1.001 + 1e-3), residual=1e-6)
    assert above is not None
    if fine.mu > 1e-3:
        assert balancing_weights(_wedges(wrenches, fine.mu * 0.999), residual=1e-6) is None


def test_pushes_rising_out_of_the_plane_need_the_steepest_tangent() -> None:
    """Contacts in the xy plane whose pushes rise 10°, 25° and 5° out of it, radially: one
    pyramid edge of each lies in the vertical plane of its push, so the plane bound is
    tan 25°, and there the in-plane radial forces balance."""
    angles = np.deg2rad([0.0, 120.0, 240.0])
    rise = np.deg2rad([10.0, 25.0, 5.0])
    points = 0.04 * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    inward = np.column_stack(
        [-np.cos(rise) * np.cos(angles), -np.cos(rise) * np.sin(angles), np.sin(rise)]
    )
    wrenches = _wrenches(points, -inward, planar=False)
    bound, forces = plane_forces(points, wrenches, start=0.0, tol=1e-9)
    assert bound == pytest.approx(np.tan(np.deg2rad(25.0)), rel=1e-12)
    assert forces is not None
    result = min_friction(points, -inward, planar=False)
    assert result.mu == pytest.approx(np.tan(np.deg2rad(25.0)), rel=1e-6)


def test_plane_bound_is_a_certified_lower_bound_on_random_grasps(
    grasps: SimpleNamespace,
) -> None:
    """Between the circular-cone bound and the least friction (by a fine bisection); where
    it comes with forces, they balance in 6-D, push with at least 1 N, keep within the bound
    plus the tolerance, and the bound is the answer."""
    tol = 1e-6
    certified = 0
    for seed in range(60):
        points, normals = grasps.random_grasp(7_000 + seed, 3)
        wrenches = _wrenches(points, normals, planar=False)
        start = flat_forces_bound(points, wrenches.inward)
        bound, forces = plane_forces(points, wrenches, start=start, tol=tol)
        fine = min_friction(points, normals, planar=False, external_wrench=np.zeros(6), tol=1e-9)
        assert bound >= start
        assert bound <= fine.mu + 1e-7 * max(1.0, fine.mu)
        if forces is None:
            continue
        certified += 1
        normal, tangential = forces
        balance = wrenches.normal.T @ normal + np.einsum("nk,nkd->d", tangential, wrenches.tangent)
        assert np.abs(balance).max() <= 1e-9
        assert normal.min() == pytest.approx(1.0)
        assert np.all(tangential >= 0.0)
        assert np.max(tangential.sum(axis=1) / normal) <= bound + 1.01 * tol * max(1.0, bound)
        assert fine.mu <= bound + tol * max(1.0, bound) + 1e-7
    assert certified >= 15
