"""Readers on files that declare more than the element limit: how long each takes to refuse
one, and the most memory it allocates doing so (the limit is checked before any data is read);
then the time to read a valid file of each kind, for comparison.

Run as ``python3 benchmarks/bench_readers.py``.
"""

from __future__ import annotations

import io
import json
import struct
import tempfile
import tracemalloc
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

from timing import one_core

one_core()

import numpy as np  # noqa: E402

from preshape.errors import PreshapeError  # noqa: E402
from preshape.files import MAX_ELEMENTS  # noqa: E402
from preshape.sensing.readers import read_input  # noqa: E402
from preshape.sensing.scanfile import write_scanset  # noqa: E402
from preshape.sensing.scenes import scan_scene  # noqa: E402
from timing import median_seconds, report  # noqa: E402

CAMERA = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "T_world_camera": np.eye(4).tolist()}
HUGE = 10**6  # declared rows and columns: 10^12 elements


def npy_header(shape: tuple[int, ...]) -> bytes:
    body = f"{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}".encode()
    body += b" " * (-(10 + len(body) + 1) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(body).to_bytes(2, "little") + body


def png(width: int, height: int, rows: bytes) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return len(body).to_bytes(4, "big") + kind + body + crc.to_bytes(4, "big")

    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(rows))
        + chunk(b"IEND", b"")
    )


def huge_files(folder: Path) -> dict[str, Path]:
    """One file per reader, each declaring 10^12 elements over a few bytes of data."""
    (folder / "depth.json").write_text(json.dumps(CAMERA))
    files = {
        "scan file (.npz), a 10^6 x 10^6 depth": folder / "scan.npz",
        "depth image (.npy), 10^6 x 10^6": folder / "depth.npy",
        "depth image (.png), 10^6 x 10^6": folder / "depth.png",
        "point cloud (.pcd), 10^12 points": folder / "cloud.pcd",
        "point cloud (.ply), 10^12 vertices": folder / "cloud.ply",
    }
    valid = folder / "valid.npz"
    write_scanset(valid, scan_scene("cuboid"))
    with zipfile.ZipFile(valid) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    members["view0.depth.npy"] = npy_header((HUGE, HUGE)) + bytes(64)
    with zipfile.ZipFile(files["scan file (.npz), a 10^6 x 10^6 depth"], "w") as archive:
        for member, data in members.items():
            archive.writestr(member, data)
    files["depth image (.npy), 10^6 x 10^6"].write_bytes(npy_header((HUGE, HUGE)) + bytes(64))
    files["depth image (.png), 10^6 x 10^6"].write_bytes(png(HUGE, HUGE, bytes(2 * HUGE + 1)))
    count = HUGE * HUGE
    files["point cloud (.pcd), 10^12 points"].write_bytes(
        (
            f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {count}\n"
            f"HEIGHT 1\nPOINTS {count}\nDATA binary\n"
        ).encode()
        + bytes(12)
    )
    files["point cloud (.ply), 10^12 vertices"].write_bytes(
        (
            f"ply\nformat binary_little_endian 1.0\nelement vertex {count}\n"
            "property float x\nproperty float y\nproperty float z\nend_header\n"
        ).encode()
        + bytes(12)
    )
    return files


def peak_megabytes(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def refuse(path: Path) -> Callable[[], None]:
    camera = path.with_suffix(".json") if path.suffix == ".npy" else path.parent / "depth.json"
    options = {"camera": camera} if path.suffix in (".npy", ".png") else {}

    def call() -> None:
        try:
            read_input(path, **options)
        except PreshapeError as error:
            if "more than the limit" not in str(error):
                raise AssertionError(f"{path} refused for another reason: {error}") from None
            return
        raise AssertionError(f"{path} was read")

    return call


def main() -> None:
    print(f"element limit: {MAX_ELEMENTS} (the max_elements option of read_input)")
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        for label, path in huge_files(folder).items():
            call = refuse(path)
            report(f"refuse {label}", median_seconds(call))
            print(f"    peak memory {peak_megabytes(call):.2f} MB")
        scan = folder / "valid.npz"
        report(
            "read the cuboid scene's scan file (2 views)", median_seconds(lambda: read_input(scan))
        )
        depth = np.full((480, 640), 800, dtype=np.uint16)
        stream = io.BytesIO()
        from PIL import Image

        Image.fromarray(depth).save(stream, format="PNG")
        image = folder / "valid.png"
        image.write_bytes(stream.getvalue())
        camera = folder / "depth.json"
        report(
            "read a 640 x 480 depth PNG",
            median_seconds(lambda: read_input(image, camera=camera)),
        )


if __name__ == "__main__":
    main()
