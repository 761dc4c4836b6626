"""The paper's results (Figures 4-7) from simulated two-view scans of the built-in scenes.

The planner sees only the scans: each plan comes from ``preshape.plan(scene)``, which scans the
scene's mesh with the striper's default views and segments the views. The meshes are used
here only to check the answers.
"""

import itertools
import math
from functools import cache

import numpy as np
import pytest
import trimesh

from preshape import plan
from preshape.hand import Preshape, TrajectoryKind, digit_frames, forward_kinematics
from preshape.planning import (
    FailureKind,
    Grasp,
    NoteKind,
    Plan,
    PlanOptions,
    RejectionKind,
    plan_to_dict,
    validate_plan,
)
from preshape.sensing.scenes import scene_object

TASKS = ("precision", "lateral", "manipulation")


@cache
def _plan(scene: str, task: str) -> Plan:
    return plan(scene, task=task)


def _best(scene: str, task: str) -> Grasp:
    result = _plan(scene, task)
    assert result, result.reason
    assert result.best is not None
    return result.best


@pytest.mark.parametrize(
    ("task", "strategy"),
    [
        ("precision", "Precision-Proximal"),
        ("lateral", "Lateral-Distal"),
        ("manipulation", "Manipulation-Proximal"),
    ],
)
def test_cuboid_strategies_are_the_papers(task: str, strategy: str) -> None:
    assert _best("cuboid", task).strategy.name == strategy


def test_cuboid_lateral_records_why_proximal_lost() -> None:
    grasp = _best("cuboid", "lateral")
    proximal, distal = grasp.trajectories["proximal"], grasp.trajectories["distal"]
    assert distal.kind is NoteKind.CHOSEN
    assert proximal.kind is NoteKind.REJECTED
    assert proximal.chosen == (TrajectoryKind.DISTAL, distal.closure)
    assert proximal.closure < distal.closure
    assert proximal.rejection is not None
    assert proximal.rejection.kind is RejectionKind.NO_OPENING
    assert proximal.rejection.numbers["joint"] == "proximal"
    # Opened as far as the joint goes, it leaves less than the wrist error needs.
    numbers = proximal.rejection.numbers
    assert numbers["clearance"] < numbers["need"]


def test_small_cuboid_needs_abduction_for_both_fingers_on_one_face() -> None:
    grasp = _best("small-cuboid", "manipulation")
    assert grasp.strategy.name == "Manipulation-Proximal"
    assert grasp.grasping_set.finger1 == grasp.grasping_set.finger2
    assert grasp.grasping_set.thumb != grasp.grasping_set.finger1
    assert grasp.joints["preshape"].abduction > math.radians(10.0)
    held = plan("small-cuboid", task="manipulation", options=PlanOptions(fixed_abduction=0.0))
    assert not held
    assert held.failures
    assert all(f.kind is FailureKind.NO_APERTURE_HELD for f in held.failures)
    assert all(f.why.numbers["abduction"] == 0.0 for f in held.failures)


def test_sphere_is_grasped_laterally_about_its_centre_with_normal_contacts() -> None:
    grasp = _best("sphere", "lateral")
    assert grasp.strategy.preshape is Preshape.LATERAL
    assert grasp.grasping_set.ids == (0, 0, 0)
    assert abs(grasp.aperture_plane_z - 0.03) <= 0.002
    T = grasp.wrist_pose
    _, u = digit_frames(scene_hand(grasp), grasp.joints["grasp"].abduction)
    roles = scene_hand(grasp).role_indices
    for contact in grasp.contacts:
        # A digit closes inwards, along -u in the palm plane.
        closing = T[:3, :3] @ -u[roles[contact.digit]]
        angle = math.degrees(math.acos(np.clip(-contact.normal @ closing, -1.0, 1.0)))
        assert angle <= 5.0, (contact.digit, angle)


def scene_hand(grasp: Grasp) -> object:
    return _plan("sphere", "lateral").hand


def test_complex_object_fingers_on_different_features_and_distal_misses() -> None:
    grasp = _best("complex", "manipulation")
    assert grasp.strategy.name == "Manipulation-Proximal"
    s = grasp.grasping_set
    assert len({s.thumb, s.finger1, s.finger2}) == 3
    distal = grasp.trajectories["distal"]
    assert distal.kind is NoteKind.REJECTED
    assert distal.rejection is not None
    assert distal.rejection.kind is RejectionKind.ERRED_MISS
    assert math.isfinite(grasp.quality.min_friction)
    assert grasp.quality.min_friction >= 0.0


@pytest.mark.parametrize("scene", ["cuboid", "small-cuboid", "sphere", "complex"])
@pytest.mark.parametrize("task", TASKS)
def test_grasps_touch_the_true_surface_with_the_planned_joints(scene: str, task: str) -> None:
    result = _plan(scene, task)
    mesh = scene_object(scene).mesh
    hand = result.hand
    roles = hand.role_indices
    for grasp in result.grasps:
        points = np.array([c.point for c in grasp.contacts])
        _, distance, _ = trimesh.proximity.closest_point(mesh, points)
        assert np.all(distance <= 1.5e-3), distance
        joints = forward_kinematics(
            hand, grasp.joints["grasp"].joints, grasp.joints["grasp"].abduction
        )
        world = joints @ grasp.wrist_pose[:3, :3].T + grasp.wrist_pose[:3, 3]
        radius = hand.link_radii[0, 0]
        for contact in grasp.contacts:
            chain = world[roles[contact.digit]]
            gaps = [
                _segment_distance(contact.point, a, b) - radius
                for a, b in itertools.pairwise(chain)
            ]
            assert abs(min(gaps)) <= 1e-3, (contact.digit, gaps)


@pytest.mark.parametrize("scene", ["cuboid", "small-cuboid", "sphere", "complex"])
def test_expanded_preshape_penetrates_neither_object_nor_ground(scene: str) -> None:
    mesh = scene_object(scene).mesh
    for task in TASKS:
        result = _plan(scene, task)
        hand = result.hand
        for grasp in result.grasps:
            state = grasp.joints["expanded"]
            chain = forward_kinematics(hand, state.joints, state.abduction)
            world = chain @ grasp.wrist_pose[:3, :3].T + grasp.wrist_pose[:3, 3]
            # Points along every link's axis: clear of the mesh and the ground by its radius.
            s = np.linspace(0.0, 1.0, 12)[:, None]
            axis = (world[:, :-1, None, :] * (1 - s) + world[:, 1:, None, :] * s).reshape(-1, 3)
            radius = float(hand.link_radii.max())
            assert np.all(axis[:, 2] >= radius - 1e-6)
            _, distance, _ = trimesh.proximity.closest_point(mesh, axis)
            inside = mesh.contains(axis)
            assert not inside.any()
            assert np.all(distance >= radius - 1e-3), distance.min()


@pytest.mark.parametrize("scene", ["cuboid", "small-cuboid", "sphere", "complex"])
def test_expanded_preshape_clears_the_object_at_every_corner_of_the_wrist_error_box(
    scene: str,
) -> None:
    # The simulator fails a trial whose links start more than 1 mm inside the object.
    mesh = scene_object(scene).mesh
    corners = np.array(list(itertools.product((-0.01, 0.01), repeat=3)))
    for task in TASKS:
        result = _plan(scene, task)
        hand = result.hand
        radius = float(hand.link_radii.max())
        for grasp in result.grasps:
            state = grasp.joints["expanded"]
            chain = forward_kinematics(hand, state.joints, state.abduction).reshape(-1, 3)
            # Corners are offsets of the palm in its own frame, as the planner's box is.
            palm = chain[None] + corners[:, None, :]
            world = palm.reshape(-1, 3) @ grasp.wrist_pose[:3, :3].T + grasp.wrist_pose[:3, 3]
            _, distance, _ = trimesh.proximity.closest_point(mesh, world)
            assert not mesh.contains(world).any()
            assert np.all(distance >= radius - 1e-3), (task, grasp.strategy, distance.min())


@pytest.mark.parametrize("scene", ["cuboid", "sphere"])
def test_plan_files_validate_and_record_the_scanned_pose(scene: str) -> None:
    result = _plan(scene, "lateral")
    data = validate_plan(plan_to_dict(result))
    assert data["schema"] == "preshape.plan/2"
    assert data["input"]["kind"] == "scene"
    np.testing.assert_allclose(data["input"]["T_world_object"], np.eye(4), atol=1e-9)
    assert data["grasps"][0]["trajectory"] in [k.value for k in TrajectoryKind]
    assert set(data["timings"]) == {"sensing", "segmentation", "planning", "total"}


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip((p - a) @ ab / max(float(ab @ ab), 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))
