"""Depth camera images: a 16-bit PNG in millimetres or a ``.npy`` in metres, with a camera file.

The camera file is a camera JSON, an ``.intr`` file or a CameraInfo YAML
(:mod:`preshape.sensing.camera`). The camera JSON is an object::

    {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5,
     "T_world_camera": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]],
     "depth_scale": 0.001}

``fx, fy, cx, cy`` are pinhole intrinsics in pixels (camera frame: x right, y down, z along
the optical axis; pixel (row r, column c) looks through ``((c - cx) / fx, (r - cy) / fy, 1)``),
``T_world_camera`` the camera-to-world pose (4 x 4, metres) and ``depth_scale`` (optional)
the metres per PNG unit, default 0.001 (millimetres), from 1e-6 to 1. Depth is measured along
z; 0 in a PNG, and 0 or NaN in a ``.npy``, mean no return. A ``.npy`` of shape (H, W, 1) is
taken as (H, W).

A pose file (``pose=``, :func:`~preshape.sensing.camera.read_pose`) overrides the camera
file's pose; with neither, the camera frame is the world. A mask (``mask=``, a PNG of the
depth's H x W, 8 or 16 bits, greyscale or colour) keeps the pixels where it is non-zero (in
any channel) and drops the others, as no return.
"""

from __future__ import annotations

import io
import warnings
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from preshape.arrays import BoolArray, FloatArray
from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, check_count, read_npy
from preshape.sensing.camera import read_camera, read_pose
from preshape.sensing.scan import RangeScan, ScanSet


def _read_png(
    path: Path, *, max_elements: int, what: str = "depth image"
) -> tuple[NDArray[Any], str]:
    """The pixels of a PNG and its Pillow mode, its size checked before it is decoded; ``what``
    names the image in messages."""
    from PIL import Image, UnidentifiedImageError

    data = _check_png(path, max_elements=max_elements, what=what)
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


def _check_png(path: Path, *, max_elements: int, what: str) -> bytes:
    """The bytes of a PNG file, refused when it declares more than ``max_elements`` pixels,
    before it is decoded, or when its image data holds fewer bytes than its header declares
    (a decoder would fill the missing rows with zeros, which are valid 'no return' depths)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SensingError(f"{path}: no such {what}") from None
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


def read_mask(
    path: str | Path, shape: tuple[int, int], *, max_elements: int = MAX_ELEMENTS
) -> BoolArray:
    """(H, W) bool, True where the mask PNG ``path`` is non-zero in any channel; its size must
    be ``shape`` (H, W), the depth image's."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise SensingError(f"{path}: a mask is accepted as a .png (non-zero = keep)")
    raw, _ = _read_png(path, max_elements=max_elements, what="mask")
    keep: BoolArray = raw != 0 if raw.ndim == 2 else np.any(raw != 0, axis=-1)
    if keep.shape != shape:
        raise SensingError(
            f"{path}: the mask is {keep.shape[1]} x {keep.shape[0]} pixels, the depth image "
            f"{shape[1]} x {shape[0]}; accepted: a mask of the depth image's size"
        )
    return keep


def read_depth_image(
    path: str | Path,
    camera: str | Path | None = None,
    *,
    pose: str | Path | None = None,
    mask: str | Path | None = None,
    max_elements: int = MAX_ELEMENTS,
) -> ScanSet:
    """A one-view pinhole :class:`ScanSet` from a depth image and its camera file (default: the
    image's path with the suffix ``.json``), posed by ``pose`` (a pose file, which overrides
    the camera file's pose) and restricted to the non-zero pixels of ``mask`` (a PNG); an image
    of more than ``max_elements`` pixels is refused before it is decoded."""
    path = Path(path)
    camera_path = Path(camera) if camera is not None else path.with_suffix(".json")
    cam = read_camera(camera_path)
    T = read_pose(pose) if pose is not None else cam.T_world_sensor
    depth, step = _read_depth(path, cam.depth_scale, max_elements=max_elements)
    h, w = depth.shape
    if cam.size is not None and cam.size != (w, h):
        raise SensingError(
            f"{camera_path}: the camera's image is {cam.size[0]} x {cam.size[1]} pixels (width "
            f"x height), the depth image {path} {w} x {h}; accepted: the same size"
        )
    if mask is not None:
        depth[~read_mask(mask, (h, w), max_elements=max_elements)] = np.nan
        if not np.isfinite(depth).any():
            raise SensingError(f"{mask}: the mask keeps no valid pixel of {path}")
    try:
        view = RangeScan(
            depth=depth,
            T_world_sensor=np.eye(4) if T is None else T,
            intrinsics=cam.intrinsics,
            depth_step=step,
        )
    except SensingError as error:
        raise SensingError(f"{camera_path}: {error}") from None
    return ScanSet((view,), source=f"depth image {path.name}")
