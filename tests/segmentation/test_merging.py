"""Curved surfaces seen by the two views merge into one feature."""

import numpy as np
import trimesh

from preshape.segmentation import SegmentOptions, segment
from preshape.segmentation.options import FREE_FORM_ANGLE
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


def _views_per_feature(options: SegmentOptions | None = None) -> list[tuple[int, ...]]:
    features = segment(scan_mesh(_egg(0.1), source="egg"), options=options).features
    return [tuple(int(v) for v in np.unique(f.view_ids)) for f in features]


def test_the_two_views_of_an_egg_are_one_curved_feature() -> None:
    assert _views_per_feature() == [(0, 1)]


def test_without_the_cross_view_slack_the_egg_splits_by_view() -> None:
    options = SegmentOptions(cross_view_slack=1.0)
    assert sorted(_views_per_feature(options)) == [(0,), (1,)]


def test_free_form_merging_joins_the_views_the_slack_leaves_apart() -> None:
    features = segment(
        scan_mesh(_egg(0.1), source="egg"),
        options=SegmentOptions(cross_view_slack=1.0, crease_angle=FREE_FORM_ANGLE),
    ).features
    assert [tuple(int(v) for v in np.unique(f.view_ids)) for f in features] == [(0, 1)]
    assert features[0].kind == "free-form"
