"""The object as the collision checks see it: its points thinned to one per voxel, with their
outward normals, the feature each belongs to, and the height of the ground.

A point's feature id is the graspable feature it lies on, or one of the ids below that a
first contact reports where a digit met no feature.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray, IntArray
from preshape.planning.sets import FeatureLike
from preshape.sensing.grouping import first_per_cube

#: Feature id of a contact with the ground.
GROUND = -2
#: Feature id of a point that belongs to no graspable feature.
NO_FEATURE = -1
#: Feature id where a digit met nothing.
NOTHING = -3


@dataclass(frozen=True, eq=False)
class Obstacles:
    """The object as the planner's collision checks see it.

    ``points`` : (N, 3) float, metres, world; ``normals`` : (N, 3) unit outward normals;
    ``feature`` : (N,) int, the feature id of each point or ``NO_FEATURE``; ``ground_z`` the
    height (m) of the ground plane; the last ``others`` points are other things' (a
    neighbouring object, a wall: :meth:`with_others`), the rest the object's own.
    """

    points: FloatArray
    normals: FloatArray
    feature: IntArray
    ground_z: float = 0.0
    others: int = 0

    @property
    def own(self) -> FloatArray:
        """(N - others, 3) m, the object's own points."""
        own: FloatArray = self.points[: len(self.points) - self.others]
        return own

    def with_others(self, points: ArrayLike, *, voxel: float) -> Obstacles:
        """These obstacles and ``points`` (M, 3) m of other things (a neighbouring object, a
        wall), thinned to one per cube of edge ``voxel`` (m), on no feature and without
        normals: the collision checks avoid them; they are not the object's."""
        other = np.asarray(points, dtype=float).reshape(-1, 3)
        if not len(other):
            return self
        other = other[first_per_cube(other, voxel)]
        return Obstacles(
            points=np.concatenate([self.points, other]),
            normals=np.concatenate([self.normals, np.zeros_like(other)]),
            feature=np.concatenate([self.feature, np.full(len(other), NO_FEATURE)]),
            ground_z=self.ground_z,
            others=self.others + len(other),
        )

    @cached_property
    def tree(self) -> cKDTree:
        """A k-d tree of ``points``, built once for all the clearance queries of a plan.

        Split at sliding midpoints, the nodes not shrunk to their points: the queries read
        only nearest distances, which do not depend on how the tree is built, and a plan's
        clearance queries measured faster on this tree than on the balanced, compact one."""
        return cKDTree(self.points, balanced_tree=False, compact_nodes=False)


def obstacles_from(
    features: Sequence[FeatureLike],
    *,
    extra_points: ArrayLike | None = None,
    extra_normals: ArrayLike | None = None,
    voxel: float,
    ground_z: float = 0.0,
    adopt: float = 0.0,
) -> Obstacles:
    """Features' points (and ``extra_points`` (M, 3) m, e.g. the rest of the cloud) thinned
    to one per cube of edge ``voxel`` (m); feature points win a shared cube.

    An extra point within ``adopt`` (m) of a feature point, with its normal (when given)
    within 25 degrees of that point's, lies on the same surface — the band a fingertip-sized
    opening of the feature left out — and takes that feature's id and normal.
    """
    points = [np.asarray(f.points, dtype=float) for f in features]
    normals = [np.asarray(f.normals, dtype=float) for f in features]
    ids = [np.full(len(f.points), int(f.id), dtype=np.int64) for f in features]
    if extra_points is not None:
        extra = np.asarray(extra_points, dtype=float).reshape(-1, 3)
        points.append(extra)
        if extra_normals is None:
            normals.append(np.zeros_like(extra))
        else:
            normals.append(np.asarray(extra_normals, dtype=float).reshape(-1, 3))
        ids.append(np.full(len(extra), NO_FEATURE, dtype=np.int64))
    p, n, f = np.concatenate(points), np.concatenate(normals), np.concatenate(ids)
    first = first_per_cube(p, voxel)
    p, n, f = p[first], n[first], f[first]
    if extra_points is not None and adopt > 0:
        p, n, f = _adopt(p, n, f, adopt)
    return Obstacles(points=p, normals=n, feature=f, ground_z=ground_z)


def _adopt(
    points: FloatArray, normals: FloatArray, feature: IntArray, adopt: float
) -> tuple[FloatArray, FloatArray, IntArray]:
    labelled = feature != NO_FEATURE
    if labelled.all() or not labelled.any():
        return points, normals, feature
    loose = np.flatnonzero(~labelled)
    tree = cKDTree(points[labelled])
    distance, nearest = tree.query(points[loose], distance_upper_bound=adopt)
    found = np.isfinite(distance)
    source = np.flatnonzero(labelled)[nearest[found]]
    agree = np.einsum("ij,ij->i", normals[loose[found]], normals[source]) >= np.cos(
        np.radians(25.0)
    )
    agree |= ~np.any(normals[loose[found]], axis=1)
    taken = loose[found][agree]
    feature = feature.copy()
    normals = normals.copy()
    feature[taken] = feature[source[agree]]
    normals[taken] = normals[source[agree]]
    return points, normals, feature
