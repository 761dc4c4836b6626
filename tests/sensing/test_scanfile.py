"""The .npz scan set format: round trip, and clear errors for every kind of malformed file."""

import re
from pathlib import Path

import numpy as np
import pytest

from preshape.errors import SensingError
from preshape.sensing.objects import cuboid
from preshape.sensing.scan import Intrinsics, RangeScan, ScanSet
from preshape.sensing.scanfile import read_scanset, write_scanset
from preshape.sensing.striper import scan_object


def _scanset() -> ScanSet:
    simulated = scan_object(cuboid((0.05, 0.04, 0.03)), noise=1.0)
    depth = np.full((4, 5), 0.5)
    depth[0, 0] = np.nan
    pinhole = RangeScan(
        depth=depth,
        T_world_sensor=np.eye(4),
        view_id=2,
        intrinsics=Intrinsics(500.0, 501.0, 2.0, 1.5),
    )
    return ScanSet((*simulated.views, pinhole), T_world_object=simulated.T_world_object, source="x")


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def test_round_trip_keeps_every_field(tmp_path: Path) -> None:
    original = _scanset()
    path = tmp_path / "scan.npz"
    write_scanset(path, original)
    loaded = read_scanset(path)
    assert loaded.source == "x"
    np.testing.assert_array_equal(loaded.T_world_object, original.T_world_object)
    assert len(loaded.views) == 3
    for a, b in zip(original.views, loaded.views, strict=True):
        np.testing.assert_array_equal(a.depth, b.depth)
        np.testing.assert_array_equal(a.T_world_sensor, b.T_world_sensor)
        np.testing.assert_array_equal(a.origin, b.origin)
        assert (a.pixel_size, a.depth_step, a.depth_min, a.view_id) == (
            b.pixel_size,
            b.depth_step,
            b.depth_min,
            b.view_id,
        )
        assert a.intrinsics == b.intrinsics
        if a.labels is None:
            assert b.labels is None
        else:
            np.testing.assert_array_equal(a.labels, b.labels)


def test_round_trip_without_object_pose(tmp_path: Path) -> None:
    view = RangeScan(depth=np.ones((2, 3)), T_world_sensor=np.eye(4))
    write_scanset(tmp_path / "a.npz", ScanSet((view,)))
    loaded = read_scanset(tmp_path / "a.npz")
    assert loaded.T_world_object is None
    assert loaded.views[0].labels is None


def _edited(tmp_path: Path, edit: dict[str, object], drop: tuple[str, ...] = ()) -> Path:
    good = tmp_path / "good.npz"
    write_scanset(good, _scanset())
    arrays = _arrays(good)
    for key in drop:
        del arrays[key]
    arrays.update({k: np.asarray(v) for k, v in edit.items()})
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)  # type: ignore[arg-type]
    return bad


@pytest.mark.parametrize(
    ("edit", "drop", "message"),
    [
        ({}, ("view1.depth",), "missing key 'view1.depth'"),
        ({}, ("format",), "missing key 'format'"),
        ({}, ("view0.T_world_sensor",), "missing key 'view0.T_world_sensor'"),
        ({"format": "other.thing"}, (), "format is 'other.thing'; accepted: 'preshape.scanset'"),
        ({"version": 2}, (), "unknown preshape.scanset version 2; accepted: 1"),
        ({"version": "one"}, (), "'version' must be integers"),
        ({"n_views": 0}, (), "n_views must be at least 1"),
        ({"n_views": 4}, (), "missing key 'view3.depth'"),
        ({"view0.depth": np.zeros(7)}, (), "must be a 2-D"),
        ({"view1.depth": np.full((3, 3), np.nan)}, (), "no valid pixel"),
        ({"view0.T_world_sensor": np.eye(3)}, (), "must have shape (4, 4)"),
        ({"view0.T_world_sensor": 2 * np.eye(4)}, (), "rigid transform"),
        ({"view0.labels": np.zeros((2, 2), dtype=int)}, (), "'view0.labels' must have shape"),
        ({"view2.intrinsics": np.ones(3)}, (), "'view2.intrinsics' must have shape (4,)"),
        ({"view0.pixel_size": np.nan}, (), "'view0.pixel_size' must be finite"),
        ({"view0.pixel_size": -1.0}, (), "view 0: pixel_size must be a positive number"),
        ({"T_world_object": np.zeros((4, 4))}, (), "T_world_object must be"),
    ],
)
def test_malformed_files_are_rejected(
    tmp_path: Path, edit: dict[str, object], drop: tuple[str, ...], message: str
) -> None:
    path = _edited(tmp_path, edit, drop)
    with pytest.raises(SensingError, match=re.escape(message)):
        read_scanset(path)


def test_labels_must_be_integers(tmp_path: Path) -> None:
    labels = np.zeros(_scanset().views[0].shape)
    path = _edited(tmp_path, {"view0.labels": labels})
    with pytest.raises(SensingError, match=re.escape("'view0.labels' must be integers")):
        read_scanset(path)


def test_files_that_are_not_scan_sets_are_rejected(tmp_path: Path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(SensingError, match=re.escape("not a .npz archive")):
        read_scanset(text)
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(SensingError, match=re.escape("not a .npz archive")):
        read_scanset(single)
    with pytest.raises(SensingError, match="no such file"):
        read_scanset(tmp_path / "missing.npz")


def test_writing_a_view_without_data_is_refused(tmp_path: Path) -> None:
    empty = RangeScan(depth=np.full((2, 2), np.nan), T_world_sensor=np.eye(4))
    with pytest.raises(SensingError, match="view 0 has no valid pixel"):
        write_scanset(tmp_path / "x.npz", ScanSet((empty,)))
