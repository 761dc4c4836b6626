"""Objects for the simulator: a mesh as convex pieces with a mass, in its pose on the ground.

A mesh made of several bodies is split into them; a body that is convex is taken as its convex
hull and a concave one is decomposed with CoACD. A collision mesh, when given, is split into
its bodies, each taken as convex (a union of convex pieces, as V-HACD writes them). The mass
comes from the caller or a manifest, else from a density of 500 kg/m³.

Manifest: ``manifest.json`` in the mesh's folder or its parent,
``{"objects": [{"name": "thing", "mesh": "dir/mesh.ply", "collision": "dir/collision.stl",
"mass_kg": 0.5}, ...]}`` with paths relative to the manifest, which must lie inside its folder
(after following symbolic links); ``name`` (a string; default: the mesh's folder, else its file
name without suffix), ``collision`` and ``mass_kg`` (a positive number) are optional, null is
the same as absent, and other keys are ignored. :func:`read_manifest` checks all of it for the
simulator and the benchmark alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import QhullError

from preshape.arrays import FloatArray
from preshape.errors import SensingError, SimError
from preshape.files import finite_number, inside, read_json, shown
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


def _kilograms(value: object) -> float | None:
    """``value`` as a mass: a positive finite number, else None."""
    number = finite_number(value)
    return number if number is not None and number > 0.0 else None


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
    kilograms = None if mass is None else _kilograms(mass)
    if mass is not None and kilograms is None:
        raise SimError(f"object mass: expected a positive number of kilograms, got {shown(mass)}")
    if not np.all(np.isfinite(mesh.vertices)) or len(mesh.faces) == 0:
        raise SimError(f"object {name!r}: expected a triangle mesh with finite vertices")
    T = np.eye(4) if T_world_object is None else np.asarray(T_world_object, dtype=float)
    pieces = tuple(
        piece.copy().apply_transform(T) for piece in convex_pieces(mesh, collision=collision)
    )
    volume = float(sum(piece.volume for piece in pieces))
    return SimObject(name, pieces, kilograms if kilograms is not None else density * volume)


@dataclass(frozen=True)
class ManifestEntry:
    """One object of a manifest (see the module docstring): its ``name``, ``mesh`` and
    ``collision`` mesh files (inside the manifest's folder) and ``mass`` (kg) when known."""

    name: str
    mesh: Path
    collision: Path | None = None
    mass: float | None = None


_OF = "the manifest"
_SHAPE = '{"objects": [{"mesh": PATH, "collision": PATH, "mass_kg": KG}, ...]}'


def read_manifest(folder: Path) -> list[ManifestEntry] | None:
    """The checked entries of ``folder``'s ``manifest.json`` (see the module docstring);
    None when the folder has no manifest. A malformed one raises :class:`SimError` naming
    the manifest, the entry and the field."""
    path = folder / "manifest.json"
    if not path.is_file():
        return None
    where = f"manifest {str(path)!r}"
    data = read_json(path, error=SimError, what="manifest")
    entries = data.get("objects") if isinstance(data, dict) else None
    if not isinstance(entries, list):
        raise SimError(f"{where} must be {_SHAPE}")
    checked = [_entry(entry, folder, where, index) for index, entry in enumerate(entries)]
    seen: dict[Path, int] = {}
    for index, entry in enumerate(checked):
        # Two entries of one mesh would give it two masses or collision meshes.
        first = seen.setdefault(entry.mesh.resolve(), index)
        if first != index:
            raise SimError(
                f"{where}: objects[{index}].mesh: {str(entry.mesh)!r} is objects[{first}]'s "
                "mesh too; accepted: each mesh once"
            )
    return checked


def _entry(value: object, folder: Path, where: str, index: int) -> ManifestEntry:
    if not (isinstance(value, dict) and "mesh" in value):
        raise SimError(f"{where} must be {_SHAPE}: objects[{index}] is {shown(value)}")
    place = f"{where}: objects[{index}]"
    mesh = inside(folder, value["mesh"], f"{place}.mesh", error=SimError, of=_OF)
    collision = value.get("collision")
    mass = value.get("mass_kg")
    kilograms = None if mass is None else _kilograms(mass)
    if mass is not None and kilograms is None:
        raise SimError(f"{place}.mass_kg: expected a positive number or null, got {shown(mass)}")
    name = value.get("name")
    if name is None:
        spelled = Path(value["mesh"])
        name = spelled.parent.name or spelled.stem
    elif not isinstance(name, str) or not name.strip():
        raise SimError(f"{place}.name: expected a non-empty string, got {shown(name)}")
    return ManifestEntry(
        name=name,
        mesh=mesh,
        collision=None
        if collision is None
        else inside(folder, collision, f"{place}.collision", error=SimError, of=_OF),
        mass=kilograms,
    )


def _manifest_entry(path: Path) -> ManifestEntry | None:
    target = path.resolve()
    for folder in (path.parent, path.parent.parent):
        for entry in read_manifest(folder) or ():
            if entry.mesh.resolve() == target:
                return entry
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
        entry = _manifest_entry(path)
        collision = None
        if entry is not None:
            if entry.collision is not None:
                collision = load_mesh(entry.collision)
            if mass is None:
                mass = entry.mass
    except SensingError as error:
        raise SimError(f"object {str(source)!r}: {error}") from None
    return make_object(
        mesh, name=path.stem, T_world_object=T_world_object, mass=mass, collision=collision
    )
