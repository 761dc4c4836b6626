"""The simulated striper against analytic ray-primitive intersections and shadow geometry."""

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import SensingError
from preshape.sensing.objects import (
    DEFAULT_TOLERANCE,
    ProceduralObject,
    cuboid,
    cylinder,
    procedural_set,
    sphere,
    wedge,
)
from preshape.sensing.scan import GROUND_LABEL, NO_LABEL, RangeScan
from preshape.sensing.striper import scan_mesh, scan_object, view_poses

DOWN = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.5], [0, 0, 0, 1]])


def _rays(view: RangeScan) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) world origins on the sensor plane z_S = 0 and the (3,) direction."""
    h, w = view.shape
    rows, cols = np.mgrid[0:h, 0:w]
    xs = view.origin[0] + cols * view.pixel_size
    ys = view.origin[1] + rows * view.pixel_size
    local = np.stack([xs, ys, np.zeros_like(xs)], axis=-1)
    R, t = view.T_world_sensor[:3, :3], view.T_world_sensor[:3, 3]
    return local @ R.T + t, R[:, 2]


def _ray_sphere(o: np.ndarray, d: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    oc = o - c
    b = oc @ d
    disc = b**2 - (np.einsum("...i,...i", oc, oc) - r**2)
    return -b - np.sqrt(np.where(disc >= 0, disc, np.nan))


def _ray_cylinder_z(o: np.ndarray, d: np.ndarray, r: float) -> np.ndarray:
    """First hit of rays with the infinite cylinder of radius r about the world z axis."""
    a = d[0] ** 2 + d[1] ** 2
    b = o[..., 0] * d[0] + o[..., 1] * d[1]
    c = o[..., 0] ** 2 + o[..., 1] ** 2 - r**2
    disc = b**2 - a * c
    return (-b - np.sqrt(np.where(disc >= 0, disc, np.nan))) / a


def _incidence_cos(normals: np.ndarray, d: np.ndarray) -> np.ndarray:
    return np.abs(normals @ d)


def test_plane_depths_match_ray_plane_intersections() -> None:
    box = cuboid((0.06, 0.04, 0.03))
    scans = scan_object(box, levels=None)
    for view in scans.views:
        o, d = _rays(view)
        checked = 0
        for surface in box.surfaces:
            mask = view.labels == surface.id
            n, p = surface.params["normal"], surface.params["point"]
            expected = ((p - o[mask]) @ n) / (d @ n)
            np.testing.assert_allclose(view.depth[mask], expected, atol=1e-9)
            checked += int(mask.sum())
        assert checked > 1000


def _assert_late_by_facets(
    depth: np.ndarray, expected: np.ndarray, cos: np.ndarray, *, at_least: int
) -> None:
    """Facets lie inside a curved surface by at most the tolerance, so rays hit a little late;
    checked where the incidence is under 60 degrees."""
    keep = cos > 0.5
    error = depth[keep] - expected[keep]
    assert np.all(error >= -1e-9)
    assert np.all(error <= DEFAULT_TOLERANCE / cos[keep] + 1e-9)
    assert keep.sum() > at_least


def test_sphere_depths_match_ray_sphere_intersections() -> None:
    ball = sphere(0.03)
    centre = ball.surfaces[0].params["centre"]
    for view in scan_object(ball, levels=None).views:
        o, d = _rays(view)
        mask = view.labels == 0
        expected = _ray_sphere(o[mask], d, centre, 0.03)
        cos = _incidence_cos(ball.surfaces[0].normals(o[mask] + expected[:, None] * d), d)
        _assert_late_by_facets(view.depth[mask], expected, cos, at_least=1000)


def test_cylinder_depths_match_ray_cylinder_intersections() -> None:
    can = cylinder(0.025, 0.07)
    for view in scan_object(can, levels=None).views:
        o, d = _rays(view)
        side = view.labels == 0
        expected = _ray_cylinder_z(o[side], d, 0.025)
        cos = _incidence_cos(can.surfaces[0].normals(o[side] + expected[:, None] * d), d)
        _assert_late_by_facets(view.depth[side], expected, cos, at_least=500)
        top = view.labels == 2
        np.testing.assert_allclose(view.depth[top], (0.07 - o[top][:, 2]) / d[2], atol=1e-9)
        assert top.sum() > 500


def test_quantised_depths_sit_on_levels_within_half_a_step() -> None:
    box = cuboid((0.06, 0.04, 0.03))
    exact = scan_object(box, levels=None)
    quantised = scan_object(box, levels=256)
    for e, q in zip(exact.views, quantised.views, strict=True):
        valid = q.valid
        np.testing.assert_array_equal(valid, e.valid)
        level = (q.depth[valid] - q.depth_min) / q.depth_step
        np.testing.assert_allclose(level, np.rint(level), atol=1e-6)
        assert level.min() >= 0
        assert level.max() <= 255
        assert np.abs(q.depth[valid] - e.depth[valid]).max() <= q.depth_step / 2 + 1e-12
        # 256 levels over the box's depth range in this view.
        R, t = q.T_world_sensor[:3, :3], q.T_world_sensor[:3, 3]
        depths = (box.mesh.vertices - t) @ R[:, 2]
        assert q.depth_step == pytest.approx(np.ptp(depths) / 255, rel=1e-12)


def test_noise_is_one_level_and_seeded() -> None:
    box = cuboid((0.06, 0.04, 0.03))
    exact = scan_object(box, levels=None).views[0]
    noisy = scan_object(box, noise=1.0, seed=3).views[0]
    again = scan_object(box, noise=1.0, seed=3).views[0]
    other = scan_object(box, noise=1.0, seed=4).views[0]
    np.testing.assert_array_equal(noisy.depth, again.depth)
    assert not np.array_equal(noisy.depth[noisy.valid], other.depth[other.valid])
    on_box = (noisy.labels >= 0) & (exact.labels >= 0)
    residual = (noisy.depth[on_box] - exact.depth[on_box]) / noisy.depth_step
    # Rounding adds 1/12 level^2 of variance to the unit Gaussian; clipping at the ends trims it.
    assert 0.9 < residual.std() < 1.15
    assert abs(residual.mean()) < 0.1


@settings(deadline=None, derandomize=True, max_examples=12)
@given(
    a=st.floats(0.02, 0.08),
    b=st.floats(0.02, 0.08),
    h=st.floats(0.01, 0.05),
    degrees=st.floats(5.0, 45.0),
)
def test_box_casts_laser_shadow_of_predicted_width(
    a: float, b: float, h: float, degrees: float
) -> None:
    baseline = np.radians(degrees)
    box = cuboid((a, b, h))
    reach = h * np.tan(baseline)
    view = scan_object(box, views=[DOWN], levels=None, baseline=baseline, margin=reach + 0.005)
    (image,) = view.views
    o, _ = _rays(image)
    x, y = o[..., 0], o[..., 1]
    # Light travels along (-sin b, 0, -cos b): the shadow is the footprint pushed h tan b along -x.
    shadow = (x > -a / 2 - reach) & (x < -a / 2) & (np.abs(y) < b / 2)
    near_edge = (np.abs(x + a / 2 + reach) < 1e-6) | (np.abs(np.abs(y) - b / 2) < 1e-6)
    np.testing.assert_array_equal((~image.valid)[~near_edge], shadow[~near_edge])
    widths = (~image.valid).sum(axis=1)
    assert abs(widths.max() - reach / image.pixel_size) <= 1
    on_top = (np.abs(x) < a / 2) & (np.abs(y) < b / 2)
    assert image.labels is not None
    np.testing.assert_array_equal(image.labels == box.surfaces[3].id, on_top)
    assert set(np.unique(image.labels[~on_top & ~shadow & ~near_edge])) == {GROUND_LABEL}


def test_taller_box_hides_the_plate_behind_it_from_the_camera() -> None:
    tall = cuboid((0.02, 0.04, 0.04))
    plate = cuboid((0.05, 0.04, 0.01)).transformed(np.array(
        [[1.0, 0, 0, 0.035], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))  # fmt: skip
    mesh = trimesh.util.concatenate([tall.mesh, plate.mesh])
    labels = np.concatenate([tall.face_labels, plate.face_labels + 100])
    plate_top = 100 + plate.surfaces[3].id
    (pose,) = view_poses((0.02, 0.0, 0.02), count=1)  # looking along +x, down at 45 degrees
    (view,) = scan_mesh(mesh, views=[pose], face_labels=labels, levels=None, baseline=0.0).views
    assert view.labels is not None
    seen = view.points_world()[view.labels == plate_top]
    # The tall box's top edge (x = 10 mm, z = 40 mm) hides the plate top (z = 10 mm) up to
    # x = 10 + 30 / tan 45 = 40 mm.
    assert seen[:, 0].min() == pytest.approx(0.04, abs=view.pixel_size * np.sqrt(2))
    assert seen[:, 0].max() == pytest.approx(0.06, abs=view.pixel_size * np.sqrt(2))
    assert len(seen) > 300


def test_shadow_disappears_with_zero_baseline() -> None:
    view = scan_object(cuboid((0.05, 0.03, 0.03)), views=[DOWN], baseline=0.0).views[0]
    assert view.valid.all()


@pytest.mark.parametrize(("height", "lit"), [(0.055, False), (0.01, True)])
def test_slope_facing_away_from_laser_is_self_shadowed(height: float, lit: bool) -> None:
    length, width = 0.02, 0.03
    # Turned half about z, the slope faces -x, the way the light travels in the DOWN view: the
    # laser reaches it only if its angle atan(h / L) plus the baseline (30 degrees) is under 90.
    obj = wedge(length, width, height).transformed(np.diag([-1.0, -1.0, 1.0, 1.0]))
    slope_id = next(s.id for s in obj.surfaces if s.params["normal"][0] < -0.1)
    view = scan_object(obj, views=[DOWN], levels=None).views[0]
    o, _ = _rays(view)
    under_slope = (np.abs(o[..., 0]) < 0.45 * length) & (np.abs(o[..., 1]) < 0.45 * width)
    assert under_slope.sum() > 100
    if lit:
        assert np.all(view.labels[under_slope] == slope_id)
    else:
        assert not view.valid[under_slope].any()


@pytest.mark.parametrize("obj", procedural_set(), ids=lambda o: o.name)
def test_every_labelled_pixel_lies_on_its_true_surface(obj: ProceduralObject) -> None:
    scans = scan_object(obj, levels=None)
    for view in scans.views:
        points = view.points_world()
        labels = view.labels
        assert labels is not None
        assert np.array_equal(labels == NO_LABEL, ~view.valid)
        for surface in obj.surfaces:
            mask = labels == surface.id
            if mask.any():
                assert np.abs(surface.distance(points[mask])).max() <= DEFAULT_TOLERANCE + 1e-9
        np.testing.assert_allclose(points[labels == GROUND_LABEL][:, 2], 0.0, atol=1e-12)
    seen = set().union(*(np.unique(v.labels).tolist() for v in scans.views if v.labels is not None))
    tops = {s.id for s in obj.surfaces if s.kind == "plane" and s.params["normal"][2] > 0.7}
    assert tops <= seen


def test_default_views_look_down_at_45_degrees_from_opposite_sides() -> None:
    centre = np.array([0.01, -0.02, 0.03])
    first, second = view_poses(centre)
    s = np.sqrt(0.5)
    np.testing.assert_allclose(first[:3, 2], [s, 0, -s], atol=1e-12)
    np.testing.assert_allclose(second[:3, 2], [-s, 0, -s], atol=1e-12)
    for T in (first, second):
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
        np.testing.assert_allclose(T[:3, 3] + 0.5 * T[:3, 2], centre, atol=1e-12)
    scans = scan_object(cuboid((0.06, 0.04, 0.03)))
    np.testing.assert_allclose(scans.views[1].T_world_sensor[:3, 2], [-s, 0, -s], atol=1e-12)
    assert len(scans.views) == 2


def test_mesh_on_ground_is_scanned_as_it_lies_and_others_are_rested() -> None:
    box = cuboid((0.06, 0.04, 0.02))
    as_is = scan_mesh(box.mesh)
    np.testing.assert_array_equal(as_is.T_world_object, np.eye(4))
    tilted = box.mesh.copy()
    T = trimesh.transformations.euler_matrix(0.4, 1.1, -0.3)
    T[:3, 3] = (0.1, 0.2, 0.3)
    tilted.apply_transform(T)
    rested = scan_mesh(tilted)
    placed = trimesh.transform_points(tilted.vertices, rested.T_world_object)
    assert placed[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    # The most stable pose of a box lies on its largest face.
    assert np.ptp(placed[:, 2]) == pytest.approx(0.02, abs=1e-9)
    assert not np.allclose(rested.T_world_object, np.eye(4))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"pixel": -1e-3}, "pixel must be a positive"),
        ({"pixel": 1e-6}, "the pixel size and the mesh in metres"),
        ({"levels": 1}, "levels must be at least 2"),
        ({"levels": None, "noise": 1.0}, "give levels as well"),
        ({"noise": -1.0}, "noise must be"),
        ({"baseline": 2.0}, "baseline must be"),
        ({"face_labels": np.zeros(3, dtype=int)}, "one label per face"),
        ({"views": [np.diag([1.0, 1.0, 1.0, 1.0])]}, "must look down"),
        ({"views": [np.ones((4, 4))]}, "rigid transform"),
    ],
)
def test_bad_options_raise(options: dict[str, object], message: str) -> None:
    box = cuboid((0.06, 0.04, 0.03))
    with pytest.raises(SensingError, match=message):
        scan_mesh(box.mesh, **options)  # type: ignore[arg-type]


def test_open_sheet_facing_away_from_laser_is_dark() -> None:
    # A lone square facing 70 degrees towards -x: the camera above sees its front, but the laser
    # (30 degrees from the camera, light travelling towards -x) only reaches its back.
    tilt = np.radians(70.0)
    corners = np.array([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]])
    top = corners + np.array([0.03 * np.cos(tilt), 0.0, 0.03 * np.sin(tilt)])
    sheet = trimesh.Trimesh(np.vstack([corners, top]), [[0, 3, 1], [0, 2, 3]])
    np.testing.assert_allclose(sheet.face_normals[0], [-np.sin(tilt), 0, np.cos(tilt)])
    seen = scan_mesh(sheet, views=[DOWN], levels=None, ground=False, baseline=0.0).views[0]
    assert seen.valid.sum() > 50
    dark = scan_mesh(sheet, views=[DOWN], levels=None, ground=False).views[0]
    assert not dark.valid.any()
