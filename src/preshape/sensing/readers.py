"""Reading any input of the sensing stage by its file extension.

``read_input(path, **options)`` returns a :class:`ScanSet` for scan files (``.npz``), depth
images (``.png``, ``.npy`` with a camera file), scenes (a scene ``.json``, a ``.conf``),
range-grid PLYs (:mod:`preshape.sensing.rangegrid`) and meshes (scanned by the simulated
striper with its defaults unless options say otherwise), and a :class:`PointCloud` for point
clouds (``.pcd``, and ``.ply`` without faces or range grid; a ``.ply`` with faces is a mesh).
``read_cloud`` fuses scan sets, giving the points with normals that segmentation takes for any
input.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, check_count
from preshape.sensing.camera import read_pose
from preshape.sensing.cloudfile import (
    check_vertices,
    ply_has_faces,
    ply_header,
    read_pcd,
    read_ply,
)
from preshape.sensing.depthimage import read_depth_image
from preshape.sensing.fusion import fuse
from preshape.sensing.rangegrid import has_range_grid, read_range_grid
from preshape.sensing.scan import PointCloud, ScanSet
from preshape.sensing.scanfile import read_scanset
from preshape.sensing.scene import read_conf, read_scene, upright
from preshape.sensing.striper import scan_mesh

#: Mesh formats handed to trimesh.
MESH_EXTENSIONS = (".stl", ".obj", ".off", ".glb", ".gltf")


def load_mesh(path: str | Path, *, max_elements: int = MAX_ELEMENTS) -> trimesh.Trimesh:
    """A triangle mesh (metres) read by trimesh; a scene's geometry is concatenated.

    Refused: a file trimesh cannot read, no faces, more than ``max_elements`` vertices or
    faces (a PLY's header is checked before its data is read), a vertex that is not finite,
    a face naming a vertex that does not exist, or faces that all have zero area.
    """
    path = Path(path)
    try:
        if not path.is_file():
            raise SensingError(f"{path}: " + ("not a file" if path.exists() else "no such file"))
    except OSError as error:  # a name too long for the file system, say
        raise SensingError(f"{path}: cannot be read ({error.strerror or error})") from None
    if path.suffix.lower() == ".ply":
        ply_has_faces(path, max_elements=max_elements)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as error:  # trimesh's loaders raise many kinds on malformed files
        raise SensingError(f"{path}: not a readable mesh ({error})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SensingError(f"{path}: holds no triangle faces; accepted: a triangle mesh")
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise SensingError(
            f"{path}: vertices {vertices.shape} and faces {faces.shape}; accepted: (N, 3) "
            "vertices and (F, 3) triangles"
        )
    for name, count in (("vertices", len(vertices)), ("faces", len(faces))):
        check_count(count, what=name, path=path, error=SensingError, max_elements=max_elements)
    check_vertices(path, vertices)
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise SensingError(
            f"{path}: a face names vertex {int(faces.min() if faces.min() < 0 else faces.max())}"
            f"; accepted: indices 0 to {len(vertices) - 1}"
        )
    # trimesh's processing (merging duplicate vertices), as its default load does, runs only
    # once the indices are known to be good.
    with np.errstate(divide="ignore", invalid="ignore"):  # zero-area faces have no normal
        mesh.process()
    if len(mesh.faces) == 0 or not mesh.area > 0:
        raise SensingError(f"{path}: every face has zero area; accepted: a triangle mesh")
    return mesh


def _read_mesh(path: Path, *, max_elements: int = MAX_ELEMENTS, **options: Any) -> ScanSet:
    options.setdefault("source", f"mesh {path.name}")
    return scan_mesh(load_mesh(path, max_elements=max_elements), **options)


def _read_ply(
    path: Path,
    *,
    max_elements: int = MAX_ELEMENTS,
    k: int = 16,
    viewpoint: ArrayLike | None = None,
    pose: str | Path | None = None,
    up: ArrayLike | None = None,
    **options: Any,
) -> ScanSet | PointCloud:
    grid = has_range_grid(ply_header(path, max_elements=max_elements))
    if (pose is not None or up is not None) and not grid:
        raise SensingError(f"{path}: pose and up are for a PLY with a range_grid")
    if ply_has_faces(path, max_elements=max_elements):
        return _read_mesh(path, max_elements=max_elements, **options)
    if grid:
        given = sorted({*options, *(["viewpoint"] if viewpoint is not None else [])})
        if given:
            raise SensingError(
                f"{path}: a range-grid PLY takes no option {', '.join(given)}; accepted: pose, "
                "up, max_elements"
            )
        T = None if pose is None else read_pose(pose)
        view = read_range_grid(path, T_world_file=T, max_elements=max_elements)
        scans = ScanSet((view,), source=f"range grid {path.name}")
        return scans if up is None else upright(scans, up)
    if options:
        raise SensingError(
            f"{path}: a point cloud takes no option {', '.join(sorted(options))}; "
            "accepted: k, viewpoint, max_elements"
        )
    return read_ply(path, k=k, viewpoint=viewpoint, max_elements=max_elements)


def _read_npz(path: Path, *, max_elements: int = MAX_ELEMENTS) -> ScanSet:
    return read_scanset(path, max_elements=max_elements)


READERS: dict[str, Callable[..., ScanSet | PointCloud]] = {
    ".npz": _read_npz,
    ".json": read_scene,
    ".conf": read_conf,
    ".png": read_depth_image,
    ".npy": read_depth_image,
    ".pcd": read_pcd,
    ".ply": _read_ply,
    **dict.fromkeys(MESH_EXTENSIONS, _read_mesh),
}


def read_input(path: str | Path, **options: Any) -> ScanSet | PointCloud:
    """Read ``path`` with the reader registered for its extension (see :data:`READERS`).

    Options go to that reader: ``camera=``, ``pose=`` and ``mask=`` for a depth image,
    ``pose=`` and ``up=`` for a range-grid PLY, ``up=`` for a scene, ``k=``/``viewpoint=`` for
    a point cloud, :func:`~preshape.sensing.striper.scan_mesh` options for a mesh, and to
    every reader ``max_elements=`` (default :data:`~preshape.files.MAX_ELEMENTS`): the most
    pixels, points, vertices or faces a file may declare, checked before its data is read.
    """
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise SensingError(
            f"{path}: unknown input extension '{path.suffix}'; accepted: "
            + ", ".join(sorted(READERS))
        )
    accepted = _options(reader)
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise SensingError(
            f"{path}: a {path.suffix} input takes no option {', '.join(unknown)}; accepted: "
            + ", ".join(sorted(accepted))
        )
    return reader(path, **options)


#: What a mesh reader's ``**options`` may hold: the striper's options.
_MESH_OPTIONS = frozenset(inspect.signature(scan_mesh).parameters) - {"mesh"}


def _options(reader: Callable[..., Any]) -> set[str]:
    """The keyword options ``reader`` takes; a ``**options`` of its is passed to the striper."""
    names: set[str] = set()
    for parameter in inspect.signature(reader).parameters.values():
        if parameter.kind is parameter.VAR_KEYWORD:
            names |= _MESH_OPTIONS
        elif parameter.name != "path":
            names.add(parameter.name)
    return names


def read_cloud(path: str | Path, **options: Any) -> PointCloud:
    """:func:`read_input`, with scan sets (scans, depth images, meshes) fused into points."""
    data = read_input(path, **options)
    return fuse(data) if isinstance(data, ScanSet) else data
