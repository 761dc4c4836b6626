"""Scenes of several views: a scene JSON, and a Stanford ``.conf`` of registered range grids.

A **scene JSON** is an object with a ``views`` list (what tells it from a camera or hand
JSON; an optional ``"schema": "preshape.scene/1"`` must be that)::

    {"schema": "preshape.scene/1",
     "views": [{"file": "depth_0.npy", "camera": "cam.intr", "pose": "cam.tf",
                "mask": "mask_0.png"},
               {"file": "bun000.ply", "T_world_sensor": [[1, 0, 0, 0], ...]},
               {"file": "bun.conf"}],
     "up": [0, 1, 0]}

Each view's ``file`` is a depth image (``.png``, ``.npy``; ``camera`` required, ``pose`` a
pose file or ``T_world_sensor`` a 4 x 4 inline, optional ``mask``), a PLY with a
``range_grid``, a scan file (``.npz``) or a ``.conf``; for the last three ``pose`` or
``T_world_sensor`` places the file's frame in the world. A pose given here overrides the
camera file's. Paths are relative to the scene file and must stay inside its folder. The
views are numbered 0, 1, ... in the order listed (a scan file or ``.conf`` gives its views in
its order). Point clouds without a grid are not taken: a scene is range views.

``up`` (optional, a vector in the world the poses give) turns the scene so that ``up`` is +z
(the smallest rotation) and moves it so that its lowest point is at z = 0, the table: the
bunny's scans have +y up. Without it the poses are the world's.

A **.conf** (the Stanford scanning repository's) has lines ``bmesh FILE tx ty tz qx qy qz
qw``, each placing a range-grid PLY (relative to the ``.conf``); other lines (``camera``) are
ignored. A point ``p`` of the file maps to ``R(q)^T p + t``: measured on the bunny, the views
then register (median nearest-neighbour distance 0.33-0.51 mm between four of the six pairs
of neighbouring views, the other two overlapping little), while ``R(q) p + t`` leaves them
18-55 mm apart.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from preshape.arrays import FloatArray
from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, finite_number, inside, read_json, read_text, shown
from preshape.sensing.camera import pose_matrix, read_pose, text_number
from preshape.sensing.depthimage import read_depth_image
from preshape.sensing.rangegrid import read_range_grid
from preshape.sensing.scan import RangeScan, ScanSet
from preshape.sensing.scanfile import MAX_VIEWS, read_scanset

SCHEMA = "preshape.scene/1"
_VIEW_KEYS = frozenset({"file", "camera", "pose", "T_world_sensor", "mask"})


def is_scene(data: object) -> bool:
    """Whether a parsed JSON document is a scene (an object with ``views``)."""
    return isinstance(data, dict) and "views" in data


def read_scene(
    path: str | Path, *, up: ArrayLike | None = None, max_elements: int = MAX_ELEMENTS
) -> ScanSet:
    """The views of a scene JSON as one :class:`ScanSet` (see the module); ``up`` (3,) when
    given replaces the file's ``up``."""
    path = Path(path)
    where = f"scene file {str(path)!r}"
    data = read_json(path, error=SensingError, what="scene file")
    if not is_scene(data):
        raise SensingError(
            f"{where}: a JSON input must be a scene, an object with a 'views' list; a camera "
            "JSON is given with --camera beside its depth image"
        )
    if data.get("schema", SCHEMA) != SCHEMA:
        raise SensingError(f"{where}: schema {shown(data['schema'])}; accepted: {SCHEMA!r}")
    entries = data["views"]
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_VIEWS:
        raise SensingError(f"{where}: 'views' must be a list of 1 to {MAX_VIEWS} views")
    views: list[RangeScan] = []
    for i, entry in enumerate(entries):
        views.extend(_view(path, entry, f"{where}: views[{i}]", max_elements=max_elements))
    scans = _numbered(views, source=f"scene {path.name}")
    given = data.get("up") if up is None else up
    return scans if given is None else upright(scans, given, where=f"{where}: 'up'")


@contextmanager
def _naming(where: str) -> Iterator[None]:
    """Errors of the files a scene names, prefixed with the scene's place that names them."""
    try:
        yield
    except SensingError as error:
        raise SensingError(f"{where}: {error}") from None


def _view(path: Path, entry: object, where: str, *, max_elements: int) -> list[RangeScan]:
    if not isinstance(entry, dict) or "file" not in entry:
        raise SensingError(f"{where} must be an object with 'file', got {shown(entry)}")
    unknown = sorted(set(entry) - _VIEW_KEYS)
    if unknown:
        raise SensingError(
            f"{where}: unknown key {', '.join(unknown)}; accepted: {', '.join(sorted(_VIEW_KEYS))}"
        )
    if "pose" in entry and "T_world_sensor" in entry:
        raise SensingError(f"{where}: give 'pose' or 'T_world_sensor', not both")
    folder = path.parent

    def file(key: str) -> Path:
        return inside(folder, entry[key], f"{where}.{key}", error=SensingError, of="the scene file")

    def optional(key: str) -> Path | None:  # null is the same as absent
        return None if entry.get(key) is None else file(key)

    name, pose_file = file("file"), optional("pose")
    suffix = name.suffix.lower()
    if suffix not in (".png", ".npy", ".ply", ".npz", ".conf"):
        raise SensingError(
            f"{where}.file: {name.name}; accepted: a depth image (.png, .npy), a range-grid "
            ".ply, a scan file (.npz) or a .conf"
        )
    if suffix not in (".png", ".npy"):
        for key in ("camera", "mask"):
            if key in entry:
                raise SensingError(f"{where}: '{key}' is for a depth image, not a {suffix} file")
    elif entry.get("camera") is None:
        raise SensingError(f"{where}: a depth image needs 'camera', its camera file")
    T: FloatArray | None = None
    if "T_world_sensor" in entry:
        T = pose_matrix(entry["T_world_sensor"], where=f"{where}.T_world_sensor")
    with _naming(where):
        if pose_file is not None:
            T = read_pose(pose_file)
        if suffix in (".png", ".npy"):
            scans = read_depth_image(
                name, file("camera"), mask=optional("mask"), max_elements=max_elements
            )
            # A pose given here is the camera's and overrides the camera file's.
            return [_posed(v, T) if T is not None else v for v in scans.views]
        if suffix == ".ply":
            return [read_range_grid(name, T_world_file=T, max_elements=max_elements)]
        read = read_scanset if suffix == ".npz" else read_conf
        views = read(name, max_elements=max_elements).views
    return list(views) if T is None else [_posed(v, T @ v.T_world_sensor) for v in views]


def _posed(view: RangeScan, T: FloatArray, view_id: int | None = None) -> RangeScan:
    """``view`` with the pose ``T`` (and the id ``view_id``, default its own)."""
    return RangeScan(
        depth=view.depth,
        T_world_sensor=T,
        pixel_size=view.pixel_size,
        depth_step=view.depth_step,
        view_id=view.view_id if view_id is None else view_id,
        intrinsics=view.intrinsics,
        origin=view.origin,
        labels=view.labels,
        depth_min=view.depth_min,
    )


def _numbered(views: list[RangeScan], *, source: str) -> ScanSet:
    return ScanSet(
        tuple(_posed(v, v.T_world_sensor, view_id=i) for i, v in enumerate(views)), source=source
    )


def _vector(value: object, where: str) -> FloatArray:
    numbers = (
        [finite_number(v) for v in value] if isinstance(value, list | tuple | np.ndarray) else []
    )
    if len(numbers) != 3 or None in numbers or not np.linalg.norm(np.array(numbers, float)) > 0:
        raise SensingError(f"{where} must be 3 finite numbers, not all zero, got {shown(value)}")
    vector = np.array(numbers, dtype=np.float64)
    return vector / np.linalg.norm(vector)


def upright(scans: ScanSet, up: object, *, where: str = "up") -> ScanSet:
    """``scans`` turned by the smallest rotation taking the direction ``up`` (3 numbers, not
    all zero) to +z, and moved so that its lowest valid point is at z = 0; ``where`` names
    ``up`` in the error a bad one raises."""
    u = _vector(up, where)
    z = np.array([0.0, 0.0, 1.0])
    axis, cos = np.cross(u, z), float(u @ z)
    if np.linalg.norm(axis) < 1e-12:  # up is +z or -z: none, or a half turn about x
        R = np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + K + K @ K / (1.0 + cos)
    T = np.eye(4)
    T[:3, :3] = R
    heights = [(v.points_world()[v.valid] @ R.T)[:, 2] for v in scans.views]
    lowest = min(float(h.min()) for h in heights if len(h))
    T[2, 3] = -lowest
    return ScanSet(
        tuple(_posed(v, T @ v.T_world_sensor) for v in scans.views),
        T_world_object=scans.T_world_object,
        source=scans.source,
    )


def read_conf(
    path: str | Path, *, up: ArrayLike | None = None, max_elements: int = MAX_ELEMENTS
) -> ScanSet:
    """The range-grid PLYs a ``.conf`` lists, registered (see the module), as one
    :class:`ScanSet`; turned so that ``up`` (3,) is +z when given."""
    path = Path(path)
    views: list[RangeScan] = []
    text = read_text(path, error=SensingError, what="scene file")
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split()
        if not words or words[0] != "bmesh":
            continue
        where = f"{path}: line {number}"
        values = [text_number(w) for w in words[2:]]
        if len(words) != 9 or None in values:
            raise SensingError(
                f"{where}: expected 'bmesh FILE tx ty tz qx qy qz qw' (7 finite numbers), "
                f"got {line.strip()[:80]!r}"
            )
        t, q = np.array(values[:3], dtype=np.float64), np.array(values[3:], dtype=np.float64)
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            raise SensingError(f"{where}: the quaternion {q.tolist()} is not of unit length")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(q).as_matrix().T  # scipy's order: x, y, z, w
        T[:3, 3] = t
        if len(views) >= MAX_VIEWS:
            raise SensingError(f"{path}: more than {MAX_VIEWS} views")
        name = inside(path.parent, words[1], where, error=SensingError, of="the .conf")
        with _naming(where):
            views.append(read_range_grid(name, T_world_file=T, max_elements=max_elements))
    if not views:
        raise SensingError(f"{path}: no 'bmesh FILE tx ty tz qx qy qz qw' line")
    scans = _numbered(views, source=f"scans {path.name}")
    return scans if up is None else upright(scans, up)
