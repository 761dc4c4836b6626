"""The planner's API: inputs, bad input, tasks it does not plan, other hands, the plan file."""

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import plyfile
import pytest
import trimesh

from preshape import plan
from preshape.errors import OutOfReachError, PlanningError, PreshapeError, TooWideError
from preshape.hand import load_hand
from preshape.planning import (
    PlanOptions,
    hand_span,
    plan_features,
    plan_to_dict,
    prepare,
    read_plan,
    validate_plan,
    write_plan,
    write_plan_data,
)
from preshape.planning.planner import HOOK_REASON
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import cuboid
from preshape.sensing.scan import PointCloud
from preshape.sensing.scanfile import write_scanset
from preshape.sensing.scenes import scan_scene, scene_names, scene_object

Exact = Callable[..., list[Any]]


def test_scene_names_are_the_papers_four() -> None:
    assert scene_names() == ("cuboid", "small-cuboid", "sphere", "complex")
    for name in scene_names():
        assert scene_object(name).mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_unknown_task_is_refused_naming_the_accepted_ones(exact: Exact) -> None:
    with pytest.raises(PlanningError, match=r"task 'grip'.*precision, lateral, manipulation, hook"):
        plan_features(exact(cuboid((0.04, 0.06, 0.04))), task="grip")


def test_an_object_wider_than_the_hand_spans_is_refused(exact: Exact) -> None:
    span = hand_span(load_hand("paper"))
    assert 0.1 < span < 0.25
    wide = exact(cuboid((span + 0.03, span + 0.03, 0.03)))
    with pytest.raises(TooWideError, match="wider than") as refused:
        plan_features(wide, task="precision")
    assert isinstance(refused.value, OutOfReachError)


def _without_timings(data: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in data.items() if key != "timings"}


def test_an_input_prepared_once_plans_every_task_as_planning_it_afresh_does() -> None:
    scans = scan_scene("cuboid")
    prepared = prepare(scans)
    assert prepared.segmentation > 0.0
    assert prepared.plan_input.kind == "scanset"
    for task in ("precision", "lateral"):
        once = plan(prepared, task=task)
        assert once.timings["segmentation"] == prepared.segmentation
        afresh = plan(scans, task=task)
        assert once.grasps
        assert _without_timings(plan_to_dict(once)) == _without_timings(plan_to_dict(afresh))


def test_a_prepared_input_is_planned_only_with_the_voxel_it_was_fused_with() -> None:
    prepared = prepare("sphere", options=PlanOptions(voxel=0.002))
    assert prepared.voxel == 0.002
    assert prepared.seconds >= prepared.sensing + prepared.segmentation
    with pytest.raises(PlanningError, match="2 mm voxel"):
        plan(prepared, task="lateral")
    assert plan(prepared, task="lateral", options=PlanOptions(voxel=0.002)).grasps


def test_a_source_of_another_kind_is_refused() -> None:
    with pytest.raises(PlanningError, match="prepared input"):
        plan(42, task="precision")  # type: ignore[arg-type]
    with pytest.raises(PlanningError, match="got int"):
        prepare(42)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [-0.01, math.nan, [0.01, 0.01], "ten"])
def test_bad_wrist_errors_are_refused(exact: Exact, bad: object) -> None:
    with pytest.raises(PlanningError, match="wrist_error"):
        plan_features(exact(cuboid((0.04, 0.06, 0.04))), task="lateral", wrist_error=bad)


def test_hook_is_reported_as_not_planned_for_every_set(exact: Exact) -> None:
    result = plan_features(exact(cuboid((0.04, 0.06, 0.04))), task="hook")
    assert not result
    assert result.failures
    assert all(f.reason == HOOK_REASON for f in result.failures)
    assert "HOOK" in result.reason


def test_a_larger_wrist_error_needs_a_wider_expansion(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    small = plan_features(features, task="manipulation", wrist_error=0.004)
    large = plan_features(features, task="manipulation", wrist_error=0.01)
    assert small.best is not None
    assert large.best is not None
    assert small.best.leeway.clearance >= 0.004 - 1e-4
    assert large.best.leeway.clearance >= 0.01 - 1e-4
    assert large.best.closure.actual_total > small.best.closure.actual_total


@pytest.mark.parametrize("hand", ["barrett", "robotiq3f"])
@pytest.mark.parametrize("task", ["precision", "lateral", "manipulation"])
def test_other_hands_plan_the_cuboid(hand: str, task: str) -> None:
    result = plan("cuboid", task=task, hand=hand)
    assert result, result.reason
    assert result.hand.name == hand
    assert result.best is not None
    assert result.best.strategy.preshape.value == task
    assert result.best.joints["grasp"].joints.shape == (3, result.hand.n_joints)
    points = np.array([c.point for c in result.best.contacts])
    _, distance, _ = trimesh.proximity.closest_point(scene_object("cuboid").mesh, points)
    assert np.all(distance <= 1.5e-3)


@pytest.mark.parametrize("hand", ["barrett", "robotiq3f"])
def test_other_hands_say_why_the_small_cuboid_is_out_of_reach(hand: str) -> None:
    result = plan("small-cuboid", task="manipulation", hand=hand)
    assert not result
    assert result.failures
    assert all(len(f.reason) > 20 for f in result.failures)


def test_scan_files_and_meshes_plan_like_the_scene(tmp_path: Path) -> None:
    scans = scan_scene("sphere")
    path = tmp_path / "sphere.npz"
    write_scanset(path, scans)
    from_file = plan(path, task="lateral")
    assert from_file.input.kind == "scan"
    mesh_path = tmp_path / "sphere.stl"
    scene_object("sphere").mesh.export(mesh_path)
    from_mesh = plan(mesh_path, task="lateral")
    assert from_mesh.input.kind == "mesh"
    assert from_mesh.input.T_world_object is not None
    for result in (from_file, from_mesh):
        assert result.best is not None
        assert result.best.strategy.preshape.value == "lateral"
        assert abs(result.best.aperture_plane_z - 0.03) <= 0.002


def test_a_mesh_not_on_the_ground_records_the_pose_it_was_scanned_in(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.03))
    box.apply_translation((0.1, 0.0, 0.2))
    path = tmp_path / "box.stl"
    box.export(path)
    result = plan(path, task="precision")
    T = result.input.T_world_object
    assert T is not None
    moved = box.copy()
    moved.apply_transform(T)
    assert moved.bounds[0, 2] == pytest.approx(0.0, abs=1e-6)
    data = plan_to_dict(result)
    np.testing.assert_allclose(data["input"]["T_world_object"], T)


def test_missing_paths_are_refused(tmp_path: Path) -> None:
    with pytest.raises(PlanningError, match="no such file"):
        plan(tmp_path / "nothing.stl", task="precision")


def _write_ply(path: Path, cloud: PointCloud) -> None:
    """``cloud``'s points and normals as a binary PLY (no view ids: PLY has no field for them)."""
    columns = ("x", "y", "z", "nx", "ny", "nz")
    vertex = np.zeros(len(cloud), dtype=[(c, "f8") for c in columns])
    for i, c in enumerate(columns):
        vertex[c] = np.concatenate([cloud.points, cloud.normals], axis=1)[:, i]
    plyfile.PlyData([plyfile.PlyElement.describe(vertex, "vertex")]).write(str(path))


def test_point_clouds_plan_through_segmentation(tmp_path: Path) -> None:
    fused = fuse(scan_scene("sphere"))
    path = tmp_path / "sphere.ply"
    _write_ply(path, fused)
    unorganised = PointCloud(points=fused.points, normals=fused.normals, view_ids=fused.view_ids)
    mesh = scene_object("sphere").mesh
    # Read from PLY, the cloud is one view: the sphere's feature is the part seen from above,
    # and the plane is chosen on that part; from both views it passes near the centre.
    for source, views, off_centre in ((path, 1, 0.01), (unorganised, 2, 0.002)):
        result = plan(source, task="lateral")
        assert result.input.kind == "cloud"
        assert result.input.n_views == views
        assert result.input.T_world_object is None
        # The table's points are no obstacles: only the sphere's are kept.
        assert result.input.n_points == int(np.sum(fused.points[:, 2] > 1e-3))
        assert result.best is not None
        assert result.best.strategy.preshape.value == "lateral"
        assert abs(result.best.aperture_plane_z - 0.03) <= off_centre
        points = np.array([c.point for c in result.best.contacts])
        _, distance, _ = trimesh.proximity.closest_point(mesh, points)
        assert np.all(distance <= 1.5e-3), distance
        assert validate_plan(plan_to_dict(result))["input"]["kind"] == "cloud"


def test_a_cloud_too_small_to_segment_is_refused(tmp_path: Path) -> None:
    cloud = tmp_path / "c.ply"
    cloud.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n0.01 0 0\n0 0.01 0\n"
    )
    with pytest.raises(PreshapeError, match="at least 10 points, got 3"):
        plan(cloud, task="precision")


def test_plan_file_round_trip_and_schema_errors_name_the_field(tmp_path: Path) -> None:
    result = plan("cuboid", task="lateral")
    path = tmp_path / "plan.json"
    write_plan(path, result)
    data = read_plan(path)
    assert data == json.loads(json.dumps(plan_to_dict(result)))
    grasp = data["grasps"][0]
    assert grasp["strategy"] == "Lateral-Distal"
    for key in ("position", "quaternion_wxyz", "matrix"):
        assert key in grasp["wrist_pose"]
    assert set(grasp["joints"]) == {"preshape", "expanded", "grasp"}
    assert data["failures"] or len(data["grasps"]) >= 1

    broken = json.loads(json.dumps(data))
    broken["grasps"][0]["wrist_pose"]["quaternion_wxyz"] = [1.0, 0.0, 0.0]
    with pytest.raises(PlanningError, match=r"grasps\[0\]\.wrist_pose\.quaternion_wxyz"):
        validate_plan(broken)
    broken = json.loads(json.dumps(data))
    broken["grasps"][0]["wrist_pose"]["quaternion_wxyz"] = [0.0, 1.0, 0.0, 0.0]
    with pytest.raises(PlanningError, match="disagree with matrix"):
        validate_plan(broken)
    broken = json.loads(json.dumps(data))
    del broken["grasps"][0]["contacts"][1]["normal"]
    with pytest.raises(PlanningError, match=r"contacts\[1\]\.normal: missing"):
        validate_plan(broken)
    broken = json.loads(json.dumps(data))
    broken["schema"] = "preshape.plan/2"
    with pytest.raises(PlanningError, match=r"plan\.schema"):
        validate_plan(broken)
    # A bad plan file is not written either.
    with pytest.raises(PlanningError, match=r"plan\.schema"):
        write_plan_data(tmp_path / "broken.json", broken)
    assert not (tmp_path / "broken.json").exists()
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(PlanningError, match="not valid JSON"):
        read_plan(tmp_path / "bad.json")


def test_fixed_abduction_is_used_as_given(exact: Exact) -> None:
    features = exact(cuboid((0.04, 0.06, 0.04)))
    result = plan_features(features, task="precision", options=PlanOptions(fixed_abduction=0.2))
    for grasp in result.grasps:
        assert grasp.joints["preshape"].abduction == pytest.approx(0.2)
