"""Objects for the simulator: a mesh as convex pieces with a mass, in its pose on the ground.

A mesh made of several bodies is split into them; a body that is convex is taken as its convex
hull and a concave one is decomposed with CoACD. A collision mesh, when given, is split into
its bodies, each taken as convex (a union of convex pieces, as V-HACD writes them). The mass
comes from the caller or a manifest, else from a density of 500 kg/m³.

Manifest: ``manifest.json`` in the mesh's folder or its parent,
``{"objects": [{"mesh": "dir/mesh.ply", "collision": "dir/collision.stl", "mass_kg": 0.5}, ...]}``
with paths relative to the manifest; ``collision`` and ``mass_kg`` are optional.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from scipy.spatial import QhullError

from preshape.errors import SensingError, SimError
from preshape.hand.model import FloatArray
from preshape.sensing.readers import load_mesh
from preshape.sensing.scenes import scene_names, scene_object

#: Density (kg/m³) of an object whose mass is not known.
DEFAULT_DENSITY = 500.0
#: CoACD's concavity threshold for concave bodies (its default).
COACD_THRESHOLD = 0.05
#: Smallest volume (m³) kept as a piece: 1 mm³, below it a piece is a sliver.
MIN_PIECE_VOLUME = 1e-9


@dataclass(frozen=True, eq=False)
class SimObject:
    """An object ready to simulate: ``pieces``, convex meshes in the world frame (metres) at
    rest on the ground, and its ``mass`` (kg)."""

    name: str
    pieces: tuple[trimesh.Trimesh, ...]
    mass: float

    @property
    def volume(self) -> float:
        """Sum of the pieces' volumes (m³)."""
        return float(sum(piece.volume for piece in self.pieces))


def _hull(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    """The convex hull, or None for a body too flat to enclose a volume."""
    if len(mesh.vertices) < 4 or np.ptp(mesh.vertices, axis=0).min() <= 0.0:
        return None
    try:
        hull: trimesh.Trimesh = mesh.convex_hull
    except QhullError:
        return None
    return hull


def _decompose(body: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(body.vertices), np.asarray(body.faces)),
        threshold=COACD_THRESHOLD,
        seed=0,
    )
    hulls = (_hull(trimesh.Trimesh(vertices, faces)) for vertices, faces in parts)
    return [hull for hull in hulls if hull is not None]


def convex_pieces(
    mesh: trimesh.Trimesh, *, collision: trimesh.Trimesh | None = None
) -> tuple[trimesh.Trimesh, ...]:
    """Convex pieces of ``mesh`` (or of ``collision``, taken as a union of convex bodies)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # flat slivers have no centre of mass
        return _convex_pieces(mesh, collision)


def _convex_pieces(
    mesh: trimesh.Trimesh, collision: trimesh.Trimesh | None
) -> tuple[trimesh.Trimesh, ...]:
    pieces: list[trimesh.Trimesh | None] = []
    if collision is not None:
        pieces = [_hull(body) for body in collision.split(only_watertight=False)]
    else:
        for body in mesh.split(only_watertight=False):
            hull = _hull(body)
            if hull is None:
                continue
            convex = body.is_watertight and body.volume >= hull.volume * (1.0 - 1e-3)
            pieces.extend([hull] if convex else _decompose(body))
    kept = tuple(p for p in pieces if p is not None and p.volume > MIN_PIECE_VOLUME)
    if not kept:
        raise SimError(
            "object mesh: no piece with a volume above 1 mm³; accepted: a mesh enclosing a volume"
        )
    return kept


def make_object(
    mesh: trimesh.Trimesh,
    *,
    name: str,
    T_world_object: FloatArray | None = None,
    mass: float | None = None,
    collision: trimesh.Trimesh | None = None,
    density: float = DEFAULT_DENSITY,
) -> SimObject:
    """The object of ``mesh`` (object frame, metres) moved by ``T_world_object`` (4, 4).

    ``collision`` is in the same frame as ``mesh``; ``mass`` kg, else ``density`` kg/m³ times
    the pieces' volume.
    """
    if mass is not None and not (np.isfinite(mass) and mass > 0.0):
        raise SimError(f"object mass: expected a positive number of kilograms, got {mass!r}")
    if not np.all(np.isfinite(mesh.vertices)) or len(mesh.faces) == 0:
        raise SimError(f"object {name!r}: expected a triangle mesh with finite vertices")
    T = np.eye(4) if T_world_object is None else np.asarray(T_world_object, dtype=float)
    pieces = tuple(
        piece.copy().apply_transform(T) for piece in convex_pieces(mesh, collision=collision)
    )
    volume = float(sum(piece.volume for piece in pieces))
    return SimObject(name, pieces, float(mass) if mass is not None else density * volume)


def read_manifest(folder: Path) -> list[dict[str, Any]] | None:
    """The entries of ``folder``'s ``manifest.json`` (see the module docstring), each with a
    ``mesh``; None when the folder has no manifest."""
    path = folder / "manifest.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise SimError(f"manifest {str(path)!r} cannot be read: {error}") from None
    entries = data.get("objects") if isinstance(data, dict) else None
    shape = '{"objects": [{"mesh": PATH, "collision": PATH, "mass_kg": KG}, ...]}'
    if not isinstance(entries, list):
        raise SimError(f"manifest {str(path)!r} must be {shape}")
    bad = [i for i, e in enumerate(entries) if not (isinstance(e, dict) and "mesh" in e)]
    if bad:
        raise SimError(
            f"manifest {str(path)!r} must be {shape}: objects[{bad[0]}] is {entries[bad[0]]!r}"
        )
    return entries


def _manifest_entry(path: Path) -> tuple[dict[str, Any], Path] | None:
    target = path.resolve()
    for folder in (path.parent, path.parent.parent):
        for entry in read_manifest(folder) or ():
            if (folder / str(entry["mesh"])).resolve() == target:
                return entry, folder
    return None


def load_object(
    source: str | Path,
    *,
    T_world_object: FloatArray | None = None,
    mass: float | None = None,
) -> SimObject:
    """The object of a built-in scene name or a mesh file, in the pose ``T_world_object``.

    A scene is rebuilt from ``preshape.sensing.scenes`` (already in the world). A mesh file's
    collision mesh and mass come from its manifest when it has one (see the module docstring);
    an explicit ``mass`` wins.
    """
    if isinstance(source, str) and source in scene_names():
        return make_object(scene_object(source).mesh, name=source, mass=mass)
    path = Path(source)
    if not path.is_file():
        raise SimError(
            f"object {str(source)!r}: no such file, and not a built-in scene "
            f"({', '.join(scene_names())})"
        )
    try:
        mesh = load_mesh(path)
        found = _manifest_entry(path)
        collision = None
        if found is not None:
            entry, folder = found
            if entry.get("collision"):
                collision = load_mesh(folder / str(entry["collision"]))
            if mass is None and entry.get("mass_kg") is not None:
                mass = float(entry["mass_kg"])
    except SensingError as error:
        raise SimError(f"object {str(source)!r}: {error}") from None
    return make_object(
        mesh, name=path.stem, T_world_object=T_world_object, mass=mass, collision=collision
    )
