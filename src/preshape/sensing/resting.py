"""Putting a mesh on the ground: as it lies when its lowest point is at z = 0, else at rest.

A mesh already resting on the ground is taken in its own coordinates (``T_world_object`` is the
identity); any other mesh is put into its most stable resting pose, the pose recorded with its
scans.
"""

from __future__ import annotations

import numpy as np
import trimesh

from preshape.arrays import FloatArray
from preshape.errors import SensingError

#: How far (m) a mesh's lowest point may be from z = 0 and still count as resting on the ground.
GROUND_TOLERANCE = 1e-6


def resting_pose(mesh: trimesh.Trimesh) -> FloatArray:
    """(4, 4) float: the most stable resting pose of ``mesh`` on the ground, lowest point at z = 0.

    Uses trimesh's quasi-static stable poses about the centre of mass (of the convex hull when
    the mesh is not watertight)."""
    if len(mesh.faces) == 0 or np.ptp(mesh.vertices, axis=0).min() <= 0:
        raise SensingError("a mesh to rest on the ground needs faces spanning three dimensions")
    centre = mesh.center_mass if mesh.is_watertight else mesh.convex_hull.center_mass
    transforms, probabilities = trimesh.poses.compute_stable_poses(mesh, center_mass=centre)
    T = np.array(transforms[int(np.argmax(probabilities))], dtype=np.float64)
    lowest = trimesh.transform_points(mesh.vertices, T)[:, 2].min()
    T[2, 3] -= lowest
    return T


def place_on_ground(
    mesh: trimesh.Trimesh, *, tolerance: float = GROUND_TOLERANCE
) -> tuple[trimesh.Trimesh, FloatArray]:
    """The mesh in the world and its pose ``T_world_object`` (4, 4).

    A mesh whose lowest point is within ``tolerance`` (m) of z = 0 is returned as it is with the
    identity; any other is moved into its :func:`resting_pose` (a copy; faces keep their order).
    """
    if len(mesh.vertices) == 0 or not np.all(np.isfinite(mesh.vertices)):
        raise SensingError("the mesh must have vertices, all finite")
    if abs(float(mesh.bounds[0, 2])) <= tolerance:
        return mesh, np.eye(4)
    T = resting_pose(mesh)
    moved = mesh.copy()
    moved.apply_transform(T)
    return moved, T
