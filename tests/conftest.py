"""Suite-wide pytest hooks and fixtures: the versions in the report's header, a valid scan file's
members, and plan dictionaries in the ``preshape.plan/1`` layout built by hand."""

from __future__ import annotations

import math
import platform
import zipfile
from collections.abc import Callable
from importlib.metadata import version
from typing import Any

import pytest

from preshape.hand import hand_to_dict, load_hand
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


# ---- plan dictionaries built by hand ----------------------------------------------------

# Palm facing down from 200 mm: palm x = world x, palm y = −world y, palm z = −world z.
PALM_DOWN = [[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.2], [0, 0, 0, 1.0]]

PlanMaker = Callable[..., dict[str, Any]]


def joints(alpha: float, beta: float = 0.0, abduction: float = 0.0) -> dict[str, Any]:
    """The same α, β (γ = 2β/3) on every digit of the paper hand."""
    q = [alpha, beta, 2.0 / 3.0 * beta]
    return {"thumb": q, "finger1": q, "finger2": q, "abduction": abduction}


def grasp_entry(
    strategy: str = "Lateral-Proximal",
    *,
    expanded: dict[str, Any] | None = None,
    grasp: dict[str, Any] | None = None,
    features: tuple[int, int, int] = (0, 1, 1),
    actual: float = 0.005,
    mu: float | None = 0.25,
    deviation: float = math.radians(3.0),
    plane_z: float = 0.1,
) -> dict[str, Any]:
    """One grasp of a plan: ``strategy`` ("Lateral-Proximal"), joints, features, closure."""
    preshape, trajectory = (part.lower() for part in strategy.split("-"))
    grasp = joints(math.pi / 2) if grasp is None else grasp
    return {
        "strategy": strategy,
        "preshape": preshape,
        "trajectory": trajectory,
        "digit_features": dict(zip(("thumb", "finger1", "finger2"), features, strict=True)),
        "wrist_pose": {"matrix": PALM_DOWN},
        "aperture_plane_z": plane_z,
        "joints": {
            "preshape": grasp,
            "expanded": joints(0.0) if expanded is None else expanded,
            "grasp": grasp,
        },
        "contacts": [{"digit": "thumb", "point": [-0.035, 0.0, 0.1], "normal": [-1, 0, 0]}],
        "closure": {"projected": 0.8 * actual, "actual": actual},
        "quality": {"min_friction": mu},
        "task_deviation": deviation,
        "trajectories": {trajectory: "chosen: actual closure 5.0 mm"},
    }


@pytest.fixture
def make_plan() -> PlanMaker:
    """``make_plan(task, grasps, failures=(), features=())`` → a plan dictionary."""

    def make(
        task: str,
        grasps: list[dict[str, Any]],
        failures: list[dict[str, Any]] | None = None,
        features: list[dict[str, Any]] | None = None,
    ) -> dict[str, Any]:
        return {
            "schema": "preshape.plan/1",
            "task": task,
            "hand": hand_to_dict(load_hand("paper")),
            "features": features or [],
            "grasps": grasps,
            "failures": failures or [],
        }

    return make


@pytest.fixture
def make_grasp() -> Callable[..., dict[str, Any]]:
    """:func:`grasp_entry` as a fixture."""
    return grasp_entry


@pytest.fixture
def make_joints() -> Callable[..., dict[str, Any]]:
    """:func:`joints` as a fixture."""
    return joints
