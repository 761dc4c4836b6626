"""Malformed sensing inputs, one case per kind the readers once crashed on or accepted: each is
refused with a SensingError that names the problem, within the size limits' memory."""

from __future__ import annotations

import contextlib
import io
import json
import struct
import tracemalloc
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from preshape.cli.main import main
from preshape.errors import SegmentationError, SensingError
from preshape.files import MAX_ELEMENTS
from preshape.segmentation import segment
from preshape.sensing.readers import read_cloud, read_input
from preshape.sensing.scan import PointCloud

T_CAMERA = [[1.0, 0, 0, 0.0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.5], [0, 0, 0, 1.0]]
CAMERA = {"fx": 60.0, "fy": 60.0, "cx": 11.5, "cy": 9.5, "T_world_camera": T_CAMERA}


def npy(array: np.ndarray) -> bytes:
    stream = io.BytesIO()
    np.save(stream, array, allow_pickle=True)
    return stream.getvalue()


def npy_header(descr: str, shape: object, *, version: int = 1) -> bytes:
    """A ``.npy`` header that declares ``descr`` and ``shape``, without data."""
    body = f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': {shape}, }}".encode()
    size = 4 if version == 2 else 2
    body += b" " * (-(6 + 2 + size + len(body) + 1) % 64) + b"\n"
    return b"\x93NUMPY" + bytes([version, 0]) + len(body).to_bytes(size, "little") + body


def write_zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def refused_within(call: Callable[[], object], match: str, *, megabytes: float = 100.0) -> None:
    """``call`` raises a SensingError matching ``match``, allocating under ``megabytes``."""
    tracemalloc.start()
    try:
        with pytest.raises(SensingError, match=match):
            call()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < megabytes * 2**20


# ---- scan files -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("member", "data", "message"),
    [
        ("view0.depth.npy", npy(np.array([object()], dtype=object)), "holds object data"),
        ("view0.depth.npy", npy_header("|O", (2,)) + b"\x80\x04N.", "holds object data"),
        ("view0.depth.npy", npy_header("<f8", (10**6, 10**6)) + bytes(64), "declares 10000"),
        ("view0.depth.npy", b"\x93NUMPY\x01\x00\xff\xff" + b" " * 70000, "malformed .npy header"),
        ("view0.depth.npy", npy_header("<f8", "(3,") + bytes(24), "malformed .npy header"),
        ("view0.depth.npy", b"just some text, no magic", "no NUMPY magic"),
        ("view0.depth.npy", npy_header("<f8", (40, 40)) + bytes(100), "bytes of data follow"),
        ("view0.origin.npy", npy(np.array([np.nan, 0.0])), "origin must be 2 finite numbers"),
        ("view0.origin.npy", npy(np.array([np.inf, 0.0])), "origin must be 2 finite numbers"),
        ("view0.T_world_sensor.npy", npy(np.diag([1.0, 1.0, -1.0, 1.0])), "not a mirror"),
        ("view0.T_world_sensor.npy", npy(np.diag([2.0, 1.0, 1.0, 1.0])), "rigid transform"),
        ("T_world_object.npy", npy(np.diag([-1.0, 1.0, 1.0, 1.0])), "not a mirror"),
        ("view0.pixel_size.npy", npy(np.array(np.inf)), "must be finite"),
    ],
)
def test_bad_scan_file_members_are_refused(
    scan_members: dict[str, bytes], tmp_path: Path, member: str, data: bytes, message: str
) -> None:
    path = write_zip(tmp_path / "bad.npz", {**scan_members, member: data})
    refused_within(lambda: read_input(path), message)


def test_pinhole_intrinsics_in_a_scan_file_must_be_positive_and_finite(
    scan_members: dict[str, bytes], tmp_path: Path
) -> None:
    for fx in (0.0, -5.0, np.nan, np.inf):
        k = npy(np.array([fx, 60.0, 10.0, 10.0]))
        path = write_zip(tmp_path / "k.npz", {**scan_members, "view0.intrinsics.npy": k})
        with pytest.raises(SensingError, match=r"view 0: intrinsics fx must be a number of pixels"):
            read_input(path)


def _member_offset(raw: bytes, name: str) -> tuple[int, int]:
    """Where the data of ``name`` starts in the archive ``raw``, and its stored size."""
    with zipfile.ZipFile(io.BytesIO(raw)) as archive:
        info = archive.getinfo(name)
    at = info.header_offset
    name_length, extra_length = struct.unpack("<HH", raw[at + 26 : at + 30])
    return at + 30 + name_length + extra_length, info.compress_size


def test_damaged_archives_are_refused(scan_members: dict[str, bytes], tmp_path: Path) -> None:
    raw = write_zip(tmp_path / "scan.npz", scan_members).read_bytes()
    start, size = _member_offset(raw, "view0.depth.npy")
    flipped = bytearray(raw)
    flipped[start + size // 2] ^= 0x10
    truncated = raw[: start + size // 2]
    encrypted = bytearray(raw)
    for signature, flag in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        at = encrypted.find(signature)
        while at >= 0:
            encrypted[at + flag] |= 0x1
            at = encrypted.find(signature, at + 4)
    unknown = bytearray(raw)
    for signature, method in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):
        at = unknown.find(signature)
        while at >= 0:
            unknown[at + method : at + method + 2] = struct.pack("<H", 99)
            at = unknown.find(signature, at + 4)
    cases = {
        "flipped": (bytes(flipped), "cannot be read|malformed|damaged|not a .npz"),
        "truncated": (truncated, "not a .npz archive"),
        "encrypted": (bytes(encrypted), "is encrypted"),
        "unknown": (bytes(unknown), "cannot be read .*compression"),
        "empty": (b"", "not a .npz archive"),
    }
    for name, (data, message) in cases.items():
        path = tmp_path / f"{name}.npz"
        path.write_bytes(data)
        with pytest.raises(SensingError, match=message):
            read_input(path)


def test_a_bad_checksum_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "stored.npz"
    np.savez(path, a=np.arange(16.0))  # stored, so a flipped byte changes only the checksum
    raw = bytearray(path.read_bytes())
    start, size = _member_offset(bytes(raw), "a.npy")
    raw[start + size - 3] ^= 0x01
    path.write_bytes(bytes(raw))
    from preshape.files import NpzReader

    with NpzReader(path, error=SensingError) as archive, pytest.raises(SensingError, match="CRC"):
        archive["a"]


def test_the_element_limit_is_an_option(scan_members: dict[str, bytes], tmp_path: Path) -> None:
    path = write_zip(tmp_path / "scan.npz", scan_members)
    pixels = max(
        np.load(io.BytesIO(data)).size for name, data in scan_members.items() if "depth" in name
    )
    with pytest.raises(SensingError, match="max_elements option raises it"):
        read_input(path, max_elements=pixels - 1)
    assert len(read_input(path, max_elements=pixels).views) == 2
    assert pixels < MAX_ELEMENTS


# ---- depth images and cameras ---------------------------------------------------------------


def depth_mm() -> np.ndarray:
    depth = np.full((20, 24), 500, dtype=np.uint16)
    depth[6:14, 8:16] = 470
    return depth


def png(width: int, height: int, data: bytes, *, bits: int = 16) -> bytes:
    """A greyscale PNG whose header declares ``width`` x ``height`` over ``data``'s rows."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return len(body).to_bytes(4, "big") + kind + body + crc.to_bytes(4, "big")

    header = struct.pack(">IIBBBBB", width, height, bits, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(data))
        + chunk(b"IEND", b"")
    )


@pytest.fixture
def camera(tmp_path: Path) -> Path:
    path = tmp_path / "camera.json"
    path.write_text(json.dumps(CAMERA))
    return path


@pytest.mark.parametrize(
    ("suffix", "data", "message"),
    [
        (".npy", b"PK\x03\x04" + bytes(40), "no NUMPY magic"),
        (".npy", b"", "no NUMPY magic"),
        (".npy", npy(np.ones((3, 3)))[:20] + b"}}}" + npy(np.ones((3, 3)))[23:], "malformed"),
        (".npy", npy_header("<f4", (10**6, 10**6)) + bytes(64), "declares 1000000000000"),
        (".npy", npy(depth_mm())[:-7], "bytes of data follow"),
        (".png", png(20000, 20000, bytes(2 * 20000 + 1)), "declares 400000000 pixels"),
        (".png", png(9000, 9000, (b"\x00" + bytes(18000)) * 2), "declares 81000000 pixels"),
        (".png", png(400, 300, (b"\x00" + bytes(800)) * 2), "image data holds 1602 bytes"),
        (".png", b"\x89PNG\r\n\x1a\n" + bytes(30), "not a readable PNG"),
    ],
)
def test_bad_depth_images_are_refused(
    tmp_path: Path, camera: Path, suffix: str, data: bytes, message: str
) -> None:
    path = tmp_path / f"depth{suffix}"
    path.write_bytes(data)
    refused_within(lambda: read_input(path, camera=camera), message)


def test_a_whole_png_under_the_limit_is_read(tmp_path: Path, camera: Path) -> None:
    rows = depth_mm().astype(">u2")
    path = tmp_path / "depth.png"
    path.write_bytes(png(24, 20, b"".join(b"\x00" + row.tobytes() for row in rows)))
    (view,) = read_input(path, camera=camera).views
    np.testing.assert_allclose(view.depth, depth_mm() / 1000.0)


def test_a_one_channel_npy_depth_is_read(tmp_path: Path, camera: Path) -> None:
    path = tmp_path / "depth.npy"
    np.save(path, (depth_mm() / 1000.0).astype(np.float32)[:, :, None])
    (view,) = read_input(path, camera=camera).views
    assert view.depth.shape == (20, 24)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (json.dumps(CAMERA).replace("60.0", "1" + "0" * 400, 1), "integer at /fx is out of range"),
        (json.dumps(CAMERA).replace("60.0", "NaN", 1), "NaN is not a number JSON allows"),
        (json.dumps(CAMERA).replace("60.0", "1e400", 1), "number at /fx is inf"),
        (json.dumps({**CAMERA, "fx": "[" * 100_000 + "]" * 100_000}), "'fx' must be a finite"),
        ("[" * 100_000 + "]" * 100_000, "nested deeper than 64 levels"),
        (json.dumps({**CAMERA, "fx": 0}), r"fx must be a number of pixels in \[1, 1e\+06\]"),
        (json.dumps({**CAMERA, "fy": -2.0}), r"fy must be a number of pixels in \[1"),
        (json.dumps({**CAMERA, "fx": 1e300}), r"fx must be a number of pixels in \[1"),
        (json.dumps({**CAMERA, "fy": 1e-300}), r"fy must be a number of pixels in \[1"),
        (json.dumps({**CAMERA, "cy": 1e300}), r"cy must be a number of pixels in \[-1e\+06"),
        (json.dumps({**CAMERA, "depth_scale": 1e15}), r"'depth_scale' must be in \[1e-06, 1\]"),
        (json.dumps({**CAMERA, "depth_scale": 1e-300}), r"'depth_scale' must be in"),
        (json.dumps({**CAMERA, "T_world_camera": [["1", "0", "0", "0"]] * 4}), "finite number"),
        (json.dumps({**CAMERA, "T_world_camera": [[True, 0, 0, 0]] * 4}), "finite number"),
        (
            json.dumps({**CAMERA, "T_world_camera": np.diag([1, 1, -1, 1]).tolist()}),
            "not a mirror",
        ),
    ],
)
def test_bad_camera_files_are_refused(tmp_path: Path, text: str, message: str) -> None:
    image = tmp_path / "depth.png"
    Image.fromarray(depth_mm()).save(image)
    camera = tmp_path / "depth.json"
    camera.write_text(text)
    with pytest.raises(SensingError, match=message):
        read_input(image)


def test_a_camera_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    image = tmp_path / "depth.png"
    Image.fromarray(depth_mm()).save(image)
    (tmp_path / "depth.json").write_bytes(json.dumps(CAMERA).encode("utf-8-sig"))
    assert read_input(image).views[0].intrinsics.fx == CAMERA["fx"]  # type: ignore[union-attr]


@pytest.mark.parametrize("encoding", ["latin-1", "utf-16", "utf-32"])
def test_a_camera_file_in_another_encoding_is_refused(tmp_path: Path, encoding: str) -> None:
    image = tmp_path / "depth.png"
    Image.fromarray(depth_mm()).save(image)
    (tmp_path / "depth.json").write_bytes(
        json.dumps({**CAMERA, "é": 1}, ensure_ascii=False).encode(encoding)
    )
    with pytest.raises(SensingError, match="is not UTF-8 text"):
        read_input(image)


# ---- point clouds ---------------------------------------------------------------------------


def pcd(points: np.ndarray, *, header: dict[str, str] | None = None, binary: bool = False) -> bytes:
    lines = {
        "VERSION": "0.7", "FIELDS": "x y z", "SIZE": "4 4 4", "TYPE": "F F F", "COUNT": "1 1 1",
        "WIDTH": str(len(points)), "HEIGHT": "1", "VIEWPOINT": "0 0 0 1 0 0 0",
        "POINTS": str(len(points)), "DATA": "binary" if binary else "ascii", **(header or {}),
    }  # fmt: skip
    text = "".join(f"{key} {value}\n" for key, value in lines.items())
    table = points.astype("<f4")
    body = table.tobytes() if binary else "".join(f"{x} {y} {z}\n" for x, y, z in table).encode()
    return text.encode() + body


POINTS = np.random.default_rng(2).uniform(0.0, 0.05, (40, 3))


@pytest.mark.parametrize(
    ("header", "binary", "message"),
    [
        ({"COUNT": "a 1 1"}, False, "COUNT a; accepted: a whole number"),
        ({"COUNT": "-1 1 1"}, False, "COUNT -1"),
        ({"COUNT": f"{10**9} 1 1"}, True, "COUNT 1000000000"),
        ({"COUNT": "0 1 1"}, True, "COUNT 0"),
        ({"FIELDS": "x y x"}, False, "FIELDS names x more than once"),
        ({"SIZE": "2 2 2"}, True, "TYPE F SIZE 2"),
        ({"VIEWPOINT": "nan 0 0 1 0 0 0"}, False, "VIEWPOINT needs 7 finite numbers"),
        ({"VIEWPOINT": "0 0 1 0 0 0 0"}, False, "a unit quaternion"),
        ({"POINTS": str(10**12), "WIDTH": str(10**12)}, True, "declares 1000000000000 points"),
    ],
)
def test_bad_pcd_headers_are_refused(
    tmp_path: Path, header: dict[str, str], binary: bool, message: str
) -> None:
    path = tmp_path / "cloud.pcd"
    path.write_bytes(pcd(POINTS, header=header, binary=binary))
    refused_within(lambda: read_input(path), message)


def test_pcd_binary_data_must_be_what_the_header_declares(tmp_path: Path) -> None:
    raw = pcd(POINTS, binary=True)
    for data in (raw[:-5], raw + b"\x00" * 12):
        path = tmp_path / "cloud.pcd"
        path.write_bytes(data)
        with pytest.raises(SensingError, match="its 40 points of 12 bytes need 480"):
            read_input(path)


def ply(header: str, body: bytes = b"") -> bytes:
    return ("ply\nformat ascii 1.0\n" + header + "end_header\n").encode() + body


def test_a_ply_declaring_more_than_the_limit_is_refused_before_reading(tmp_path: Path) -> None:
    path = tmp_path / "huge.ply"
    vertex = "element vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\n"
    path.write_bytes(ply(vertex, b"0 0 0\n"))
    refused_within(lambda: read_input(path), "declares 1000000000000 'vertex' elements")
    path.write_bytes(ply(vertex.replace("1000000000000", "100000"), b"0 0 0\n"))
    refused_within(lambda: read_input(path), "bytes of data follow")


def test_a_ply_mesh_with_a_negative_face_index_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "mesh.ply"
    header = (
        "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\n"
    )
    body = b"0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n3 0 1 2\n3 0 -3 3\n"
    path.write_bytes(ply(header, body))
    with pytest.raises(SensingError, match="a face names vertex -3; accepted: indices 0 to 3"):
        read_input(path)


@pytest.mark.parametrize("axis", [0, 2])
def test_a_point_a_sensor_cannot_see_is_refused(tmp_path: Path, axis: int) -> None:
    points = POINTS.copy()
    points[7, axis] = 1e20
    path = tmp_path / "cloud.pcd"
    path.write_bytes(pcd(points))
    with pytest.raises(SensingError, match=r"points reach 1e\+20 m; accepted: finite values"):
        read_input(path)


@pytest.mark.parametrize("viewpoint", [[0.0, 0.0], [0.0, np.nan, 1.0], "up"])
def test_a_viewpoint_option_must_be_a_point(tmp_path: Path, viewpoint: object) -> None:
    path = tmp_path / "cloud.pcd"
    path.write_bytes(pcd(POINTS))
    with pytest.raises(SensingError, match="viewpoint must be 3 finite coordinates"):
        read_input(path, viewpoint=viewpoint)


def test_a_mesh_name_too_long_for_the_file_system_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SensingError, match="cannot be read"):
        read_input(tmp_path / ("m" * 300 + ".stl"))


def test_identical_points_give_a_reason_not_a_grid_size() -> None:
    cloud = PointCloud(
        points=np.tile([0.01, 0.02, 0.03], (200, 1)),
        normals=np.tile([0.0, 0.0, 1.0], (200, 1)),
        view_ids=np.zeros(200, dtype=np.int64),
    )
    with pytest.raises(SegmentationError, match="lie on each other"):
        segment(cloud)


def test_accepted_clouds_segment_or_give_a_reason(tmp_path: Path) -> None:
    """Clouds the reader takes, however odd, reach segmentation and leave it with a result
    or the package's error."""
    rng = np.random.default_rng(4)
    clouds = {
        "few": POINTS[:12],
        "line": np.column_stack([np.linspace(0, 0.05, 50), np.zeros(50), np.full(50, 0.02)]),
        "far": np.vstack([POINTS, [[900.0, 0.0, 0.0]]]),
        "plane": np.column_stack([rng.uniform(0, 0.05, (300, 2)), np.zeros(300)]),
    }
    for name, points in clouds.items():
        path = tmp_path / f"{name}.pcd"
        path.write_bytes(pcd(points))
        cloud = read_cloud(path)
        with contextlib.suppress(SensingError, SegmentationError):
            segment(cloud)


# ---- the command line -----------------------------------------------------------------------


def test_the_cli_prints_one_line_and_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.npz"
    path.write_bytes(b"PK\x03\x04" + bytes(100))
    assert main(["segment", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "not a .npz archive" in err
    assert "Traceback" not in err
