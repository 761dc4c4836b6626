#!/usr/bin/env python3
"""Black-box fuzzer for the readers of ``preshape``.

Every family builds malformed inputs from a valid one and calls the public reader on them. A
crash is an exception escaping the call that is not a ``preshape.errors.PreshapeError``, a
case that runs longer than ``CASE_SECONDS`` or a memory blow-up (a "huge declared size" case
runs in a forked child limited to 1 GiB of address space). CLI cases crash when the exit status
is neither 0 nor 2 or stderr holds a traceback.

    python3 fuzz/fuzz_readers.py [--seed S] [--cases N] [--only FAMILY[:CASE]] [--keep DIR]

Cases are deterministic for a seed: case ``FAMILY:I`` is built from ``random.Random`` seeded
with ``(S, FAMILY, I)`` alone, so ``--only FAMILY:I`` rebuilds exactly that case.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import pickle
import random
import re
import resource
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import warnings
import zipfile
import zlib
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # before numpy: one thread, and forks stay cheap
warnings.simplefilter("ignore")

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from preshape.errors import PreshapeError  # noqa: E402

CASE_SECONDS = 10.0
CLI_SECONDS = 60.0
CHILD_MEMORY = 1 << 30
FAMILIES = ("scan", "depth", "cloud", "mesh", "hand", "plan", "manifest", "quality", "cli")
CLI_RUNS = 60


# ---------------------------------------------------------------------------------------------
# Cases and their outcomes


class GarbageError(Exception):
    """Raised by a follow-on check of this fuzzer when an accepted input gave nonsense."""


class CaseTimeout(BaseException):
    """Raised by the alarm inside a case; a BaseException so that ``except Exception`` in the
    code under test does not swallow it."""


@dataclass
class Case:
    """One generated input: the reader calls to make on it and what follows an acceptance."""

    family: str
    index: int
    label: str
    calls: list[tuple[str, Callable[[], Any]]]
    after: list[tuple[str, Callable[[Any], Any]]] = field(default_factory=list)
    risky: bool = False
    garbage: str | None = None
    files: list[Path] = field(default_factory=list)
    garbage_calls: frozenset[str] | None = None  # whose acceptance is garbage (None: any)

    @property
    def ident(self) -> str:
        return f"{self.family}:{self.index}"


@dataclass
class CallResult:
    name: str
    status: str  # accepted, refused, crash, hang
    etype: str = ""
    message: str = ""
    where: str = ""
    detail: str = ""


@dataclass
class Outcome:
    ident: str
    label: str
    status: str  # accepted, refused, crash, hang
    results: list[CallResult]
    garbage: str | None = None
    accepted_by: list[str] = field(default_factory=list)


def _alarm(_signum: int, _frame: Any) -> None:
    raise CaseTimeout


def _where(tb: Any) -> str:
    """The innermost frame in preshape and the innermost frame overall."""
    frames = traceback.extract_tb(tb)
    ours = [f for f in frames if "/preshape/" in f.filename and "/fuzz/" not in f.filename]
    parts = []
    if ours:
        f = ours[-1]
        parts.append(f"{f.filename.split('/preshape/')[-1]}:{f.lineno} {f.name}")
    if frames and (not ours or frames[-1] is not ours[-1]):
        f = frames[-1]
        tail = "/".join(Path(f.filename).parts[-2:])
        parts.append(f"{tail}:{f.lineno} {f.name}")
    return " <- ".join(reversed(parts)) if len(parts) == 2 else (parts[0] if parts else "?")


def _timed(name: str, fn: Callable[[], Any]) -> tuple[CallResult, Any]:
    """Run ``fn`` under the per-case alarm and classify what happened."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
    try:
        value = fn()
    except CaseTimeout:
        signal.setitimer(signal.ITIMER_REAL, 0)
        return CallResult(name, "hang", "Timeout", f"over {CASE_SECONDS:g} s"), None
    except PreshapeError as error:
        signal.setitimer(signal.ITIMER_REAL, 0)
        return CallResult(name, "refused", type(error).__name__, str(error)[:300]), None
    except GarbageError as error:
        signal.setitimer(signal.ITIMER_REAL, 0)
        return CallResult(name, "garbage", "GarbageError", str(error)[:300]), None
    except BaseException as error:  # a crash: anything else escaping the call
        signal.setitimer(signal.ITIMER_REAL, 0)
        if isinstance(error, KeyboardInterrupt):
            raise
        message = str(error) or repr(error)
        return (
            CallResult(
                name,
                "crash",
                type(error).__qualname__,
                message[:300],
                _where(error.__traceback__),
                "".join(traceback.format_exception(error))[-4000:],
            ),
            None,
        )
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return CallResult(name, "accepted"), value


def execute(case: Case) -> Outcome:
    """Run every reader call of ``case``; the follow-on steps run on the first accepted value."""
    results: list[CallResult] = []
    accepted: list[str] = []
    first: Any = None
    have_first = False
    for name, fn in case.calls:
        result, value = _timed(name, fn)
        results.append(result)
        if result.status == "accepted":
            accepted.append(name)
            if not have_first:
                first, have_first = value, True
    if have_first:
        for name, step in case.after:
            result, value = _timed(name, lambda step=step, first=first: step(first))
            if result.status != "accepted":
                results.append(result)
            if result.status in ("crash", "hang"):
                break
    found = [r.message for r in results if r.status == "garbage"]
    if found and accepted:
        return Outcome(case.ident, case.label, "accepted", results, "; ".join(found), accepted)
    statuses = {r.status for r in results}
    status = next(
        (s for s in ("crash", "hang") if s in statuses), "accepted" if accepted else "refused"
    )
    if case.garbage_calls is not None:
        accepted_bad = [name for name in accepted if name in case.garbage_calls]
        garbage = case.garbage if accepted_bad else None
        return Outcome(case.ident, case.label, status, results, garbage, accepted_bad)
    return Outcome(case.ident, case.label, status, results, case.garbage, accepted)


def execute_limited(case: Case) -> Outcome:
    """``execute`` in a forked child with ``RLIMIT_AS`` at 1 GiB (huge declared sizes)."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        code = 0
        try:
            os.close(read_end)
            resource.setrlimit(resource.RLIMIT_AS, (CHILD_MEMORY, CHILD_MEMORY))
            outcome = execute(case)
            data = pickle.dumps(outcome)
            with os.fdopen(write_end, "wb") as out:
                out.write(data)
        except BaseException:
            code = 3
        os._exit(code)
    os.close(write_end)
    budget = CASE_SECONDS * (len(case.calls) + len(case.after)) + 10.0
    chunks: list[bytes] = []
    done = threading.Event()

    def reader() -> None:
        with os.fdopen(read_end, "rb") as src:
            chunks.append(src.read())
        done.set()

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    finished = done.wait(budget)
    if not finished:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    thread.join(1.0)
    if not finished:
        result = CallResult("child", "hang", "Timeout", f"child over {budget:g} s")
        return Outcome(case.ident, case.label, "hang", [result], case.garbage)
    if chunks and chunks[0]:
        try:
            outcome: Outcome = pickle.loads(chunks[0])
            return outcome
        except Exception:
            pass
    if os.WIFSIGNALED(status):
        why = f"child killed by signal {signal.Signals(os.WTERMSIG(status)).name}"
    else:
        why = f"child exited {os.WEXITSTATUS(status)} without a result (memory limit?)"
    result = CallResult("child", "crash", "ChildDied", why, "fork child under RLIMIT_AS 1 GiB")
    return Outcome(case.ident, case.label, "crash", [result], case.garbage)


# ---------------------------------------------------------------------------------------------
# Shared mutation helpers


class Raw:
    """Text put verbatim into a JSON or TOML document (NaN, 1e400, deep nesting...)."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return f"Raw({self.text[:30]!r})"


BIG_INT = "1" + "0" * 400
DEEP = 100_000


def raw_values() -> list[tuple[str, Any]]:
    """Values any field may be replaced with, with a short label each."""
    return [
        ("NaN", Raw("NaN")),
        ("Infinity", Raw("Infinity")),
        ("-Infinity", Raw("-Infinity")),
        ("1e400", Raw("1e400")),
        ("10**400", Raw(BIG_INT)),
        ("-10**400", Raw("-" + BIG_INT)),
        ("2**64", 2**64 + 1),
        ("string", "heavy"),
        ("empty string", ""),
        ("numeric string", "1.0"),
        ("true", True),
        ("false", False),
        ("null", None),
        ("empty list", []),
        ("empty object", {}),
        ("list", [1, 2, 3]),
        ("nested list", [[0.1, 0.2], [0.3]]),
        ("object", {"a": 1}),
        ("zero", 0),
        ("minus one", -1),
        ("negative", -0.05),
        ("-0.0", -0.0),
        ("denormal", 5e-324),
        ("1e300", 1e300),
        ("100", 100.0),
        ("deep nesting", Raw("[" * DEEP + "]" * DEEP)),
        ("nesting 60", Raw("[" * 60 + "1" + "]" * 60)),
        ("lone surrogate", Raw('"\\ud800"')),
        ("long string", "x" * 100_000),
        ("long list", [0.0] * 100_000),
    ]


def json_text(value: Any, indent: int = 0) -> str:
    """JSON with Raw pieces and Python floats as NaN/Infinity literals."""
    if isinstance(value, Raw):
        return value.text
    if isinstance(value, dict):
        items = ", ".join(f"{json.dumps(str(k))}: {json_text(v)}" for k, v in value.items())
        return "{" + items + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(json_text(v) for v in value) + "]"
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "Infinity" if value > 0 else "-Infinity"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


_TOML_RAW = {"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}


def toml_value(value: Any) -> str:
    """A TOML inline value (null has no TOML form and is written as an invalid ``null``)."""
    if isinstance(value, Raw):
        return _TOML_RAW.get(value.text, value.text)
    if isinstance(value, dict):
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items())
            + "}"
        )
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


def toml_text(doc: Any) -> str:
    if not isinstance(doc, dict):
        return f"value = {toml_value(doc)}\n"
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in doc.items())


def tree_paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and indices) inside a JSON-like tree, the root excluded."""
    out: list[tuple[Any, ...]] = []
    if isinstance(value, dict):
        for k, v in value.items():
            out.append((*prefix, k))
            out.extend(tree_paths(v, (*prefix, k)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.append((*prefix, i))
            out.extend(tree_paths(v, (*prefix, i)))
    return out


def get_path(tree: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        tree = tree[key]
    return tree


def set_path(tree: Any, path: tuple[Any, ...], value: Any) -> None:
    get_path(tree, path[:-1])[path[-1]] = value


def del_path(tree: Any, path: tuple[Any, ...]) -> None:
    del get_path(tree, path[:-1])[path[-1]]


def path_name(path: tuple[Any, ...]) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path).lstrip(".")


def copy_tree(tree: Any) -> Any:
    return pickle.loads(pickle.dumps(tree))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


_NONFINITE = {"NaN", "Infinity", "-Infinity", "1e400", "10**400", "-10**400", "2**64"}


@dataclass
class TreeRules:
    """What a family's documents allow, for telling accepted garbage from leniency."""

    optional: frozenset[str] = frozenset()  # keys that may be absent (or null)
    variable: frozenset[str] = frozenset()  # lists whose length may change
    ignore: frozenset[str] = frozenset()  # keys whose content is free (descriptions)
    required: frozenset[str] = frozenset()  # if given, the only keys whose removal is garbage


def _garbage(path: tuple[Any, ...], old: Any, label: str, new: Any, rules: TreeRules) -> str | None:
    """Why ``new`` in place of ``old`` at ``path`` is invalid, if it plainly is."""
    keys = [p for p in path if isinstance(p, str)]
    if any(k in rules.ignore for k in keys):
        return None
    name = path_name(path)
    if new is None and keys and keys[-1] in rules.optional and not isinstance(path[-1], int):
        return None
    if _is_number(old):
        if label in _NONFINITE:
            return f"{name} = {label}"
        if isinstance(new, Raw) or not _is_number(new):
            return f"number {name} = {label}"
        return None
    if isinstance(old, str):
        return None if isinstance(new, str) else f"string {name} = {label}"
    if isinstance(old, list):
        if isinstance(new, list) and keys and keys[-1] in rules.variable:
            return None
        same = (
            isinstance(new, list)
            and len(new) == len(old)
            and all(_is_number(a) == _is_number(b) for a, b in zip(old, new, strict=True))
        )
        return None if same else f"list {name} = {label}"
    if isinstance(old, dict):
        return None if isinstance(new, dict) else f"object {name} = {label}"
    return None


def mutate_tree(
    rng: random.Random,
    tree: Any,
    special: list[tuple[str, Any]] | None = None,
    rules: TreeRules | None = None,
) -> tuple[Any, str, str | None]:
    """Apply one generic mutation to a copy of ``tree``: (tree, label, garbage reason)."""
    rules = rules or TreeRules()
    tree = copy_tree(tree)
    paths = tree_paths(tree)
    if not paths:
        return tree, "nothing to mutate", None
    path = rng.choice(paths)
    op = rng.random()
    name = path_name(path)
    old = get_path(tree, path)
    parent_key = next((p for p in reversed(path[:-1]) if isinstance(p, str)), "")
    free = any(isinstance(p, str) and p in rules.ignore for p in path)
    if op < 0.12:
        del_path(tree, path)
        if free:
            return tree, f"{name}: removed", None
        if isinstance(path[-1], int):
            bad = None if parent_key in rules.variable else f"{name} removed"
        else:
            needed = (
                path[-1] in rules.required if rules.required else path[-1] not in rules.optional
            )
            bad = f"required {name} removed" if needed else None
        return tree, f"{name}: removed", bad
    if op < 0.18:
        parent = get_path(tree, path[:-1])
        if isinstance(parent, list):
            parent.append(copy_tree(parent[-1]) if parent else 0)
            bad = (
                None
                if parent_key in rules.variable or free
                else f"{path_name(path[:-1])} one item longer"
            )
            return tree, f"{path_name(path[:-1])}: one more item", bad
        parent[f"unknown_{rng.randrange(100)}"] = 1
        return tree, f"{path_name(path[:-1])}: unknown key", None
    if op < 0.24:
        set_path(tree, path, [old])
        return tree, f"{name}: wrapped in a list", None if free else f"{name} wrapped in a list"
    pool = raw_values() + (special or [])
    label, value = rng.choice(pool)
    set_path(tree, path, copy_tree(value) if not isinstance(value, Raw) else value)
    return tree, f"{name} = {label}", _garbage(path, old, label, value, rules)


def mutate_bytes(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    """A byte-level mutation: flips, truncation, insertion or a splice."""
    op = rng.randrange(6)
    if op == 0 and data:
        buf = bytearray(data)
        n = rng.randint(1, 16)
        for _ in range(n):
            buf[rng.randrange(len(buf))] ^= 1 << rng.randrange(8)
        return bytes(buf), f"{n} bit flips"
    if op == 1:
        cut = rng.randrange(len(data) + 1)
        return data[:cut], f"truncated to {cut} of {len(data)} bytes"
    if op == 2:
        at = rng.randrange(len(data) + 1)
        junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
        return data[:at] + junk + data[at:], f"{len(junk)} junk bytes inserted"
    if op == 3 and data:
        buf = bytearray(data)
        at = rng.randrange(len(buf))
        n = min(len(buf) - at, rng.randint(1, 256))
        buf[at : at + n] = bytes([rng.choice((0, 0xFF, 0x7F, 0x80))]) * n
        return bytes(buf), f"{n} bytes overwritten"
    if op == 4:
        return data + data[: rng.randint(1, 2048)], "data extended with a copy"
    return b"", "empty file"


def encoding_mutation(rng: random.Random, text: str) -> tuple[bytes, str]:
    """A text document re-encoded or corrupted at the character level."""
    op = rng.randrange(7)
    if op == 0:
        return b"\xef\xbb\xbf" + text.encode(), "UTF-8 BOM"
    if op == 1:
        return text.encode("utf-16"), "UTF-16"
    if op == 2:
        at = text.find('"', rng.randrange(max(1, len(text))))
        at = at if at >= 0 else 0
        raw = text.encode()
        return raw[: at + 1] + b"\xff\xfe\xc3" + raw[at + 1 :], "invalid UTF-8 in a string"
    if op == 3:
        return text.encode("latin-1", "replace") + "é".encode("latin-1"), "latin-1 byte"
    if op == 4:
        return text.encode() + b"\x00" * 8, "NUL bytes"
    if op == 5:
        return (text + text).encode(), "two documents"
    return text.encode()[: rng.randrange(len(text) + 1)], "truncated text"


def write(path: Path, data: bytes | str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        path.write_text(data)
    else:
        path.write_bytes(data)
    return path


def pick_mutations(rng: random.Random) -> int:
    return 1 if rng.random() < 0.7 else rng.randint(2, 3)


def rigid(rotation: np.ndarray, translation: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def bad_transforms(T: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """4x4 transforms that are not rigid motions, made from a valid ``T``."""
    mirror = T.copy()
    mirror[:3, 0] *= -1
    scaled = T.copy()
    scaled[:3, :3] *= 1.5
    shear = T.copy()
    shear[0, 1] += 0.4
    nan = T.copy()
    nan[1, 2] = np.nan
    inf = T.copy()
    inf[2, 3] = np.inf
    bottom = T.copy()
    bottom[3] = (0.1, 0.0, 0.0, 2.0)
    return [
        ("mirrored", mirror),
        ("scaled 1.5", scaled),
        ("sheared", shear),
        ("NaN entry", nan),
        ("inf translation", inf),
        ("bottom row", bottom),
        ("zeros", np.zeros((4, 4))),
        ("singular", np.diag([1.0, 1.0, 0.0, 1.0])),
    ]


def run_cli(args: list[str], cwd: Path) -> tuple[int, str, str, float]:
    """Run ``preshape ARGS``; returns the status (-9 on timeout), stdout, stderr and seconds."""
    start = time.perf_counter()
    exe = Path(sys.executable).with_name("preshape")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "preshape"]
    try:
        proc = subprocess.run(
            [*command, *args],
            cwd=cwd,
            capture_output=True,
            timeout=CLI_SECONDS,
            env={**os.environ, "MPLBACKEND": "Agg"},
            check=False,
        )
    except subprocess.TimeoutExpired as timeout:
        out = timeout.stdout or b""
        err = timeout.stderr or b""
        return -9, out.decode(errors="replace"), err.decode(errors="replace"), CLI_SECONDS
    seconds = time.perf_counter() - start
    return (
        proc.returncode,
        proc.stdout.decode(errors="replace"),
        proc.stderr.decode(errors="replace"),
        seconds,
    )


# ---------------------------------------------------------------------------------------------
# Family 1: scan files (.npz)


def box_mesh() -> trimesh.Trimesh:
    mesh = trimesh.creation.box((0.04, 0.03, 0.02))
    mesh.apply_translation((0.0, 0.0, -mesh.bounds[0, 2]))
    return mesh


_CACHE: dict[str, Any] = {}


def base_scan_members() -> dict[str, np.ndarray]:
    """The arrays of a valid scan file of the box, by member name."""
    if "scan" not in _CACHE:
        from preshape.sensing.scanfile import write_scanset
        from preshape.sensing.striper import scan_mesh

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "box.npz"
            write_scanset(path, scan_mesh(box_mesh(), pixel=2e-3))
            with np.load(path) as data:
                members = {k: data[k] for k in data.files}
            _CACHE["scan_bytes"] = path.read_bytes()
        _CACHE["scan"] = members
    return dict(_CACHE["scan"])


def npy_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asanyarray(array), allow_pickle=True)
    return buf.getvalue()


def npy_raw(header: str, data: bytes, version: tuple[int, int] = (1, 0)) -> bytes:
    """An .npy file with a hand-written header dict (padded as numpy pads it)."""
    body = header.encode("latin-1")
    prefix = 10 if version == (1, 0) else 12
    pad = (-(prefix + len(body) + 1)) % 64
    body = body + b" " * pad + b"\n"
    size = struct.pack("<H", len(body)) if version == (1, 0) else struct.pack("<I", len(body))
    return b"\x93NUMPY" + bytes(version) + size + body + data


def npz_bytes(
    members: dict[str, bytes], compression: int = zipfile.ZIP_STORED, suffix: str = ".npy"
) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as zf:
        for name, data in members.items():
            zf.writestr(name + suffix, data)
    return buf.getvalue()


def crafted_npy(rng: random.Random) -> tuple[bytes, str, bool]:
    """Hand-made .npy bytes: (bytes, label, risky)."""
    options: list[tuple[str, Callable[[], tuple[bytes, bool]]]] = [
        ("object dtype (pickle)", lambda: (npy_bytes(np.array([{"a": 1}, None], object)), False)),
        (
            "object dtype header, no pickle",
            lambda: (
                npy_raw("{'descr': '|O', 'fortran_order': False, 'shape': (3,), }", b""),
                False,
            ),
        ),
        (
            "declared shape (2**31, 2**31)",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (2147483648, 2147483648), }",
                    b"\0" * 64,
                ),
                True,
            ),
        ),
        (
            "declared shape (100000, 100000)",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }",
                    b"\0" * 64,
                ),
                True,
            ),
        ),
        (
            "declared shape (4097, 4096) float64",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (4097, 4096), }", b"\0" * 64
                ),
                True,
            ),
        ),
        (
            "declared shape (2**62,)",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (4611686018427387904,), }",
                    b"",
                ),
                True,
            ),
        ),
        (
            "declared string dtype <U1000000000",
            lambda: (
                npy_raw("{'descr': '<U1000000000', 'fortran_order': False, 'shape': (), }", b"ab"),
                True,
            ),
        ),
        (
            "declared void |V4000000000",
            lambda: (
                npy_raw("{'descr': '|V4000000000', 'fortran_order': False, 'shape': (2,), }", b""),
                True,
            ),
        ),
        (
            "header missing shape",
            lambda: (npy_raw("{'descr': '<f8', 'fortran_order': False, }", b""), False),
        ),
        ("header not a dict", lambda: (npy_raw("[1, 2, 3]", b""), False)),
        (
            "header with an expression",
            lambda: (
                npy_raw("{'descr': '<f8', 'fortran_order': False, 'shape': (1+1,), }", b"\0" * 16),
                False,
            ),
        ),
        (
            "negative shape",
            lambda: (
                npy_raw("{'descr': '<f8', 'fortran_order': False, 'shape': (-1, 4), }", b""),
                False,
            ),
        ),
        (
            "shape of strings",
            lambda: (
                npy_raw("{'descr': '<f8', 'fortran_order': False, 'shape': ('a',), }", b""),
                False,
            ),
        ),
        (
            "unknown descr",
            lambda: (
                npy_raw("{'descr': 'x9', 'fortran_order': False, 'shape': (1,), }", b"\0" * 8),
                False,
            ),
        ),
        (
            "fortran_order string",
            lambda: (
                npy_raw("{'descr': '<f8', 'fortran_order': 'yes', 'shape': (1,), }", b"\0" * 8),
                False,
            ),
        ),
        (
            "data shorter than shape",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (27, 21), }", b"\0" * 40
                ),
                False,
            ),
        ),
        (
            "version 3.0 header",
            lambda: (
                npy_raw(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (), }", b"\0" * 8, (3, 0)
                ),
                False,
            ),
        ),
        (
            "version 9.9",
            lambda: (b"\x93NUMPY\x09\x09" + b"\x10\x00" + b" " * 16, False),
        ),
        ("bad magic", lambda: (b"\x93NUMPZ\x01\x00" + npy_bytes(np.zeros(3))[8:], False)),
        ("header length past the end", lambda: (b"\x93NUMPY\x01\x00\xff\xff{'descr'", False)),
        (
            "random bytes",
            lambda: (bytes(rng.randrange(256) for _ in range(rng.randint(0, 200))), False),
        ),
        (
            "structured dtype",
            lambda: (npy_bytes(np.zeros((27, 21), dtype=[("a", "<f8"), ("b", "<i4")])), False),
        ),
        ("datetime dtype", lambda: (npy_bytes(np.zeros((4, 4), dtype="<M8[s]")), False)),
        ("complex dtype", lambda: (npy_bytes(np.ones((4, 4), dtype=complex)), False)),
        ("big-endian float", lambda: (npy_bytes(np.eye(4).astype(">f8")), False)),
        ("bool dtype", lambda: (npy_bytes(np.ones((4, 4), dtype=bool)), False)),
        ("float16 dtype", lambda: (npy_bytes(np.eye(4).astype(np.float16)), False)),
        ("string dtype", lambda: (npy_bytes(np.array([["a"] * 4] * 4)), False)),
        ("bytes dtype", lambda: (npy_bytes(np.array([b"xx"] * 4)), False)),
        ("fortran order", lambda: (npy_bytes(np.asfortranarray(np.eye(4))), False)),
        ("masked-like int64 huge", lambda: (npy_bytes(np.full((4, 4), 2**62, np.int64)), False)),
    ]
    label, make = rng.choice(options)
    data, risky = make()
    return data, label, risky


def scan_value_mutation(
    rng: random.Random, members: dict[str, Any], keys: list[str]
) -> tuple[str, str | None]:
    """Replace one member's value with a bad array in place; returns (label, garbage)."""
    key = rng.choice(keys)
    value = np.asarray(members[key])
    short = key.split(".")[-1]
    if short in ("T_world_sensor", "T_world_object"):
        label, T = rng.choice(bad_transforms(value if value.shape == (4, 4) else np.eye(4)))
        members[key] = T
        return f"{key} {label}", f"{key} is not a rigid motion ({label})"
    if short == "depth":
        depth = value.astype(np.float64).copy()
        finite = np.isfinite(depth)
        choice = rng.randrange(10)
        if choice == 0:
            members[key] = np.full_like(depth, np.nan)
            return f"{key} all NaN", None
        if choice == 1:
            depth[finite] = np.inf
            members[key] = depth
            return f"{key} valid pixels inf", f"{key} holds inf depths"
        if choice == 2:
            depth[finite] *= -1
            members[key] = depth
            return f"{key} negated", None
        if choice == 3:
            depth[finite] = 1e300
            members[key] = depth
            return f"{key} 1e300", None
        if choice == 4:
            members[key] = np.zeros_like(depth)
            return f"{key} zeros", None
        if choice == 5:
            shape = rng.choice([(depth.size,), (*depth.shape, 1), (0, 0), (1, 1), (0, 21), (3,)])
            members[key] = np.resize(depth, shape)
            return f"{key} shape {shape}", None
        if choice == 6:
            members[key] = depth.astype(np.float32)
            return f"{key} float32", None
        if choice == 7:
            members[key] = np.where(finite, depth, -1.0).astype(np.int64)
            return f"{key} int64", None
        if choice == 8:
            members[key] = depth.T.copy()
            return f"{key} transposed", None
        depth[rng.randrange(depth.shape[0]) if depth.ndim else 0] = np.nan
        members[key] = depth
        return f"{key} a NaN row", None
    if short in ("pixel_size", "depth_step", "depth_min", "n_views", "version"):
        pool: list[tuple[str, Any, bool]] = [
            ("0", 0.0, short in ("pixel_size",)),
            ("-1", -1.0, short in ("pixel_size", "depth_step", "n_views")),
            ("NaN", np.nan, True),
            ("inf", np.inf, True),
            ("1e-30", 1e-30, False),
            ("1e30", 1e30, short == "pixel_size"),
            ("array (2,)", np.array([1.0, 2.0]), True),
            ("string", np.array("abc"), True),
            ("2**62", np.int64(2**62), True),
            ("1.5", 1.5, short in ("n_views", "version")),
            ("bool", np.bool_(True), short in ("n_views", "version")),
        ]
        if short == "n_views":
            pool += [
                ("1", np.int64(1), False),
                ("3", np.int64(3), False),
                ("1000", np.int64(1000), False),
            ]
        if short == "version":
            pool += [("2", np.int64(2), True), ("0", np.int64(0), True)]
        label, v, bad = rng.choice(pool)
        members[key] = np.asarray(v)
        return f"{key} = {label}", f"{key} = {label}" if bad else None
    if short == "origin":
        label, v = rng.choice(
            [
                ("NaN", [np.nan, 0.0]),
                ("inf", [np.inf, 0.0]),
                ("3 values", [0.0, 0.0, 0.0]),
                ("scalar", 0.0),
            ]
        )
        members[key] = np.asarray(v)
        return f"{key} {label}", f"{key} {label}" if label in ("NaN", "inf") else None
    if short == "format":
        label, v = rng.choice(
            [("other", "preshape.plan"), ("int", 5), ("bytes", b"preshape.scanset"), ("empty", "")]
        )
        members[key] = np.asarray(v)
        return f"{key} {label}", None if label == "bytes" else f"format {label}"
    if short == "source":
        label, v = rng.choice(
            [("int", 5), ("array", np.array(["a", "b"])), ("float", np.nan), ("long", "x" * 10**5)]
        )
        members[key] = np.asarray(v)
        return f"{key} {label}", None
    return f"{key} untouched", None


def build_scan(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.segmentation import segment
    from preshape.sensing.readers import read_input

    members = base_scan_members()
    base_bytes: bytes = _CACHE["scan_bytes"]
    path = work / f"scan{index}.npz"
    labels: list[str] = []
    garbage: list[str] = []
    risky = False
    kind = rng.random()
    if kind < 0.15:
        data, label = mutate_bytes(rng, base_bytes)
        labels.append(label)
        write(path, data)
    else:
        raw: dict[str, bytes] = {}
        keys = list(members)
        view_keys = [k for k in keys if k.startswith("view")]
        for _ in range(count := pick_mutations(rng)):
            op = rng.random()
            if op < 0.35:
                label, bad = scan_value_mutation(rng, members, keys)
                labels.append(label)
                if bad:
                    garbage.append(bad)
            elif op < 0.6:
                key = rng.choice(keys)
                data, label, heavy = crafted_npy(rng)
                raw[key] = data
                risky = risky or heavy
                labels.append(f"{key}: {label}")
            elif op < 0.7:
                key = rng.choice(keys)
                members.pop(key, None)
                labels.append(f"{key} removed")
            elif op < 0.78:
                src = rng.choice(view_keys)
                dst = src.replace("view1", "view2").replace("view0", "view2")
                members[dst] = members.get(src, np.zeros(1))
                labels.append(f"extra member {dst}")
            elif op < 0.84:
                shape = rng.choice([(27, 22), (26, 21), (3, 3)])
                members["view0.labels"] = np.zeros(shape, np.int64)
                labels.append(f"view0.labels shape {shape}")
            elif op < 0.9:
                label, v = rng.choice(
                    [
                        ("NaN", [np.nan, 1.0, 2.0, 3.0]),
                        ("zeros", [0.0, 0.0, 0.0, 0.0]),
                        ("negative", [-100.0, -100.0, 10.0, 10.0]),
                        ("5 values", [1.0, 1.0, 1.0, 1.0, 1.0]),
                    ]
                )
                members["view0.intrinsics"] = np.asarray(v)
                labels.append(f"view0.intrinsics {label}")
                if label in ("NaN", "zeros", "negative"):
                    garbage.append(f"view0.intrinsics {label}")
            elif op < 0.97:
                depth = np.full(members.get("view0.depth", np.zeros((27, 21))).shape, np.nan)
                label, count = rng.choice([("one", 1), ("three", 3), ("a row of", depth.shape[1])])
                flat = depth.reshape(-1)
                flat[:count] = rng.choice([0.05, 1e-9, 1e6])
                members["view0.depth"] = depth
                labels.append(f"view0.depth: {label} valid pixel(s)")
            else:
                labels.append("member names without .npy")
                raw["__nosuffix__"] = b""
        nosuffix = raw.pop("__nosuffix__", None) is not None
        blobs = {k: raw.get(k, npy_bytes(v)) for k, v in members.items()}
        blobs.update({k: v for k, v in raw.items() if k not in blobs})
        compression = rng.choice(
            [zipfile.ZIP_STORED, zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_LZMA]
        )
        if compression == zipfile.ZIP_LZMA:
            labels.append("LZMA zip")
        write(path, npz_bytes(blobs, compression, "" if nosuffix else ".npy"))
    if rng.random() < 0.05:
        labels.append("zip bomb: 4097x4096 zero depth, deflated")
        members = base_scan_members()
        members["view0.depth"] = np.zeros((4097, 4096))
        write(path, npz_bytes({k: npy_bytes(v) for k, v in members.items()}, zipfile.ZIP_DEFLATED))
        risky = True
        garbage.clear()
    return Case(
        "scan",
        index,
        "; ".join(labels),
        [("read_input", lambda: read_input(path))],
        [("segment", lambda scans: segment(scans))],
        risky=risky,
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 2: depth images (.npy metres, .png 16-bit millimetres) with a camera JSON

DEPTH_H, DEPTH_W = 48, 64


def base_camera() -> dict[str, Any]:
    """A pinhole 0.3 m above the table looking straight down (camera y down, z forward)."""
    T = rigid(np.diag([1.0, -1.0, -1.0]), (0.0, 0.0, 0.3))
    return {
        "fx": 120.0,
        "fy": 120.0,
        "cx": (DEPTH_W - 1) / 2,
        "cy": (DEPTH_H - 1) / 2,
        "T_world_camera": T.tolist(),
        "depth_scale": 0.001,
    }


def base_depth() -> np.ndarray:
    """Depth (m) of the 40 x 30 x 20 mm box on the table seen by :func:`base_camera`."""
    cam = base_camera()
    v, u = np.mgrid[0:DEPTH_H, 0:DEPTH_W].astype(float)
    depth = np.full((DEPTH_H, DEPTH_W), 0.3)
    x = (u - cam["cx"]) * 0.28 / cam["fx"]
    y = -(v - cam["cy"]) * 0.28 / cam["fy"]
    depth[(np.abs(x) < 0.02) & (np.abs(y) < 0.015)] = 0.28
    return depth


def png_chunk(kind: bytes, data: bytes, crc: int | None = None) -> bytes:
    value = zlib.crc32(kind + data) if crc is None else crc
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", value & 0xFFFFFFFF)


def png_raw(
    width: int,
    height: int,
    rows: bytes,
    bit_depth: int = 16,
    color: int = 0,
    interlace: int = 0,
    bad_crc: bool = False,
) -> bytes:
    """A PNG from its IHDR fields and the filtered scanlines (compressed here)."""
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color, 0, 0, interlace)
    return (
        b"\x89PNG\r\n\x1a\n"
        + png_chunk(b"IHDR", ihdr, 0 if bad_crc else None)
        + png_chunk(b"IDAT", zlib.compress(rows))
        + png_chunk(b"IEND", b"")
    )


def png16(millimetres: np.ndarray) -> bytes:
    """A 16-bit greyscale PNG of ``millimetres`` written by Pillow."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(millimetres, dtype=np.uint16)).save(buf, format="PNG")
    return buf.getvalue()


def png_variant(rng: random.Random, mm: np.ndarray) -> tuple[bytes, str, bool]:
    """A PNG other than the plain 16-bit one: (bytes, label, risky)."""
    from PIL import Image

    def pil(image: Any) -> bytes:
        buf = io.BytesIO()
        image.save(buf, format="PNG")
        return buf.getvalue()

    eight = np.clip(mm // 4, 0, 255).astype(np.uint8)
    rows16 = b"".join(b"\0" + r.astype(">u2").tobytes() for r in mm.astype(np.uint16))
    options: list[tuple[str, Callable[[], tuple[bytes, bool]]]] = [
        ("8-bit greyscale", lambda: (pil(Image.fromarray(eight)), False)),
        ("RGB", lambda: (pil(Image.fromarray(np.dstack([eight] * 3))), False)),
        ("RGBA", lambda: (pil(Image.fromarray(np.dstack([eight] * 4))), False)),
        ("1-bit", lambda: (pil(Image.fromarray(eight > 100)), False)),
        ("palette", lambda: (pil(Image.fromarray(eight).convert("P")), False)),
        ("LA", lambda: (pil(Image.fromarray(np.dstack([eight] * 2))), False)),
        (
            "8-bit crafted",
            lambda: (png_raw(DEPTH_W, DEPTH_H, (b"\0" + b"\x40" * DEPTH_W) * DEPTH_H, 8), False),
        ),
        ("all zero (no return)", lambda: (png16(np.zeros_like(mm)), False)),
        ("all 65535", lambda: (png16(np.full_like(mm, 65535)), False)),
        (
            "one valid pixel",
            lambda: (png16(np.where(np.arange(mm.size).reshape(mm.shape) == 5, 300, 0)), False),
        ),
        ("1x1", lambda: (png16(np.full((1, 1), 300)), False)),
        ("1x64", lambda: (png16(mm[:1]), False)),
        ("crafted 16-bit", lambda: (png_raw(DEPTH_W, DEPTH_H, rows16), False)),
        (
            "16-bit RGB",
            lambda: (
                png_raw(
                    DEPTH_W,
                    DEPTH_H,
                    b"".join(
                        b"\0" + np.repeat(r, 3).astype(">u2").tobytes()
                        for r in mm.astype(np.uint16)
                    ),
                    16,
                    2,
                ),
                False,
            ),
        ),
        (
            "16-bit grey+alpha",
            lambda: (
                png_raw(
                    DEPTH_W,
                    DEPTH_H,
                    b"".join(
                        b"\0" + np.repeat(r, 2).astype(">u2").tobytes()
                        for r in mm.astype(np.uint16)
                    ),
                    16,
                    4,
                ),
                False,
            ),
        ),
        (
            "2-bit grey",
            lambda: (
                png_raw(DEPTH_W, DEPTH_H, (b"\0" + b"\x55" * (DEPTH_W // 4)) * DEPTH_H, 2, 0),
                False,
            ),
        ),
        ("bit depth 7", lambda: (png_raw(DEPTH_W, DEPTH_H, rows16, 7, 0), False)),
        (
            "interlace flag, plain data",
            lambda: (png_raw(DEPTH_W, DEPTH_H, rows16, 16, 0, 1), False),
        ),
        ("bad IHDR CRC", lambda: (png_raw(DEPTH_W, DEPTH_H, rows16, bad_crc=True), False)),
        ("IDAT too short", lambda: (png_raw(DEPTH_W, DEPTH_H, rows16[: len(rows16) // 3]), False)),
        ("IDAT too long", lambda: (png_raw(DEPTH_W, DEPTH_H, rows16 * 3), False)),
        ("width 0", lambda: (png_raw(0, DEPTH_H, b""), False)),
        ("declared 100000 x 100000", lambda: (png_raw(100_000, 100_000, rows16), True)),
        ("declared 2**31-1 x 1", lambda: (png_raw(2**31 - 1, 1, rows16), True)),
        ("declared 4097 x 4096", lambda: (png_raw(4097, 4096, rows16), True)),
        (
            "declared 30000 x 500, zeros",
            lambda: (png_raw(30_000, 500, (b"\0" + b"\0" * 60_000) * 500), True),
        ),
        ("not a PNG", lambda: (b"GIF89a" + bytes(100), False)),
        ("a .npy inside", lambda: (npy_bytes(mm.astype(float) / 1000), False)),
    ]
    label, make = rng.choice(options)
    data, risky = make()
    return data, label, risky


def npy_variant(rng: random.Random, depth: np.ndarray) -> tuple[bytes, str, bool, str | None]:
    """A depth .npy other than the plain float64 one: (bytes, label, risky, garbage)."""
    d = depth.copy()
    options: list[tuple[str, Callable[[], bytes], bool, str | None]] = [
        ("float32", lambda: npy_bytes(d.astype(np.float32)), False, None),
        ("float16", lambda: npy_bytes(d.astype(np.float16)), False, None),
        ("int64 mm", lambda: npy_bytes((d * 1000).astype(np.int64)), False, None),
        ("uint16 mm", lambda: npy_bytes((d * 1000).astype(np.uint16)), False, None),
        ("bool", lambda: npy_bytes(d > 0.29), False, None),
        ("complex", lambda: npy_bytes(d.astype(complex)), False, None),
        ("object", lambda: npy_bytes(d.astype(object)), False, None),
        ("strings", lambda: npy_bytes(d.astype(str)), False, None),
        ("structured", lambda: npy_bytes(np.zeros(d.shape, [("z", "<f8")])), False, None),
        ("1-D", lambda: npy_bytes(d.reshape(-1)), False, None),
        ("H x W x 3", lambda: npy_bytes(np.dstack([d] * 3)), False, None),
        ("H x W x 1", lambda: npy_bytes(d[..., None]), False, None),
        ("0 x 0", lambda: npy_bytes(np.zeros((0, 0))), False, None),
        ("1 x 1", lambda: npy_bytes(np.full((1, 1), 0.3)), False, None),
        ("scalar", lambda: npy_bytes(np.array(0.3)), False, None),
        ("all NaN", lambda: npy_bytes(np.full_like(d, np.nan)), False, None),
        ("all zero", lambda: npy_bytes(np.zeros_like(d)), False, None),
        ("inf pixels", lambda: npy_bytes(np.where(d < 0.29, np.inf, d)), False, "inf depths"),
        ("negative depths", lambda: npy_bytes(-d), False, "negative depths"),
        ("1e300 depths", lambda: npy_bytes(d * 1e300), False, None),
        ("1e-300 depths", lambda: npy_bytes(d * 1e-300), False, None),
        ("constant", lambda: npy_bytes(np.full_like(d, 0.3)), False, None),
        ("big-endian", lambda: npy_bytes(d.astype(">f8")), False, None),
        ("fortran order", lambda: npy_bytes(np.asfortranarray(d)), False, None),
        (
            "declared 100000 x 100000",
            lambda: npy_raw(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }", d.tobytes()
            ),
            True,
            None,
        ),
        (
            "declared 4097 x 4096",
            lambda: npy_raw(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (4097, 4096), }", d.tobytes()
            ),
            True,
            None,
        ),
        (
            "declared 2**62 x 4",
            lambda: npy_raw(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (4611686018427387904, 4), }", b""
            ),
            True,
            None,
        ),
        ("pickle", lambda: npy_bytes(np.array([d, "x"], dtype=object)), False, None),
        ("a PNG inside", lambda: png16(d * 1000), False, None),
    ]
    label, make, risky, bad = rng.choice(options)
    return make(), label, risky, bad


def camera_specials(cam: dict[str, Any]) -> list[tuple[str, Any]]:
    T = np.array(cam["T_world_camera"])
    out: list[tuple[str, Any]] = [(label, M.tolist()) for label, M in bad_transforms(T)]
    out += [
        ("3x4", T[:3].tolist()),
        ("4x4 of strings", [[str(x) for x in row] for row in T]),
        ("flat 16", T.reshape(-1).tolist()),
        ("4x4 ragged", [*T[:3].tolist(), [0.0, 0.0]]),
    ]
    return out


CAMERA_GARBAGE = {
    "fx": lambda v: not (isinstance(v, int | float) and 1e-3 <= v <= 1e9),
    "fy": lambda v: not (isinstance(v, int | float) and 1e-3 <= v <= 1e9),
    "cx": lambda v: not (isinstance(v, int | float) and abs(v) <= 1e9),
    "cy": lambda v: not (isinstance(v, int | float) and abs(v) <= 1e9),
    "depth_scale": lambda v: not (isinstance(v, int | float) and 1e-9 <= v <= 1e3),
}


def camera_garbage(cam: Any) -> str | None:
    """Why an accepted camera would be garbage (a value no camera can have), if it is."""
    if not isinstance(cam, dict):
        return None
    for key, bad in CAMERA_GARBAGE.items():
        value = cam.get(key, 1.0 if key != "depth_scale" else 0.001)
        if isinstance(value, Raw):
            return f"camera {key} = {value.text[:12]}"
        if isinstance(value, bool) or bad(value):
            shown = f"{value:g}" if _is_number(value) else json_text(value)[:12]
            return f"camera {key} = {shown}"
    T = cam.get("T_world_camera")
    if isinstance(T, list):
        try:
            M = np.array([[float(x) for x in row] for row in T])
        except (TypeError, ValueError):
            return None
        if M.shape == (4, 4) and not (
            np.all(np.isfinite(M))
            and np.allclose(M[:3, :3] @ M[:3, :3].T, np.eye(3), atol=1e-6)
            and np.linalg.det(M[:3, :3]) > 0
            and np.allclose(M[3], (0, 0, 0, 1))
        ):
            return "camera T_world_camera is not a rigid motion"
    return None


def build_depth(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.segmentation import segment
    from preshape.sensing.readers import read_input

    depth = base_depth()
    mm = np.round(depth * 1000).astype(np.uint16)
    png = rng.random() < 0.5
    image = work / ("depth.png" if png else "depth.npy")
    camera_path = image.with_suffix(".json")
    labels: list[str] = ["png" if png else "npy"]
    garbage: list[str] = []
    risky = False
    cam: Any = base_camera()
    mutate_camera = rng.random() < 0.6
    mutate_image = not mutate_camera or rng.random() < 0.2
    camera_bytes: bytes | None = None
    if mutate_camera:
        op = rng.random()
        if op < 0.45:
            for _ in range(count := pick_mutations(rng)):
                cam, label, _ = mutate_tree(rng, cam)
                labels.append(f"camera {label}")
        elif op < 0.75:
            key = rng.choice(
                ["T_world_camera", "T_world_camera", "fx", "fy", "cx", "cy", "depth_scale"]
            )
            if key == "T_world_camera":
                label, value = rng.choice(camera_specials(base_camera()))
            else:
                label, value = rng.choice(
                    [
                        ("0", 0.0),
                        ("-1", -1.0),
                        ("1e-300", 1e-300),
                        ("1e300", 1e300),
                        ("1e15", 1e15),
                        ("true", True),
                    ]
                )
            cam[key] = value
            labels.append(f"camera {key} = {label}")
        elif op < 0.9:
            camera_bytes, label = encoding_mutation(rng, json_text(cam))
            labels.append(f"camera {label}")
        else:
            label, cam = rng.choice(
                [("list", [base_camera()]), ("string", "camera"), ("number", 1), ("null", None)]
            )
            labels.append(f"camera top-level {label}")
        bad = camera_garbage(cam) if camera_bytes is None else None
        if bad:
            garbage.append(bad)
    if camera_bytes is None:
        camera_bytes = json_text(cam).encode()
    if mutate_image:
        count += int(mutate_camera)
        op = rng.random()
        if op < 0.7:
            if png:
                data, label, risky = png_variant(rng, mm)
            else:
                data, label, risky, bad = npy_variant(rng, depth)
                if bad:
                    garbage.append(bad)
            labels.append(label)
        else:
            base = png16(mm) if png else npy_bytes(depth)
            data, label = mutate_bytes(rng, base)
            labels.append(label)
    else:
        data = png16(mm) if png else npy_bytes(depth)
    write(image, data)
    write(camera_path, camera_bytes)
    explicit = rng.random() < 0.5
    labels.append("camera= given" if explicit else "camera beside")
    if explicit:

        def call() -> Any:
            return read_input(image, camera=camera_path)
    else:

        def call() -> Any:
            return read_input(image)

    return Case(
        "depth",
        index,
        "; ".join(labels),
        [("read_input", call)],
        [("segment", lambda scans: segment(scans))],
        risky=risky,
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[image, camera_path],
    )


# ---------------------------------------------------------------------------------------------
# Family 3: point clouds (.ply, .pcd)


def base_cloud() -> tuple[np.ndarray, np.ndarray]:
    """Points (2 mm grid) and outward normals on the five visible faces of the box."""
    if "cloud" not in _CACHE:
        hx, hy, hz = 0.02, 0.015, 0.02
        points: list[np.ndarray] = []
        normals: list[np.ndarray] = []
        step = 0.002

        def face(a: np.ndarray, b: np.ndarray, fixed: tuple[int, float], normal: Any) -> None:
            A, B = np.meshgrid(a, b, indexing="ij")
            axis, value = fixed
            others = [i for i in range(3) if i != axis]
            P = np.zeros((A.size, 3))
            P[:, others[0]] = A.reshape(-1)
            P[:, others[1]] = B.reshape(-1)
            P[:, axis] = value
            points.append(P)
            normals.append(np.tile(normal, (A.size, 1)))

        xs = np.arange(-hx, hx + 1e-9, step)
        ys = np.arange(-hy, hy + 1e-9, step)
        zs = np.arange(0.0, hz + 1e-9, step)
        face(xs, ys, (2, hz), (0, 0, 1))
        face(ys, zs, (0, hx), (1, 0, 0))
        face(ys, zs, (0, -hx), (-1, 0, 0))
        face(xs, zs, (1, hy), (0, 1, 0))
        face(xs, zs, (1, -hy), (0, -1, 0))
        _CACHE["cloud"] = (np.concatenate(points), np.concatenate(normals).astype(float))
    P, N = _CACHE["cloud"]
    return P.copy(), N.copy()


PLY_TYPES = {
    "char": "i1",
    "uchar": "u1",
    "short": "i2",
    "ushort": "u2",
    "int": "i4",
    "uint": "u4",
    "float": "f4",
    "double": "f8",
    "int8": "i1",
    "uint8": "u1",
    "int16": "i2",
    "uint16": "u2",
    "int32": "i4",
    "uint32": "u4",
    "float32": "f4",
    "float64": "f8",
}


@dataclass
class Cloud:
    """A point cloud file before it is written: columns, their types and header tweaks."""

    names: list[str]
    types: list[str]
    data: np.ndarray  # (N, len(names)) float64
    fmt: str = "ascii"  # ascii, binary_little_endian, binary_big_endian (PCD: ascii, binary)
    count: int | str | None = None  # declared count (None: the rows)
    extra_header: list[str] = field(default_factory=list)
    replace_lines: dict[str, str] = field(default_factory=dict)
    drop_lines: set[str] = field(default_factory=set)
    tail: bytes = b""
    cut: int | None = None
    newline: str = "\n"
    ascii_cells: dict[tuple[int, int], str] = field(default_factory=dict)


def ply_bytes(c: Cloud) -> bytes:
    n = len(c.data) if c.count is None else c.count
    lines = ["ply", f"format {c.fmt} 1.0", "comment preshape fuzz", f"element vertex {n}"]
    lines += [f"property {t} {name}" for name, t in zip(c.names, c.types, strict=True)]
    lines += c.extra_header
    lines.append("end_header")
    lines = [c.replace_lines.get(line.split(" ")[0] + ":" + line, line) for line in lines]
    lines = [c.replace_lines.get(line, line) for line in lines if line not in c.drop_lines]
    head = (c.newline.join(lines) + c.newline).encode("latin-1")
    if c.fmt.startswith("binary"):
        order = ">" if "big" in c.fmt else "<"
        dtype = [(f"c{i}", order + PLY_TYPES.get(t, "f4")) for i, t in enumerate(c.types)]
        table = np.zeros(len(c.data), dtype)
        with np.errstate(all="ignore"):
            for i in range(len(c.types)):
                table[f"c{i}"] = c.data[:, i]
        body = table.tobytes()
    else:
        body = ascii_rows(c).encode("latin-1")
    out = head + body + c.tail
    return out if c.cut is None else out[: len(head) + c.cut]


def ascii_rows(c: Cloud) -> str:
    rows = []
    for r, row in enumerate(c.data):
        cells = []
        for j, value in enumerate(row):
            cell = c.ascii_cells.get((r, j))
            if cell is None:
                t = c.types[j] if j < len(c.types) else "F"
                integer = t in ("U", "I") or (t in PLY_TYPES and PLY_TYPES[t][0] in "iu")
                cell = str(int(value)) if integer and math.isfinite(value) else repr(float(value))
            cells.append(cell)
        rows.append(" ".join(cells))
    return c.newline.join(rows) + c.newline


def pcd_bytes(c: Cloud) -> bytes:
    n = len(c.data) if c.count is None else c.count
    sizes = [str(np.dtype(PCD_TYPES.get(t, "f4")).itemsize) for t in c.types]
    letters = [t if len(t) == 1 else "F" for t in c.types]
    lines = [
        "# .PCD v0.7 - Point Cloud Data file format",
        "VERSION 0.7",
        "FIELDS " + " ".join(c.names),
        "SIZE " + " ".join(sizes),
        "TYPE " + " ".join(letters),
        "COUNT " + " ".join("1" for _ in c.names),
        f"WIDTH {n}",
        "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {n}",
        *c.extra_header,
        f"DATA {c.fmt}",
    ]
    lines = [c.replace_lines.get(line.split(" ")[0], line) for line in lines]
    lines = [line for line in lines if line.split(" ")[0] not in c.drop_lines]
    head = (c.newline.join(lines) + c.newline).encode("latin-1")
    if c.fmt == "binary":
        dtype = [(f"c{i}", "<" + PCD_TYPES.get(t, "f4")) for i, t in enumerate(c.types)]
        table = np.zeros(len(c.data), dtype)
        with np.errstate(all="ignore"):
            for i in range(len(c.types)):
                table[f"c{i}"] = c.data[:, i]
        body = table.tobytes()
    elif c.fmt == "binary_compressed":
        raw = c.data.astype("<f4").T.tobytes()
        body = struct.pack("<II", len(raw) // 2, len(raw)) + raw[: len(raw) // 2]
    else:
        body = ascii_rows(c).encode("latin-1")
    out = head + body + c.tail
    return out if c.cut is None else out[: len(head) + c.cut]


PCD_TYPES = {"F": "f4", "F8": "f8", "U": "u1", "U2": "u2", "I": "i4", "I2": "i2", "F2": "f2"}


def cloud_data_mutation(rng: random.Random, c: Cloud) -> tuple[str, str | None]:
    """Change the values or the number of points of ``c`` in place."""
    op = rng.randrange(12)
    xyz = [c.names.index(k) for k in ("x", "y", "z") if k in c.names]
    if not len(c.data) or not xyz:
        c.data = c.data[:0]
        return "no points", None
    if op == 0:
        c.data[:, xyz] *= 1e20
        return "coordinates x 1e20", None
    if op == 1:
        c.data[rng.randrange(len(c.data)), xyz[0]] = np.nan
        return "one NaN coordinate", None
    if op == 2:
        c.data[:, xyz] = np.nan
        return "all NaN", None
    if op == 3:
        c.data[:] = c.data[0]
        return "all points identical", None
    if op == 4:
        c.data = c.data[: rng.choice([0, 1, 2, 3, 4])]
        return f"{len(c.data)} points", None
    if op == 5:
        c.data[:, xyz[0]] = np.inf
        return "x inf", "inf coordinates"
    if op == 6:
        c.data[:, xyz] = np.round(c.data[:, xyz], 2)
        return "coordinates rounded to 1 cm", None
    if op == 7:
        c.data = c.data[np.argsort(c.data[:, 0])][:40]
        c.data[:, xyz[1:]] = 0.0
        return "40 collinear points", None
    if op == 8:
        c.data[:, xyz] *= 1e-12
        return "coordinates x 1e-12", None
    if op == 9:
        c.data[:, xyz] += 1e6
        return "shifted 1000 km", None
    if op == 10:
        c.data = np.concatenate([c.data] * 3)
        return "every point three times", None
    c.data[:, xyz] = 3.4e38
    return "float32 max", None


def ply_header_mutation(rng: random.Random, c: Cloud) -> tuple[str, str | None, bool]:
    """Change the header of a PLY cloud in place: (label, garbage, risky)."""
    n = len(c.data)
    op = rng.randrange(20)
    if op == 0:
        c.count = rng.choice([n + 1, n + 50, max(n - 1, 0), 0, -1, "abc", "1e3", "0x10"])
        return f"declared count {c.count}", None, False
    if op == 1:
        c.count = rng.choice([2**40, 2**31, 10**30, 16_777_217])
        return f"declared count {c.count}", None, True
    if op == 2:
        j = rng.randrange(len(c.types))
        c.types[j] = rng.choice(
            ["uchar", "double", "int", "float128", "quad", "char", "string", "ushort"]
        )
        return f"property {c.names[j]} type {c.types[j]}", None, False
    if op == 3:
        c.names.append(c.names[0])
        c.types.append(c.types[0])
        c.data = np.hstack([c.data, c.data[:, :1] + 1])
        return f"duplicate property {c.names[0]}", f"duplicate property {c.names[0]}", False
    if op == 4:
        j = rng.randrange(min(3, len(c.names)))
        name = c.names.pop(j)
        c.types.pop(j)
        c.data = np.delete(c.data, j, axis=1)
        return f"property {name} missing", None, False
    if op == 5:
        c.fmt = rng.choice(["foo", "binary_middle_endian", "ASCII"])
        return f"format {c.fmt}", None, False
    if op == 6:
        c.replace_lines["format:" + f"format {c.fmt} 1.0"] = f"format {c.fmt} 2.0"
        return "version 2.0", None, False
    if op == 7:
        c.drop_lines.add("end_header")
        return "no end_header", None, False
    if op == 8:
        c.replace_lines["ply:ply"] = "plx"
        return "bad magic", None, False
    if op == 9:
        c.newline = "\r\n"
        return "CRLF", None, False
    if op == 10:
        c.extra_header.append(
            rng.choice(["element face 0", "element face 0\nproperty list uchar int vertex_indices"])
        )
        return "empty face element", None, False
    if op == 11:
        c.extra_header.append("element camera 1\nproperty float view_px")
        c.tail = b"1.0\n" if c.fmt == "ascii" else struct.pack("<f", 1.0)
        return "extra element", None, False
    if op == 12:
        c.extra_header.append("property list uchar float extra")
        return "list property after the data columns", None, False
    if op == 13:
        c.extra_header.append("comment \xff\xfe not utf-8")
        return "latin-1 comment", None, False
    if op == 14:
        c.names = ["X", "Y", "Z", *c.names[3:]]
        return "upper-case X Y Z", None, False
    if op == 15:
        c.replace_lines["element:" + f"element vertex {n}"] = f"element vertex {n} extra"
        return "element line with extra word", None, False
    if op == 16:
        c.replace_lines["element:" + f"element vertex {n}"] = f"element points {n}"
        return "element named points", None, False
    if op == 17:
        c.types = ["double"] * len(c.types)
        return "all double", None, False
    if op == 18:
        c.fmt = "ascii" if c.fmt != "ascii" else "binary_little_endian"
        data = ply_bytes(c)
        c.fmt = "binary_little_endian" if c.fmt == "ascii" else "ascii"
        c.tail = data[data.index(b"end_header") + 11 :]
        c.data = c.data[:0]
        c.count = n
        return "data in the other format", None, False
    c.extra_header.insert(0, "obj_info made by a fuzzer")
    return "obj_info line", None, False


def pcd_header_mutation(rng: random.Random, c: Cloud) -> tuple[str, str | None, bool]:
    """Change the header of a PCD cloud in place: (label, garbage, risky)."""
    n = len(c.data)
    op = rng.randrange(21)
    if op == 0:
        c.count = rng.choice([n + 1, n + 50, max(n - 1, 0), 0, -1, "abc"])
        return f"declared points {c.count}", None, False
    if op == 1:
        c.count = rng.choice([2**40, 2**31, 10**30, 16_777_217])
        return f"declared points {c.count}", None, True
    if op == 2:
        j = rng.randrange(len(c.types))
        c.types[j] = rng.choice(["U", "I", "F8", "F2", "U2", "I2", "X"])
        return f"field {c.names[j]} type {c.types[j]}", None, False
    if op == 3:
        c.names.append(c.names[0])
        c.types.append(c.types[0])
        c.data = np.hstack([c.data, c.data[:, :1] + 1])
        return f"duplicate field {c.names[0]}", f"duplicate field {c.names[0]}", False
    if op == 4:
        j = rng.randrange(min(3, len(c.names)))
        name = c.names.pop(j)
        c.types.pop(j)
        c.data = np.delete(c.data, j, axis=1)
        return f"field {name} missing", None, False
    if op == 5:
        c.fmt = rng.choice(["binary_compressed", "foo", "BINARY"])
        return f"DATA {c.fmt}", None, False
    if op == 6:
        key = rng.choice(["SIZE", "TYPE", "COUNT"])
        c.replace_lines[key] = f"{key} " + " ".join(
            rng.choice(["1", "3", "0", "-1", "8", "a"])
            for _ in range(len(c.names) + rng.choice([-1, 0, 1]))
        )
        return f"{key} line replaced: {c.replace_lines[key]}", None, False
    if op == 7:
        view = rng.choice(
            [
                ("NaN", "VIEWPOINT nan 0 0 1 0 0 0", True),
                ("3 values", "VIEWPOINT 0 0 0", False),
                ("zero quaternion", "VIEWPOINT 0 0 0 0 0 0 0", True),
                ("quaternion x 5", "VIEWPOINT 0 0 0 5 0 0 0", False),
                ("1e300 away", "VIEWPOINT 1e300 0 0 1 0 0 0", False),
                ("inside the box", "VIEWPOINT 0 0 0.01 1 0 0 0", False),
                ("below the table", "VIEWPOINT 0 0 -1 1 0 0 0", False),
                ("rotated 180 about x", "VIEWPOINT 0 0 1 0 1 0 0", False),
                ("words", "VIEWPOINT a b c d e f g", False),
            ]
        )
        c.replace_lines["VIEWPOINT"] = view[1]
        return f"VIEWPOINT {view[0]}", f"VIEWPOINT {view[0]}" if view[2] else None, False
    if op == 8:
        c.replace_lines["WIDTH"] = f"WIDTH {rng.choice([n + 1, 1, 0, -5])}"
        return c.replace_lines["WIDTH"], "WIDTH x HEIGHT differs from POINTS", False
    if op == 9:
        c.replace_lines["HEIGHT"] = f"HEIGHT {rng.choice([0, 2, -1, 'x'])}"
        return c.replace_lines["HEIGHT"], "WIDTH x HEIGHT differs from POINTS", False
    if op == 10:
        c.drop_lines.add(
            rng.choice(
                [
                    "VERSION",
                    "FIELDS",
                    "SIZE",
                    "TYPE",
                    "COUNT",
                    "WIDTH",
                    "HEIGHT",
                    "VIEWPOINT",
                    "POINTS",
                    "DATA",
                ]
            )
        )
        return f"no {next(iter(c.drop_lines))} line", None, False
    if op == 11:
        c.newline = "\r\n"
        return "CRLF", None, False
    if op == 12:
        c.replace_lines["VERSION"] = rng.choice(["VERSION .5", "VERSION 2.0", "VERSION"])
        return c.replace_lines["VERSION"], None, False
    if op == 13:
        c.names = ["X", "Y", "Z", *c.names[3:]]
        return "upper-case X Y Z", None, False
    if op == 14:
        c.names.append("rgb")
        c.types.append("F")
        c.data = np.hstack([c.data, np.full((n, 1), 4.2e-39)])
        return "rgb field", None, False
    if op == 15:
        c.replace_lines["COUNT"] = "COUNT " + " ".join(["3"] + ["1"] * (len(c.names) - 1))
        return "COUNT 3 for x", "COUNT 3 with one value per row", False
    if op == 16:
        c.names = [c.names[i] for i in (2, 0, 1)] + c.names[3:]
        c.data = c.data[:, [2, 0, 1, *range(3, c.data.shape[1])]]
        return "fields in order z x y", None, False
    if op == 17:
        c.names.insert(0, "_")
        c.types.insert(0, "F")
        c.data = np.hstack([np.zeros((n, 1)), c.data])
        return "padding field _", None, False
    if op == 18:
        c.replace_lines["FIELDS"] = "fields " + " ".join(c.names)
        return "lower-case FIELDS", None, False
    if op == 19:
        c.extra_header.append("# a comment \xff")
        return "latin-1 comment", None, False
    c.fmt = "binary" if c.fmt == "ascii" else "ascii"
    data = pcd_bytes(c)
    c.fmt = "ascii" if c.fmt == "binary" else "binary"
    c.tail = data[data.index(b"\nDATA") + 1 :].split(b"\n", 1)[1]
    c.data = c.data[:0]
    c.count = n
    return "data in the other format", None, False


def plyfile_bytes(points: np.ndarray, text: bool) -> bytes:
    """A vertex-only PLY of ``points`` written by plyfile."""
    from plyfile import PlyData, PlyElement

    table = np.zeros(len(points), [("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    for i, key in enumerate("xyz"):
        table[key] = points[:, i]
    buf = io.BytesIO()
    PlyData([PlyElement.describe(table, "vertex")], text=text).write(buf)
    return buf.getvalue()


def build_cloud(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.segmentation import segment
    from preshape.sensing.readers import read_cloud, read_input

    P, N = base_cloud()
    ply = rng.random() < 0.5
    with_normals = rng.random() < 0.4
    names = ["x", "y", "z"]
    if with_normals:
        names += ["nx", "ny", "nz"] if ply else ["normal_x", "normal_y", "normal_z"]
    data = np.hstack([P, N]) if with_normals else P
    if ply:
        fmt = rng.choice(["ascii", "binary_little_endian", "binary_big_endian"])
        types = [rng.choice(["float", "double"])] * len(names)
    else:
        fmt = rng.choice(["ascii", "binary"])
        types = [rng.choice(["F", "F8"])] * len(names)
    c = Cloud(names, types, data.copy(), fmt)
    labels = [f"{'ply' if ply else 'pcd'} {fmt}{' normals' if with_normals else ''}"]
    garbage: list[str] = []
    risky = False
    raw: bytes | None = None
    options: dict[str, Any] = {}
    for _ in range(count := pick_mutations(rng)):
        op = rng.random()
        if op < 0.3:
            label, bad = cloud_data_mutation(rng, c)
        elif op < 0.75:
            label, bad, heavy = (ply_header_mutation if ply else pcd_header_mutation)(rng, c)
            risky = risky or heavy
        elif op < 0.85 and c.fmt == "ascii" and len(c.data):
            cell = rng.choice(
                ["nan", "inf", "-inf", "abc", "1e400", "", "1,5", "0x1p3", "1e-400", "NaN"]
            )
            r, j = rng.randrange(len(c.data)), rng.randrange(c.data.shape[1])
            c.ascii_cells[(r, j)] = cell
            label, bad = f"ascii cell {r},{j} = {cell!r}", None
        elif op < 0.92:
            key = rng.choice(["k", "k", "viewpoint"])
            if key == "k":
                options["k"] = rng.choice([0, 1, 2, 3, 10**6, -1, 2**63])
                bad = None
            else:
                options["viewpoint"] = rng.choice(
                    [
                        [np.nan, 0, 0],
                        [0, 0],
                        [0, 0, 1e300],
                        [0, 0, 0.01],
                        [[0, 0, 1]],
                        [np.inf, 0, 0],
                    ]
                )
                finite = np.all(np.isfinite(np.asarray(options["viewpoint"], float)))
                bad = None if finite or with_normals else "non-finite viewpoint= option"
            label = f"option {key}={options[key]!r}"
        elif with_normals and op < 0.96:
            which = rng.choice(["zero", "NaN", "non-unit x 7", "inward"])
            cols = [i for i, name in enumerate(c.names) if name[0] == "n"][:3]
            if which == "zero":
                c.data[:, cols] = 0.0
            elif which == "NaN":
                c.data[:, cols] = np.nan
            elif which == "inward":
                c.data[:, cols] *= -1
            else:
                c.data[:, cols] *= 7
            label = f"normals {which}"
            bad = f"normals {which}" if which in ("zero", "NaN") else None
        else:
            raw, label = mutate_bytes(rng, ply_bytes(c) if ply else pcd_bytes(c))
            bad = None
        labels.append(label)
        if bad:
            garbage.append(bad)
    path = work / ("cloud.ply" if ply else "cloud.pcd")
    if raw is None and ply and rng.random() < 0.15:
        raw, label = mutate_bytes(rng, plyfile_bytes(P, rng.random() < 0.5))
        labels = ["ply written by plyfile", label]
        garbage.clear()
    if raw is None:
        if rng.random() < 0.15:
            c.cut = rng.randrange(max(1, len(ply_bytes(c) if ply else pcd_bytes(c))))
            labels.append(f"data cut at {c.cut}")
        elif rng.random() < 0.08:
            c.tail += bytes(rng.randrange(256) for _ in range(rng.randint(1, 40)))
            labels.append("junk after the data")
            if not ply:
                garbage.append("junk after the data")
        raw = ply_bytes(c) if ply else pcd_bytes(c)
    write(path, raw)
    return Case(
        "cloud",
        index,
        "; ".join(labels),
        [("read_input", lambda: read_input(path, **options))],
        [("read_cloud+segment", lambda _: segment(read_cloud(path, **options)))],
        risky=risky,
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 4: meshes (.stl .obj .off .ply)


@dataclass
class MeshFile:
    """A mesh before it is written: vertices, faces (index lists, any values) and tweaks."""

    vertices: np.ndarray
    faces: list[list[Any]]
    fmt: str  # stl, stlb, obj, off, ply, plyb
    declared_vertices: int | None = None
    declared_faces: int | None = None
    header: str = ""
    cells: dict[int, str] = field(default_factory=dict)  # vertex row -> replacement text


def mesh_bytes(m: MeshFile) -> bytes:
    V, F = m.vertices, m.faces
    nv = len(V) if m.declared_vertices is None else m.declared_vertices
    nf = len(F) if m.declared_faces is None else m.declared_faces

    def vrow(i: int, row: np.ndarray) -> str:
        return m.cells.get(i, " ".join(repr(float(x)) for x in row))

    if m.fmt == "stl":
        out = ["solid fuzz"]
        for face in F:
            out += ["facet normal 0 0 0", "outer loop"]
            for j in face:
                idx = j if isinstance(j, int) and -len(V) <= j < len(V) else 0
                out.append(f"vertex {vrow(idx, V[idx]) if len(V) else '0 0 0'}")
            out += ["endloop", "endfacet"]
        out.append("endsolid fuzz")
        return (m.header + "\n".join(out) + "\n").encode("latin-1")
    if m.fmt == "stlb":
        head = (m.header.encode("latin-1") + b"\0" * 80)[:80]
        body = b""
        for face in F:
            tri = [
                V[j] if isinstance(j, int) and -len(V) <= j < len(V) else (0, 0, 0)
                for j in face[:3]
            ]
            while len(tri) < 3:
                tri.append((0.0, 0.0, 0.0))
            with np.errstate(all="ignore"):
                body += np.array([(0, 0, 0), *tri], "<f4").tobytes() + b"\0\0"
        return head + struct.pack("<I", nf & 0xFFFFFFFF) + body
    if m.fmt == "obj":
        lines = [m.header.rstrip("\n")] if m.header else []
        lines += [f"v {vrow(i, v)}" for i, v in enumerate(V)]
        lines += [
            "f " + " ".join(str(j + 1) if isinstance(j, int) else str(j) for j in f) for f in F
        ]
        return ("\n".join(lines) + "\n").encode("latin-1")
    if m.fmt == "off":
        lines = [m.header.rstrip("\n") or "OFF", f"{nv} {nf} 0"]
        lines += [vrow(i, v) for i, v in enumerate(V)]
        lines += [f"{len(f)} " + " ".join(str(j) for j in f) for f in F]
        return ("\n".join(lines) + "\n").encode("latin-1")
    binary = m.fmt == "plyb"
    head = [
        "ply",
        "format binary_little_endian 1.0" if binary else "format ascii 1.0",
        f"element vertex {nv}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {nf}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    text = "\n".join(head) + "\n"
    if binary:
        body = b""
        with np.errstate(all="ignore"):
            body += V.astype("<f4").tobytes()
        for f in F:
            ints = [j if isinstance(j, int) else 0 for j in f]
            body += (
                struct.pack("<B", len(ints) % 256) + np.array(ints, "<i8").astype("<i4").tobytes()
            )
        return text.encode() + body
    rows = [vrow(i, v) for i, v in enumerate(V)]
    rows += [f"{len(f)} " + " ".join(str(j) for j in f) for f in F]
    return (text + "\n".join(rows) + "\n").encode("latin-1")


def mesh_mutation(rng: random.Random, m: MeshFile) -> tuple[str, str | None, bool]:
    """Change ``m`` in place: (label, garbage, risky)."""
    n = len(m.vertices)
    op = rng.randrange(22)
    if op == 0 and n:
        m.vertices[rng.randrange(n), rng.randrange(3)] = np.nan
        return "one NaN vertex coordinate", None, False
    if op == 1:
        m.vertices[:] = np.nan
        return "all vertices NaN", None, False
    if op == 2 and n:
        m.vertices[rng.randrange(n)] = np.inf
        return "one vertex at inf", None, False
    if op == 3:
        factor = rng.choice([1e3, 1e6, 1e30, 1e300])
        m.vertices *= factor
        return f"scaled by {factor:g}", None, True
    if op == 4:
        m.vertices *= 1e-9
        return "scaled by 1e-9", None, False
    if op == 5:
        m.vertices[:, 2] = 0.0
        return "flat (all z = 0)", None, False
    if op == 6:
        m.vertices[:] = m.vertices[0]
        return "all vertices identical", None, False
    if op == 7 and m.faces:
        face = rng.choice(m.faces)
        face[rng.randrange(len(face))] = rng.choice([n, n + 5, 2**31, 10**12, -n - 2])
        return "face index out of range", None, False
    if op == 8 and m.faces:
        face = rng.choice(m.faces)
        face[0] = rng.choice(["1.5", "x", "-0", "1e3", "nan"])
        return f"face index {face[0]!r}", None, False
    if op == 9 and m.faces:
        m.faces[rng.randrange(len(m.faces))] = rng.choice(
            [[0, 1], [0], [], list(range(min(n, 8))) * 12]
        )
        return "face with a bad vertex count", None, False
    if op == 10:
        m.faces = []
        return "no faces", None, False
    if op == 11:
        m.faces = m.faces[:1]
        return "a single triangle", None, False
    if op == 12 and m.faces:
        m.faces.pop(rng.randrange(len(m.faces)))
        return "one face removed (open mesh)", None, False
    if op == 13:
        m.faces = [f[::-1] for f in m.faces]
        return "faces inverted", None, False
    if op == 14:
        m.vertices[:, 2] += rng.choice([1.0, -1.0, 100.0])
        return "not on the table", None, False
    if op == 15:
        m.declared_vertices = rng.choice([n + 3, max(n - 1, 0), -1, 2**31, 10**12])
        m.declared_faces = rng.choice([None, 2**32 - 1, 10**9])
        return f"declared counts {m.declared_vertices}/{m.declared_faces}", None, True
    if op == 16:
        m.header = rng.choice(
            [
                "solid but binary",
                "mtllib /etc/passwd\nusemtl x\n",
                "mtllib ../../../../missing.mtl\n",
                "# \xff\xfe latin-1\n",
                "COFF",
                "NOFF",
                "OFF 3",
                "o first\ng part\n",
            ]
        )
        return f"header {m.header.strip()[:20]!r}", None, False
    if op == 17 and n:
        m.cells[rng.randrange(n)] = rng.choice(
            ["a b c", "1 2", "1 2 3 4 5", "1e400 0 0", "nan nan nan", ""]
        )
        return f"vertex text {next(iter(m.cells.values()))!r}", None, False
    if op == 18:
        copy = m.vertices + np.array([0.1, 0.0, 0.0])
        m.faces = [*m.faces, *([j + n for j in f if isinstance(j, int)] for f in m.faces)]
        m.vertices = np.vstack([m.vertices, copy])
        return "two disjoint boxes", None, False
    if op == 19:
        m.vertices = m.vertices[:, :2]
        m.vertices = np.hstack([m.vertices, np.zeros((len(m.vertices), 1))])
        return "z dropped", None, False
    if op == 20 and m.faces:
        m.faces = [[f[0], f[0], f[0]] for f in m.faces]
        return "degenerate faces", None, False
    m.vertices[:, 0] *= 1e4
    return "needle 400 m long", None, True


def build_mesh(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.segmentation import segment
    from preshape.sensing.readers import read_input

    box = box_mesh()
    fmt = rng.choice(["stl", "stlb", "obj", "off", "ply", "plyb"])
    m = MeshFile(np.array(box.vertices, float), [list(map(int, f)) for f in box.faces], fmt)
    labels = [fmt]
    garbage: list[str] = []
    risky = False
    raw: bytes | None = None
    if rng.random() < 0.2:
        raw, label = mutate_bytes(rng, mesh_bytes(m))
        labels.append(label)
    else:
        for _ in range(count := pick_mutations(rng)):
            label, bad, heavy = mesh_mutation(rng, m)
            labels.append(label)
            risky = risky or heavy
            if bad:
                garbage.append(bad)
        raw = mesh_bytes(m)
    suffix = {"stl": ".stl", "stlb": ".stl", "obj": ".obj", "off": ".off"}.get(fmt, ".ply")
    if rng.random() < 0.05:
        suffix = rng.choice([".glb", ".gltf"])
        labels.append(f"written as {suffix}")
    path = write(work / f"mesh{suffix}", raw)
    return Case(
        "mesh",
        index,
        "; ".join(labels),
        [("read_input", lambda: read_input(path))],
        [("segment", lambda scans: segment(scans))],
        risky=risky,
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 5: hand files (.toml, .json)

HAND_RULES = TreeRules(
    optional=frozenset({"description", "pivot", "coupling", "finger1", "finger2", "thumb"}),
    ignore=frozenset({"description"}),
)


def base_hand() -> dict[str, Any]:
    if "hand" not in _CACHE:
        from preshape.hand import hand_to_dict, load_hand

        _CACHE["hand"] = hand_to_dict(load_hand("paper"))
    return copy_tree(_CACHE["hand"])


def hand_semantic(rng: random.Random, hand: dict[str, Any]) -> tuple[str, str | None]:
    """A mutation that keeps the types but breaks a rule of the description."""
    digit = rng.randrange(3)
    link = rng.randrange(3)

    def two_link(h: dict[str, Any]) -> None:
        h["joints"] = [h["joints"][0], {"name": "distal", "lower": 0.0, "upper": 1.5}]
        for d in h["digits"]:
            d["links"] = d["links"][:2]

    def cycle(h: dict[str, Any]) -> None:
        h["joints"][1]["coupling"] = {"driver": "distal", "ratio": 1.5, "offset": 0.0}

    def fourth(h: dict[str, Any]) -> None:
        extra = copy_tree(h["digits"][1])
        extra["name"] = "finger3"
        h["digits"].append(extra)

    def one_link(h: dict[str, Any]) -> None:
        for d in h["digits"]:
            d["links"] = d["links"][:1]

    options: list[tuple[str, Callable[[dict[str, Any]], Any], bool]] = [
        ("joints[0] lower above upper", lambda h: h["joints"][0].update(lower=3.0), True),
        ("joints[1] upper 100 rad", lambda h: h["joints"][1].update(upper=100.0), True),
        (
            "joints[1] lower = upper",
            lambda h: h["joints"][1].update(lower=h["joints"][1]["upper"]),
            False,
        ),
        (
            "coupling drives itself",
            lambda h: h["joints"][2]["coupling"].update(driver="distal"),
            True,
        ),
        (
            "coupling driver unknown",
            lambda h: h["joints"][2]["coupling"].update(driver="wrist"),
            True,
        ),
        (
            "coupling driver proximal",
            lambda h: h["joints"][2]["coupling"].update(driver="proximal"),
            False,
        ),
        ("coupling cycle", cycle, True),
        ("coupling ratio 1e6", lambda h: h["joints"][2]["coupling"].update(ratio=1e6), False),
        (
            "coupling on the proximal joint",
            lambda h: h["joints"][0].update(
                coupling={"driver": "middle", "ratio": 1.0, "offset": 0.0}
            ),
            True,
        ),
        ("abduction lower above upper", lambda h: h["abduction"].update(lower=1.0), True),
        ("abduction sign 2", lambda h: h["abduction"]["digits"].update(finger1=2), True),
        ("abduction sign 0", lambda h: h["abduction"]["digits"].update(finger1=0), True),
        ("abduction sign 1.0", lambda h: h["abduction"]["digits"].update(finger1=1.0), False),
        ("abduction of an unknown digit", lambda h: h["abduction"]["digits"].update(pinky=1), True),
        ("two digits", lambda h: h["digits"].pop(), True),
        ("four digits", fourth, True),
        ("duplicate digit names", lambda h: h["digits"][1].update(name="thumb"), True),
        ("thumb not a digit", lambda h: h.update(thumb="pinky"), True),
        ("link counts differ", lambda h: h["digits"][digit]["links"].pop(), True),
        ("one link per digit", one_link, True),
        ("two-link hand", two_link, False),
        (
            "four joints",
            lambda h: h["joints"].insert(1, {"name": "extra", "lower": 0.0, "upper": 1.0}),
            True,
        ),
        ("joints out of order", lambda h: h["joints"].reverse(), True),
        ("link length 0", lambda h: h["digits"][digit]["links"][link].update(length=0.0), True),
        (
            "link length -0.01",
            lambda h: h["digits"][digit]["links"][link].update(length=-0.01),
            True,
        ),
        ("link length 5 m", lambda h: h["digits"][digit]["links"][link].update(length=5.0), True),
        ("link radius 0", lambda h: h["digits"][digit]["links"][link].update(radius=0.0), True),
        ("link radius -1", lambda h: h["digits"][digit]["links"][link].update(radius=-1.0), True),
        ("tip radius 0", lambda h: h["digits"][digit].update(tip_radius=0.0), True),
        ("direction zero", lambda h: h["digits"][digit].update(direction=[0.0, 0.0, 0.0]), True),
        (
            "direction along the palm normal",
            lambda h: h["digits"][digit].update(direction=[0.0, 0.0, 1.0]),
            True,
        ),
        (
            "direction not unit",
            lambda h: h["digits"][digit].update(direction=[2.0, 0.0, 0.0]),
            False,
        ),
        (
            "direction inward",
            lambda h: h["digits"][digit].update(
                direction=[-d for d in h["digits"][digit]["direction"]]
            ),
            False,
        ),
        ("base 1 km away", lambda h: h["digits"][digit].update(base=[1000.0, 0.0, 0.0]), False),
        (
            "base off the palm plane",
            lambda h: h["digits"][digit].update(base=[0.0, 0.0, 0.05]),
            False,
        ),
        (
            "all bases equal",
            lambda h: [d.update(base=[0.0, 0.0, 0.0], pivot=[0.0, 0.0, 0.0]) for d in h["digits"]],
            False,
        ),
        ("empty name", lambda h: h.update(name=""), False),
        ("name with a newline", lambda h: h.update(name="a\nb"), False),
    ]
    label, apply, bad = rng.choice(options)
    apply(hand)
    return label, label if bad else None


def build_hand(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.hand import (
        aperture_range,
        hand_from_dict,
        hand_to_dict,
        load_hand,
        solve_preshape,
    )

    hand: Any = base_hand()
    toml = rng.random() < 0.4
    labels = ["toml" if toml else "json"]
    garbage: list[str] = []
    data: bytes | None = None
    op = rng.random()
    if op < 0.45:
        for _ in range(count := pick_mutations(rng)):
            hand, label, bad = mutate_tree(rng, hand, rules=HAND_RULES)
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.85:
        for _ in range(count := pick_mutations(rng)):
            label, bad = hand_semantic(rng, hand)
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.97:
        text = toml_text(hand) if toml else json_text(hand)
        data, label = encoding_mutation(rng, text)
        labels.append(label)
    else:
        hand = rng.choice([[hand], "paper", 3, None])
        labels.append(f"top level {type(hand).__name__}")
    if data is None:
        data = (toml_text(hand) if toml else json_text(hand)).encode("utf-8", "surrogatepass")
    path = write(work / ("hand.toml" if toml else "hand.json"), data)

    def exercise(h: Any) -> Any:
        again = hand_from_dict(hand_to_dict(h))
        aperture_range(again, "lateral")
        return solve_preshape(again, "precision", aperture=0.05)

    return Case(
        "hand",
        index,
        "; ".join(labels),
        [("load_hand", lambda: load_hand(path))],
        [("hand_to_dict+solve_preshape", exercise)],
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 6: plan files (preshape.plan/1)

PLAN_RULES = TreeRules(
    optional=frozenset({"description", "coupling", "pivot", "T_world_object", "min_friction"}),
    variable=frozenset({"grasps", "failures", "features"}),
    ignore=frozenset({"description", "trajectories", "reason", "source"}),
    required=frozenset(
        {
            "schema",
            "input",
            "hand",
            "task",
            "wrist_error",
            "features",
            "grasps",
            "strategy",
            "joints",
            "wrist_pose",
            "contacts",
            "digit_features",
            "preshape",
            "expanded",
            "grasp",
            "thumb",
            "finger1",
            "finger2",
            "matrix",
            "point",
            "normal",
            "feature",
            "id",
            "kind",
        }
    ),
)
_PLAN_LOCK = threading.Lock()


def base_plan() -> dict[str, Any]:
    """The plan ``preshape plan cuboid --task lateral`` writes (made once per run)."""
    with _PLAN_LOCK:
        if "plan" not in _CACHE:
            with tempfile.TemporaryDirectory(prefix="preshape-fuzz-plan-") as tmp:
                status, _, err, _ = run_cli(
                    ["plan", "cuboid", "--task", "lateral", "--out", str(Path(tmp) / "out")],
                    Path(tmp),
                )
                if status != 0:
                    raise RuntimeError(f"preshape plan cuboid failed ({status}): {err[-500:]}")
                _CACHE["plan"] = json.loads((Path(tmp) / "out" / "plan.json").read_text())
    return copy_tree(_CACHE["plan"])


def plan_semantic(rng: random.Random, plan: dict[str, Any]) -> tuple[str, str | None]:
    """A mutation that keeps the plan well-typed but makes it nonsense (or, rarely, not)."""
    g = rng.randrange(len(plan["grasps"])) if plan["grasps"] else 0
    grasp = plan["grasps"][g] if plan["grasps"] else {}
    stage = rng.choice(["preshape", "expanded", "grasp"])
    role = rng.choice(["thumb", "finger1", "finger2"])
    upper = [j["upper"] for j in plan["hand"]["joints"]]
    T = np.array(grasp["wrist_pose"]["matrix"]) if grasp else np.eye(4)

    def joints(value: Any) -> Callable[[dict[str, Any]], None]:
        return lambda _: grasp["joints"][stage].__setitem__(role, value)

    options: list[tuple[str, Callable[[dict[str, Any]], Any], bool]] = [
        ("joint list of 2", joints([0.1, 0.2]), True),
        ("joint list of 4", joints([0.1, 0.2, 0.3, 0.4]), True),
        ("empty joint list", joints([]), True),
        ("joints above the limits", joints([u + 0.5 for u in upper]), True),
        ("joints 100 rad", joints([100.0] * len(upper)), True),
        ("joints -1 rad", joints([-1.0] * len(upper)), True),
        ("coupling violated", joints([0.1, 0.5, 1.0]), True),
        (
            "abduction 100 rad",
            lambda _: grasp["joints"][stage].__setitem__("abduction", 100.0),
            True,
        ),
        ("digit feature 99", lambda _: grasp["digit_features"].__setitem__(role, 99), True),
        ("digit feature -1", lambda _: grasp["digit_features"].__setitem__(role, -1), True),
        ("contact feature 99", lambda _: grasp["contacts"][0].__setitem__("feature", 99), True),
        ("contact link 7", lambda _: grasp["contacts"][0].__setitem__("link", 7), True),
        ("contact digit pinky", lambda _: grasp["contacts"][0].__setitem__("digit", "pinky"), True),
        (
            "contact normal zero",
            lambda _: grasp["contacts"][0].__setitem__("normal", [0.0, 0.0, 0.0]),
            True,
        ),
        (
            "duplicate contacts",
            lambda _: grasp["contacts"].__setitem__(1, copy_tree(grasp["contacts"][0])),
            True,
        ),
        (
            "negative wrist_error",
            lambda p: p.__setitem__("wrist_error", [-0.01, -0.01, -0.01]),
            True,
        ),
        ("wrist_error of 2", lambda p: p.__setitem__("wrist_error", [0.01, 0.01]), True),
        (
            "negative leeway wrist_error",
            lambda _: grasp["leeway"].__setitem__("wrist_error", [-1.0, 0.0, 0.0]),
            True,
        ),
        ("negative epsilon", lambda _: grasp["quality"].__setitem__("epsilon", -0.5), True),
        (
            "negative min_friction",
            lambda _: grasp["quality"].__setitem__("min_friction", -1.0),
            True,
        ),
        ("negative friction", lambda _: grasp["quality"].__setitem__("friction", -0.5), True),
        (
            "force_closure 'yes'",
            lambda _: grasp["quality"].__setitem__("force_closure", "yes"),
            True,
        ),
        ("negative timing", lambda p: p["timings"].__setitem__("planning", -3.0), True),
        ("timings of strings", lambda p: p.__setitem__("timings", {"total": "fast"}), True),
        ("negative closure", lambda _: grasp["closure"].__setitem__("actual", -0.05), True),
        ("negative clearance", lambda _: grasp["leeway"].__setitem__("clearance", -1.0), False),
        ("task hook", lambda p: p.__setitem__("task", "hook"), False),
        ("task unknown", lambda p: p.__setitem__("task", "juggle"), True),
        ("strategy unknown", lambda _: grasp.__setitem__("strategy", "Lateral-Sideways"), True),
        (
            "strategy and preshape disagree",
            lambda _: grasp.__setitem__("preshape", "precision"),
            True,
        ),
        ("trajectory unknown", lambda _: grasp.__setitem__("trajectory", "spiral"), True),
        (
            "wrist matrix mirrored",
            lambda _: grasp["wrist_pose"].__setitem__(
                "matrix", (T @ np.diag([-1.0, 1, 1, 1])).tolist()
            ),
            True,
        ),
        (
            "wrist matrix scaled",
            lambda _: grasp["wrist_pose"].__setitem__(
                "matrix", (T @ np.diag([2.0, 2, 2, 1])).tolist()
            ),
            True,
        ),
        (
            "wrist matrix 3x3",
            lambda _: grasp["wrist_pose"].__setitem__("matrix", T[:3, :3].tolist()),
            True,
        ),
        (
            "quaternion zero",
            lambda _: grasp["wrist_pose"].__setitem__("quaternion_wxyz", [0.0, 0.0, 0.0, 0.0]),
            True,
        ),
        (
            "quaternion disagrees",
            lambda _: grasp["wrist_pose"].__setitem__("quaternion_wxyz", [1.0, 0.0, 0.0, 0.0]),
            True,
        ),
        (
            "position disagrees",
            lambda _: grasp["wrist_pose"].__setitem__("position", [5.0, 5.0, 5.0]),
            True,
        ),
        (
            "T_world_object mirrored",
            lambda p: p["input"].__setitem__("T_world_object", np.diag([1.0, -1, 1, 1]).tolist()),
            True,
        ),
        ("T_world_object null", lambda p: p["input"].__setitem__("T_world_object", None), False),
        ("n_points negative", lambda p: p["input"].__setitem__("n_points", -5), True),
        ("n_views 0", lambda p: p["input"].__setitem__("n_views", 0), True),
        (
            "feature normal zero",
            lambda p: p["features"][0].__setitem__("normal", [0.0, 0.0, 0.0]),
            True,
        ),
        ("feature area negative", lambda p: p["features"][0].__setitem__("area", -1.0), True),
        ("feature kind blob", lambda p: p["features"][0].__setitem__("kind", "blob"), True),
        (
            "duplicate feature ids",
            lambda p: p["features"][1].__setitem__("id", p["features"][0]["id"]),
            True,
        ),
        ("no features but grasps", lambda p: p.__setitem__("features", []), True),
        ("no grasps", lambda p: p.__setitem__("grasps", []), False),
        ("schema preshape.plan/2", lambda p: p.__setitem__("schema", "preshape.plan/2"), True),
        (
            "hand link length -1",
            lambda p: p["hand"]["digits"][0]["links"][0].__setitem__("length", -1.0),
            True,
        ),
        ("hand replaced by a name", lambda p: p.__setitem__("hand", "paper"), False),
        (
            "failure with feature 99",
            lambda p: p["failures"].append(
                {"thumb": 99, "finger1": 0, "finger2": 1, "reason": "x"}
            ),
            True,
        ),
        ("aperture_plane_z 1e6", lambda _: grasp.__setitem__("aperture_plane_z", 1e6), True),
        ("grasps reversed", lambda p: p["grasps"].reverse(), False),
    ]
    label, apply, bad = rng.choice(options)
    apply(plan)
    return label, label if bad else None


def build_plan(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.planning.planfile import read_plan

    plan: Any = base_plan()
    labels: list[str] = []
    garbage: list[str] = []
    data: bytes | None = None
    op = rng.random()
    if op < 0.4:
        for _ in range(count := pick_mutations(rng)):
            plan, label, bad = mutate_tree(rng, plan, rules=PLAN_RULES)
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.88:
        for _ in range(count := pick_mutations(rng)):
            before = copy_tree(plan)
            try:
                label, bad = plan_semantic(rng, plan)
            except (KeyError, IndexError, TypeError, AttributeError):
                plan = before  # an earlier mutation removed what this one changes
                continue
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.98:
        data, label = encoding_mutation(rng, json_text(plan))
        labels.append(label)
    else:
        plan = rng.choice([[plan], "plan", 3, None])
        labels.append(f"top level {type(plan).__name__}")
    if data is None:
        data = json_text(plan).encode("utf-8", "surrogatepass")
    path = write(work / "plan.json", data)
    return Case(
        "plan",
        index,
        "; ".join(labels),
        [("read_plan", lambda: read_plan(path))],
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 7: object manifests (manifest.json beside the meshes)


def stl_bytes() -> bytes:
    if "stl" not in _CACHE:
        _CACHE["stl"] = box_mesh().export(file_type="stl")
    data: bytes = _CACHE["stl"]
    return data


MASSES: list[tuple[str, Any, bool]] = [
    ("'heavy'", "heavy", True),
    ("[1]", [1], True),
    ("10**400", Raw(BIG_INT), True),
    ("1e400", Raw("1e400"), True),
    ("NaN", Raw("NaN"), True),
    ("-1", -1, True),
    ("0", 0, True),
    ("-0.0", -0.0, True),
    ("true", True, True),
    ("'0.1'", "0.1", True),
    ("null", None, False),
    ("1e-30", 1e-30, False),
    ("1e30", 1e30, False),
    ("2", 2, False),
    ("{}", {}, True),
    ("deep nesting", Raw("[" * DEEP + "]" * DEEP), True),
]


def manifest_paths(folder: Path) -> list[tuple[str, Any, str | None]]:
    """Mesh or collision paths: (label, value, garbage reason when accepted)."""
    outside = folder.parent / "outside.stl"
    return [
        ("../outside.stl", "../outside.stl", "a path outside the folder"),
        ("absolute outside", str(outside), "an absolute path outside the folder"),
        ("absolute inside", str(folder / "box.stl"), None),
        ("/etc/hostname", "/etc/hostname", "an absolute path outside the folder"),
        ("sub/../box.stl", "sub/../box.stl", None),
        ("sub/../../outside.stl", "sub/../../outside.stl", "a path outside the folder"),
        ("symlink to outside", "link.stl", "a symbolic link out of the folder"),
        ("empty", "", "an empty path"),
        (".", ".", "the folder itself"),
        ("sub (a folder)", "sub", "a folder as the mesh"),
        ("missing.stl", "missing.stl", "a missing file"),
        ("NUL byte", "box.stl\x00.txt", "a path with a NUL byte"),
        ("300-character name", "a" * 300 + ".stl", "an impossible file name"),
        ("~/box.stl", "~/box.stl", "a missing file"),
        ("backslashes", "sub\\box2.stl", None),
        ("URL", "http://example.invalid/box.stl", "a URL"),
        ("file URL", f"file://{outside}", "a URL"),
        ("number", 5, "a number as a path"),
        ("list", ["box.stl"], "a list as a path"),
        ("surrogate", Raw('"\\udc80.stl"'), "a lone surrogate in a path"),
        ("inside sub", "sub/box2.stl", None),
    ]


def build_manifest(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.bench.objects import folder_objects
    from preshape.sim.objects import load_object

    folder = work / "objects"
    (folder / "sub").mkdir(parents=True, exist_ok=True)
    write(folder / "box.stl", stl_bytes())
    write(folder / "sub" / "box2.stl", stl_bytes())
    write(work / "outside.stl", stl_bytes())
    with contextlib.suppress(FileExistsError):
        (folder / "link.stl").symlink_to(work / "outside.stl")
    entry: dict[str, Any] = {"mesh": "box.stl", "mass_kg": 0.1}
    if rng.random() < 0.3:
        entry = {"name": "box", "mesh": "box.stl", "collision": "box.stl", "mass_kg": 0.1}
    doc: Any = {"objects": [entry]}
    labels: list[str] = []
    garbage: list[str] = []
    data: bytes | None = None
    calls: frozenset[str] | None = None
    op = rng.random()
    if op < 0.3:
        label, value, bad = rng.choice(MASSES)
        entry["mass_kg"] = value
        labels.append(f"mass_kg {label}")
        if bad:
            garbage.append(f"mass_kg {label}")
    elif op < 0.6:
        key = rng.choice(["mesh", "mesh", "collision"])
        label, value, bad = rng.choice(manifest_paths(folder))
        entry[key] = value
        labels.append(f"{key} {label}")
        if bad:
            garbage.append(f"{key} is {bad}")
        if key == "mesh":
            calls = frozenset({"folder_objects"})  # load_object(box.stl) does not use the entry
    elif op < 0.75:
        label, value, bad = rng.choice(
            [
                ("objects empty", {"objects": []}, False),
                ("objects an object", {"objects": entry}, True),
                ("objects a string", {"objects": "box.stl"}, True),
                ("objects [5]", {"objects": [5]}, True),
                ("objects nested list", {"objects": [[entry]]}, True),
                ("entry without mesh", {"objects": [{"mass_kg": 0.1}]}, True),
                ("name 5", {"objects": [{**entry, "name": 5}]}, True),
                ("name empty", {"objects": [{**entry, "name": ""}]}, True),
                (
                    "duplicate names",
                    {"objects": [{**entry, "name": "a"}, {"mesh": "sub/box2.stl", "name": "a"}]},
                    True,
                ),
                (
                    "same mesh twice, two masses",
                    {"objects": [entry, {**entry, "mass_kg": 5.0}]},
                    True,
                ),
                (
                    "two objects",
                    {"objects": [entry, {"mesh": "sub/box2.stl", "mass_kg": 0.2}]},
                    False,
                ),
                ("no objects key", {"items": [entry]}, True),
                ("top-level list", [entry], True),
                ("top-level string", "box.stl", True),
                ("extra keys", {"objects": [{**entry, "colour": "red"}], "version": 3}, False),
                ("collision null", {"objects": [{**entry, "collision": None}]}, False),
                (
                    "parent manifest",
                    {"objects": [{"mesh": "objects/box.stl", "mass_kg": -3}]},
                    True,
                ),
            ]
        )
        doc = value
        labels.append(label)
        if label == "duplicate names":
            calls = frozenset({"folder_objects"})
        if label == "parent manifest":
            write(work / "manifest.json", json_text(doc))
            doc = None
            calls = frozenset({"load_object"})
        if bad:
            garbage.append(label)
    elif op < 0.88:
        for _ in range(count := pick_mutations(rng)):
            doc, label, bad = mutate_tree(
                rng,
                doc,
                rules=TreeRules(
                    optional=frozenset({"name", "collision", "mass_kg"}),
                    variable=frozenset({"objects"}),
                ),
            )
            if ".mesh" in label or ".name" in label or ": one more item" in label:
                calls = frozenset({"folder_objects"})
            labels.append(label)
            if bad:
                garbage.append(bad)
    else:
        data, label = encoding_mutation(rng, json_text(doc))
        labels.append(label)
    if doc is not None or data is not None:
        raw = data if data is not None else json_text(doc).encode("utf-8", "surrogatepass")
        write(folder / "manifest.json", raw)
    return Case(
        "manifest",
        index,
        "; ".join(labels),
        [
            ("load_object", lambda: load_object(folder / "box.stl")),
            ("folder_objects", lambda: folder_objects(folder)),
        ],
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[folder / "manifest.json"],
        garbage_calls=calls,
    )


# ---------------------------------------------------------------------------------------------
# Family 8: grasp quality contacts (preshape quality FILE)

QUALITY_RULES = TreeRules(variable=frozenset({"contacts"}))


def base_contacts(rng: random.Random) -> dict[str, Any]:
    """Three or four contacts on the faces of the box (outward normals)."""
    contacts = [
        {"point": [0.02, 0.0, 0.01], "normal": [1.0, 0.0, 0.0]},
        {"point": [-0.02, 0.006, 0.01], "normal": [-1.0, 0.0, 0.0]},
        {"point": [-0.02, -0.006, 0.01], "normal": [-1.0, 0.0, 0.0]},
    ]
    if rng.random() < 0.4:
        contacts.append({"point": [0.0, 0.015, 0.012], "normal": [0.0, 1.0, 0.0]})
    return {"contacts": contacts}


def quality_semantic(rng: random.Random, doc: dict[str, Any]) -> tuple[str, str | None]:
    contacts = doc["contacts"]
    i = rng.randrange(len(contacts)) if contacts else 0

    def many(h: dict[str, Any]) -> None:
        gen = np.random.default_rng(rng.randrange(2**32))
        normals = gen.normal(size=(30, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        h["contacts"] = [{"point": (0.02 * n).tolist(), "normal": n.tolist()} for n in normals]

    def setp(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
        return lambda h: h["contacts"][i].__setitem__(key, value) if h["contacts"] else None

    def all_points(value: Any) -> Callable[[dict[str, Any]], None]:
        return lambda h: [c.__setitem__("point", list(value)) for c in h["contacts"]]

    options: list[tuple[str, Callable[[dict[str, Any]], Any], bool]] = [
        ("no contacts", lambda h: h.__setitem__("contacts", []), True),
        ("one contact", lambda h: h.__setitem__("contacts", h["contacts"][:1]), True),
        ("two contacts", lambda h: h.__setitem__("contacts", h["contacts"][:2]), False),
        ("30 contacts on a sphere", many, False),
        ("identical points", all_points([0.0, 0.0, 0.01]), False),
        ("zero normal", setp("normal", [0.0, 0.0, 0.0]), True),
        ("normal 1e-300", setp("normal", [1e-300, 0.0, 0.0]), True),
        ("normal x 1e6", setp("normal", [1e6, 0.0, 0.0]), False),
        ("normal 1e300", setp("normal", [1e300, 1e300, 0.0]), False),
        (
            "normal inward",
            setp("normal", [-x for x in contacts[i]["normal"]] if contacts else [0, 0, 1]),
            False,
        ),
        ("point 1e300", setp("point", [1e300, 0.0, 0.0]), False),
        ("point 1e-300", setp("point", [1e-300, 0.0, 0.0]), False),
        ("point 1e150", setp("point", [1e150, 1e150, 1e150]), False),
        (
            "all points 1 km away",
            lambda h: [c["point"].__setitem__(0, c["point"][0] + 1000.0) for c in h["contacts"]],
            False,
        ),
        ("point of 2", setp("point", [0.0, 0.0]), True),
        ("normal of 4", setp("normal", [1.0, 0.0, 0.0, 0.0]), True),
        ("point of strings", setp("point", ["0", "0", "0"]), True),
        ("point of bools", setp("point", [True, False, False]), True),
        ("extra key", setp("force", 3), False),
        (
            "collinear points",
            lambda h: [
                c.__setitem__("point", [0.01 * k, 0.0, 0.0]) for k, c in enumerate(h["contacts"])
            ],
            False,
        ),
        (
            "all normals equal",
            lambda h: [c.__setitem__("normal", [0.0, 0.0, 1.0]) for c in h["contacts"]],
            False,
        ),
        (
            "contacts 1e-9 apart",
            lambda h: [
                c.__setitem__("point", [1e-9 * k, 0.0, 0.0]) for k, c in enumerate(h["contacts"])
            ],
            False,
        ),
    ]
    label, apply, bad = rng.choice(options)
    apply(doc)
    return label, label if bad else None


def build_quality(rng: random.Random, index: int, work: Path) -> Case:
    count = 1  # garbage is reported for single mutations only
    from preshape.cli.quality import read_contacts
    from preshape.quality import epsilon, force_closure, min_friction

    doc: Any = base_contacts(rng)
    labels: list[str] = [f"{len(doc['contacts'])} contacts"]
    garbage: list[str] = []
    data: bytes | None = None
    op = rng.random()
    if op < 0.4:
        for _ in range(count := pick_mutations(rng)):
            doc, label, bad = mutate_tree(rng, doc, rules=QUALITY_RULES)
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.88:
        for _ in range(count := pick_mutations(rng)):
            if not isinstance(doc, dict) or not isinstance(doc.get("contacts"), list):
                break
            try:
                label, bad = quality_semantic(rng, doc)
            except (KeyError, IndexError, TypeError, AttributeError):
                continue
            labels.append(label)
            if bad:
                garbage.append(bad)
    elif op < 0.97:
        data, label = encoding_mutation(rng, json_text(doc))
        labels.append(label)
    else:
        doc = rng.choice([doc["contacts"], "contacts", 3, None, {"contacts": None}])
        labels.append(f"top level {json_text(doc)[:20]}")
    if data is None:
        data = json_text(doc).encode("utf-8", "surrogatepass")
    path = write(work / "contacts.json", data)

    def measures(value: Any) -> Any:
        points, normals = value
        if len(points) < 2:
            raise GarbageError(f"{len(points)} contact(s) accepted (at least two needed)")
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
            raise GarbageError("non-finite points or normals returned")
        lengths = np.linalg.norm(normals, axis=1)
        if not np.allclose(lengths, 1.0, atol=1e-6):
            raise GarbageError(
                f"normals returned of length {lengths.min():.3g} to {lengths.max():.3g}"
            )
        min_friction(points, normals)
        force_closure(points, normals, mu=0.5)
        return epsilon(points, normals, mu=0.5)

    return Case(
        "quality",
        index,
        "; ".join(labels),
        [("read_contacts", lambda: read_contacts(Path(path)))],
        [("min_friction+force_closure+epsilon", measures)],
        garbage=("; ".join(garbage) or None) if count == 1 else None,
        files=[path],
    )


# ---------------------------------------------------------------------------------------------
# Family 9: the command line on malformed files of the other families

# (command, families whose files it takes, runs)
CLI_SLOTS: list[tuple[str, tuple[str, ...], int]] = [
    ("segment", ("scan", "depth", "cloud", "mesh"), 14),
    ("plan", ("scan", "depth", "cloud", "mesh"), 12),
    ("hand", ("hand",), 10),
    ("verify", ("plan",), 10),
    ("quality", ("quality",), 14),
]
assert sum(n for _, _, n in CLI_SLOTS) == CLI_RUNS


@dataclass
class CliCase:
    ident: str
    label: str
    args: list[str]
    cwd: Path


def cli_command(index: int) -> tuple[str, tuple[str, ...]]:
    for command, sources, runs in CLI_SLOTS:
        if index < runs:
            return command, sources
        index -= runs
    raise ValueError(f"cli case {index} beyond the {CLI_RUNS} runs")


def build_cli(seed: int, index: int, work: Path, cases: int) -> CliCase:
    """Pick a case of a source family (accepted by its reader or not, half and half, as an
    in-process call of the reader says) and make the command line that reads its file."""
    command, sources = cli_command(index)
    rng = case_rng(seed, "cli", index)
    family = rng.choice(sources)
    want_accepted = rng.random() < 0.5
    root = work / "cli" / str(index)
    chosen: Case | None = None
    for _ in range(12):
        candidate = build_case(seed, family, rng.randrange(cases), root)
        probe = Case(
            candidate.family, candidate.index, candidate.label, candidate.calls, [], candidate.risky
        )
        accepted = run_case(probe).status == "accepted"
        chosen = candidate
        if accepted == want_accepted:
            break
    assert chosen is not None
    target = str(chosen.files[0])
    out = str(root / "out")
    if command == "segment":
        args = ["segment", target] + (["--json"] if rng.random() < 0.5 else [])
    elif command == "plan":
        args = ["plan", target, "--task", rng.choice(["lateral", "precision"]), "--out", out]
    elif command == "hand":
        args = ["hand", "--hand", target]
        if rng.random() < 0.5:
            args += ["--task", "lateral", "--aperture", "0.06", "--json"]
    elif command == "verify":
        args = ["verify", target, "--object", "cuboid", "--trials", "1"]
    else:
        args = ["quality", target] + (["--json"] if rng.random() < 0.5 else [])
    return CliCase(f"cli:{index}", f"{command} on {chosen.ident} ({chosen.label[:80]})", args, root)


def cli_outcome(case: CliCase) -> tuple[Outcome, float]:
    status, _, err, seconds = run_cli(case.args, case.cwd)
    tail = [line for line in err.strip().splitlines() if line.strip()]
    last = tail[-1].strip() if tail else ""
    name = case.args[0]
    if status == -9:
        result = CallResult(name, "hang", "Timeout", f"over {CLI_SECONDS:g} s")
    elif "Traceback" in err or status not in (0, 2):
        etype = last.split(":", 1)[0] if ":" in last else f"exit {status}"
        message = last.split(":", 1)[1].strip() if ":" in last else last
        where = f"preshape {name} (exit status {status})"
        result = CallResult(name, "crash", etype, message[:300], where, err[-4000:])
    else:
        result = CallResult(name, "accepted" if status == 0 else "refused", "", last[:300])
    statuses = "accepted" if result.status == "accepted" else result.status
    outcome = Outcome(case.ident, case.label, statuses, [result])
    return outcome, seconds


# ---------------------------------------------------------------------------------------------
# Driver

BUILDERS: dict[str, Callable[[random.Random, int, Path], Case]] = {
    "scan": build_scan,
    "depth": build_depth,
    "cloud": build_cloud,
    "mesh": build_mesh,
    "hand": build_hand,
    "plan": build_plan,
    "manifest": build_manifest,
    "quality": build_quality,
}


def case_rng(seed: int, family: str, index: int) -> random.Random:
    return random.Random(f"{seed}/{family}/{index}")


def build_case(seed: int, family: str, index: int, work: Path) -> Case:
    folder = work / family / str(index)
    folder.mkdir(parents=True, exist_ok=True)
    return BUILDERS[family](case_rng(seed, family, index), index, folder)


def run_case(case: Case) -> Outcome:
    return execute_limited(case) if case.risky else execute(case)


@dataclass
class Tally:
    cases: int = 0
    refused: int = 0
    accepted: int = 0
    crashes: int = 0
    hangs: int = 0
    seconds: float = 0.0

    def add(self, status: str) -> None:
        self.cases += 1
        if status == "refused":
            self.refused += 1
        elif status == "accepted":
            self.accepted += 1
        elif status == "crash":
            self.crashes += 1
        else:
            self.hangs += 1


_NUMBER = re.compile(r"-?\d+(\.\d+)?(e[-+]?\d+)?")
Crashes = dict[tuple[str, ...], tuple[CallResult, list[str]]]
Garbage = dict[tuple[str, str], list[str]]


def signature(family: str, result: CallResult) -> tuple[str, ...]:
    message = re.sub(r"'[^']*/[^']*'", "<path>", result.message)
    return (family, result.name, result.etype, result.where, _NUMBER.sub("N", message)[:100])


def record(outcome: Outcome, family: str, work: str, crashes: Crashes, garbage: Garbage) -> None:
    for result in outcome.results:
        result.message = result.message.replace(work, "<tmp>")
        if result.status in ("crash", "hang"):
            crashes.setdefault(signature(family, result), (result, []))[1].append(outcome.ident)
    if outcome.garbage and outcome.accepted_by and outcome.status == "accepted":
        kind = re.sub(r"\[\d+\]", "[i]", outcome.garbage)
        key = (family, f"{kind} — accepted by {', '.join(outcome.accepted_by)}")
        garbage.setdefault(key, []).append(outcome.ident)


def show(ident: str, label: str, files: list[str], outcome: Outcome) -> None:
    print(f"case {ident}: {label}")
    print(f"  input: {' '.join(files)}")
    print(f"  status: {outcome.status}; accepted by: {', '.join(outcome.accepted_by) or '-'}")
    for result in outcome.results:
        print(f"  {result.name}: {result.status} {result.etype} {result.message[:300]}")
        if result.detail:
            print(result.detail)


def report(tallies: dict[str, Tally], crashes: Crashes, garbage: Garbage, verbose: bool) -> None:
    for family, t in tallies.items():
        print(
            f"{family}: cases {t.cases}, refused {t.refused}, accepted {t.accepted}, "
            f"crashes {t.crashes}, hangs {t.hangs}  ({t.seconds:.0f} s)"
        )
    print(f"\ndistinct crash signatures: {len(crashes)}")
    for key, (result, idents) in sorted(crashes.items()):
        print(
            f"  [{key[0]}] {key[1]}: {result.etype}: {result.message[:100]!r}\n"
            f"      at {result.where}; {len(idents)} case(s), rerun --only {idents[0]}"
        )
        if verbose and result.detail:
            print(result.detail)
    print(f"\naccepted garbage: {len(garbage)}")
    for (family, kind), idents in sorted(garbage.items()):
        print(f"  [{family}] {kind[:160]}; {len(idents)} case(s), e.g. {idents[0]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cases", type=int, default=300, help="cases per family")
    parser.add_argument("--only", default=None, help="FAMILY or FAMILY:CASE")
    parser.add_argument("--keep", type=Path, default=None, help="write the case files here")
    parser.add_argument("--jobs", type=int, default=2, help="CLI runs at once")
    parser.add_argument("--verbose", action="store_true", help="print every crash's traceback")
    parser.add_argument("--log", action="store_true", help="print one line per case")
    args = parser.parse_args(argv)

    families = list(FAMILIES)
    only_index: int | None = None
    if args.only:
        name, _, case = args.only.partition(":")
        if name not in families:
            parser.error(f"--only: unknown family {name!r} (one of {', '.join(families)})")
        families = [name]
        only_index = int(case) if case else None

    # The memory of the whole run is capped too (a soft limit the CLI children inherit), so that
    # a blow-up in an in-process case is a MemoryError and not the machine's swap.
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = 8 << 30
    if hard == resource.RLIM_INFINITY or hard > cap:
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="preshape-fuzz-") as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        tallies: dict[str, Tally] = {}
        crashes: Crashes = {}
        garbage: Garbage = {}
        single = only_index is not None

        # The CLI runs go to a pool first, so that they overlap the in-process families.
        pool: ThreadPoolExecutor | None = None
        futures: list[tuple[CliCase, Future[tuple[Outcome, float]]]] = []
        if "cli" in families:
            pool = ThreadPoolExecutor(max_workers=max(1, args.jobs))
            indices = [only_index] if single else list(range(CLI_RUNS))
            for index in indices:
                assert index is not None
                cli = build_cli(args.seed, index, work, args.cases)
                futures.append((cli, pool.submit(cli_outcome, cli)))

        for family in families:
            if family == "cli":
                continue
            tally = tallies.setdefault(family, Tally())
            for index in [only_index] if single else range(args.cases):
                assert index is not None
                t0 = time.perf_counter()
                try:
                    case = build_case(args.seed, family, index, work)
                except Exception as error:  # a bug of this fuzzer, not of preshape
                    print(f"# fuzzer could not build {family}:{index}: {error!r}", file=sys.stderr)
                    continue
                outcome = run_case(case)
                tally.seconds += time.perf_counter() - t0
                tally.add(outcome.status)
                record(outcome, family, str(work), crashes, garbage)
                if single:
                    show(case.ident, case.label, [str(f) for f in case.files], outcome)
                elif args.log:
                    first = outcome.results[0] if outcome.results else CallResult("", "")
                    print(
                        f"{case.ident} {outcome.status:8} {case.label[:90]} | {first.message[:90]}"
                    )

        if futures:
            tally = tallies.setdefault("cli", Tally())
            for cli, future in futures:
                outcome, took = future.result()
                tally.seconds += took
                tally.add(outcome.status)
                record(outcome, "cli", str(work), crashes, garbage)
                if single:
                    show(cli.ident, cli.label, ["preshape", *cli.args], outcome)
                elif args.log:
                    print(f"{cli.ident} {outcome.status:8} {took:.1f} s {cli.label[:100]}")
        if pool is not None:
            pool.shutdown()
        report(tallies, crashes, garbage, args.verbose)
    total = time.perf_counter() - start
    print(f"# {total:.0f} s in all (seed {args.seed}, {args.cases} cases per family)")
    return 1 if crashes else 0


if __name__ == "__main__":
    sys.exit(main())
