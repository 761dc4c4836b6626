"""``preshape plan`` end to end on a built-in scene, and its one-line errors."""

import contextlib
import io
import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from preshape.cli.main import main
from preshape.planning import Plan, read_plan, validate_plan
from preshape.planning.reasons import NoSetKind, NoSets
from preshape.viz.plan import grasp_drawing

Run = tuple[int, str, str]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> Run:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def cuboid_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Run]:
    out = tmp_path_factory.mktemp("plan")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["plan", "cuboid", "--task", "precision", "--out", str(out)])
    return out, (code, stdout.getvalue(), stderr.getvalue())


def _plan(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / "plan.json").read_text())
    return data


def test_table_and_files(cuboid_run: tuple[Path, Run]) -> None:
    out, (code, stdout, _) = cuboid_run
    assert code == 0
    data = _plan(out)
    validate_plan(data)
    assert data["schema"] == "preshape.plan/2"
    assert data["input"]["kind"] == "scene"
    lines = stdout.splitlines()
    grasps, failures = data["grasps"], data["failures"]
    assert grasps, "the cuboid has a precision grasp"
    assert lines[0] == f"PRECISION task: {len(grasps)} grasp(s), {len(failures)} failed set(s)"
    rows = [line.split() for line in lines[3 : 3 + len(grasps)]]
    for rank, (row, grasp) in enumerate(zip(rows, grasps, strict=True), start=1):
        assert row[:2] == [str(rank), grasp["strategy"]]
        assert row[2:5] == [
            str(grasp["digit_features"][r]) for r in ("thumb", "finger1", "finger2")
        ]
        assert float(row[6]) == pytest.approx(grasp["closure"]["actual"] * 1e3, abs=0.051)
    assert sum(line.startswith("  failed ") for line in lines) == len(failures)
    took = next(line for line in lines if line.startswith("  took "))
    assert took.split()[1] == f"{data['timings']['total'] * 1e3:.0f}"
    figures = sorted(out.glob("grasp-*.png"))
    assert [p.name for p in figures] == [
        f"grasp-{i}.png" for i in range(1, min(3, len(grasps)) + 1)
    ]
    assert f"wrote {out / 'plan.json'}" in lines


def test_figure_is_not_blank(cuboid_run: tuple[Path, Run]) -> None:
    out, _ = cuboid_run
    image = np.asarray(Image.open(out / "grasp-1.png").convert("RGB"), dtype=float) / 255.0
    assert image.std() > 0.05
    thumb = np.all(np.abs(image - np.array([0xB2, 0x18, 0x2B]) / 255.0) < 0.03, axis=-1)
    assert thumb.sum() > 200  # the thumb is drawn in each of the three views


def test_drawn_digits_touch_their_contacts(cuboid_run: tuple[Path, Run]) -> None:
    """The hand as drawn (placed by the wrist pose) puts each digit's surface at its contact."""
    out, _ = cuboid_run
    planned = read_plan(out / "plan.json")
    drawing = grasp_drawing(planned)
    hand = drawing.hand
    for contact in planned.grasps[0].contacts:
        digit = drawing.roles[contact.digit]
        joints = drawing.grasp[digit]
        a, b = joints[:-1], joints[1:]
        p = contact.point
        t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
        gaps = np.linalg.norm(a + t[:, None] * (b - a) - p, axis=1) - hand.link_radii[digit]
        assert abs(gaps.min()) < 1e-3, (contact.digit, gaps)


def test_json_prints_the_plan_file_only(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(
        ["plan", "sphere", "--task", "lateral", "--json", "--out", str(tmp_path)], capsys
    )
    assert code == 0
    printed = json.loads(out)  # nothing else on stdout
    validate_plan(printed)
    assert printed == _plan(tmp_path)
    assert printed["task"] == "lateral"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "no-such-scene", "--task", "precision"], "'no-such-scene': no such file"),
        (["plan", "cuboid", "--task", "precision", "--wrist-error", "-1"], "wrist"),
        (["plan", "cuboid", "--task", "precision", "--hand", "nohand"], "nohand"),
        (["plan", "sphere", "--task", "lateral", "--out", "/dev/null/plans"], "--out"),
    ],
)
def test_bad_input_is_one_line_and_exit_two(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    extra = [] if "--out" in argv else ["--out", str(tmp_path / "out")]
    code, out, err = _run([*argv, *extra], capsys)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("preshape plan: error: ")
    assert message in err
    assert not (tmp_path / "out" / "plan.json").exists()


def test_an_unwritable_plan_file_is_one_line_and_exit_two(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "plan.json"
    target.mkdir()  # a folder where the file should go
    code, out, err = _run(
        ["plan", "sphere", "--task", "lateral", "--json", "--out", str(tmp_path)], capsys
    )
    assert (code, out) == (2, "")
    assert err.strip() == (
        f"preshape plan: error: plan file {str(target)!r} cannot be written: Is a directory"
    )


@pytest.mark.parametrize("kind", ["mesh", "scan"])
def test_mesh_and_scan_files_plan_like_the_scene(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from preshape.sensing.scanfile import write_scanset
    from preshape.sensing.scenes import scan_scene, scene_object

    if kind == "mesh":
        path = tmp_path / "cuboid.stl"
        scene_object("cuboid").mesh.export(path)
    else:
        path = tmp_path / "cuboid.npz"
        write_scanset(path, scan_scene("cuboid"))
    out = tmp_path / "out"
    code, stdout, _ = _run(["plan", str(path), "--task", "precision", "--out", str(out)], capsys)
    assert code == 0
    data = _plan(out)
    validate_plan(data)
    assert data["input"]["kind"] == kind
    if kind == "mesh":  # resting on the ground already: scanned as it lies
        np.testing.assert_allclose(data["input"]["T_world_object"], np.eye(4), atol=1e-9)
    assert data["grasps"]
    assert stdout.splitlines()[0].startswith(f"PRECISION task: {len(data['grasps'])} grasp(s)")


def test_depth_image_with_its_camera_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from preshape.sensing.scenes import scene_object

    # A pinhole camera 0.3 m above the small cuboid, looking down: 1 mm pixels at the table.
    f, height, rows, cols = 300.0, 0.3, 90, 100
    T = [[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, height], [0, 0, 0, 1.0]]
    r, c = np.mgrid[0:rows, 0:cols].reshape(2, -1).astype(float)
    rays = np.stack([(c - cols / 2) / f, -(r - rows / 2) / f, -np.ones_like(c)], axis=1)
    mesh = scene_object("small-cuboid").mesh
    origins = np.tile([0.0, 0.0, height], (len(rays), 1))
    hits, ray_ids, _ = mesh.ray.intersects_location(origins, rays, multiple_hits=False)
    depth = np.full(len(rays), height)  # the table where the object is not
    depth[ray_ids] = height - hits[:, 2]
    image = np.round(depth.reshape(rows, cols) * 1e3).astype(np.uint16)
    Image.fromarray(image).save(tmp_path / "view.png")
    camera = {"fx": f, "fy": f, "cx": cols / 2, "cy": rows / 2, "T_world_camera": T}
    (tmp_path / "view.json").write_text(json.dumps(camera))
    out = tmp_path / "out"
    code, stdout, _ = _run(
        ["plan", str(tmp_path / "view.png"), "--task", "precision", "--out", str(out)], capsys
    )
    assert code == 0
    data = _plan(out)
    validate_plan(data)
    assert data["input"]["kind"] == "depth"
    assert data["input"]["n_views"] == 1
    (view,) = data["input"]["views"]
    assert view["intrinsics"] == [f, f, cols / 2, rows / 2]
    # The table is already z = 0 in the camera's pose: setting the frame on it moves nothing.
    np.testing.assert_allclose(view["T_world_sensor"], T, atol=1e-6)
    assert view["shape"] == [rows, cols]
    planned = read_plan(out / "plan.json")
    for grasp in planned.grasps:
        points = np.array([contact.point for contact in grasp.contacts])
        row, col, _ = planned.input.views[0].pixels(points).T
        assert np.all((row >= 0) & (row < rows) & (col >= 0) & (col < cols))
    assert stdout.startswith(f"PRECISION task: {len(data['grasps'])} grasp(s)")
    figure = "grasp-1.png" if data["grasps"] else "object.png"
    assert (out / figure).is_file()


def test_the_table_of_a_plan_without_sets_gives_the_reason(make_plan: Callable[..., Plan]) -> None:
    from preshape.cli.plan import plan_table

    why = NoSets(
        NoSetKind.ONE_SIDEWAYS,
        {"features": 2, "feature": 1, "points": 5, "max_tilt": 0.5, "bin": 0.5},
    )
    result = replace(make_plan("precision", []), no_sets=why)
    lines = plan_table(result).splitlines()
    assert lines == ["PRECISION task: 0 grasp(s), 0 failed set(s)", f"  {why.sentence}"]
    assert lines[1].startswith("  no candidate grasping set: of the 2 features only feature 1")
