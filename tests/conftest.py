"""Suite-wide pytest hooks and fixtures: the versions in the report's header, a valid scan file's
members, and plans built by hand from ``preshape.plan/2`` entries."""

from __future__ import annotations

import math
import platform
import zipfile
from collections.abc import Callable
from importlib.metadata import version
from typing import Any

import pytest
from hypothesis import settings

from preshape.hand import ROLES, hand_to_dict, load_hand
from preshape.planning import Plan, plan_from_dict
from preshape.sensing.objects import cuboid
from preshape.sensing.scanfile import write_scanset
from preshape.sensing.striper import scan_object

# The suite is deterministic: hypothesis draws the same examples on every run and machine,
# and keeps no database of past failures that would make one machine's run differ.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")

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


# ---- plans built by hand --------------------------------------------------------------

# Palm facing down from 200 mm: palm x = world x, palm y = −world y, palm z = −world z.
PALM_DOWN = [[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.2], [0, 0, 0, 1.0]]
# The same pose as position and quaternion (w, x, y, z): a half turn about world x.
PALM_DOWN_POSE = {"position": [0.0, 0.0, 0.2], "quaternion_wxyz": [0.0, 1.0, 0.0, 0.0]}

PlanMaker = Callable[..., Plan]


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
    """One grasp of a plan file: ``strategy`` ("Lateral-Proximal"), joints, features, closure;
    the thumb touches at (−35, 0, 100) mm with its tip."""
    preshape, trajectory = (part.lower() for part in strategy.split("-"))
    grasp = joints(math.pi / 2) if grasp is None else grasp
    digits = {
        role: {"projected": 0.8 * actual / 3**0.5, "actual": actual / 3**0.5} for role in ROLES
    }
    return {
        "strategy": strategy,
        "preshape": preshape,
        "trajectory": trajectory,
        "digit_features": dict(zip(ROLES, features, strict=True)),
        "wrist_pose": {**PALM_DOWN_POSE, "matrix": PALM_DOWN},
        "aperture_plane_z": plane_z,
        "joints": {
            "preshape": grasp,
            "expanded": joints(0.0) if expanded is None else expanded,
            "grasp": grasp,
        },
        "contacts": [
            {
                "digit": "thumb",
                "point": [-0.035, 0.0, 0.1],
                "normal": [-1.0, 0.0, 0.0],
                "feature": features[0],
                "link": 3,
                "inferred": False,
            }
        ],
        "closure": {"projected": 0.8 * actual, "actual": actual, "digits": digits},
        "leeway": {"clearance": 0.01, "wrist_error": [0.01, 0.01, 0.01], "travel": 0.2},
        "quality": {"min_friction": mu, "force_closure": True, "epsilon": 0.1, "friction": 0.5},
        "task_deviation": deviation,
        "trajectories": {trajectory: "chosen: actual closure 5.0 mm"},
        "score": 1.0,
        "object": None,
    }


def feature_entry(feature_id: int, **fields: Any) -> dict[str, Any]:
    """A plan file's feature ``feature_id``: a 1 cm² plane facing up at the origin, unless
    ``fields`` say otherwise."""
    entry = {
        "id": feature_id,
        "kind": "plane",
        "params": {"normal": [0.0, 0.0, 1.0], "point": [0.0, 0.0, 0.0], "offset": 0.0},
        "area": 1e-4,
        "centroid": [0.0, 0.0, 0.0],
        "normal": [0.0, 0.0, 1.0],
        "inferred": False,
    }
    return entry | fields


def plan_data(
    task: str,
    grasps: list[dict[str, Any]],
    failures: list[dict[str, Any]] | None = None,
    features: list[dict[str, Any]] | None = None,
    timings: dict[str, float] | None = None,
) -> dict[str, Any]:
    """A valid plan file's content: the grasps and failures given; the ``features`` given,
    and a :func:`feature_entry` for any other feature id they name."""
    features = list(features or [])
    named = {g["digit_features"][role] for g in grasps for role in ROLES}
    named |= {f[role] for f in failures or [] for role in ROLES}
    known = {f["id"] for f in features}
    features += [feature_entry(i) for i in sorted(named - known)]
    return {
        "schema": "preshape.plan/2",
        "input": {
            "kind": "scene",
            "source": "test",
            "T_world_object": None,
            "n_views": 1,
            "n_points": 100,
            "views": [],
            "tabletop": None,
        },
        "hand": hand_to_dict(load_hand("paper")),
        "task": task,
        "wrist_error": [0.01, 0.01, 0.01],
        "features": features,
        "timings": timings or {},
        "grasps": grasps,
        "failures": [{"object": None, **f} for f in failures or []],
        "objects": [],
    }


@pytest.fixture
def make_plan() -> PlanMaker:
    """``make_plan(task, grasps, failures=(), features=(), timings={})`` → the
    :class:`~preshape.planning.Plan` of those plan file entries (:func:`plan_data`)."""

    def make(*args: Any, **kwargs: Any) -> Plan:
        return plan_from_dict(plan_data(*args, **kwargs))

    return make


@pytest.fixture
def make_grasp() -> Callable[..., dict[str, Any]]:
    """:func:`grasp_entry` as a fixture."""
    return grasp_entry


@pytest.fixture
def make_joints() -> Callable[..., dict[str, Any]]:
    """:func:`joints` as a fixture."""
    return joints
