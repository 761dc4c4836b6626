"""Ferrari–Canny grasp quality: the largest ball about the origin in the grasp wrench space.

The grasp wrench space is the convex hull of the wrenches the contacts can apply with
bounded normal forces: with the sum of the normal forces at most 1 (``"L1"``) it is the hull
of all primitive contact wrenches; with each normal force at most 1 (``"Linf"``) it is the
Minkowski sum of the contacts' own hulls (each with the origin). Torques are divided by a
characteristic length so that force and torque axes are comparable; ε is then in newtons
per newton of normal force.

The L1 space of three contacts in 3-D has its facets enumerated exactly from the structure
of the friction cones (:mod:`preshape.quality.hull`); every other space, and any grasp whose
enumeration cannot certify itself (ties, degenerate faces), goes to qhull
(:class:`scipy.spatial.ConvexHull`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull

from preshape.arrays import FloatArray
from preshape.errors import QualityError
from preshape.quality.contacts import contact_generators
from preshape.quality.hull import HullMeasures, three_contact_hull

NORMS = ("L1", "Linf")
#: Joggled input: the primitive wrenches of a contact lie in a common low-dimensional flat,
#: which qhull otherwise resolves by slow facet merging; joggling costs ~1e-10 in ε.
QHULL_OPTIONS = "QJ"
#: Radii up to this are the origin on the wrench space's boundary, within rounding and the
#: joggle: such a grasp is not in force closure, and its ε is 0.
RADIUS_TOL = 1e-9


@dataclass(frozen=True)
class Epsilon:
    """Ferrari–Canny quality of a grasp; falsy when the origin is not inside the wrench space.

    Attributes
    ----------
    epsilon : float
        Radius of the largest ball about the origin inside the grasp wrench space (0 when
        the grasp is not in force closure).
    volume : float
        Volume of the grasp wrench space (0 when it is flat), in its scaled units.
    reason : str
        Why ε is 0; empty otherwise.
    norm : str
        ``"L1"`` or ``"Linf"``.
    length : float
        Characteristic length (metres) that torques were divided by.
    """

    epsilon: float
    volume: float
    reason: str
    norm: str
    length: float

    def __bool__(self) -> bool:
        return self.epsilon > 0.0


def epsilon(
    points: ArrayLike,
    normals: ArrayLike,
    *,
    mu: float,
    norm: str = "L1",
    length: float | None = None,
    reference: ArrayLike | None = None,
    cone_edges: int = 8,
    planar: bool = False,
    rank_tol: float = 1e-9,
) -> Epsilon:
    """Ferrari–Canny ε and wrench-space volume of hard-finger contacts with friction.

    Parameters
    ----------
    points : (N, 3) float, metres
        Contact points, N >= 2.
    normals : (N, 3) float
        Outward surface normals of the object at the contacts.
    mu : float
        Coulomb friction coefficient (>= 0).
    norm : str
        ``"L1"`` (total normal force at most 1) or ``"Linf"`` (each at most 1). The L∞ space
        is a Minkowski sum of ``(cone_edges + 1) ** N`` candidate points whose 6-D hull is
        slow: about a second for three contacts with 8 edges, tens of seconds for four
        (0.1 s for three with 4 edges; milliseconds in a plane).
    length : float, optional
        Characteristic length in metres that torques are divided by (default: the largest
        distance of a contact from the reference).
    reference : (3,) float, metres, optional
        Point that torques are taken about (default: contact centroid).
    cone_edges : int
        Edges of each linearised friction cone in 3-D (>= 3).
    planar : bool
        True: wrenches in the best-fit plane of the contacts, ``(fx, fy, τz / length)``,
        with exact two-edge friction cones; False: 6-D wrenches.
    rank_tol : float
        Relative tolerance on singular values below which the wrench space counts as flat.
    """
    if norm not in NORMS:
        raise QualityError(f"norm must be one of {', '.join(NORMS)}, got {norm!r}")
    generators, scale = contact_generators(
        points,
        normals,
        mu=mu,
        reference=reference,
        length=length,
        cone_edges=cone_edges,
        planar=planar,
    )
    dim = generators.shape[2]
    if norm == "L1":
        cloud = generators.reshape(-1, dim)
    else:
        cloud = _minkowski_sum(generators, rank_tol=rank_tol)
    sing = np.linalg.svd(cloud - cloud.mean(axis=0), compute_uv=False)
    rank = int(np.sum(sing > rank_tol * max(sing[0], 1e-300)))
    if rank < dim:
        return Epsilon(0.0, 0.0, f"the wrench space is flat: rank {rank} of {dim}", norm, scale)
    measures = None
    if norm == "L1" and dim == 6 and float(mu) > 0.0:
        measures = three_contact_hull(generators)
    if measures is None:
        measures = _qhull_measures(cloud)
    if measures.radius <= RADIUS_TOL:
        where = "outside" if measures.radius < -RADIUS_TOL else "on the boundary of"
        return Epsilon(
            0.0, measures.volume, f"the origin is {where} the grasp wrench space", norm, scale
        )
    return Epsilon(measures.radius, measures.volume, "", norm, scale)


def _qhull_measures(cloud: FloatArray) -> HullMeasures:
    """Radius about the origin and volume of the hull of ``cloud`` (M, D), full-dimensional,
    by qhull."""
    hull = ConvexHull(cloud, qhull_options=QHULL_OPTIONS)
    # Facet equations are (unit normal, offset) with normal·x + offset <= 0 inside.
    return HullMeasures(float(np.min(-hull.equations[:, -1])), float(hull.volume))


def _minkowski_sum(generators: FloatArray, *, rank_tol: float) -> FloatArray:
    """Vertices of the Minkowski sum over contacts of ``conv({0} ∪ generators_i)``.

    ``generators`` is (N, M, D). Sums are built one contact at a time; partial sums of two
    or more contacts are pruned to their hull vertices when full-dimensional, and the last
    sum is left for the caller's hull.
    """
    dim = generators.shape[2]
    total = np.zeros((1, dim))
    for index, own in enumerate(generators):
        if index > 1:  # the caller takes the hull of the last sum anyway
            sing = np.linalg.svd(total - total.mean(axis=0), compute_uv=False)
            if np.sum(sing > rank_tol * max(sing[0], 1e-300)) == dim:
                total = total[ConvexHull(total, qhull_options=QHULL_OPTIONS).vertices]
        choices = np.vstack([np.zeros((1, dim)), own])
        total = (total[:, None, :] + choices[None, :, :]).reshape(-1, dim)
    return total
