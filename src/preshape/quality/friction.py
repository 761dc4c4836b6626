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
   3-D, a lower bound with forces that certify it where they exist
   (:mod:`preshape.quality.spatial`): for three contacts, the least friction at which every
   pyramid meets the plane of the points, with forces in that plane the same way;
   otherwise a lower bound from the twists that Farkas' lemma offers as proofs of too
   little friction, by a Dinkelbach iteration over small linear programs. For two or three
   contacts it starts from the friction that turns each push into the line or plane that
   their forces must lie in (or the pyramids' tighter bound). Its last program, at the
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

from preshape.arrays import FloatArray
from preshape.errors import QualityError
from preshape.quality.balance import balancing_weights
from preshape.quality.contacts import (
    ContactWrenches,
    best_plane,
    contact_wrenches,
    reference_and_length,
    validate_contacts,
)
from preshape.quality.planar import critical_friction
from preshape.quality.program import INF, LinearProgram
from preshape.quality.spatial import (
    DUAL_RESIDUAL,
    flat_forces_bound,
    plane_forces,
    relaxed_lower_bound,
)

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
            start = flat_forces_bound(p, wrenches.inward)
            if p.shape[0] == 3:
                start, certified = plane_forces(p, wrenches, start=start, tol=tol)
            if certified is None:
                lower, certified = relaxed_lower_bound(wrenches, start=start, tol=tol)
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
