"""Ferrari–Canny ε and wrench-space volume."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.quality import epsilon, force_closure


@pytest.mark.parametrize("mu", [0.2, 0.5, 0.9, 1.2, 1.5])
def test_planar_tripod_matches_closed_form(grasps: SimpleNamespace, mu: float) -> None:
    """Torques over the radius R: the six primitive wrenches are (−u_i ± μ v_i, ±μ), an
    antiprism with caps at height ±μ and side faces at distance
    (√3 + 3μ) / √(21 − 6√3 μ + 15 μ²) from the origin (for μ < √3)."""
    points, normals = grasps.tripod(radius=0.05)
    result = epsilon(points, normals, mu=mu, planar=True)
    root3 = np.sqrt(3.0)
    side = (root3 + 3 * mu) / np.sqrt(21 - 6 * root3 * mu + 15 * mu**2)
    assert result.epsilon == pytest.approx(min(mu, side), rel=1e-8)
    assert result.length == pytest.approx(0.05)
    assert result.volume > 0.0


def test_tripod_without_friction_has_flat_wrench_space(grasps: SimpleNamespace) -> None:
    points, normals = grasps.tripod()
    for planar in (False, True):
        result = epsilon(points, normals, mu=0.0, planar=planar)
        assert not result
        assert result.volume == 0.0
        assert "flat" in result.reason


def test_two_contacts_have_zero_epsilon_in_3d(grasps: SimpleNamespace) -> None:
    points, normals = grasps.tilted_pair(0.0)
    assert epsilon(points, normals, mu=0.8).epsilon == 0.0


def test_origin_outside_gives_zero(grasps: SimpleNamespace) -> None:
    points, normals = grasps.random_grasp(2, 6)
    normals[:, 2] = 2.0  # every outward normal upwards: nothing pushes the object up
    result = epsilon(points, normals, mu=0.5)
    assert result.epsilon == 0.0
    assert result.volume > 0.0
    assert "outside" in result.reason


@settings(deadline=None, derandomize=True, max_examples=15)
@given(seed=st.integers(0, 10_000), count=st.integers(4, 5))
def test_more_friction_never_lowers_epsilon(grasps: SimpleNamespace, seed: int, count: int) -> None:
    points, normals = grasps.random_grasp(seed, count)
    low = epsilon(points, normals, mu=0.5)
    high = epsilon(points, normals, mu=0.8)
    assert high.epsilon >= low.epsilon - 1e-12
    assert high.volume >= low.volume - 1e-15
    assert bool(low) == bool(force_closure(points, normals, mu=0.5))


def test_origin_on_the_boundary_gives_zero(grasps: SimpleNamespace) -> None:
    """Contacts whose wrench space has the origin on a facet: its radius is rounding."""
    points, normals = grasps.random_grasp(30, 3)
    result = epsilon(points, normals, mu=1.0)
    assert result.epsilon == 0.0
    assert "on the boundary" in result.reason
    assert not force_closure(points, normals, mu=1.0)


@settings(deadline=None, derandomize=True, max_examples=60)
@given(seed=st.integers(0, 10_000), mu=st.sampled_from([0.1, 0.3, 0.5, 1.0]))
def test_three_contacts_have_positive_epsilon_exactly_in_force_closure(
    grasps: SimpleNamespace, seed: int, mu: float
) -> None:
    """The planner reports force closure as ε > 0 (the structured three-contact hull)."""
    points, normals = grasps.random_grasp(seed, 3)
    assert bool(epsilon(points, normals, mu=mu)) == bool(force_closure(points, normals, mu=mu))


@settings(deadline=None, derandomize=True, max_examples=6)
@given(seed=st.integers(0, 10_000))
def test_l1_space_inside_linf_space_inside_n_times_l1(grasps: SimpleNamespace, seed: int) -> None:
    """Each contact alone is in both spaces, and a sum of N contacts' wrenches is N times
    their mean, so ε_L1 <= ε_L∞ <= N ε_L1."""
    points, normals = grasps.tripod()
    jitter = np.random.default_rng(seed).normal(scale=0.2, size=(3, 3))
    normals = normals + jitter
    l1 = epsilon(points, normals, mu=0.6, cone_edges=4)
    linf = epsilon(points, normals, mu=0.6, cone_edges=4, norm="Linf")
    assert l1.epsilon > 0.0
    assert l1.epsilon - 1e-12 <= linf.epsilon <= 3 * l1.epsilon + 1e-12
    assert linf.volume >= l1.volume


def test_torques_scale_with_length(grasps: SimpleNamespace) -> None:
    """Doubling the grasp with the same length doubles every arm: the torque axes stretch."""
    points, normals = grasps.tripod(radius=0.04)
    small = epsilon(points, normals, mu=0.5, planar=True, length=0.04)
    large = epsilon(2 * points, normals, mu=0.5, planar=True, length=0.08)
    assert large.epsilon == pytest.approx(small.epsilon, rel=1e-8)
    stretched = epsilon(2 * points, normals, mu=0.5, planar=True, length=0.04)
    assert stretched.volume == pytest.approx(2 * small.volume, rel=1e-8)
