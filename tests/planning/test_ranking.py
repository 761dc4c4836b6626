"""The ranking's lever-arm term, step 4's support under the tips, and the lowest aperture
plane the tips can take."""

from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape import Prepared, plan, prepare
from preshape.errors import OutOfReachError, TooLowError
from preshape.hand import Preshape, load_hand
from preshape.planning import GraspingSet, Plan, PlanOptions, plan_features
from preshape.planning.fitting import fit_preshape
from preshape.planning.heights import lowest_plane, support_height
from preshape.planning.obstacles import obstacles_from
from preshape.planning.preshapes import preshape_table
from preshape.planning.ranking import centre_offset
from preshape.planning.sets import CachedFeature
from preshape.sensing.objects import ProceduralObject, composite, cuboid, cylinder

OPTIONS = PlanOptions()


def _placed(part: ProceduralObject, *, x: float = 0.0, z: float = 0.0) -> ProceduralObject:
    T = np.eye(4)
    T[:3, 3] = (x, 0.0, z)
    return part.transformed(T)


def test_the_lever_arm_is_the_distance_from_the_centroid_to_the_grasp_axis() -> None:
    # Thumb at the origin, fingers at x = 40 mm either side of the x axis: the axis runs
    # along x from 0 to 40 mm.
    contacts = np.array([[0.0, 0.0, 0.02], [0.04, 0.01, 0.02], [0.04, -0.01, 0.03]])
    points = np.array([[0.01, 0.02, 0.0], [0.03, 0.04, 0.05]])  # centroid (0.02, 0.03)
    assert centre_offset(contacts, points) == pytest.approx(0.03)
    # A centroid on the axis between the contacts costs nothing; beyond the fingers, as when
    # one wall of a bowl is pinched, its distance from them.
    assert centre_offset(contacts, np.array([[0.03, 0.0, 0.04]])) == pytest.approx(0.0)
    assert centre_offset(contacts, np.array([[0.09, 0.0, 0.04]])) == pytest.approx(0.05)
    # Beyond the thumb, from the thumb's contact: 30 mm back and 40 mm aside.
    assert centre_offset(contacts, np.array([[-0.03, 0.04, 0.0]])) == pytest.approx(0.05)


@settings(deadline=None, derandomize=True, max_examples=25)
@given(
    angle=st.floats(0.0, 2 * np.pi),
    shift=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.1, 0.1)),
    seed=st.integers(0, 1000),
)
def test_the_lever_arm_ignores_the_frame_and_the_fingers_order(
    angle: float, shift: tuple[float, float, float], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    contacts = rng.uniform(-0.05, 0.05, (3, 3))
    points = rng.uniform(-0.1, 0.1, (20, 3))
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = centre_offset(contacts @ R.T + shift, points @ R.T + shift)
    assert moved == pytest.approx(centre_offset(contacts, points), abs=1e-12)
    assert centre_offset(contacts[[0, 2, 1]], points) == pytest.approx(
        centre_offset(contacts, points), abs=1e-12
    )
    # The distance to the axis is at most the distance to the thumb's contact.
    to_thumb = np.linalg.norm(points[:, :2].mean(axis=0) - contacts[0, :2])
    assert centre_offset(contacts, points) <= to_thumb + 1e-12


@cache
def _prepared() -> Prepared:
    return prepare("cuboid")


@cache
def _cuboid(scale: float) -> Plan:
    return plan(_prepared(), task="precision", options=PlanOptions(centre_scale=scale))


def _offsets(result: Plan) -> list[float]:
    ready = _prepared()
    cloud = obstacles_from(
        ready.features,
        extra_points=ready.obstacles,
        extra_normals=ready.obstacle_normals,
        voxel=OPTIONS.voxel,
        adopt=OPTIONS.adopt,
    ).points
    return [centre_offset(np.array([c.point for c in g.contacts]), cloud) for g in result.grasps]


def test_of_two_sets_the_one_whose_axis_passes_nearer_the_centroid_ranks_first() -> None:
    # The cuboid's two DISTAL sets, the thumb on one face or on the opposite one, are all
    # but equal by friction and deviation; the lever arm about the grasp axis puts the one
    # nearer the centroid first, and without it (a huge centre_scale) the other one wins.
    def distal(result: Plan) -> list[tuple[Any, float]]:
        return [
            (g.grasping_set, offset)
            for g, offset in zip(result.grasps, _offsets(result), strict=True)
            if g.strategy.name == "Precision-Distal"
        ]

    ranked = distal(_cuboid(OPTIONS.centre_scale))
    assert len(ranked) == 2
    (nearer, nearer_offset), (farther, farther_offset) = ranked
    assert nearer != farther
    assert nearer_offset < farther_offset
    assert [gset for gset, _ in distal(_cuboid(1e3))] == [farther, nearer]


def test_a_dominant_lever_arm_orders_the_grasps_by_it_and_a_weak_one_keeps_the_papers() -> None:
    # By friction and deviation alone the cuboid's PROXIMAL pinch, 2-3 mm off the centre,
    # comes before the DISTAL ones across it.
    assert _offsets(_cuboid(1e3)) != sorted(_offsets(_cuboid(1e3)))
    near = _offsets(_cuboid(1e-5))
    assert near == sorted(near)
    far = _cuboid(1e3)
    assert far.best is not None
    assert far.best.strategy.name == _cuboid(OPTIONS.centre_scale).grasps[0].strategy.name


def test_a_centre_scale_must_be_a_positive_length() -> None:
    from preshape.errors import PlanningError

    with pytest.raises(PlanningError, match=r"centre_scale: expected a positive .*, got 0\.0"):
        PlanOptions(centre_scale=0.0)


def _post_and_block(exact: Callable[..., list[Any]], *, block_x: float) -> tuple[Any, Any, Any]:
    """The features of a 30 mm post on a thin stem and, ``block_x`` (m) from its axis, a
    block whose top (18 mm) is under the post's lowest point (20 mm); their obstacles; and
    the post's side."""
    stem = cylinder(0.006, 0.021)
    post = _placed(cylinder(0.012, 0.03), z=0.02)
    block = _placed(cuboid((0.03, 0.03, 0.018)), x=block_x)
    features = exact(composite([stem, post, block], name="post-and-block"))
    scene = obstacles_from(features, voxel=OPTIONS.voxel)
    side = next(f for f in features if f.kind == "cylinder" and np.min(f.points[:, 2]) > 0.015)
    return features, scene, side


def test_only_an_up_facing_part_beside_the_features_is_a_support(
    exact: Callable[..., list[Any]],
) -> None:
    # 100 mm away the block's top is nowhere near the tips' way to the post.
    _, scene, side = _post_and_block(exact, block_x=0.1)
    assert support_height([side], scene, options=OPTIONS, reach=0.018) == 0.0
    # Reaching everywhere, the block's top counts: it faces up and lies below the post's
    # lowest point, so only the reach keeps it out.
    assert support_height([side], scene, options=OPTIONS, reach=1.0) == pytest.approx(
        0.018, abs=2e-4
    )


def test_an_object_below_the_lowest_aperture_plane_is_refused(
    exact: Callable[..., list[Any]],
) -> None:
    # The paper hand's 8 mm tips, 2 mm off the ground: no plane below 10 mm, whose 1.5 mm
    # slab reaches down to 8.5 mm.
    lowest = lowest_plane(load_hand("paper"), ground_z=0.0, options=OPTIONS)
    assert lowest == pytest.approx(0.010)
    flat = exact(cuboid((0.06, 0.04, 0.007)))
    with pytest.raises(
        TooLowError, match=r"7\.\d mm tall.*10\.0 mm aperture plane.*8\.5 mm tall"
    ) as refused:
        plan_features(flat, task="precision")
    # One of the refusals the benchmark skips an object for.
    assert isinstance(refused.value, OutOfReachError)
    # A point given 8.7 mm up makes it tall enough, though it shares its 3 mm thinning cube
    # with a top point of the features, which wins the cube.
    points = np.vstack([f.points for f in flat])
    high = points[np.argmax(points[:, 2])] * [1.0, 1.0, 0.0] + [0.0, 0.0, 0.0087]
    planned = plan_features(
        flat, task="precision", obstacles=high[None], obstacle_normals=[[0.0, 0.0, 1.0]]
    )
    assert planned.task.value == "precision"
    # Taller than the slab's reach from the lowest plane, it is planned (whatever comes of it).
    result = plan_features(exact(cuboid((0.06, 0.04, 0.012))), task="precision")
    assert result.task.value == "precision"


def test_the_tips_band_beside_the_features_is_the_wrists_horizontal_error_wide(
    exact: Callable[..., list[Any]],
) -> None:
    # The block's top 23 mm from the post's side: within the 8 mm tips and a 30 mm
    # horizontal wrist error, beyond the tips and a 10 mm one.
    features, scene, side = _post_and_block(exact, block_x=0.05)
    by_id = {f.id: CachedFeature(f) for f in features}
    gset = GraspingSet(side.id, side.id, side.id)
    table = preshape_table(load_hand("paper"), Preshape.PRECISION, grid=101)

    def height(sweep: float) -> float:
        fit = fit_preshape(
            gset, by_id, table, scene, options=OPTIONS, wrist_error=(sweep, sweep, 0.01)
        )
        assert fit
        return fit.height

    # On the block the tips, 10 mm low, need the plane 18 + 8 + 2 + 10 = 38 mm up.
    assert height(0.03) >= 0.038 - 1e-9
    assert height(0.01) < 0.038
