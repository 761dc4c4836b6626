"""Fuzzing the document readers: hand files, plan files, object manifests, quality contacts.

Each reader gets hundreds of malformed documents, made from a valid one by seeded mutations:
of the parsed document (deletions, type swaps, huge integers, NaN and infinity literals,
deep nesting, odd strings, out-of-range and negative numbers, escaping paths) and of its bytes
(bit flips, truncations, insertions, other encodings). Every case must load or raise the
reader's own error class; nothing else may escape (warnings are errors in this suite, so a
numpy overflow warning escapes too). Classes of garbage that must never load are checked to be
refused. Every generator is a ``random.Random`` with a fixed seed, so a failure repeats.
"""

from __future__ import annotations

import json
import math
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import trimesh

from preshape import plan
from preshape.cli.quality import read_contacts
from preshape.errors import HandError, PlanningError, PreshapeError, QualityError, SimError
from preshape.files import shown
from preshape.hand import hand_from_dict, hand_to_dict, load_hand
from preshape.planning import plan_from_dict, plan_to_dict, read_plan, validate_plan
from preshape.sim.objects import load_object, read_manifest

CASES = 400  # per reader and form (each reader is fuzzed through files and, where public, dicts)


# ---- documents as trees, and their text -------------------------------------------------


@dataclass(frozen=True)
class Raw:
    """Text put into a serialised document as it is: literals no Python value writes."""

    text: str


def _deep(levels: int) -> Raw:
    return Raw("[" * levels + "]" * levels)


# Values that replace a part of a document, whatever it was.
ODD_VALUES: tuple[Any, ...] = (
    None,
    True,
    False,
    0,
    -1,
    2**63 - 1,
    2**63,
    -(2**63) - 1,
    10**400,
    1e308,
    -1e308,
    5e-324,
    -0.0,
    100.0,
    "",
    " ",
    "x",
    "\ud800",
    "a\x00b",
    "é" * 3,
    "z" * 5000,
    [],
    {},
    [1, 2, 3],
    [[[[]]]],
    {"a": 1},
    Raw("NaN"),
    Raw("Infinity"),
    Raw("-Infinity"),
    Raw("1e400"),
    Raw("-1e400"),
    Raw("1" + "0" * 5000),
    _deep(65),
    _deep(1000),
    _deep(100_000),
)


def _literal(value: float) -> str:
    """JSON's spelling (an extension a reader must refuse) of a NaN or infinite ``value``."""
    return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")


def to_json(value: Any) -> str:
    """``value`` as JSON text, with :class:`Raw` parts and NaN / infinity written as JSON's
    extensions (NaN, Infinity) that a reader must refuse."""
    if isinstance(value, Raw):
        return value.text
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{json.dumps(str(k))}: {to_json(v)}" for k, v in value.items()) + "}"
        )
    if isinstance(value, list):
        return "[" + ", ".join(to_json(v) for v in value) + "]"
    if isinstance(value, float) and not math.isfinite(value):
        return _literal(value)
    return json.dumps(value)


_TOML_RAW = {"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}


def _toml_value(value: Any) -> str:
    if isinstance(value, Raw):
        return _TOML_RAW.get(value.text, value.text)
    if isinstance(value, dict):
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in value.items())
            + "}"
        )
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return _TOML_RAW[_literal(value)]
    if value is None:
        return "null"  # TOML has no null: not a document
    return json.dumps(value)  # strings (JSON's escapes are TOML's), numbers


def to_toml(value: Any) -> str:
    """``value`` (a table, else not TOML) as TOML text: one ``key = inline value`` line per key."""
    if not isinstance(value, dict):
        return f"value = {_toml_value(value)}"
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in value.items())


# ---- mutations ------------------------------------------------------------------------------


def _python(value: Any) -> Any:
    """An odd value as a dict given to a validator holds it: a :class:`Raw` literal as the
    number, or the nesting, it spells (at most 5000 levels: past the recursion limit of
    anything that would recurse into it, such as ``repr``, at a fraction of the cost)."""
    if not isinstance(value, Raw):
        return value
    if value.text.startswith("["):
        nested: list[Any] = []
        for _ in range(min(value.text.count("["), 5000) - 1):
            nested = [nested]
        return nested
    return float(value.text.replace("Infinity", "inf")) if len(value.text) < 10 else 10**5000


def _fresh(value: Any, *, parsed: bool) -> Any:
    """An odd value to put into a tree: a copy of its own, so that later mutations change
    that tree only, and parsed (see :func:`_python`) for validators that take dicts."""
    if isinstance(value, Raw):
        return _python(value) if parsed else value
    return json.loads(json.dumps(value)) if isinstance(value, list | dict) else value


Path_ = tuple[Any, ...]


def _paths(tree: Any, at: Path_ = ()) -> Iterator[Path_]:
    """Every part of ``tree`` down to 12 levels (no document is deeper; a deep value put
    into it is a leaf)."""
    yield at
    if len(at) >= 12:
        return
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from _paths(value, (*at, key))
    elif isinstance(tree, list):
        for index, value in enumerate(tree):
            yield from _paths(value, (*at, index))


def _get(tree: Any, at: Path_) -> Any:
    for key in at:
        tree = tree[key]
    return tree


def _swap(value: Any, rng: random.Random, odd: Callable[[], Any]) -> Any:
    """``value`` of another type, or a number nudged out of whatever range it had."""
    if isinstance(value, bool):
        return int(value)
    huge = isinstance(value, int) and abs(value) >= 2**63
    if huge or (isinstance(value, float) and not math.isfinite(value)):
        return odd()
    if isinstance(value, int | float):
        return rng.choice(
            [
                str(value),
                [value],
                -value - 1,
                value * 1e6,
                value + rng.choice([-100.0, -1.0, -0.1, 0.1, 1.0, 100.0]),
                int(value) if isinstance(value, float) else float(value),
            ]
        )
    if isinstance(value, str):
        return rng.choice([[value], {value: value}, len(value), value + "/../..", value * 3])
    if isinstance(value, list):
        return rng.choice(
            [
                dict(enumerate(value)),
                value[:-1],
                [*value, value[-1] if value else 0],
                value[::-1],
                [value],
            ]
        )
    if isinstance(value, dict):
        return rng.choice([list(value.values()), list(value), {**value, "unknown": 1}, {}])
    return odd()


def mutate(
    tree: Any, rng: random.Random, *, pool: tuple[Any, ...] = ODD_VALUES, parsed: bool = False
) -> Any:
    """A copy of the JSON-like ``tree`` with one to three random parts deleted, swapped or
    replaced by one of ``pool`` (``parsed``: as a validator of dicts is given it)."""

    def odd() -> Any:
        return _fresh(rng.choice(pool), parsed=parsed)

    tree = json.loads(json.dumps(tree))
    for _ in range(rng.randint(1, 3)):
        paths = list(_paths(tree))
        at = rng.choice(paths)
        kind = rng.random()
        if not at:
            tree = odd() if kind < 0.2 else tree
            continue
        parent, key = _get(tree, at[:-1]), at[-1]
        if kind < 0.2:
            del parent[key]
        elif kind < 0.5:
            parent[key] = _swap(parent[key], rng, odd)
        else:
            parent[key] = odd()
    return tree


def flip_bytes(data: bytes, rng: random.Random) -> bytes:
    """``data`` damaged at the byte level: flips, truncation, insertion, deletion, another
    encoding, or noise."""
    kind = rng.randrange(8)
    if kind == 0 and data:
        out = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
        return bytes(out)
    if kind == 1:
        return data[: rng.randrange(len(data) + 1)]
    if kind == 2:
        at = rng.randrange(len(data) + 1)
        junk = rng.choice([b"\xff", b"\xc3\x28", b"\xe2\x82", b"\x00", b"\xed\xa0\x80", b'"', b"{"])
        return data[:at] + junk * rng.randint(1, 4) + data[at:]
    if kind == 3 and data:
        start = rng.randrange(len(data))
        return data[:start] + data[start + rng.randint(1, 64) :]
    if kind == 4:
        return data.decode("utf-8").encode(
            rng.choice(["utf-16", "utf-16-le", "utf-32", "utf-8-sig"])
        )
    if kind == 5:
        # Text with accents written as latin-1, the encoding a careless editor saves in.
        return data.decode("utf-8").replace('"', '"é', 1).encode("latin-1", errors="replace")
    if kind == 6:
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 200)))
    at = rng.randrange(len(data) + 1)
    return data[:at] + data[rng.randrange(len(data) + 1) :]


def replaced(tree: Any, at: Path_, value: Any) -> Any:
    """A copy of ``tree`` with its part at ``at`` (not the root) set to ``value``."""
    tree = json.loads(json.dumps(tree))
    _get(tree, at[:-1])[at[-1]] = value
    return tree


def planted(
    tree: Any, rng: random.Random, values: tuple[Any, ...], *, count: int
) -> Iterator[tuple[str, Any]]:
    """Copies of ``tree`` with each of ``values`` put at ``count`` random places."""
    places = [at for at in _paths(tree) if at]
    for value in values:
        for at in rng.sample(places, count):
            yield f"{at} = {shown(value)}", replaced(tree, at, value)


def documents(
    tree: Any, rng: random.Random, *, write: Callable[[Any], str] = to_json, pool: Any = ODD_VALUES
) -> Iterator[tuple[str, bytes]]:
    """:data:`CASES` mutations of ``tree`` written out, every fourth damaged byte by byte."""
    for i in range(CASES):
        text = write(mutate(tree, rng, pool=pool)).encode()
        yield f"document {i}", flip_bytes(text, rng) if i % 4 == 3 else text


def trees(tree: Any, rng: random.Random) -> Iterator[tuple[str, Any]]:
    """:data:`CASES` mutations of ``tree`` as parsed values, for validators of dicts."""
    for i in range(CASES):
        yield f"tree {i}", mutate(tree, rng, parsed=True)


Read = Callable[[Any], object]


def file_reader(path: Path, load: Callable[[Path], object]) -> Read:
    """``load`` of ``path`` holding the bytes it is given."""

    def read(content: bytes) -> object:
        path.write_bytes(content)
        return load(path)

    return read


def run_cases(
    cases: Iterator[tuple[str, Any]], error: type[PreshapeError], *reads: Read
) -> dict[str, int]:
    """Give every case to every read; each must return or raise ``error``. Returns how many
    ``loaded`` and were ``refused``; fails listing the cases where anything else escaped."""
    counts = {"loaded": 0, "refused": 0}
    escaped = []
    for label, case in cases:
        for read in reads:
            try:
                read(case)
            except error:
                counts["refused"] += 1
            except Exception as failure:  # the finding: anything but the reader's own error
                escaped.append(f"{label}: {type(failure).__name__}: {str(failure)[:200]}")
            else:
                counts["loaded"] += 1
    assert not escaped, f"{len(escaped)} cases escaped:\n" + "\n".join(escaped[:20])
    return counts


def refused(read: Read, case: Any, error: type[PreshapeError], label: str) -> str:
    """The message of the ``error`` that ``read`` of ``case`` must raise (anything else
    propagates)."""
    try:
        read(case)
    except error as raised:
        return str(raised)
    pytest.fail(f"{label}: loaded, but must be refused with {error.__name__}")


#: Values no document may hold anywhere.
NEVER = (10**400, Raw("NaN"), Raw("Infinity"), Raw("-Infinity"), _deep(65), _deep(100_000))


# ---- hand files -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper() -> dict[str, Any]:
    data: dict[str, Any] = hand_to_dict(load_hand("paper"))
    return data


FORMATS = pytest.mark.parametrize(("suffix", "write"), [(".json", to_json), (".toml", to_toml)])


@FORMATS
def test_hand_files(
    tmp_path: Path, paper: dict[str, Any], suffix: str, write: Callable[[Any], str]
) -> None:
    read = file_reader(tmp_path / f"hand{suffix}", load_hand)
    assert read(write(paper).encode()) == load_hand("paper")
    counts = run_cases(documents(paper, random.Random(len(suffix)), write=write), HandError, read)
    assert counts["refused"] > CASES // 2


@FORMATS
def test_hand_file_garbage_is_refused(
    tmp_path: Path, paper: dict[str, Any], suffix: str, write: Callable[[Any], str]
) -> None:
    read = file_reader(tmp_path / f"hand{suffix}", load_hand)
    for label, tree in planted(paper, random.Random(10 + len(suffix)), NEVER, count=10):
        refused(read, write(tree).encode(), HandError, label)
    # JSON and TOML escape the "ä" as \u00e4; a careless editor saves it as one latin-1 byte.
    text = write(paper | {"description": "Hände"}).encode()
    for encoded in (text.replace(b"\\u00e4", b"\xe4"), text.decode().encode("utf-16")):
        assert "not UTF-8 text" in refused(read, encoded, HandError, "encoding")


def test_hand_dicts(paper: dict[str, Any]) -> None:
    run_cases(trees(paper, random.Random(20)), HandError, hand_from_dict)


# ---- plan files ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cuboid_plan() -> dict[str, Any]:
    """The plan file content of the built-in cuboid scene, LATERAL, read back from JSON, with
    a failed set."""
    data: dict[str, Any] = json.loads(json.dumps(plan_to_dict(plan("cuboid", task="lateral"))))
    data["failures"] = [
        {"thumb": 0, "finger1": 1, "finger2": 1, "reason": "for the fuzz", "object": None}
    ]
    return validate_plan(data)


def test_plan_files(tmp_path: Path, cuboid_plan: dict[str, Any]) -> None:
    read = file_reader(tmp_path / "plan.json", lambda path: plan_to_dict(read_plan(path)))
    assert read(to_json(cuboid_plan).encode()) == cuboid_plan
    counts = run_cases(documents(cuboid_plan, random.Random(30)), PlanningError, read)
    assert counts["refused"] > CASES // 2


def test_plan_dicts(cuboid_plan: dict[str, Any]) -> None:
    run_cases(trees(cuboid_plan, random.Random(40)), PlanningError, validate_plan, plan_from_dict)


# Fields of a plan that cannot be negative, as paths with "*" for every index or key.
NON_NEGATIVE = (
    ("wrist_error", "*"),
    ("timings", "*"),
    ("features", "*", "area"),
    ("input", "n_points"),
    ("grasps", "*", "closure", "actual"),
    ("grasps", "*", "closure", "digits", "*", "actual"),
    ("grasps", "*", "leeway", "clearance"),
    ("grasps", "*", "leeway", "travel"),
    ("grasps", "*", "leeway", "wrist_error", "*"),
    ("grasps", "*", "quality", "epsilon"),
    ("grasps", "*", "quality", "min_friction"),
    ("grasps", "*", "quality", "friction"),
    ("grasps", "*", "task_deviation"),
)


def _expand(tree: Any, pattern: tuple[Any, ...], at: Path_ = ()) -> Iterator[Path_]:
    if not pattern:
        yield at
        return
    head, rest = pattern[0], pattern[1:]
    keys = (range(len(tree)) if isinstance(tree, list) else list(tree)) if head == "*" else [head]
    for key in keys:
        yield from _expand(tree[key], rest, (*at, key))


def _plan_garbage(data: dict[str, Any], rng: random.Random) -> Iterator[tuple[Path_, Any, str]]:
    """(where, what, message fragment) of garbage a plan must refuse: joints of the wrong
    count, outside the hand's limits or off its coupling, abductions outside their limits,
    unknown feature ids, negative quantities, numbers the checks' arithmetic overflows on."""
    hand = load_hand("paper")
    unknown = "the id of one of plan.features"
    missing = max(f["id"] for f in data["features"]) + rng.randint(1, 1000)
    for g, grasp in enumerate(data["grasps"]):
        for state, joints in grasp["joints"].items():
            for role in ("thumb", "finger1", "finger2"):
                at = ("grasps", g, "joints", state, role)
                yield at, [*joints[role], 0.0], "joint values"
                yield at, joints[role][:-1], "joint values"
                for i, joint in enumerate(hand.joints):
                    beyond = rng.choice([joint.upper + 1e-4, joint.lower - 1e-4, 100.0, -100.0])
                    yield (*at, i), beyond, "joint's limits"
                distal = min(joints[role][2] + 0.01, hand.joints[2].upper)
                if abs(distal - joints[role][2]) > 1e-5:
                    yield (*at, 2), distal, "joint's coupling"
            low, high = hand.abduction.lower, hand.abduction.upper
            for value in (high + 1e-4, low - 1e-4, 100.0):
                yield ("grasps", g, "joints", state, "abduction"), value, "abduction limits"
        for role in ("thumb", "finger1", "finger2"):
            yield ("grasps", g, "digit_features", role), missing, unknown
        for c in range(len(grasp["contacts"])):
            yield ("grasps", g, "contacts", c, "feature"), -missing, unknown
    yield ("failures", 0, "finger2"), missing, unknown
    # Finite, but the checks' arithmetic overflows on them (a warning: an error in this suite).
    pose = ("grasps", 0, "wrist_pose")
    yield (*pose, "matrix", 0, 0), 1e308, "a rigid transform"
    yield (*pose, "quaternion_wxyz", 1), -1e308, "a unit quaternion"
    yield (*pose, "position", 2), 1e308, "a coordinate within ±1000 m"
    yield (*pose, "position", 2), 0.25, "disagree with matrix"
    yield ("input", "T_world_object"), [[1e308] * 4] * 4, "a rigid transform"
    # Consistent in type but not in meaning.
    mirror = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
    yield ("input", "T_world_object"), mirror, "not a mirror"
    yield ("grasps", 0, "aperture_plane_z"), 1e6, "a coordinate within ±1000 m"
    yield ("input", "n_views"), 0, "at least 1 view for a scene input"
    yield ("features", 0, "kind"), "blob", "one of plane, sphere, cylinder, quadric"
    yield ("features", 0, "normal"), [0.0, 0.0, 0.0], "a unit vector"
    yield ("grasps", 0, "contacts", 0, "normal"), [0.0, 0.0, 2.0], "a unit vector"
    first = data["features"][0]
    key = next(k for k, v in first["params"].items() if isinstance(v, list))
    yield ("features", 0, "params", key), first["params"][key][:-1], "for a"
    yield ("grasps", 0, "strategy"), "Hook-Proximal", "(its preshape and trajectory)"
    contacts = data["grasps"][0]["contacts"]
    yield ("grasps", 0, "contacts"), [*contacts, contacts[0]], "one contact per digit and link"
    for pattern in NON_NEGATIVE:
        for at in _expand(data, pattern):
            value = -1 if at == ("input", "n_points") else -rng.uniform(1e-6, 10.0)
            yield at, value, ">= 0"


def test_plan_garbage_is_refused(tmp_path: Path, cuboid_plan: dict[str, Any]) -> None:
    rng = random.Random(50)
    read = file_reader(tmp_path / "plan.json", read_plan)
    garbage = list(_plan_garbage(cuboid_plan, rng))
    assert len(garbage) >= 300
    for count, (at, value, message) in enumerate(garbage):
        tree = replaced(cuboid_plan, at, value)
        assert message in refused(validate_plan, tree, PlanningError, str(at))
        if count % 10 == 0:  # and through the file, now and then
            assert message in refused(read, to_json(tree).encode(), PlanningError, str(at))
    for label, tree in planted(cuboid_plan, rng, NEVER, count=10):
        refused(read, to_json(tree).encode(), PlanningError, label)


# ---- object manifests -------------------------------------------------------------------------


@dataclass(frozen=True)
class Objects:
    """A folder with ``manifest.json``, ``thing/mesh.stl`` and ``thing/collision.stl``, a mesh
    outside it (``outside``) and a symbolic link inside it to that mesh (``link.stl``)."""

    folder: Path
    mesh: Path
    outside: Path
    manifest: dict[str, Any]

    @property
    def escapes(self) -> tuple[str, ...]:
        """Paths out of the folder."""
        return (
            "../outside.stl",
            "thing/../../outside.stl",
            str(self.outside),
            "link.stl",
            "/etc/passwd",
            "thing/" + "../" * 40 + "outside.stl",
        )

    @property
    def reads(self) -> tuple[Read, Read]:
        """The manifest holding the bytes given, read by ``read_manifest`` and by
        ``load_object`` of the mesh it lists."""
        manifest = self.folder / "manifest.json"
        return (
            file_reader(manifest, lambda path: read_manifest(path.parent)),
            file_reader(manifest, lambda _: load_object(self.mesh)),
        )


@pytest.fixture(scope="module")
def objects(tmp_path_factory: pytest.TempPathFactory) -> Objects:
    root = tmp_path_factory.mktemp("objects")
    folder = root / "objects"
    (folder / "thing").mkdir(parents=True)
    box = trimesh.creation.box((0.03, 0.03, 0.03))
    box.export(folder / "thing" / "mesh.stl")
    box.export(folder / "thing" / "collision.stl")
    box.export(root / "outside.stl")
    (folder / "link.stl").symlink_to(root / "outside.stl")
    manifest = {
        "source": "fuzz",
        "objects": [
            {
                "name": "thing",
                "mesh": "thing/mesh.stl",
                "collision": "thing/collision.stl",
                "mass_kg": 0.2,
                "extents_m": [0.03, 0.03, 0.03],
                "watertight": True,
            },
            {"mesh": "thing/collision.stl"},
        ],
    }
    return Objects(folder, folder / "thing" / "mesh.stl", root / "outside.stl", manifest)


def test_manifests(objects: Objects) -> None:
    text = to_json(objects.manifest).encode()
    entries, obj = (read(text) for read in objects.reads)
    assert [entry.name for entry in entries] == ["thing", "thing"]  # type: ignore[attr-defined]
    assert obj.mass == 0.2  # type: ignore[attr-defined]
    pool = (*ODD_VALUES, *objects.escapes)
    cases = documents(objects.manifest, random.Random(60), pool=pool)
    counts = run_cases(cases, SimError, *objects.reads)
    assert counts["refused"] > CASES


def test_manifest_garbage_is_refused(objects: Objects) -> None:
    garbage = [("mesh", path) for path in objects.escapes]
    garbage += [("collision", path) for path in objects.escapes]
    garbage += [("mass_kg", v) for v in ("heavy", [1], 10**400, -1, 0, True, Raw("NaN"), {})]
    garbage += [("name", v) for v in (3, [], {}, "", True)]
    for key, value in garbage:
        for index in (0, 1):
            text = to_json(replaced(objects.manifest, ("objects", index, key), value)).encode()
            for read in objects.reads:
                refused(read, text, SimError, f"objects[{index}].{key} = {shown(value)}")
    for label, tree in planted(objects.manifest, random.Random(70), NEVER, count=5):
        for read in objects.reads:
            refused(read, to_json(tree).encode(), SimError, label)


# ---- quality contacts ---------------------------------------------------------------------------

TRIPOD = {
    "contacts": [
        {"point": [0.04, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
        {"point": [-0.02, 0.035, 0.0], "normal": [-0.5, 0.866, 0.0]},
        {"point": [-0.02, -0.035, 0.0], "normal": [-0.5, -0.866, 0.0]},
    ]
}


def test_quality_contacts(tmp_path: Path) -> None:
    read = file_reader(tmp_path / "contacts.json", read_contacts)
    points, _ = read(to_json(TRIPOD).encode())  # type: ignore[misc]
    assert points.shape == (3, 3)
    counts = run_cases(documents(TRIPOD, random.Random(80)), QualityError, read)
    assert counts["refused"] > CASES // 2


def test_quality_contacts_garbage_is_refused(tmp_path: Path) -> None:
    read = file_reader(tmp_path / "contacts.json", read_contacts)
    for value in (*NEVER, "1", None, True, [1.0]):
        for c in range(3):
            for key in ("point", "normal"):
                text = to_json(replaced(TRIPOD, ("contacts", c, key, c), value)).encode()
                refused(read, text, QualityError, f"contacts[{c}].{key}[{c}] = {shown(value)}")
    for label, tree in planted(TRIPOD, random.Random(90), NEVER, count=5):
        refused(read, to_json(tree).encode(), QualityError, label)
    text = to_json(TRIPOD).encode()
    for encoded in (text.decode().encode("utf-16"), b'{"contacts": [], "note": "caf\xe9"}'):
        assert "not UTF-8 text" in refused(read, encoded, QualityError, "encoding")


def test_a_huge_but_finite_normal_is_a_direction(tmp_path: Path) -> None:
    read = file_reader(tmp_path / "contacts.json", read_contacts)
    tree = replaced(TRIPOD, ("contacts", 0, "normal"), [1e200, 0.0, 0.0])
    _, normals = read(to_json(tree).encode())  # type: ignore[misc]
    assert normals[0].tolist() == [1.0, 0.0, 0.0]
