"""Suite-wide pytest hooks and fixtures."""

from __future__ import annotations

import platform
import zipfile
from importlib.metadata import version

import pytest

from preshape.sensing.objects import cuboid
from preshape.sensing.scanfile import write_scanset
from preshape.sensing.striper import scan_object

#: Packages whose versions decide what the suite and the linters find.
REPORTED = ("numpy", "scipy", "trimesh", "mujoco", "ruff", "mypy", "hypothesis")


def pytest_report_header() -> str:
    """The run's versions, first in every test report, so that a failure on another machine
    can be matched to what it ran with."""
    names = ", ".join(f"{name} {version(name)}" for name in REPORTED)
    return f"versions: python {platform.python_version()}, {names}"


@pytest.fixture(scope="module")
def scan_members(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """The ``.npy`` members of a valid two-view scan file of a small cuboid."""
    path = tmp_path_factory.mktemp("scan") / "scan.npz"
    write_scanset(path, scan_object(cuboid((0.03, 0.02, 0.02)), pixel=2e-3))
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}
