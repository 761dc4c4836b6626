"""Fuzzing the sensing readers: scan files, depth images and their cameras, PLY and PCD point
clouds, and meshes. Every case is a valid file made here, then damaged by a seeded mutation,
byte-level or of one field; each must either be read or refused with the package's own error.
Nothing else may escape a reader, whatever the file holds."""

from __future__ import annotations

import io
import json
import random
import struct
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import plyfile
import trimesh
from PIL import Image

from preshape.errors import PreshapeError
from preshape.segmentation import segment
from preshape.sensing.readers import read_cloud, read_input

#: Cases per reader; each family below runs at least this many.
CASES = 300

T_CAMERA = [[1.0, 0, 0, 0.0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.5], [0, 0, 0, 1.0]]
CAMERA = {"fx": 60.0, "fy": 60.0, "cx": 11.5, "cy": 9.5, "T_world_camera": T_CAMERA}

# Values a field may be replaced with: wrong types, non-finite, huge, empty and nested.
JSON_GARBAGE: tuple[Any, ...] = (
    None, True, False, 0, -1, 10**400, -(10**30), 1e308, "1.0", "", [], {}, [[]], [1, 2],
    [[1, 0, 0, 0]] * 4, [[True] * 4] * 4, [["1", "0", "0", "0"]] * 4, {"a": 1},
)  # fmt: skip


# ---- mutations ------------------------------------------------------------------------------


def mutate_bytes(raw: bytes, rng: random.Random) -> bytes:
    """``raw`` damaged once: bits flipped, cut short, bytes inserted, dropped, or repeated."""
    data = bytearray(raw)
    kind = rng.randrange(6)
    at = rng.randrange(max(len(data), 1))
    if kind == 0:
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif kind == 1:
        del data[at:]
    elif kind == 2:
        data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    elif kind == 3:
        del data[at : at + rng.randint(1, 64)]
    elif kind == 4:
        chunk = data[at : at + rng.randint(1, 256)]
        data[at:at] = chunk * rng.randint(1, 4)
    else:
        data[at : at + 8] = rng.choice([b"\xff" * 8, b"\x00" * 8, b"\x7f\xff\xff\xff" * 2])
    return bytes(data)


def mutate_text_line(text: str, rng: random.Random, garbage: tuple[str, ...]) -> str:
    """``text`` with one token of one line replaced, a line dropped, or a line repeated."""
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    kind = rng.randrange(4)
    if kind == 0 and lines[i].split():
        words = lines[i].split()
        words[rng.randrange(len(words))] = rng.choice(garbage)
        lines[i] = " ".join(words)
    elif kind == 1:
        del lines[i]
    elif kind == 2:
        lines.insert(i, lines[i])
    else:
        lines[i] = rng.choice(garbage)
    return "\n".join(lines)


TOKENS = (
    "nan", "inf", "-inf", "1e20", "-1e20", "1e400", "-1", "0", "a", "10000000000000",
    "4294967296", "-2147483648", "0.5", "", "float16", "uchar", "list", "F", "U", "I", "2",
)  # fmt: skip


class Outcomes:
    """Counts of read and refused cases, and the cases where anything else escaped."""

    def __init__(self) -> None:
        self.read = 0
        self.refused = 0
        self.crashes: list[str] = []

    def run(self, case: str, call: Callable[[], object]) -> object | None:
        try:
            result = call()
        except PreshapeError:
            self.refused += 1
            return None
        except Exception as error:
            self.crashes.append(f"{case}: {type(error).__name__}: {str(error)[:160]}")
            return None
        self.read += 1
        return result

    def check(self, cases: int) -> None:
        assert self.read + self.refused + len(self.crashes) == cases
        assert not self.crashes, "\n".join(self.crashes)


# ---- scan files -----------------------------------------------------------------------------


def npy_bytes(array: np.ndarray) -> bytes:
    stream = io.BytesIO()
    np.save(stream, array, allow_pickle=True)
    return stream.getvalue()


def npy_header(descr: str, shape: Any, *, fortran: bool = False, version: int = 1) -> bytes:
    """A ``.npy`` header declaring anything, well formed or not, without its data."""
    text = f"{{'descr': {descr!r}, 'fortran_order': {fortran}, 'shape': {shape}, }}"
    body = text.encode("latin1")
    size = 4 if version == 2 else 2
    pad = -(6 + 2 + size + len(body) + 1) % 64
    body += b" " * pad + b"\n"
    length = len(body).to_bytes(size, "little")
    return b"\x93NUMPY" + bytes([version, 0]) + length + body


def bad_member(name: str, value: bytes, rng: random.Random) -> bytes:
    """A replacement for the member ``name`` (its bytes ``value``) that breaks a rule."""
    array = np.load(io.BytesIO(value))
    options: list[Callable[[], bytes]] = [
        lambda: npy_bytes(np.array([object(), 1], dtype=object)),
        lambda: npy_bytes(np.array(["a", "b"])),
        lambda: npy_bytes(np.array([1 + 2j])),
        lambda: npy_bytes(np.zeros((0, 3))),
        lambda: npy_bytes(np.float64(rng.choice([np.nan, np.inf, -np.inf, 1e300, -1.0, 0.0]))),
        lambda: npy_bytes(np.full(array.shape, rng.choice([np.nan, np.inf, -1.0, 1e300]))),
        lambda: npy_bytes(np.zeros((2, 3, 4))),
        lambda: npy_bytes(np.asarray(array, dtype=bool)),
        lambda: npy_bytes(np.diag([1.0, 1.0, -1.0, 1.0])),
        lambda: npy_bytes(np.diag([2.0, 1.0, 1.0, 1.0])),
        lambda: npy_bytes(np.array(10**18, dtype=np.int64)),
        lambda: npy_header("<f8", (10**6, 10**6)) + b"\x00" * 64,
        lambda: npy_header("<f8", "(3,"),
        lambda: npy_header("<f8", (-1, 3)) + b"\x00" * 8,
        lambda: npy_header("|O", (2,)) + b"\x80\x04N." * 2,
        lambda: npy_header("<f8", (4, 4), fortran=True) + b"\x00" * 128,
        lambda: npy_header("<f8", array.shape, version=2) + b"\x00" * array.nbytes,
        lambda: npy_header("<f8", array.shape, version=3) + b"\x00" * array.nbytes,
        lambda: b"\x93NUMPY\x01\x00\xff\xff" + b" " * 100,
        lambda: value[: rng.randrange(len(value))],
        lambda: value + b"\x00" * rng.randint(1, 64),
        lambda: b"not a numpy array",
        lambda: b"",
    ]
    return rng.choice(options)()


def write_zip(path: Path, members: dict[str, bytes], rng: random.Random) -> None:
    methods = [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA]
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data, compress_type=rng.choice(methods))


def damage_archive(raw: bytes, rng: random.Random) -> bytes:
    """A zip whose entry headers claim encryption, an unknown method or a wrong size."""
    data = bytearray(raw)
    for signature, flag_at, method_at in ((b"PK\x03\x04", 6, 8), (b"PK\x01\x02", 8, 10)):
        start = data.find(signature)
        while start >= 0:
            kind = rng.randrange(3)
            if kind == 0:
                data[start + flag_at] |= 0x1
            elif kind == 1:
                data[start + method_at : start + method_at + 2] = struct.pack("<H", 99)
            start = data.find(signature, start + 4)
    return bytes(data)


def scan_case(members: dict[str, bytes], rng: random.Random, path: Path) -> None:
    edited = dict(members)
    kind = rng.randrange(4)
    if kind == 0:
        name = rng.choice(sorted(edited))
        edited[name] = bad_member(name, edited[name], rng)
    elif kind == 1:
        del edited[rng.choice(sorted(edited))]
    write_zip(path, edited, rng)
    if kind == 2:
        path.write_bytes(mutate_bytes(path.read_bytes(), rng))
    elif kind == 3:
        path.write_bytes(damage_archive(path.read_bytes(), rng))


def test_scan_files(scan_members: dict[str, bytes], tmp_path: Path) -> None:
    rng = random.Random(7)
    outcomes = Outcomes()
    for case in range(CASES + 100):
        path = tmp_path / f"case{case}.npz"
        scan_case(scan_members, rng, path)
        outcomes.run(f"npz case {case}", lambda path=path: segment(read_input(path)))
    outcomes.check(CASES + 100)
    assert outcomes.refused > CASES // 2


# ---- depth images and cameras ---------------------------------------------------------------


def depth_mm() -> np.ndarray:
    """(20, 24) uint16 depths in mm: a table at 500 mm with a box on it."""
    depth = np.full((20, 24), 500, dtype=np.uint16)
    depth[6:14, 8:16] = 470
    return depth


def png_chunks(raw: bytes) -> list[tuple[bytes, bytes]]:
    chunks, offset = [], 8
    while offset + 8 <= len(raw):
        length = int.from_bytes(raw[offset : offset + 4], "big")
        chunks.append((raw[offset + 4 : offset + 8], raw[offset + 8 : offset + 8 + length]))
        offset += 12 + length
    return chunks


def png_from_chunks(chunks: list[tuple[bytes, bytes]]) -> bytes:
    out = b"\x89PNG\r\n\x1a\n"
    for kind, body in chunks:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        out += len(body).to_bytes(4, "big") + kind + body + crc.to_bytes(4, "big")
    return out


def bad_png(valid: bytes, rng: random.Random) -> bytes:
    """A PNG damaged in its structure: a declared size, its data, its mode or a checksum."""
    chunks = png_chunks(valid)
    header = bytearray(chunks[0][1])
    kind = rng.randrange(6)
    if kind == 0:  # a huge declared size over the same data
        header[0:8] = struct.pack(">II", rng.choice([9000, 20000, 2**31 - 1]), 9000)
    elif kind == 1:  # a larger size than the data holds, within the limit
        header[0:8] = struct.pack(">II", rng.randint(25, 400), rng.randint(21, 400))
    elif kind == 2:  # other bit depths and colour types
        header[8] = rng.choice([1, 2, 4, 8, 16, 32])
        header[9] = rng.choice([0, 2, 3, 4, 6, 7])
    elif kind == 3:  # interlaced, though the data is not
        header[12] = 1
    chunks[0] = (chunks[0][0], bytes(header))
    if kind == 4:
        chunks = [
            (name, body[: rng.randrange(len(body) + 1)] if name == b"IDAT" else body)
            for name, body in chunks
        ]
    if kind == 5:
        return mutate_bytes(valid, rng)
    return png_from_chunks(chunks)


def camera_case(rng: random.Random) -> bytes:
    """A camera JSON file with one field broken, as text or as bytes."""
    camera: dict[str, Any] = json.loads(json.dumps(CAMERA))
    kind = rng.randrange(6)
    key = rng.choice([*camera, "depth_scale"])
    if kind == 0:
        camera[key] = rng.choice(JSON_GARBAGE)
    elif kind == 1:
        camera.pop(key, None)
    elif kind == 2:
        row, column = rng.randrange(4), rng.randrange(4)
        camera["T_world_camera"][row][column] = rng.choice(JSON_GARBAGE)
    elif kind == 3:
        depth = rng.choice([70, 5000, 100_000])
        camera[key] = json.loads("[" * depth + "]" * depth) if depth < 900 else None
        if depth >= 900:
            return json.dumps(camera).replace("null", "[" * depth + "]" * depth).encode()
    elif kind == 4:
        text = json.dumps(camera).replace(
            str(CAMERA["fx"]), rng.choice(["NaN", "Infinity", "1e400"])
        )
        return text.encode()
    else:
        text = json.dumps(camera) + rng.choice(["", "é"])
        encoding = rng.choice(["latin-1", "utf-16", "utf-32", "cp1252"])
        return (
            mutate_bytes(text.encode(encoding), rng)
            if rng.random() < 0.5
            else text.encode(encoding)
        )
    return json.dumps(camera).encode()


def test_depth_images(tmp_path: Path) -> None:
    rng = random.Random(11)
    stream = io.BytesIO()
    Image.fromarray(depth_mm()).save(stream, format="PNG")
    valid_png = stream.getvalue()
    valid_npy = npy_bytes(depth_mm().astype(np.float32) / 1000)
    camera = tmp_path / "camera.json"
    camera.write_text(json.dumps(CAMERA))
    outcomes = Outcomes()
    for case in range(CASES):
        png, npy = tmp_path / f"case{case}.png", tmp_path / f"case{case}.npy"
        png.write_bytes(bad_png(valid_png, rng))
        if rng.random() < 0.5:
            npy.write_bytes(mutate_bytes(valid_npy, rng))
        else:
            npy.write_bytes(bad_member("depth", valid_npy, rng))
        outcomes.run(f"png case {case}", lambda png=png: segment(read_input(png, camera=camera)))
        outcomes.run(f"npy case {case}", lambda npy=npy: segment(read_input(npy, camera=camera)))
    outcomes.check(2 * CASES)
    assert outcomes.refused > CASES


def test_camera_files(tmp_path: Path) -> None:
    rng = random.Random(13)
    image = tmp_path / "depth.png"
    Image.fromarray(depth_mm()).save(image)
    outcomes = Outcomes()
    for case in range(CASES):
        camera = tmp_path / f"camera{case}.json"
        camera.write_bytes(camera_case(rng))
        outcomes.run(f"camera case {case}", lambda camera=camera: read_input(image, camera=camera))
    outcomes.check(CASES)
    assert outcomes.refused > CASES // 2


# ---- point clouds ---------------------------------------------------------------------------


def cloud_points(rng: np.random.Generator, count: int = 60) -> np.ndarray:
    """Points on the top and two sides of a 40 mm box (m)."""
    u = rng.uniform(-0.02, 0.02, (count, 2))
    side = rng.integers(0, 3, count)
    return np.where(
        (side == 0)[:, None],
        np.column_stack([u, np.full(count, 0.04)]),
        np.column_stack([np.where(side == 1, 0.02, -0.02), u[:, 0], 0.02 + u[:, 1]]),
    )


def ply_bytes(points: np.ndarray, *, text: bool, faces: np.ndarray | None = None) -> bytes:
    vertex = np.empty(len(points), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    for i, axis in enumerate("xyz"):
        vertex[axis] = points[:, i]
    elements = [plyfile.PlyElement.describe(vertex, "vertex")]
    if faces is not None:
        face = np.empty(len(faces), dtype=[("vertex_indices", "i4", (3,))])
        face["vertex_indices"] = faces
        elements.append(plyfile.PlyElement.describe(face, "face"))
    stream = io.BytesIO()
    plyfile.PlyData(elements, text=text).write(stream)
    return stream.getvalue()


def split_header(raw: bytes, end: bytes) -> tuple[str, bytes]:
    cut = raw.index(end) + len(end)
    return raw[:cut].decode("ascii"), raw[cut:]


def extreme_points(points: np.ndarray, rng: random.Random) -> np.ndarray:
    """``points`` with coordinates no sensor gives: huge, non-finite, all alike, or few."""
    out = points.copy()
    kind = rng.randrange(4)
    if kind == 0:
        out[rng.randrange(len(out)), rng.randrange(3)] = rng.choice([1e20, -1e20, 3e38, 1e6])
    elif kind == 1:
        out[rng.randrange(len(out)), rng.randrange(3)] = rng.choice([np.nan, np.inf, -np.inf])
    elif kind == 2:
        out[:] = out[0]
    else:
        out = out[: rng.randint(0, 12)]
    return out


def ply_case(points: np.ndarray, rng: random.Random) -> bytes:
    text = rng.random() < 0.5
    kind = rng.randrange(4)
    if kind == 0:
        return ply_bytes(extreme_points(points, rng), text=text)
    valid = ply_bytes(points, text=text)
    if kind == 1:
        return mutate_bytes(valid, rng)
    header, body = split_header(valid, b"end_header\n")
    header = mutate_text_line(header, rng, ("element vertex 1000000000000", *TOKENS))
    if kind == 2:
        return header.encode("ascii") + body
    return header.encode("ascii") + mutate_bytes(body, rng)


def pcd_bytes(points: np.ndarray, *, binary: bool, viewpoint: str = "0 0 0 1 0 0 0") -> bytes:
    lines = [
        "# .PCD v0.7", "VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1",
        f"WIDTH {len(points)}", "HEIGHT 1", f"VIEWPOINT {viewpoint}", f"POINTS {len(points)}",
        f"DATA {'binary' if binary else 'ascii'}",
    ]  # fmt: skip
    table = points.astype("<f4")
    body = (
        table.tobytes()
        if binary
        else "".join(" ".join(f"{v:.9g}" for v in row) + "\n" for row in table).encode()
    )
    return ("\n".join(lines) + "\n").encode() + body


def pcd_case(points: np.ndarray, rng: random.Random) -> bytes:
    binary = rng.random() < 0.5
    kind = rng.randrange(5)
    if kind == 0:
        cloud = extreme_points(points, rng)
        return pcd_bytes(cloud, binary=binary)
    if kind == 1:
        viewpoint = rng.choice(["nan 0 0 1 0 0 0", "0 0 inf 1 0 0 0", "0 0", "a b c d e f g"])
        return pcd_bytes(points, binary=binary, viewpoint=viewpoint)
    valid = pcd_bytes(points, binary=binary)
    if kind == 2:
        return mutate_bytes(valid, rng)
    header, body = split_header(valid, b"DATA binary\n" if binary else b"DATA ascii\n")
    garbage = ("FIELDS x y z x", "FIELDS x x x", "COUNT 0 1 1", "SIZE 2 2 2", "DATA ", *TOKENS)
    header = mutate_text_line(header, rng, garbage)
    body = body if kind == 3 else mutate_bytes(body, rng)
    return header.encode("ascii", errors="replace") + body


def test_point_clouds(tmp_path: Path) -> None:
    rng = random.Random(17)
    points = cloud_points(np.random.default_rng(3))
    outcomes = Outcomes()
    for case in range(CASES):
        ply, pcd = tmp_path / f"case{case}.ply", tmp_path / f"case{case}.pcd"
        ply.write_bytes(ply_case(points, rng))
        pcd.write_bytes(pcd_case(points, rng))
        # What a reader accepts must not crash segmentation either.
        outcomes.run(f"ply case {case}", lambda ply=ply: segment(read_cloud(ply)))
        outcomes.run(f"pcd case {case}", lambda pcd=pcd: segment(read_cloud(pcd)))
    outcomes.check(2 * CASES)
    assert outcomes.read > CASES // 4
    assert outcomes.refused > CASES // 2


# ---- meshes ---------------------------------------------------------------------------------


def mesh_case(rng: random.Random) -> tuple[str, bytes]:
    box = trimesh.creation.box((0.04, 0.03, 0.02))
    box.apply_translation([0.0, 0.0, 0.01])
    suffix = rng.choice([".stl", ".obj", ".off", ".ply"])
    kind = rng.randrange(4)
    if kind == 0:  # geometry no object has
        vertices, faces = box.vertices.copy(), box.faces.copy()
        pick = rng.randrange(4)
        if pick == 0:
            vertices[rng.randrange(len(vertices)), rng.randrange(3)] = rng.choice(
                [np.nan, np.inf, 1e20, -1e30]
            )
        elif pick == 1:
            faces[rng.randrange(len(faces)), rng.randrange(3)] = rng.choice([-1, -8, 8, 10**6])
        elif pick == 2:
            vertices[:] = vertices[0]
        else:
            vertices[:, rng.randrange(3)] = 0.0
        if suffix == ".ply":
            return suffix, ply_bytes(vertices, text=rng.random() < 0.5, faces=faces)
        if suffix == ".stl" and pick == 1:
            return suffix, mutate_bytes(trimesh.exchange.stl.export_stl(box), rng)
        mesh = trimesh.Trimesh(vertices, faces if pick != 1 else box.faces, process=False)
        data = mesh.export(file_type=suffix[1:])
        if pick == 1 and suffix != ".stl":  # write the bad index into the text
            text = data if isinstance(data, str) else data.decode()
            bad = rng.choice([-1, 0, 10**6]) if suffix == ".obj" else rng.choice([-1, 8, 10**6])
            lines = text.split("\n")
            face_lines = [i for i, line in enumerate(lines) if line.startswith("f ")] or [
                len(lines) - 2
            ]
            i = rng.choice(face_lines)
            words = lines[i].split()
            if len(words) > 1:
                words[rng.randrange(1, len(words))] = str(bad)
            lines[i] = " ".join(words)
            return suffix, "\n".join(lines).encode()
        return suffix, data if isinstance(data, bytes) else data.encode()
    data = box.export(file_type=suffix[1:])
    raw = data if isinstance(data, bytes) else data.encode()
    if kind == 1:
        return suffix, mutate_bytes(raw, rng)
    if kind == 2 and suffix == ".stl":  # the triangle count of a binary STL
        count = rng.choice([0, 1, 11, 13, 2**32 - 1, 10**9])
        return suffix, raw[:80] + struct.pack("<I", count) + raw[84:]
    text = raw.decode("latin-1")
    return suffix, mutate_text_line(
        text,
        rng,
        ("nan", "inf", "-1", "0", "99999999999", "f 1 2", "v 1e20 0 0", "element face -3", *TOKENS),
    ).encode("latin-1")


def test_meshes(tmp_path: Path) -> None:
    rng = random.Random(19)
    outcomes = Outcomes()
    for case in range(CASES):
        with np.errstate(all="ignore"):  # exporting the broken geometry warns
            suffix, data = mesh_case(rng)
        path = tmp_path / f"case{case}{suffix}"
        path.write_bytes(data)
        outcomes.run(f"mesh case {case} ({suffix})", lambda path=path: read_input(path, pixel=2e-3))
    outcomes.check(CASES)
    assert outcomes.read > CASES // 10
    assert outcomes.refused > CASES // 4
