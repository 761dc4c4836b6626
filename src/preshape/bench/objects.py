"""The benchmark's objects: the procedural set and the paper's scenes, or a folder of meshes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from preshape.errors import SensingError, SimError
from preshape.sensing.objects import procedural_set
from preshape.sensing.readers import load_mesh
from preshape.sensing.scenes import scene_names, scene_object
from preshape.sim.objects import ManifestEntry, read_manifest

MESH_SUFFIXES = (".ply", ".stl", ".obj", ".off", ".glb")


@dataclass(frozen=True, eq=False)
class BenchObject:
    """One object of the benchmark: its ``mesh`` (metres; put on the ground in its most stable
    pose when it does not rest there), its ``collision`` mesh (same frame) and ``mass`` (kg)
    when known, and its ``group`` in the report: ``procedural``, ``scene`` or ``mesh``."""

    name: str
    mesh: trimesh.Trimesh
    mass: float | None = None
    collision: trimesh.Trimesh | None = None
    group: str = "mesh"


def builtin_objects(*, seed: int = 0) -> list[BenchObject]:
    """The procedural set (random polyhedra from ``seed``), each turned 45 degrees about z so
    that the two default views, from opposite sides, see all of its sides (as the paper's
    cuboid scene is), and the paper's four scenes as they are."""
    c = s = math.sqrt(0.5)
    turn = np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0, 0, 0, 1.0]])
    objects = [
        BenchObject(o.name, o.transformed(turn).mesh, group="procedural")
        for o in procedural_set(seed)
    ]
    objects += [
        BenchObject(f"scene-{name}", scene_object(name).mesh, group="scene")
        for name in scene_names()
    ]
    return objects


def _entries(folder: Path) -> list[ManifestEntry]:
    """The entries of ``folder``'s manifest, else one per mesh file in it."""
    entries = read_manifest(folder)
    if entries is not None:
        return entries
    return [
        ManifestEntry(p.stem, p)
        for p in sorted(folder.iterdir())
        if p.suffix.lower() in MESH_SUFFIXES
    ]


def folder_objects(folder: str | Path, *, names: tuple[str, ...] = ()) -> list[BenchObject]:
    """The meshes of ``folder``: those its ``manifest.json`` lists (``name``, ``mesh``,
    optional ``collision`` and ``mass_kg``, paths inside the folder; checked by
    :func:`~preshape.sim.objects.read_manifest`), else every mesh file (``.ply``, ``.stl``,
    ``.obj``, ``.off``, ``.glb``) in it, named by its file name without suffix. Names must be
    unique (the results are filed by name). ``names`` keeps only those."""
    root = Path(folder)
    if not root.is_dir():
        raise SimError(f"objects {str(folder)!r}: expected 'builtin' or a folder of meshes")
    entries = _entries(root)
    known = [entry.name for entry in entries]
    for index, name in enumerate(known):
        if name in known[:index]:
            first = entries[known.index(name)].mesh
            raise SimError(
                f"objects folder {str(folder)!r}: {str(first)!r} and {str(entries[index].mesh)!r} "
                f"are both named {name!r}; accepted: one object per name"
            )
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise SimError(
            f"objects {', '.join(unknown)}: not in {str(folder)!r}; "
            f"accepted: {', '.join(sorted(known))}"
        )
    objects: list[BenchObject] = []
    for entry in entries:
        if names and entry.name not in names:
            continue
        try:
            mesh = load_mesh(entry.mesh)
            collision = None if entry.collision is None else load_mesh(entry.collision)
        except SensingError as error:
            raise SimError(f"objects folder {str(folder)!r}: {error}") from None
        objects.append(BenchObject(entry.name, mesh, entry.mass, collision))
    if not objects:
        raise SimError(
            f"objects folder {str(folder)!r}: no meshes ({', '.join(MESH_SUFFIXES)}) "
            "and no manifest.json"
        )
    return objects
