"""Free-form surfaces: adjacent smooth surfaces with no crease between them, merged into one.

A real object's surface (a fruit, a toy, the Stanford bunny) is no plane or quadric: region
growing breaks it into many quadric patches, each too small to grasp. Two surfaces of a view
are one free-form surface when they meet without a crease: along the pixels where they touch
(8-neighbours, neither next to a depth discontinuity), the normals of their fitted models agree
within a tolerance. A crease (a cuboid's edge, a can's rim) turns the normal by its dihedral
angle there, however the surfaces are smoothed; across a smooth surface's patch boundaries the
models, each fitted to its own side, agree to within their fitting error. Surfaces of
different views merge where their points overlap and their normals agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.segmentation.features import Group, oriented_normals, pixels
from preshape.segmentation.models import Kind, Surface
from preshape.segmentation.view import ViewData

# Fewest touching pixel pairs of two surfaces that decide whether they are one.
_MIN_CONTACT = 6
# The neighbours a pixel touches: right, down and the two diagonals (each pair once).
_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1))
_EIGHT = ndimage.generate_binary_structure(2, 2)
# Points of two views this many grid spacings apart or nearer overlap.
_OVERLAP_PIXELS = 1.5
# Points a surface offers to the test of overlap with another view's.
_MAX_OVERLAP_POINTS = 2000


@dataclass(frozen=True, eq=False)
class FreeForm:
    """A free-form surface: the union of smooth ``parts``, each point belonging to the part of
    the member point nearest it, with that member's measured normal (a part's model, fitted
    to its own side, bends away from the surface beyond it).

    Attributes:
        parts: the merged surfaces' fitted models.
        points: (N, 3) float, member points (m).
        normals: (N, 3) float, their measured unit normals.
        owner: (N,) int, the index into ``parts`` of each member point's part.
    """

    parts: tuple[Surface, ...]
    points: FloatArray
    normals: FloatArray
    owner: IntArray
    tree: cKDTree = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tree", cKDTree(self.points))

    @property
    def kind(self) -> Kind:
        return "free-form"

    def distance(self, points: FloatArray) -> FloatArray:
        """(N,) float, distance (m) of ``points`` (N, 3) to the part nearest each."""
        _, nearest = self.tree.query(points)
        owner = self.owner[nearest]
        out = np.empty(len(points))
        for k in np.unique(owner):
            at = owner == k
            out[at] = self.parts[int(k)].distance(points[at])
        return out

    def normals_at(self, points: FloatArray) -> FloatArray:
        """(N, 3) float, the measured unit normal of the member point nearest each of
        ``points`` (N, 3)."""
        _, nearest = self.tree.query(points)
        out: FloatArray = self.normals[nearest]
        return out

    def params(self) -> dict[str, FloatArray | float]:
        """None: a free-form surface is its points and normals."""
        return {}

    def joined(self, view: ViewData, mask: BoolArray) -> FreeForm:
        """This surface with the pixels of ``mask`` (H, W) in ``view`` as members, each of
        the part of the member nearest it."""
        points = pixels(view.points, mask)
        _, nearest = self.tree.query(points)
        return FreeForm(
            parts=self.parts,
            points=np.concatenate([self.points, points]),
            normals=np.concatenate([self.normals, pixels(view.normals, mask)]),
            owner=np.concatenate([self.owner, self.owner[nearest]]),
        )


def smooth_unions(
    groups: list[Group], views: dict[int, ViewData], *, crease_angle: float
) -> list[list[int]]:
    """Indices into ``groups`` of the surfaces that are one smooth surface, each list sorted
    (a surface meeting no other smoothly is a list of one).

    Two surfaces, not both planes, are joined when at least :data:`_MIN_CONTACT` pixel pairs
    where they touch in a view, or where their points of different views overlap, show their
    models' normals (turned to the sensor) at a median angle of at most ``crease_angle``
    (rad).
    """
    n = len(groups)
    firsts: list[IntArray] = []
    seconds: list[IntArray] = []
    cosines: list[FloatArray] = []
    for v, view in views.items():
        a, b, cos = _touching(groups, v, view)
        firsts.append(a)
        seconds.append(b)
        cosines.append(cos)
    a, b, cos = _overlapping(groups, views)
    firsts.append(a)
    seconds.append(b)
    cosines.append(cos)
    first, second = np.concatenate(firsts), np.concatenate(seconds)
    cosine = np.concatenate(cosines)
    low, high = np.minimum(first, second), np.maximum(first, second)
    keys, inverse, counts = np.unique(low * n + high, return_inverse=True, return_counts=True)
    # The median cosine of each pair of surfaces: sorted by pair, then by cosine.
    order = np.lexsort((cosine, inverse))
    starts = np.cumsum(counts) - counts
    median = cosine[order][starts + counts // 2]
    # Two planes that merging left apart are two planes: they meet at a crease, however
    # shallow (the tilted faces of the paper's cuboid scene meet at 12 degrees).
    planar = np.array([g.surface.kind == "plane" for g in groups], dtype=bool)
    curved = ~(planar[keys // n] & planar[keys % n])
    join = curved & (counts >= _MIN_CONTACT) & (median >= np.cos(crease_angle))
    graph = coo_matrix((np.ones(int(join.sum())), (keys[join] // n, keys[join] % n)), shape=(n, n))
    component = connected_components(graph, directed=False)[1]
    return [sorted(np.flatnonzero(component == c).tolist()) for c in np.unique(component)]


def _neighbours(shape: tuple[int, ...]) -> list[tuple[tuple[slice, slice], tuple[slice, slice]]]:
    """For each offset of :data:`_OFFSETS`, the slices ``here`` and ``there`` of a grid of
    ``shape`` (H, W) such that ``grid[here]`` and ``grid[there]`` are 8-neighbours, element by
    element; each pair of neighbours once."""
    h, w = shape
    return [
        (
            (slice(0, h - dr), slice(max(-dc, 0), w - max(dc, 0))),
            (slice(dr, h), slice(max(dc, 0), w - max(-dc, 0))),
        )
        for dr, dc in _OFFSETS
    ]


def _model_normals(
    groups: list[Group], which: IntArray, points: FloatArray, toward: FloatArray
) -> FloatArray:
    """(N, 3) float, the normal of ``groups[which[i]]``'s model at ``points[i]``, turned
    towards ``toward[i]`` (N, 3)."""
    out = np.empty_like(points)
    for g in np.unique(which):
        at = which == g
        out[at] = oriented_normals(groups[int(g)].surface, points[at], toward[at])[0]
    return out


def _touching(groups: list[Group], v: int, view: ViewData) -> tuple[IntArray, IntArray, FloatArray]:
    """The pixel pairs of view ``v`` where two surfaces touch: their groups' indices (N,)
    twice and the cosines (N,) between the two models' normals there."""
    labels = np.full(view.surface.shape, -1, dtype=np.int64)
    for i, g in enumerate(groups):
        mask = g.masks.get(v)
        if mask is not None:
            labels[mask] = i
    labels[~view.available] = -1
    flat = np.arange(labels.size).reshape(labels.shape)
    at_here, at_there = [], []
    for here, there in _neighbours(labels.shape):
        a, b = labels[here], labels[there]
        meet = (a >= 0) & (b >= 0) & (a != b)
        at_here.append(flat[here][meet])
        at_there.append(flat[there][meet])
    p, q = np.concatenate(at_here), np.concatenate(at_there)
    points = view.points.reshape(-1, 3)
    toward = view.toward.reshape(-1, 3)
    first, second = labels.ravel()[p], labels.ravel()[q]
    n_p = _model_normals(groups, first, points[p], toward[p])
    n_q = _model_normals(groups, second, points[q], toward[q])
    return first, second, np.einsum("ij,ij->i", n_p, n_q)


def _overlapping(
    groups: list[Group], views: dict[int, ViewData]
) -> tuple[IntArray, IntArray, FloatArray]:
    """The points of surfaces seen in one view that overlap those of another surface seen in
    another: their groups' indices (N,) twice and the cosines (N,) between the two models'
    normals at them, each turned outwards (towards its own view's sensor)."""
    owners, view_ids, points, normals = [], [], [], []
    for i, g in enumerate(groups):
        for v, mask in g.masks.items():
            p = pixels(views[v].points, mask)
            step = -(-len(p) // _MAX_OVERLAP_POINTS)
            p = p[::step]
            toward = pixels(views[v].toward, mask)[::step]
            owners.append(np.full(len(p), i))
            view_ids.append(np.full(len(p), v))
            points.append(p)
            normals.append(oriented_normals(g.surface, p, toward)[0])
    empty = np.zeros(0, dtype=np.int64)
    if not points:
        return empty, empty, np.zeros(0)
    owner, view_id = np.concatenate(owners), np.concatenate(view_ids)
    pts, nrm = np.concatenate(points), np.concatenate(normals)
    spacing = max(view.spacing for view in views.values())
    pairs = cKDTree(pts).query_pairs(_OVERLAP_PIXELS * spacing, output_type="ndarray")
    if len(pairs) == 0:
        return empty, empty, np.zeros(0)
    i, j = pairs[:, 0], pairs[:, 1]
    apart: BoolArray = (view_id[i] != view_id[j]) & (owner[i] != owner[j])
    i, j = i[apart], j[apart]
    return owner[i], owner[j], np.einsum("ij,ij->i", nrm[i], nrm[j])


def merged(groups: list[Group], members: list[int], views: dict[int, ViewData]) -> Group:
    """The group of ``groups[members]`` joined: the one group itself, or a
    :class:`FreeForm` surface over the union of their masks."""
    if len(members) == 1:
        return groups[members[0]]
    masks: dict[int, BoolArray] = {}
    points, normals, owner = [], [], []
    for k, i in enumerate(members):
        for v, mask in groups[i].masks.items():
            masks[v] = masks.get(v, np.zeros_like(mask)) | mask
            p = pixels(views[v].points, mask)
            points.append(p)
            normals.append(pixels(views[v].normals, mask))
            owner.append(np.full(len(p), k))
    surface = FreeForm(
        parts=tuple(groups[i].surface for i in members),
        points=np.concatenate(points),
        normals=np.concatenate(normals),
        owner=np.concatenate(owner),
    )
    return Group(masks=masks, surface=surface)


def absorb_leftovers(groups: list[Group], views: dict[int, ViewData]) -> list[Group]:
    """``groups`` with each connected region of a view's pixels that no surface took (detail
    no model fits, off any depth discontinuity) given to the free-form surface it touches
    most, when the surface it touches most is free-form; the others unchanged."""
    out = list(groups)
    for v, view in views.items():
        labels = np.full(view.surface.shape, -1, dtype=np.int64)
        for i, group in enumerate(out):
            mask = group.masks.get(v)
            if mask is not None:
                labels[mask] = i
        left = view.available & (labels < 0)
        regions, count = ndimage.label(left, structure=_EIGHT)
        if count == 0:
            continue
        region_ids, group_ids = [], []
        for here, there in _neighbours(labels.shape):
            for r, other in ((regions[here], labels[there]), (regions[there], labels[here])):
                meet = (r > 0) & (other >= 0)
                region_ids.append(r[meet])
                group_ids.append(other[meet])
        region, toucher = np.concatenate(region_ids), np.concatenate(group_ids)
        if len(region) == 0:
            continue
        # The group each region touches most: pairs counted, then the largest count kept.
        keys, counts = np.unique(region * len(out) + toucher, return_counts=True)
        order = np.lexsort((counts, keys // len(out)))
        last = np.r_[np.diff((keys // len(out))[order]) != 0, True]
        best_region, best_group = (keys // len(out))[order][last], (keys % len(out))[order][last]
        for g in np.unique(best_group):
            target = out[int(g)]
            if not isinstance(target.surface, FreeForm):
                continue
            add = np.isin(regions, best_region[best_group == g])
            masks = dict(target.masks)
            masks[v] = masks.get(v, np.zeros_like(add)) | add
            out[int(g)] = Group(masks=masks, surface=target.surface.joined(view, add))
    return out
