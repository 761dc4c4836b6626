"""``preshape segment`` and ``preshape plan`` on a depth image with --camera, --pose and
--mask, and on a scene file: a box on the table seen from straight above."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from preshape.cli.main import main

W, H, F = 160, 120, 200.0


@pytest.fixture(scope="module")
def box_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 16-bit PNG (mm) from 0.5 m above the table: a 40 x 30 mm box 30 mm high at the
    centre, its camera as a CameraInfo YAML, its pose as a .tf, a mask around the box."""
    folder = tmp_path_factory.mktemp("box")
    rows, cols = np.mgrid[0:H, 0:W]
    x, y = (cols - (W - 1) / 2) / F, (rows - (H - 1) / 2) / F  # per metre of depth
    on_top = (np.abs(x * 0.47) < 0.02) & (np.abs(y * 0.47) < 0.015)
    depth = np.where(on_top, 470, 500).astype(np.uint16)
    Image.fromarray(depth).save(folder / "depth.png")
    mask = np.zeros((H, W), dtype=np.uint8)
    mask[20:100, 30:130] = 1
    Image.fromarray(mask).save(folder / "mask.png")
    (folder / "cam.yaml").write_text(
        f"image_width: {W}\nimage_height: {H}\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
        f"  data: [{F}, 0, {(W - 1) / 2}, 0, {F}, {(H - 1) / 2}, 0, 0, 1]\n"
        "distortion_model: plumb_bob\nD: [0, 0, 0, 0, 0]\n"
    )
    (folder / "cam.tf").write_text("camera\nworld\n0 0 0.5\n1 0 0\n0 -1 0\n0 0 -1\n")
    (folder / "scene.json").write_text(
        json.dumps(
            {
                "views": [
                    {
                        "file": "depth.png",
                        "camera": "cam.yaml",
                        "pose": "cam.tf",
                        "mask": "mask.png",
                    }
                ]
            }
        )
    )
    return folder


def test_segment_reads_the_camera_pose_and_mask(
    box_files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    depth, camera = str(box_files / "depth.png"), str(box_files / "cam.yaml")
    options = ["--camera", camera, "--pose", str(box_files / "cam.tf")]
    assert main(["segment", depth, *options, "--mask", str(box_files / "mask.png")]) == 0
    out = capsys.readouterr().out
    assert f"{80 * 100} points in 1 view(s) of depth image depth.png" in out
    # The box's top, 30 mm above the table, is found in the world frame.
    assert "offset 30.0" in out
    assert main(["segment", depth, *options, "--json"]) == 0
    (top,) = [f for f in json.loads(capsys.readouterr().out)["features"] if f["kind"] == "plane"]
    assert top["centroid"][2] == pytest.approx(0.03, abs=1e-3)
    assert top["normal"][2] > 0.99


def test_segment_and_plan_read_a_scene_file(
    box_files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["segment", str(box_files / "scene.json")]) == 0
    assert f"{80 * 100} points in 1 view(s) of scene scene.json" in capsys.readouterr().out
    out = box_files / "plan"
    code = main(
        ["plan", str(box_files / "depth.png"), "--task", "lateral", "--out", str(out),
         "--camera", str(box_files / "cam.yaml"), "--pose", str(box_files / "cam.tf")]
    )  # fmt: skip
    assert code == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["input"]["kind"] == "depth"
    assert plan["input"]["n_views"] == 1
    (view,) = plan["input"]["views"]
    assert view["shape"] == list(np.asarray(Image.open(box_files / "depth.png")).shape)
    assert view["intrinsics"] is not None
    assert plan["timings"]["sensing"] > 0  # the file is read by the planner, and timed
    assert any(f["kind"] == "plane" and f["normal"][2] > 0.99 for f in plan["features"])
