""".intr files, CameraInfo YAMLs, .tf and JSON poses and masks: depth images read with the
camera, pose and mask files real cameras' tools write, back-projected by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from preshape.sensing.camera import read_camera, read_pose
from preshape.sensing.fusion import fuse
from preshape.sensing.readers import read_input


def expected_world(row: int, col: int, depth: float = 0.5) -> np.ndarray:
    """Pixel (row, col) at ``depth`` through fx = fy = 100, (cx, cy) = (3.5, 2.5), then the
    fixtures' pose: x = 0.1 + x_c, y = -y_c, z = 0.8 - z_c."""
    x_c, y_c = (col - 3.5) / 100 * depth, (row - 2.5) / 100 * depth
    return np.array([0.1 + x_c, -y_c, 0.8 - depth])


@pytest.mark.parametrize("camera", ["intr", "yaml"])
def test_a_depth_image_with_an_intr_or_camera_info_and_a_tf(
    camera_files: dict[str, Path], camera: str, t_world_camera: np.ndarray
) -> None:
    scans = read_input(camera_files["depth"], camera=camera_files[camera], pose=camera_files["tf"])
    (view,) = scans.views
    np.testing.assert_allclose(view.T_world_sensor, t_world_camera, atol=1e-12)
    assert view.depth.shape == (6, 8)  # the (H, W, 1) file
    assert np.isnan(view.depth[0, 0])
    points = view.points_world()
    np.testing.assert_allclose(points[1, 5], expected_world(1, 5), atol=1e-9)
    np.testing.assert_allclose(points[5, 0], [0.1 - 0.0175, -0.0125, 0.3], atol=1e-9)
    assert len(fuse(scans)) == 6 * 8 - 1


def test_without_a_pose_the_camera_frame_is_the_world(camera_files: dict[str, Path]) -> None:
    (view,) = read_input(camera_files["depth"], camera=camera_files["intr"]).views
    np.testing.assert_array_equal(view.T_world_sensor, np.eye(4))
    np.testing.assert_allclose(view.points_world()[1, 5], [0.0075, -0.0075, 0.5], atol=1e-9)


def test_the_mask_keeps_its_non_zero_pixels(camera_files: dict[str, Path]) -> None:
    (view,) = read_input(
        camera_files["depth"], camera=camera_files["intr"], mask=camera_files["mask"]
    ).views
    assert not view.valid[:, :2].any()
    assert view.valid[:, 2:].all()


def test_a_pose_file_overrides_the_camera_json_pose(
    camera_files: dict[str, Path], tmp_path: Path, t_world_camera: np.ndarray
) -> None:
    camera = tmp_path / "cam.json"
    camera.write_text(
        json.dumps(
            {"fx": 100.0, "fy": 100.0, "cx": 3.5, "cy": 2.5, "T_world_camera": np.eye(4).tolist()}
        )
    )
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"T_world_sensor": t_world_camera.tolist()}))
    (own,) = read_input(camera_files["depth"], camera=camera).views
    (posed,) = read_input(camera_files["depth"], camera=camera, pose=pose).views
    np.testing.assert_array_equal(own.T_world_sensor, np.eye(4))
    np.testing.assert_allclose(posed.points_world()[1, 5], expected_world(1, 5), atol=1e-9)


def test_the_readers_agree_on_one_camera(camera_files: dict[str, Path], tmp_path: Path) -> None:
    message = tmp_path / "message.yml"
    message.write_text("width: 8\nheight: 6\nK: [100, 0, 3.5, 0, 100, 2.5, 0, 0, 1]\nD: []\n")
    cameras = [read_camera(camera_files[k]) for k in ("intr", "yaml")] + [read_camera(message)]
    for camera in cameras:
        assert (camera.intrinsics.fx, camera.intrinsics.cy) == (100.0, 2.5)
        assert camera.size == (8, 6)
        assert camera.T_world_sensor is None


def test_poses_as_a_bare_matrix_and_a_tf_rounded_to_six_decimals(tmp_path: Path) -> None:
    angle = 0.3
    R = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in R)
    tf = tmp_path / "p.tf"
    tf.write_text(f"a\nb\n0.5 -0.25 1\n{rows}\n")
    T = read_pose(tf)
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-6)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(T[:3, 3], [0.5, -0.25, 1.0])
    bare = tmp_path / "p.json"
    bare.write_text(json.dumps(T.tolist()))
    np.testing.assert_allclose(read_pose(bare), T, atol=1e-12)


REAL = Path(__file__).parents[3] / "shared" / "real" / "gqcnn"


@pytest.mark.skipif(not REAL.is_dir(), reason="the real sensor data is not on this machine")
@pytest.mark.parametrize(
    ("camera", "pose"), [("primesense", "primesense"), ("phoxi", "phoxi_to_world")]
)
def test_the_real_cameras_calibrations_and_masks_are_read(camera: str, pose: str) -> None:
    calib = REAL / "calib" / camera
    (view,) = read_input(
        REAL / "clutter" / camera / "depth_0.npy",
        camera=calib / f"{camera}.intr",
        pose=calib / f"{pose}.tf",
        mask=REAL / "clutter" / camera / "segmask_0.png",
    ).views
    assert view.valid.sum() > 1000
    # The optical axis points down at the table.
    assert view.T_world_sensor[2, 2] < -0.9
