"""Seeds from the HK classification and variable-order region growing, per view.

Seeds are the eroded connected regions of one HK surface type, flat ones first, each kind
largest first; then, for the pixels no seed reached, the connected remainder, eroded and then
whole. A seed is fitted with the
lowest-order model of :data:`~preshape.segmentation.models.ORDER` whose RMS residual is within
the limit; the model then claims the connected free pixels within the inlier distance whose
measured normal agrees with it, is refitted, and so on until the region stops changing. A
region that stops growing is offered the next higher-order models; one that fits clearly
better and grows the region replaces the lower one (a plane seed on a sphere becomes a sphere).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from preshape.arrays import BoolArray, FloatArray, IntArray
from preshape.segmentation.curvature import FLAT
from preshape.segmentation.models import ORDER, FitFailure, Plane, Surface, fit, fit_plane, rms
from preshape.segmentation.options import SegmentOptions
from preshape.segmentation.view import ViewData, bounding_box, rms_limit

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)
_MAX_ITERATIONS = 12
# Models are fitted to an evenly strided subset of at most this many of a region's points.
_MAX_FIT_POINTS = 400
# A region whose points spread less than this many grid spacings across is a line.
_MIN_WIDTH = 0.4
# Radius (pixels) of the disk a seed that fits no model is cut down to.
_CORE_RADIUS = 4.0
# A region is offered higher orders only if its fit is worse than this many noise sigmas.
_UPGRADE_SIGMAS = 1.2
# Trimming steps of the search for a plane among leftover pixels, and planes sought per cluster.
_STEEP_ITERATIONS = 8
_MAX_STEEP_PER_CLUSTER = 3
# Local planes tried as seeds per cluster.
_STEEP_SEEDS = 40
# Pixels around a region's bounding box that a claim first looks within.
_CLAIM_MARGIN = 8
#: Rows ``[0]:[1]`` and columns ``[2]:[3]`` of a box in a view's grid.
Box = tuple[int, int, int, int]
# Floor of the noise across a surface, as a fraction of the depth noise: a point exactly at
# the silhouette is not measured infinitely precisely.
_MIN_ACROSS = 0.01


@dataclass(frozen=True, eq=False)
class Patch:
    """A surface region grown in one view: ``mask`` (H, W) bool and its fitted ``surface``."""

    view_id: int
    mask: BoolArray
    surface: Surface


@dataclass(frozen=True)
class Grower:
    """Region growing on one ``view`` with ``options``: its inlier and fitting tests, and the
    claim of the pixels a surface takes (:meth:`claim`), which :func:`grow_view` runs seed by
    seed."""

    view: ViewData
    options: SegmentOptions

    def across(self, normals: FloatArray, idx: IntArray) -> FloatArray:
        """(N,) float, the noise standard deviation (m) across a surface of unit ``normals``
        (N, 3) or (3,) at the flat pixel indices ``idx`` (N,).

        Under a sensor's noise model the pixel's noise along its ray times the cosine
        between the surface's own normal and the ray, not the smoothed measured normal's
        (blurred with the neighbours' on a face seen nearly edge-on); under ``"surface"`` the
        view's uniform estimate.
        """
        if self.options.noise_model == "surface":
            out: FloatArray = self.view.point_sigma.ravel()[idx]
            return out
        toward = self.view.toward.reshape(-1, 3)[idx]
        cos = np.abs(np.einsum("...i,...i->...", normals, toward))
        along = self.view.ray_sigma.ravel()[idx]
        across: FloatArray = np.maximum(along * cos, _MIN_ACROSS * along)
        return across

    def inliers(
        self, surface: Surface, idx: IntArray, pts: FloatArray
    ) -> tuple[BoolArray, FloatArray | None]:
        """(N,) bool, which of the flat pixel indices ``idx`` (points ``pts`` (N, 3) m) lie
        within ``inlier_sigmas`` of ``surface``'s noise across itself (see :meth:`across`);
        and the surface's normals at those inliers when the test needed them (a sensor's
        noise model), else None."""
        distance = surface.distance(pts)
        reach = self.options.inlier_sigmas
        if self.options.noise_model == "surface":
            out: BoolArray = distance < reach * self.view.point_sigma.ravel()[idx]
            return out, None
        # The noise across is at most the noise along the ray: only points that near need the
        # normals.
        near = np.flatnonzero(distance < reach * self.view.ray_sigma.ravel()[idx])
        normals = surface.normals_at(pts[near])
        within = distance[near] < reach * self.across(normals, idx[near])
        out = np.zeros(len(idx), dtype=bool)
        out[near[within]] = True
        return out, normals[within]

    def fit_region(
        self,
        region: BoolArray,
        start: int,
        previous: Surface | None = None,
        *,
        stop: int = len(ORDER),
    ) -> tuple[Surface, int, float] | None:
        """The lowest-order model of ``ORDER[start:stop]`` that fits ``region``, or None.

        None too for a region narrower than about a pixel, which no model is determined by.
        ``previous`` is the region's last fit, a starting point for iterative fits.
        """
        idx = np.flatnonzero(region)
        idx = idx[:: -(-len(idx) // _MAX_FIT_POINTS)]
        pts = self.view.points.reshape(-1, 3)[idx]
        nrm = self.view.normals.reshape(-1, 3)[idx]
        q = pts - pts.mean(axis=0)
        spread = np.linalg.eigvalsh(q.T @ q / max(len(q) - 1, 1))
        if spread[1] < (_MIN_WIDTH * self.view.spacing) ** 2:
            return None
        limit = rms_limit(self.view.point_sigma.ravel()[idx], self.options.fit_sigmas)
        # A sphere or cylinder of at least the minimum radius departs from a plane over the
        # region's extent by at most its sagitta: a plane fit worse than that rules both out.
        extent = 2.0 * float(np.sqrt(np.max(np.einsum("ij,ij->i", q, q))))
        sagitta = extent**2 / (8.0 * max(self.options.min_radius, 1e-9))
        plane_residual = 0.0
        for order in range(start, stop):
            kind = ORDER[order]
            if kind in ("sphere", "cylinder") and plane_residual > limit + sagitta:
                continue
            surface = fit(kind, pts, nrm, initial=previous)
            if isinstance(surface, FitFailure):
                continue
            residual = rms(surface, pts)
            if kind == "plane":
                plane_residual = residual
            radius = surface.params().get("radius")
            if residual <= limit and (radius is None or float(radius) >= self.options.min_radius):
                return surface, order, residual
        return None

    def two_planes(self, region: BoolArray) -> bool:
        """Whether ``region`` is two planes: split across the direction its measured normals
        vary most in, each half fits a plane within the RMS limit. A sphere or cylinder that
        fits a region is no plane over half of it unless of a radius the region barely bends."""
        idx = np.flatnonzero(region)
        idx = idx[:: -(-len(idx) // _MAX_FIT_POINTS)]
        nrm = self.view.normals.reshape(-1, 3)[idx]
        q = nrm - nrm.mean(axis=0)
        side = q @ np.linalg.eigh(q.T @ q)[1][:, 2] < 0
        for half in (idx[side], idx[~side]):
            plane = fit_plane(self.view.points.reshape(-1, 3)[half])
            if isinstance(plane, FitFailure):
                return False
            limit = rms_limit(self.view.point_sigma.ravel()[half], self.options.fit_sigmas)
            if rms(plane, self.view.points.reshape(-1, 3)[half]) > limit:
                return False
        return True

    def claim(self, surface: Surface, region: BoolArray, free: BoolArray) -> BoolArray:
        """The connected pixels of ``free`` that fit ``surface`` and touch ``region``."""
        return touching_in_boxes(region, lambda box: self._fits(surface, free, box))

    def _fits(
        self, surface: Surface, free: BoolArray, box: Box, *, normals: bool = True
    ) -> BoolArray:
        """(rows, columns) bool over ``box``: the pixels of ``free`` within the inlier
        distance of ``surface`` and, when ``normals``, whose measured normal agrees with it."""
        r0, r1, c0, c1 = box
        local = np.flatnonzero(free[r0:r1, c0:c1])
        rr, cc = np.divmod(local, c1 - c0)
        idx = (rr + r0) * free.shape[1] + cc + c0
        pts = self.view.points.reshape(-1, 3)[idx]
        ok, at = self.inliers(surface, idx, pts)
        idx, local = idx[ok], local[ok]
        if normals:
            model = surface.normals_at(pts[ok]) if at is None else at
            measured = self.view.normals.reshape(-1, 3)[idx]
            agree = np.abs(np.einsum("ij,ij->i", model, measured))
            local = local[agree > np.cos(self.options.normal_tolerance)]
        flat = np.zeros((r1 - r0) * (c1 - c0), dtype=bool)
        flat[local] = True
        return flat.reshape(r1 - r0, c1 - c0)

    def grow(
        self, region: BoolArray, free: BoolArray, fitted: tuple[Surface, int, float]
    ) -> tuple[BoolArray, tuple[Surface, int, float]]:
        """Grow ``region`` with its fitted model until it stops changing."""
        for _ in range(_MAX_ITERATIONS):
            new = self.claim(fitted[0], region, free)
            if new.sum() < self.options.min_seed:
                break
            changed = np.count_nonzero(new ^ region)
            if changed == 0:
                break  # the same pixels: the fit would be the same
            refit = self.fit_region(new, fitted[1], fitted[0])
            if refit is None:
                break
            region, fitted = new, refit
            # Stop once fewer than 1% of the pixels change.
            if changed <= 0.01 * region.sum():
                break
        return region, fitted

    def grow_variable_order(
        self, region: BoolArray, free: BoolArray, fitted: tuple[Surface, int, float]
    ) -> tuple[BoolArray, tuple[Surface, int, float]]:
        """Grow, then offer higher orders while one fits clearly better and grows further."""
        region, fitted = self.grow(region, free, fitted)
        while fitted[1] < len(ORDER) - 1 and fitted[2] > rms_limit(
            self.view.point_sigma[region], _UPGRADE_SIGMAS
        ):
            best = None
            for order in range(fitted[1] + 1, len(ORDER)):
                # One order at a time: a failed trial's higher orders are tried next anyway.
                trial = self.fit_region(region, order, stop=order + 1)
                if trial is None or trial[2] >= self.options.upgrade_ratio * fitted[2]:
                    continue
                grown, grown_fit = self.grow(region, free, trial)
                if grown.sum() > 1.05 * region.sum():
                    best = (grown, grown_fit)
                    break
            if best is None:
                break
            region, fitted = best
        return region, fitted

    def extend(self, patches: list[Patch], free: BoolArray) -> list[Patch]:
        """Give leftover free pixels to an adjacent patch they fit, ignoring normals.

        Smoothed normals are unreliable within a few pixels of creases and discontinuities;
        this last pass fills those bands by distance alone, including the pixels next to depth
        discontinuities that growing kept out of.
        """
        free = free | (self.view.surface & ~self.view.available)
        for patch in patches:
            free &= ~patch.mask
        out = []
        for patch in patches:

            def fits(box: Box, patch: Patch = patch, free: BoolArray = free) -> BoolArray:
                inside = self._fits(patch.surface, free, box, normals=False)
                found: BoolArray = inside | patch.mask[box[0] : box[1], box[2] : box[3]]
                return found

            mask = touching_in_boxes(patch.mask, fits)
            free &= ~mask
            out.append(Patch(patch.view_id, mask, patch.surface))
        return out

    def steep_planes(self, patches: list[Patch]) -> list[Patch]:
        """Planes among the pixels no patch took: faces seen nearly edge-on.

        Such a face is a band a pixel or two wide, often broken into diagonal steps and short
        runs, with depth steps that look like discontinuities and smoothed normals that belong
        to its neighbours, so no seed forms on it. Its points are still exact in the grid's x
        and y, and depth noise along the ray moves them off the face only by
        ``sigma * |n . toward|`` for the face's own normal ``n``. So the remainder is split
        into clusters of pixels at most two apart, and in each a trimmed least-squares plane
        is sought whose inliers fit it within that noise; one with at least
        ``min_steep_patch`` pixels is a surface, and the rest of the cluster is searched again.
        """
        view, options = self.view, self.options
        left = view.surface.copy()
        for patch in patches:
            left &= ~patch.mask
        # Pixels two apart join one cluster: label the remainder grown by a pixel.
        lab, n = ndimage.label(ndimage.binary_dilation(left, _EIGHT), structure=_EIGHT)
        lab = np.where(left, lab, 0).ravel()
        sizes = np.bincount(lab, minlength=n + 1)
        order = np.argsort(lab, kind="stable")
        starts = np.cumsum(sizes) - sizes
        out = []
        for i in np.flatnonzero(sizes[1:] >= options.min_steep_patch) + 1:
            idx = order[starts[i] : starts[i] + sizes[i]]
            for _ in range(_MAX_STEEP_PER_CLUSTER):
                found = self._steep_plane(idx)
                if found is None:
                    break
                plane, members = found
                mask = np.zeros(left.size, dtype=bool)
                mask[members] = True
                out.append(Patch(view.scan.view_id, mask.reshape(left.shape), plane))
                idx = np.setdiff1d(idx, members, assume_unique=True)
                if len(idx) < options.min_steep_patch:
                    break
        return out

    def _steep_plane(self, idx: IntArray) -> tuple[Plane, IntArray] | None:
        """A plane that at least ``min_steep_patch`` of the flat indices ``idx`` fit within
        the noise its tilt implies, and those indices; None if there is none.

        A cluster may hold several faces, so the plane is seeded from local fits: the planes
        through each point's nearest neighbours, of which the one most points fit is refined
        by least squares on its inliers.
        """
        points = self.view.points.reshape(-1, 3)[idx]
        need = self.options.min_steep_patch
        k = min(need, len(idx))
        _, near = cKDTree(points).query(points[:: -(-len(idx) // _STEEP_SEEDS)], k=k)
        local = points[near]
        q = local - local.mean(axis=1, keepdims=True)
        _, vectors = np.linalg.eigh(np.einsum("nki,nkj->nij", q, q))
        normals = vectors[:, :, 0]
        offsets = np.einsum("ni,ni->n", normals, local.mean(axis=1))
        # (seeds, points): distance of every point to every seed plane, in noise sigmas.
        tilt = self.across(normals[:, None, :], idx[None, :])
        scaled = np.abs(normals @ points.T - offsets[:, None]) / tilt
        keep = scaled[int(np.argmax((scaled < self.options.inlier_sigmas).sum(axis=1)))]
        keep = keep < self.options.inlier_sigmas
        for _ in range(_STEEP_ITERATIONS):
            if keep.sum() < need:
                return None
            plane = fit_plane(points[keep])
            if isinstance(plane, FitFailure):
                return None
            sig = self.across(plane.normal, idx)
            inliers = plane.distance(points) < self.options.inlier_sigmas * sig
            if np.array_equal(inliers, keep):
                break
            keep = inliers
        else:
            return None
        members = points[keep]
        q = members - members.mean(axis=0)
        spread = np.linalg.eigvalsh(q.T @ q / (len(q) - 1))
        if spread[1] < (_MIN_WIDTH * self.view.spacing) ** 2:
            return None
        if rms(plane, members) > rms_limit(sig[keep], self.options.fit_sigmas):
            return None
        return plane, idx[keep]


def seed_core(region: BoolArray, *, radius: float) -> BoolArray:
    """(H, W) bool, the pixels of ``region`` within ``radius`` pixels of its deepest pixel
    (the one farthest from its edge): the disk a seed too large for any model starts again
    from."""
    # The distance transform within the region's box and a pixel beyond (where the grid has
    # one): the nearest pixel outside the region is never farther out than that.
    bounds = bounding_box(region, margin=1)
    if bounds is None:
        return region.copy()
    r0, r1, c0, c1 = bounds
    depth = ndimage.distance_transform_edt(region[r0:r1, c0:c1])
    r, c = np.unravel_index(int(np.argmax(depth)), depth.shape)
    grid_rows, grid_cols = np.ogrid[: region.shape[0], : region.shape[1]]
    out: BoolArray = region & ((grid_rows - r - r0) ** 2 + (grid_cols - c - c0) ** 2 <= radius**2)
    return out


def touching_in_boxes(region: BoolArray, fits: Callable[[Box], BoolArray]) -> BoolArray:
    """(H, W) bool, the 4-connected components of the pixels that ``fits(box)`` finds in a
    box (rows ``box[0]:box[1]``, columns ``box[2]:box[3]``) that meet ``region``.

    Worked out first within a box around the region: when no found pixel lies on a side of
    the box that is not the grid's edge, the components are whole, and the result is the whole
    grid's at the cost of the box; otherwise over the whole grid.
    """
    h, w = region.shape
    out = np.zeros_like(region)
    around = bounding_box(region, margin=_CLAIM_MARGIN)
    if around is None:
        return out
    for box in (around, (0, h, 0, w)):
        r0, r1, c0, c1 = box
        found = fits(box)
        lab, _ = ndimage.label(found, structure=_FOUR)
        part = _components_touching(lab, region[r0:r1, c0:c1] & found)
        if not (
            (r0 > 0 and part[0].any())
            or (r1 < h and part[-1].any())
            or (c0 > 0 and part[:, 0].any())
            or (c1 < w and part[:, -1].any())
        ):
            break
    out[r0:r1, c0:c1] = part
    return out


def _components_touching(lab: IntArray, where: BoolArray) -> BoolArray:
    """(H, W) bool, the labelled components of ``lab`` (0: background) that meet ``where``."""
    keep = np.zeros(int(lab.max()) + 1, dtype=bool)
    keep[lab[where]] = True
    keep[0] = False
    out: BoolArray = keep[lab]
    return out


def _seeds(types: IntArray, free: BoolArray, min_seed: int, *, erode: bool) -> list[BoolArray]:
    """Connected regions of each HK type, flat ones first, each kind largest first; eroded by a
    pixel when ``erode``.

    Planes first: the smoothed band along a crease between planes classifies as ridge or
    valley, and a seed there should not claim the faces before their own flat seeds do.
    """
    # Erosion of every type at once: a pixel stays if its 4-neighbours are free and of its
    # type. Eroded regions of different types never touch, so one labelling separates them.
    t = np.where(free, types, -1)
    padded = np.pad(t, 1, constant_values=-1)
    core = free.copy()
    for dr, dc in ((0, 1), (2, 1), (1, 0), (1, 2)) if erode else ():
        core &= padded[dr : dr + t.shape[0], dc : dc + t.shape[1]] == t
    lab, n = ndimage.label(core, structure=_FOUR)
    if n == 0:
        return []
    sizes = np.bincount(lab.ravel())[1:]
    first = np.zeros(n, dtype=np.int64)
    first[lab[core] - 1] = np.flatnonzero(core)
    kind = t.ravel()[first]
    keep = np.flatnonzero(sizes >= min_seed)
    keep = keep[np.lexsort((-sizes[keep], kind[keep] != FLAT))]
    return [lab == i + 1 for i in keep]


def grow_view(view: ViewData, options: SegmentOptions) -> list[Patch]:
    """Segment one view into patches, largest seed first."""
    grower = Grower(view, options)
    free = view.available.copy()
    patches: list[Patch] = []
    types = view.types
    # Eroded HK regions; then the remainder regardless of type, eroded, then whole (narrow
    # faces seen obliquely, which a fit decides on).
    ones = np.ones_like(types)
    for stage, (pass_types, erode) in enumerate(((types, True), (ones, True), (ones, False))):
        for seed in _seeds(pass_types, free, options.min_seed, erode=erode):
            region = seed & free
            if region.sum() < options.min_seed:
                continue
            fitted = grower.fit_region(region, 0)
            if (
                fitted is not None
                and fitted[1] > 0
                and stage == 0
                and int(types[region][0]) == FLAT
                and grower.two_planes(region)
            ):
                # A flat seed across a gentle crease: a curved model would claim both faces.
                fitted = None
            if fitted is None and stage == 0:
                # An HK seed too large for any model (an object of gentle curvature that the
                # thresholds call flat throughout), or one across a crease: start again from a
                # disk at its middle.
                region = seed_core(region, radius=_CORE_RADIUS)
                if region.sum() >= options.min_seed:
                    fitted = grower.fit_region(region, 0)
            if fitted is None:
                continue
            region, fitted = grower.grow_variable_order(region, free, fitted)
            if region.sum() < options.min_patch:
                continue
            free &= ~region
            patches.append(Patch(view.scan.view_id, region, fitted[0]))
    patches = grower.extend(patches, free)
    return patches + grower.steep_planes(patches)
