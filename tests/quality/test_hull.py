"""The structured facet enumeration of three contacts' wrench space against qhull."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from preshape.quality import epsilon
from preshape.quality.contacts import (
    contact_wrenches,
    primitive_wrenches,
    reference_and_length,
    validate_contacts,
)
from preshape.quality.hull import three_contact_hull


def _generators(points: np.ndarray, normals: np.ndarray, *, mu: float, edges: int) -> np.ndarray:
    p, n = validate_contacts(points, normals)
    ref, length = reference_and_length(p, reference=None, length=None)
    wrenches = contact_wrenches(
        p, n, reference=ref, length=length, cone_edges=edges, plane_normal=None
    )
    return primitive_wrenches(wrenches, mu=mu)


def _qhull(generators: np.ndarray) -> tuple[float, float]:
    """Radius about the origin and volume by qhull, without joggling: joggled points move
    facets by 1e-10 and, where the origin is outside, the most negative radius far more."""
    hull = ConvexHull(generators.reshape(-1, generators.shape[2]))
    return float(np.min(-hull.equations[:, -1])), float(hull.volume)


def _check_against_qhull(generators: np.ndarray, *, tol: float) -> None:
    """The enumeration answers, with qhull's radius (absolute ``tol``) and volume
    (relative ``tol``)."""
    found = three_contact_hull(generators)
    assert found is not None
    radius, volume = _qhull(generators)
    assert found.radius == pytest.approx(radius, abs=tol)
    assert found.volume == pytest.approx(volume, rel=tol)


@settings(deadline=None, derandomize=True, max_examples=60)
@given(
    seed=st.integers(0, 100_000),
    mu=st.floats(0.05, 2.0),
    edges=st.sampled_from([3, 4, 5, 8, 12]),
    planar=st.booleans(),
    upwards=st.booleans(),
)
def test_agrees_with_qhull_on_random_grasps(
    grasps: SimpleNamespace, seed: int, mu: float, edges: int, planar: bool, upwards: bool
) -> None:
    """Generic grasps, with contacts in a plane or not, and with every normal tilted
    upwards (the origin often outside the wrench space): the same radius and volume, never
    a fallback."""
    points, normals = grasps.random_grasp(seed, 3, planar=planar)
    if upwards:
        normals[:, 2] = 2.0
    _check_against_qhull(_generators(points, normals, mu=mu, edges=edges), tol=1e-9)


def test_agrees_with_qhull_on_200_grasps(grasps: SimpleNamespace) -> None:
    for seed in range(200):
        points, normals = grasps.random_grasp(50_000 + seed, 3, planar=seed % 4 == 0)
        mu = 0.2 + 0.1 * (seed % 13)
        _check_against_qhull(_generators(points, normals, mu=mu, edges=8), tol=1e-9)


@pytest.mark.parametrize(("mu", "edges"), [(0.5, 4), (1.0, 8), (0.2, 3)])
def test_symmetric_tripod_agrees_with_qhull(grasps: SimpleNamespace, mu: float, edges: int) -> None:
    points, normals = grasps.tripod()
    _check_against_qhull(_generators(points, normals, mu=mu, edges=edges), tol=1e-12)


def test_ties_fall_back_to_qhull(grasps: SimpleNamespace) -> None:
    """At μ = √3 the 120° tripod's cone edges line up across contacts: facets with more
    points than their faces, which the enumeration leaves to qhull."""
    points, normals = grasps.tripod()
    generators = _generators(points, normals, mu=np.sqrt(3.0), edges=8)
    assert three_contact_hull(generators) is None
    result = epsilon(points, normals, mu=np.sqrt(3.0))
    hull = ConvexHull(generators.reshape(-1, 6), qhull_options="QJ")
    assert result.epsilon == pytest.approx(float(np.min(-hull.equations[:, -1])), abs=1e-12)
    assert result.volume == pytest.approx(float(hull.volume), rel=1e-12)


def test_wrenches_off_the_cone_structure_are_refused(grasps: SimpleNamespace) -> None:
    points, normals = grasps.random_grasp(3, 3)
    generators = _generators(points, normals, mu=0.6, edges=8)
    bent = generators.copy()
    bent[1, 2] *= 1.01  # one cone edge is no longer on the contact's polygon
    assert three_contact_hull(bent) is None
    assert three_contact_hull(generators[:2]) is None
    assert three_contact_hull(generators[..., :3]) is None


@settings(deadline=None, derandomize=True, max_examples=20)
@given(seed=st.integers(0, 10_000), mu=st.floats(0.1, 1.5))
def test_epsilon_of_three_contacts_is_the_hull_radius(
    grasps: SimpleNamespace, seed: int, mu: float
) -> None:
    points, normals = grasps.random_grasp(seed, 3)
    result = epsilon(points, normals, mu=mu)
    radius, volume = _qhull(_generators(points, normals, mu=mu, edges=8))
    assert result.epsilon == pytest.approx(max(radius, 0.0), abs=1e-9)
    assert result.volume == pytest.approx(volume, rel=1e-9)
    if abs(radius) > 1e-12:
        assert bool(result) == (radius > 0.0)


def test_two_pushes_the_same_way_go_to_qhull(grasps: SimpleNamespace) -> None:
    """A thumb against two fingers on the opposite face of a box: the fingers' polygons
    share their force plane, and the enumeration leaves the grasp to qhull."""
    points = np.array([[-0.03, 0.0, 0.01], [0.03, 0.02, 0.0], [0.03, -0.02, 0.02]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    generators = _generators(points, normals, mu=0.5, edges=8)
    assert three_contact_hull(generators) is None
    radius, volume = _qhull(generators)
    result = epsilon(points, normals, mu=0.5)
    assert result.epsilon == pytest.approx(max(radius, 0.0), abs=1e-9)
    assert result.volume == pytest.approx(volume, rel=1e-9)
