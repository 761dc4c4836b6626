"""``preshape segment`` segments an input as ``preshape plan`` does: the same features."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import plyfile
import pytest

from preshape.cli.main import main
from preshape.planning import prepare
from preshape.sensing.fusion import fuse
from preshape.sensing.scenes import scan_scene


def test_a_cloud_is_segmented_as_plan_segments_it(tmp_path: Path) -> None:
    cloud = fuse(scan_scene("sphere"), min_height=1e-3)
    names = ("x", "y", "z", "nx", "ny", "nz")
    vertex = np.zeros(len(cloud.points), dtype=[(name, "f8") for name in names])
    for column, name in zip(np.hstack([cloud.points, cloud.normals]).T, names, strict=True):
        vertex[name] = column
    path = tmp_path / "cloud.ply"
    plyfile.PlyData([plyfile.PlyElement.describe(vertex, "vertex")]).write(str(path))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["segment", str(path), "--json"]) == 0
    printed = json.loads(out.getvalue())["features"]
    planned = prepare(path).features
    assert len(printed) == len(planned) >= 1
    for shown, feature in zip(printed, planned, strict=True):
        assert shown["kind"] == feature.kind
        assert shown["area"] == pytest.approx(feature.area, rel=1e-12)
