"""Depth images, PLY and PCD point clouds, meshes, and the reader registry by extension."""

import json
import re
from pathlib import Path

import numpy as np
import plyfile
import pytest
from PIL import Image

from preshape.errors import SensingError
from preshape.sensing.cloudfile import read_pcd, read_ply
from preshape.sensing.depthimage import read_depth_image
from preshape.sensing.fusion import fuse
from preshape.sensing.normals import estimate_normals
from preshape.sensing.objects import cuboid
from preshape.sensing.readers import read_cloud, read_input
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.sensing.scanfile import write_scanset
from preshape.sensing.striper import scan_object

T_CAMERA = [[1.0, 0, 0, 0.02], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]]
CAMERA = {"fx": 100.0, "fy": 110.0, "cx": 7.5, "cy": 5.5, "T_world_camera": T_CAMERA}


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)))


def _depth_mm() -> np.ndarray:
    rows, cols = np.mgrid[0:12, 0:16]
    depth = (700 + 2 * cols + rows).astype(np.uint16)
    depth[0, 0] = 0
    return depth


def _write_camera(path: Path, **changes: object) -> Path:
    camera = {**CAMERA, **changes}
    path.write_text(json.dumps({k: v for k, v in camera.items() if v is not None}))
    return path


def test_png_depth_in_millimetres_becomes_a_pinhole_view(tmp_path: Path) -> None:
    Image.fromarray(_depth_mm()).save(tmp_path / "d.png")
    _write_camera(tmp_path / "d.json")
    scans = read_depth_image(tmp_path / "d.png")
    (view,) = scans.views
    assert view.intrinsics is not None
    assert view.intrinsics.fy == 110.0
    assert view.depth_step == 0.001
    assert np.isnan(view.depth[0, 0])
    assert view.depth[3, 4] == pytest.approx(0.711)
    # Pixel (3, 4): camera point ((4 - 7.5) / 100 z, (3 - 5.5) / 110 z, z), then the pose.
    z = 0.711
    camera_point = np.array([(4 - 7.5) / 100 * z, (3 - 5.5) / 110 * z, z, 1.0])
    expected = (np.array(T_CAMERA) @ camera_point)[:3]
    np.testing.assert_allclose(view.points_world()[3, 4], expected, atol=1e-12)
    cloud = fuse(scans)
    assert len(cloud) == 12 * 16 - 1
    to_camera = np.array(T_CAMERA)[:3, 3] - cloud.points
    assert np.all(np.einsum("ij,ij->i", cloud.normals, to_camera) > 0)


def test_npy_depth_in_metres_with_explicit_camera(tmp_path: Path) -> None:
    depth = _depth_mm() / 1000.0
    depth[1, 1] = np.nan
    np.save(tmp_path / "d.npy", depth)
    camera = _write_camera(tmp_path / "cam.json")
    (view,) = read_depth_image(tmp_path / "d.npy", camera).views
    assert view.depth_step == 0.0
    assert np.isnan(view.depth[[0, 1], [0, 1]]).all()
    np.testing.assert_array_equal(view.depth[2:], depth[2:])


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"fx": None}, "camera file lacks fx"),
        ({"fy": -3.0}, "fy must be a number of pixels in [1"),
        ({"cx": "7"}, "'cx' must be a finite number"),
        ({"depth_scale": 0}, "'depth_scale' must be in [1e-06, 1] m per PNG unit"),
        ({"T_world_camera": np.eye(3).tolist()}, "must be a 4x4 array"),
        ({"T_world_camera": [[1, 2], [3]]}, "4x4 array of numbers"),
        ({"T_world_camera": (2 * np.eye(4)).tolist()}, "rigid transform"),
    ],
)
def test_bad_camera_files_are_rejected(
    tmp_path: Path, changes: dict[str, object], message: str
) -> None:
    Image.fromarray(_depth_mm()).save(tmp_path / "d.png")
    _write_camera(tmp_path / "d.json", **changes)
    with pytest.raises(SensingError, match=re.escape(message)):
        read_depth_image(tmp_path / "d.png")


def test_bad_depth_images_are_rejected(tmp_path: Path) -> None:
    camera = _write_camera(tmp_path / "c.json")
    cases = {
        "eight.png": lambda p: Image.fromarray(np.full((4, 4), 9, np.uint8)).save(p),
        "zeros.png": lambda p: Image.fromarray(np.zeros((4, 4), np.uint16)).save(p),
        "text.png": lambda p: p.write_text("not an image"),
        "cube.npy": lambda p: np.save(p, np.ones((2, 2, 2))),
        "nan.npy": lambda p: np.save(p, np.full((3, 3), np.nan)),
        "negative.npy": lambda p: np.save(p, -np.ones((3, 3))),
        "words.npy": lambda p: np.save(p, np.array(["a", "b"])),
    }
    messages = {
        "eight.png": "must be 16-bit greyscale",
        "zeros.png": "no valid pixel",
        "text.png": "not a readable PNG image",
        "cube.npy": "2-D (H, W)",
        "nan.npy": "no valid pixel",
        "negative.npy": "non-negative",
        "words.npy": "must be numbers",
    }
    for name, make in cases.items():
        make(tmp_path / name)
        with pytest.raises(SensingError, match=re.escape(messages[name])):
            read_depth_image(tmp_path / name, camera)
    with pytest.raises(SensingError, match=r"camera file .*: no such file"):
        read_depth_image(tmp_path / "eight.png")
    (tmp_path / "broken.json").write_text("{fx: 1")
    with pytest.raises(SensingError, match=r"camera file .* is not valid JSON"):
        read_depth_image(tmp_path / "eight.png", tmp_path / "broken.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(SensingError, match="JSON object"):
        read_depth_image(tmp_path / "eight.png", tmp_path / "list.json")


def _cloud_points(count: int = 400) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.03, 0.03, size=(count, 3))
    normals = rng.normal(size=(count, 3))
    return points, normals


def _write_ply(path: Path, points: np.ndarray, normals: np.ndarray | None, *, text: bool) -> None:
    fields = [("x", "f8"), ("y", "f8"), ("z", "f8")]
    columns = [points[:, 0], points[:, 1], points[:, 2]]
    if normals is not None:
        fields += [("nx", "f8"), ("ny", "f8"), ("nz", "f8")]
        columns += [normals[:, 0], normals[:, 1], normals[:, 2]]
    vertex = np.empty(len(points), dtype=fields)
    for (name, _), column in zip(fields, columns, strict=True):
        vertex[name] = column
    element = plyfile.PlyElement.describe(vertex, "vertex")
    plyfile.PlyData([element], text=text).write(str(path))


@pytest.mark.parametrize("text", [True, False], ids=["ascii", "binary"])
def test_ply_cloud_with_normals(tmp_path: Path, text: bool) -> None:
    points, normals = _cloud_points()
    _write_ply(tmp_path / "c.ply", points, normals, text=text)
    cloud = read_input(tmp_path / "c.ply")
    assert isinstance(cloud, PointCloud)
    np.testing.assert_allclose(cloud.points, points, atol=1e-12)
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    np.testing.assert_allclose(cloud.normals, unit, atol=1e-12)
    assert cloud.pixels is None
    np.testing.assert_array_equal(cloud.view_ids, 0)


def test_ply_without_normals_estimates_them_on_a_tilted_plane(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.04, 0.04, size=(500, 2))
    points = np.column_stack([xy, 0.02 + 0.3 * xy[:, 0]])
    points[7] = np.nan
    _write_ply(tmp_path / "p.ply", points, None, text=False)
    cloud = read_ply(tmp_path / "p.ply")
    assert len(cloud) == 499
    truth = np.array([-0.3, 0.0, 1.0]) / np.hypot(0.3, 1.0)
    assert _angle_deg(cloud.normals, np.tile(truth, (499, 1))).max() < 1e-4


def test_ply_with_faces_is_scanned_as_a_mesh(tmp_path: Path) -> None:
    cuboid((0.05, 0.04, 0.03)).mesh.export(tmp_path / "box.ply")
    scans = read_input(tmp_path / "box.ply", levels=128)
    assert isinstance(scans, ScanSet)
    assert len(scans.views) == 2
    assert scans.views[0].depth_step > 0
    np.testing.assert_array_equal(scans.T_world_object, np.eye(4))


def test_malformed_ply_files_are_rejected(tmp_path: Path) -> None:
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\ngarbage")
    with pytest.raises(SensingError, match="not a PLY file"):
        read_ply(tmp_path / "junk.ply")
    flat = np.empty(3, dtype=[("x", "f8"), ("y", "f8")])
    plyfile.PlyData([plyfile.PlyElement.describe(flat, "vertex")]).write(str(tmp_path / "xy.ply"))
    with pytest.raises(SensingError, match="PLY vertices lack z"):
        read_ply(tmp_path / "xy.ply")
    other = np.zeros(3, dtype=[("x", "f8")])
    plyfile.PlyData([plyfile.PlyElement.describe(other, "point")]).write(str(tmp_path / "pt.ply"))
    with pytest.raises(SensingError, match="no 'vertex' element"):
        read_ply(tmp_path / "pt.ply")
    _write_ply(tmp_path / "nan.ply", np.full((4, 3), np.nan), None, text=True)
    with pytest.raises(SensingError, match="no point with finite"):
        read_ply(tmp_path / "nan.ply")
    points, normals = _cloud_points(5)
    normals[2] = 0.0
    _write_ply(tmp_path / "zero.ply", points, normals, text=True)
    with pytest.raises(SensingError, match="normals must be finite and non-zero"):
        read_ply(tmp_path / "zero.ply")
    with pytest.raises(SensingError, match="no such file"):
        read_ply(tmp_path / "missing.ply")


def _write_pcd(
    path: Path,
    columns: dict[str, np.ndarray],
    *,
    encoding: str = "ascii",
    width: int | None = None,
    height: int = 1,
    viewpoint: str = "0 0 0 1 0 0 0",
    header: dict[str, str] | None = None,
) -> None:
    names = list(columns)
    n = len(next(iter(columns.values())))
    lines = {
        "VERSION": "0.7",
        "FIELDS": " ".join(names),
        "SIZE": " ".join("4" for _ in names),
        "TYPE": " ".join("F" for _ in names),
        "COUNT": " ".join("1" for _ in names),
        "WIDTH": str(width if width is not None else n),
        "HEIGHT": str(height),
        "VIEWPOINT": viewpoint,
        "POINTS": str(n),
        "DATA": encoding,
        **(header or {}),
    }
    text = "# .PCD v0.7\n" + "".join(f"{k} {v}\n" for k, v in lines.items() if v)
    table = np.column_stack([columns[name] for name in names]).astype("<f4")
    if encoding == "binary":
        body = table.tobytes()
    else:
        body = "".join(" ".join(f"{v:.9g}" for v in row) + "\n" for row in table).encode()
    path.write_bytes(text.encode() + body)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_pcd_cloud_with_normals(tmp_path: Path, encoding: str) -> None:
    points, normals = _cloud_points(50)
    columns = {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2], "intensity": points[:, 0]}
    columns |= {f"normal_{a}": normals[:, i] for i, a in enumerate("xyz")}
    _write_pcd(tmp_path / "c.pcd", columns, encoding=encoding)
    cloud = read_input(tmp_path / "c.pcd")
    assert isinstance(cloud, PointCloud)
    np.testing.assert_allclose(cloud.points, points.astype("f4"), atol=1e-12)
    unit = normals.astype("f4") / np.linalg.norm(normals.astype("f4"), axis=1, keepdims=True)
    np.testing.assert_allclose(cloud.normals, unit, atol=1e-6)


def test_organised_pcd_keeps_its_grid_and_orients_to_its_viewpoint(tmp_path: Path) -> None:
    rows, cols = np.mgrid[0:6, 0:8]
    x, y = cols.ravel() * 1e-3, rows.ravel() * 1e-3
    z = np.zeros_like(x)
    x[5] = np.nan  # row 0, column 5 has no return
    columns = {"x": x, "y": y, "z": z}
    _write_pcd(
        tmp_path / "g.pcd",
        columns,
        encoding="binary",
        width=8,
        height=6,
        viewpoint="0 0 -1 1 0 0 0",
    )
    cloud = read_pcd(tmp_path / "g.pcd")
    assert len(cloud) == 47
    assert cloud.pixels is not None
    assert [0, 5] not in cloud.pixels.tolist()
    np.testing.assert_array_equal(cloud.pixels[10], [1, 3])
    np.testing.assert_allclose(cloud.points[10], [3e-3, 1e-3, 0.0], atol=1e-9)
    # The sensor sat below the plane, so the normals face down.
    np.testing.assert_allclose(cloud.normals[:, 2], -1.0, atol=1e-9)
    _write_pcd(tmp_path / "up.pcd", columns, width=8, height=6)
    np.testing.assert_allclose(read_pcd(tmp_path / "up.pcd").normals[:, 2], 1.0, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"header": {"DATA": ""}}, "header ends before its DATA line"),
        ({"header": {"FIELDS": ""}}, "PCD header lacks FIELDS"),
        ({"encoding": "binary_compressed"}, "binary_compressed is not read; accepted: ascii"),
        ({"header": {"POINTS": "11"}}, "WIDTH x HEIGHT = 10 but POINTS = 11"),
        ({"header": {"TYPE": "F F Q"}}, "TYPE Q SIZE 4"),
        ({"header": {"SIZE": "4 4"}}, "must have equal lengths"),
        ({"header": {"WIDTH": "ten"}}, "WIDTH must be a whole number"),
        ({"header": {"FIELDS": "x y w"}}, "FIELDS lack z"),
        ({"header": {"COUNT": "1 1 2"}}, "expected 10 x 4"),
    ],
)
def test_malformed_pcd_files_are_rejected(
    tmp_path: Path, kwargs: dict[str, object], message: str
) -> None:
    v = np.linspace(0, 1, 10)
    _write_pcd(tmp_path / "bad.pcd", {"x": v, "y": v, "z": v}, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(SensingError, match=re.escape(message)):
        read_pcd(tmp_path / "bad.pcd")


def test_truncated_or_empty_pcd_is_rejected(tmp_path: Path) -> None:
    v = np.linspace(0, 1, 10)
    _write_pcd(tmp_path / "b.pcd", {"x": v, "y": v, "z": v}, encoding="binary")
    raw = (tmp_path / "b.pcd").read_bytes()
    (tmp_path / "cut.pcd").write_bytes(raw[:-5])
    with pytest.raises(SensingError, match="binary data holds"):
        read_pcd(tmp_path / "cut.pcd")
    nan = np.full(10, np.nan)
    _write_pcd(tmp_path / "nan.pcd", {"x": nan, "y": nan, "z": nan})
    with pytest.raises(SensingError, match="no point with finite"):
        read_pcd(tmp_path / "nan.pcd")
    (tmp_path / "words.pcd").write_text(
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\na b c\n"
    )
    with pytest.raises(SensingError, match="ascii data is not numbers"):
        read_pcd(tmp_path / "words.pcd")


def test_estimated_normals_point_out_of_a_box() -> None:
    rng = np.random.default_rng(9)
    u = rng.uniform(-0.02, 0.02, size=(300, 2))
    z = rng.uniform(0.002, 0.038, size=300)
    faces = [
        (np.column_stack([u[:, 0], u[:, 1], np.full(300, 0.04)]), [0, 0, 1]),
        (np.column_stack([np.full(300, 0.02), u[:, 0], z]), [1, 0, 0]),
        (np.column_stack([np.full(300, -0.02), u[:, 0], z]), [-1, 0, 0]),
        (np.column_stack([u[:, 0], np.full(300, -0.02), z]), [0, -1, 0]),
    ]
    points = np.concatenate([p for p, _ in faces])
    truth = np.concatenate([np.tile(n, (300, 1)) for _, n in faces]).astype(float)
    normals = estimate_normals(points, k=12)
    errors = _angle_deg(normals, truth)
    # Points near the box's edges mix two faces; the rest are exact.
    assert np.median(errors) < 1.0
    assert np.mean(errors > 90) < 0.02
    viewed = estimate_normals(points[:300], viewpoint=(0.0, 0.0, -1.0))
    np.testing.assert_allclose(viewed[:, 2], -1.0, atol=1e-9)


def test_read_input_dispatches_by_extension(tmp_path: Path) -> None:
    box = cuboid((0.05, 0.04, 0.03))
    write_scanset(tmp_path / "s.npz", scan_object(box))
    scans = read_input(tmp_path / "s.npz")
    assert isinstance(scans, ScanSet)
    assert scans.source == box.name
    box.mesh.export(tmp_path / "box.stl")
    meshed = read_input(tmp_path / "box.stl", views=None, noise=1.0)
    assert isinstance(meshed, ScanSet)
    assert meshed.source == "mesh box.stl"
    cloud = read_cloud(tmp_path / "box.stl", noise=1.0)
    assert len(cloud) == sum(int(v.valid.sum()) for v in meshed.views)
    np.testing.assert_array_equal(np.unique(cloud.view_ids), [0, 1])
    with pytest.raises(SensingError, match=r"unknown input extension '\.xyz'; accepted: .*\.npz"):
        read_input(tmp_path / "points.xyz")
    with pytest.raises(SensingError, match="takes no option colour"):
        read_input(tmp_path / "box.stl", colour="red")
    with pytest.raises(SensingError, match="takes no option levels"):
        read_input(tmp_path / "s.npz", levels=3)
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(SensingError, match="holds no triangle faces"):
        read_input(tmp_path / "empty.obj")
