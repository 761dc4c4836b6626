"""A bowl's thin wall: its inside and its outside are two surfaces, so that the planner can
hold the bowl across, by the outsides of opposite walls, and not only pinch one wall."""

from functools import cache

import numpy as np
import trimesh

from preshape import Prepared, plan, prepare
from preshape.planning import Grasp, GraspingSet, PlanOptions
from preshape.planning.ranking import centre_offset
from preshape.sensing.striper import scan_mesh

CENTRE_Z = 0.060  # the wall's spheres' common centre, on the bowl's axis
OUTER, WALL, HEIGHT = 0.0745, 0.0015, 0.055


def _bowl() -> trimesh.Trimesh:
    """A bowl as the YCB one is: a spherical wall 1.5 mm thick, 149 mm across the rim and
    55 mm tall, standing on the flat cut of its outer sphere."""
    z = np.linspace(0.0, HEIGHT, 48)
    outside = np.stack([np.sqrt(OUTER**2 - (z - CENTRE_Z) ** 2), z], axis=1)
    z = np.linspace(HEIGHT, WALL, 48)
    inside = np.stack([np.sqrt((OUTER - WALL) ** 2 - (z - CENTRE_Z) ** 2), z], axis=1)
    profile = np.concatenate([[[0.0, 0.0]], outside, inside, [[0.0, WALL]]])
    return trimesh.creation.revolve(profile, sections=128)


@cache
def _prepared() -> Prepared:
    return prepare(scan_mesh(_bowl(), source="bowl"))


def _facing(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """+1 where a normal points away from the wall's centre (the outside), -1 towards it."""
    radial = points - [0.0, 0.0, CENTRE_Z]
    return np.sign(np.einsum("ij,ij->i", radial, normals))


def _sides() -> dict[int, float]:
    """The mean of :func:`_facing` over each curved feature, by id."""
    return {
        f.id: float(_facing(np.asarray(f.points), np.asarray(f.normals)).mean())
        for f in _prepared().features
        if f.kind != "plane"
    }


def _opposite_outsides() -> tuple[int, int]:
    """The two largest features on the outside of the wall whose centroids lie on opposite
    sides of the bowl's axis: each view sees the outside of the wall nearer to it."""
    features = _prepared().features
    outside = sorted(
        (i for i, side in _sides().items() if side > 0), key=lambda i: -features[i].area
    )
    for k, a in enumerate(outside):
        for b in outside[k + 1 :]:
            if float(np.dot(features[a].centroid[:2], features[b].centroid[:2])) < 0.0:
                return a, b
    raise AssertionError(f"no two outer features on opposite sides among {outside}")


def test_no_feature_spans_both_sides_of_the_wall() -> None:
    sides = _sides()
    # Each curved feature lies on one side: its normals agree in which way they face.
    for i, side in sides.items():
        assert abs(side) > 0.98, (i, side)
    assert any(side < 0 for side in sides.values())
    _opposite_outsides()


def test_the_bowl_is_grasped_across_by_the_outsides_of_opposite_walls() -> None:
    a, b = _opposite_outsides()
    result = plan(_prepared(), task="precision", wrist_error=0.01)
    sets = {GraspingSet(a, b, b), GraspingSet(b, a, a)}
    across = [g for g in result.grasps if g.grasping_set in sets]
    assert len(across) == 2, [f.reason for f in result.failures if f.grasping_set in sets]
    centre = np.zeros((1, 3))  # on the bowl's axis
    for grasp in across:
        points = _contacts(grasp)
        # Thumb and fingers on walls apart by about the bowl's width (149 mm at the rim).
        assert _width(points) > 0.13
        # The weight hangs between them: their axis passes near the bowl's.
        assert centre_offset(points, centre) < 0.01
    # A pinch of one wall is not in force closure at the hand's friction: not a grasp.
    assert all(_width(_contacts(g)) > 0.13 for g in result.grasps)


def test_a_pinch_of_one_wall_is_ranked_by_its_lever_where_force_closure_is_not_required() -> None:
    result = plan(
        _prepared(),
        task="precision",
        wrist_error=0.01,
        options=PlanOptions(require_force_closure=False),
    )
    # A pinch of one wall leaves the weight hanging beyond it, by about the rim's radius,
    # which the ranking's lever counts.
    pinches = [g for g in result.grasps if _width(_contacts(g)) < 0.03]
    assert pinches
    for grasp in pinches:
        assert not grasp.quality.force_closure
        assert centre_offset(_contacts(grasp), np.zeros((1, 3))) > 0.04


def _contacts(grasp: Grasp) -> np.ndarray:
    return np.array([c.point for c in grasp.contacts])


def _width(points: np.ndarray) -> float:
    """Horizontal distance (m) from the thumb's contact to the fingers' mean."""
    return float(np.linalg.norm(points[0, :2] - points[1:, :2].mean(axis=0)))
