"""The planner's API: inputs, bad input, tasks it does not plan, other hands, the plan file."""

import json
import math
import re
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
    read_plan_data,
    validate_plan,
    write_plan,
    write_plan_data,
)
from preshape.planning.reasons import FailureKind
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
    assert all(f.kind is FailureKind.NOT_PLANNED for f in result.failures)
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
    data = read_plan_data(path)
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
    broken["schema"] = "preshape.plan/3"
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


@pytest.fixture(scope="module")
def lateral_plan() -> dict[str, Any]:
    """The plan file content of the cuboid scene's LATERAL plan, as read back from JSON."""
    data: dict[str, Any] = json.loads(json.dumps(plan_to_dict(plan("cuboid", task="lateral"))))
    return data


def _changed(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A copy of ``data`` with the entry at ``path`` ("grasps.0.joints.expanded.thumb.1")
    set to ``value``."""
    changed = json.loads(json.dumps(data))
    *keys, last = (int(key) if key.isdigit() else key for key in path.split("."))
    target = changed
    for key in keys:
        target = target[key]
    target[last] = value
    return changed


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (lambda text: text.replace('"n_views": 2', f'"n_views": {10**400}'), "beyond ±2^63"),
        (lambda text: text.replace('"lateral"', '"latéral"').encode("latin-1"), "not UTF-8"),
        (lambda text: text.encode("utf-16"), "not UTF-8"),
        (
            lambda text: text.replace(
                '"timings": {', '"timings": {"x": ' + "[" * 10**5 + "]" * 10**5 + ", "
            ),
            "nested deeper than 64",
        ),
    ],
    ids=["huge-integer", "latin-1", "utf-16", "deep"],
)
def test_a_plan_file_that_is_not_a_readable_document_is_a_planning_error(
    tmp_path: Path,
    lateral_plan: dict[str, Any],
    content: Callable[[str], str | bytes],
    message: str,
) -> None:
    text = content(json.dumps(lateral_plan))
    path = tmp_path / "plan.json"
    if isinstance(text, str):
        path.write_text(text, encoding="utf-8")
    else:
        path.write_bytes(text)
    with pytest.raises(PlanningError, match=r"plan file '.*plan\.json'") as refused:
        read_plan(path)
    assert message in str(refused.value)


def test_a_plan_given_as_a_dict_with_a_huge_integer_is_a_planning_error(
    lateral_plan: dict[str, Any],
) -> None:
    with pytest.raises(
        PlanningError, match=r"plan\.grasps\[0\]\.aperture_plane_z: expected a finite"
    ):
        validate_plan(_changed(lateral_plan, "grasps.0.aperture_plane_z", 10**400))


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            "grasps.0.joints.expanded.thumb",
            [0.1, 0.2],
            r"joints\.expanded\.thumb: expected 3 joint values \['proximal', 'middle', 'distal'\]",
        ),
        (
            "grasps.0.joints.grasp.finger1",
            [0.1, 0.2, 0.1, 0.0],
            r"joints\.grasp\.finger1: expected 3 joint values",
        ),
        (
            "grasps.0.joints.expanded.thumb.1",
            100.0,
            r"joints\.expanded\.thumb\[1\]: expected radians in \[0, 1\.74533\], the middle "
            r"joint's limits of hand 'paper', to within 1e-06, got 100\.0",
        ),
        (
            "grasps.0.joints.preshape.finger2.0",
            -0.01,
            r"joints\.preshape\.finger2\[0\]: expected radians in \[0, 1\.91986\]",
        ),
        (
            "grasps.0.joints.grasp.thumb.2",
            0.05,
            r"joints\.grasp\.thumb\[2\]: expected 0\.\d+ = 0\.666667 \* middle \+ 0 radians, the "
            r"distal joint's coupling of hand 'paper'",
        ),
        (
            "grasps.0.joints.expanded.abduction",
            1.0,
            r"joints\.expanded\.abduction: expected radians in \[-0\.523599, 0\.785398\], the "
            r"abduction limits of hand 'paper'",
        ),
        (
            "grasps.0.contacts.0.link",
            4,
            r"contacts\[0\]\.link: expected a link of hand 'paper', 0 to 2, or 3 for the fingertip",
        ),
    ],
    ids=["short", "long", "100-rad", "below-lower", "off-coupling", "abduction", "link"],
)
def test_joints_and_contact_links_must_fit_the_hand_of_the_plan(
    lateral_plan: dict[str, Any], path: str, value: Any, message: str
) -> None:
    with pytest.raises(PlanningError, match=rf"plan file field plan\.grasps\[0\]\.{message}"):
        validate_plan(_changed(lateral_plan, path, value))


KNOWN = r": expected the id of one of plan\.features, \[0, 1, 2, 3, 4\], got"


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("grasps.0.digit_features.finger1", 7, rf"grasps\[0\]\.digit_features\.finger1{KNOWN} 7"),
        ("grasps.0.contacts.2.feature", 99, rf"grasps\[0\]\.contacts\[2\]\.feature{KNOWN} 99"),
        (
            "failures",
            [{"thumb": 0, "finger1": 12, "finger2": 1, "reason": "x", "object": None}],
            rf"failures\[0\]\.finger1{KNOWN} 12",
        ),
        ("features.3.id", 0, r"features\[3\]\.id: expected an id no other feature has, got 0"),
    ],
    ids=["digit-features", "contact", "failure", "duplicate-id"],
)
def test_feature_ids_must_name_features_of_the_plan(
    lateral_plan: dict[str, Any], path: str, value: Any, message: str
) -> None:
    with pytest.raises(PlanningError, match=rf"plan file field plan\.{message}"):
        validate_plan(_changed(lateral_plan, path, value))


@pytest.mark.parametrize(
    "path",
    [
        "wrist_error.2",
        "timings.planning",
        "features.0.area",
        "grasps.0.quality.epsilon",
        "grasps.0.quality.min_friction",
        "grasps.0.quality.friction",
        "grasps.0.leeway.clearance",
        "grasps.0.leeway.wrist_error.0",
        "grasps.0.leeway.travel",
        "grasps.0.closure.actual",
        "grasps.0.closure.digits.finger2.projected",
        "grasps.0.task_deviation",
        "input.n_points",
    ],
)
def test_quantities_that_cannot_be_negative_are_refused(
    lateral_plan: dict[str, Any], path: str
) -> None:
    field = "plan" + "".join(f"[{key}]" if key.isdigit() else f".{key}" for key in path.split("."))
    with pytest.raises(PlanningError, match=rf"plan file field {re.escape(field)}: expected a"):
        validate_plan(_changed(lateral_plan, path, -1 if path == "input.n_points" else -0.01))


def test_an_option_too_large_for_a_float_is_refused() -> None:
    with pytest.raises(PlanningError, match="option slab: expected a finite number"):
        PlanOptions(slab=10**400)


def test_reading_options_are_for_files_only() -> None:
    with pytest.raises(
        PlanningError, match=r"camera: options for reading an input file, not 'cuboid'"
    ):
        plan("cuboid", task="lateral", read_options={"camera": "cam.intr"})
    with pytest.raises(
        PlanningError, match="mask, pose: options for reading an input file, not a ScanSet"
    ):
        prepare(scan_scene("cuboid"), read_options={"pose": "p.tf", "mask": "m.png"})
