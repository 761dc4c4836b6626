"""The L1 grasp wrench space of three contacts from the structure of their friction cones.

Each contact's primitive wrenches ``a_i + μ b_ik`` (:func:`~preshape.quality.contacts.
primitive_wrenches`) are the vertices of a convex m-gon ``P_i``: the image ``o_i + U_i z_k``
of the regular m-gon ``z_k = (cos θ_k, sin θ_k)``, ``θ_k = 2πk / m``, in a 2-flat of R⁶. A
facet of ``conv(P_1 ∪ P_2 ∪ P_3)`` meets each ``P_i`` in a face of it (empty, a vertex, an
edge or the whole polygon). In the generic case the faces hold 6 affinely independent points
in all and the facet is their join. Writing its hyperplane as ``a·(x − c) = 1`` about the
centroid ``c``, the affine function ``a·(x − c)`` on ``P_i`` is ``α_i + β_i·z``, and the face
fixes ``(α_i, β_i)`` up to ``3 − k_i`` parameters, all positive exactly when the whole polygon
lies on the inner side (``ν_v`` the outward normal of the regular m-gon's edge v, from ``z_v``
to ``z_{v+1}``):

- polygon: ``β_i = 0``, ``α_i = 1``;
- edge v: ``β_i = s ν_v``, ``α_i = 1 − s cos(π/m)``, ``s > 0``;
- vertex v: ``β_i = s ν_{v−1} + t ν_v``, ``α_i = 1 − (s + t) cos(π/m)``, ``s, t > 0``;
- empty: ``(α_i, β_i)`` free with ``α_i + max_k β_i·z_k < 1``.

The nine values ``(α_i, β_i)`` belong to a hyperplane exactly when they lie in the
6-dimensional image of ``a ↦ (a·(o_i − c), U_iᵀ a)``: three linear equations. With
``Σ k_i = 6`` that leaves three unknowns, so each of the ``3 + 6m² + m³`` candidate facets
(polygon–polygon–empty, polygon–edge–vertex, edge–edge–edge) is a 3×3 system, solved for all
of them at once by Cramer's rule; no general convex hull is built.

The answer is certified, not assumed: the facets found must pair up along their ridges
(each ridge in exactly two of them), which only the whole boundary of the polytope does.
Where a candidate is within tolerance of a tie, a ridge does not pair, or the structure is
ill-conditioned, :func:`three_contact_hull` returns None and the caller takes qhull; so it
does at once for two contacts pushing the same way, whose facets nearly always tie.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations, permutations

import numpy as np

from preshape.arrays import FloatArray, read_only
from preshape.quality.contacts import det3, edge_ring

#: Margin on the facet parameters (relative to ``α ~ 1``) below which a candidate is a tie.
FACET_TOL = 1e-9
#: Largest deviation (relative) of a contact's wrenches from the image of a regular m-gon.
STRUCTURE_TOL = 1e-9
#: Smallest ratio of singular values of the map from hyperplanes to ``(α_i, β_i)``.
CONDITION_TOL = 1e-9
#: Pushes closer than this to parallel (1 − cosine) skip the enumeration.
PARALLEL_TOL = 1e-12


#: Most cone edges taken by the structured enumeration, whose m³ + 6m² + 3 candidates and
#: their tables grow fast; finer cones go to qhull.
MAX_CONE_EDGES = 16


@dataclass(frozen=True)
class HullMeasures:
    """Measures of a full-dimensional wrench space.

    Attributes
    ----------
    radius : float
        Signed distance from the origin to the nearest facet plane, positive when the origin
        is inside (the Ferrari–Canny ε then).
    volume : float
        Volume of the wrench space, in its scaled units.
    """

    radius: float
    volume: float


@dataclass(frozen=True)
class _Tables:
    """What the candidate facets of three m-gons share, whatever the grasp. Candidates come
    in order: the m³ edge–edge–edge ones (edges v1, v2, v3 of contacts 0, 1, 2), the 6m²
    polygon–edge–vertex ones (roles as :func:`itertools.permutations`, then edge v, vertex w),
    then the 3 polygon–polygon–empty ones (empty contact 0, 1, 2): K in all. Each has three
    parameters, each multiplying one column: edge v of contact i's step ``i·m + v``, or for
    an empty contact l its values ``(α_l − 1, β_l)``, the unit columns ``3m + 3l + c``.

    Attributes
    ----------
    ring : (m, 2) float
        The regular m-gon ``z_k``.
    steps : (m, 3) float
        Change of ``(α, β)`` per unit of edge v's parameter: ``(−cos(π/m), ν_v)``.
    edges : (K, 3) int
        The columns of each candidate's parameters.
    numerators : (3, K) int
        Flat indices into the (3m + 9, 3m + 9, 3m + 10) table of ``det[E_p, E_q, u]`` (u a
        column or, last, the right-hand side r) of each parameter's Cramer numerator;
        ``determinants`` (K,) those of the systems' determinants.
    ridges : (R,) int
        Ridge codes of every candidate, concatenated; ``owners`` (R,) the candidate of each.
    code_base : int
        Base of the ridge codes, ``2m + 2``.
    minors : (84, 3) int
        The row triples of the (9, 3) null basis whose 3×3 minors the volumes take.
    volume_map : (K, 84) float
        Each candidate's cone-volume determinant as a combination of those minors, with
        the factor ``m sin(2π/m)`` (twice the regular m-gon's area) per whole polygon.
    """

    ring: FloatArray
    steps: FloatArray
    edges: np.ndarray
    numerators: np.ndarray
    determinants: np.ndarray
    ridges: np.ndarray
    owners: np.ndarray
    code_base: int
    minors: np.ndarray
    volume_map: FloatArray


def _sub_faces(m: int, code: int) -> list[int]:
    """Codes of the facets of an m-gon's face; faces are coded empty 0, vertex v ``1 + v``,
    edge v (from vertex v to v + 1) ``1 + m + v``, polygon ``1 + 2m``."""
    if code == 0:
        return []
    if code <= m:
        return [0]
    if code <= 2 * m:
        v = code - 1 - m
        return [1 + v, 1 + (v + 1) % m]
    return [1 + m + v for v in range(m)]


@lru_cache(maxsize=4)
def _tables(m: int) -> _Tables:
    """The candidate tables for m-gons (computed once per m, read-only)."""
    polygon = 1 + 2 * m
    codes: list[list[int]] = []
    edges: list[tuple[int, int, int]] = []
    for v1, v2, v3 in np.indices((m, m, m)).reshape(3, -1).T.tolist():
        codes.append([1 + m + v1, 1 + m + v2, 1 + m + v3])
        edges.append((v1, m + v2, 2 * m + v3))
    for whole, edge, vertex in permutations(range(3)):
        for v, w in np.indices((m, m)).reshape(2, -1).T.tolist():
            code = [0, 0, 0]
            code[whole], code[edge], code[vertex] = polygon, 1 + m + v, 1 + w
            codes.append(code)
            # A vertex's parameters multiply its two edges' normals, ν_{w−1} and ν_w.
            edges.append((edge * m + v, vertex * m + (w - 1) % m, vertex * m + w))
    for empty in range(3):
        code = [polygon] * 3
        code[empty] = 0
        codes.append(code)
        # The empty contact's three values, less α = 1, are the parameters of unit columns.
        edges.append((3 * m + 3 * empty, 3 * m + 3 * empty + 1, 3 * m + 3 * empty + 2))
    base = 2 * m + 2
    ridges: list[int] = []
    owners: list[int] = []
    for owner, code in enumerate(codes):
        for position in range(3):
            for sub in _sub_faces(m, code[position]):
                ridge = list(code)
                ridge[position] = sub
                ridges.append((ridge[0] * base + ridge[1]) * base + ridge[2])
                owners.append(owner)
    factor = (m * np.sin(2 * np.pi / m)) ** np.sum(np.array(codes) == polygon, axis=1)
    e = np.array(edges)
    width = 3 * m + 9

    def flat(p: np.ndarray, q: np.ndarray, u: np.ndarray | int) -> np.ndarray:
        return np.asarray((p * width + q) * (width + 1) + u)

    # Cramer's numerators det[r, y, z] = det[y, z, r], det[x, r, z] = det[z, x, r] and
    # det[x, y, r]; the determinant det[x, y, z] = det[y, z, x].
    numerators = np.stack(
        [
            flat(e[:, 1], e[:, 2], width),
            flat(e[:, 2], e[:, 0], width),
            flat(e[:, 0], e[:, 1], width),
        ]
    )
    determinants = flat(e[:, 1], e[:, 2], e[:, 0])
    # Volumes by Cauchy–Binet over 6-row subsets S of the nine values, each 6×6 minor
    # turned by Jacobi's identity into ± the 3×3 minor of the null basis on the three rows
    # left out, with sign (−1)^(Σ S + 15). Edge–edge–edge: each edge leaves out one row ρ
    # of its block, and its 2×2 minor is (−1)^ρ times a cross product: signs cancel.
    # Polygon–edge–vertex: the edge leaves out ρ, the vertex all but the row it keeps.
    minors = np.array(list(combinations(range(9), 3)))
    lookup = {tuple(row): index for index, row in enumerate(minors.tolist())}
    triple_minor = np.zeros((3, 3, 3), dtype=int)
    for r1, r2, r3 in np.indices((3, 3, 3)).reshape(3, -1).T.tolist():
        triple_minor[r1, r2, r3] = lookup[(r1, 3 + r2, 6 + r3)]
    mixed_minor = np.zeros((6, 3, 3), dtype=int)
    mixed_sign = np.zeros((6, 3, 3))
    for index, (_, edge, vertex) in enumerate(permutations(range(3))):
        for rho, kept in np.indices((3, 3)).reshape(2, -1).T.tolist():
            left_out = [3 * edge + rho] + [3 * vertex + r for r in range(3) if r != kept]
            mixed_minor[index, rho, kept] = lookup[tuple(sorted(left_out))]
            mixed_sign[index, rho, kept] = (-1.0) ** (36 - sum(left_out) + 15 + rho)
    empty_minor = np.array([lookup[(3 * i, 3 * i + 1, 3 * i + 2)] for i in range(3)])
    empty_sign = np.array([(-1.0) ** (36 - (9 * i + 3) + 15) for i in range(3)])
    theta = 2.0 * np.pi * np.arange(m) / m
    half = np.pi / m
    # The ring contact_wrenches builds its cone edges from, which the structure check needs.
    ring = edge_ring(m)
    # A vertex's coefficients (1, z_v) in its contact's basis (o_i − c, U_i), and an edge's
    # 2×2 minors (signed by the row left out): the cross product with (0, z_{v+1} − z_v).
    point = np.column_stack([np.ones(m), ring])
    pair = np.cross(point, np.column_stack([np.zeros(m), np.roll(ring, -1, axis=0) - ring]))
    volume_map = np.zeros((len(codes), len(minors)))
    cubes = m**3
    volume_map[:cubes, triple_minor.ravel()] = np.einsum(
        "ua,vb,wc->uvwabc", pair, pair, pair
    ).reshape(cubes, 27)
    for index in range(6):
        rows = slice(cubes + index * m * m, cubes + (index + 1) * m * m)
        volume_map[rows, mixed_minor[index].ravel()] = (
            np.einsum("vr,wc->vwrc", pair, point) * mixed_sign[index]
        ).reshape(m * m, 9)
    volume_map[cubes + 6 * m * m + np.arange(3), empty_minor] = empty_sign
    volume_map *= factor[:, None]
    tables = _Tables(
        ring=ring,
        steps=np.column_stack(
            [np.full(m, -np.cos(half)), np.cos(theta + half), np.sin(theta + half)]
        ),
        edges=e,
        numerators=numerators,
        determinants=determinants,
        ridges=np.array(ridges),
        owners=np.array(owners),
        code_base=base,
        minors=minors,
        volume_map=volume_map,
    )
    for value in vars(tables).values():
        if isinstance(value, np.ndarray):
            read_only(value)
    return tables


def three_contact_hull(generators: FloatArray) -> HullMeasures | None:
    """Radius and volume of the convex hull of three contacts' primitive wrenches, or None
    where the structured enumeration cannot certify its answer (the caller then takes a
    general hull).

    Parameters
    ----------
    generators : (3, m, 6) float
        Primitive wrenches of each contact, ``a_i + μ b_ik`` for cone edges at angles
        ``2πk / m`` (m >= 3) with μ > 0, spanning R⁶; the force part of ``a_i`` is the
        contact's unit push.
    """
    count, m, dim = generators.shape
    if count != 3 or dim != 6 or not 3 <= m <= MAX_CONE_EDGES:
        return None
    tables = _tables(m)
    ring = tables.ring
    middle = generators.sum(axis=1) / m  # (3, 6): o_i
    spans = (2.0 / m) * (ring.T @ generators)  # (3, 2, 6): U_iᵀ
    if (
        np.abs(middle[:, None, :] + ring @ spans - generators).max()
        > STRUCTURE_TOL * np.abs(generators).max()
    ):
        return None
    # Two contacts pushing the same way (opposite faces of a box) have polygons whose force
    # parts share a plane: facets through both are then ties, left to qhull at once.
    # The polygons' centres' forces are the unit pushes, whose cosines are their products.
    pushes = middle[:, :3]
    if np.max(np.sum(pushes[[0, 0, 1]] * pushes[[1, 2, 2]], axis=1)) > 1.0 - PARALLEL_TOL:
        return None
    centre = middle.sum(axis=0) / 3.0
    # The map from a hyperplane's a to its nine values (α_i, β_i), as rows.
    image = np.concatenate([(middle - centre)[:, None, :], spans], axis=1).reshape(9, 6)
    left, sing, right = np.linalg.svd(image)
    if not sing[5] > CONDITION_TOL * sing[0]:
        return None
    null = left[:, 6:]  # (9, 3): the nine values y of a hyperplane have nullᵀ y = 0
    blocks = null.reshape(3, 3, 3)  # (contact, value, equation)
    # The columns of the parameters: the 3m edge steps, then each contact's unit values.
    columns = np.concatenate(
        [np.einsum("vc,ice->ive", tables.steps, blocks).reshape(3 * m, 3), blocks.reshape(9, 3)]
    )
    rhs = -blocks[:, 0].sum(axis=0)  # the equations' terms of every α_i = 1, moved over

    # Cramer on three columns x, y, z for every candidate, from the table of
    # det[E_p, E_q, u] for u the columns and the right-hand side.
    first, second = columns[:, [1, 2, 0]], columns[:, [2, 0, 1]]
    across = first[:, None, :] * second[None, :, :] - second[:, None, :] * first[None, :, :]
    dets = across.reshape(-1, 3) @ np.column_stack([columns.T, rhs])
    with np.errstate(divide="ignore", invalid="ignore"):
        params = dets.ravel()[tables.numerators] / dets.ravel()[tables.determinants]
    # Edge–edge–edge and polygon–edge–vertex: facets when every parameter is positive.
    lowest = params[:, :-3].min(axis=0)  # NaN for a singular system, which is no facet
    valid_params = lowest > FACET_TOL
    # Polygon–polygon–empty: the empty contact's values (α_l − 1, β_l), its polygon inside.
    margin = -params[0, -3:] - np.max(ring @ params[1:, -3:], axis=0)
    if np.any((lowest > -FACET_TOL) & ~valid_params) or np.any(np.abs(margin) <= FACET_TOL):
        return None
    valid = np.concatenate([valid_params, margin > FACET_TOL])
    counts = np.bincount(tables.ridges[valid[tables.owners]], minlength=tables.code_base**3)
    if not np.any(valid) or not np.all((counts == 0) | (counts == 2)):
        return None

    # The facets' a: every α_i = 1 plus the parameters times their columns' planes.
    to_plane = ((right.T / sing) @ left[:, :6].T).reshape(6, 3, 3)  # a from the nine values
    base_plane = to_plane[:, :, 0].sum(axis=1)
    column_planes = np.concatenate(
        [
            np.einsum("dic,vc->ivd", to_plane, tables.steps).reshape(3 * m, 6),
            to_plane.reshape(6, 9).T,
        ]
    )
    chosen = np.flatnonzero(valid)
    planes = base_plane + np.einsum(
        "qk,kqd->kd", params[:, chosen], column_planes[tables.edges[chosen]]
    )
    radius = float(np.min((1.0 + planes @ centre) / np.linalg.norm(planes, axis=1)))
    volume = _volume(null, tables, valid) * float(np.prod(sing)) / 720.0
    return HullMeasures(radius, volume)


def _volume(null: FloatArray, tables: _Tables, valid: np.ndarray) -> float:
    """Sum over the facets of ``|det W_F|`` times their factors, where ``W_F`` (6×6) holds
    the facet's points less the centroid and its faces' edge vectors, up to the factor
    ``Π σ`` of the map's singular values: the cone volumes over 720.

    ``W_F = Gᵀ C_F`` with ``G`` (9×6) the map from hyperplanes to the nine values and
    ``C_F`` the block-diagonal coefficients of the facet's columns in each contact's basis
    ``(o_i − c, U_i)``: a vertex ``(1, z_v)``, an edge that and ``(0, z_{v+1} − z_v)``, the
    polygon the identity with the factor ``m sin(2π/m)`` of its triangles. By Cauchy–Binet
    that is a sum of 6×6 minors of ``G`` times small minors of ``C_F``, and each 6×6 minor
    is, by Jacobi's identity, ± the 3×3 minor of the orthonormal null basis (9×3) on the
    rows left out.
    """
    dets = tables.volume_map @ det3(null[tables.minors])
    return float(np.sum(np.abs(dets[valid])))
