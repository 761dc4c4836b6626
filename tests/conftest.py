"""Suite-wide pytest hooks."""

from __future__ import annotations

import platform
from importlib.metadata import version

#: Packages whose versions decide what the suite and the linters find.
REPORTED = ("numpy", "scipy", "trimesh", "mujoco", "ruff", "mypy", "hypothesis")


def pytest_report_header() -> str:
    """The run's versions, first in every test report, so that a failure on another machine
    can be matched to what it ran with."""
    names = ", ".join(f"{name} {version(name)}" for name in REPORTED)
    return f"versions: python {platform.python_version()}, {names}"
