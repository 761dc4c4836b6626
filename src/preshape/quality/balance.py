"""Balanced contact forces in a plane, without a linear program.

Where every contact's force is confined to a wedge in one plane (a planar grasp's exact
friction cone, or a 3-D pyramid cut by the plane that three contact forces must lie in),
the forces that balance are the non-negative weights ``w`` of the wedges' edge wrenches
``g_ik`` (planar wrenches ``(fx, fy, τ / length)``, each edge with a unit normal component)
with ``Σ w_ik g_ik = 0``. That is a polyhedral cone in the weights, and its extreme rays
have at most four non-zero weights (the wrenches have rank 3): the null vectors of the 3×4
systems of four edges, by cofactors, that are of one sign. A point of the cone on which
every contact pushes exists exactly when the rays together touch every contact; their sum
is one. All of it is a few array operations, and the forces are checked before use.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from preshape.arrays import FloatArray, read_only
from preshape.quality.contacts import det3

#: Ray weights within this (relative to the ray's largest) of zero count as zero.
RAY_TOL = 1e-12


@lru_cache(maxsize=8)
def _subsets(count: int) -> tuple[np.ndarray, np.ndarray]:
    """The 4-subsets (S, 4) of ``2 · count`` edges, and for each position the other three
    (4, 3); read-only."""
    subsets = np.array(list(combinations(range(2 * count), 4)))
    others = np.array([[j for j in range(4) if j != k] for k in range(4)])
    return read_only(subsets), read_only(others)


def balancing_weights(edges: FloatArray, *, residual: float) -> FloatArray | None:
    """Weights (N, 2) >= 0 of two edge wrenches per contact that sum to zero, with every
    contact's pair summing to at least 1 (the least exactly 1); None when no such weights
    exist or round-off leaves their sum off zero by more than ``residual``.

    Parameters
    ----------
    edges : (N, 2, 3) float
        The planar wrenches of each contact's two wedge edges, N >= 2.
    residual : float
        Largest wrench (scaled units) the weights may leave unbalanced.
    """
    count = edges.shape[0]
    subsets, others = _subsets(count)
    columns = edges.reshape(2 * count, 3)
    chosen = columns[subsets]  # (S, 4, 3)
    # The null vector of four columns: signed 3×3 cofactors.
    rays = det3(chosen[:, others]) * np.array([1.0, -1.0, 1.0, -1.0])  # (S, 4)
    size = np.abs(rays).max(axis=1)
    lowest, highest = rays.min(axis=1), rays.max(axis=1)
    positive = lowest >= -RAY_TOL * size
    negative = highest <= RAY_TOL * size
    usable = (positive | negative) & (size > 0.0)
    if not np.any(usable):
        return None
    signed = np.where(negative[:, None], -rays, rays)[usable] / size[usable, None]
    weights = np.asarray(
        np.bincount(
            subsets[usable].ravel(), weights=np.maximum(signed, 0.0).ravel(), minlength=2 * count
        ),
        dtype=np.float64,
    ).reshape(count, 2)
    pushes = weights.sum(axis=1)
    least = float(pushes.min())
    if not least > 0.0:
        return None
    weights /= least
    if float(np.abs(weights.reshape(-1) @ columns).max()) > residual:
        return None
    return weights
