"""Free-form surfaces: smooth patches with no crease between them merged into one feature."""

import numpy as np
import trimesh

from preshape.planning.sets import CURVED_KINDS
from preshape.segmentation import SegmentOptions, segment
from preshape.segmentation.freeform import FreeForm
from preshape.segmentation.models import Plane
from preshape.segmentation.options import FREE_FORM_ANGLE
from preshape.sensing.objects import cuboid, cylinder
from preshape.sensing.striper import scan_mesh, scan_object


def bumpy_mound() -> trimesh.Trimesh:
    """A smooth height field 120 mm square: a Gaussian mound 40 mm high with bumps of 3 mm
    on it, its lowest point on the table."""
    u = np.linspace(-0.06, 0.06, 61)
    x, y = np.meshgrid(u, u)
    z = 0.04 * np.exp(-(x**2 + y**2) / (2 * 0.03**2))
    z += 0.003 * np.sin(x / 0.009) * np.cos(y / 0.011)
    z -= z.min()
    vertices = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i = np.arange(60)[:, None] * 61 + np.arange(60)[None, :]
    faces = np.concatenate(
        [
            np.stack([i, i + 1, i + 62], axis=-1).reshape(-1, 3),
            np.stack([i, i + 62, i + 61], axis=-1).reshape(-1, 3),
        ]
    )
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def test_a_bumpy_free_form_surface_is_a_few_features_not_dozens() -> None:
    scans = scan_mesh(bumpy_mound(), noise=1.0, seed=3)
    seg = segment(scans, options=SegmentOptions(crease_angle=FREE_FORM_ANGLE))
    without = segment(scans)
    # 27 quadric and plane patches without free-form merging; 9, one of them most of it, with.
    assert len(seg.features) <= 5
    assert len(seg.patches) <= 10 < 20 <= len(without.patches)
    largest = seg.features[0]
    assert largest.kind == "free-form"
    assert largest.params == {}
    assert largest.area > 0.75 * sum(p.area for p in seg.patches)
    # Its normals are the height field's, outwards.
    x, y = largest.points[:, 0], largest.points[:, 1]
    mound = 0.04 * np.exp(-(x**2 + y**2) / (2 * 0.03**2))
    slope_x = -mound * x / 0.03**2 + 0.003 / 0.009 * np.cos(x / 0.009) * np.cos(y / 0.011)
    slope_y = -mound * y / 0.03**2 - 0.003 / 0.011 * np.sin(x / 0.009) * np.sin(y / 0.011)
    truth = np.column_stack([-slope_x, -slope_y, np.ones_like(x)])
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    angles = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", largest.normals, truth), -1, 1)))
    assert np.median(angles) < 5.0
    assert np.percentile(angles, 90) < 8.0
    assert "free-form" in CURVED_KINDS


def test_creases_keep_a_cuboid_s_faces_and_a_cylinder_s_top_apart() -> None:
    for obj, kinds in (
        (cuboid((0.06, 0.04, 0.03)), {"plane"}),
        (cylinder(0.025, 0.07), {"plane", "cylinder"}),
    ):
        seg = segment(
            scan_object(obj, levels=256, noise=1.0, seed=1),
            options=SegmentOptions(crease_angle=FREE_FORM_ANGLE),
        )
        assert {f.kind for f in seg.features} == kinds
        assert len(seg.features) == (3 if obj.name.startswith("cuboid") else 2)


def test_a_free_form_surface_answers_with_the_member_nearest_each_point() -> None:
    floor = Plane(normal=np.array([0.0, 0.0, 1.0]), offset=0.0, point=np.zeros(3))
    wall = Plane(normal=np.array([1.0, 0.0, 0.0]), offset=0.1, point=np.array([0.1, 0, 0]))
    members = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.1, 0.0, 0.05]])
    measured = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [1.0, 0.0, 0.0]])
    surface = FreeForm(
        parts=(floor, wall), points=members, normals=measured, owner=np.array([0, 0, 1])
    )
    query = np.array([[0.018, 0.0, 0.002], [0.09, 0.0, 0.06]])
    assert np.allclose(surface.distance(query), [0.002, 0.01])
    assert np.allclose(surface.normals_at(query), [[0, 0.6, 0.8], [1, 0, 0]])
    assert surface.kind == "free-form"
    assert surface.params() == {}
