"""Objects as convex pieces with a mass, from meshes, manifests and scenes."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from preshape.errors import SimError
from preshape.sim import DEFAULT_DENSITY, convex_pieces, load_object, make_object
from preshape.sim.objects import read_manifest


def _box(size: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(
        extents=size, transform=trimesh.transformations.translation_matrix(centre)
    )


def test_a_convex_mesh_is_one_piece_with_the_default_density() -> None:
    obj = make_object(_box((0.1, 0.05, 0.04), (0, 0, 0.02)), name="box")
    assert len(obj.pieces) == 1
    assert obj.volume == pytest.approx(0.1 * 0.05 * 0.04)
    assert obj.mass == pytest.approx(DEFAULT_DENSITY * 0.1 * 0.05 * 0.04)


def test_a_multi_body_mesh_splits_into_its_bodies() -> None:
    mesh = trimesh.util.concatenate(
        [_box((0.02,) * 3, (0, 0, 0.01)), _box((0.03,) * 3, (0.1, 0, 0.015))]
    )
    pieces = convex_pieces(mesh)
    assert sorted(round(p.volume * 1e9) for p in pieces) == [8000, 27000]  # mm³


def test_a_concave_mesh_is_decomposed() -> None:
    # An L of two boxes (union): its hull would fill the notch, 25% more volume.
    ell = trimesh.boolean.union(
        [
            _box((0.06, 0.02, 0.02), (0.03, 0.01, 0.01)),
            _box((0.02, 0.06, 0.02), (0.01, 0.03, 0.01)),
        ],
        engine="manifold",
    )
    pieces = convex_pieces(ell)
    assert len(pieces) >= 2
    total = sum(p.volume for p in pieces)
    assert total == pytest.approx(ell.volume, rel=0.1)
    assert ell.convex_hull.volume > 1.2 * ell.volume


def test_the_pose_moves_the_pieces() -> None:
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.0]
    obj = make_object(_box((0.02,) * 3, (0, 0, 0.01)), name="box", T_world_object=T, mass=0.3)
    assert obj.pieces[0].bounds[0] == pytest.approx([0.49, -0.01, 0.0])
    assert obj.mass == 0.3


def test_the_manifest_gives_mass_and_collision_mesh(tmp_path: Path) -> None:
    (tmp_path / "thing").mkdir()
    _box((0.04, 0.04, 0.04), (0, 0, 0.02)).export(tmp_path / "thing" / "mesh.stl")
    collision = trimesh.util.concatenate(
        [
            _box((0.04, 0.019, 0.04), (0, -0.0105, 0.02)),
            _box((0.04, 0.019, 0.04), (0, 0.0105, 0.02)),
        ]
    )
    collision.export(tmp_path / "thing" / "collision.stl")
    manifest = {
        "objects": [{"mesh": "thing/mesh.stl", "collision": "thing/collision.stl", "mass_kg": 0.2}]
    }
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    obj = load_object(tmp_path / "thing" / "mesh.stl")
    assert obj.mass == 0.2
    assert len(obj.pieces) == 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{not json", "is not valid JSON"),
        ('{"objects": {"mesh": "mesh.stl"}}', "must be"),
        (
            '{"objects": [{"mesh": "mesh.stl"}, {"collision": "c.stl"}]}',
            r"must be .*: objects\[1\] is \{'collision': 'c\.stl'\}",
        ),
    ],
)
def test_a_broken_manifest_beside_the_mesh_is_refused(
    tmp_path: Path, text: str, message: str
) -> None:
    _box((0.04, 0.04, 0.04), (0, 0, 0.02)).export(tmp_path / "mesh.stl")
    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(SimError, match=f"manifest '{tmp_path / 'manifest.json'}' {message}"):
        load_object(tmp_path / "mesh.stl")


def test_scenes_rebuild_from_their_names() -> None:
    obj = load_object("small-cuboid")
    assert obj.volume == pytest.approx(0.03 * 0.026 * 0.03)
    assert obj.pieces[0].bounds[0, 2] == pytest.approx(0.0)


def test_bad_objects_are_refused(tmp_path: Path) -> None:
    with pytest.raises(SimError, match="no such file, and not a built-in scene"):
        load_object(tmp_path / "missing.stl")
    bad = tmp_path / "bad.stl"
    bad.write_text("not a mesh at all")
    with pytest.raises(SimError, match=r"bad\.stl"):
        load_object(bad)
    with pytest.raises(SimError, match="mass"):
        make_object(_box((0.02,) * 3, (0, 0, 0.01)), name="box", mass=-1.0)


def _manifest_beside_a_box(folder: Path, entry: dict[str, object]) -> Path:
    """``folder/thing/mesh.stl`` (a 40 mm cube) and ``folder/manifest.json`` listing it as
    ``entry`` (with ``mesh`` set); returns the mesh's path."""
    (folder / "thing").mkdir()
    _box((0.04, 0.04, 0.04), (0, 0, 0.02)).export(folder / "thing" / "mesh.stl")
    (folder / "manifest.json").write_text(
        json.dumps({"objects": [{"mesh": "thing/mesh.stl", **entry}]})
    )
    return folder / "thing" / "mesh.stl"


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (
            {"mass_kg": "heavy"},
            r"objects\[0\]\.mass_kg: expected a positive number or null, got 'heavy'",
        ),
        ({"mass_kg": [1]}, r"objects\[0\]\.mass_kg: expected a positive number or null, got \[1\]"),
        (
            {"mass_kg": 10**400},
            r"the integer at /objects/0/mass_kg is out of range",
        ),
        ({"mass_kg": -0.2}, r"objects\[0\]\.mass_kg: expected a positive number"),
        ({"mass_kg": True}, r"objects\[0\]\.mass_kg: expected a positive number"),
        ({"name": 3}, r"objects\[0\]\.name: expected a non-empty string, got 3"),
        (
            {"collision": "../outside.stl"},
            r"objects\[0\]\.collision: expected a path inside the manifest's folder",
        ),
        (
            {"collision": "ABSOLUTE"},
            r"objects\[0\]\.collision: expected a path inside the manifest's folder",
        ),
        (
            {"collision": ["c.stl"]},
            r"objects\[0\]\.collision: expected a path relative to the manifest",
        ),
    ],
    ids=[
        "mass-string",
        "mass-list",
        "mass-huge",
        "mass-negative",
        "mass-bool",
        "name",
        "up",
        "absolute",
        "path-list",
    ],
)
def test_a_malformed_manifest_entry_is_refused_by_its_field(
    tmp_path: Path, entry: dict[str, object], message: str
) -> None:
    folder = tmp_path / "objects"
    folder.mkdir()
    _box((0.04, 0.04, 0.04), (0, 0, 0.02)).export(tmp_path / "outside.stl")
    if entry.get("collision") == "ABSOLUTE":
        entry = {"collision": str(tmp_path / "outside.stl")}
    mesh = _manifest_beside_a_box(folder, entry)
    where = re.escape(f"manifest '{folder / 'manifest.json'}': ")
    with pytest.raises(SimError, match=where + message):
        read_manifest(folder)
    with pytest.raises(SimError, match=where + message):
        load_object(mesh)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b'{"objects": [{"mesh": "thing/mesh.stl", "note": "caf\xe9"}]}', "is not UTF-8 text"),
        (b'{"objects": [' + b"[" * 100_000 + b"]" * 100_000 + b"]}", "nested deeper than 64"),
        (
            b'{"objects": [{"mesh": "thing/mesh.stl", "faces": 1' + b"0" * 400 + b"}]}",
            "beyond ±2^63",
        ),
    ],
    ids=["latin-1", "deep", "huge-integer"],
)
def test_a_manifest_that_is_not_a_readable_document_is_refused(
    tmp_path: Path, content: bytes, message: str
) -> None:
    mesh = _manifest_beside_a_box(tmp_path, {})
    (tmp_path / "manifest.json").write_bytes(content)
    with pytest.raises(
        SimError, match=re.escape(f"manifest '{tmp_path / 'manifest.json'}'")
    ) as refused:
        load_object(mesh)
    assert message in str(refused.value)


@pytest.mark.parametrize(
    "mass", [10**400, "heavy", float("nan"), 0.0], ids=["huge", "string", "nan", "zero"]
)
def test_make_object_refuses_a_mass_that_is_not_a_positive_number(mass: object) -> None:
    with pytest.raises(SimError, match="object mass: expected a positive number of kilograms"):
        make_object(_box((0.02,) * 3, (0, 0, 0.01)), name="box", mass=mass)  # type: ignore[arg-type]


def test_a_mesh_listed_twice_is_refused(tmp_path: Path) -> None:
    mesh = _manifest_beside_a_box(tmp_path, {})
    entries = [{"mesh": "thing/mesh.stl", "mass_kg": 0.1}, {"mesh": "./thing/mesh.stl"}]
    (tmp_path / "manifest.json").write_text(json.dumps({"objects": entries}))
    with pytest.raises(SimError, match=r"objects\[1\]\.mesh: .* is objects\[0\]'s mesh too"):
        load_object(mesh)
