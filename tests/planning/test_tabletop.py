"""A tabletop scene from pinhole cameras: the world frame set on the table, the objects on it
isolated, each planned with the other as an obstacle, and the plan file naming each grasp's
object."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from preshape.errors import PlanningError, TooWideError
from preshape.planning import (
    Plan,
    PlanOptions,
    Prepared,
    plan,
    plan_from_dict,
    plan_to_dict,
    prepare,
)
from preshape.sensing.scan import Intrinsics, RangeScan, ScanSet

#: The table's height in the scene's own world, as a calibrated camera pose may put it.
TABLE_Z = 0.16
#: The boxes: (x, y) centre on the table and (lx, ly, lz) size, metres.
BOXES = (((-0.05, 0.0), (0.04, 0.05, 0.045)), ((0.06, 0.01), (0.05, 0.035, 0.06)))


def _look_at(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = position
    return T


def _view(mesh: trimesh.Trimesh, T: np.ndarray, view_id: int) -> RangeScan:
    """A 240 x 180 pinhole depth image (f = 300 px) of ``mesh`` from ``T``, 0.5 mm noise."""
    h, w, f = 180, 240, 300.0
    r, c = np.mgrid[0:h, 0:w].reshape(2, -1).astype(float)
    rays = np.stack([(c - w / 2) / f, (r - h / 2) / f, np.ones_like(c)], axis=1) @ T[:3, :3].T
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    origins = np.tile(T[:3, 3], (len(rays), 1))
    hits, ray, _ = mesh.ray.intersects_location(origins, rays, multiple_hits=False)
    depth = np.full(len(rays), np.nan)
    depth[ray] = (hits - T[:3, 3]) @ T[:3, 2]
    depth += np.random.default_rng(view_id).normal(0.0, 5e-4, depth.shape)
    return RangeScan(
        depth=depth.reshape(h, w),
        T_world_sensor=T,
        intrinsics=Intrinsics(f, f, w / 2, h / 2),
        view_id=view_id,
    )


def _scene(*, overhead: bool = False) -> ScanSet:
    """Two boxes on a table at :data:`TABLE_Z`, seen from 45 deg on either side, or by one
    camera 0.5 m straight above (``overhead``), which sees their tops only."""
    table = trimesh.creation.box((0.5, 0.4, 0.02))
    table.apply_translation((0.0, 0.0, TABLE_Z - 0.01))
    parts = [table]
    for (x, y), size in BOXES:
        box = trimesh.creation.box(size)
        box.apply_translation((x, y, TABLE_Z + size[2] / 2))
        parts.append(box)
    mesh = trimesh.util.concatenate(parts)
    target = np.array([0.0, 0.0, TABLE_Z])
    if overhead:
        poses = [_look_at(np.array([0.0, 1e-3, TABLE_Z + 0.5]), target)]
    else:
        sides = ((0.3, 0.0), (-0.3, 0.05))
        poses = [_look_at(np.array([x, y, TABLE_Z + 0.3]), target) for x, y in sides]
    return ScanSet(views=tuple(_view(mesh, T, k) for k, T in enumerate(poses)), source="boxes")


@pytest.fixture(scope="module")
def ready() -> Prepared:
    return prepare(_scene())


@pytest.fixture(scope="module")
def plans(ready: Prepared) -> dict[str, Plan]:
    return {task: plan(ready, task=task) for task in ("precision", "lateral", "manipulation")}


def test_the_world_frame_is_moved_onto_the_table(ready: Prepared) -> None:
    tabletop = ready.plan_input.tabletop
    assert tabletop is not None
    assert tabletop.shift == pytest.approx(-TABLE_Z, abs=1.5e-3)
    assert tabletop.tilt is not None
    assert tabletop.tilt < np.radians(0.5)
    assert any("table at z = 160" in w for w in tabletop.warnings)
    for record in ready.plan_input.views:  # the cameras 0.3 m above the table, as used
        assert record.T_world_sensor[2, 3] == pytest.approx(0.3, abs=1.5e-3)


def test_each_box_is_one_object_of_its_height(ready: Prepared) -> None:
    assert len(ready.objects) == 2
    heights = sorted(obj.height for obj in ready.objects)
    assert heights == pytest.approx(sorted(size[2] for _, size in BOXES), abs=3e-3)
    owned = [set(obj.features) for obj in ready.objects]
    assert not owned[0] & owned[1]
    assert owned[0] | owned[1] == {int(f.id) for f in ready.features}


def test_every_object_is_grasped_on_its_own_points(ready: Prepared, plans: dict[str, Plan]) -> None:
    boxes = {obj.id: (obj.lower, obj.upper) for obj in ready.objects}
    for task, result in plans.items():
        assert {g.object for g in result.grasps} == {0, 1}, task
        for grasp in result.grasps:
            assert grasp.quality.force_closure
            points = np.array([c.point for c in grasp.contacts])
            for obj, (lower, upper) in boxes.items():
                inside = np.all((points >= lower - 3e-3) & (points <= upper + 3e-3), axis=1)
                assert inside.all() == (obj == grasp.object), (task, grasp.object)
            assert all(c.feature in ready.objects[grasp.object].features for c in grasp.contacts)


def test_the_plan_file_names_the_objects(plans: dict[str, Plan]) -> None:
    data = json.loads(json.dumps(plan_to_dict(plans["lateral"])))
    assert [o["id"] for o in data["objects"]] == [0, 1]
    assert {g["object"] for g in data["grasps"]} == {0, 1}
    assert data["input"]["tabletop"]["shift"] == pytest.approx(-TABLE_Z, abs=1.5e-3)
    assert plan_to_dict(plan_from_dict(data)) == data
    data["grasps"][0]["object"] = 7
    with pytest.raises(Exception, match=r"grasps\[0\]\.object: expected null or the id of one"):
        plan_from_dict(data)


def test_without_the_table_set_the_table_is_the_object() -> None:
    with pytest.raises(TooWideError, match="wider than the"):
        plan(_scene(), task="lateral", options=PlanOptions(tabletop=False))


def test_the_table_says_what_of_each_object(plans: dict[str, Plan]) -> None:
    from preshape.cli.plan import plan_table

    result = plans["lateral"]
    lines = plan_table(result).splitlines()
    assert lines[1].startswith("  warning: the given pose puts the table at z = 160")
    for obj in result.objects:
        taken = sum(g.object == obj.id for g in result.grasps)
        assert any(
            line.startswith(f"  object {obj.id} (") and f"{taken} grasp(s)" in line
            for line in lines
        )
    rows = [line.split() for line in lines if line.strip()[:1].isdigit() and ":" in line.split()[1]]
    assert [row[1].split(":")[0] for row in rows] == [str(g.object) for g in result.grasps]


def test_one_view_from_above_grasps_on_the_sides_it_infers() -> None:
    """A single overhead view sees the boxes' tops only: the grasps' contacts are on the sides
    inferred under the tops' outlines, within 3 mm of the true faces, and say so."""
    ready = prepare(_scene(overhead=True))
    inferred = {int(f.id) for f in ready.features if getattr(f, "inferred", False)}
    assert inferred
    result = plan(ready, task="lateral")
    assert {g.object for g in result.grasps} == {0, 1}
    data = plan_to_dict(result)
    assert {f["id"] for f in data["features"] if f["inferred"]} == inferred
    for grasp, entry in zip(result.grasps, data["grasps"], strict=True):
        assert grasp.quality.force_closure
        assert all(c["inferred"] == (c["feature"] in inferred) for c in entry["contacts"])
        assert all(c.feature in inferred for c in grasp.contacts)
        # The box this object is: the one whose centre is nearest the contacts'.
        points = np.array([c.point for c in grasp.contacts])
        (x, y), size = min(BOXES, key=lambda b: np.hypot(*(points[:, :2].mean(axis=0) - b[0])))
        offset = np.abs(points - [x, y, size[2] / 2]) - np.array(size) / 2
        assert np.abs(offset.max(axis=1)).max() <= 3e-3  # on a face of the true box


def test_an_empty_table_is_refused_before_segmenting() -> None:
    table = trimesh.creation.box((0.5, 0.4, 0.02))
    table.apply_translation((0.0, 0.0, TABLE_Z - 0.01))
    T = _look_at(np.array([0.0, 1e-3, TABLE_Z + 0.5]), np.array([0.0, 0.0, TABLE_Z]))
    empty = ScanSet(views=(_view(table, T, 0),), source="empty table")
    with pytest.raises(PlanningError, match=r"'empty table': no object stands on the table"):
        prepare(empty)
