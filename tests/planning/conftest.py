"""Shared fixtures: exact features of procedural objects (scanned points of each true surface
with that surface's normals), for tests that isolate a planning step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from preshape.arrays import FloatArray
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import ProceduralObject
from preshape.sensing.scan import ScanSet
from preshape.sensing.striper import scan_object


@dataclass(frozen=True, eq=False)
class ExactFeature:
    """A feature whose points are scan points of one true surface, with its true normals."""

    id: int
    kind: str
    params: dict[str, FloatArray | float]
    points: FloatArray
    normals: FloatArray
    area: float


def exact_features(
    obj: ProceduralObject, scans: ScanSet | None = None, *, min_points: int = 30
) -> list[ExactFeature]:
    """One feature per true surface seen in ``scans`` (default: the striper's two views)."""
    cloud = fuse(scans if scans is not None else scan_object(obj))
    assert cloud.labels is not None
    features = []
    for surface in obj.surfaces:
        mask = cloud.labels == surface.id
        if mask.sum() < min_points:
            continue
        points = cloud.points[mask]
        params = {k: np.asarray(v, dtype=float) for k, v in surface.params.items()}
        features.append(
            ExactFeature(
                id=len(features),
                kind=surface.kind,
                params=params,
                points=points,
                normals=surface.normals(points),
                area=float(mask.sum()) * 1e-6,
            )
        )
    return features


@pytest.fixture(scope="session")
def exact() -> object:
    """The function :func:`exact_features`."""
    return exact_features
