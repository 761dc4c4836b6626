"""``preshape scan``: a mesh file in, a readable scan file and a summary out; mistakes exit 2."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from preshape.cli.main import main
from preshape.sensing.objects import cuboid
from preshape.sensing.scanfile import read_scanset


@pytest.fixture
def box_file(tmp_path: Path) -> Path:
    path = tmp_path / "box.stl"
    cuboid((0.06, 0.04, 0.03)).mesh.export(path)
    return path


def test_scan_writes_views_and_prints_summary(
    box_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scan.npz"
    code = main(["scan", str(box_file), "--out", str(out), "--views", "3", "--noise", "1",
                 "--levels", "64", "--pixel", "0.002", "--seed", "4"])  # fmt: skip
    assert code == 0
    scans = read_scanset(out)
    assert len(scans.views) == 3
    assert all(v.pixel_size == 0.002 for v in scans.views)
    step = scans.views[0].depth_step
    level = (scans.views[0].depth - scans.views[0].depth_min) / step
    assert np.nanmax(level) <= 63
    printed = capsys.readouterr().out
    assert "3 views" in printed
    assert f"{int(scans.views[2].valid.sum()):>8}" in printed
    assert f"{step * 1e3:7.3f}" in printed
    assert f"wrote {out}" in printed


def test_scan_reports_the_resting_pose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mesh = cuboid((0.06, 0.04, 0.02)).mesh
    mesh.apply_transform(trimesh.transformations.euler_matrix(0.3, 0.2, 0.1))
    mesh.apply_translation((0.0, 0.0, 0.05))
    mesh.export(tmp_path / "tilted.stl")
    assert main(["scan", str(tmp_path / "tilted.stl"), "--out", str(tmp_path / "t.npz")]) == 0
    assert "most stable resting pose" in capsys.readouterr().out
    assert not np.allclose(read_scanset(tmp_path / "t.npz").T_world_object, np.eye(4))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--levels", "1"], "levels must be at least 2"),
        (["--views", "0"], "number of views must be at least 1"),
        (["--pixel", "1e-7"], "the pixel size and the mesh in metres"),
    ],
)
def test_bad_options_exit_two_with_one_line(
    box_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str],
    message: str,
) -> None:  # fmt: skip
    code = main(["scan", str(box_file), "--out", str(tmp_path / "s.npz"), *extra])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1


def test_missing_mesh_exits_two(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", str(tmp_path / "none.stl"), "--out", str(tmp_path / "s.npz")]) == 2
    assert "no such file" in capsys.readouterr().err
