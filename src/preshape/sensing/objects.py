"""Procedural objects with exact ground truth for every surface.

Each object is a triangle mesh resting on the ground (lowest point at z = 0, metres), a label
per face naming the true surface the face approximates, and the analytic description of every
surface: a plane (outward unit ``normal`` and a ``point`` on it), a sphere (``centre``,
``radius``) or a cylinder (``point`` on the axis, unit ``axis``, ``radius``). Curved surfaces are
tessellated with their vertices on the true surface and the facets at most ``tolerance`` inside it
(default 0.02 mm, far below a depth level of the paper's sensor), so that a simulated scan of
the mesh carries the true surface id on every pixel.

Composites are boolean unions (manifold3d) whose faces keep the labels of the parts they came
from; a part's surface that ends up wholly inside the union is dropped and the ids renumbered.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from preshape.arrays import FloatArray, IntArray
from preshape.errors import SensingError
from preshape.sensing.resting import resting_pose

SurfaceKind = Literal["plane", "sphere", "cylinder"]

#: Default largest gap between a curved surface and its facets (m).
DEFAULT_TOLERANCE = 2e-5


@dataclass(frozen=True, eq=False)
class Surface:
    """One true surface of an object.

    Attributes:
        id: the surface's label, equal to its index in the object's ``surfaces``.
        kind: ``"plane"``, ``"sphere"`` or ``"cylinder"``.
        params: plane: ``normal`` (3,) outward unit, ``point`` (3,) m; sphere: ``centre`` (3,) m,
            ``radius`` m; cylinder: ``point`` (3,) m on the axis, ``axis`` (3,) unit, ``radius`` m.
    """

    id: int
    kind: SurfaceKind
    params: Mapping[str, FloatArray | float]

    def _vec(self, key: str) -> FloatArray:
        return np.asarray(self.params[key], dtype=np.float64)

    def _radius(self) -> float:
        return float(np.asarray(self.params["radius"]))

    def distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance (m) of ``points`` (N, 3) from the surface, positive outside: (N,)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.kind == "plane":
            out: FloatArray = (p - self._vec("point")) @ self._vec("normal")
        elif self.kind == "sphere":
            out = np.linalg.norm(p - self._vec("centre"), axis=1) - self._radius()
        else:
            out = np.linalg.norm(self._radial(p), axis=1) - self._radius()
        return out

    def normals(self, points: ArrayLike) -> FloatArray:
        """Outward unit normals (N, 3) of the surface at (or nearest to) ``points`` (N, 3)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.kind == "plane":
            return np.broadcast_to(self._vec("normal"), p.shape).copy()
        v = p - self._vec("centre") if self.kind == "sphere" else self._radial(p)
        out: FloatArray = v / np.linalg.norm(v, axis=1, keepdims=True)
        return out

    def _radial(self, p: FloatArray) -> FloatArray:
        axis = self._vec("axis")
        d = p - self._vec("point")
        out: FloatArray = d - np.outer(d @ axis, axis)
        return out

    def transformed(self, T: FloatArray) -> Surface:
        """This surface moved by the rigid transform ``T`` (4, 4)."""
        R, t = T[:3, :3], T[:3, 3]
        moved: dict[str, FloatArray | float] = {}
        for key, value in self.params.items():
            if key in ("point", "centre"):
                moved[key] = R @ np.asarray(value) + t
            elif key in ("normal", "axis"):
                moved[key] = R @ np.asarray(value)
            else:
                moved[key] = value
        return Surface(self.id, self.kind, moved)


@dataclass(frozen=True, eq=False)
class ProceduralObject:
    """A mesh with the true surface of every face.

    Attributes:
        name: a short name, e.g. ``"cuboid-60x40x30"``.
        mesh: the watertight triangle mesh, metres, resting on the ground (min z = 0).
        face_labels: (F,) int, the id of the surface each face lies on.
        surfaces: the true surfaces, ``surfaces[i].id == i``.
    """

    name: str
    mesh: trimesh.Trimesh
    face_labels: IntArray
    surfaces: tuple[Surface, ...]

    def transformed(self, T: ArrayLike, *, name: str | None = None) -> ProceduralObject:
        """A copy moved by the rigid transform ``T`` (4, 4); faces and labels keep their order."""
        T = np.asarray(T, dtype=np.float64)
        mesh = self.mesh.copy()
        mesh.apply_transform(T)
        return ProceduralObject(
            name or self.name,
            mesh,
            self.face_labels.copy(),
            tuple(s.transformed(T) for s in self.surfaces),
        )


def _translation(offset: ArrayLike) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = offset
    return T


def _positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise SensingError(f"{name} must be a positive length in metres, got {value}")
    return float(value)


def _planar(mesh: trimesh.Trimesh, name: str) -> ProceduralObject:
    """Label a polyhedron's faces by the flat facet each lies on, one plane surface per facet."""
    labels = np.full(len(mesh.faces), -1, dtype=np.int64)
    for i, facet in enumerate(mesh.facets):
        labels[facet] = i
    lone = np.flatnonzero(labels < 0)
    labels[lone] = len(mesh.facets) + np.arange(len(lone))
    surfaces = []
    for i in range(int(labels.max()) + 1):
        faces = np.flatnonzero(labels == i)
        normal = mesh.face_normals[faces[0]]
        point = mesh.vertices[mesh.faces[faces].ravel()].mean(axis=0)
        surfaces.append(Surface(i, "plane", {"normal": normal, "point": point}))
    return ProceduralObject(name, mesh, labels, tuple(surfaces))


def _sections(radius: float, tolerance: float) -> int:
    """Polygon sides so that chords stay within ``tolerance`` of a circle of ``radius``."""
    ratio = min(tolerance / radius, 1.0)
    return max(8, int(np.ceil(np.pi / np.arccos(1.0 - ratio))))


def _mm(*values: float) -> str:
    return "x".join(f"{v * 1e3:g}" for v in values)


def cuboid(size: ArrayLike, *, name: str | None = None) -> ProceduralObject:
    """A box of extents ``size`` (3,) m along x, y, z, centred on the z axis, on the ground."""
    extents = np.asarray(size, dtype=np.float64)
    if extents.shape != (3,):
        raise SensingError(f"cuboid size must be three lengths (x, y, z), got {extents.shape}")
    for axis, value in zip("xyz", extents, strict=True):
        _positive(f"cuboid size {axis}", float(value))
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation((0.0, 0.0, extents[2] / 2))
    return _planar(mesh, name or f"cuboid-{_mm(*extents)}")


def wedge(
    length: float, width: float, height: float, *, name: str | None = None
) -> ProceduralObject:
    """A right triangular prism: base ``length`` along x, ``width`` along y, vertical back face
    of ``height`` at x = -length/2 sloping down to the ground at x = +length/2."""
    L, w, h = (
        _positive(n, v) for n, v in (("length", length), ("width", width), ("height", height))
    )
    xz = np.array([[-L / 2, 0.0], [L / 2, 0.0], [-L / 2, h]])
    corners = np.array([[x, y, z] for x, z in xz for y in (-w / 2, w / 2)])
    mesh = trimesh.convex.convex_hull(corners)
    return _planar(mesh, name or f"wedge-{_mm(L, w, h)}")


def cylinder(
    radius: float,
    height: float,
    *,
    lying: bool = False,
    tolerance: float = DEFAULT_TOLERANCE,
    name: str | None = None,
) -> ProceduralObject:
    """A solid cylinder of ``radius`` and ``height`` (m): standing on a cap with its axis on z,
    or ``lying`` with its axis along x at height ``radius``. Ids: 0 side, 1 bottom/-x cap,
    2 top/+x cap."""
    r, h = _positive("radius", radius), _positive("height", height)
    mesh = trimesh.creation.cylinder(radius=r, height=h, sections=_sections(r, tolerance))
    nz = mesh.face_normals[:, 2]
    labels = np.where(nz < -0.5, 1, np.where(nz > 0.5, 2, 0)).astype(np.int64)
    surfaces = (
        Surface(0, "cylinder", {"point": np.zeros(3), "axis": np.array([0.0, 0, 1]), "radius": r}),
        Surface(1, "plane", {"normal": np.array([0.0, 0, -1]), "point": np.array([0, 0, -h / 2])}),
        Surface(2, "plane", {"normal": np.array([0.0, 0, 1]), "point": np.array([0, 0, h / 2])}),
    )
    solid = ProceduralObject("", mesh, labels, surfaces)
    if lying:
        # About y by +90 degrees: the axis goes to x and the polygon vertex at (r, 0) to the bottom.
        T = np.array([[0.0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, r], [0, 0, 0, 1]])
    else:
        T = _translation((0.0, 0.0, h / 2))
    pose = "lying" if lying else "standing"
    return solid.transformed(T, name=name or f"cylinder-{pose}-r{_mm(r)}-h{_mm(h)}")


def sphere(
    radius: float, *, tolerance: float = DEFAULT_TOLERANCE, name: str | None = None
) -> ProceduralObject:
    """A sphere of ``radius`` (m) touching the ground at one vertex, centre at z = radius."""
    r = _positive("radius", radius)
    for subdivisions in range(1, 8):
        mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=r)
        centroid_radius = np.linalg.norm(mesh.triangles_center, axis=1)
        if r - centroid_radius.min() < tolerance:
            break
    else:
        raise SensingError(
            f"sphere tolerance {tolerance} m is too tight for radius {r} m; "
            "accepted: at least about 1e-4 of the radius"
        )
    # Put a vertex at the bottom so that the mesh and the true sphere both touch z = 0.
    T = np.eye(4)
    T[:3, :3] = Rotation.align_vectors([(0.0, 0.0, -1.0)], [mesh.vertices[0]])[0].as_matrix()
    T[2, 3] = r
    solid = ProceduralObject(
        "",
        mesh,
        np.zeros(len(mesh.faces), dtype=np.int64),
        (Surface(0, "sphere", {"centre": np.zeros(3), "radius": r}),),
    )
    return solid.transformed(T, name=name or f"sphere-r{_mm(r)}")


def _bounded(normals: FloatArray) -> bool:
    """True when half-spaces with these outward normals (and positive offsets) enclose a
    bounded region: the origin lies strictly inside the hull of the normals."""
    hull = trimesh.convex.convex_hull(normals)
    offsets = np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0])
    return bool(np.all(offsets > 1e-3))


def random_convex(
    seed: int, *, size: float = 0.06, planes: int = 10, name: str | None = None
) -> ProceduralObject:
    """A random convex polyhedron: the intersection of ``planes`` random half-spaces, scaled to
    a largest extent of ``size`` (m) and put on the ground in its most stable resting pose."""
    from scipy.spatial import HalfspaceIntersection

    _positive("size", size)
    if planes < 4:
        raise SensingError(f"a convex polyhedron needs at least 4 planes, got {planes}")
    rng = np.random.default_rng(seed)
    while True:
        normals = rng.normal(size=(planes, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        if _bounded(normals):
            break
    offsets = rng.uniform(0.7, 1.0, size=planes)
    halfspaces = np.hstack([normals, -offsets[:, None]])
    vertices = HalfspaceIntersection(halfspaces, np.zeros(3)).intersections
    scale = size / np.ptp(vertices, axis=0).max()
    mesh = trimesh.convex.convex_hull(vertices * scale)
    # Exact ground truth: each face lies on the half-space plane it is closest to.
    residual = np.abs(mesh.triangles_center @ normals.T - offsets * scale)
    plane_of_face = residual.argmin(axis=1)
    used, labels = np.unique(plane_of_face, return_inverse=True)
    surfaces = tuple(
        Surface(i, "plane", {"normal": normals[k], "point": normals[k] * offsets[k] * scale})
        for i, k in enumerate(used)
    )
    solid = ProceduralObject("", mesh, labels.astype(np.int64), surfaces)
    return solid.transformed(resting_pose(mesh), name=name or f"convex-{seed}")


def composite(parts: Sequence[ProceduralObject], *, name: str) -> ProceduralObject:
    """The boolean union of ``parts`` (already placed), lifted so its lowest point is at z = 0.

    Faces keep their part's labels, renumbered over the parts in order; surfaces with no face
    left on the union (wholly inside another part) are dropped."""
    import manifold3d

    if len(parts) < 2:
        raise SensingError(f"a composite needs at least two parts, got {len(parts)}")
    pieces = []
    offset = 0
    surfaces: list[Surface] = []
    for part in parts:
        piece = manifold3d.Manifold(
            manifold3d.Mesh64(
                vert_properties=np.ascontiguousarray(part.mesh.vertices, dtype=np.float64),
                tri_verts=np.ascontiguousarray(part.mesh.faces, dtype=np.uint64),
                face_id=np.ascontiguousarray(part.face_labels + offset, dtype=np.uint64),
            )
        )
        pieces.append(piece)
        surfaces.extend(Surface(s.id + offset, s.kind, s.params) for s in part.surfaces)
        offset += len(part.surfaces)
    out = functools.reduce(operator.add, pieces).to_mesh64()
    mesh = trimesh.Trimesh(
        np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False
    )
    kept, labels = np.unique(np.asarray(out.face_id, dtype=np.int64), return_inverse=True)
    renumbered = tuple(Surface(i, surfaces[k].kind, surfaces[k].params) for i, k in enumerate(kept))
    solid = ProceduralObject(name, mesh, labels.astype(np.int64), renumbered)
    return solid.transformed(_translation((0.0, 0.0, -mesh.bounds[0, 2])))


def procedural_set(seed: int = 0) -> list[ProceduralObject]:
    """The fixed benchmark list of graspable objects (20-100 mm), all resting on the ground.

    Primitives of fixed sizes, two composites and three random convex polyhedra whose shapes
    follow from ``seed``."""
    base = cuboid((0.06, 0.05, 0.02))
    post = cylinder(0.012, 0.035).transformed(_translation((0.0, 0.0, 0.015)))
    step_low = cuboid((0.07, 0.04, 0.02))
    step_high = cuboid((0.03, 0.03, 0.025)).transformed(_translation((0.012, 0.0, 0.01)))
    return [
        cuboid((0.06, 0.04, 0.03)),
        cuboid((0.04, 0.04, 0.04)),
        cylinder(0.025, 0.07),
        cylinder(0.02, 0.08, lying=True),
        sphere(0.03),
        wedge(0.07, 0.04, 0.035),
        composite([base, post], name="box-with-post"),
        composite([step_low, step_high], name="step"),
        *(random_convex(seed * 1000 + k, size=0.05 + 0.01 * k) for k in range(3)),
    ]
