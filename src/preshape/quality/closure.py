"""Force closure: whether the contacts can resist every wrench on the object.

A grasp is in force closure when its primitive contact wrenches positively span the
wrench space (Mishra, Schwartz and Sharir), that is when they span it linearly and some
strictly positive combination of them is zero. The first is a rank test, the second one
feasibility linear program (HiGHS, :mod:`preshape.quality.program`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from preshape.quality.contacts import contact_generators
from preshape.quality.program import INF, LinearProgram


@dataclass(frozen=True)
class ForceClosure:
    """Whether a grasp is in force closure; falsy when it is not.

    Attributes
    ----------
    closed : bool
        True when the contacts can resist any external wrench.
    reason : str
        Why the grasp is not in force closure; empty when it is.
    rank : int
        Dimension spanned by the primitive contact wrenches (6 for a closed grasp).
    """

    closed: bool
    reason: str
    rank: int

    def __bool__(self) -> bool:
        return self.closed


def force_closure(
    points: ArrayLike,
    normals: ArrayLike,
    *,
    mu: float,
    torsional_mu: float | None = None,
    cone_edges: int = 8,
    rank_tol: float = 1e-9,
) -> ForceClosure:
    """Test force closure of point contacts with friction, or of soft-finger contacts.

    Parameters
    ----------
    points : (N, 3) float, metres
        Contact points, N >= 2.
    normals : (N, 3) float
        Outward surface normals of the object at the contacts.
    mu : float
        Coulomb friction coefficient (>= 0); cones linearised on ``cone_edges`` edges,
        inscribed, so the test errs towards "not closed".
    torsional_mu : float, optional
        Soft-finger torsional friction coefficient γ in metres (torsional moment about the
        normal up to ``γ`` times the normal force); None for hard-finger point contacts.
    cone_edges : int
        Edges of each linearised friction cone (>= 3).
    rank_tol : float
        Relative tolerance on singular values for the rank of the contact wrenches.
    """
    generators, _ = contact_generators(
        points, normals, mu=mu, torsional_mu=torsional_mu, cone_edges=cone_edges
    )
    matrix = generators.reshape(-1, generators.shape[2]).T  # (6, M)
    sing = np.linalg.svd(matrix, compute_uv=False)
    rank = int(np.sum(sing > rank_tol * sing[0]))
    if rank < matrix.shape[0]:
        return ForceClosure(
            False, f"the contact wrenches span only {rank} of {matrix.shape[0]} dimensions", rank
        )
    count = matrix.shape[1]
    zeros = np.zeros(matrix.shape[0])
    program = LinearProgram(
        np.zeros(count), matrix, zeros, zeros, np.ones(count), np.full(count, INF)
    )
    if program.solve() is None:
        return ForceClosure(
            False, "some wrench direction cannot be resisted: no internal force is possible", rank
        )
    return ForceClosure(True, "", rank)
