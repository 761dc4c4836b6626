"""Only correct grasps: the hand's friction holds each, its digits keep apart, and when no
grasping set forms the plan says why, with its numbers."""

import math
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from preshape.errors import PlanningError
from preshape.hand import load_hand, trajectory
from preshape.planning import PlanOptions, plan_features
from preshape.planning.digit_collisions import TOUCH, closure_overlap, first_overlap
from preshape.planning.reasons import FailureKind, NoSetKind, RejectionKind
from preshape.sensing.objects import cuboid
from preshape.sensing.scenes import scene_object

PAPER = load_hand("paper")


def _plane(fid: int, normal: tuple[float, float, float], centre: tuple[float, ...]) -> Any:
    """A 30 mm square of points about ``centre`` (m) facing ``normal``."""
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    u = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    g = np.linspace(-0.015, 0.015, 11)
    a, b = (x.ravel() for x in np.meshgrid(g, g))
    points = np.asarray(centre) + a[:, None] * u + b[:, None] * v
    params = {"normal": n, "offset": float(n @ np.asarray(centre))}
    normals = np.tile(n, (len(points), 1))
    return SimpleNamespace(
        id=fid, kind="plane", params=params, points=points, normals=normals, area=9e-4
    )


def test_a_hand_without_the_friction_a_grasp_needs_gets_a_failure_with_the_numbers(
    exact: object,
) -> None:
    # The complex scene's grasp of its prism's faces needs a little friction (0.008).
    features = exact(scene_object("complex"))  # type: ignore[operator]
    grasped = plan_features(features, task="manipulation")
    assert grasped.grasps
    for grasp in grasped.grasps:
        assert grasp.quality.min_friction <= PAPER.friction
        assert grasp.quality.force_closure
        assert grasp.quality.friction == PAPER.friction
    # A hand with less friction than the grasps need holds none of them.
    need = min(g.quality.min_friction for g in grasped.grasps)
    assert need > 0.0
    slippery = replace(PAPER, friction=need / 2)
    result = plan_features(features, task="manipulation", hand=slippery)
    assert not result.grasps
    rejections = [r for f in result.failures for r in f.why.rejected.values()]
    slips = [r for r in rejections if r.kind is RejectionKind.FRICTION]
    assert slips
    for slip in slips:
        assert slip.numbers["friction"] == slippery.friction
        assert float(slip.numbers["need"]) > slippery.friction
        assert f"more than the hand's {slippery.friction:.3g}" in slip.sentence


def test_force_closure_is_required_unless_the_options_say_otherwise() -> None:
    assert PlanOptions().require_force_closure
    with pytest.raises(PlanningError, match="require_force_closure"):
        PlanOptions(require_force_closure=1)  # type: ignore[arg-type]


def test_no_planned_grasp_has_digits_that_meet(exact: object) -> None:
    features = exact(cuboid((0.03, 0.026, 0.03)))  # type: ignore[operator]
    for task in ("precision", "lateral", "manipulation"):
        result = plan_features(features, task=task)
        for grasp in result.grasps:
            joints = {name: state.joints for name, state in grasp.joints.items()}
            abduction = grasp.joints["grasp"].abduction
            assert first_overlap(PAPER, np.stack(list(joints.values())), abduction) is None
            # Along the closure the planner sampled: the expanded preshape to the grasp.
            path = trajectory(
                PAPER, grasp.strategy.trajectory, joints["expanded"], abduction=abduction
            )
            driver = grasp.strategy.trajectory.driver
            lam = (joints["grasp"] - joints["expanded"])[:, driver]
            assert (
                closure_overlap(PAPER, path.start, path.rates, lam, abduction, samples=97) is None
            )


def test_fingers_held_turned_in_to_each_other_fail_as_digits_that_meet(exact: object) -> None:
    # Held at -30 deg the fingers point towards each other: opened wide across a 50 mm
    # cuboid they cross (flat, at their proximal links, 16 mm deep).
    features = exact(cuboid((0.05, 0.1, 0.04)))  # type: ignore[operator]
    options = PlanOptions(fixed_abduction=math.radians(-30.0), other_thumb_contacts=0)
    result = plan_features(features, task="precision", options=options)
    kinds = {f.kind for f in result.failures} | {
        r.kind for f in result.failures for r in f.why.rejected.values()
    }
    assert kinds & {FailureKind.DIGITS_MEET, RejectionKind.DIGITS_MEET}
    for failure in result.failures:
        reasons = [failure.why] if failure.kind is FailureKind.DIGITS_MEET else []
        reasons += [r for r in failure.why.rejected.values() if r.kind is RejectionKind.DIGITS_MEET]
        for why in reasons:
            assert float(why.numbers["overlap"]) > TOUCH
            assert why.numbers["first"] != why.numbers["second"]
            assert "overlap by" in why.sentence


def test_features_that_all_face_up_say_that_none_faces_sideways() -> None:
    top = _plane(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.04))
    tilted = _plane(
        1, (0.0, math.sin(math.radians(20.0)), math.cos(math.radians(20.0))), (0.05, 0.0, 0.04)
    )
    result = plan_features([top, tilted], task="precision")
    assert not result.grasps
    assert not result.failures
    assert result.no_sets is not None
    assert result.no_sets.kind is NoSetKind.NONE_SIDEWAYS
    # The tilted plane's normals are 70 deg out of the horizontal, the nearest there are.
    assert float(result.no_sets.numbers["least_tilt"]) == pytest.approx(math.radians(70.0))
    assert result.no_sets.numbers["features"] == 2
    assert result.reason == result.no_sets.sentence
    assert "none of the 2 features faces sideways" in result.reason
    assert "no nearer the horizontal than 70 deg" in result.reason


def test_one_sideways_plane_does_not_oppose_itself() -> None:
    top = _plane(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.04))
    side = _plane(3, (1.0, 0.0, 0.0), (0.02, 0.0, 0.02))
    result = plan_features([top, side], task="precision")
    assert result.no_sets is not None
    assert result.no_sets.kind is NoSetKind.ONE_SIDEWAYS
    assert result.no_sets.numbers["feature"] == 3


def test_sides_at_right_angles_are_not_opposed_and_say_how_far_they_are() -> None:
    east = _plane(0, (1.0, 0.0, 0.0), (0.02, 0.0, 0.02))
    north = _plane(1, (0.0, 1.0, 0.0), (0.0, 0.02, 0.02))
    northeast = _plane(2, (1.0, 1.0, 0.0), (0.015, 0.015, 0.02))
    result = plan_features([east, north, northeast], task="precision")
    assert result.no_sets is not None
    assert result.no_sets.kind is NoSetKind.NOT_OPPOSED
    numbers = result.no_sets.numbers
    assert numbers["sideways"] == 3
    assert numbers["angle"] == PlanOptions().opposition_angle
    # East and north are the nearest to opposed, 90 deg from it (northeast is 135 deg from
    # either); on the 5 degree bins, to within a bin.
    assert {numbers["first"], numbers["second"]} == {0, 1}
    assert float(numbers["least"]) == pytest.approx(math.radians(90.0), abs=math.radians(5.0))
    assert "are 90 deg from opposed" in result.reason
