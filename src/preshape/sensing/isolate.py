"""Objects isolated on the table: the points above it and over it, split where they part.

:func:`isolate_objects` takes points (a grid (H, W, 3) or a cloud (N, 3)) and the table fitted
to them (:mod:`preshape.sensing.table`), and:

1. keeps the points higher above the table than its noise, ``max(min_height, noise_sigmas *
   plane.rms)`` (5 mm, or 3 sigma);
2. of those, the points over the table's extent — the convex hull, laid on the table, of the
   table's inliers (for a grid, of their 8-connected regions holding 1 % of them or more,
   the regions the objects part the table into) — and a band :data:`BEYOND` (20 mm) beyond
   it, where an object may overhang what is seen of the table;
3. splits them into connected components at ``gap`` (5 mm; or 1.5 times the points'
   spacing where they are sparser): in a grid, pixels up to two apart in the image
   (bridging a missing one) are joined where their points lie ``gap`` apart or nearer, so
   the objects do not depend on the frame; in a cloud, voxels of two thirds of the gap are
   joined where their centroids lie ``gap`` apart or nearer (a KD-tree radius graph), so
   points join when about ``gap`` apart, to within a voxel
   (``scipy.sparse.csgraph.connected_components`` for both);
4. drops the components that are not objects: those with a point beyond the table's extent
   lower than :data:`LOW_BEYOND` (10 mm; the foot of a bin's wall, a table's raised rim: the
   ground continuing) or with most of their points beyond it; those with a footprint under
   ``min_area`` (20 mm x 20 mm: too small to grasp). For a grid also those that reach the
   image's edge (a gripper or an object entering the view is not wholly seen) and veils,
   components mostly steeper than :data:`VEIL_SLOPE` to the table (70 deg: the mixed pixels
   a depth camera interpolates across a depth edge, not a surface). A grid's components too
   small or too steep to be objects that border an object in the image join it: a side seen
   at a grazing angle breaks into strips more than a gap apart.

A cloud has no image: its table's extent is the hull of every inlier (a wall's foot at the
table's level widens it), and its side strips, neither joined nor told from veils, stay
apart (objects of their own if large enough).

Every point above the table that is not an object's (walls, grippers, specks) stays in
:attr:`Isolation.above`; each object's obstacles are the other points above the table
(:meth:`Isolation.obstacles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

from preshape.arrays import BoolArray, FloatArray, IntArray, read_only
from preshape.errors import SensingError
from preshape.sensing.scan import check_coordinates
from preshape.sensing.table import PlaneFit

#: Least height (m) above the table of an object's point.
MIN_HEIGHT = 0.005
#: Multiples of the table's RMS residual a point must rise above it, when more than MIN_HEIGHT.
NOISE_SIGMAS = 3.0
#: Largest gap (m) within one object.
GAP = 0.005
#: Least footprint (m^2) of an object: 20 mm x 20 mm.
MIN_AREA = 4e-4
#: Width (m) of the band beyond the table's extent whose points may belong to an object.
BEYOND = 0.02
#: Height (m) under which a point beyond the table's extent is the ground's, not an object's.
LOW_BEYOND = 0.01
#: Slope (rad) to the table beyond which a grid's pixel is steep (a veil's, if most are).
VEIL_SLOPE = math.radians(70.0)
#: Side (m) of the square cells in the table's plane whose count is a footprint's area.
CELL = 0.002
#: Where points lie more than a gap (or a cell) apart, the gap (cell) is this many spacings.
SPARSE = 1.5

_HULL_SAMPLE = 20000  # table inliers whose hull is the table's extent
_VOXEL = 1.0 / 1.5  # the side of the voxels that find a cloud's components, in gaps
_REACH = 2  # pixels apart in the image that a grid's components may join across
_SPACING_SAMPLE = 2000  # points of a cloud whose nearest neighbours give its spacing
_TABLE_REGION = 0.01  # least share of a grid's table inliers in a region of the table


@dataclass(frozen=True, eq=False)
class IsolatedObject:
    """One object on the table.

    Attributes:
        indices: (M,) int, its points' indices into the input flattened to (N, 3) (for a grid
            (H, W, 3), index ``r * W + c`` is pixel (r, c)), increasing.
        mask: (H, W) bool, its pixels, for a grid input; None for a cloud.
        lower, upper: (3,) float, corners of its axis-aligned bounding box in the input's
            frame (m).
        height: its highest point above the table (m).
        length, width: its footprint's extents along the principal axes of its points laid on
            the table, ``length >= width`` (m).
        area: its footprint on the table (m^2), counted in squares (:func:`footprint_area`).
    """

    indices: IntArray
    mask: BoolArray | None
    lower: FloatArray
    upper: FloatArray
    height: float
    length: float
    width: float
    area: float

    @property
    def size(self) -> tuple[float, float, float]:
        """(length, width, height), m."""
        return self.length, self.width, self.height


@dataclass(frozen=True, eq=False)
class Isolation:
    """The objects on the table (:func:`isolate_objects`).

    Attributes:
        objects: the objects, largest footprint first.
        above: (K,) int, every point higher than ``margin`` above the table, objects and the
            rest (walls, grippers, what is too small), as indices like an object's.
        margin: the height (m) above the table from which a point is above it.
    """

    objects: tuple[IsolatedObject, ...]
    above: IntArray
    margin: float

    def obstacles(self, i: int, *, objects_only: bool = False) -> IntArray:
        """(K,) int, increasing: the indices of the points that are obstacles to object
        ``i``: every point above the table but its own, or with ``objects_only`` those of
        the other objects."""
        if not 0 <= i < len(self.objects):
            accepted = f"0 to {len(self.objects) - 1}" if self.objects else "none, no object"
            raise SensingError(f"object {i} does not exist; accepted: {accepted}")
        own = self.objects[i].indices
        if objects_only:
            others = [o.indices for j, o in enumerate(self.objects) if j != i]
            pool = np.sort(np.concatenate(others)) if others else np.zeros(0, np.int64)
        else:
            pool = self.above
        out: IntArray = pool[~np.isin(pool, own, assume_unique=True)]
        return out


def _in_plane(plane: PlaneFit) -> FloatArray:
    """(3, 2) two unit axes spanning the plane."""
    n = plane.normal
    axis = np.array([0.0, 1.0, 0.0]) if abs(n[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    u = axis - (axis @ n) * n
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(n, u)])


def _spacing(points: FloatArray, which: IntArray, grid: tuple[int, int] | None) -> float:
    """The spacing (m) of the points ``which`` (K,) of ``points`` (N, 3): the median distance
    to the nearest other; for a grid's pixels, to the pixel on the right, where it has a
    return."""
    if grid is not None:
        inner = which[which % grid[1] < grid[1] - 1]
        step = points[inner + 1] - points[inner]
        steps = np.sqrt(np.einsum("ij,ij->i", step, step))
        steps = steps[np.isfinite(steps)]
    elif len(which) > 1:
        chosen = points[which]
        picks = np.linspace(0, len(which) - 1, min(len(which), _SPACING_SAMPLE))
        steps = cKDTree(chosen).query(chosen[picks.astype(np.int64)], k=2)[0][:, 1]
    else:
        steps = np.zeros(0)
    return float(np.median(steps)) if len(steps) else 0.0


def _cell(step: float) -> float:
    """The side (m) of the footprints' cells for points ``step`` apart: :data:`CELL`, or
    :data:`SPARSE` steps where the points are sparser, so that a surface fills its cells."""
    return max(CELL, SPARSE * step)


def footprint_area(points: FloatArray, plane: PlaneFit) -> float:
    """The area (m^2) of the footprint of ``points`` (N, 3) on ``plane``: the squares of the
    plane that hold a point, counted; their side is :data:`CELL`, or :data:`SPARSE` times
    the points' spacing (the median distance to the nearest other) where that is more."""
    if not len(points):
        return 0.0
    cell = _cell(_spacing(points, np.arange(len(points)), None))
    flat = points @ _in_plane(plane)
    return float(_footprints(flat, np.zeros(len(points), np.int64), 1, cell)[0])


def _footprints(flat: FloatArray, labels: IntArray, count: int, cell: float) -> FloatArray:
    """(count,) the footprint area (m^2) per label (``labels`` (N,) in 0..count-1) of points
    laid on the plane, ``flat`` (N, 2) m."""
    if not len(labels):
        return np.zeros(count)
    cells = np.floor(flat / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    across, down = int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1
    key = (labels * across + cells[:, 0]) * down + cells[:, 1]
    per_label = np.unique(key) // (across * down)
    out: FloatArray = np.bincount(per_label, minlength=count).astype(np.float64) * cell**2
    return out


def _beyond_table(
    flat: FloatArray,
    table: BoolArray,
    grid: tuple[int, int] | None,
    axes: FloatArray,
    query: IntArray,
) -> FloatArray:
    """(K,) how far (m) each point ``query`` (K,) of ``flat`` (N, 3) lies, laid on the plane
    (``axes`` (3, 2)), beyond the convex hull of the table's inliers ``table`` (N,): the
    largest signed distance to the hull's edge lines, <= 0 inside. For a grid, the inliers
    are those of the 8-connected regions that hold :data:`_TABLE_REGION` of them or more."""
    if grid is not None:  # objects part the table into regions; specks are not the table
        regions, _ = ndimage.label(table.reshape(grid), structure=np.ones((3, 3)))
        sizes = np.bincount(regions.ravel())
        sizes[0] = 0
        table = (sizes >= _TABLE_REGION * np.count_nonzero(table))[regions.ravel()]
    inliers = np.flatnonzero(table)
    if len(inliers) > _HULL_SAMPLE:  # evenly through the inliers, for a hull of any order
        inliers = inliers[np.linspace(0, len(inliers) - 1, _HULL_SAMPLE).astype(np.int64)]
    try:
        hull = ConvexHull(flat[inliers] @ axes)
    except (QhullError, ValueError):
        raise SensingError(
            f"the table's {len(inliers)} inlier points span no area; accepted: a table seen "
            "around the objects"
        ) from None
    laid = flat[query] @ axes
    out: FloatArray = np.full(len(query), -np.inf)
    for a, b, c in hull.equations:  # some tens of edges; faster than an (N, edges) array
        np.maximum(out, laid[:, 0] * a + laid[:, 1] * b + c, out=out)
    return out


def _components(points: FloatArray, gap: float) -> IntArray:
    """(N,) int labels of the connected components of ``points`` (N, 3) at about ``gap`` (m):
    voxels of :data:`_VOXEL` the gap, joined where their centroids are ``gap`` apart or
    nearer (a KD-tree radius graph)."""
    cells = np.floor((points - points.min(axis=0)) / (gap * _VOXEL)).astype(np.int64)
    span = cells.max(axis=0) + 1
    key = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
    _, voxel_of, counts = np.unique(key, return_inverse=True, return_counts=True)
    centres = np.column_stack(
        [np.bincount(voxel_of, weights=points[:, j]) / counts for j in range(3)]
    )
    pairs = cKDTree(centres).query_pairs(gap, output_type="ndarray")
    n = len(centres)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    out: IntArray = labels[voxel_of].astype(np.int64)
    return out


def _grid_components(
    pixels: IntArray, points: FloatArray, grid: tuple[int, int], gap: float, step: float
) -> IntArray:
    """(K,) int labels of the connected components of a grid's ``pixels`` (K,) (of ``points``
    (H * W, 3)): pixels up to :data:`_REACH` apart in the image (or ``gap / step``, fewer),
    joined where their points are ``gap`` (m) apart or nearer, ``step`` (m) being the
    pixels' spacing; so a gap of missing returns narrower than the reach is bridged."""
    reach = _REACH if step <= 0 else int(min(_REACH, max(1, math.ceil(gap / step))))
    index = np.full(grid[0] * grid[1], -1, dtype=np.int64)
    index[pixels] = np.arange(len(pixels))
    # Only the box of rows and columns that hold the pixels, in single precision (a
    # millimetre's gap needs no more): a third of the work of the whole grid in double.
    rows, cols = np.divmod(pixels, grid[1])
    box = np.s_[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    index_grid = index.reshape(grid)[box]
    point_grid = points.reshape(*grid, 3)[box].astype(np.float32)
    h, w = index_grid.shape
    starts, ends = [], []
    # Half the window's offsets, so that each pair of pixels is met once.
    offsets = [(0, dc) for dc in range(1, reach + 1)]
    offsets += [(dr, dc) for dr in range(1, reach + 1) for dc in range(-reach, reach + 1)]
    for dr, dc in offsets:
        left, right = max(0, -dc), w - max(0, dc)  # the columns whose neighbour is in the grid
        a, b = index_grid[: h - dr, left:right], index_grid[dr:, left + dc : right + dc]
        d = point_grid[: h - dr, left:right] - point_grid[dr:, left + dc : right + dc]
        with np.errstate(invalid="ignore"):
            close = (a >= 0) & (b >= 0) & (np.einsum("ijk,ijk->ij", d, d) <= gap * gap)
        starts.append(a[close])
        ends.append(b[close])
    start, end = np.concatenate(starts), np.concatenate(ends)
    n = len(pixels)
    graph = coo_matrix((np.ones(len(start)), (start, end)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    out: IntArray = labels.astype(np.int64)
    return out


def _steep(
    pixels: IntArray, points: FloatArray, grid: tuple[int, int], up: FloatArray
) -> BoolArray:
    """(K,) bool, whether each pixel ``pixels`` (K,) of a grid lies on a surface steeper than
    :data:`VEIL_SLOPE` to the table (normal ``up``), from the points (N, 3) of its four
    neighbours (or on none, where a neighbour has no return)."""
    h, w = grid
    rows, cols = np.divmod(pixels, w)
    right = rows * w + np.minimum(cols + 1, w - 1)
    left = rows * w + np.maximum(cols - 1, 0)
    down = np.minimum(rows + 1, h - 1) * w + cols
    upper = np.maximum(rows - 1, 0) * w + cols
    normal = np.cross(points[right] - points[left], points[down] - points[upper])
    length = np.sqrt(np.einsum("ij,ij->i", normal, normal))
    with np.errstate(invalid="ignore"):
        level = np.abs(normal @ up) > np.cos(VEIL_SLOPE) * length
    out: BoolArray = ~level
    return out


def _object(
    indices: IntArray,
    points: FloatArray,
    plane: PlaneFit,
    area: float,
    grid: tuple[int, int] | None,
) -> IsolatedObject:
    """The :class:`IsolatedObject` of the points ``indices`` of ``points`` (N, 3)."""
    own = points[indices]
    flat = own @ _in_plane(plane)
    spread = flat - flat.mean(axis=0)
    _, axes = np.linalg.eigh(spread.T @ spread)
    extents = np.ptp(spread @ axes, axis=0)
    mask: BoolArray | None = None
    if grid is not None:
        pixels = np.zeros(grid[0] * grid[1], dtype=bool)
        pixels[indices] = True
        mask = read_only(pixels.reshape(grid))
    return IsolatedObject(
        indices=read_only(indices),
        mask=mask,
        lower=read_only(own.min(axis=0)),
        upper=read_only(own.max(axis=0)),
        height=float(np.max(plane.heights(own))),
        length=float(extents.max()),
        width=float(extents.min()),
        area=area,
    )


def _checked(
    points: ArrayLike, min_height: float, noise_sigmas: float, gap: float, min_area: float
) -> FloatArray:
    """``points`` as an (N, 3) or (H, W, 3) float array, with the options checked."""
    array = np.asarray(points, dtype=np.float64)
    if array.ndim not in (2, 3) or array.shape[-1] != 3:
        raise SensingError(f"points must have shape (N, 3) or (H, W, 3), got {array.shape}")
    for name, value in (("min_height", min_height), ("gap", gap), ("min_area", min_area)):
        if not 0 < value < 1.0:
            raise SensingError(f"{name} must be a positive number below 1, got {value!r}")
    if not 0 <= noise_sigmas < 1e3:
        raise SensingError(f"noise_sigmas must be in [0, 1000), got {noise_sigmas!r}")
    check_coordinates("points", array)
    return array


def _attach_fragments(
    owner: IntArray, fragment: BoolArray, near: IntArray, grid: tuple[int, int]
) -> IntArray:
    """``owner`` (K,) (the object of each pixel ``near`` (K,), -1: none) with each group of
    8-connected ``fragment`` pixels (K,) given to the object most of its neighbouring pixels
    belong to: a side seen at a grazing angle breaks into strips a gap apart, too small or
    too steep to be objects, that are the side of the object they border in the image."""
    h, w = grid
    pixels = near[fragment]
    if not len(pixels) or owner.max() < 0:
        return owner
    count = int(owner.max()) + 1
    owner_of = np.full(h * w, -1, dtype=np.int64)
    owner_of[near] = owner
    image = np.zeros(h * w, dtype=bool)
    image[pixels] = True
    groups, n = ndimage.label(image.reshape(grid), structure=np.ones((3, 3)))
    group_of = groups.ravel()[pixels] - 1
    rows, cols = np.divmod(pixels, w)
    votes = np.zeros(n * count, dtype=np.int64)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r, c = rows + dr, cols + dc
            inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            neighbour = owner_of[r[inside] * w + c[inside]]
            voted = neighbour >= 0
            votes += np.bincount(
                group_of[inside][voted] * count + neighbour[voted], minlength=n * count
            )
    votes = votes.reshape(n, count)
    best = np.where(votes.max(axis=1) > 0, votes.argmax(axis=1), -1)
    out = owner.copy()
    out[fragment] = best[group_of]
    return out


def _owners(
    labels: IntArray,
    near: IntArray,
    flat: FloatArray,
    heights: FloatArray,
    outside: BoolArray,
    plane: PlaneFit,
    grid: tuple[int, int] | None,
    min_area: float,
    cell: float,
) -> IntArray:
    """(K,) the component each point ``near`` (K,) (of ``flat`` (N, 3)) belongs to as an
    object, or -1: the components (``labels`` (K,)) the module's rules keep."""
    count = int(labels.max()) + 1
    ground = np.zeros(count, dtype=bool)
    # What continues beyond the table at its level is the ground's: a wall's foot, a rim;
    # what lies mostly beyond it is not on it.
    ground[labels[outside & (heights[near] < LOW_BEYOND)]] = True
    ground |= np.bincount(labels, weights=outside, minlength=count) > 0.5 * np.bincount(labels)
    if grid is not None:
        rows, cols = np.divmod(near, grid[1])
        edge = (rows == 0) | (rows == grid[0] - 1) | (cols == 0) | (cols == grid[1] - 1)
        ground[labels[edge]] = True  # it enters the view from beyond it
    small = _footprints(flat[near] @ _in_plane(plane), labels, count, cell) < min_area
    keep = ~ground & ~small
    if grid is None:
        return np.where(keep[labels], labels, -1)
    # Veils: mostly steep, the mixed pixels a depth camera interpolates across a depth edge,
    # or a side seen edge-on, rather than a surface of their own.
    steep = _steep(near, flat, grid, plane.normal)
    veil = np.bincount(labels, weights=steep, minlength=count) > 0.5 * np.bincount(labels)
    keep &= ~veil
    owner = np.where(keep[labels], labels, -1)
    return _attach_fragments(owner, (~ground & (small | veil))[labels], near, grid)


def isolate_objects(
    points: ArrayLike,
    plane: PlaneFit,
    *,
    min_height: float = MIN_HEIGHT,
    noise_sigmas: float = NOISE_SIGMAS,
    gap: float = GAP,
    min_area: float = MIN_AREA,
) -> Isolation:
    """The objects on the table ``plane`` among ``points`` (N, 3) or a grid (H, W, 3), m, in
    the plane's frame (rows with a NaN: no return). See the module for the rules; the
    options are in metres (``min_area`` in m^2)."""
    array = _checked(points, min_height, noise_sigmas, gap, min_area)
    grid = (int(array.shape[0]), int(array.shape[1])) if array.ndim == 3 else None
    flat = array.reshape(-1, 3)
    heights = plane.heights(flat)  # NaN where no return: neither above nor on the table
    margin = max(min_height, noise_sigmas * plane.rms)
    above = np.flatnonzero(heights > margin)
    table = np.abs(heights) < plane.threshold
    if not table.any():
        raise SensingError("no point lies on the table plane; accepted: the plane fitted here")
    beyond = _beyond_table(flat, table, grid, _in_plane(plane), above)
    # The points over the table, and those a band beyond it: an object may overhang the
    # table seen around it, and what rises from the ground beyond it must be seen to do so.
    within = beyond <= BEYOND
    near = above[within]
    objects: list[IsolatedObject] = []
    if len(near):
        sampled = near
        if grid is not None:  # a grid's spacing is its pixels' on the table: every 4th row
            sampled = (np.arange(0, grid[0], 4)[:, None] * grid[1] + np.arange(grid[1])).ravel()
        step = _spacing(flat, sampled, grid)
        joined = max(gap, SPARSE * step)
        if grid is None:
            labels = _components(flat[near], joined)
        else:
            labels = _grid_components(near, flat, grid, joined, step)
        owner = _owners(
            labels, near, flat, heights, beyond[within] > 0, plane, grid, min_area, _cell(step)
        )
        mine = np.flatnonzero(owner >= 0)
        if not len(mine):
            return Isolation(objects=(), above=read_only(above), margin=margin)
        members = mine[np.argsort(owner[mine], kind="stable")]  # each in input order
        _, starts = np.unique(owner[members], return_index=True)
        groups = np.split(near[members], starts[1:])
        # The objects' footprints, with the strips that joined them, numbered 0 .. n - 1.
        number = np.repeat(np.arange(len(groups)), [len(g) for g in groups])
        laid = flat[near[members]] @ _in_plane(plane)
        areas = _footprints(laid, number, len(groups), _cell(step))
        objects = [
            _object(groups[k], flat, plane, float(areas[k]), grid)
            for k in np.argsort(-areas, kind="stable")
        ]
    return Isolation(objects=tuple(objects), above=read_only(above), margin=margin)
