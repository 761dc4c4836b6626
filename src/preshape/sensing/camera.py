"""Camera files as depth cameras' tools write them: pinhole intrinsics and the camera's pose.

Intrinsics (:func:`read_camera`, chosen by extension, and for ``.json`` by content):

- the package's camera JSON (``.json`` with ``fx``; see :mod:`preshape.sensing.depthimage`),
  which holds the pose ``T_world_camera`` too;
- an ``.intr`` file (Berkeley AUTOLAB's, also ``.json`` with ``_fx``): a JSON object with
  ``_fx, _fy, _cx, _cy`` (pixels), and optional ``_width, _height`` (pixels), ``_skew`` (must
  be 0) and ``_frame`` (a name, not used); other keys (``_K``) are ignored;
- a ROS ``sensor_msgs/CameraInfo`` YAML (``.yaml``, ``.yml``), in camera_calibration's form
  (``image_width``, ``image_height``, ``camera_matrix: {rows: 3, cols: 3, data: [9]}``,
  ``distortion_coefficients: {..., data: [...]}``) or the message's (``width``, ``height``,
  ``K`` or ``k``, ``D`` or ``d``). The matrix must be ``[fx 0 cx; 0 fy cy; 0 0 1]``.
  Distortion must be absent or all zero: a non-zero one is refused (undistort the image
  first), since the pinhole back-projection here has none. ``R`` and ``P`` are not used.

A non-zero skew is refused for the same reason. An image size the file states must be the
depth image's (checked by the depth image reader).

Poses (:func:`read_pose`), camera to world, ``T_world_sensor`` (4 x 4, metres):

- JSON (``.json``): a bare 4 x 4 list of rows, or ``{"T_world_sensor": 4 x 4}``;
- ``.tf`` text: line 1 the from-frame (the camera), line 2 the to-frame (the world), line 3
  the translation ``t`` (m), lines 4-6 the rows of the rotation ``R``, so that
  ``p_world = R p_camera + t``. The frames' names are not checked.

Every pose must be a proper rigid transform (:func:`~preshape.sensing.scan.check_transform`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import SensingError
from preshape.files import check_document, finite_number, read_json, read_text, shown
from preshape.sensing.scan import Intrinsics, check_transform

#: Largest image side (pixels) a camera file may state.
MAX_IMAGE_SIDE = 1 << 16
#: Finest depth unit of a PNG (m): a micrometre.
MIN_DEPTH_SCALE = 1e-6
#: Default depth unit of a PNG (m): a millimetre.
DEFAULT_DEPTH_SCALE = 1e-3
#: Largest skew or distortion coefficient taken as zero.
ZERO = 1e-12

CAMERA_EXTENSIONS = (".json", ".intr", ".yaml", ".yml")
POSE_EXTENSIONS = (".json", ".tf")


@dataclass(frozen=True, eq=False)
class Camera:
    """What a camera file gives.

    Attributes:
        intrinsics: pinhole intrinsics (pixels).
        T_world_sensor: (4, 4) float, camera to world, or None when the file has no pose.
        size: (width, height) of the image in pixels when the file states it, else None.
        depth_scale: metres per unit of a 16-bit PNG depth.
    """

    intrinsics: Intrinsics
    T_world_sensor: FloatArray | None = None
    size: tuple[int, int] | None = None
    depth_scale: float = DEFAULT_DEPTH_SCALE


def read_camera(path: str | Path) -> Camera:
    """The camera of a camera JSON, ``.intr`` or CameraInfo YAML file (see the module)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return _camera_info(path)
    if suffix not in (".json", ".intr"):
        raise SensingError(
            f"{path}: unknown camera file extension '{path.suffix}'; accepted: "
            + ", ".join(CAMERA_EXTENSIONS)
        )
    data = read_json(path, error=SensingError, what="camera file")
    if not isinstance(data, dict):
        raise SensingError(f"{path}: the camera file must hold a JSON object")
    if suffix == ".intr" or "_fx" in data:
        return _intr(path, data)
    return _camera_json(path, data)


def _camera_json(path: Path, data: dict[str, Any]) -> Camera:
    missing = [key for key in ("fx", "fy", "cx", "cy", "T_world_camera") if key not in data]
    if missing:
        raise SensingError(f"{path}: camera file lacks {', '.join(missing)}")
    scale = number(path, "depth_scale", data.get("depth_scale", DEFAULT_DEPTH_SCALE))
    if not MIN_DEPTH_SCALE <= scale <= 1.0:
        raise SensingError(
            f"{path}: 'depth_scale' must be in [{MIN_DEPTH_SCALE:g}, 1] m per PNG unit, got {scale}"
        )
    return Camera(
        intrinsics=_intrinsics(path, *(data[key] for key in ("fx", "fy", "cx", "cy"))),
        T_world_sensor=pose_matrix(data["T_world_camera"], where=f"{path}: 'T_world_camera'"),
        depth_scale=scale,
    )


def _intr(path: Path, data: dict[str, Any]) -> Camera:
    missing = [key for key in ("_fx", "_fy", "_cx", "_cy") if key not in data]
    if missing:
        raise SensingError(f"{path}: .intr file lacks {', '.join(missing)}")
    skew = number(path, "_skew", data.get("_skew", 0.0))
    _refuse_skew(path, "_skew", skew)
    size = None
    if "_width" in data or "_height" in data:
        size = (
            _side(path, "_width", data.get("_width")),
            _side(path, "_height", data.get("_height")),
        )
    return Camera(
        intrinsics=_intrinsics(path, *(data[key] for key in ("_fx", "_fy", "_cx", "_cy"))),
        size=size,
    )


def _camera_info(path: Path) -> Camera:
    import yaml

    text = read_text(path, error=SensingError, what="camera file")
    try:
        # Anchors and aliases let a few bytes expand without bound: no calibration uses them.
        if any(isinstance(token, yaml.AliasToken) for token in yaml.scan(text)):
            raise SensingError(f"{path}: YAML aliases are not read; write the values out")
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise SensingError(f"{path}: not readable YAML ({error})") from None
    except RecursionError:
        raise SensingError(f"{path}: nested too deeply") from None
    check_document(data, error=SensingError, where=f"camera file {str(path)!r}")
    if not isinstance(data, dict):
        raise SensingError(f"{path}: a CameraInfo YAML must hold a mapping")
    K = _matrix(path, data, names=("camera_matrix", "K", "k"), size=9)
    if K is None:
        raise SensingError(
            f"{path}: CameraInfo lacks the camera matrix; accepted: camera_matrix: "
            "{rows: 3, cols: 3, data: [9 numbers]} or K: [9 numbers]"
        )
    D = _matrix(path, data, names=("distortion_coefficients", "D", "d"), size=None)
    if D is not None and np.any(np.abs(D) > ZERO):
        model = data.get("distortion_model", "plumb_bob")
        raise SensingError(
            f"{path}: distortion ({shown(model)}) {shown(D.tolist())} is not zero; accepted: "
            "no or zero distortion (undistort the depth image first)"
        )
    _refuse_skew(path, "K[0][1]", float(K[1]))
    if np.any(np.abs(K[[3, 6, 7]]) > ZERO) or abs(K[8] - 1.0) > ZERO:
        raise SensingError(
            f"{path}: camera matrix rows 2 and 3 must be [0, fy, cy] and [0, 0, 1], got "
            f"{K[3:].tolist()}"
        )
    size = None
    keys = ("image_width", "image_height") if "image_width" in data else ("width", "height")
    if any(key in data for key in keys):
        size = (_side(path, keys[0], data.get(keys[0])), _side(path, keys[1], data.get(keys[1])))
    return Camera(intrinsics=_intrinsics(path, K[0], K[4], K[2], K[5]), size=size)


def _matrix(
    path: Path, data: dict[str, Any], *, names: tuple[str, ...], size: int | None
) -> FloatArray | None:
    """The numbers of the first of ``names`` in ``data`` (a list, or a ``{rows, cols, data}``
    mapping), ``size`` of them when given; None when none of the names is there."""
    name = next((n for n in names if n in data), None)
    if name is None:
        return None
    value = data[name]
    if isinstance(value, dict):
        rows, cols = value.get("rows"), value.get("cols")
        value = value.get("data")
        if isinstance(value, list) and (
            not isinstance(rows, int) or not isinstance(cols, int) or rows * cols != len(value)
        ):
            raise SensingError(
                f"{path}: '{name}' rows x cols ({shown(rows)} x {shown(cols)}) must be the "
                f"length of its data ({len(value)})"
            )
    if not isinstance(value, list) or (size is not None and len(value) != size):
        raise SensingError(
            f"{path}: '{name}' must be a list of {size or 'some'} numbers, got {shown(value)}"
        )
    return np.array([number(path, f"{name}[{i}]", v) for i, v in enumerate(value)])


def _intrinsics(path: Path, fx: object, fy: object, cx: object, cy: object) -> Intrinsics:
    names = ("fx", "fy", "cx", "cy")
    values = [number(path, key, v) for key, v in zip(names, (fx, fy, cx, cy), strict=True)]
    try:
        return Intrinsics(*values)
    except SensingError as error:
        raise SensingError(f"{path}: {error}") from None


def _refuse_skew(path: Path, key: str, skew: float) -> None:
    if abs(skew) > ZERO:
        raise SensingError(
            f"{path}: '{key}' (skew) is {skew:g}; accepted: 0 (the pinhole model here has no skew)"
        )


def _side(path: Path, key: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_IMAGE_SIDE:
        raise SensingError(
            f"{path}: '{key}' must be a whole number of pixels in [1, {MAX_IMAGE_SIDE}], "
            f"got {shown(value)}"
        )
    return value


def number(path: str | Path, key: str, value: object) -> float:
    """``value`` as a finite float, else a SensingError naming ``path`` and ``key``."""
    result = finite_number(value)
    if result is None:
        raise SensingError(f"{path}: '{key}' must be a finite number, got {shown(value)}")
    return result


def pose_matrix(value: object, *, where: str) -> FloatArray:
    """A document's 4 x 4 list of rows as a checked rigid transform; ``where`` names it."""
    if not (
        isinstance(value, list)
        and len(value) == 4
        and all(isinstance(row, list) and len(row) == 4 for row in value)
    ):
        raise SensingError(f"{where} must be a 4x4 array of numbers (4 rows of 4)")
    T = np.array(
        [
            [number(where, f"[{i}][{j}]", v) for j, v in enumerate(row)]
            for i, row in enumerate(value)
        ]
    )
    return rigid(T, where=where)


#: How far from orthonormal a written pose's rotation may be: files round to 6 decimals.
POSE_TOLERANCE = 1e-5


def rigid(T: FloatArray, *, where: str) -> FloatArray:
    """``T`` (4, 4) checked to be a rigid transform within :data:`POSE_TOLERANCE`, its rotation
    made the nearest orthonormal one (so that every later check, at 1e-6, holds)."""
    try:
        check_transform("the pose", T, tolerance=POSE_TOLERANCE)
    except SensingError as error:
        raise SensingError(f"{where}: {error}") from None
    u, _, vt = np.linalg.svd(T[:3, :3])
    out = T.copy()
    out[:3, :3] = u @ vt
    return out


def read_pose(path: str | Path) -> FloatArray:
    """The camera-to-world pose (4, 4) of a JSON or ``.tf`` file (see the module)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".tf":
        return _read_tf(path)
    if suffix != ".json":
        raise SensingError(
            f"{path}: unknown pose file extension '{path.suffix}'; accepted: "
            + ", ".join(POSE_EXTENSIONS)
        )
    data = read_json(path, error=SensingError, what="pose file")
    if isinstance(data, dict):
        if "T_world_sensor" not in data:
            raise SensingError(
                f'{path}: a pose JSON must be a 4x4 list or {{"T_world_sensor": 4x4}}'
            )
        return pose_matrix(data["T_world_sensor"], where=f"{path}: 'T_world_sensor'")
    return pose_matrix(data, where=str(path))


_TF_LINES = ("from-frame", "to-frame", "translation", "rotation row 1", "row 2", "row 3")


def _read_tf(path: Path) -> FloatArray:
    lines = read_text(path, error=SensingError, what="pose file").strip().splitlines()
    if len(lines) != len(_TF_LINES):
        raise SensingError(
            f"{path}: a .tf file has {len(_TF_LINES)} lines ({', '.join(_TF_LINES)}), "
            f"got {len(lines)}"
        )
    T = np.eye(4)
    for row, (name, line) in enumerate(zip(_TF_LINES[2:], lines[2:], strict=True)):
        words = line.split()
        values = [text_number(w) for w in words]
        if len(values) != 3 or None in values:
            raise SensingError(
                f"{path}: line {row + 3} ({name}) must be 3 finite numbers, got {line[:80]!r}"
            )
        if row == 0:
            T[:3, 3] = values
        else:
            T[row - 1, :3] = values
    return rigid(T, where=str(path))


def text_number(word: str) -> float | None:
    """The finite number a word of a text file spells, else None."""
    try:
        return finite_number(float(word))
    except ValueError:
        return None
