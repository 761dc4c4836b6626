"""Malformed camera, pose, mask, range-grid, .conf and scene files: each is refused with a
SensingError naming the file and the field, and on the command line with one line, exit 2."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from preshape.cli.main import main
from preshape.errors import SensingError
from preshape.sensing.readers import read_input

INTR = {"_fx": 100.0, "_fy": 100.0, "_cx": 3.5, "_cy": 2.5, "_width": 8, "_height": 6}
K = "[100, 0, 3.5, 0, 100, 2.5, 0, 0, 1]"


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("c.intr", json.dumps({**INTR, "_fx": None}), "'fx' must be a finite number"),
        ("c.intr", json.dumps({k: v for k, v in INTR.items() if k != "_cy"}), "lacks _cy"),
        ("c.intr", json.dumps({**INTR, "_skew": 0.5}), "'_skew' (skew) is 0.5; accepted: 0"),
        ("c.intr", json.dumps({**INTR, "_width": 9}), "camera's image is 9 x 6 pixels"),
        ("c.intr", json.dumps({**INTR, "_height": 6.5}), "'_height' must be a whole number"),
        ("c.intr", json.dumps({**INTR, "_fy": 0.0}), "fy must be a number of pixels in [1"),
        ("c.intr", "[1, 2]", "must hold a JSON object"),
        (
            "c.yaml",
            f"K: {K}\nD: [0.1, 0, 0, 0, 0]\n",
            "distortion ('plumb_bob') [0.1, 0.0, 0.0, 0.0, 0.0] is not",
        ),
        ("c.yaml", "K: [100, 0, 3.5]\n", "'K' must be a list of 9 numbers"),
        ("c.yaml", "K: [100, 0.2, 3.5, 0, 100, 2.5, 0, 0, 1]\n", "'K[0][1]' (skew) is 0.2"),
        ("c.yaml", "K: [100, 0, 3.5, 0, 100, 2.5, 0, 0, 2]\n", "rows 2 and 3 must be"),
        ("c.yaml", "camera_matrix: {rows: 2, cols: 3, data: [1, 2, 3]}\n", "rows x cols (2 x 3)"),
        ("c.yaml", f"K: {K}\nwidth: 8\nheight: 7\n", "camera's image is 8 x 7 pixels"),
        ("c.yaml", "width: 8\n", "lacks the camera matrix"),
        ("c.yaml", "a: &x [1, 2]\nb: *x\n", "YAML aliases are not read"),
        ("c.yaml", "K: [100, 0, 3.5\n", "not readable YAML"),
        ("c.yaml", "K: [.nan, 0, 3.5, 0, 100, 2.5, 0, 0, 1]\n", "the number at /K/0 is nan"),
        ("c.yaml", "- 1\n", "must hold a mapping"),
        ("c.yml", f"K: {K}\nk: 'x'\nD: ['a']\n", "'D[0]' must be a finite number"),
        ("c.txt", "{}", "unknown camera file extension '.txt'"),
    ],
)
def test_bad_camera_files_are_refused(
    camera_files: dict[str, Path], name: str, text: str, message: str
) -> None:
    refused(camera_files, {"camera": name}, text, message)


def refused(files: dict[str, Path], option: dict[str, str], text: str, message: str) -> None:
    """Reading the fixtures' depth image with the file ``option`` names, holding ``text``,
    raises a SensingError that matches ``message`` and names that file."""
    ((key, name),) = option.items()
    path = files["depth"].parent / name
    path.write_text(text)
    with pytest.raises(SensingError, match=re.escape(message)) as error:
        read_input(files["depth"], **{"camera": files["intr"], key: path})
    assert str(path) in str(error.value)


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("p.tf", "a\nb\n0 0 0\n1 0 0\n0 1 0\n", "a .tf file has 6 lines"),
        ("p.tf", "a\nb\n0 0 x\n1 0 0\n0 1 0\n0 0 1\n", "line 3 (translation) must be 3 finite"),
        ("p.tf", "a\nb\n0 0 0\n1 0 0\n0 1 0\n0 0 1 0\n", "line 6 (row 3) must be 3 finite"),
        ("p.tf", "a\nb\n0 0 0\n1 0 0\n0 1 0\n0 0 -1\n", "not a mirror"),
        ("p.tf", "a\nb\n0 0 nan\n1 0 0\n0 1 0\n0 0 1\n", "line 3 (translation)"),
        ("p.tf", "a\nb\n0 0 0\n2 0 0\n0 1 0\n0 0 1\n", "rigid transform"),
        ("p.json", json.dumps(np.eye(3).tolist()), "must be a 4x4 array"),
        ("p.json", json.dumps({"pose": np.eye(4).tolist()}), '{"T_world_sensor": 4x4}'),
        (
            "p.json",
            json.dumps({"T_world_sensor": [[1, 0, 0, "a"]] * 4}),
            "'[0][3]' must be a finite",
        ),
        ("p.yaml", "", "unknown pose file extension '.yaml'"),
    ],
)
def test_bad_pose_files_are_refused(
    camera_files: dict[str, Path], name: str, text: str, message: str
) -> None:
    refused(camera_files, {"pose": name}, text, message)


@pytest.mark.parametrize(
    ("shape", "name", "message"),
    [
        ((6, 9), "m.png", "the mask is 9 x 6 pixels, the depth image 8 x 6"),
        ((6, 8), "m.jpg", "a mask is accepted as a .png"),
        ((6, 8), "m.png", "the mask keeps no valid pixel"),
    ],
)
def test_bad_masks_are_refused(
    camera_files: dict[str, Path], shape: tuple[int, int], name: str, message: str
) -> None:
    mask = camera_files["depth"].parent / name
    Image.fromarray(np.zeros(shape, dtype=np.uint8)).save(mask, format="PNG")
    with pytest.raises(SensingError, match=re.escape(message)):
        read_input(camera_files["depth"], camera=camera_files["intr"], mask=mask)


def grid_text(header: str, body: str) -> str:
    return f"ply\nformat ascii 1.0\n{header}end_header\n{body}"


GRID_HEADER = (
    "obj_info num_cols 2\nobj_info num_rows 2\nelement vertex 3\nproperty float x\n"
    "property float y\nproperty float z\nelement range_grid 4\n"
    "property list uchar int vertex_indices\n"
)
VERTICES = "0 0 0\n0.001 0 0\n0 0.001 0\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (grid_text(GRID_HEADER, VERTICES + "1 0\n1 1\n1 2\n2 0 1\n"), "a range_grid cell lists 2"),
        (grid_text(GRID_HEADER, VERTICES + "1 0\n1 1\n1 7\n0\n"), "range_grid names vertex 7"),
        (grid_text(GRID_HEADER, VERTICES + "1 0\n1 1\n2 2\n0\n"), "range_grid row 2 (data line 6)"),
        (grid_text(GRID_HEADER, VERTICES + "1 0\n1 1\n1 x\n0\n"), "'range_grid' rows are not"),
        (
            grid_text(GRID_HEADER, "0 0\n0.001 0 0\n0 0.001 0\n1 0\n1 1\n1 2\n0\n"),
            "'vertex' row 0 holds 2 values",
        ),
        (
            grid_text(
                GRID_HEADER.replace("num_rows 2", "num_rows 3"), VERTICES + "1 0\n1 1\n1 2\n0\n"
            ),
            "num_rows x num_cols is 3 x 2",
        ),
        (
            grid_text(
                GRID_HEADER.replace("obj_info num_cols 2\n", ""), VERTICES + "1 0\n1 1\n1 2\n0\n"
            ),
            "needs 'obj_info num_cols N'",
        ),
        (
            grid_text(GRID_HEADER, "0 0 nan\n0.001 0 0\n0 0.001 0\n1 0\n1 1\n1 2\n0\n"),
            "a vertex is not finite",
        ),
        (grid_text(GRID_HEADER, VERTICES + "1 0\n0\n0\n0\n"), "fewer than 3 vertices"),
        (grid_text(GRID_HEADER, VERTICES + "1 0\n1 1\n0\n1 2\n"), "no square of four cells"),
    ],
)
def test_bad_range_grids_are_refused(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "g.ply"
    path.write_text(text)
    with pytest.raises(SensingError, match=re.escape(message)) as error:
        read_input(path)
    assert str(path) in str(error.value)


def test_a_point_cloud_option_is_refused_for_a_grid(grid_ply: Callable[..., Path]) -> None:
    with pytest.raises(SensingError, match="a range-grid PLY takes no option viewpoint"):
        read_input(grid_ply(), viewpoint=[0, 0, 1])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("bmesh a.ply 0 0 0 0 0 0\n", "expected 'bmesh FILE tx ty tz qx qy qz qw'"),
        ("bmesh a.ply 0 0 0 0 0 0 2\n", "is not of unit length"),
        ("bmesh ../a.ply 0 0 0 0 0 0 1\n", "expected a path inside the .conf's folder"),
        ("camera 0 0 0 0 0 0 1\n", "no 'bmesh FILE"),
        ("bmesh b.ply 0 0 0 0 0 0 1\n", "no such file"),
    ],
)
def test_bad_confs_are_refused(
    grid_ply: Callable[..., Path], tmp_path: Path, text: str, message: str
) -> None:
    grid_ply("a.ply")
    conf = tmp_path / "s.conf"
    conf.write_text(text)
    with pytest.raises(SensingError, match=re.escape(message)) as error:
        read_input(conf)
    assert str(conf.name) in str(error.value)


@pytest.mark.parametrize(
    ("scene", "message"),
    [
        ({"fx": 1}, "a JSON input must be a scene, an object with a 'views' list"),
        ({"views": []}, "'views' must be a list of 1 to"),
        ({"views": [{"file": "a.ply"}], "schema": "other/2"}, "schema 'other/2'; accepted"),
        ({"views": ["a.ply"]}, "views[0] must be an object with 'file'"),
        ({"views": [{"file": "a.ply", "colour": 1}]}, "views[0]: unknown key colour"),
        ({"views": [{"file": "../a.ply"}]}, "views[0].file: expected a path inside the scene"),
        ({"views": [{"file": 3}]}, "views[0].file: expected a path relative to the scene"),
        ({"views": [{"file": None}]}, "views[0].file: expected a path relative to the scene"),
        ({"views": [{"file": "depth.npy", "camera": None}]}, "a depth image needs 'camera'"),
        ({"views": [{"file": "depth.npy"}]}, "views[0]: a depth image needs 'camera'"),
        ({"views": [{"file": "a.ply", "mask": "mask.png"}]}, "'mask' is for a depth image"),
        ({"views": [{"file": "a.pcd"}]}, "views[0].file: a.pcd; accepted: a depth image"),
        ({"views": [{"file": "a.ply", "pose": "cam.tf", "T_world_sensor": []}]}, "not both"),
        (
            {"views": [{"file": "a.ply", "T_world_sensor": [[1]]}]},
            "views[0].T_world_sensor must be a 4x4",
        ),
        (
            {"views": [{"file": "a.ply"}], "up": [0, 0, 0]},
            "'up' must be 3 finite numbers, not all zero",
        ),
        ({"views": [{"file": "a.ply"}], "up": "z"}, "'up' must be 3 finite numbers"),
    ],
)
def test_bad_scenes_are_refused(
    camera_files: dict[str, Path],
    grid_ply: Callable[..., Path],
    scene: dict[str, object],
    message: str,
) -> None:
    grid_ply("a.ply")
    path = camera_files["depth"].parent / "scene.json"
    path.write_text(json.dumps(scene))
    with pytest.raises(SensingError, match=re.escape(message)) as error:
        read_input(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--camera", "missing.intr"], "no such file"),
        (["--camera", "cam.intr", "--pose", "cam.json"], "no such file"),
        (["--camera", "cam.intr", "--up", "1,2"], "expected three numbers X,Y,Z"),
    ],
)
@pytest.mark.parametrize("command", [["segment"], ["plan", "--task", "lateral"]])
def test_the_cli_prints_one_line_and_exits_2(
    camera_files: dict[str, Path],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    command: list[str],
    options: list[str],
    message: str,
) -> None:
    monkeypatch.chdir(camera_files["depth"].parent)
    try:
        code = main([command[0], "depth.npy", *command[1:], *options])
    except SystemExit as exit_:  # argparse's own refusals
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
