"""Depth camera images: a 16-bit PNG in millimetres or a ``.npy`` in metres, with a camera JSON.

The camera file is a JSON object::

    {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5,
     "T_world_camera": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]],
     "depth_scale": 0.001}

``fx, fy, cx, cy`` are pinhole intrinsics in pixels (camera frame: x right, y down, z along
the optical axis; pixel (row r, column c) looks through ``((c - cx) / fx, (r - cy) / fy, 1)``),
``T_world_camera`` the camera-to-world pose (4 x 4, metres) and ``depth_scale`` (optional)
the metres per PNG unit, default 0.001 (millimetres), from 1e-6 to 1. Depth is measured along
z; 0 in a PNG, and 0 or NaN in a ``.npy``, mean no return. A ``.npy`` of shape (H, W, 1) is
taken as (H, W).
"""

from __future__ import annotations

import io
import warnings
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from preshape.arrays import FloatArray
from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, check_count, finite_number, read_json, read_npy, shown
from preshape.sensing.scan import Intrinsics, RangeScan, ScanSet, check_transform

_INTRINSICS = ("fx", "fy", "cx", "cy")
#: Finest depth unit of a PNG (m): a micrometre.
MIN_DEPTH_SCALE = 1e-6


def read_camera(path: str | Path) -> tuple[Intrinsics, FloatArray, float]:
    """Intrinsics, ``T_world_camera`` (4, 4) and ``depth_scale`` (m per PNG unit) of a camera
    JSON file (see the module for its keys)."""
    data = read_json(path, error=SensingError, what="camera file")
    if not isinstance(data, dict):
        raise SensingError(f"{path}: the camera file must hold a JSON object")
    missing = [key for key in (*_INTRINSICS, "T_world_camera") if key not in data]
    if missing:
        raise SensingError(f"{path}: camera file lacks {', '.join(missing)}")
    values = {
        key: _number(path, key, data.get(key, 0.001)) for key in (*_INTRINSICS, "depth_scale")
    }
    if not MIN_DEPTH_SCALE <= values["depth_scale"] <= 1.0:
        raise SensingError(
            f"{path}: 'depth_scale' must be in [{MIN_DEPTH_SCALE:g}, 1] m per PNG unit, "
            f"got {values['depth_scale']}"
        )
    rows = data["T_world_camera"]
    if not (
        isinstance(rows, list)
        and len(rows) == 4
        and all(isinstance(row, list) and len(row) == 4 for row in rows)
    ):
        raise SensingError(f"{path}: 'T_world_camera' must be a 4x4 array of numbers (4 rows of 4)")
    T = np.array(
        [
            [_number(path, f"T_world_camera[{i}][{j}]", v) for j, v in enumerate(row)]
            for i, row in enumerate(rows)
        ]
    )
    try:
        check_transform("T_world_camera", T)
        intrinsics = Intrinsics(values["fx"], values["fy"], values["cx"], values["cy"])
    except SensingError as error:
        raise SensingError(f"{path}: {error}") from None
    return intrinsics, T, values["depth_scale"]


def _number(path: str | Path, key: str, value: object) -> float:
    number = finite_number(value)
    if number is None:
        raise SensingError(f"{path}: '{key}' must be a finite number, got {shown(value)}")
    return number


def _read_png(path: Path, *, max_elements: int) -> tuple[NDArray[Any], str]:
    """The pixels of a PNG and its Pillow mode, its size checked before it is decoded."""
    from PIL import Image, UnidentifiedImageError

    data = _check_png(path, max_elements=max_elements)
    try:
        with warnings.catch_warnings():
            # The size was checked above against the package's own limit.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data), formats=["PNG"]) as image:
                mode = image.mode
                raw = np.asarray(image)
    except (
        OSError,
        UnidentifiedImageError,
        Image.DecompressionBombError,
        ValueError,
        SyntaxError,
        EOFError,
    ) as error:
        raise SensingError(f"{path}: not a readable PNG image ({error})") from None
    return raw, mode


# Adam7's passes: first column and row, and steps across and down.
_ADAM7 = (
    (0, 0, 8, 8),
    (4, 0, 8, 8),
    (0, 4, 4, 8),
    (2, 0, 4, 4),
    (0, 2, 2, 4),
    (1, 0, 2, 2),
    (0, 1, 1, 2),
)
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def _check_png(path: Path, *, max_elements: int) -> bytes:
    """The bytes of a PNG file, refused when it declares more than ``max_elements`` pixels,
    before it is decoded, or when its image data holds fewer bytes than its header declares
    (a decoder would fill the missing rows with zeros, which are valid 'no return' depths)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SensingError(f"{path}: no such depth image") from None
    except OSError as error:
        raise SensingError(f"{path}: cannot be read ({error.strerror or error})") from None
    if not raw.startswith(b"\x89PNG\r\n\x1a\n"):
        raise SensingError(f"{path}: not a readable PNG image (no PNG signature)")
    offset, idat = 8, []
    header = b""
    while offset + 8 <= len(raw):
        length = int.from_bytes(raw[offset : offset + 4], "big")
        kind = raw[offset + 4 : offset + 8]
        body = raw[offset + 8 : offset + 8 + length]
        if kind == b"IHDR":
            header = body
        elif kind == b"IDAT":
            idat.append(body)
        offset += 12 + length
    if len(header) != 13 or header[9] not in _PNG_CHANNELS:
        raise SensingError(f"{path}: not a readable PNG image (malformed IHDR header)")
    width, height = int.from_bytes(header[0:4], "big"), int.from_bytes(header[4:8], "big")
    check_count(
        width * height, what="pixels", path=path, error=SensingError, max_elements=max_elements
    )
    bits_per_pixel = header[8] * _PNG_CHANNELS[header[9]]
    passes = _ADAM7 if header[12] == 1 else ((0, 0, 1, 1),)
    expected = 0
    for x0, y0, dx, dy in passes:
        w, h = -(-(width - x0) // dx), -(-(height - y0) // dy)
        if w > 0 and h > 0:
            expected += h * (1 + -(-w * bits_per_pixel // 8))
    try:
        found = len(zlib.decompressobj().decompress(b"".join(idat), expected + 1))
    except zlib.error as error:
        raise SensingError(f"{path}: PNG image data is damaged ({error})") from None
    if found != expected:
        raise SensingError(
            f"{path}: PNG image data holds {found} bytes, its {width} x {height} header "
            f"declares {expected}"
        )
    return raw


def _read_depth(path: Path, depth_scale: float, *, max_elements: int) -> tuple[FloatArray, float]:
    """The depth (H, W) m with NaN for no return, and its quantisation step (m)."""
    suffix = path.suffix.lower()
    if suffix == ".npy":
        array = read_npy(path, error=SensingError, max_elements=max_elements)
        if array.dtype.kind not in "fiu":
            raise SensingError(f"{path}: depth must be numbers in metres, got dtype {array.dtype}")
        depth = np.asarray(array, dtype=np.float64)
        step = 0.0
    elif suffix == ".png":
        raw, mode = _read_png(path, max_elements=max_elements)
        if mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise SensingError(
                f"{path}: depth PNG must be 16-bit greyscale in millimetres, got mode {mode}"
            )
        depth = raw.astype(np.float64) * depth_scale
        step = depth_scale
    else:
        raise SensingError(f"{path}: depth images are accepted as .png (16-bit mm) or .npy (m)")
    if depth.ndim == 3 and depth.shape[2] == 1:  # one channel, as many cameras' tools save it
        depth = depth[:, :, 0]
    if depth.ndim != 2 or min(depth.shape) < 1:
        raise SensingError(f"{path}: depth must be a 2-D (H, W) image, got shape {depth.shape}")
    if np.any(np.isinf(depth)) or np.any(depth < 0):
        raise SensingError(f"{path}: depth must be finite and non-negative (0 or NaN: no return)")
    depth[depth == 0] = np.nan
    if not np.isfinite(depth).any():
        raise SensingError(f"{path}: depth image holds no valid pixel (all zero or NaN)")
    return depth, step


def read_depth_image(
    path: str | Path, camera: str | Path | None = None, *, max_elements: int = MAX_ELEMENTS
) -> ScanSet:
    """A one-view pinhole :class:`ScanSet` from a depth image and its camera JSON (default: the
    image's path with the suffix ``.json``); an image of more than ``max_elements`` pixels is
    refused before it is decoded."""
    path = Path(path)
    camera_path = Path(camera) if camera is not None else path.with_suffix(".json")
    intrinsics, T, depth_scale = read_camera(camera_path)
    depth, step = _read_depth(path, depth_scale, max_elements=max_elements)
    try:
        view = RangeScan(depth=depth, T_world_sensor=T, intrinsics=intrinsics, depth_step=step)
    except SensingError as error:
        raise SensingError(f"{camera_path}: {error}") from None
    return ScanSet((view,), source=f"depth image {path.name}")
