"""Grasping sets, the preshape table and the paper's fitting steps on exact features."""

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import PlanningError
from preshape.hand import Preshape, forward_kinematics, load_hand, solve_preshape, task_deviation
from preshape.planning import FailureKind, GraspingSet, PlanOptions, candidate_sets
from preshape.planning.fitting import Fit, FitFailure, fit_preshape
from preshape.planning.heights import choose_height, support_height
from preshape.planning.obstacles import obstacles_from
from preshape.planning.preshapes import preshape_table, radial_offset
from preshape.sensing.objects import composite, cuboid, cylinder, sphere
from preshape.sensing.scenes import scene_object

PAPER = load_hand("paper")
OPTIONS = PlanOptions()
Exact = Callable[..., list[Any]]


def _by_normal(features: list[Any], normal: tuple[float, float, float]) -> int:
    means = np.array([f.normals.mean(axis=0) for f in features])
    return int(features[int(np.argmax(means @ np.array(normal)))].id)


def test_opposite_faces_of_a_box_form_sets_and_the_top_does_not(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    minus_x, plus_x = _by_normal(features, (-1, 0, 0)), _by_normal(features, (1, 0, 0))
    sets = candidate_sets(features)
    assert set(sets) == {
        GraspingSet(minus_x, plus_x, plus_x),
        GraspingSet(plus_x, minus_x, minus_x),
    }


def test_a_sphere_opposes_itself(exact: Exact) -> None:
    features = exact(sphere(0.03))
    assert candidate_sets(features) == (GraspingSet(0, 0, 0),)


def test_three_feature_sets_put_finger1_on_the_palm_y_side(exact: Exact) -> None:
    features = exact(scene_object("complex"))
    thumb = _by_normal(features, (-1, 0, 0))
    left = _by_normal(features, (0.71, 0.71, 0))  # y > 0 in the world
    right = _by_normal(features, (0.71, -0.71, 0))
    # Palm +x = -n_thumb = +x world, z = down, so palm +y = z x x = -y world: finger1 right.
    assert GraspingSet(thumb, right, left) in candidate_sets(features)
    assert GraspingSet(thumb, left, right) not in candidate_sets(features)


def test_nan_points_and_repeated_ids_are_refused(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    bad = features[0].__class__(
        id=9,
        kind="plane",
        params={},
        points=np.full((4, 3), np.nan),
        normals=np.zeros((4, 3)),
        area=0.0,
    )
    with pytest.raises(PlanningError, match="finite"):
        candidate_sets([*features, bad])
    with pytest.raises(PlanningError, match="used twice"):
        candidate_sets([features[0], features[0]])


@pytest.mark.parametrize("task", ["precision", "lateral", "manipulation"])
@settings(deadline=None, derandomize=True, max_examples=12)
@given(offset=st.floats(-0.03, 0.06))
def test_the_preshape_table_reaches_the_offset_as_well_as_the_solver(
    task: str, offset: float
) -> None:
    table = preshape_table(PAPER, task)
    q = table.joints(offset)
    assert float(radial_offset(PAPER, q)) == pytest.approx(offset, abs=1e-6)
    assert np.all(q >= PAPER.lower - 1e-9)
    assert np.all(q <= PAPER.upper + 1e-9)
    assert float(np.sum(q)) >= math.pi / 2 - 1e-9
    exact = solve_preshape(PAPER, task, radial_offset=offset)
    assert exact
    # Within the table's grid of the solver's optimum (0.01 rad, 0.02 rad² for MANIPULATION).
    assert float(task_deviation(PAPER, task, q)) <= exact.deviation + 0.02


def test_planar_features_put_the_aperture_plane_mid_range(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    sides = [f for f in features if abs(f.normals[0, 2]) < 0.5]
    height = choose_height(sides, 0, 0.01, 0.03, options=OPTIONS)
    assert height == pytest.approx(0.02, abs=OPTIONS.height_step)


@pytest.mark.parametrize(
    ("above", "expected"),
    [
        (0.015, 0.02),  # below the middle: the middle stays
        (0.025, 0.025),  # above it: the middle rises to it
        (0.045, 0.03),  # above the range: its top
    ],
)
def test_planar_features_rise_from_the_middle_to_the_height_asked(
    exact: Exact, above: float, expected: float
) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    sides = [f for f in features if abs(f.normals[0, 2]) < 0.5]
    height = choose_height(sides, 0, 0.01, 0.03, options=OPTIONS, above=above)
    assert height is not None
    assert height >= min(above, 0.03) - 1e-9
    assert height == pytest.approx(expected, abs=OPTIONS.height_step)


def test_a_height_asked_above_every_cut_leaves_the_middle(exact: Exact) -> None:
    # The sides of a 20 mm box are cut up to 20 mm: from 25 mm up no height cuts them.
    features = exact(cuboid((0.04, 0.06, 0.02)))
    sides = [f for f in features if abs(f.normals[0, 2]) < 0.5]
    height = choose_height(sides, 0, 0.006, 0.03, options=OPTIONS, above=0.025)
    assert height == pytest.approx(0.018, abs=OPTIONS.height_step)


def test_a_post_stands_on_the_top_of_its_base(exact: Exact) -> None:
    base = cuboid((0.06, 0.05, 0.02))
    lift = np.eye(4)
    lift[2, 3] = 0.015
    post = cylinder(0.012, 0.035).transformed(lift)
    features = exact(composite([base, post], name="box-with-post"))
    scene = obstacles_from(features, voxel=OPTIONS.voxel)
    side = next(f for f in features if f.kind == "cylinder")
    assert support_height([side], scene, options=OPTIONS, reach=0.018) == pytest.approx(
        0.02, abs=2e-4
    )
    # The base's sides stand on the ground.
    walls = [f for f in features if f.kind == "plane" and abs(f.normals[0, 2]) < 0.5]
    assert support_height(walls[:1], scene, options=OPTIONS, reach=0.018) == 0.0


@settings(deadline=None, derandomize=True, max_examples=6)
@given(low=st.floats(0.012, 0.025), high=st.floats(0.035, 0.05))
def test_a_sphere_is_cut_at_its_centre_where_the_normals_lie_in_the_plane(
    exact: Exact, low: float, high: float
) -> None:
    features = exact(sphere(0.03))
    height = choose_height(features, 0, low, high, options=OPTIONS)
    assert height == pytest.approx(0.03, abs=1.5e-3)


def test_fitting_parallel_faces_puts_the_tips_on_them(exact: Exact) -> None:
    obj = cuboid((0.04, 0.06, 0.04))
    features = exact(obj)
    minus_x, plus_x = _by_normal(features, (-1, 0, 0)), _by_normal(features, (1, 0, 0))
    table = preshape_table(PAPER, Preshape.MANIPULATION)
    fit = fit_preshape(
        GraspingSet(minus_x, plus_x, plus_x),
        {f.id: f for f in features},
        table,
        obstacles_from(features, voxel=OPTIONS.voxel),
        options=OPTIONS,
    )
    assert isinstance(fit, Fit), fit.reason
    assert fit.projected is not None
    # Step 5: the palm's +x is the thumb's push, the reverse of the -x face's normal.
    np.testing.assert_allclose(fit.T_world_palm[:3, 0], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(fit.T_world_palm[:3, 2], [0.0, 0.0, -1.0])
    # Step 6: parallel faces let every tip reach its face, with the fingers straight.
    np.testing.assert_allclose(fit.projected, 0.0, atol=1e-3)
    assert fit.abduction == pytest.approx(0.0, abs=1e-9)
    # Step 7: the tip centres lie one tip radius off the faces, in the aperture plane.
    tips = forward_kinematics(PAPER, fit.joints, fit.abduction)[:, -1, :]
    world = tips @ fit.T_world_palm[:3, :3].T + fit.T_world_palm[:3, 3]
    np.testing.assert_allclose(world[:, 2], fit.height, atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(world[:, 0])), [0.028, 0.028, 0.028], atol=1e-3)


def test_without_abduction_the_fingers_miss_a_narrow_face(exact: Exact) -> None:
    features = exact(scene_object("small-cuboid"))
    minus_x, plus_x = _by_normal(features, (-1, 0, 0)), _by_normal(features, (1, 0, 0))
    held = PlanOptions(fixed_abduction=0.0)
    fit = fit_preshape(
        GraspingSet(minus_x, plus_x, plus_x),
        {f.id: f for f in features},
        preshape_table(PAPER, Preshape.MANIPULATION),
        obstacles_from(features, voxel=held.voxel),
        options=held,
    )
    assert isinstance(fit, FitFailure)
    assert fit.why.kind is FailureKind.NO_APERTURE_HELD
    assert fit.why.numbers["abduction"] == 0.0


def _height_by_every_point(
    features: list[Any], thumb: int, low: float, high: float, options: PlanOptions
) -> float | None:
    """Step 4 written out over every (height, point) pair, for comparison."""
    count = max(math.floor((high - low) / options.height_step) + 1, 1)
    heights = np.linspace(low, high, count) if count > 1 else np.array([0.5 * (low + high)])
    costs, valid = [], np.ones(len(heights), dtype=bool)
    for f in features:
        tilt = np.abs(np.arcsin(np.clip(f.normals[:, 2], -1.0, 1.0)))
        near = np.abs(f.points[None, :, 2] - heights[:, None]) <= options.slab
        valid &= near.sum(axis=1) >= 3
        costs.append((near * tilt).sum(axis=1) / np.maximum(near.sum(axis=1), 1))
    if not valid.any():
        return None
    fingers = [i for i in range(len(features)) if i != thumb]
    score = np.where(valid, costs[thumb] + np.mean([costs[i] for i in fingers], axis=0), np.inf)
    ties = score <= score.min() + 1e-4
    middle = 0.5 * (low + high)
    return float(heights[np.flatnonzero(ties)[np.argmin(np.abs(heights[ties] - middle))]])


@pytest.mark.parametrize("seed", range(6))
def test_the_chosen_height_is_the_one_every_point_gives(seed: int) -> None:
    # Depths quantised as a striper's are (many points share a height, some right on a slab's
    # edge): counting points by runs of the sorted heights must agree with testing each one.
    rng = np.random.default_rng(seed)
    features = []
    for i in range(3):
        n = int(rng.integers(20, 400))
        z = np.round(rng.uniform(0.0, 0.05, n) / 2.5e-4) * 2.5e-4
        xy = rng.normal(size=(n, 2))
        tilt = rng.uniform(-0.6, 0.6, n)
        normals = np.column_stack([xy / np.linalg.norm(xy, axis=1, keepdims=True), tilt])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        points = np.column_stack([rng.normal(size=(n, 2)) * 0.01, z])
        features.append(SimpleNamespace(id=i, kind="sphere", points=points, normals=normals))
    low, high = 0.004, 0.046
    assert choose_height(features, 0, low, high, options=OPTIONS) == _height_by_every_point(
        features, 0, low, high, OPTIONS
    )


def test_a_point_rounding_puts_outside_the_slab_does_not_count() -> None:
    # 6.5 mm is 1.5 mm above 5 mm, but as floats |z - h| comes out just over the 1.5 mm slab
    # while z is not over h + slab: the test as written says outside, so at 5 mm this
    # feature is cut in two points only, too few for a cut curve.
    z = np.array([0.005, 0.005, 0.006500000000000001])
    assert abs(z[2] - 0.005) > OPTIONS.slab
    assert z[2] <= 0.005 + OPTIONS.slab
    normals = np.tile([1.0, 0.0, 0.0], (3, 1))
    feature = SimpleNamespace(
        id=0, kind="plane", points=np.column_stack([z, z, z]), normals=normals
    )
    assert choose_height([feature], 0, 0.005, 0.005, options=OPTIONS) is None
    grown = SimpleNamespace(
        id=0, kind="plane", points=np.column_stack([z, z, z - 1e-4]), normals=normals
    )
    assert choose_height([grown], 0, 0.005, 0.005, options=OPTIONS) == 0.005
