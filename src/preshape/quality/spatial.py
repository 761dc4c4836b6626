"""The minimum friction of a grasp in 3-D: lower bounds, with the forces that certify them.

For a grasp whose contacts do not lie in one plane, :func:`~preshape.quality.min_friction`
starts from a lower bound on the minimum friction coefficient and, where it can, from contact
forces at that bound plus its tolerance, which make the bound the answer (a lower bound with
forces at it is the minimum):

- :func:`flat_forces_bound`: two or three contacts' forces lie on the line or in the plane of
  their points, and turning each push into it takes friction;
- :func:`plane_forces`: for three contacts, the least friction at which each friction pyramid
  meets the plane of the points, with balanced forces in the plane when there are any;
- :func:`relaxed_lower_bound`: the supremum of the friction that the twists Farkas' lemma
  offers prove too small, by a Dinkelbach iteration over small linear programs, with forces
  from the last program's duals.
"""

from __future__ import annotations

import numpy as np

from preshape.arrays import FloatArray
from preshape.quality.balance import balancing_weights
from preshape.quality.contacts import ContactWrenches, cross
from preshape.quality.program import INF, LinearProgram

#: Bound on the twist's coordinates. The ratios are the same for every multiple of a
#: twist; the programs take twists sliding by at most 1 at every contact (a tighter
#: normalisation than a box on the twist, in fewer steps), and this bound only closes the
#: twists that slide nowhere.
TWIST_BOUND = 1e3

#: Largest wrench residual (N, torques over the characteristic length) of forces read off
#: duals, with the least normal component scaled to 1 N.
DUAL_RESIDUAL = 1e-9


def flat_forces_bound(points: FloatArray, inward: FloatArray) -> float:
    """A lower bound on the minimum friction of two or three contacts without external
    wrench, from the flat that their forces must lie in; 0 for more contacts or a flat
    that the points do not fix (coincident or collinear points).

    Moments about the line through two of three contacts leave only the third force, which
    must therefore lie in the plane of the three points; two forces must lie on the line
    through their points. A push ``u_i`` at an angle ``α_i`` to that flat takes a
    tangential force of at least ``tan α_i`` times the normal one to turn the contact force
    into it, in the circular cone and so in the pyramid inscribed in it. Two pushes that
    point the same way along their line need infinite friction.

    Parameters
    ----------
    points : (N, 3) float, metres
    inward : (N, 3) float
        Unit inward normals.
    """
    count = points.shape[0]
    if count == 3:
        first, second = points[1] - points[0], points[2] - points[0]
        axis = cross(first, second)
        scale = float(np.linalg.norm(first) * np.linalg.norm(second))
    elif count == 2:
        axis = points[1] - points[0]
        scale = float(np.abs(points).max())
    else:
        return 0.0
    size = float(np.linalg.norm(axis))
    if not size > 1e-9 * scale:
        return 0.0
    along = np.minimum(np.abs(inward @ (axis / size)), 1.0)
    # Sine and cosine of each push's angle to the plane (axis its normal) or the line.
    sine, cosine = (
        (along, np.sqrt(1.0 - along**2)) if count == 3 else (np.sqrt(1.0 - along**2), along)
    )
    if np.any(cosine <= 1e-12):
        return 0.0
    if count == 2 and (inward[0] @ axis) * (inward[1] @ axis) > 0.0:
        # Both pushes point the same way along the line: the forces, opposite along it,
        # cannot both push.
        return float(np.inf)
    return float(np.max(sine / cosine))


def plane_forces(
    points: FloatArray, wrenches: ContactWrenches, *, start: float, tol: float
) -> tuple[float, tuple[FloatArray, FloatArray] | None]:
    """The least friction at which each of three contacts' pyramids meets the plane of the
    points, and forces ``(normal components (N,), edge forces (N, K))`` at that bound plus
    ``tol · max(1, μ)`` when they exist there: then the bound is the answer.

    Without external wrench, three contact forces lie in the plane of their points
    (:func:`flat_forces_bound`). With a unit normal component, contact i's force is
    ``u_i + μ q`` for ``q`` in the polygon of its K edge directions ``d_ik``; in the plane
    when ``q·k = −u_i·k / μ`` (k the plane's normal), which the polygon reaches from
    ``μ_i = |u_i·k| / max_k(∓ d_ik·k)`` on: a lower bound on the minimum that the pyramid
    makes tighter than :func:`flat_forces_bound`'s ``start``. Above it the line cuts the
    polygon in a segment whose ends bound a wedge of forces in the plane, and
    :func:`~preshape.quality.balance.balancing_weights` finds balanced forces in the wedges
    when there are any. Returns ``(start, None)`` where the plane is not fixed or a push is
    perpendicular to it.
    """
    first_side, second_side = points[1] - points[0], points[2] - points[0]
    axis = cross(first_side, second_side)
    size = float(np.linalg.norm(axis))
    if not size > 1e-9 * float(np.linalg.norm(first_side) * np.linalg.norm(second_side)):
        return start, None
    k = axis / size
    rise = wrenches.inward @ k  # (N,): u_i·k
    along = wrenches.directions @ k  # (N, K): d_ik·k
    reach = np.max(np.where(rise[:, None] >= 0.0, -along, along), axis=1)
    if not np.all(reach > 0.0):
        return start, None
    bound = max(start, float(np.max(np.abs(rise) / reach)))
    mu = bound + tol * max(1.0, bound)
    # Where the line q·k = −u·k / μ crosses the polygon's edges (k, k + 1), going up and down.
    level = along + (rise / mu)[:, None]  # (N, K): d_ik·k − (−u_i·k / μ)
    after = np.roll(level, -1, axis=1)
    up = (level <= 0.0) & (after > 0.0)
    down = (level > 0.0) & (after <= 0.0)
    if not (np.all(up.sum(axis=1) == 1) and np.all(down.sum(axis=1) == 1)):
        return bound, None
    count, edges = along.shape
    # Flat indices into (N, K) of the crossed edges' first and second vertices, (N, 2) each.
    start_vertex = np.arange(count)[:, None] * edges + np.column_stack(
        [np.argmax(up, axis=1), np.argmax(down, axis=1)]
    )
    end_vertex = start_vertex + np.where(start_vertex % edges == edges - 1, 1 - edges, 1)
    below, above = level.ravel()[start_vertex], level.ravel()[end_vertex]
    share = below / (below - above)  # (N, 2): how far along its edge each end lies
    directions = wrenches.directions.reshape(-1, 3)
    ends = directions[start_vertex] + share[..., None] * (
        directions[end_vertex] - directions[start_vertex]
    )
    forces = wrenches.inward[:, None, :] + mu * ends  # (N, 2, 3), in the plane
    e1 = first_side / np.linalg.norm(first_side)
    # Moments about the normal k through the centroid: (arm × f)·k = f·(k × arm).
    lever = cross(np.broadcast_to(k, points.shape), points - points.mean(axis=0))
    torque = np.sum(forces * lever[:, None, :], axis=2) / wrenches.length
    planar = np.concatenate(
        [forces @ np.column_stack([e1, cross(k, e1)]), torque[..., None]], axis=2
    )
    weights = balancing_weights(planar, residual=DUAL_RESIDUAL)
    if weights is None:
        return bound, None
    scaled = mu * weights
    tangential = np.asarray(
        np.bincount(
            np.concatenate([start_vertex.ravel(), end_vertex.ravel()]),
            weights=np.concatenate([(scaled * (1.0 - share)).ravel(), (scaled * share).ravel()]),
            minlength=count * edges,
        ),
        dtype=np.float64,
    ).reshape(count, edges)
    normal = weights.sum(axis=1)
    residual = wrenches.normal.T @ normal + np.einsum("nk,nkd->d", tangential, wrenches.tangent)
    if np.abs(residual).max() > DUAL_RESIDUAL:
        return bound, None
    return bound, (normal, tangential)


def relaxed_lower_bound(
    wrenches: ContactWrenches, *, start: float, tol: float, max_iter: int = 50
) -> tuple[float, tuple[FloatArray, FloatArray] | None]:
    """``sup_y min_i N_i(y) / D_i(y)`` over twists ``y``, by the Dinkelbach
    iteration of Crouzeix, Ferland and Schaible from ``start`` (a lower bound on the
    minimum friction), to within ``tol · max(1, μ)`` below; with contact forces at the
    bound plus that margin when the last program's duals give some.

    ``N_i(y) = −a_i·y`` and ``D_i(y) = max_k b_ik·y`` for the wrenches ``a_i`` of unit pushes
    and ``b_ik`` of unit tangential forces. A twist with ``N_i − μ D_i > 0`` at every contact
    proves μ too small (Farkas), so this is a lower bound on the minimum friction; it is the
    minimum unless the best twists leave some contact untouched (``N_i = D_i = 0``), that is
    unless the optimum lets a contact stop pushing. Each step solves
    ``max_y min_i w_i (N_i(y) − λ' D_i(y))`` at ``λ' = λ + tol · max(1, λ)``, with ``w_i``
    the last ``1 / D_i`` (which makes the convergence superlinear), and moves λ up to the
    smallest ratio of the new twist; once no twist is left at ``λ'`` (every twist found
    has a margin ``N_i − λ' D_i`` within round-off of zero at some contact), λ is within
    the margin of the supremum, and the program's duals are forces at ``λ'``
    (:func:`_dual_forces`). Returns ``(inf, None)`` when a twist slides at no contact,
    which no friction resists; a ``start`` above the supremum (which it may be when the
    optimum lets a contact stop pushing) as it is.
    """
    if not np.isfinite(start):
        return start, None
    count, edges, dim = wrenches.tangent.shape
    # Variables: y (dim), z, s (count); minimise −z subject to
    # z / w_i + a_i·y + λ s_i <= 0 and b_ik·y − s_i <= 0, 0 <= s_i <= 1 standing for D_i(y).
    # Only the z and s_i coefficients of the first N rows change between steps.
    pushes = np.hstack([wrenches.normal, np.ones((count, 1)), np.eye(count)])
    slides = np.hstack(
        [
            wrenches.tangent.reshape(count * edges, dim),
            np.zeros((count * edges, 1)),
            -np.repeat(np.eye(count), edges, axis=0),
        ]
    )
    cost = np.zeros(dim + 1 + count)
    cost[dim] = -1.0
    program = LinearProgram(
        cost,
        np.vstack([pushes, slides]),
        np.full(count * (edges + 1), -INF),
        np.zeros(count * (edges + 1)),
        np.concatenate([np.full(dim, -TWIST_BOUND), [-INF], np.zeros(count)]),
        np.concatenate([np.full(dim, TWIST_BOUND), [INF], np.ones(count)]),
    )
    # The changing coefficients: the z column's 1 / w_i, then the s_i columns' λ.
    rows = np.tile(np.arange(count), 2)
    cols = np.concatenate([np.full(count, dim), dim + 1 + np.arange(count)])
    lam = start
    inverse_weight = np.ones(count)
    for _ in range(max_iter):
        trial = lam + tol * max(1.0, lam)
        program.set_coefficients(rows, cols, np.concatenate([inverse_weight, [trial] * count]))
        solved = program.solve()
        if solved is None:
            return lam, None
        y = solved[0][:dim]
        push = -wrenches.normal @ y
        slide = np.max(wrenches.tangent @ y, axis=1)
        # Round-off in the twist's unit wrenches: margins below it prove nothing.
        noise = 1e-12 * max(1.0, trial) * float(np.abs(y).max())
        if not float(np.min(push - trial * slide)) > noise:
            return lam, _dual_forces(program, wrenches, mu=trial, tol=tol)
        sliding = slide > noise
        if not np.any(sliding):
            return float(np.inf), None
        # Every margin is positive, so the smallest ratio is above ``trial``.
        lam = float(np.min(push[sliding] / slide[sliding]))
        # Weights 1 / D_i up to a common factor, which leaves the step alone, chosen for
        # coefficients 1 / w_i of at most 1; the floor keeps the weights finite.
        most = float(slide.max())
        inverse_weight = np.maximum(slide, 1e-6 * most) / most
    return lam, None


def _dual_forces(
    program: LinearProgram, wrenches: ContactWrenches, *, mu: float, tol: float
) -> tuple[FloatArray, FloatArray] | None:
    """Forces ``(normal components (N,), edge forces (N, K))`` at friction ``mu`` from the
    duals of a twist program with no twist left, or None unless every contact pushes.

    The duals of the push rows are normal components and those of the slide rows edge
    forces, with friction ratio at most ``mu`` and wrench residual the program's optimum;
    a program with several dual optima may return one where a contact does not push.
    Scaled to a least normal component of 1 N, they count only if they balance within
    :data:`DUAL_RESIDUAL` and keep within ``mu`` up to ``10⁻³ tol``.
    """
    count, edges, _ = wrenches.tangent.shape
    duals = -program.row_duals()
    least = float(duals[:count].min())
    if not least > 0.0:
        return None
    normal = duals[:count] / least
    tangential = np.maximum(duals[count:], 0.0).reshape(count, edges) / least
    residual = wrenches.normal.T @ normal + np.einsum("nk,nkd->d", tangential, wrenches.tangent)
    ratio = float(np.max(tangential.sum(axis=1) / normal))
    if np.abs(residual).max() > DUAL_RESIDUAL or ratio > mu + 1e-3 * tol * max(1.0, mu):
        return None
    return normal, tangential
