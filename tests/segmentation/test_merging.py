"""Curved surfaces seen by the two views merge into one feature."""

import numpy as np
import pytest
import trimesh

from preshape.segmentation import merging, segment
from preshape.sensing.striper import scan_mesh


def _egg(taper: float) -> trimesh.Trimesh:
    """A 70 x 50 x 50 mm ellipsoid widening towards +x by ``taper`` per half-length: no
    quadric fits it exactly, and the two views each see one of its ends."""
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    v = mesh.vertices.copy()
    v[:, 1:] *= 1.0 + taper * v[:, :1]
    v *= [0.035, 0.025, 0.025]
    v[:, 2] -= v[:, 2].min()
    return trimesh.Trimesh(v, mesh.faces)


def _views_per_feature() -> list[tuple[int, ...]]:
    features = segment(scan_mesh(_egg(0.1), source="egg")).features
    return [tuple(int(v) for v in np.unique(f.view_ids)) for f in features]


def test_the_two_views_of_an_egg_are_one_curved_feature() -> None:
    assert _views_per_feature() == [(0, 1)]


def test_without_the_cross_view_slack_the_egg_splits_by_view(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(merging, "CROSS_VIEW_SLACK", 1.0)
    assert sorted(_views_per_feature()) == [(0,), (1,)]
