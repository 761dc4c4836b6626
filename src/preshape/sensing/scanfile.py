"""The ``.npz`` file of a :class:`~preshape.sensing.scan.ScanSet`: ``preshape.scanset`` version 1.

Keys (SI units; ``i`` is the view index, 0..n_views-1):

==========================  =========  ===========================================================
key                         shape      meaning
==========================  =========  ===========================================================
``format``                  ()  str    ``"preshape.scanset"``
``version``                 ()  int    ``1``
``n_views``                 ()  int    number of views, at least 1
``source``                  ()  str    where the data came from (may be empty)
``T_world_object``          (4, 4)     pose the object was scanned in; absent when not a mesh
``view{i}.depth``           (H, W)     depth along +z of the sensor (m), NaN where no return
``view{i}.T_world_sensor``  (4, 4)     sensor frame to world
``view{i}.pixel_size``      ()         orthographic grid spacing (m)
``view{i}.origin``          (2,)       x, y of pixel (0, 0) in the sensor frame (m)
``view{i}.depth_step``      ()         depth quantisation step (m), 0 when unquantised
``view{i}.depth_min``       ()         depth of quantisation level 0 (m)
``view{i}.intrinsics``      (4,)       optional: pinhole fx, fy, cx, cy (pixels)
``view{i}.labels``          (H, W) int optional: true surface id per pixel (-1 none, -2 ground)
==========================  =========  ===========================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, NpzReader
from preshape.sensing.scan import Intrinsics, RangeScan, ScanSet

FORMAT = "preshape.scanset"
VERSION = 1
#: Most views a scan file may hold.
MAX_VIEWS = 1024


def write_scanset(path: str | Path, scanset: ScanSet) -> None:
    """Write ``scanset`` to ``path`` as a compressed ``.npz`` (see the module for the keys)."""
    arrays: dict[str, Any] = {
        "format": np.array(FORMAT),
        "version": np.array(VERSION),
        "n_views": np.array(len(scanset.views)),
        "source": np.array(scanset.source),
    }
    if scanset.T_world_object is not None:
        arrays["T_world_object"] = scanset.T_world_object
    for i, view in enumerate(scanset.views):
        if not view.valid.any():
            raise SensingError(f"view {i} has no valid pixel; a scan file needs data in each view")
        prefix = f"view{i}."
        arrays[prefix + "depth"] = view.depth
        arrays[prefix + "T_world_sensor"] = view.T_world_sensor
        arrays[prefix + "pixel_size"] = np.array(view.pixel_size)
        arrays[prefix + "origin"] = view.origin
        arrays[prefix + "depth_step"] = np.array(view.depth_step)
        arrays[prefix + "depth_min"] = np.array(view.depth_min)
        if view.intrinsics is not None:
            k = view.intrinsics
            arrays[prefix + "intrinsics"] = np.array([k.fx, k.fy, k.cx, k.cy])
        if view.labels is not None:
            arrays[prefix + "labels"] = view.labels
    with open(path, "wb") as stream:
        np.savez_compressed(stream, **arrays)


class _Keys:
    """Typed access to the arrays of an opened file, with errors naming the key."""

    def __init__(self, data: NpzReader, path: str | Path) -> None:
        self._data = data
        self._path = path

    def has(self, key: str) -> bool:
        return key in self._data

    def get(self, key: str, shape: tuple[int, ...] | None, kind: str = "f") -> np.ndarray:
        if not self.has(key):
            raise SensingError(f"{self._path}: missing key '{key}' of a {FORMAT} file")
        value = self._data[key]
        if shape is not None and value.shape != shape:
            raise SensingError(f"{self._path}: '{key}' must have shape {shape}, got {value.shape}")
        accepted = {"f": ("fiu", "numbers"), "i": ("iu", "integers"), "U": ("U", "a string")}
        kinds, name = accepted[kind]
        if value.dtype.kind not in kinds:
            raise SensingError(f"{self._path}: '{key}' must be {name}, got dtype {value.dtype}")
        return value

    def scalar(self, key: str) -> float:
        value = float(self.get(key, ()))
        if not np.isfinite(value):
            raise SensingError(f"{self._path}: '{key}' must be finite, got {value}")
        return value

    def integer(self, key: str) -> int:
        value = int(self.get(key, (), "i"))
        if not 0 <= value < MAX_VIEWS:
            raise SensingError(f"{self._path}: '{key}' must be in [0, {MAX_VIEWS}), got {value}")
        return value


def read_scanset(path: str | Path, *, max_elements: int = MAX_ELEMENTS) -> ScanSet:
    """Read a scan set written by :func:`write_scanset`; malformed files raise SensingError.

    Each array's header is checked before its data is read: at most ``max_elements`` elements
    (pixels of a view), numbers or a string, and exactly the data it declares.
    """
    with NpzReader(path, error=SensingError, max_elements=max_elements) as data:
        keys = _Keys(data, path)
        fmt = str(keys.get("format", (), "U"))
        if fmt != FORMAT:
            raise SensingError(f"{path}: format is {fmt!r}; accepted: {FORMAT!r}")
        version = keys.integer("version")
        if version != VERSION:
            raise SensingError(f"{path}: unknown {FORMAT} version {version}; accepted: {VERSION}")
        n_views = keys.integer("n_views")
        if n_views < 1:
            raise SensingError(f"{path}: n_views must be at least 1, got {n_views}")
        T_object = keys.get("T_world_object", (4, 4)) if keys.has("T_world_object") else None
        source = str(keys.get("source", (), "U"))
        views = []
        for i in range(n_views):
            prefix = f"view{i}."
            depth = keys.get(prefix + "depth", None)
            if depth.ndim != 2:
                raise SensingError(
                    f"{path}: '{prefix}depth' must be a 2-D (H, W) grid, got shape {depth.shape}"
                )
            if not np.isfinite(depth).any():
                raise SensingError(f"{path}: '{prefix}depth' holds no valid pixel (all NaN)")
            labels = None
            if keys.has(prefix + "labels"):
                labels = keys.get(prefix + "labels", depth.shape, "i")
            try:
                intrinsics = None
                if keys.has(prefix + "intrinsics"):
                    fx, fy, cx, cy = keys.get(prefix + "intrinsics", (4,)).tolist()
                    intrinsics = Intrinsics(fx, fy, cx, cy)
                view = RangeScan(
                    depth=depth,
                    T_world_sensor=keys.get(prefix + "T_world_sensor", (4, 4)),
                    pixel_size=keys.scalar(prefix + "pixel_size"),
                    depth_step=keys.scalar(prefix + "depth_step"),
                    depth_min=keys.scalar(prefix + "depth_min"),
                    view_id=i,
                    intrinsics=intrinsics,
                    origin=keys.get(prefix + "origin", (2,)),
                    labels=labels,
                )
            except SensingError as error:
                raise SensingError(f"{path}: view {i}: {error}") from None
            views.append(view)
        try:
            return ScanSet(tuple(views), T_world_object=T_object, source=source)
        except SensingError as error:
            raise SensingError(f"{path}: {error}") from None
