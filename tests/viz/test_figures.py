"""Plan figures: the drawn geometry against hand-computed values, and the PNG itself."""

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from preshape.errors import PlanningError
from preshape.viz.plan import grasp_drawing, painted, plan_figure, view_axes

Maker = Callable[..., dict[str, Any]]


def _plan(make_plan: Maker, make_grasp: Maker, **grasp: Any) -> dict[str, Any]:
    return make_plan("lateral", [make_grasp(**grasp)])


def test_flat_hand_lies_in_the_palm_plane_at_the_wrist(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    flat = make_joints(0.0)
    drawing = grasp_drawing(_plan(make_plan, make_grasp, expanded=flat, grasp=flat))
    thumb = drawing.roles["thumb"]
    # Thumb base at x = −35 mm, links 45 + 30 + 25 mm along −x, all at the palm's height.
    np.testing.assert_allclose(drawing.grasp[thumb, -1], [-0.135, 0.0, 0.2], atol=1e-12)
    np.testing.assert_allclose(drawing.grasp[thumb, 1], [-0.08, 0.0, 0.2], atol=1e-12)
    f1 = drawing.roles["finger1"]
    np.testing.assert_allclose(drawing.grasp[f1, 0], [0.035, -0.02, 0.2], atol=1e-12)
    np.testing.assert_allclose(drawing.palm[:, 2], 0.2)


def test_proximal_path_is_an_arc_about_the_proximal_joint(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    plan = _plan(make_plan, make_grasp, expanded=make_joints(0.0), grasp=make_joints(math.pi / 2))
    drawing = grasp_drawing(plan, samples=31)
    thumb = drawing.roles["thumb"]
    base = drawing.grasp[thumb, 0]
    radius = np.linalg.norm(drawing.paths[:, thumb] - base, axis=-1)
    np.testing.assert_allclose(radius, 0.1, atol=1e-12)  # a straight digit 100 mm long
    np.testing.assert_allclose(drawing.paths[0, thumb], drawing.expanded[thumb, -1], atol=1e-12)
    np.testing.assert_allclose(drawing.paths[-1], drawing.grasp[:, -1], atol=1e-12)
    # Flexed to 90°, the digit points down the palm normal: 100 mm below the palm.
    np.testing.assert_allclose(drawing.grasp[thumb, -1], [-0.035, 0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(drawing.contacts, [[-0.035, 0.0, 0.1]])


def test_distal_path_keeps_the_proximal_link_still(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    start = make_joints(math.radians(60), 0.0)
    end = make_joints(math.radians(60), math.radians(60))
    plan = _plan(make_plan, make_grasp, strategy="Lateral-Distal", expanded=start, grasp=end)
    drawing = grasp_drawing(plan)
    np.testing.assert_allclose(drawing.grasp[:, :2], drawing.expanded[:, :2], atol=1e-12)
    second = drawing.grasp[:, 1]
    lengths = np.linalg.norm(drawing.paths - second, axis=-1)
    assert np.ptp(lengths, axis=0).max() > 1e-3  # β and γ bend together: not a rigid arc
    np.testing.assert_allclose(drawing.paths[-1], drawing.grasp[:, -1], atol=1e-12)


def test_view_axes_follow_the_thumb_to_fingers_axis() -> None:
    turn = math.radians(30)
    T = np.eye(4)
    T[:3, :3] = [
        [math.cos(turn), -math.sin(turn), 0],
        [math.sin(turn), math.cos(turn), 0],
        [0, 0, 1],
    ]
    rows = view_axes(T)
    np.testing.assert_allclose(rows @ rows.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rows[0], [math.cos(turn), math.sin(turn), 0.0], atol=1e-12)
    np.testing.assert_allclose(rows[2], [0.0, 0.0, 1.0])
    vertical = np.eye(4)[[0, 2, 1, 3]]  # palm x along world z: fall back to world x
    np.testing.assert_allclose(view_axes(vertical)[0], [1.0, 0.0, 0.0])


def test_missing_grasp_is_an_error_naming_the_range(make_plan: Maker, make_grasp: Maker) -> None:
    with pytest.raises(PlanningError, match=r"grasp 3: expected an index in \[0, 1\)"):
        grasp_drawing(_plan(make_plan, make_grasp), grasp=3)


@dataclass(frozen=True)
class _Face:
    id: int
    points: np.ndarray
    boundary: np.ndarray


def test_figure_draws_the_object_and_the_hand(
    tmp_path: Path, make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    plan = _plan(make_plan, make_grasp, expanded=make_joints(0.3))
    u, v = np.meshgrid(np.linspace(-0.02, 0.02, 21), np.linspace(0.0, 0.1, 41))
    face = np.c_[np.full(u.size, -0.035 - 0.008), u.ravel(), v.ravel()]
    feature = _Face(0, face, face[np.isclose(face[:, 2], 0.1)])
    out = plan_figure(plan, tmp_path / "grasp.png", features=[feature], title="test")
    image = np.asarray(Image.open(out).convert("RGB"), dtype=float) / 255.0
    assert image.shape == (620, 1600, 3)
    # The feature's colour and the thumb's colour both appear in the picture.
    for colour in ((0xE6, 0xAB, 0x02), (0xB2, 0x18, 0x2B)):
        close = np.all(np.abs(image - np.array(colour) / 255.0) < 0.03, axis=-1)
        assert close.sum() > 100
    assert image.std() > 0.05  # not a blank page


def test_rejected_trajectory_is_drawn_from_the_preshape(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    entry = make_grasp(expanded=make_joints(0.2), grasp=make_joints(1.0))
    assert len(grasp_drawing(make_plan("lateral", [entry])).rejected) == 0
    entry["trajectories"]["distal"] = "rejected: misses the feature"
    drawing = grasp_drawing(make_plan("lateral", [entry]), samples=25)
    assert drawing.rejected_kind == "distal"
    assert drawing.rejected.shape == (25, 3, 3)
    # From the preshape (here the grasp joints) until β reaches its 100° limit.
    np.testing.assert_allclose(drawing.rejected[0], drawing.grasp[:, -1], atol=1e-12)
    thumb = drawing.roles["thumb"]
    second = drawing.grasp[thumb, 1]
    end = drawing.rejected[-1, thumb] - second
    # β = 100°, γ = 66.7° on α = 1 rad: the tip's offset from the middle joint is known.
    theta2, theta3 = 1.0 + math.radians(100), 1.0 + math.radians(100 + 200 / 3)
    radial = 0.03 * math.cos(theta2) + 0.025 * math.cos(theta3)
    normal = 0.03 * math.sin(theta2) + 0.025 * math.sin(theta3)
    # Palm down, thumb pointing to −x: radial → −x world, palm normal → −z world.
    np.testing.assert_allclose(end, [-radial, 0.0, -normal], atol=1e-12)


def test_points_are_painted_farthest_first() -> None:
    near = np.array([[0.0, 0.0, 0.05], [0.01, 0.0, 0.05]])
    far = np.array([[0.0, 0.0, 0.0]])
    edge = np.array([[0.0, 0.0, 0.02]])
    points, colours, sizes = painted([(0, near, edge), (1, far, np.zeros((0, 3)))], np.eye(3)[2])
    np.testing.assert_allclose(points[:, 2], [0.0, 0.02, 0.05, 0.05])  # seen from above
    np.testing.assert_allclose(colours[1], [0.0, 0.0, 0.0, 1.0])  # the boundary point is black
    assert sizes[1] < sizes[0]
    points, _, _ = painted([(0, near, edge), (1, far, np.zeros((0, 3)))], -np.eye(3)[2])
    np.testing.assert_allclose(points[:, 2], [0.05, 0.05, 0.02, 0.0])  # seen from below


def test_range_figure_colours_each_view(tmp_path: Path) -> None:
    from preshape.sensing.scan import RangeScan, ScanSet
    from preshape.viz.plan import range_figure

    down = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.3], [0, 0, 0, 1.0]])
    depths = np.full((2, 40, 40), 0.27)  # a plate 30 mm above the table, a half seen by each
    depths[0, :, 20:] = depths[1, :, :20] = 0.3  # the table, left out
    views = tuple(RangeScan(depths[i], down, view_id=i, origin=np.full(2, -0.02)) for i in (0, 1))
    out = range_figure(ScanSet(views, source="plate"), tmp_path / "range.png")
    image = np.asarray(Image.open(out).convert("RGB"), dtype=float) / 255.0
    for colour in ((0x1F, 0x78, 0xB4), (0xE3, 0x1A, 0x1C)):  # view 0 and view 1
        close = np.all(np.abs(image - np.array(colour) / 255.0) < 0.03, axis=-1)
        assert close.sum() > 100
