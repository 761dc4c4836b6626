"""Selections per integer key: the first entry, or the entry of least value, of each key.

Point clouds are thinned to one point per voxel (fusion, the planner's obstacles) and the
preshape tables keep the best sample per bin. A stable sort
does that but is several times slower than numpy's default sort on integers, so the keys are
made unique by the entry's index (``key * n + index``) and sorted with the default sort:
entries of one key then come in their original order, as a stable sort leaves them.
"""

from __future__ import annotations

import numpy as np

from preshape.arrays import FloatArray, IntArray

_LIMIT = 2**62  # composite keys stay below this; beyond it the stable sort is used


def stable_order(key: IntArray) -> IntArray:
    """The permutation sorting ``key`` (N,) with equal keys in their original order."""
    n = len(key)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    low = int(key.min())
    if (int(key.max()) - low + 1) * n >= _LIMIT:
        stable: IntArray = np.argsort(key, kind="stable")
        return stable
    order: IntArray = np.argsort((key - low) * n + np.arange(n))
    return order


def first_per_key(key: IntArray) -> IntArray:
    """Index of the first entry of each distinct ``key`` (N,), in increasing key order."""
    order = stable_order(key)
    sorted_keys = key[order]
    start = np.ones(len(order), dtype=bool)
    start[1:] = sorted_keys[1:] != sorted_keys[:-1]
    first: IntArray = order[start]
    return first


def least_per_key(key: IntArray, value: FloatArray) -> IntArray:
    """Index of the least ``value`` (N,) of each distinct ``key`` (N,) — the first such on
    ties — in increasing key order; as ``np.lexsort((value, key))`` then the first per key."""
    order = stable_order(key)
    sorted_keys, sorted_values = key[order], value[order]
    start = np.ones(len(order), dtype=bool)
    start[1:] = sorted_keys[1:] != sorted_keys[:-1]
    if not len(order):
        return order
    run = np.cumsum(start) - 1
    least = np.minimum.reduceat(sorted_values, np.flatnonzero(start))
    candidate = np.flatnonzero(sorted_values == least[run])
    first = np.ones(len(candidate), dtype=bool)
    first[1:] = run[candidate][1:] != run[candidate][:-1]
    chosen: IntArray = order[candidate[first]]
    return chosen


def first_per_cube(points: FloatArray, voxel: float) -> IntArray:
    """(M,) int, ascending indices of the first of ``points`` (N, 3) m in each occupied cube
    ``floor(p / voxel)`` of edge ``voxel`` (m)."""
    # Per column: numpy reduces a short axis slowly.
    cells = [np.floor(points[:, i] / voxel).astype(np.int64) for i in range(3)]
    cells = [c - c.min() for c in cells]
    size = [int(c.max()) + 1 for c in cells]
    keys = (cells[0] * size[1] + cells[1]) * size[2] + cells[2]
    first: IntArray = np.sort(first_per_key(keys))
    return first
