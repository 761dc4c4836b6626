"""Malformed contacts and options are rejected with a message naming what was wrong."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from preshape.errors import QualityError
from preshape.quality import epsilon, force_closure, min_friction
from preshape.quality.contacts import contact_generators

POINTS = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0], [0.0, 0.03, 0.0]])
NORMALS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

MEASURES: list[Callable[..., Any]] = [
    min_friction,
    lambda p, n: force_closure(p, n, mu=0.5),
    lambda p, n: epsilon(p, n, mu=0.5),
]


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize(
    ("points", "normals", "message"),
    [
        (POINTS, np.vstack([NORMALS[:2], [0.0, 0.0, 0.0]]), "zero normal at contact 2"),
        (POINTS[:1], NORMALS[:1], "at least 2 contacts"),
        (np.vstack([POINTS[:2], [np.nan, 0.0, 0.0]]), NORMALS, "points must be finite"),
        (POINTS, np.vstack([NORMALS[:2], [0.0, np.inf, 0.0]]), "normals must be finite"),
        (POINTS[:, :2], NORMALS[:, :2], r"\(N, 3\) array"),
        (POINTS, NORMALS[:2], "same shape"),
    ],
)
def test_malformed_contacts_rejected(
    measure: Callable[..., Any], points: Any, normals: Any, message: str
) -> None:
    with pytest.raises(QualityError, match=message):
        measure(points, normals)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: min_friction(POINTS, NORMALS, cone_edges=2), "cone_edges must be an integer >= 3"),
        (lambda: min_friction(POINTS, NORMALS, reference=[0.0, 0.0]), "reference must be 3"),
        (lambda: min_friction(POINTS, NORMALS, external_wrench=[0.0] * 3), "external_wrench"),
        (lambda: min_friction(POINTS, NORMALS, tol=0.0), "tol must be a positive number"),
        (lambda: force_closure(POINTS, NORMALS, mu=-0.1), "mu must be a finite number >= 0"),
        (lambda: force_closure(POINTS, NORMALS, mu=0.5, torsional_mu=np.nan), "torsional_mu"),
        (lambda: epsilon(POINTS, NORMALS, mu=0.5, norm="L2"), "norm must be one of L1, Linf"),
        (lambda: epsilon(POINTS, NORMALS, mu=0.5, length=0.0), "length must be a positive"),
    ],
)
def test_bad_options_rejected(call: Callable[[], Any], message: str) -> None:
    with pytest.raises(QualityError, match=message):
        call()


def test_planar_grasp_rejects_out_of_plane_wrench() -> None:
    with pytest.raises(QualityError, match="not planar"):
        min_friction(POINTS, NORMALS, planar=True, external_wrench=[0, 0, -1.0, 0, 0, 0])
    # In 3-D the same wrench is a valid load.
    assert min_friction(POINTS, NORMALS, planar=False, external_wrench=[0, 0, -1.0, 0, 0, 0])


def test_contact_generators_are_the_friction_cone_edges_about_the_centroid() -> None:
    points = np.array([[-0.01, 0.0, 0.0], [0.02, 0.0, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    options: dict[str, Any] = {"reference": None, "length": None, "cone_edges": 4}
    generators, length = contact_generators(points, normals, mu=0.5, planar=False, **options)
    assert generators.shape == (2, 4, 6)
    assert length == pytest.approx(0.015)  # farthest contact from the centroid x = 5 mm
    forces = generators[..., :3]
    inward = -normals[:, None, :]
    np.testing.assert_allclose(np.sum(forces * inward, axis=2), 1.0)
    np.testing.assert_allclose(np.linalg.norm(forces - inward, axis=2), 0.5)
    arms = points - np.array([0.005, 0.0, 0.0])
    np.testing.assert_allclose(
        generators[..., 3:], np.cross(arms[:, None, :], forces) / 0.015, atol=1e-15
    )
    soft, _ = contact_generators(
        points, normals, mu=0.5, torsional_mu=0.001, planar=False, **options
    )
    assert soft.shape == (2, 6, 6)
    planar, scale = contact_generators(
        points, normals, mu=0.5, planar=True, **(options | {"length": 0.1})
    )
    assert (planar.shape, scale) == ((2, 2, 3), 0.1)
    with pytest.raises(QualityError, match="torsional_mu must be"):
        contact_generators(points, normals, mu=0.5, torsional_mu=-1.0, planar=False, **options)
    with pytest.raises(QualityError, match=r"torsional_mu 0\.001 needs 6-D wrenches"):
        contact_generators(points, normals, mu=0.5, torsional_mu=0.001, planar=True, **options)
