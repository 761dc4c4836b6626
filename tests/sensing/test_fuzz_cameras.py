"""Fuzzing the readers of camera, pose, range-grid, .conf and scene files: a valid file made
here, damaged by a seeded mutation, must be read or refused with the package's own error;
nothing else may escape."""

from __future__ import annotations

import json
import random
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from preshape.errors import PreshapeError
from preshape.sensing.camera import read_camera, read_pose
from preshape.sensing.readers import read_input

#: Cases per file kind.
CASES = 150
GARBAGE = (b"nan", b"1e400", b"-1", b"0", b"\xff\xfe", b"[", b"{", b"&a", b"*a", b"\x00", b"9" * 30)


def mutate(raw: bytes, rng: random.Random) -> bytes:
    """``raw`` damaged once: a byte changed, a cut, an insertion, a deletion or a repeat."""
    data = bytearray(raw)
    at = rng.randrange(max(len(data), 1))
    kind = rng.randrange(5)
    if kind == 0 and data:
        data[at] = rng.randrange(256)
    elif kind == 1:
        del data[at:]
    elif kind == 2:
        data[at:at] = rng.choice(GARBAGE)
    elif kind == 3:
        del data[at : at + rng.randint(1, 16)]
    else:
        data[at:at] = data[at : at + rng.randint(1, 64)] * rng.randint(1, 3)
    return bytes(data)


@pytest.mark.parametrize("kind", ["intr", "yaml", "tf", "ply", "binary.ply", "conf", "scene"])
def test_damaged_files_are_read_or_refused(
    camera_files: dict[str, Path],
    grid_ply: Callable[..., Path],
    kind: str,
) -> None:
    folder = camera_files["depth"].parent
    grid_ply("a.ply")
    (folder / "s.conf").write_text("camera 0 0 0 0 0 0 1\nbmesh a.ply 0.1 0 0 0 0 0.6 0.8\n")
    (folder / "scene.json").write_text(
        '{"views": [{"file": "depth.npy", "camera": "cam.intr", "pose": "cam.tf"},'
        ' {"file": "a.ply", "T_world_sensor": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}],'
        ' "up": [0, 1, 0]}'
    )
    path = {
        "intr": camera_files["intr"],
        "yaml": camera_files["yaml"],
        "tf": camera_files["tf"],
        "ply": folder / "a.ply",
        "binary.ply": grid_ply("b.ply", text=False),
        "conf": folder / "s.conf",
        "scene": folder / "scene.json",
    }[kind]
    read: Callable[[Path], object] = {
        "intr": read_camera,
        "yaml": read_camera,
        "tf": read_pose,
    }.get(kind, read_input)
    valid = path.read_bytes()
    read(path)
    rng = random.Random(kind)
    crashes = []
    for case in range(CASES):
        path.write_bytes(mutate(valid, rng))
        try:
            read(path)
        except PreshapeError:
            pass
        except Exception as error:
            crashes.append(f"case {case}: {type(error).__name__}: {str(error)[:160]}")
    assert not crashes, "\n".join(crashes)


FIELD_GARBAGE: tuple[object, ...] = (
    None, True, 0, -1, 10**400, 1e308, "", "a.ply", "../x", "\u0000", [], {}, [[]], [1, 2, 3],
    [[1, 0, 0, 0]] * 4, {"a": 1}, "depth.npy", "cam.intr", "mask.png", "s.conf",
)  # fmt: skip


def test_every_field_of_a_scene_with_any_value_is_read_or_refused(
    camera_files: dict[str, Path], grid_ply: Callable[..., Path]
) -> None:
    folder = camera_files["depth"].parent
    grid_ply("a.ply")
    (folder / "s.conf").write_text("bmesh a.ply 0 0 0 0 0 0 1\n")
    scene = {
        "views": [
            {"file": "depth.npy", "camera": "cam.intr", "pose": "cam.tf", "mask": "mask.png"},
            {"file": "a.ply", "T_world_sensor": np.eye(4).tolist()},
            {"file": "s.conf"},
        ],
        "up": [0, 1, 0],
    }  # fmt: skip
    places = [("up",)] + [("views", i, key) for i, v in enumerate(scene["views"]) for key in v]
    crashes = []
    for place in places:
        for value in FIELD_GARBAGE:
            case = json.loads(json.dumps(scene))
            target = case
            for step in place[:-1]:
                target = target[step]
            target[place[-1]] = value
            (folder / "scene.json").write_text(json.dumps(case))
            try:
                read_input(folder / "scene.json")
            except PreshapeError:
                pass
            except Exception as error:
                crashes.append(f"{place} = {value!r}: {type(error).__name__}: {error}"[:200])
    assert not crashes, "\n".join(crashes)
