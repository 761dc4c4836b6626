"""Contacts as wrenches: validation, the plane of a planar grasp, and friction cone generators.

A contact is a point on the object's surface and the object's *outward* unit normal there;
the digit pushes along the inward normal. Wrenches are 6-vectors ``(force, torque / length)``
about a reference point, or 3-vectors ``(fx, fy, torque_z / length)`` in the plane of a
planar grasp; dividing torques by a characteristic length makes every component a force
(newtons), so that distances in wrench space mean the same along every axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray, read_only
from preshape.errors import QualityError
from preshape.sensing.scan import MAX_COORDINATE

#: Normals shorter than this (before normalisation) are rejected as zero.
MIN_NORMAL_LENGTH = 1e-12


@dataclass(frozen=True)
class ContactWrenches:
    """The wrenches a set of contacts can apply, about a reference point.

    Attributes
    ----------
    normal : (N, D) float
        Wrench of a unit push along each contact's inward normal; D = 6 in 3-D, 3 in a plane.
    tangent : (N, K, D) float
        Wrench of a unit tangential force along each of the K friction cone edge directions.
    directions : (N, K, 3) float
        The K unit tangential directions of each contact, world frame.
    inward : (N, 3) float
        Unit inward normals (the push directions), world frame.
    length : float
        Characteristic length (metres) that torques are divided by.
    reference : (3,) float
        Point (metres, world frame) that torques are taken about.
    plane_normal : (3,) float or None
        Unit normal of the grasp plane for planar wrenches, None for 3-D.
    plane_point : (3,) float
        A point of the grasp plane (the contact centroid), metres.
    """

    normal: FloatArray
    tangent: FloatArray
    directions: FloatArray
    inward: FloatArray
    length: float
    reference: FloatArray
    plane_normal: FloatArray | None
    plane_point: FloatArray

    def world_forces(self, normal_components: FloatArray, tangential: FloatArray) -> FloatArray:
        """Contact forces (N, 3) in newtons, world frame, from cone coordinates.

        ``normal_components`` is (N,), ``tangential`` is (N, K): the force along each edge
        direction.
        """
        forces: FloatArray = normal_components[:, None] * self.inward + np.einsum(
            "nk,nkj->nj", tangential, self.directions
        )
        return forces

    def external(self, wrench: ArrayLike | None) -> FloatArray:
        """An external wrench ``(fx, fy, fz, tx, ty, tz)`` (N, N·m about the reference) in the
        scaled coordinates of these wrenches; zeros when ``wrench`` is None."""
        dim = self.normal.shape[1]
        if wrench is None:
            return np.zeros(dim)
        w = np.asarray(wrench, dtype=np.float64)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise QualityError(
                f"external_wrench must be 6 finite numbers (fx, fy, fz, tx, ty, tz), got {wrench!r}"
            )
        force, torque = w[:3], w[3:]
        if self.plane_normal is None:
            return np.concatenate([force, torque / self.length])
        e1, e2, k = _plane_basis(self.plane_normal)
        # Move the torque to the reference's foot on the plane, where planar torques are taken.
        offset = ((self.reference - self.plane_point) @ k) * k
        torque = torque + cross(offset, force)
        scale = max(1.0, float(np.abs(w).max()))
        if abs(force @ k) > 1e-9 * scale or np.linalg.norm(cross(torque, k)) > 1e-9 * scale:
            raise QualityError(
                "external_wrench is not planar: a planar grasp accepts only forces in the grasp "
                f"plane and torques about its normal {k.tolist()}; pass planar=False"
            )
        return np.array([force @ e1, force @ e2, (torque @ k) / self.length])


#: The components after and after next of each 3-vector component, for cross products.
_NEXT = np.array([1, 2, 0])
_AFTER_NEXT = np.array([2, 0, 1])


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products of 3-vectors along the last axis (broadcasting); faster than
    :func:`numpy.cross` on the small arrays of a grasp."""
    out: FloatArray = np.take(a, _NEXT, axis=-1) * np.take(b, _AFTER_NEXT, axis=-1) - np.take(
        a, _AFTER_NEXT, axis=-1
    ) * np.take(b, _NEXT, axis=-1)
    return out


#: The permutations of three indices and their signs, for 3×3 determinants term by term.
_PERMUTATIONS = np.array([[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]])
_PERMUTATION_SIGNS = np.array([1.0, -1.0, -1.0, 1.0, 1.0, -1.0])


def det3(rows: FloatArray) -> FloatArray:
    """Determinants (...) of 3×3 matrices (..., 3, 3) by their six terms; faster than
    :func:`numpy.linalg.det` on many small matrices."""
    terms = (
        rows[..., 0, _PERMUTATIONS[:, 0]]
        * rows[..., 1, _PERMUTATIONS[:, 1]]
        * rows[..., 2, _PERMUTATIONS[:, 2]]
    )
    return np.asarray(terms @ _PERMUTATION_SIGNS, dtype=np.float64)


def validate_contacts(points: ArrayLike, normals: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Check contacts and return ``(points (N, 3), unit normals (N, 3))``.

    Raises
    ------
    QualityError
        Unless points and normals are finite (N, 3) arrays of the same N >= 2 with no zero
        normal, and every point lies within ±MAX_COORDINATE (1000 m) of the origin.
    """
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    for name, value in (("points", p), ("normals", n)):
        if value.ndim != 2 or value.shape[1] != 3:
            raise QualityError(f"{name} must be an (N, 3) array, got shape {value.shape}")
        if not np.all(np.isfinite(value)):
            raise QualityError(f"{name} must be finite, got NaN or infinity in {name}")
    if p.shape != n.shape:
        raise QualityError(
            f"points and normals must have the same shape, got {p.shape} and {n.shape}"
        )
    if p.shape[0] < 2:
        raise QualityError(f"at least 2 contacts are needed, got {p.shape[0]}")
    far = np.flatnonzero(np.abs(p).max(axis=1) > MAX_COORDINATE)
    if far.size:
        raise QualityError(
            f"points must lie within ±{MAX_COORDINATE:g} m, got {p[far[0]].tolist()} at "
            f"contact {int(far[0])}"
        )
    # A normal is a direction: scaled by its largest component first, so that one of 1e200
    # does not overflow when squared.
    scale = np.abs(n).max(axis=1)
    bad = np.flatnonzero(scale < MIN_NORMAL_LENGTH)
    if bad.size:
        raise QualityError(
            f"normals must be non-zero vectors, got a zero normal at contact {int(bad[0])}"
        )
    scaled = n / scale[:, None]
    return p, scaled / np.linalg.norm(scaled, axis=1)[:, None]


def reference_and_length(
    points: FloatArray, *, reference: ArrayLike | None, length: float | None
) -> tuple[FloatArray, float]:
    """The reference point (default: contact centroid) and the characteristic length
    (default: largest distance of a contact from the reference, or 1 m if all coincide)."""
    if reference is None:
        ref = points.mean(axis=0)
    else:
        ref = np.asarray(reference, dtype=np.float64)
        if ref.shape != (3,) or not np.all(np.isfinite(ref)):
            raise QualityError(f"reference must be 3 finite numbers (metres), got {reference!r}")
    if length is None:
        reach = float(np.linalg.norm(points - ref, axis=1).max())
        return ref, reach if reach > 0.0 else 1.0
    if not (np.isfinite(length) and length > 0.0):
        raise QualityError(f"length must be a positive number of metres, got {length!r}")
    return ref, float(length)


def best_plane(points: FloatArray, normals: FloatArray) -> tuple[FloatArray, float]:
    """The plane that best holds every contact point and normal: ``(unit normal (3,), misfit)``.

    Points are taken relative to their centroid and divided by their spread; ``misfit`` is the
    smallest singular value of the stacked points and normals relative to the largest, 0 for
    an exactly planar grasp. When points and normals all lie on one line, any plane through
    it serves.
    """
    rel = points - points.mean(axis=0)
    spread = float(np.linalg.norm(rel, axis=1).max())
    stacked = np.vstack([rel / spread if spread > 0.0 else rel, normals])
    _, sing, vt = np.linalg.svd(stacked)
    misfit = float(sing[2] / sing[0])
    if sing[1] > 1e-12 * sing[0]:
        return np.asarray(vt[2], dtype=np.float64), misfit
    # Collinear: any perpendicular to the common line.
    return _plane_basis(vt[0])[0], misfit


def _plane_basis(k: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """An orthonormal right-handed basis ``(e1, e2, k)`` with ``k`` the given unit vector."""
    k = k / np.linalg.norm(k)
    helper = np.eye(3)[int(np.argmin(np.abs(k)))]
    e1 = cross(helper, k)
    e1 /= np.linalg.norm(e1)
    return e1, cross(k, e1), k


def _first_tangents(points: FloatArray, normals: FloatArray) -> FloatArray:
    """A unit tangent (N, 3) per contact that moves with the grasp under rigid motions.

    The first candidate whose tangential part is not negligible: the direction to the
    centroid, then to the next contact (cyclically), then a world axis.
    """
    count = points.shape[0]
    candidates = (
        lambda: points.mean(axis=0) - points,
        lambda: np.roll(points, -1, axis=0) - points,
        lambda: np.broadcast_to(np.eye(3)[np.argmin(np.abs(normals), axis=1)], (count, 3)),
    )
    tangents = np.zeros((count, 3))
    done = np.zeros(count, dtype=bool)
    for make in candidates:
        candidate = make()
        proj = candidate - np.sum(candidate * normals, axis=1)[:, None] * normals
        size = np.linalg.norm(proj, axis=1)
        scale = np.linalg.norm(candidate, axis=1)
        ok = ~done & (size > 1e-9 * np.maximum(scale, 1e-300))
        tangents[ok] = proj[ok] / size[ok, None]
        done |= ok
        if done.all():  # the usual case: the first candidate serves every contact
            break
    return tangents


@lru_cache(maxsize=8)
def edge_ring(edges: int) -> FloatArray:
    """``(cos θ_k, sin θ_k)`` (K, 2) of the cone edges at ``θ_k = 2πk / K``; read-only."""
    angles = 2.0 * np.pi * np.arange(edges) / edges
    ring = np.column_stack([np.cos(angles), np.sin(angles)])
    return read_only(ring)


def contact_wrenches(
    points: FloatArray,
    normals: FloatArray,
    *,
    reference: FloatArray,
    length: float,
    cone_edges: int,
    plane_normal: FloatArray | None,
) -> ContactWrenches:
    """Normal and tangential unit wrenches of validated contacts.

    In 3-D the friction cone of each contact is the pyramid on ``cone_edges`` tangential
    directions evenly spaced on the unit circle (inscribed in the circular cone), the first
    along :func:`_first_tangents`. In a plane (``plane_normal`` given) it has its two exact
    edges, the in-plane tangents, and ``cone_edges`` is ignored.
    """
    if isinstance(cone_edges, bool) or not isinstance(cone_edges, int) or cone_edges < 3:
        raise QualityError(f"cone_edges must be an integer >= 3, got {cone_edges!r}")
    inward = -normals
    if plane_normal is None:
        e1 = _first_tangents(points, normals)
        # Forces (N, 3, 3): the push and the two tangent axes, with their moments; the cone
        # edges' wrenches are cos θ_k and sin θ_k times those of the axes.
        forces = np.stack([inward, e1, cross(normals, e1)], axis=1)
        moments = cross((points - reference)[:, None, :], forces) / length
        axes = np.concatenate([forces, moments], axis=2)  # (N, 3, 6)
        tangent = edge_ring(cone_edges) @ axes[:, 1:]  # (N, K, 6)
        return ContactWrenches(
            axes[:, 0],
            tangent,
            tangent[..., :3],
            inward,
            length,
            reference,
            None,
            points.mean(axis=0),
        )
    e1, e2, k = _plane_basis(plane_normal)
    to_plane = np.stack([e1, e2])  # (2, 3)
    arm2 = (points - reference) @ to_plane.T
    push2 = inward @ to_plane.T
    push2 /= np.linalg.norm(push2, axis=1)[:, None]
    tangent2 = np.stack([-push2[:, 1], push2[:, 0]], axis=1)
    directions2 = np.stack([tangent2, -tangent2], axis=1)  # (N, 2, 2)

    def cross2(a: FloatArray, b: FloatArray) -> FloatArray:
        return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], dtype=np.float64)

    normal = np.column_stack([push2, cross2(arm2, push2) / length])
    tangent = np.concatenate(
        [directions2, (cross2(arm2[:, None, :], directions2) / length)[..., None]], axis=2
    )
    return ContactWrenches(
        normal,
        tangent,
        directions2 @ to_plane,
        push2 @ to_plane,
        length,
        reference,
        k,
        points.mean(axis=0),
    )


def primitive_wrenches(
    wrenches: ContactWrenches, *, mu: float, torsional_mu: float | None = None
) -> FloatArray:
    """The primitive contact wrenches (N, M, D): each contact's cone edges with a unit normal
    component, ``a_i + μ b_ik``, plus for soft fingers the two torsional edges
    ``a_i ± γ (0, n_i / length)`` with ``γ = torsional_mu`` (metres). These span the
    linearised friction cone (hard finger) or the inscribed soft-finger cone, whose
    generators all lie on the elliptic cone ``|f_t|²/μ² + τ_n²/γ² <= f_n²``.

    At μ = 0 a hard-finger contact has the single wrench ``a_i``. Torsional edges need 3-D
    wrenches.
    """
    edges = wrenches.normal[:, None, :] + mu * wrenches.tangent
    if mu == 0.0:
        edges = wrenches.normal[:, None, :]
    if torsional_mu is None:
        return np.asarray(edges, dtype=np.float64)
    twist = np.hstack([np.zeros_like(wrenches.inward), -wrenches.inward / wrenches.length])
    torsion = wrenches.normal[:, None, :] + torsional_mu * np.stack([twist, -twist], axis=1)
    return np.concatenate([edges, torsion], axis=1)


def contact_generators(
    points: ArrayLike,
    normals: ArrayLike,
    *,
    mu: float,
    torsional_mu: float | None = None,
    reference: ArrayLike | None = None,
    length: float | None = None,
    cone_edges: int,
    planar: bool = False,
) -> tuple[FloatArray, float]:
    """The primitive wrenches (N, M, D) of validated contacts (:func:`primitive_wrenches`)
    and the characteristic length (metres) their torques were divided by.

    ``points`` (N, 3) metres and outward ``normals`` (N, 3) as :func:`validate_contacts`
    takes them; ``mu`` (dimensionless) and ``torsional_mu`` (metres) finite and >= 0,
    ``torsional_mu`` only with 6-D wrenches; ``reference`` and ``length`` as
    :func:`reference_and_length` takes them; ``planar``: wrenches in the contacts' best-fit
    plane, else 6-D.
    """
    p, n = validate_contacts(points, normals)
    mu = check_coefficient(mu, "mu")
    if torsional_mu is not None:
        torsional_mu = check_coefficient(torsional_mu, "torsional_mu")
        if planar:
            # A planar wrench has no torque about the normals for torsional edges to add.
            raise QualityError(
                f"torsional_mu {torsional_mu!r} needs 6-D wrenches: expected None with "
                "planar=True, or planar=False"
            )
    ref, scale = reference_and_length(p, reference=reference, length=length)
    plane = best_plane(p, n)[0] if planar else None
    wrenches = contact_wrenches(
        p, n, reference=ref, length=scale, cone_edges=cone_edges, plane_normal=plane
    )
    return primitive_wrenches(wrenches, mu=mu, torsional_mu=torsional_mu), scale


def check_coefficient(value: float, name: str) -> float:
    """``value`` as a float if it is finite and >= 0, else QualityError naming ``name``."""
    number = float(value)
    if not (np.isfinite(number) and number >= 0.0):
        raise QualityError(f"{name} must be a finite number >= 0, got {value!r}")
    return number
