"""Reading files that may be malformed: documents (JSON, TOML) and numpy arrays (``.npy``,
``.npz``), with sizes checked before anything is allocated.

Every reader of the package goes through here, so that a malformed file gives the package's own
error, of the stage's class, with a message naming the file and the problem:

- a document is at most :data:`MAX_TEXT_BYTES` bytes of UTF-8 (a byte-order mark is
  dropped), nested at most :data:`MAX_DEPTH` levels, with integers within ±2⁶³, no NaN or
  infinity and no lone surrogate in a string (JSON's ``\\ud800`` escape makes one; it is not
  Unicode text);
- an array declares its shape and dtype in its header: numbers (bool, integer, float) or a
  string, no objects, at most ``max_elements`` (default :data:`MAX_ELEMENTS`) elements, and
  the data that follows must be exactly what the header declares.

The validators of a document's values use :func:`finite_number` (an integer too large for a
float is not finite there, where :func:`math.isfinite` raises) and show a bad value with
:func:`shown`, which stays short however long, deep or large the value is.
"""

from __future__ import annotations

import json
import lzma
import math
import re
import reprlib
import tokenize
import tomllib
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any

import numpy as np

from preshape.errors import PreshapeError

#: Most elements (pixels of an image or grid, points of a cloud, vertices or faces of a
#: mesh) that a file may declare; every reader takes ``max_elements=`` to raise it.
MAX_ELEMENTS = 1 << 24
#: Largest JSON or TOML document read (bytes).
MAX_TEXT_BYTES = 64 << 20
#: Deepest nesting of lists and tables in a document.
MAX_DEPTH = 64
#: Integers in a document must lie strictly within ± this (a count, an id or an index).
MAX_INTEGER = 1 << 63

ErrorClass = type[PreshapeError]


def check_count(
    count: int, *, what: str, path: str | Path, error: ErrorClass, max_elements: int
) -> None:
    """Refuse a declared ``count`` of ``what`` (pixels, points, ...) above ``max_elements``."""
    if count > max_elements:
        raise error(
            f"{path}: declares {count} {what}, more than the limit of {max_elements} "
            "(the max_elements option raises it)"
        )


# ---- documents ----------------------------------------------------------------------------


def read_text(path: str | Path, *, error: ErrorClass, what: str) -> str:
    """The UTF-8 text of ``path`` (at most :data:`MAX_TEXT_BYTES`); ``what`` names the file
    in messages ("hand file")."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_TEXT_BYTES:
            raise error(f"{what} {str(path)!r} is {size} bytes; accepted: at most {MAX_TEXT_BYTES}")
        # At most one chunk past the limit: a device or a pipe has no size to check first,
        # and one read of the whole limit would allocate all of it for a small file.
        chunks: list[bytes] = []
        with path.open("rb") as stream:
            while sum(map(len, chunks)) <= MAX_TEXT_BYTES and (chunk := stream.read(1 << 20)):
                chunks.append(chunk)
        raw = b"".join(chunks)
    except FileNotFoundError:
        raise error(f"{what} {str(path)!r}: no such file") from None
    except OSError as failure:
        raise error(f"{what} {str(path)!r} cannot be read: {failure.strerror}") from None
    except ValueError as failure:  # a NUL character in the path
        raise error(f"{what} {str(path)!r} cannot be read: {failure}") from None
    if len(raw) > MAX_TEXT_BYTES:
        raise error(
            f"{what} {str(path)!r} holds more than {MAX_TEXT_BYTES} bytes; "
            f"accepted: at most {MAX_TEXT_BYTES}"
        )
    try:
        return raw.decode("utf-8-sig")  # the byte-order mark some editors write is dropped
    except UnicodeDecodeError as failure:
        raise error(
            f"{what} {str(path)!r} is not UTF-8 text (byte {failure.start}: {failure.reason})"
        ) from None


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows; accepted: finite numbers")


def parse_json(text: str, *, error: ErrorClass, where: str) -> Any:
    """The JSON document ``text``, checked as :func:`check_document` does; ``where`` names it
    in messages."""
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except RecursionError:
        raise error(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as failure:  # json.JSONDecodeError, and the refused constants
        raise error(f"{where} is not valid JSON: {failure}") from None
    check_document(data, error=error, where=where)
    return data


def read_json(path: str | Path, *, error: ErrorClass, what: str) -> Any:
    """The checked JSON document in the file ``path`` (see :func:`parse_json`)."""
    text = read_text(path, error=error, what=what)
    return parse_json(text, error=error, where=f"{what} {str(path)!r}")


def read_toml(path: str | Path, *, error: ErrorClass, what: str) -> dict[str, Any]:
    """The checked TOML document in the file ``path`` (see :func:`check_document`)."""
    text = read_text(path, error=error, what=what)
    where = f"{what} {str(path)!r}"
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise error(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    except (tomllib.TOMLDecodeError, ValueError) as failure:
        raise error(f"{where} is not valid TOML: {failure}") from None
    check_document(data, error=error, where=where)
    return data


# A UTF-16 surrogate is not Unicode text on its own: UTF-8 cannot encode it, nor print it.
_SURROGATE = re.compile("[\ud800-\udfff]")


def check_document(data: Any, *, error: ErrorClass, where: str) -> None:
    """Refuse a parsed document nested deeper than :data:`MAX_DEPTH`, with an integer beyond
    ±:data:`MAX_INTEGER`, a NaN or infinite number (TOML has them) or a string or key holding
    a lone surrogate, naming its place."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, place, depth = stack.pop()
        if isinstance(value, dict | list):
            if depth >= MAX_DEPTH:
                raise error(f"{where}: nested deeper than {MAX_DEPTH} levels at {place or '/'}")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for key, item in items:
                if isinstance(key, str) and _SURROGATE.search(key):
                    raise error(f"{where}: a key at {place or '/'} holds a lone surrogate")
                stack.append((item, f"{place}/{key}", depth + 1))
        elif isinstance(value, bool):
            continue
        elif isinstance(value, int) and not -MAX_INTEGER < value < MAX_INTEGER:
            raise error(f"{where}: the integer at {place or '/'} is out of range (beyond ±2^63)")
        elif isinstance(value, float) and not math.isfinite(value):
            raise error(f"{where}: the number at {place or '/'} is {value}; accepted: finite")
        elif isinstance(value, str) and _SURROGATE.search(value):
            raise error(
                f"{where}: the string at {place or '/'} holds a lone surrogate; "
                "accepted: Unicode text"
            )


def finite_number(value: object) -> float | None:
    """``value`` as a float when it is a finite ``int`` or ``float`` (not a bool), else None.

    An integer too large for a float (``10**400``) is not finite here, where
    :func:`math.isfinite` raises :class:`OverflowError`.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


class _Shown(reprlib.Repr):
    """reprlib's abbreviations, and an integer beyond ±2⁶³ by its size: ``repr`` refuses
    one of more than 4300 digits."""

    def repr_int(self, x: int, level: int) -> str:
        if not -MAX_INTEGER < x < MAX_INTEGER:
            return f"an integer of {x.bit_length()} bits"
        return super().repr_int(x, level)


_SHOWN = _Shown()
_SHOWN.maxlevel = 3
_SHOWN.maxstring = 40


def shown(value: object) -> str:
    """A short ``repr`` of a document's ``value`` for a message: long strings and lists, deep
    nesting (``[[[...]]]``) and huge integers abbreviated, so that a bad value of any size
    or depth shows in a line."""
    return _SHOWN.repr(value)


def inside(folder: Path, value: object, where: str, *, error: ErrorClass, of: str) -> Path:
    """``folder / value`` for a relative path ``value`` (a document's string) that stays
    inside ``folder`` after following symbolic links; ``where`` names the field, ``of`` the
    document whose folder it is ("the manifest")."""
    if not isinstance(value, str) or not value.strip() or "\0" in value:
        raise error(f"{where}: expected a path relative to {of}, got {shown(value)}")
    path = folder / value
    try:
        root = folder.resolve()
        within = path.resolve().is_relative_to(root)
    except (OSError, RuntimeError) as failure:  # RuntimeError: a loop of symbolic links
        raise error(f"{where}: {shown(value)} cannot be followed ({failure})") from None
    if not within:
        raise error(
            f"{where}: expected a path inside {of}'s folder {str(root)!r}, got {shown(value)}"
        )
    return path


# ---- numpy arrays -------------------------------------------------------------------------

_NPY_MAGIC = b"\x93NUMPY"
# Generous for any array numpy writes (a header is padded to 64 bytes; 10 000 is numpy's own
# default limit).
_NPY_MAX_HEADER = 10_000


def _read_header(
    stream: IO[bytes], *, where: str, error: ErrorClass, max_elements: int
) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    """The shape, Fortran order and dtype of a ``.npy`` stream positioned at its magic."""
    if stream.read(6) != _NPY_MAGIC:
        raise error(f"{where}: not a .npy array (no NUMPY magic)")
    version = stream.read(2)
    try:
        if version == b"\x01\x00":
            header = np.lib.format.read_array_header_1_0(stream, _NPY_MAX_HEADER)
        elif version == b"\x02\x00":
            header = np.lib.format.read_array_header_2_0(stream, _NPY_MAX_HEADER)
        else:
            raise error(
                f"{where}: .npy format version {tuple(version)} is not read; accepted: 1.0 and 2.0"
            )
    # numpy parses the header's dict as Python literals, which fails in all of these ways.
    except (
        ValueError,
        SyntaxError,
        TypeError,
        OverflowError,
        MemoryError,
        RecursionError,
        tokenize.TokenError,
    ) as failure:
        raise error(f"{where}: malformed .npy header ({failure})") from None
    shape, fortran, dtype = header
    if dtype.hasobject or dtype.kind not in "biufU" or dtype.fields is not None:
        raise error(f"{where}: holds {dtype} data; accepted: numbers or a string")
    if any(n < 0 for n in shape):
        raise error(f"{where}: declares the shape {shape}")
    check_count(
        math.prod(shape), what="elements", path=where, error=error, max_elements=max_elements
    )
    return shape, fortran, dtype


def _read_data(
    stream: IO[bytes],
    shape: tuple[int, ...],
    fortran: bool,
    dtype: np.dtype[Any],
    *,
    available: int,
    where: str,
    error: ErrorClass,
) -> np.ndarray[Any, Any]:
    """The array that follows a header, whose stream holds ``available`` more bytes."""
    nbytes = math.prod(shape) * dtype.itemsize
    if available != nbytes:
        raise error(
            f"{where}: its header declares {shape} {dtype} ({nbytes} bytes), "
            f"but {available} bytes of data follow"
        )
    data = stream.read(nbytes)
    if len(data) != nbytes:
        raise error(f"{where}: ends after {len(data)} of its {nbytes} bytes of data")
    flat = np.frombuffer(data, dtype=dtype)
    array: np.ndarray[Any, Any] = (
        flat.reshape(shape, order="F") if fortran else flat.reshape(shape)
    ).copy(order="K")
    return array


def read_npy(
    path: str | Path, *, error: ErrorClass, max_elements: int = MAX_ELEMENTS
) -> np.ndarray[Any, Any]:
    """The array of a ``.npy`` file, its header checked before its data is read."""
    path = Path(path)
    try:
        with path.open("rb") as stream:
            size = path.stat().st_size
            shape, fortran, dtype = _read_header(
                stream, where=str(path), error=error, max_elements=max_elements
            )
            return _read_data(
                stream,
                shape,
                fortran,
                dtype,
                available=size - stream.tell(),
                where=str(path),
                error=error,
            )
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except OSError as failure:
        raise error(f"{path}: cannot be read ({failure.strerror or failure})") from None


class NpzReader:
    """The members of a ``.npz`` file, each read and checked on demand; use as a context.

    A member must be a ``.npy`` whose header passes :func:`read_npy`'s checks and whose size in
    the archive is what its header declares; a bad checksum, an encrypted member, a compression
    method Python's zipfile does not know or a truncated member are refused by name.
    """

    def __init__(
        self, path: str | Path, *, error: ErrorClass, max_elements: int = MAX_ELEMENTS
    ) -> None:
        self._path = Path(path)
        self._error = error
        self._max_elements = max_elements
        try:
            self._zip = zipfile.ZipFile(self._path)
        except FileNotFoundError:
            raise error(f"{path}: no such file") from None
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as failure:
            raise error(f"{path}: not a .npz archive ({failure})") from None
        self._members = {
            info.filename.removesuffix(".npy"): info
            for info in self._zip.infolist()
            if info.filename.endswith(".npy")
        }

    def __enter__(self) -> NpzReader:
        return self

    def __exit__(self, *_: object) -> None:
        self._zip.close()

    @property
    def keys(self) -> tuple[str, ...]:
        """The members' names, without ``.npy``."""
        return tuple(self._members)

    def __contains__(self, key: str) -> bool:
        return key in self._members

    def __getitem__(self, key: str) -> np.ndarray[Any, Any]:
        info = self._members[key]
        where = f"{self._path}: member '{key}'"
        if info.flag_bits & 0x1:
            raise self._error(f"{where} is encrypted; accepted: plain members")
        try:
            with self._zip.open(info) as stream:
                shape, fortran, dtype = _read_header(
                    stream, where=where, error=self._error, max_elements=self._max_elements
                )
                array = _read_data(
                    stream,
                    shape,
                    fortran,
                    dtype,
                    available=info.file_size - stream.tell(),
                    where=where,
                    error=self._error,
                )
                stream.read(1)  # past the data's end: the archive's checksum is tested here
                return array
        except (
            zipfile.BadZipFile,
            zlib.error,
            lzma.LZMAError,
            EOFError,
            OSError,
            RuntimeError,
            NotImplementedError,
            ValueError,
        ) as failure:
            raise self._error(f"{where} cannot be read ({failure})") from None
