"""Merging patches that are one surface: across the two views, and split within one view.

Two patches merge when they are both planar or both curved, one model of the higher of their
two orders fits the union within the RMS limit, and they are near each other: planes when some
point of one lies within a few pixels of the other (coplanar faces apart stay apart); curved
surfaces within the fitted radius (the two views of a cylinder may meet only at its
silhouette, where neither sees it). Groups grow by union-find, each merge checked with one fit
to all the members of both groups. Curved groups seen from different views get
``cross_view_slack`` times the RMS limit: a real curved surface (a can, a fruit) departs
from one quadric more over both of its sides than over the one a view sees, and without the
merge neither side alone opposes anything. Groups whose normals face opposite ways along the
fitted surface's normals stay apart: the inside and the outside of a thin wall.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from preshape.arrays import FloatArray
from preshape.segmentation.growing import Patch
from preshape.segmentation.models import ORDER, FitFailure, fit, rms
from preshape.segmentation.view import ViewData, rms_limit

# Patches whose points come within this many grid spacings of each other are neighbours.
_NEAR_PIXELS = 3.0
_MAX_POINTS = 800
# Planes further apart in direction than this (cos of 10 degrees) are not tried as one.
_PLANE_COS = float(np.cos(np.radians(10.0)))
# Groups whose normals face along the fitted surface's by a mean cosine beyond this, one
# each way, are the two sides of a wall; a group of about tangent normals (a silhouette's)
# decides nothing.
_SIDE = 0.5


def _sample(arr: FloatArray, limit: int) -> FloatArray:
    return arr[:: -(-len(arr) // limit)]


def merge_patches(
    patches: list[Patch],
    views: dict[int, ViewData],
    *,
    fit_sigmas: float,
    cross_view_slack: float,
) -> list[list[int]]:
    """Groups of indices into ``patches`` that are one surface, each group sorted;
    ``cross_view_slack`` is the factor on the RMS limit for curved groups that only
    different views saw."""
    n = len(patches)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    pts = [_sample(views[p.view_id].points[p.mask], _MAX_POINTS) for p in patches]
    nrm = [_sample(views[p.view_id].normals[p.mask], _MAX_POINTS) for p in patches]
    sig = [_sample(views[p.view_id].point_sigma[p.mask], _MAX_POINTS) for p in patches]
    near = [_NEAR_PIXELS * views[p.view_id].spacing for p in patches]
    orders = [ORDER.index(p.surface.kind) for p in patches]
    normals = [np.asarray(p.surface.params().get("normal", np.zeros(3))) for p in patches]
    for i, p in enumerate(patches):
        if orders[i] > 0:
            # A general quadric has no radius; allow its points' own extent.
            size = p.surface.params().get("radius", float(np.ptp(pts[i], axis=0).max()))
            near[i] = max(near[i], float(size))
    boxes = [(q.min(axis=0), q.max(axis=0)) for q in pts]
    trees: dict[int, cKDTree] = {}
    members = [[i] for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if root(i) == root(j) or (orders[i] == 0) != (orders[j] == 0):
                continue
            if orders[i] == 0 and abs(normals[i] @ normals[j]) < _PLANE_COS:
                continue
            gap = max(near[i], near[j])
            if np.any(boxes[i][0] - gap > boxes[j][1]) or np.any(boxes[j][0] - gap > boxes[i][1]):
                continue
            tree = trees.setdefault(i, cKDTree(pts[i]))
            d, _ = tree.query(pts[j], distance_upper_bound=gap)
            if not np.isfinite(d).any():
                continue
            # The whole of both groups must be one surface, or chains of small patches along
            # a crease would join the faces on either side.
            ri, rj = root(i), root(j)
            both = members[ri] + members[rj]
            union = np.concatenate([pts[k] for k in both])
            union_normals = np.concatenate([nrm[k] for k in both])
            # The largest member's model, where of the same kind, starts an iterative fit.
            largest = max(both, key=lambda k: int(patches[k].mask.sum()))
            surface = fit(
                ORDER[max(orders[k] for k in both)],
                union,
                union_normals,
                initial=patches[largest].surface,
            )
            limit = rms_limit(np.concatenate([sig[k] for k in both]), fit_sigmas)
            seen_i = {patches[k].view_id for k in members[ri]}
            seen_j = {patches[k].view_id for k in members[rj]}
            if orders[i] > 0 and not seen_i & seen_j:
                limit *= cross_view_slack
            if isinstance(surface, FitFailure) or rms(surface, union) > limit:
                continue
            # The inside and the outside of a thin wall (a bowl's, a lid's) are two surfaces,
            # however well one model fits both: their normals face opposite ways along it.
            facing = np.einsum("ij,ij->i", union_normals, surface.normals_at(union))
            split = sum(len(pts[k]) for k in members[ri])
            sides = float(facing[:split].mean()), float(facing[split:].mean())
            if min(sides) < -_SIDE and max(sides) > _SIDE:
                continue
            parent[rj] = ri
            members[ri] = both
    return [sorted(members[i]) for i in range(n) if root(i) == i]
