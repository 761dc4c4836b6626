"""Point cloud files: PLY (ascii and binary, via plyfile) and PCD (ascii and binary).

Coordinates are taken as world metres. Normals come from the file when it has them (PLY
``nx, ny, nz``; PCD ``normal_x, normal_y, normal_z``), else they are estimated by
:func:`~preshape.sensing.normals.estimate_normals`, turned towards the given ``viewpoint``, the
PCD's ``VIEWPOINT`` when it is not the identity, or up. Points with a NaN coordinate are
dropped. An organised PCD (``HEIGHT`` > 1) keeps each point's (row, column) in its grid.
``binary_compressed`` PCD data is not read.
"""

from __future__ import annotations

import io
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from preshape.arrays import FloatArray, IntArray
from preshape.errors import SensingError
from preshape.files import MAX_ELEMENTS, check_count
from preshape.sensing.normals import estimate_normals
from preshape.sensing.scan import PointCloud, check_coordinates

PCD_ENCODINGS = ("ascii", "binary")
_PCD_TYPES = {"F": "f", "I": "i", "U": "u"}
_PCD_REQUIRED = ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA")
_IDENTITY_VIEWPOINT = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def _cloud(
    path: str | Path,
    points: FloatArray,
    normals: FloatArray | None,
    *,
    k: int,
    viewpoint: ArrayLike | None,
    pixels: IntArray | None = None,
) -> PointCloud:
    """The finite points as a PointCloud, with file normals or estimated ones."""
    keep = np.all(np.isfinite(points), axis=1)
    if not keep.any():
        raise SensingError(f"{path}: no point with finite x, y, z (all NaN or empty)")
    points = points[keep]
    try:
        check_coordinates("points", points)
    except SensingError as error:
        raise SensingError(f"{path}: {error}") from None
    if normals is not None:
        normals = normals[keep]
        length = np.linalg.norm(normals, axis=1)
        if not np.all(np.isfinite(normals)) or np.any(length < 1e-9):
            raise SensingError(f"{path}: normals must be finite and non-zero for every point")
        normals = normals / length[:, None]
    else:
        if len(points) < 3:
            raise SensingError(f"{path}: at least 3 points are needed to estimate normals")
        normals = estimate_normals(points, k=k, viewpoint=viewpoint)
    return PointCloud(
        points=points,
        normals=normals,
        view_ids=np.zeros(len(points), dtype=np.int64),
        pixels=None if pixels is None else pixels[keep],
    )


def check_vertices(path: str | Path, vertices: FloatArray) -> None:
    """Refuse a file's ``vertices`` (N, 3) m unless every one is finite and within
    :data:`~preshape.sensing.scan.MAX_COORDINATE`, naming ``path``."""
    if not np.all(np.isfinite(vertices)):
        raise SensingError(f"{path}: a vertex is not finite (NaN or infinite coordinates)")
    try:
        check_coordinates("vertices", vertices)
    except SensingError as error:
        raise SensingError(f"{path}: {error}") from None


def ply_has_faces(path: str | Path, *, max_elements: int = MAX_ELEMENTS) -> bool:
    """Whether a PLY file describes a mesh (a non-empty ``face`` element) rather than a cloud."""
    header = ply_header(path, max_elements=max_elements)
    return "face" in header and header["face"].count > 0


# A PLY header is a few hundred bytes; a longer one is not a PLY file.
_PLY_MAX_HEADER = 64 << 10


def ply_header(path: str | Path, *, max_elements: int) -> Any:
    """The header of a PLY file (plyfile's, without data), its element counts checked against
    ``max_elements`` and against the bytes that follow it, before any data is read."""
    import plyfile

    try:
        with Path(path).open("rb") as stream:
            head = stream.read(_PLY_MAX_HEADER)
            size = stream.seek(0, io.SEEK_END)
    except FileNotFoundError:
        raise SensingError(f"{path}: no such file") from None
    except OSError as error:
        raise SensingError(f"{path}: cannot be read ({error.strerror or error})") from None
    if b"end_header" not in head:
        raise SensingError(f"{path}: not a PLY file (no end_header in its first 64 KiB)")
    header_stream = io.BytesIO(head)
    try:
        # plyfile parses the header alone here, so that nothing it declares is allocated yet.
        header = plyfile.PlyData._parse_header(header_stream)
    except (plyfile.PlyParseError, ValueError, UnicodeDecodeError, KeyError, TypeError) as error:
        raise SensingError(f"{path}: not a readable PLY file ({error})") from None
    rows = 0
    for element in header.elements:
        check_count(
            element.count,
            what=f"'{element.name}' elements",
            path=path,
            error=SensingError,
            max_elements=max_elements,
        )
        rows += element.count * _ply_row_bytes(element, text=header.text)
    available = size - header_stream.tell()
    if rows > available:
        raise SensingError(
            f"{path}: its header declares "
            + ", ".join(f"{e.count} {e.name}" for e in header.elements)
            + f" (at least {rows} bytes), but {available} bytes of data follow"
        )
    return header


def _ply_row_bytes(element: Any, *, text: bool) -> int:
    """The fewest bytes one row of a PLY element takes: a digit and a separator per value in
    text, each scalar's and each list's length's size in binary."""
    if text:
        return 2 * len(element.properties)
    return sum(np.dtype(getattr(p, "len_dtype", p.val_dtype)).itemsize for p in element.properties)


def read_plydata(path: str | Path, *, max_elements: int) -> Any:
    import plyfile

    ply_header(path, max_elements=max_elements)
    try:
        with warnings.catch_warnings():
            # plyfile's ascii reader warns of every empty list (a range_grid's no-return cell).
            warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
            return plyfile.PlyData.read(str(path), mmap=False)
    except (plyfile.PlyParseError, ValueError, OSError, UnicodeDecodeError, IndexError) as error:
        raise SensingError(f"{path}: not a readable PLY file ({error})") from None


def read_ply(
    path: str | Path,
    *,
    k: int = 16,
    viewpoint: ArrayLike | None = None,
    max_elements: int = MAX_ELEMENTS,
) -> PointCloud:
    """The vertices of a PLY file (ascii or binary) as a :class:`PointCloud`; a header that
    declares more than ``max_elements`` of an element is refused before its data is read."""
    data = read_plydata(path, max_elements=max_elements)
    if "vertex" not in data:
        raise SensingError(f"{path}: PLY file has no 'vertex' element")
    vertex = data["vertex"]
    names = {p.name for p in vertex.properties}
    missing = [axis for axis in "xyz" if axis not in names]
    if missing:
        raise SensingError(f"{path}: PLY vertices lack {', '.join(missing)}; accepted: x, y, z")
    points = np.column_stack([np.asarray(vertex[a], dtype=np.float64) for a in "xyz"])
    normals = None
    if {"nx", "ny", "nz"} <= names:
        normals = np.column_stack(
            [np.asarray(vertex[a], dtype=np.float64) for a in ["nx", "ny", "nz"]]
        )
    return _cloud(path, points.reshape(-1, 3), normals, k=k, viewpoint=viewpoint)


# A PCD header is a few hundred bytes; a longer one is not a PCD file.
_PCD_MAX_HEADER = 64 << 10
# The sizes each PCD TYPE may have: floats of 4 or 8 bytes, integers of 1 to 8.
_PCD_SIZES = {"F": ("4", "8"), "I": ("1", "2", "4", "8"), "U": ("1", "2", "4", "8")}
# Most values one PCD field may hold per point (a descriptor such as VFH has 308).
_PCD_MAX_COUNT = 4096


def _pcd_header(path: str | Path, raw: bytes) -> tuple[dict[str, list[str]], int]:
    """The header fields of a PCD file and the byte offset of its data."""
    header: dict[str, list[str]] = {}
    offset = 0
    while "DATA" not in header:
        end = raw.find(b"\n", offset, _PCD_MAX_HEADER)
        if end < 0:
            raise SensingError(f"{path}: PCD header ends before its DATA line")
        line = raw[offset:end].decode("ascii", errors="replace").strip()
        offset = end + 1
        if line and not line.startswith("#"):
            key, *values = line.split()
            header[key.upper()] = values
    missing = [key for key in _PCD_REQUIRED if key not in header]
    if missing:
        raise SensingError(f"{path}: PCD header lacks {', '.join(missing)}")
    return header, offset


def _pcd_dtype(path: str | Path, header: dict[str, list[str]]) -> np.dtype[np.void]:
    fields = header["FIELDS"]
    counts = header.get("COUNT", ["1"] * len(fields))
    if not len(fields) == len(header["SIZE"]) == len(header["TYPE"]) == len(counts):
        raise SensingError(f"{path}: PCD FIELDS, SIZE, TYPE and COUNT must have equal lengths")
    repeated = sorted({name for name in fields if fields.count(name) > 1} - {"_"})
    if repeated:
        raise SensingError(f"{path}: PCD FIELDS names {', '.join(repeated)} more than once")
    parts = []
    for i, (name, size, kind, count) in enumerate(
        zip(fields, header["SIZE"], header["TYPE"], counts, strict=True)
    ):
        if size not in _PCD_SIZES.get(kind, ()):
            raise SensingError(
                f"{path}: PCD field '{name}' has TYPE {kind} SIZE {size}; accepted: "
                "TYPE F with SIZE 4 or 8, TYPE I or U with SIZE 1, 2, 4 or 8"
            )
        if not (count.isdigit() and 1 <= int(count) <= _PCD_MAX_COUNT):
            raise SensingError(
                f"{path}: PCD field '{name}' has COUNT {count}; accepted: a whole number "
                f"from 1 to {_PCD_MAX_COUNT}"
            )
        # PCL names padding fields "_"; numpy needs every name to differ.
        parts.append(
            (name if name != "_" else f"_{i}", f"<{_PCD_TYPES[kind]}{size}", (int(count),))
        )
    return np.dtype(parts)


def _pcd_ascii(path: str | Path, data: bytes, dtype: np.dtype[np.void], count: int) -> Any:
    """The ``count`` rows of PCD ascii ``data`` as a table of ``dtype``; every value must be a
    number its field's type holds."""
    columns = sum(int(np.prod(dtype[name].shape)) for name in dtype.names or ())
    try:
        with warnings.catch_warnings():
            # No data at all is reported below, with the counts; numpy's warning would not be.
            warnings.simplefilter("ignore", UserWarning)
            text = np.loadtxt(io.StringIO(data.decode("ascii")), ndmin=2)
    except (UnicodeDecodeError, ValueError) as error:
        raise SensingError(f"{path}: PCD ascii data is not numbers ({error})") from None
    if text.shape != (count, columns):
        raise SensingError(
            f"{path}: PCD ascii data is {text.shape[0]} x {text.shape[1]} numbers, "
            f"expected {count} x {columns}"
        )
    table = np.zeros(count, dtype=dtype)
    column = 0
    for name in dtype.names or ():
        width_of = int(np.prod(dtype[name].shape))
        values = text[:, column : column + width_of]
        kind = dtype[name].base
        if kind.kind in "iu" and not (
            np.all(np.isfinite(values))
            and np.all(values == np.round(values))
            and np.all((values >= np.iinfo(kind).min) & (values <= np.iinfo(kind).max))
        ):
            raise SensingError(
                f"{path}: PCD field '{name}' holds a value that is not a {kind} integer"
            )
        table[name] = values.reshape(table[name].shape)
        column += width_of
    return table


def _int(path: str | Path, header: dict[str, list[str]], key: str) -> int:
    values = header[key]
    if len(values) != 1 or not values[0].isdigit():
        raise SensingError(f"{path}: PCD {key} must be a whole number, got {' '.join(values)}")
    return int(values[0])


def read_pcd(
    path: str | Path,
    *,
    k: int = 16,
    viewpoint: ArrayLike | None = None,
    max_elements: int = MAX_ELEMENTS,
) -> PointCloud:
    """The points of a PCD file (``DATA ascii`` or ``binary``) as a :class:`PointCloud`; a header
    that declares more than ``max_elements`` points is refused before its data is read, and the
    data must be what the header declares."""
    try:
        with Path(path).open("rb") as stream:
            raw = stream.read(_PCD_MAX_HEADER)
            header, offset = _pcd_header(path, raw)
            dtype = _pcd_dtype(path, header)
            width, height, count = (
                _int(path, header, key) for key in ("WIDTH", "HEIGHT", "POINTS")
            )
            check_count(
                count, what="points", path=path, error=SensingError, max_elements=max_elements
            )
            raw += stream.read()
    except FileNotFoundError:
        raise SensingError(f"{path}: no such file") from None
    except OSError as error:
        raise SensingError(f"{path}: cannot be read ({error.strerror or error})") from None
    if width * height != count:
        raise SensingError(f"{path}: PCD WIDTH x HEIGHT = {width * height} but POINTS = {count}")
    missing = [axis for axis in "xyz" if axis not in header["FIELDS"]]
    if missing:
        raise SensingError(f"{path}: PCD FIELDS lack {', '.join(missing)}; accepted: x, y, z")
    encoding = header["DATA"][0].lower() if header["DATA"] else ""
    if encoding == "binary":
        if len(raw) - offset != count * dtype.itemsize:
            raise SensingError(
                f"{path}: PCD binary data holds {len(raw) - offset} bytes, "
                f"its {count} points of {dtype.itemsize} bytes need {count * dtype.itemsize}"
            )
        table = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
    elif encoding == "ascii":
        table = _pcd_ascii(path, raw[offset:], dtype, count)
    else:
        raise SensingError(
            f"{path}: PCD DATA {encoding or '(none)'} is not read; accepted: "
            + ", ".join(PCD_ENCODINGS)
        )

    def field(name: str) -> FloatArray:
        with np.errstate(invalid="ignore"):  # a signalling NaN; NaN points are dropped
            return np.asarray(table[name][:, 0], dtype=np.float64)

    points = np.column_stack([field(a) for a in "xyz"])
    normals = None
    if {"normal_x", "normal_y", "normal_z"} <= set(header["FIELDS"]):
        normals = np.column_stack([field(f"normal_{a}") for a in "xyz"])
    if viewpoint is None and "VIEWPOINT" in header:
        try:
            pose = tuple(float(v) for v in header["VIEWPOINT"])
        except ValueError:
            pose = ()
        if (
            len(pose) != 7
            or not all(math.isfinite(v) for v in pose)
            or not abs(math.hypot(*pose[3:]) - 1.0) <= 1e-3
        ):
            raise SensingError(
                f"{path}: PCD VIEWPOINT needs 7 finite numbers (tx ty tz qw qx qy qz, a unit "
                f"quaternion), got {' '.join(header['VIEWPOINT'])}"
            )
        if pose != _IDENTITY_VIEWPOINT:
            viewpoint = pose[:3]
    pixels = None
    if height > 1:
        index = np.arange(count)
        pixels = np.column_stack([index // width, index % width]).astype(np.int64)
    return _cloud(path, points, normals, k=k, viewpoint=viewpoint, pixels=pixels)
