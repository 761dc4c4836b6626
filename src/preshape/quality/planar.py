"""The critical friction coefficient of a planar grasp, from its critical twists.

In a plane, with wrenches ``a_i`` of the contacts' unit pushes and ``b_i`` of their unit
tangential forces (3-vectors ``(fx, fy, τ / length)``), Farkas' lemma says that μ is too
small for equilibrium with every contact pushing exactly when some twist ``y`` of the
object has ``u_i = −a_i·y − μ |b_i·y| >= 0`` at every contact, and ``u_i > 0`` at one.
Lowering μ raises every ``u_i`` by ``|b_i·y|``, so such a ``y`` certifies every smaller μ
as well. The set of twists with all ``u_i >= 0`` is the cone bounded by the 2N planes
``(−a_i ∓ μ b_i)·y = 0``; as μ grows to the optimum it closes down on a ray where three
of these planes meet. So the optimum is the largest root μ >= 0 of the cubics
``det[h_j(μ); h_k(μ); h_l(μ)] = 0`` over triples of planes whose common ray is such a
certificate. Two planes of one contact meet on the ray ``a_i × b_i`` for every μ, and a
third plane crosses it at one μ. The enumeration is exact, vectorised, and needs no
solver; :mod:`preshape.quality.friction` confirms its answer with balanced forces just
above it.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from preshape.arrays import FloatArray, read_only
from preshape.quality.contacts import cross, det3


def critical_friction(
    push: FloatArray, slide: FloatArray, *, tol: float = 1e-12
) -> tuple[float, FloatArray | None]:
    """Largest μ >= 0 certified too small by a critical twist, and that twist (3,); ``(0,
    None)`` when there is none.

    Parameters
    ----------
    push : (N, 3) float
        Planar wrenches of unit pushes along the contacts' inward normals.
    slide : (N, 3) float
        Planar wrenches of unit tangential forces at the contacts.
    tol : float
        Relative tolerance of the certificate test.
    """
    count = push.shape[0]
    constant = np.concatenate([-push, -push])  # the 2N planes P + μ Q
    linear = np.concatenate([-slide, slide])
    same_mus, same_rays = _same_contact_candidates(push, slide, constant, linear)
    triple_mus, triple_rays = _three_contact_candidates(constant, linear, count)
    mus = np.concatenate([same_mus, triple_mus])
    rays = np.concatenate([same_rays, triple_rays])
    lengths = np.sqrt(np.sum(rays * rays, axis=1))
    keep = np.isfinite(mus) & (mus >= 0.0) & (lengths > 0.0)
    mus, rays = mus[keep], rays[keep] / lengths[keep, None]
    if mus.size == 0:
        return 0.0, None
    rays = np.concatenate([rays, -rays])
    mus = np.concatenate([mus, mus])
    normal = -rays @ push.T  # (C, N)
    tangential = rays @ slide.T
    slack = normal - mus[:, None] * np.abs(tangential)
    scale = tol * (1.0 + mus[:, None]) * max(float(np.abs(push).max()), float(np.abs(slide).max()))
    valid = np.all(slack >= -scale, axis=1) & (
        np.sum(np.abs(tangential), axis=1) + np.sum(slack, axis=1) > count * scale[:, 0]
    )
    if not np.any(valid):
        return 0.0, None
    best = int(np.argmax(np.where(valid, mus, -np.inf)))
    return float(mus[best]), rays[best]


@lru_cache(maxsize=8)
def _pairs_and_triples(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For ``count`` contacts (read-only): each contact's ray with each plane of another
    contact as ``(contact (P,), plane (P,))``, and the triples of planes (M, 3) of three
    different contacts, each contact's plane ``+`` or ``−``."""
    owner = np.concatenate([np.arange(count)] * 2)
    contact, plane = np.nonzero(owner[None, :] != np.arange(count)[:, None])
    contacts = np.array(list(combinations(range(count), 3)), dtype=int).reshape(-1, 3)
    signs = np.indices((2, 2, 2)).reshape(3, -1).T
    triples = (contacts[:, None, :] + count * signs[None, :, :]).reshape(-1, 3)
    return read_only(contact), read_only(plane), read_only(triples)


def _same_contact_candidates(
    push: FloatArray, slide: FloatArray, constant: FloatArray, linear: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Ray ``a_i × b_i`` and the μ where a plane of another contact crosses it."""
    contact, plane, _ = _pairs_and_triples(push.shape[0])
    rays = cross(push, slide)[contact]
    with np.errstate(divide="ignore", invalid="ignore"):
        mus = -np.sum(constant[plane] * rays, axis=1) / np.sum(linear[plane] * rays, axis=1)
    return mus, rays


#: For the 8 ways of taking each of three rows from ``C`` (0) or ``L`` (1): the power of μ
#: that the determinant of those rows multiplies in ``det(C + μ L)``, as a (8, 4) matrix.
_ROW_CHOICES = np.indices((2, 2, 2)).reshape(3, -1).T.astype(bool)
_POWERS = np.eye(4)[_ROW_CHOICES.sum(axis=1)]


def _three_contact_candidates(
    constant: FloatArray, linear: FloatArray, count: int
) -> tuple[FloatArray, FloatArray]:
    """Roots of ``det[h_j; h_k; h_l](μ)`` for planes of three different contacts, with the
    common ray of the three planes at each root."""
    if count < 3:
        return np.zeros(0), np.zeros((0, 3))
    triples = _pairs_and_triples(count)[2]
    const, lin = constant[triples], linear[triples]  # (M, 3, 3): rows are planes
    # det(C + μ L) is multilinear in the rows: its coefficients are sums of the
    # determinants of the rows taken from C or from L.
    mixed = np.where(_ROW_CHOICES[:, None, :, None], lin[None], const[None])  # (8, M, 3, 3)
    coeffs = (det3(mixed).T @ _POWERS)[:, ::-1].T  # (4, M), highest power first
    lead = coeffs[0]
    ok = np.abs(lead) > 1e-12 * np.abs(coeffs).max(axis=0)
    companion = np.zeros((int(ok.sum()), 3, 3))
    companion[:, 0, :] = -(coeffs[1:, ok] / lead[ok]).T
    companion[:, 1, 0] = 1.0
    companion[:, 2, 1] = 1.0
    roots = np.linalg.eigvals(companion)  # (M', 3)
    real = np.abs(roots.imag) <= 1e-9 * (1.0 + np.abs(roots.real))
    which, _ = np.nonzero(real)
    mus = roots.real[real]
    chosen = np.flatnonzero(ok)[which]
    rows = const[chosen] + mus[:, None, None] * lin[chosen]  # (R, 3, 3)
    # The common ray: the cross product of the two most independent rows.
    pairs = cross(rows[:, [0, 0, 1]], rows[:, [1, 2, 2]])
    best = np.argmax(np.sum(pairs * pairs, axis=2), axis=1)
    return mus, pairs[np.arange(pairs.shape[0]), best]
