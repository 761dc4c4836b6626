"""Minimum friction coefficient for a squeezing grasp in equilibrium.

The problem: the smallest μ for which contact forces ``f_i = c_i · (−n_i) + t_i`` with
normal components ``c_i >= 1`` N (every digit squeezes) and tangential parts inside the
friction cones, ``|t_i| <= μ c_i``, sum to zero force and zero torque about the reference,
or balance a given external wrench.

The friction constraint is bilinear in μ and ``c_i``, and the optimum is in general an
algebraic number of higher degree in the data (three contacts in a plane lead to a cubic),
so no single linear program gives it. For fixed μ, though, feasibility is a linear program
(HiGHS through its own bindings, one model per solve re-solved warm as μ or the weights
change, :mod:`preshape.quality.program`), and it is monotone
in μ. The solve therefore has up to three parts:

1. A candidate: in a plane, the exact optimum from the grasp's critical twists
   (:mod:`preshape.quality.planar`), with forces at it plus ``tol`` from the extreme rays
   of the balanced wedge weights (:mod:`preshape.quality.balance`) when they exist; in
   3-D, for three contacts, the least friction at which every pyramid meets the plane of
   the points, with forces in that plane the same way (:func:`_plane_forces`); otherwise
   a lower bound from the twists that Farkas' lemma offers as proofs of too little
   friction, by a Dinkelbach iteration over small linear programs
   (:func:`_relaxed_lower_bound`). For two or three contacts it starts from the friction
   that turns each push into the line or plane that their forces must lie in
   (:func:`_flat_forces_bound`, or the pyramids' tighter bound). Its last program, at the
   bound plus ``tol``, has no such twist, and its dual values are then contact forces at
   that μ: when they balance with every contact pushing, they make the bound the answer.
2. Otherwise one feasibility program at the candidate (plus ``tol``): forces found there
   make the candidate the answer, since it is also a lower bound.
3. Otherwise (a 3-D optimum where a contact's best proof leaves it untouched, or an
   external wrench), bisection over feasibility programs, from the candidate as lower end
   and the friction ratio of forces without friction bound as upper end; every feasible
   program lowers the upper end to its solution's ratio. A program without friction bound
   that has no solution means no μ helps. The answer is within ``tol · max(1, μ)``; where
   the optimum is only approached in the limit (a contact that must push can only be
   balanced by unbounded forces elsewhere), it is that limit.

In a plane the friction cone has its two exact edges, so the result is exact. In 3-D the
cone is the pyramid inscribed in the circular cone on ``cone_edges`` edges, so the exact
coefficient lies in ``[μ cos(π / K), μ]``; the result states that bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from preshape.errors import QualityError
from preshape.quality.balance import balancing_weights
from preshape.quality.contacts import (
    ContactWrenches,
    FloatArray,
    best_plane,
    contact_wrenches,
    cross,
    reference_and_length,
    validate_contacts,
)
from preshape.quality.planar import critical_friction
from preshape.quality.program import INF, LinearProgram

#: Bound on the twist's coordinates. The ratios are the same for every multiple of a
#: twist; the programs take twists sliding by at most 1 at every contact (a tighter
#: normalisation than a box on the twist, in fewer steps), and this bound only closes the
#: twists that slide nowhere.
TWIST_BOUND = 1e3

#: Largest wrench residual (N, torques over the characteristic length) of forces read off
#: duals, with the least normal component scaled to 1 N.
DUAL_RESIDUAL = 1e-9


#: Most contacts whose planar minimum is certified by wedge forces without a linear program:
#: the certificate enumerates the 4-subsets of the 2N wedge edges, O(N⁴).
WEDGE_CONTACTS = 6


@dataclass(frozen=True)
class MinFriction:
    """The minimum friction coefficient of a grasp; falsy when no μ gives equilibrium.

    Attributes
    ----------
    mu : float
        Smallest friction coefficient for equilibrium (``inf`` when infeasible at any μ).
    feasible : bool
        True when some finite μ gives equilibrium.
    reason : str
        Why it is infeasible; empty when feasible.
    forces : (N, 3) float
        Contact forces in newtons, world frame, at ``mu``, each with a normal component of
        at least 1 N; NaN when infeasible.
    planar : bool
        True when solved in the grasp plane with exact friction cones.
    error_bound : float
        The exact (circular-cone) coefficient lies in ``[mu − error_bound, mu]``: 0 in a
        plane, ``mu (1 − cos(π / cone_edges))`` in 3-D.
    """

    mu: float
    feasible: bool
    reason: str
    forces: FloatArray
    planar: bool
    error_bound: float

    def __bool__(self) -> bool:
        return self.feasible


def min_friction(
    points: ArrayLike,
    normals: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    external_wrench: ArrayLike | None = None,
    cone_edges: int = 8,
    planar: bool | None = None,
    planar_tol: float = 1e-9,
    tol: float = 1e-6,
) -> MinFriction:
    """Smallest friction coefficient for which the contacts hold the object in equilibrium.

    Parameters
    ----------
    points : (N, 3) float, metres
        Contact points, N >= 2.
    normals : (N, 3) float
        Outward surface normals of the object at the contacts (any non-zero length); the
        digits push along the inward normals with normal components of at least 1 N.
    reference : (3,) float, metres, optional
        Point that torques are taken about (default: contact centroid).
    external_wrench : (6,) float, optional
        ``(fx, fy, fz, tx, ty, tz)`` in N and N·m about ``reference`` acting on the object
        (for example its weight), to be balanced too. Its size counts relative to the 1 N
        least normal component.
    cone_edges : int
        Edges of the linearised friction cone in 3-D (>= 3).
    planar : bool, optional
        True: solve in the best-fit plane of the contacts; False: solve in 3-D; None (default):
        in the plane when contacts and normals lie in one plane within ``planar_tol``.
    planar_tol : float
        Relative tolerance on the planarity of points and normals.
    tol : float
        Tolerance on μ, relative above 1 and absolute below.
    """
    p, n = validate_contacts(points, normals)
    for name, value in (("tol", tol), ("planar_tol", planar_tol)):
        if not (np.isfinite(value) and value > 0.0):
            raise QualityError(f"{name} must be a positive number, got {value!r}")
    ref, length = reference_and_length(p, reference=reference, length=None)
    plane, misfit = best_plane(p, n)
    use_plane = misfit <= planar_tol if planar is None else bool(planar)
    wrenches = contact_wrenches(
        p,
        n,
        reference=ref,
        length=length,
        cone_edges=cone_edges,
        plane_normal=plane if use_plane else None,
    )
    target = -wrenches.external(external_wrench)
    shrink = 0.0 if use_plane else 1.0 - float(np.cos(np.pi / cone_edges))

    programs = None
    lower = 0.0
    if external_wrench is None:
        certified = None
        if use_plane:
            lower = critical_friction(wrenches.normal, wrenches.tangent[:, 0])[0]
            if p.shape[0] <= WEDGE_CONTACTS:
                certified = _wedge_forces(wrenches, mu=lower + tol * max(1.0, lower))
        else:
            start = _flat_forces_bound(p, wrenches.inward)
            if p.shape[0] == 3:
                start, certified = _plane_forces(p, wrenches, start=start, tol=tol)
            if certified is None:
                lower, certified = _relaxed_lower_bound(wrenches, start=start, tol=tol)
            else:
                lower = start
        if certified is None and np.isfinite(lower):
            programs = _Equilibrium(wrenches, target)
            certified = programs.solve(mu=lower + tol * max(1.0, lower))
        if certified is not None:
            forces = wrenches.world_forces(*certified)
            return MinFriction(lower, True, "", forces, use_plane, lower * shrink)
    if programs is None:
        programs = _Equilibrium(wrenches, target)
    free = programs.solve(mu=None)
    if free is None:
        return _infeasible(p.shape[0], use_plane, "no contact forces balance at any friction")
    mu, solution = _bisect(programs, free, lower=lower, tol=tol)
    normal, tangential = solution
    forces = wrenches.world_forces(normal, tangential)
    return MinFriction(mu, True, "", forces, use_plane, mu * shrink)


def _wedge_forces(wrenches: ContactWrenches, *, mu: float) -> tuple[FloatArray, FloatArray] | None:
    """Forces ``(normal components (N,), edge forces (N, 2))`` of a planar grasp at
    friction ``mu`` from the extreme rays of its balanced wedge weights, or None."""
    edges = wrenches.normal[:, None, :] + mu * wrenches.tangent  # (N, 2, 3)
    weights = balancing_weights(edges, residual=DUAL_RESIDUAL)
    if weights is None:
        return None
    return weights.sum(axis=1), mu * weights


def _infeasible(count: int, planar: bool, reason: str) -> MinFriction:
    return MinFriction(np.inf, False, reason, np.full((count, 3), np.nan), planar, 0.0)


def _ratio(solution: tuple[FloatArray, FloatArray]) -> float:
    """Friction used by a solution: the largest (sum of edge forces) / (normal component)."""
    normal, tangential = solution
    return float(np.max(tangential.sum(axis=1) / normal))


class _Equilibrium:
    """The feasibility programs of one solve, on one warm-started model: contact forces
    summing to ``target`` with normal components >= 1 and friction ratio <= μ (or no
    friction bound), least total squeeze first.

    Variables are the normal components ``c`` (N) and the edge forces ``t`` (N·K); rows the
    ``D`` wrench equations and one friction row ``Σ_k t_ik − μ c_i <= 0`` per contact, whose
    μ coefficients and upper bounds are all that change between solves.
    """

    def __init__(self, wrenches: ContactWrenches, target: FloatArray) -> None:
        count, edges, dim = wrenches.tangent.shape
        balance = np.hstack([wrenches.normal.T, wrenches.tangent.reshape(count * edges, dim).T])
        friction = np.hstack([-np.eye(count), np.kron(np.eye(count), np.ones((1, edges)))])
        self._program = LinearProgram(
            np.concatenate([np.ones(count), np.zeros(count * edges)]),
            np.vstack([balance, friction]),
            np.concatenate([target, np.full(count, -INF)]),
            np.concatenate([target, np.zeros(count)]),
            np.concatenate([np.ones(count), np.zeros(count * edges)]),
            np.full(count * (edges + 1), INF),
        )
        self._rows = dim + np.arange(count)
        self._shape = (count, edges)
        self._bounded = True

    def solve(self, *, mu: float | None) -> tuple[FloatArray, FloatArray] | None:
        """Forces at friction ``mu`` (no bound when None) as ``(normal components (N,),
        edge forces (N, K))``, or None if there are none."""
        count, edges = self._shape
        if (mu is not None) != self._bounded:
            self._bounded = mu is not None
            upper = 0.0 if self._bounded else INF
            self._program.set_row_bounds(self._rows, np.full(count, -INF), np.full(count, upper))
        if mu is not None:
            self._program.set_coefficients(self._rows, np.arange(count), np.full(count, -mu))
        solved = self._program.solve()
        if solved is None:
            return None
        x = solved[0]
        return x[:count], x[count:].reshape(count, edges)


def _bisect(
    programs: _Equilibrium,
    free: tuple[FloatArray, FloatArray],
    *,
    lower: float,
    tol: float,
) -> tuple[float, tuple[FloatArray, FloatArray]]:
    """Smallest μ with equilibrium, by bisection over feasibility linear programs.

    ``free`` is a solution without friction bound; its friction ratio is the first upper
    end, ``lower`` a known infeasible (or critical) μ the lower end. Every feasible solution
    found lowers the upper end to its own friction ratio.
    Stops when the bracket is narrower than ``tol · max(1, μ)``.
    """
    best = free
    high = _ratio(free)
    low = min(lower, high) if np.isfinite(lower) else 0.0
    while high - low > tol * max(1.0, high):
        # Geometric steps while the bracket spans orders of magnitude (the ratio of forces
        # without friction bound can be huge), arithmetic ones once it is narrow.
        floor = max(low, tol)
        mid = float(np.sqrt(floor * high)) if high > 4.0 * floor else 0.5 * (low + high)
        found = programs.solve(mu=mid)
        if found is None:
            low = mid
        else:
            best = found
            high = min(mid, _ratio(found))
    return high, best


def _relaxed_lower_bound(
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


def _flat_forces_bound(points: FloatArray, inward: FloatArray) -> float:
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


def _plane_forces(
    points: FloatArray, wrenches: ContactWrenches, *, start: float, tol: float
) -> tuple[float, tuple[FloatArray, FloatArray] | None]:
    """The least friction at which each of three contacts' pyramids meets the plane of the
    points, and forces ``(normal components (N,), edge forces (N, K))`` at that bound plus
    ``tol · max(1, μ)`` when they exist there: then the bound is the answer.

    Without external wrench, three contact forces lie in the plane of their points
    (:func:`_flat_forces_bound`). With a unit normal component, contact i's force is
    ``u_i + μ q`` for ``q`` in the polygon of its K edge directions ``d_ik``; in the plane
    when ``q·k = −u_i·k / μ`` (k the plane's normal), which the polygon reaches from
    ``μ_i = |u_i·k| / max_k(∓ d_ik·k)`` on: a lower bound on the minimum that the pyramid
    makes tighter than :func:`_flat_forces_bound`'s ``start``. Above it the line cuts the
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
