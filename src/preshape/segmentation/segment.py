"""The segmentation stage: range views in, surface patches and graspable features out."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from preshape.arrays import IntArray
from preshape.errors import SegmentationError
from preshape.segmentation.cloud import cloud_views
from preshape.segmentation.features import Feature, build_feature, fingertip_opening, refit_group
from preshape.segmentation.freeform import absorb_leftovers, merged, smooth_unions
from preshape.segmentation.growing import Patch, grow_view
from preshape.segmentation.merging import merge_patches
from preshape.segmentation.options import FREE_FORM_ANGLE, SegmentOptions
from preshape.segmentation.view import ViewData, view_data
from preshape.sensing.scan import PointCloud, RangeScan, ScanSet


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The result of :func:`segment`.

    Attributes:
        features: the graspable features, largest first; ``features[i].id == i``. Their
            points are the part of each surface that a fingertip disk can cover.
        patches: every surface found, graspable ones first (the same ids, with their whole
            extent), then the surfaces too small or fragmented for the fingertip.
        labels: per view, (H, W) int, the patch id of each pixel (-1: none).
        timings: seconds spent per step (``prepare``, ``grow``, ``merge``, ``features``) and
            ``total``.
    """

    features: tuple[Feature, ...]
    patches: tuple[Feature, ...]
    labels: tuple[IntArray, ...]
    timings: dict[str, float]


def range_views(data: ScanSet | RangeScan | PointCloud) -> ScanSet:
    """The range views that :func:`segment` works on: a point cloud's virtual views (see
    :func:`~preshape.segmentation.cloud.cloud_views`), a single scan as a set of one."""
    if isinstance(data, ScanSet):
        return data
    if isinstance(data, RangeScan):
        return ScanSet(views=(data,))
    if isinstance(data, PointCloud):
        return cloud_views(data)
    raise SegmentationError(
        f"segment() takes a ScanSet, a RangeScan or a PointCloud, got {type(data).__name__}"
    )


def segment(
    data: ScanSet | RangeScan | PointCloud, *, options: SegmentOptions | None = None
) -> Segmentation:
    """Segment range views into plane and quadric surfaces and keep the graspable ones.

    Per view: smoothing, curvature and HK seeds, variable-order region growing; then patches
    that are one surface are merged across (and within) views, refitted and classified, and
    opened by a fingertip-sized disk. The table (z = 0) is dropped. See :class:`SegmentOptions`
    for the thresholds and the noise model they are tied to.

    Args:
        data: the views, in the world frame of docs/design.md (table z = 0); an unorganised point
            cloud is first resampled onto one virtual view per view id
            (:func:`range_views`), whose grids the label images then follow.
        options: thresholds; the defaults suit the laser striper at 256 levels.
    """
    options = options or SegmentOptions()
    if isinstance(data, PointCloud):
        options = replace(options, noise_model="surface")
    scans = range_views(data).views
    timings = {"prepare": 0.0, "grow": 0.0, "merge": 0.0, "features": 0.0}
    start = time.perf_counter()
    views: dict[int, ViewData] = {}
    patches: list[Patch] = []
    for scan in scans:
        t0 = time.perf_counter()
        view = view_data(scan, options)
        t1 = time.perf_counter()
        patches.extend(grow_view(view, options))
        timings["prepare"] += t1 - t0
        timings["grow"] += time.perf_counter() - t1
        views[scan.view_id] = view

    t0 = time.perf_counter()
    groups = [
        refit_group([patches[i] for i in g], views, fit_sigmas=options.fit_sigmas)
        for g in merge_patches(
            patches,
            views,
            fit_sigmas=options.fit_sigmas,
            cross_view_slack=options.cross_view_slack,
        )
    ]
    # A surface of less area than the fingertip's disk cannot hold it.
    disk = np.pi * options.fingertip_radius**2
    crease = options.crease_angle
    if crease is None:
        quantised = all(scan.depth_step > 0 for scan in scans)
        crease = 0.0 if quantised else FREE_FORM_ANGLE
    if crease > 0:
        groups = absorb_leftovers(
            [
                merged(groups, members, views)
                for members in smooth_unions(groups, views, crease_angle=crease)
            ],
            views,
        )
    t1 = time.perf_counter()
    whole = [build_feature(-1, g, views, g.masks) for g in groups]
    opened = [
        {
            v: fingertip_opening(
                views[v].points,
                m,
                radius=options.contact_fraction * options.fingertip_radius,
                spacing=views[v].spacing if views[v].scan.intrinsics is None else None,
            )
            if whole[i].area >= disk
            else np.zeros_like(m)
            for v, m in g.masks.items()
        }
        for i, g in enumerate(groups)
    ]
    graspable = [i for i in range(len(groups)) if any(m.any() for m in opened[i].values())]
    graspable.sort(key=lambda i: -whole[i].area)
    rest = sorted(set(range(len(groups))) - set(graspable), key=lambda i: -whole[i].area)
    order = graspable + rest
    features = tuple(
        replace(whole[i], id=new)
        if all(np.array_equal(opened[i][v], m) for v, m in groups[i].masks.items())
        else build_feature(new, groups[i], views, opened[i])
        for new, i in enumerate(graspable)
    )
    patch_features = tuple(replace(whole[i], id=new) for new, i in enumerate(order))
    labels = []
    for scan in scans:
        lab = np.full(scan.shape, -1, dtype=np.int64)
        for new, i in enumerate(order):
            mask = groups[i].masks.get(scan.view_id)
            if mask is not None:
                lab[views[scan.view_id].window][mask] = new
        labels.append(lab)
    timings["merge"] = t1 - t0
    timings["features"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - start
    return Segmentation(
        features=features, patches=patch_features, labels=tuple(labels), timings=timings
    )
