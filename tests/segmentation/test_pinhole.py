"""Segmentation of a pinhole depth image (a depth camera's organised grid)."""

import numpy as np
import pytest

from preshape.segmentation import SegmentOptions, segment
from preshape.segmentation.hoover import hoover_compare
from preshape.segmentation.view import view_data
from preshape.sensing.objects import ProceduralObject, cuboid, cylinder
from preshape.sensing.scan import Intrinsics, RangeScan
from preshape.sensing.striper import view_poses

K = Intrinsics(fx=600.0, fy=600.0, cx=79.5, cy=59.5)


def pinhole_view(obj: ProceduralObject, *, step: float, seed: int) -> RangeScan:
    """A 160 x 120 depth image of ``obj`` from 0.3 m, depths rounded to ``step`` (m), with the
    true surface labels; first hits by trimesh's ray casting."""
    T = view_poses(obj.mesh.bounds.mean(axis=0), count=1, distance=0.3)[0]
    rows, cols = np.mgrid[0:120, 0:160].astype(np.float64)
    rays_s = np.stack([(cols - K.cx) / K.fx, (rows - K.cy) / K.fy, np.ones_like(cols)], axis=-1)
    dirs = rays_s.reshape(-1, 3) @ T[:3, :3].T
    origins = np.broadcast_to(T[:3, 3], dirs.shape)
    locs, ray, tri = obj.mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
    depth = np.full(len(dirs), np.nan)
    labels = np.full(len(dirs), -1)
    depth[ray] = (locs - T[:3, 3]) @ T[:3, 2]
    labels[ray] = obj.face_labels[tri]
    rng = np.random.default_rng(seed)
    hit = np.isfinite(depth)
    depth[hit] = np.round((depth[hit] + rng.normal(0.0, step, hit.sum())) / step) * step
    return RangeScan(
        depth=depth.reshape(120, 160),
        T_world_sensor=T,
        depth_step=step,
        intrinsics=K,
        labels=labels.reshape(120, 160),
    )


@pytest.mark.parametrize(
    "obj", [cuboid((0.06, 0.04, 0.03)), cylinder(0.025, 0.06)], ids=["cuboid", "cylinder"]
)
@pytest.mark.parametrize("step", [2e-4, 1e-3], ids=["0.2mm", "1mm"])
def test_depth_camera_view_is_segmented_into_its_surfaces(
    obj: ProceduralObject, step: float
) -> None:
    # With 1 mm steps (16-bit millimetre depth) the noise is twice the 0.5 mm pixel spacing:
    # the smoothing must rise with it.
    view = pinhole_view(obj, step=step, seed=1)
    seg = segment(view)
    assert view.labels is not None
    result = hoover_compare(view.labels, seg.labels[0])
    ids, counts = np.unique(view.labels[view.labels >= 0], return_counts=True)
    correct = dict(result.correct)
    kinds = {p.id: p.kind for p in seg.patches}
    for i in ids[counts >= 300]:
        assert i in correct, result
        assert kinds[correct[i]] == obj.surfaces[i].kind
        truth = obj.surfaces[i]
        found = next(p for p in seg.patches if p.id == correct[i])
        if truth.kind == "plane":
            assert found.normal @ np.asarray(truth.params["normal"]) > np.cos(np.radians(1.0))
        else:
            assert float(found.params["radius"]) == pytest.approx(0.025, rel=0.03)
    assert result.under == ()


def test_normals_face_the_camera_far_off_its_axis() -> None:
    # A face seen 30 degrees off the optical axis, its normal 80 degrees from the axis (+z
    # of the sensor) and so with a component along it, away from the camera: the face still
    # turns to the camera, its normal 70 degrees from the reverse of the pixels' rays.
    normal = np.array([-np.sin(np.radians(80.0)), 0.0, np.cos(np.radians(80.0))])
    point = np.array([0.3 * np.tan(np.radians(30.0)), 0.0, 0.3])
    k = Intrinsics(fx=120.0, fy=120.0, cx=79.5, cy=59.5)  # 67 degrees across
    rows, cols = np.mgrid[0:120, 0:160].astype(np.float64)
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones_like(cols)], axis=-1)
    # Depth (sensor z) where each ray meets the face's plane; kept on a patch around the point.
    depth = (point @ normal) / (rays @ normal)
    hit = rays * depth[..., None]
    depth = np.where(np.linalg.norm(hit - point, axis=-1) < 0.04, depth, np.nan)
    assert np.all(np.einsum("ijk,k->ij", hit, normal)[np.isfinite(depth)] < 0)  # facing it
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 1.0]  # the sensor 1 m above the table, looking down
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    view = view_data(
        RangeScan(depth=depth, T_world_sensor=T, depth_step=1e-5, intrinsics=k),
        SegmentOptions(),
    )
    inner = view.surface
    cosines = np.einsum("ijk,ijk->ij", view.normals, view.toward)[inner]
    assert inner.sum() > 100
    assert np.all(cosines > 0.0)
    assert np.allclose(view.normals[inner], T[:3, :3] @ normal, atol=0.05)
