"""Other aperture plane heights, abductions and thumb contacts, tried when steps 4-6 give no
grasp."""

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from preshape import plan
from preshape.errors import PlanningError
from preshape.hand import Preshape, load_hand
from preshape.planning import (
    Failure,
    FailureKind,
    GraspingSet,
    PlanOptions,
    RejectionKind,
    plan_features,
)
from preshape.planning.fitting import fit_preshape
from preshape.planning.heights import choose_height, height_range
from preshape.planning.obstacles import obstacles_from
from preshape.planning.preshapes import preshape_table
from preshape.planning.retries import nearest_first, opposed_heights
from preshape.planning.sets import CachedFeature
from preshape.sensing.objects import composite, cuboid, sphere, wedge
from preshape.sensing.striper import scan_object

PAPER = load_hand("paper")
Exact = Callable[..., list[Any]]
NONE = PlanOptions(other_heights=0, other_abductions=0)


def _erred(failure: Failure) -> bool:
    """Whether a trajectory of ``failure`` was rejected under a corner of the wrist error."""
    return any(r.kind is RejectionKind.ERRED_MISS for r in failure.why.rejected.values())


def test_nearest_first_orders_by_distance_from_the_first_value() -> None:
    grid = np.array([0.01, 0.02, 0.03, 0.04, 0.05])
    np.testing.assert_allclose(nearest_first(grid, 0.032), [0.03, 0.04, 0.02, 0.05, 0.01])


def test_a_sphere_seen_whole_only_above_its_centre_is_grasped_higher(exact: Exact) -> None:
    # Step 4 cuts a sphere at its centre, where the normals lie in the plane; seen there only
    # over 50 degrees of its circumference, it opposes itself only from 10 mm higher up.
    whole = exact(sphere(0.03))[0]
    centre = np.asarray(whole.params["centre"])
    azimuth = np.degrees(np.arctan2(*(whole.points[:, 1::-1] - centre[1::-1]).T))
    keep = (whole.points[:, 2] > centre[2] + 0.01) | ((azimuth > -70) & (azimuth < -20))
    features = [replace(whole, points=whole.points[keep], normals=whole.normals[keep])]
    first = plan_features(features, task="lateral", options=NONE)
    assert not first.grasps
    step4 = choose_height(features, 0, *height_range(features, PAPER, options=NONE), options=NONE)
    assert step4 == pytest.approx(centre[2], abs=1.5e-3)
    assert first.failures[0].kind is FailureKind.NO_APERTURE
    assert first.failures[0].why.numbers["height"] == step4
    heights_only = PlanOptions(other_abductions=0)
    result = plan_features(features, task="lateral", options=heights_only)
    assert len(result.grasps) == 1
    grasp = result.grasps[0]
    assert grasp.aperture_plane_z > centre[2] + 0.01
    retried = grasp.trajectories[grasp.strategy.trajectory.value].retried
    assert retried is not None
    assert retried.thumb_at is None
    assert retried.height == step4
    assert retried.first == first.failures[0].why
    # The digits meet the sphere where the plane cuts it.
    for contact in grasp.contacts:
        assert np.linalg.norm(contact.point - centre) == pytest.approx(0.03, abs=1.5e-3)
        assert contact.point[2] == pytest.approx(grasp.aperture_plane_z, abs=3e-3)


def test_fingers_beside_a_face_under_error_are_abducted_onto_it(exact: Exact) -> None:
    # The fingers' bases are 40 mm apart and the seen faces 40 mm wide: a 10 mm sideways
    # error puts a straight finger beside its face; abducted, the fingers converge on it.
    features = exact(cuboid((0.06, 0.04, 0.03)))
    first = plan_features(features, task="manipulation", options=NONE)
    assert not first.grasps
    abductions_only = PlanOptions(other_heights=0)
    result = plan_features(features, task="manipulation", options=abductions_only)
    assert result.grasps
    firsts = {f.grasping_set: f.why for f in first.failures}
    for grasp in result.grasps:
        assert grasp.joints["preshape"].abduction >= math.radians(10.0)
        retried = grasp.trajectories[grasp.strategy.trajectory.value].retried
        assert retried is not None
        assert retried.first == firsts[grasp.grasping_set]


def test_a_held_abduction_is_not_varied(exact: Exact) -> None:
    features = exact(cuboid((0.06, 0.04, 0.03)))
    held = PlanOptions(fixed_abduction=0.05, other_heights=0)
    result = plan_features(features, task="manipulation", options=held)
    assert not result.grasps
    assert all(_erred(f) for f in result.failures)


def test_retried_heights_are_where_the_cut_curves_oppose(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.03, 0.02)))
    by_id = {f.id: f for f in features}
    sides = [f for f in features if abs(f.normals[0, 2]) < 0.5]
    minus_x = next(f for f in sides if f.normals[0, 0] < -0.5)
    plus_x = next(f for f in sides if f.normals[0, 0] > 0.5)
    gset = GraspingSet(minus_x.id, plus_x.id, plus_x.id)
    options = PlanOptions(other_heights=4)
    low, high = height_range([minus_x, plus_x], PAPER, options=options)
    first = 0.5 * (low + high)
    heights = opposed_heights(gset, by_id, PAPER, first, 0.0, options)
    assert 1 <= len(heights) <= 4
    assert np.all((heights >= low - 1e-9) & (heights <= high + 1e-9))
    assert np.all(np.abs(heights - first) >= options.height_step - 1e-9)
    assert np.all(np.diff(np.abs(heights - first)) >= -1e-12)  # nearest first
    # A side against the top, whose normals are all vertical, opposes at no height.
    top = next(f for f in features if f.normals[0, 2] > 0.5)
    across = GraspingSet(minus_x.id, top.id, top.id)
    assert len(opposed_heights(across, by_id, PAPER, first, 0.0, options)) == 0
    none = PlanOptions(other_heights=0)
    assert len(opposed_heights(gset, by_id, PAPER, first, 0.0, none)) == 0


@pytest.mark.parametrize(
    "name", ["other_heights", "other_abductions", "other_thumb_contacts", "thumb_heights"]
)
@pytest.mark.parametrize("bad", [1.5, "six", None, True, -1])
def test_retry_counts_must_be_whole_numbers(name: str, bad: object) -> None:
    with pytest.raises(PlanningError, match=name):
        PlanOptions(**{name: bad})  # type: ignore[arg-type]


def test_a_low_step_falls_back_to_the_middle_of_its_sides() -> None:
    # The 20 mm sides of a step's lower block are cut up to 18 mm, too low for the tips to
    # clear the table with the palm 10 mm low. Step 4 first takes the top of the range; no
    # set grasps there nor at the other heights, so the middle of the range (step 4 without
    # the vertical error) is tried, where abducted fingers do grasp (step 6's abduction or
    # one of the other abductions tried there).
    lower = cuboid((0.07, 0.04, 0.02))
    shift = np.eye(4)
    shift[:3, 3] = (0.012, 0.0, 0.01)
    c = math.sqrt(0.5)
    turn = np.array([[c, -c, 0.0, 0.0], [c, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0, 0, 0, 1.0]])
    step = composite([lower, cuboid((0.03, 0.03, 0.025)).transformed(shift)], name="step")
    result = plan(scan_object(step.transformed(turn)), task="precision", wrist_error=0.01)
    best = result.best
    assert best is not None
    retried = best.trajectories[best.strategy.trajectory.value].retried
    assert retried is not None
    first = retried.height
    assert first >= 0.0175  # the top of the sides' range
    assert best.aperture_plane_z < first - 0.003  # nearer the middle
    assert best.joints["preshape"].abduction > math.radians(20)


@pytest.mark.parametrize("thumb_at", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_a_thumb_contact_fraction_puts_the_thumb_that_far_along_its_cut(
    exact: Exact, thumb_at: float
) -> None:
    # The cuboid's -x face spans y from +20 to -20 mm; its cut curve runs from +y to -y.
    features = exact(cuboid((0.06, 0.04, 0.03)))
    minus_x = next(f for f in features if f.normals[0, 0] < -0.5)
    plus_x = next(f for f in features if f.normals[0, 0] > 0.5)
    by_id = {f.id: CachedFeature(f) for f in features}
    options = PlanOptions()
    scene = obstacles_from(features, voxel=options.voxel, ground_z=0.0, adopt=options.adopt)
    table = preshape_table(PAPER, Preshape.PRECISION, grid=101)
    gset = GraspingSet(minus_x.id, plus_x.id, plus_x.id)
    fit = fit_preshape(
        gset, by_id, table, scene, options=options, within=(0.015, 0.016), thumb_at=thumb_at
    )
    assert fit
    assert fit.contacts is not None
    assert fit.contacts[0, 0] == pytest.approx(-0.03, abs=1e-4)
    assert fit.contacts[0, 1] == pytest.approx(0.02 - 0.04 * thumb_at, abs=1.5e-3)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan])
def test_a_thumb_contact_fraction_outside_0_to_1_is_refused(exact: Exact, bad: float) -> None:
    features = exact(cuboid((0.06, 0.04, 0.03)))
    by_id = {f.id: CachedFeature(f) for f in features}
    options = PlanOptions()
    scene = obstacles_from(features, voxel=options.voxel, ground_z=0.0, adopt=options.adopt)
    table = preshape_table(PAPER, Preshape.PRECISION, grid=101)
    gset = GraspingSet(features[0].id, features[-1].id, features[-1].id)
    with pytest.raises(PlanningError, match="thumb_at"):
        fit_preshape(gset, by_id, table, scene, options=options, thumb_at=bad)


def test_a_wedge_is_grasped_with_the_thumb_off_step_5s_contacts(exact: Exact) -> None:
    # A 45 mm wedge grasped across its slope and back: from step 5's thumb contacts, a palm
    # 10 mm high and back sweeps the thumb over the slope; a quarter of the way along the
    # slope's cut, every corner of the wrist error box still meets the wedge.
    features = exact(wedge(0.06, 0.04, 0.045))
    central = PlanOptions(other_heights=0, other_abductions=0, other_thumb_contacts=0)
    first = plan_features(features, task="precision", options=central)
    assert not first.grasps
    assert any(_erred(f) for f in first.failures)
    retry = replace(central, other_thumb_contacts=5)
    # The slope's grasp needs a friction coefficient of 2.4: more than the paper hand's, it
    # is refused for that; a hand of friction 3 holds it.
    refused = plan_features(features, task="precision", options=retry)
    assert not refused.grasps
    result = plan_features(
        features, task="precision", hand=replace(PAPER, friction=3.0), options=retry
    )
    grasp = result.best
    assert grasp is not None
    assert grasp.quality.min_friction > PAPER.friction
    failed = {f.grasping_set: f.why for f in first.failures}
    retried = grasp.trajectories[grasp.strategy.trajectory.value].retried
    assert retried is not None
    assert retried.thumb_at is not None
    assert retried.first == failed[grasp.grasping_set]
    step4 = retried.height
    assert grasp.aperture_plane_z == pytest.approx(step4, abs=0.5 * central.height_step + 1e-4)
    # The note gives the height the thumb's grasp was found at and only what was tried:
    # these options try no other heights or abductions.
    assert retried.plane == grasp.aperture_plane_z
    assert retried.other_heights == 0
    assert not retried.abductions
    assert retried.vertical
    # The thumb is off the middle of the slope (y = 0), on the slope's plane.
    slope = next(f for f in features if f.id == grasp.grasping_set.thumb)
    thumb = next(c for c in grasp.contacts if c.digit == "thumb")
    assert abs(thumb.point[1]) > 0.005
    distance = (thumb.point - slope.points) @ slope.normals[0]
    assert abs(float(np.median(distance))) < 1.5e-3
