"""The range segmentation comparison of Hoover et al. (IEEE PAMI 18(7), 1996).

A ground-truth label image and a machine segmentation of the same pixels are compared region by
region at a tolerance ``T`` (0.5 < T <= 1). With ``O`` the pixel overlap of a truth region ``m``
and a machine region ``n``:

- *correct detection*: ``O >= T |n|`` and ``O >= T |m|``;
- *over-segmentation* of ``m`` into machine regions ``n1..nk`` (k >= 2): each
  ``O(m, ni) >= T |ni|`` and ``sum O(m, ni) >= T |m|``;
- *under-segmentation* of truth regions ``m1..mk`` (k >= 2) into ``n``: each
  ``O(mi, n) >= T |mi|`` and ``sum O(mi, n) >= T |n|``;
- *missed*: a truth region in none of these; *noise*: a machine region in none of these.

Regions are the pixels of one label >= 0; negative labels are no region. A region takes part in
at most one classification, correct detections first. The angle error is, for every pair of
adjacent truth planes both correctly detected, the difference between the angle of the truth
normals and the angle of the machine normals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import BoolArray, IntArray
from preshape.errors import SegmentationError


@dataclass(frozen=True)
class HooverResult:
    """Region correspondences of a Hoover comparison.

    Attributes:
        correct: (truth id, machine id) pairs correctly detected.
        over: (truth id, machine ids) over-segmentations.
        under: (truth ids, machine id) under-segmentations.
        missed: truth ids not found.
        noise: machine ids matching no truth region.
        angle_errors: per pair of adjacent, correctly detected truth planes, the absolute
            difference (rad) between the truth and machine angles between their normals.
        tolerance: the compare tolerance T.
    """

    correct: tuple[tuple[int, int], ...]
    over: tuple[tuple[int, tuple[int, ...]], ...]
    under: tuple[tuple[tuple[int, ...], int], ...]
    missed: tuple[int, ...]
    noise: tuple[int, ...]
    angle_errors: tuple[float, ...]
    tolerance: float

    @property
    def mean_angle_error(self) -> float:
        """Mean of :attr:`angle_errors` (rad); NaN when there is no such pair."""
        return float(np.mean(self.angle_errors)) if self.angle_errors else float("nan")

    def counts(self) -> dict[str, int]:
        """Numbers of correct, over, under, missed and noise classifications."""
        return {
            "correct": len(self.correct),
            "over": len(self.over),
            "under": len(self.under),
            "missed": len(self.missed),
            "noise": len(self.noise),
        }


def _adjacent_pairs(labels: IntArray) -> set[tuple[int, int]]:
    """Pairs (a < b) of labels >= 0 that are 8-neighbours somewhere in ``labels`` (H, W)."""
    h, w = labels.shape
    padded = np.pad(labels, 1, constant_values=-1)
    found = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        other = padded[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
        keep = (labels >= 0) & (other >= 0) & (labels != other)
        found.append(np.sort(np.stack([labels[keep], other[keep]], axis=1), axis=1))
    pairs = np.unique(np.concatenate(found), axis=0)
    return {(int(x), int(y)) for x, y in pairs}


def hoover_compare(
    truth_labels: ArrayLike,
    seg_labels: ArrayLike,
    *,
    tolerance: float = 0.8,
    truth_normals: Mapping[int, ArrayLike] | None = None,
    seg_normals: Mapping[int, ArrayLike] | None = None,
) -> HooverResult:
    """Compare a segmentation with ground truth (Hoover et al., 1996).

    Args:
        truth_labels: (H, W) int, true region per pixel (negative: none).
        seg_labels: (H, W) int, machine region per pixel (negative: none).
        tolerance: compare tolerance T, in (0.5, 1].
        truth_normals, seg_normals: unit normals (3,) of the planar regions, by id; the angle
            error uses the correctly detected pairs whose truth and machine regions both have one.
    """
    truth = np.asarray(truth_labels)
    seg = np.asarray(seg_labels)
    if truth.ndim != 2 or truth.shape != seg.shape:
        raise SegmentationError(
            f"label images must be 2-D and of one shape, got {truth.shape} and {seg.shape}"
        )
    if not (np.issubdtype(truth.dtype, np.integer) and np.issubdtype(seg.dtype, np.integer)):
        raise SegmentationError(f"label images must be integer, got {truth.dtype} and {seg.dtype}")
    if not 0.5 < tolerance <= 1.0:
        raise SegmentationError(f"tolerance must be in (0.5, 1], got {tolerance}")
    truth = truth.astype(np.int64)
    seg = seg.astype(np.int64)
    t_ids, t_size = np.unique(truth[truth >= 0], return_counts=True)
    s_ids, s_size = np.unique(seg[seg >= 0], return_counts=True)
    both = (truth >= 0) & (seg >= 0)
    ti = np.searchsorted(t_ids, truth[both])
    si = np.searchsorted(s_ids, seg[both])
    overlap = np.zeros((len(t_ids), len(s_ids)), dtype=np.int64)
    np.add.at(overlap, (ti, si), 1)

    big_for_t = overlap >= tolerance * t_size[:, None]
    big_for_s = overlap >= tolerance * s_size[None, :]
    correct_mask = big_for_t & big_for_s
    t_used: BoolArray = np.asarray(correct_mask.any(axis=1))
    s_used: BoolArray = np.asarray(correct_mask.any(axis=0))
    correct = [
        (int(t_ids[m]), int(s_ids[n])) for m, n in zip(*np.nonzero(correct_mask), strict=True)
    ]

    over = []
    for m in np.flatnonzero(~t_used):
        parts = np.flatnonzero(big_for_s[m] & ~s_used)
        if len(parts) >= 2 and overlap[m, parts].sum() >= tolerance * t_size[m]:
            over.append((int(t_ids[m]), tuple(int(s_ids[n]) for n in parts)))
            t_used[m] = True
            s_used[parts] = True
    under = []
    for n in np.flatnonzero(~s_used):
        parts = np.flatnonzero(big_for_t[:, n] & ~t_used)
        if len(parts) >= 2 and overlap[parts, n].sum() >= tolerance * s_size[n]:
            under.append((tuple(int(t_ids[m]) for m in parts), int(s_ids[n])))
            s_used[n] = True
            t_used[parts] = True

    angle_errors = []
    if truth_normals is not None and seg_normals is not None:
        match = dict(correct)
        for a, b in sorted(_adjacent_pairs(truth)):
            if a not in match or b not in match:
                continue
            keys = (a, b, match[a], match[b])
            if not (a in truth_normals and b in truth_normals):
                continue
            if not (keys[2] in seg_normals and keys[3] in seg_normals):
                continue
            angle_errors.append(
                abs(
                    _angle(truth_normals[a], truth_normals[b])
                    - _angle(seg_normals[keys[2]], seg_normals[keys[3]])
                )
            )
    return HooverResult(
        correct=tuple(correct),
        over=tuple(over),
        under=tuple(under),
        missed=tuple(int(t_ids[m]) for m in np.flatnonzero(~t_used)),
        noise=tuple(int(s_ids[n]) for n in np.flatnonzero(~s_used)),
        angle_errors=tuple(angle_errors),
        tolerance=tolerance,
    )


def _angle(a: ArrayLike, b: ArrayLike) -> float:
    u = np.asarray(a, dtype=np.float64)
    v = np.asarray(b, dtype=np.float64)
    c = float(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
