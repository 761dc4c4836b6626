"""Segmentation of simulated scans of procedural objects into their true surfaces."""

from functools import cache

import numpy as np
import pytest
import trimesh

from preshape.errors import SegmentationError
from preshape.segmentation import Segmentation, SegmentOptions, segment
from preshape.segmentation.cloud import cloud_views
from preshape.segmentation.hoover import hoover_compare
from preshape.segmentation.segment import range_views
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import ProceduralObject, composite, cuboid, procedural_set
from preshape.sensing.scan import GROUND_LABEL, PointCloud, RangeScan, ScanSet
from preshape.sensing.striper import scan_mesh, scan_object

# Surfaces a view sees over fewer pixels than this are not required to be found.
MIN_PIXELS = 150


@cache
def objects() -> dict[str, ProceduralObject]:
    return {o.name: o for o in procedural_set()}


@cache
def scanned(name: str) -> tuple[ProceduralObject, ScanSet, Segmentation]:
    obj = objects()[name]
    scans = scan_object(obj, noise=1.0, seed=7)
    return obj, scans, segment(scans)


PRIMITIVES = [
    "cuboid-60x40x30",
    "cylinder-standing-r25-h70",
    "cylinder-lying-r20-h80",
    "sphere-r30",
    "wedge-70x40x35",
    "box-with-post",
    "step",
]


def assert_true_surfaces_found(obj: ProceduralObject, scans: ScanSet, seg: Segmentation) -> None:
    """No under-segmentation, and every true surface a view sees over MIN_PIXELS pixels
    correctly detected (T = 0.8) with its kind."""
    kinds = {p.id: p.kind for p in seg.patches}
    for view, labels in zip(scans.views, seg.labels, strict=True):
        assert view.labels is not None
        result = hoover_compare(view.labels, labels)
        assert result.under == ()
        ids, counts = np.unique(view.labels[view.labels >= 0], return_counts=True)
        correct = dict(result.correct)
        for i in ids[counts >= MIN_PIXELS]:
            assert i in correct, f"view {view.view_id}: surface {i} not detected: {result}"
            assert kinds[correct[i]] == obj.surfaces[i].kind


@pytest.mark.parametrize("name", PRIMITIVES)
def test_each_object_is_segmented_into_its_true_surfaces(name: str) -> None:
    assert_true_surfaces_found(*scanned(name))


@pytest.mark.parametrize(
    ("name", "kind", "radius"),
    [
        ("sphere-r30", "sphere", 0.03),
        ("cylinder-standing-r25-h70", "cylinder", 0.025),
        ("cylinder-lying-r20-h80", "cylinder", 0.02),
    ],
)
def test_curved_surfaces_get_their_radius_and_axis(name: str, kind: str, radius: float) -> None:
    obj, _, seg = scanned(name)
    (curved,) = [f for f in seg.features if f.kind == kind]
    assert float(curved.params["radius"]) == pytest.approx(radius, rel=0.02)
    (truth,) = [s for s in obj.surfaces if s.kind == kind]
    if kind == "cylinder":
        assert abs(np.asarray(curved.params["axis"]) @ np.asarray(truth.params["axis"])) > 0.999
        # Both views' halves of the cylinder are one feature.
        assert set(np.unique(curved.view_ids)) == {0, 1}
    else:
        np.testing.assert_allclose(curved.params["centre"], truth.params["centre"], atol=5e-4)


def test_a_face_both_views_see_is_one_feature_with_accurate_plane() -> None:
    obj, scans, seg = scanned("cuboid-60x40x30")
    top = [f for f in seg.features if f.kind == "plane" and f.normal[2] > 0.99]
    assert len(top) == 1
    (feature,) = top
    assert set(np.unique(feature.view_ids)) == {0, 1}
    assert float(feature.params["offset"]) == pytest.approx(0.03, abs=2e-4)
    # Both views' label images carry the same id on the top face.
    (truth_top,) = [
        s.id for s in obj.surfaces if s.kind == "plane" and s.params["normal"][2] > 0.99
    ]
    for view, labels in zip(scans.views, seg.labels, strict=True):
        assert np.median(labels[view.labels == truth_top]) == feature.id
    # 60 x 40 mm, less the rim the fingertip disk cannot cover.
    assert 0.5 * 2.4e-3 < feature.area <= 2.4e-3 * 1.02


def test_features_have_outward_normals_and_their_boundary() -> None:
    obj, _, seg = scanned("cuboid-60x40x30")
    centre = obj.mesh.bounds.mean(axis=0)
    for f in seg.features:
        assert np.all(np.einsum("ij,ij->i", f.normals, f.points - centre) > 0)
        np.testing.assert_allclose(np.linalg.norm(f.normals, axis=1), 1.0)
        assert len(f.boundary) > 0
        assert len(f.boundary) < len(f.points)
        assert f.residual < 5e-4
        assert f.points.shape == f.normals.shape
        assert f.view_ids.shape == (len(f.points),)


def test_the_table_is_dropped() -> None:
    _, scans, seg = scanned("cuboid-60x40x30")
    for p in seg.patches:
        assert not (p.kind == "plane" and p.normal[2] > 0.99 and p.centroid[2] < 0.01)
    for view, labels in zip(scans.views, seg.labels, strict=True):
        ground = view.labels == GROUND_LABEL
        assert ground.sum() > 100
        assert np.all(labels[ground] == -1)


def test_a_patch_smaller_than_a_fingertip_is_removed() -> None:
    # A 10 x 10 mm block on a 60 x 50 mm slab: its top is found but a fingertip of radius
    # 8 mm does not fit on it.
    block = cuboid((0.01, 0.01, 0.008))
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 0.02)
    obj = composite([cuboid((0.06, 0.05, 0.02)), block.transformed(T)], name="slab-with-block")
    seg = segment(scan_object(obj, noise=1.0, seed=3))
    small = [p for p in seg.patches if p.kind == "plane" and abs(p.centroid[2] - 0.028) < 1e-3]
    assert len(small) == 1
    assert small[0].id >= len(seg.features)
    assert 0.6e-4 < small[0].area < 1.2e-4
    assert not any(abs(f.centroid[2] - 0.028) < 1e-3 for f in seg.features)
    # With a 3 mm fingertip it is graspable.
    fine = segment(
        scan_object(obj, noise=1.0, seed=3), options=SegmentOptions(fingertip_radius=0.003)
    )
    assert any(abs(f.centroid[2] - 0.028) < 1e-3 for f in fine.features)


def test_the_sides_of_a_slab_thinner_than_the_fingertip_hold_its_contact_disk() -> None:
    # A 16 mm thick slab (a sponge, a padlock) turned 45° so that both views see all four
    # sides: the sides are too low for the 8 mm fingertip's disk, not for its contact patch
    # of half that radius, and form two opposing pairs.
    T = np.eye(4)
    T[:2, :2] = [[np.sqrt(0.5), -np.sqrt(0.5)], [np.sqrt(0.5), np.sqrt(0.5)]]
    scans = scan_object(cuboid((0.08, 0.06, 0.016)).transformed(T), noise=1.0, seed=3)
    sides = [f for f in segment(scans).features if abs(f.normal[2]) < 0.1]
    assert len(sides) == 4
    normals = np.array([f.normal for f in sides])
    assert np.allclose(np.sort(normals @ normals.T, axis=1)[:, 0], -1.0, atol=0.02)
    for f in sides:
        assert 0.002 < np.ptp(f.points[:, 2]) < 0.016
    whole_tip = segment(scans, options=SegmentOptions(contact_fraction=1.0))
    assert [f.normal[2] for f in whole_tip.features] == pytest.approx([1.0], abs=0.01)
    with pytest.raises(SegmentationError, match="contact_fraction"):
        SegmentOptions(contact_fraction=0.0)


def test_fragmented_parts_are_cut_by_the_opening() -> None:
    _, _, seg = scanned("cuboid-60x40x30")
    by_id = {p.id: p for p in seg.patches}
    for f in seg.features:
        # The graspable part is the patch less what a fingertip disk cannot cover.
        assert len(f.points) <= len(by_id[f.id].points)
        assert f.area <= by_id[f.id].area


def test_a_single_range_scan_is_accepted_and_timed() -> None:
    _, scans, _ = scanned("sphere-r30")
    seg = segment(scans.views[0])
    assert len(seg.labels) == 1
    assert [f.kind for f in seg.features] == ["sphere"]
    assert set(seg.timings) == {"prepare", "grow", "merge", "features", "total"}
    assert seg.timings["total"] >= seg.timings["grow"] > 0


def test_bad_input_is_refused() -> None:
    empty = RangeScan(depth=np.full((5, 5), np.nan), T_world_sensor=np.eye(4))
    with pytest.raises(SegmentationError, match="no valid depth"):
        segment(empty)
    cloud = PointCloud(
        points=np.zeros((3, 3)), normals=np.tile([0, 0, 1.0], (3, 1)), view_ids=np.zeros(3)
    )
    with pytest.raises(SegmentationError, match="at least 10 points"):
        segment(cloud)
    with pytest.raises(SegmentationError, match="ScanSet, a RangeScan or a PointCloud"):
        segment(np.zeros((4, 4)))  # type: ignore[arg-type]
    with pytest.raises(SegmentationError, match="smoothing"):
        SegmentOptions(smoothing=0.0)
    with pytest.raises(SegmentationError, match="inlier_sigmas"):
        SegmentOptions(inlier_sigmas=float("nan"))


def test_an_unorganised_cloud_is_resampled_and_segmented() -> None:
    obj, scans, _ = scanned("cuboid-60x40x30")
    cloud = fuse(scans)
    order = np.random.default_rng(0).permutation(len(cloud))
    assert cloud.labels is not None
    shuffled = PointCloud(
        points=cloud.points[order],
        normals=cloud.normals[order],
        view_ids=cloud.view_ids[order],
        labels=cloud.labels[order],
    )
    seg = segment(shuffled)
    views = range_views(shuffled).views
    assert len(views) == len(seg.labels) == 2
    for view, labels in zip(views, seg.labels, strict=True):
        assert view.labels is not None
        assert hoover_compare(view.labels, labels).counts()["correct"] == 2
    for truth in obj.surfaces:
        n = np.asarray(truth.params["normal"])
        if n[2] < -0.5 or abs(n[1]) > 0.5:
            continue  # the bottom and the faces edge-on to both views
        (found,) = [f for f in seg.features if f.normal @ n > np.cos(np.radians(1.0))]
        assert float(found.params["offset"]) == pytest.approx(n @ truth.params["point"], abs=5e-4)


def test_a_point_cloud_grid_too_fine_is_refused() -> None:
    pts = np.random.default_rng(1).uniform(0.0, 0.1, (50, 3))
    cloud = PointCloud(points=pts, normals=np.tile([0.0, 0.0, 1.0], (50, 1)), view_ids=np.zeros(50))
    with pytest.raises(SegmentationError, match="at most 4000000: give a larger grid spacing"):
        cloud_views(cloud, spacing=1e-5)


def test_coplanar_faces_apart_stay_apart() -> None:
    # Two 30 x 30 x 20 mm boxes 20 mm apart: their tops are one plane but two surfaces.
    left, right = cuboid((0.03, 0.03, 0.02)), cuboid((0.03, 0.03, 0.02))
    T = np.eye(4)
    T[:3, 3] = (0.05, 0.0, 0.0)
    obj = composite([left, right.transformed(T)], name="two-boxes")
    seg = segment(scan_object(obj, noise=1.0, seed=5))
    tops = [f for f in seg.features if f.normal[2] > 0.99]
    assert len(tops) == 2
    assert sorted(round(float(f.centroid[0]), 2) for f in tops) == [0.0, 0.05]
    for f in tops:
        assert set(np.unique(f.view_ids)) == {0, 1}


def test_noisier_data_than_assumed_raises_the_noise_estimate() -> None:
    obj = objects()["cuboid-60x40x30"]
    scans = scan_object(obj, noise=2.0, seed=4)
    from preshape.segmentation.view import depth_sigma

    view = scans.views[0]
    assumed = view.depth_step * np.sqrt(1 / 12 + 1)
    actual = view.depth_step * np.sqrt(1 / 12 + 4)
    assert depth_sigma(view, SegmentOptions()) == pytest.approx(actual, rel=0.25)
    assert depth_sigma(view, SegmentOptions(noise_levels=2.0)) == pytest.approx(actual)
    assert depth_sigma(scan_object(obj, noise=1.0, seed=4).views[0], SegmentOptions()) == (
        pytest.approx(assumed)
    )
    seg = segment(scans)
    for v, labels in zip(scans.views, seg.labels, strict=True):
        assert v.labels is not None
        assert hoover_compare(v.labels, labels).counts()["correct"] == 2


def test_a_seed_that_fits_no_model_is_cut_down() -> None:
    # A smooth egg, not a quadric, whose HK types are flat throughout: its one seed covers
    # the whole view and fits no model; grown from a disk at its middle it gives patches.
    mesh = trimesh.creation.icosphere(subdivisions=5)
    mesh.apply_scale((0.045, 0.035, 0.03))
    v = mesh.vertices
    v[:, 2] += 0.006 * np.sin(v[:, 0] / 0.02) + 0.03
    mesh = trimesh.Trimesh(vertices=v, faces=mesh.faces)
    mesh.apply_translation((0.0, 0.0, -mesh.bounds[0, 2]))
    scans = scan_mesh(mesh, face_labels=np.zeros(len(mesh.faces), dtype=int))
    seg = segment(scans)
    for labels, view in zip(seg.labels, scans.views, strict=True):
        on_egg = view.labels == 0
        assert np.mean(labels[on_egg] >= 0) > 0.6


def _turned_slab() -> ProceduralObject:
    # A 50 x 40 x 8 mm slab turned 6 degrees about z: each view sees one 50 x 8 mm side
    # nearly edge-on (86 degrees from the ray), as a band of fewer pixels than min_patch.
    a = np.radians(6.0)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return cuboid((0.05, 0.04, 0.008)).transformed(T, name="turned-slab")


@pytest.mark.parametrize("min_steep_patch", [12, 40])
def test_a_steep_face_of_few_pixels_is_detected(min_steep_patch: int) -> None:
    obj = _turned_slab()
    scans = scan_object(obj, noise=1.0, seed=11)
    options = SegmentOptions(min_steep_patch=min_steep_patch)
    seg = segment(scans, options=options)
    normals = {p.id: p.params.get("normal") for p in seg.patches}
    for view, labels in zip(scans.views, seg.labels, strict=True):
        assert view.labels is not None
        toward = -view.T_world_sensor[:3, 2]
        (steep,) = [
            s for s in obj.surfaces if 0 < float(np.asarray(s.params["normal"]) @ toward) < 0.1
        ]
        pixels = int(np.sum(view.labels == steep.id))
        assert 12 <= pixels < options.min_patch
        result = hoover_compare(view.labels, labels)
        assert result.under == ()
        correct = dict(result.correct)
        if pixels < min_steep_patch:
            assert steep.id not in correct
            continue
        assert steep.id in correct
        found = normals[correct[steep.id]]
        assert found is not None
        assert abs(np.asarray(found) @ np.asarray(steep.params["normal"])) > np.cos(np.radians(1.0))


@pytest.mark.parametrize("seed_set", [0, 1, 2])
def test_oblique_faces_of_convex_polyhedra_are_detected(seed_set: int) -> None:
    # Every face a view sees over 200 mm² (foreshortening undone with the true normals), also
    # those seen within a few degrees of edge-on, with no under-segmentation; the noise seeds
    # of the benchmark's seed sets.
    for k, obj in enumerate(procedural_set()):
        if not obj.name.startswith("convex-"):
            continue
        scans = scan_object(obj, noise=1.0, seed=1000 * seed_set + k)
        seg = segment(scans)
        for view, labels in zip(scans.views, seg.labels, strict=True):
            assert view.labels is not None
            result = hoover_compare(view.labels, labels)
            assert result.under == ()
            toward = -view.T_world_sensor[:3, 2]
            correct = dict(result.correct)
            for s in obj.surfaces:
                cos = abs(float(np.asarray(s.params["normal"]) @ toward))
                area = np.sum(view.labels == s.id) * view.pixel_size**2 / max(cos, 0.01)
                if area >= 200e-6:
                    assert s.id in correct, f"{obj.name} view {view.view_id}: face {s.id} missed"


@pytest.mark.parametrize("seed", [102, 103, 107])
def test_a_flat_seed_across_a_gentle_crease_stays_planar(seed: int) -> None:
    # At these noise seeds the HK thresholds call a crease of convex-2 between faces 29
    # degrees apart flat, so one flat seed straddles it; fitted whole it was a sphere that
    # grew over three faces. A polyhedron's surfaces are all planes (bar scraps on creases).
    obj = objects()["convex-2"]
    scans = scan_object(obj, noise=1.0, seed=seed)
    seg = segment(scans)
    assert all(p.kind == "plane" or len(p.points) < MIN_PIXELS for p in seg.patches)
    assert_true_surfaces_found(obj, scans, seg)
